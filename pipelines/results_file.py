"""``results.h5`` of every coupled run, one CMG or a cluster: schema ``cmgplate.results`` version 4 (docs/files.md).

One layout for ``python -m pipelines.couple`` (one CMG: ``cmg`` and ``source`` of
length 1) and ``python -m pipelines.couple --cluster FILE`` (N CMGs), written
through `common.h5layout`: named dimensions, coordinates in every group that uses
them, units on everything (xarray opens every group).

Plate axes everywhere; complex amplitudes with ``x(t) = Re{X e^{i w t}}``. Loads
``[Fx, Fy, Fz, Mx, My, Mz]`` (N, N m) are applied by a CMG on the plate (or rigid
base) at its mount reference point, moments about it; accelerations
``[ax, ay, az, alpha_x, alpha_y, alpha_z]`` (m/s^2, rad/s^2). ``gimbal_angle`` [T]
is the analysis grid: every CMG at its operating angle (``cmgs/gimbal_angle_deg``)
plus the offset (the single CMG's operating angle is 0, so the offsets are its
gimbal angles). ``cmg`` [N] is the CMG whose mount is loaded or moves, ``source``
[N] the CMG whose flywheel load or imbalance is the input (the others present and
silent). Transfer inputs are a unit load at the source's flywheel COM in
gimbal-frame components ``[Fx, Fy, Fz, Mx, My, Mz]_g``. The groups
``operating``, ``total``, ``traditional/point_disp`` and ``point_amplitude``,
``angle_sweep``, ``envelope`` and ``harmonics`` are written by cluster runs only.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from analysis.metrics import PERCENTILES, QUANTITIES, UNITS
from common.dofs import DOF_UNITS
from common.files import atomic_h5, write_root_attrs
from common.h5layout import COMPRESSION, Coord, LayoutWriter, Var, index_coord, labels, text
from common.quantities import ACCEL_LABELS, ACCEL_UNITS, GIMBAL_INPUT_LABELS, LOAD_LABELS, LOAD_UNITS

SCHEMA = "cmgplate.results"
SCHEMA_VERSION = 4

DOFS = ("UX", "UY", "UZ", "RX", "RY", "RZ")
Q = "m/s^2 (ax, ay, az), rad (thx, thy, thz)"
_LOAD = "N (Fx, Fy, Fz), N m (Mx, My, Mz)"
_ACCEL = "m/s^2 (ax, ay, az), rad/s^2 (alpha_x, alpha_y, alpha_z)"
_DISP = "m (UX, UY, UZ), rad (RX, RY, RZ)"
_DOF_ACCEL = "m/s^2 (UX, UY, UZ), rad/s^2 (RX, RY, RZ)"
_PER_INPUT = ("the component's unit per the input component's unit (N or N m at the source's flywheel COM): "
              "N/N, N/(N m), (N m)/N, (N m)/(N m) for loads, (m/s^2)/N ... (rad/s^2)/(N m) for accelerations")

COORDS: dict[str, Coord] = {c.name: c for c in (
    Coord("gimbal_angle", "degree", "gimbal-angle offset of the analysis grid: every CMG at its operating angle "
          "(cmgs/gimbal_angle_deg) plus this; for the single CMG (operating angle 0) its gimbal angle theta"),
    Coord("cmg", "", "CMG (file order): the CMG whose mount is loaded or moves"),
    Coord("source", "", "CMG whose imbalance (or flywheel load) is the input, the others present and silent"),
    Coord("point", "", "response point of the plate file (a sensor or a payload foot)"),
    Coord("line", "", "spectral line (distinct wheel speed, ascending): index"),
    Coord("angle", "degree", "gimbal-angle grid 0, 360/G, ... of every CMG (cluster envelope)"),
    Coord("configuration", "", "gimbal configuration of the envelope grid: index (CMG 0 slowest)"),
    Coord("quantity", "", "response-point quantity: translational acceleration, angular displacement "
          "(pointing jitter)", UNITS),
    Coord("load", "", "load applied by the CMG on the plate / rigid base, plate axes, moments about the mount "
          "reference point", LOAD_UNITS),
    Coord("dof", "", "6-DOF component, plate axes", DOF_UNITS),
    Coord("acceleration", "", "acceleration component, plate axes", ACCEL_UNITS),
    Coord("input", "", "unit load at the flywheel COM of the source, gimbal-frame (g) components", LOAD_UNITS),
    Coord("frequency", "Hz", "analysis frequency (0 Hz excluded: the free spin axis has no static receptance)"),
    Coord("speed", "rpm", "wheel speed of the 1x order sweep (every wheel at this speed)"),
    Coord("coupled_mode", "", "mode of the CMGs on the plate (1-based, ascending frequency)"),
    Coord("axis", "", "plate axis"),
    Coord("frame_axis", "", "axis of the CMG's frame 0"),
    Coord("percentile", "percent", "percentile over the configurations"),
    index_coord("harmonic", "harmonic line of one CMG's wheel disturbance (CMGs in file order, h ascending)"),
)}

_GRID = (
    # the CMGs and their lines
    Var("cmgs/mount", ("cmg",), "", "mount of each CMG"),
    Var("cmgs/speed_rpm", ("cmg",), "rpm", "wheel speed"),
    Var("cmgs/phase_deg", ("cmg",), "degree", "imbalance phase added to the parameter file's phases"),
    Var("cmgs/gimbal_angle_deg", ("cmg",), "degree", "operating gimbal angle"),
    Var("cmgs/R0", ("cmg", "axis", "frame_axis"), "1", "frame 0 -> plate axes rotation (columns: frame-0 axes)"),
    Var("cmgs/gimbal_axis", ("cmg", "axis"), "1", "unit gimbal axis y0 in plate axes"),
    Var("cmgs/line", ("cmg",), "", "index of the CMG's spectral line"),
    Var("lines/frequency_hz", ("line",), "Hz", "1x frequency of each wheel speed"),
    Var("lines/speed_rpm", ("line",), "rpm", "wheel speed of each line"),
    Var("response_point/position", ("point", "axis"), "m", "reference points (z = +h/2, top surface)"),
    Var("response_point/kind", ("point",), "", "sensor (its motion read from the plate, no stiffness added) or "
        "footprint (a rigid patch tied into the plate)"),
    # each source's imbalance alone at its fundamental (its own wheel speed), over the grid
    Var("flexible/reaction_load_fundamental", ("gimbal_angle", "cmg", "load", "source"), _LOAD,
        "load on the flexible plate at each CMG's mount from each source's imbalance at its spin frequency"),
    Var("rigid/reaction_load_fundamental", ("gimbal_angle", "cmg", "load"), _LOAD,
        "load of each CMG alone on a rigid base (blocked load) at its spin frequency"),
    Var("flexible/mount_accel_fundamental", ("gimbal_angle", "cmg", "acceleration", "source"), _ACCEL,
        "acceleration of each CMG's mount on the flexible plate at the source's spin frequency"),
    Var("traditional/mount_accel_fundamental", ("gimbal_angle", "cmg", "acceleration", "source"), _ACCEL,
        "traditional prediction: the source's rigid-base loads applied to the bare plate's receptance"),
    Var("flexible/power_into_plate", ("gimbal_angle", "line"), "W",
        "time-averaged power fed into the plate by all CMGs of the line at its frequency"),
    Var("flexible/point_disp_fundamental", ("gimbal_angle", "point", "dof", "source"), _DISP,
        "response-point displacement on the flexible plate at the source's spin frequency"),
    Var("flexible/point_accel_fundamental", ("gimbal_angle", "point", "acceleration", "source"), _ACCEL,
        "response-point acceleration -w^2 u at the source's spin frequency"),
    Var("flexible/point_amplitude_fundamental", ("gimbal_angle", "point", "quantity", "source"), Q,
        "amplitude of each point quantity at the source's spin frequency"),
    Var("flexible/pointing_jitter_fundamental", ("gimbal_angle", "point", "source"), "rad",
        "pointing jitter |theta| = sqrt(|thx|^2 + |thy|^2 + |thz|^2) at the source's spin frequency"),
    Var("traditional/point_disp_fundamental", ("gimbal_angle", "point", "dof", "source"), _DISP,
        "traditional prediction: the source's rigid-base loads applied to the bare plate, point displacement"),
    Var("traditional/point_amplitude_fundamental", ("gimbal_angle", "point", "quantity", "source"), Q,
        "traditional prediction of each point quantity's amplitude"),
    Var("traditional/pointing_jitter_fundamental", ("gimbal_angle", "point", "source"), "rad",
        "traditional prediction of the pointing jitter |theta|"),
    # per unit flywheel load over the plate's frequency grid
    Var("flexible/load_transfer", ("gimbal_angle", "frequency", "cmg", "load", "source", "input"), _PER_INPUT,
        "load on the flexible plate at each CMG's mount per unit flywheel load of each source"),
    Var("flexible/accel_transfer", ("gimbal_angle", "frequency", "cmg", "acceleration", "source", "input"),
        _PER_INPUT, "acceleration of each CMG's mount per unit flywheel load of each source"),
    Var("flexible/point_accel_transfer", ("gimbal_angle", "frequency", "point", "acceleration", "source", "input"),
        _PER_INPUT, "response-point acceleration per unit flywheel load of each source"),
    Var("rigid/load_transfer", ("gimbal_angle", "frequency", "cmg", "load", "input"), _PER_INPUT,
        "load of each CMG alone on a rigid base per unit load on its flywheel"),
    # the 1x order: every wheel at each sweep speed, each source's imbalance alone
    Var("speed_sweep/flexible_load", ("gimbal_angle", "speed", "cmg", "load", "source"), _LOAD,
        "load on the plate at each CMG's mount at the 1x order"),
    Var("speed_sweep/rigid_load", ("gimbal_angle", "speed", "cmg", "load"), _LOAD,
        "load of each CMG on a rigid base at the 1x order"),
    Var("speed_sweep/flexible_accel", ("gimbal_angle", "speed", "cmg", "acceleration", "source"), _ACCEL,
        "acceleration of each CMG's mount at the 1x order"),
    Var("speed_sweep/point_accel", ("gimbal_angle", "speed", "point", "acceleration", "source"), _ACCEL,
        "response-point acceleration at the 1x order"),
    # coupled modes (FE plate only)
    Var("flexible/natural_frequency_hz", ("gimbal_angle", "coupled_mode"), "Hz",
        "natural frequencies of the CMGs on the plate (18 DOFs per CMG on the Craig-Bampton plate) up to the top of "
        "the grid, NaN padded"),
    Var("flexible/damping_ratio", ("gimbal_angle", "coupled_mode"), "1",
        "damping ratios of those modes (plate damping approximated on the Craig-Bampton modes), NaN padded"),
)

_CLUSTER = (
    Var("operating/mount_load", ("source", "cmg", "load"), _LOAD,
        "load on the plate at every CMG's mount from each source CMG alone, at its line, operating configuration"),
    Var("operating/point_disp", ("source", "point", "dof"), _DISP, "response-point displacement from each source"),
    Var("operating/point_accel", ("source", "point", "dof"), _DOF_ACCEL, "response-point acceleration from each source"),
    Var("operating/point_amplitude", ("source", "point", "quantity"), Q,
        "amplitude of each point quantity from each source"),
    Var("total/point_amplitude", ("line", "point", "quantity"), Q,
        "amplitude of the coherent sum over the CMGs of each line, given phases"),
    Var("total/point_amplitude_worst_phase", ("line", "point", "quantity"), Q,
        "worst case over the relative imbalance phases: sum of amplitudes"),
    Var("total/worst_phases_deg", ("line", "point", "quantity", "source"), "degree",
        "imbalance phases reaching the worst case (first CMG of the line unchanged; NaN for CMGs of other lines)"),
    Var("total/mount_load", ("line", "cmg", "load"), _LOAD, "load on the plate at every CMG mount, coherent sum"),
    Var("total/power_into_plate", ("line",), "W", "time-averaged power fed into the plate by all CMGs of the line"),
    Var("traditional/point_disp", ("source", "point", "dof"), _DISP,
        "each CMG's rigid-base loads applied to the bare panel, operating configuration"),
    Var("traditional/point_amplitude", ("line", "point", "quantity"), Q,
        "traditional estimate, coherent sum per line, given phases"),
    Var("angle_sweep/point_amplitude", ("line", "cmg", "angle", "point", "quantity"), Q,
        "total amplitude per line when CMG cmg alone sweeps its gimbal angle, the others at their operating angles"),
    Var("envelope/configurations", ("configuration", "cmg"), "", "angle index of every CMG in each configuration"),
    Var("envelope/amplitude", ("line", "configuration", "point", "quantity"), Q,
        "total amplitude per line and configuration, given phases"),
    Var("envelope/max", ("line", "point", "quantity"), Q, "maximum over the configurations, given phases"),
    Var("envelope/worst_configuration_deg", ("line", "point", "quantity", "cmg"), "degree",
        "gimbal angles of that maximum"),
    Var("envelope/max_worst_phase", ("line", "point", "quantity"), Q, "maximum over configurations and phases"),
    Var("envelope/percentiles", ("line", "point", "quantity", "percentile"), Q,
        "distribution over the configurations"),
    Var("harmonics/source", ("harmonic",), "", "CMG whose wheel disturbance the line belongs to (the others silent)"),
    Var("harmonics/h", ("harmonic",), "1", "harmonic number h: line frequency h x the source's wheel speed"),
    Var("harmonics/frequency_hz", ("harmonic",), "Hz", "line frequency"),
    Var("harmonics/speed_rpm", ("harmonic",), "rpm", "wheel speed of the source"),
    Var("harmonics/label", ("harmonic",), "", "the disturbance model's tones merged into the line"),
    Var("harmonics/valid", ("harmonic",), "1", "1 inside the plate model's frequency range (computed), else 0 (NaN)"),
    Var("harmonics/flywheel_load", ("harmonic", "input"), _LOAD, "wheel load at the source's flywheel COM, frame g"),
    Var("harmonics/mount_load", ("harmonic", "cmg", "load"), _LOAD,
        "load on the plate at every CMG's mount, operating configuration"),
    Var("harmonics/rigid_load", ("harmonic", "load"), _LOAD, "load of the source alone on a rigid base, plate axes"),
    Var("harmonics/point_disp", ("harmonic", "point", "dof"), _DISP, "response-point displacement"),
    Var("harmonics/point_accel", ("harmonic", "point", "dof"), _DOF_ACCEL, "response-point acceleration"),
    Var("harmonics/point_amplitude", ("harmonic", "point", "quantity"), Q,
        "amplitude of each point quantity (acceleration, rotation)"),
)

VARS: dict[str, Var] = {v.path.replace("cmgs/", "cmg/", 1): v for v in _GRID + _CLUSTER}
"""Every dataset of results.h5, keyed by its `CoupleResults.datasets` key; the CMG table ``cmg/...`` is stored in
group ``cmgs`` (``cmg`` is the root coordinate). The writer refuses keys not listed here or in `COORD_KEYS`."""

COORD_KEYS = {"gimbal_angle_deg": "gimbal_angle", "frequency_hz": "frequency", "cmg/name": "cmg",
              "response_point/name": "point", "speed_sweep/rpm": "speed", "envelope/angle_deg": "angle",
              "angle_sweep/angle_deg": "angle"}
"""`CoupleResults.datasets` keys stored as coordinates (key -> dimension)."""

COMPRESSIONS: dict[str, dict | None] = {
    "none": None,  # contiguous, unfiltered: the fastest to write and to read
    "lzf": {"compression": "lzf", "shuffle": True},  # fast filter shipped with h5py (other HDF5 tools need a plugin)
    "gzip": COMPRESSION,  # gzip level 1 + shuffle: readable by every HDF5 tool, the smallest, the slowest
}
"""``write_results`` filters of the large datasets (``--compress``; sizes and times in docs/files.md)."""
DEFAULT_COMPRESSION = "none"
SPEED_KEY = "speed_sweep/rpm"
POINT_KEY = "response_point/name"
_ONE = ("cmg", "source")


@dataclass
class CoupleResults:
    """Everything ``results.h5`` holds: ``datasets`` keyed as `VARS` and `COORD_KEYS` (``gimbal_angle_deg`` [T],
    ``frequency_hz`` [F], ``cmg/name`` [N], ``speed_sweep/rpm`` [S], ``response_point/name`` [P], ...)."""

    datasets: dict[str, np.ndarray]
    attrs: dict[str, str]

    @property
    def gimbal_angle_deg(self) -> np.ndarray:
        return self.datasets["gimbal_angle_deg"]

    @property
    def frequency_hz(self) -> np.ndarray:
        return self.datasets.get("frequency_hz", np.zeros(0))

    @property
    def n_cmgs(self) -> int:
        return len(self.datasets["cmg/name"])

    @property
    def spin_speed_rpm(self) -> float:
        """The wheel speed (rpm) of a run whose CMGs all spin at one speed (the single CMG's)."""
        rpm = np.unique(self.datasets["cmg/speed_rpm"])
        if rpm.size != 1:
            raise ValueError(f"the CMGs of this run spin at {rpm.size} speeds ({', '.join(f'{v:g}' for v in rpm)} rpm)")
        return float(rpm[0])

    def one(self, key: str) -> np.ndarray:
        """Dataset ``key`` of a one-CMG run without its ``cmg`` and ``source`` axes (length 1): e.g.
        ``flexible/load_transfer`` as [T, F, 6, 6]."""
        dims = VARS[key].dims
        arr = self.datasets[key]
        axes = tuple(k for k, d in enumerate(dims) if d in _ONE)
        if any(arr.shape[k] != 1 for k in axes):
            raise ValueError(f"{key}: {self.n_cmgs} CMGs; CoupleResults.one is for a one-CMG run")
        return arr.reshape(tuple(n for k, n in enumerate(arr.shape) if k not in axes))


def write_results(path: str | Path, res: CoupleResults, compression: str = DEFAULT_COMPRESSION,
                  image_hook=None) -> Path:
    """Atomic write of the results file (layout `VARS`/`COORDS`, docs/files.md); ``compression`` a key of
    `COMPRESSIONS`; ``image_hook`` as in `common.files.atomic_h5`."""
    if compression not in COMPRESSIONS:
        raise ValueError(f"compression: expected one of {', '.join(COMPRESSIONS)}, got {compression!r}")
    d = res.datasets
    missing = [k for k in ("gimbal_angle_deg", "cmg/name") if k not in d]
    if missing:
        raise KeyError(f"results datasets: {missing} missing (the gimbal-angle grid [T] deg and the CMG names [N])")
    unknown = sorted(set(d) - set(VARS) - set(COORD_KEYS))
    if unknown:
        raise KeyError(f"results datasets without a layout entry in pipelines.results_file.VARS: {unknown}")
    names = np.asarray(d["cmg/name"])
    n_modes = d["flexible/natural_frequency_hz"].shape[-1] if "flexible/natural_frequency_hz" in d else 0
    values = {
        "gimbal_angle": d["gimbal_angle_deg"], "cmg": names, "source": names,
        "point": np.asarray(d.get(POINT_KEY, np.zeros(0, dtype=str))),
        "line": np.arange(len(d.get("lines/frequency_hz", []))), "angle": np.asarray(d.get("envelope/angle_deg", [])),
        "configuration": np.arange(np.asarray(d.get("envelope/configurations", np.zeros((0, 1)))).shape[0]),
        "quantity": QUANTITIES, "load": LOAD_LABELS, "dof": DOFS, "acceleration": ACCEL_LABELS,
        "input": GIMBAL_INPUT_LABELS, "frequency": np.asarray(d.get("frequency_hz", np.zeros(0))),
        "speed": np.asarray(d.get(SPEED_KEY, np.zeros(0))), "coupled_mode": np.arange(1, n_modes + 1),
        "axis": ["x", "y", "z"], "frame_axis": ["x0", "y0", "z0"], "percentile": np.asarray(PERCENTILES),
        "harmonic": np.arange(len(d.get("harmonics/h", []))),
    }

    def fill(f: h5py.File) -> None:
        write_root_attrs(f, SCHEMA, SCHEMA_VERSION, {
            "frames": "plate axes (x, y in the plate plane, z out of the top surface)",
            "load_sign": "load applied by the CMG on the plate / rigid base, moments about the mount reference point",
            "harmonic_convention": "x(t) = Re{X exp(i w t)}",
            **res.attrs,
        })
        w = LayoutWriter(f, {k: (c, np.asarray(values[k])) for k, c in COORDS.items()}, COMPRESSIONS[compression])
        w.coord_in("/", "gimbal_angle")
        w.coord_in("/", "cmg")
        if "frequency_hz" in d:
            w.coord_in("/", "frequency")
        if POINT_KEY in d:
            w.coord_in("/", "point")
        if SPEED_KEY in d:
            w.coord_in("speed_sweep", "speed")
        if "envelope/angle_deg" in d:
            w.coord_in("envelope", "angle")  # the grid of every CMG (envelope/configurations index it)
        for name, arr in d.items():
            if name not in COORD_KEYS:
                w.var(VARS[name], arr)

    return atomic_h5(path, fill, image_hook)


def read_results(path: str | Path) -> CoupleResults:
    """Read a results file (one CMG or a cluster), checking its schema; coordinates come back under their
    `COORD_KEYS` keys, label datasets as ``str`` arrays."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"results file '{path}' does not exist; make it with: python -m pipelines.couple")
    from common.outputs import OutputError, check_member

    try:
        check_member(path)
        f = h5py.File(path, "r")
    except OutputError as exc:
        raise ValueError(str(exc)) from None
    except OSError as exc:
        raise ValueError(f"results file '{path}' is damaged or truncated ({exc}); rerun python -m pipelines.couple") from None
    try:
        return _read(f, path)
    except (OSError, RuntimeError, KeyError) as exc:
        raise ValueError(f"results file '{path}' is damaged or incomplete ({exc}); rerun python -m pipelines.couple") from None
    finally:
        f.close()


_LABELS = ("cmg/mount", "response_point/kind", "harmonics/source", "harmonics/label")


def _read(f: h5py.File, path: Path) -> CoupleResults:
    with f:
        if f.attrs.get("schema") != SCHEMA or int(f.attrs.get("schema_version", -1)) != SCHEMA_VERSION:
            raise ValueError(f"'{path}' is not a {SCHEMA} v{SCHEMA_VERSION} file; rerun python -m pipelines.couple")
        d: dict[str, np.ndarray] = {}
        for key, v in VARS.items():
            if v.path in f:
                d[key] = np.array(labels(f[v.path])) if key in _LABELS else f[v.path][()]
        d["gimbal_angle_deg"] = f["gimbal_angle"][()]
        d["cmg/name"] = np.array(labels(f["cmg"]))
        if "frequency" in f:
            d["frequency_hz"] = f["frequency"][()]
        if "point" in f:
            d[POINT_KEY] = np.array(labels(f["point"]))
        if "speed_sweep/speed" in f:
            d[SPEED_KEY] = f["speed_sweep/speed"][()]
        if "envelope/angle" in f:
            d["envelope/angle_deg"] = d["angle_sweep/angle_deg"] = f["envelope/angle"][()]
        return CoupleResults(d, {k: text(v) for k, v in f.attrs.items()})

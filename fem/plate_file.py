"""The plate HDF5 file: the contract between ``build_plate`` and the coupling step.

Schema ``cmgplate.plate`` version 3 (layout in ``docs/files.md``): every group
opens with xarray (``xr.open_dataset(path, engine="h5netcdf", group=g)``),
named dimensions with coordinates, ``units`` on every variable (``common.h5layout``).
``write_plate`` writes atomically (temporary file in the same folder, then
``os.replace``); ``read_plate`` checks the schema name and version and raises
``PlateFileError`` with a clear message on a foreign, damaged or newer file.
"""

from __future__ import annotations

import hashlib
import io
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

from common.dofs import DOF_UNITS
from common.files import atomic_h5
from common.h5layout import Coord, LayoutWriter, Var, strings, text
from common.h5layout import labels as read_labels
from common.quantities import LOAD_UNITS, RECEPTANCE_UNITS
from common.version import software_version

from . import plate_file_checks as checks
from .frf import Damping, modal_frf
from .response_points import ResponsePointData, read_group, write_group

SCHEMA = "cmgplate.plate"
SCHEMA_VERSION = 3

FIELDS = ("u", "v", "w", "rx", "ry")
LAYER_PROPERTIES = ("thickness", "E1", "E2", "nu12", "G12", "G13", "G23", "rho", "angle")
LAYER_UNITS = ("m", "Pa", "Pa", "1", "Pa", "Pa", "Pa", "kg/m^3", "rad")
IN_PLANE = ("xx", "yy", "xy")
SHEAR = ("xz", "yz")

# Dimension coordinates (name, units, description, component units); the values come from the build.
COORDS = {
    "node": Coord("node", "", "mesh node number (0-based, as in mesh/elements)"),
    "xy": Coord("xy", "", "in-plane axis of the plate, plate axes"),
    "element": Coord("element", "", "element number (0-based)"),
    "element_node": Coord("element_node", "", "Q9 local node: 4 corners, 4 midsides, centre (scikit-fem ElementQuad2 order)"),
    "facet_end": Coord("facet_end", "", "end node of a boundary facet (corner nodes)"),
    "resultant": Coord("resultant", "", "in-plane stress resultant component (N or M)"),
    "strain": Coord("strain", "", "in-plane strain (membrane) or curvature component"),
    "shear_resultant": Coord("shear_resultant", "", "transverse shear force component Q"),
    "shear_strain": Coord("shear_strain", "", "transverse shear strain component gamma"),
    "layer": Coord("layer", "", "layer number, bottom (z = -h/2) to top (z = +h/2)"),
    "layer_property": Coord("layer_property", "", "layer material and geometry property", LAYER_UNITS),
    "mount": Coord("mount", "", "mount name (DOF labels name+UX ... name+RZ)"),
    "point_axis": Coord("point_axis", "", "axis of a point's coordinates, plate axes"),
    "mode": Coord("mode", "", "mode number (1-based, ascending frequency)"),
    "field": Coord("field", "", "nodal field of the mass-normalized mode shape",
                   ("m kg^-1/2",) * 3 + ("rad kg^-1/2",) * 2),
    "frequency": Coord("frequency", "Hz", "FRF frequency"),
    "cb_mode": Coord("cb_mode", "", "fixed-interface (Craig-Bampton) mode number (1-based)"),
}


def dof_coord(name: str, description: str, units: tuple[str, ...]) -> Coord:
    """A coordinate of mount DOF labels ``point+DIR`` with one unit per DOF."""
    return Coord(name, "", description, units)


# The plate file's data variables (path, dimensions, units, description). Add a row to add a dataset.
VARS = {
    "mesh/nodes": Var("mesh/nodes", ("node", "xy"), "m", "Q9 node coordinates on the mid-plane (z = 0)"),
    "mesh/elements": Var("mesh/elements", ("element", "element_node"), "", "Q9 connectivity (node numbers)"),
    "laminate/A": Var("laminate/A", ("resultant", "strain"), "N/m", "membrane stiffness: N = A eps + B kappa"),
    "laminate/B": Var("laminate/B", ("resultant", "strain"), "N", "membrane-bending coupling (zero for a symmetric stack)"),
    "laminate/D": Var("laminate/D", ("resultant", "strain"), "N m", "bending stiffness: M = B eps + D kappa"),
    "laminate/As": Var("laminate/As", ("shear_resultant", "shear_strain"), "N/m", "transverse shear stiffness: Q = A_s gamma"),
    "laminate/layers": Var("laminate/layers", ("layer", "layer_property"), "see the layer_property coordinate's component_units",
                           "layer properties, bottom to top (angle: ply angle of material axis 1 from x)"),
    "mounts/reference_points": Var("mounts/reference_points", ("mount", "point_axis"), "m",
                                   "mount reference point (footprint centre on the top surface, z = +h/2)"),
    "mounts/size": Var("mounts/size", ("mount",), "m", "footprint size: side of a square or diameter of a circle"),
    "mounts/shape": Var("mounts/shape", ("mount",), "", "footprint shape: square, circle or node (single mesh node)"),
    "mounts/node_mesh_size": Var("mounts/node_mesh_size", ("mount",), "m",
                                 "mesh size at the tied node of a node mount (mean sqrt of the areas of the elements "
                                 "meeting there; the compliance of a point mount grows like ln(1/h)); 0 for footprints"),
    "modes/natural_frequency": Var("modes/natural_frequency", ("mode",), "Hz", "undamped natural frequency"),
    "modes/modal_mass": Var("modes/modal_mass", ("mode",), "kg", "modal mass (mass-normalized shapes: 1)"),
    "modes/shapes": Var("modes/shapes", ("node", "field", "mode"), "m kg^-1/2 (u, v, w), rad kg^-1/2 (rx, ry)",
                        "mass-normalized nodal mode shapes"),
    "modes/kind": Var("modes/kind", ("mode",), "", "mode type: rigid (rigid-body, 0 Hz), bending or in-plane "
                      "(in-plane share of the strain energy > 0.5)"),
    "modes/membrane_energy_fraction": Var("modes/membrane_energy_fraction", ("mode",), "1",
                                          "share of the mode's strain energy in the in-plane (u, v) field"),
    "modes/mount_shapes": Var("modes/mount_shapes", ("dof", "mode"), "m kg^-1/2 (UX, UY, UZ), rad kg^-1/2 (RX, RY, RZ)",
                              "mass-normalized mode shapes at the mount reference DOFs"),
    "frf/H": Var("frf/H", ("frequency", "output", "input"), RECEPTANCE_UNITS,
                 "receptance H[frequency, output, input] at the mount reference DOFs: modal superposition + residual terms",
                 {"method": "modal+residual"}),
    "frf/static_receptance": Var("frf/static_receptance", ("output", "input"), RECEPTANCE_UNITS,
                                 "static receptance K^-1 at the mount DOFs"),
    "frf/elastic_flexibility": Var("frf/elastic_flexibility", ("output", "input"), RECEPTANCE_UNITS,
                                   "free plate (it has no static receptance): inertia-relief flexibility at the mount "
                                   "DOFs, the sum over all flexible modes of phi phi^T / w^2"),
    "frf/residual_flexibility": Var("frf/residual_flexibility", ("output", "input"), RECEPTANCE_UNITS,
                                    "static flexibility of the truncated modes at the mount DOFs (G_res)"),
    "frf/residual_inertia": Var("frf/residual_inertia", ("output", "input"),
                                "m s^2/N, m s^2/(N m), rad s^2/N or rad s^2/(N m) (receptance x s^2)",
                                "first inertia correction of the truncated modes (G_res2): H = sum_modes + G_res + w^2 G_res2 "
                                "(scaled by 1/(1+i eta), 1/(1+i eta)^2 for loss_factor)"),
    "craig_bampton/K_bb": Var("craig_bampton/K_bb", ("interface_row", "interface_col"),
                              "N/m, N/rad, N m/m or N m/rad: the row's load unit per the column's DOF unit",
                              "static stiffness at the interface (mount) DOFs, the inverse of the static receptance"),
    "craig_bampton/M_bb": Var("craig_bampton/M_bb", ("interface_row", "interface_col"), "kg, kg m or kg m^2",
                              "interface mass matrix"),
    "craig_bampton/M_bq": Var("craig_bampton/M_bq", ("interface_row", "cb_mode"), "kg^1/2 (UX, UY, UZ rows), kg^1/2 m (RX, RY, RZ rows)",
                              "interface-to-fixed-interface-mode mass coupling"),
    "craig_bampton/omega_q": Var("craig_bampton/omega_q", ("cb_mode",), "rad/s", "fixed-interface natural frequencies"),
}


class PlateFileError(ValueError):
    """The file is not a readable plate file of a supported schema version."""


def write_plate(path: str | Path, build) -> Path:
    """Write a ``fem.build.PlateBuild`` to ``path`` (atomic), layout ``VARS``/``COORDS`` (docs/files.md)."""
    model = build.model
    lam = model.laminate.summary()
    labels = list(build.labels)
    fps = model.footprints[: len(labels) // 6]  # then the response points
    boundary = list(model.mount_labels)  # Craig-Bampton interface: mounts, then response points
    n_modes = len(build.modes)
    cb = build.craig_bampton
    values = {
        "node": np.arange(len(model.nodes)), "xy": ["x", "y"],
        "element": np.arange(model.basis.element_dofs.shape[1]), "element_node": np.arange(9), "facet_end": [0, 1],
        "resultant": IN_PLANE, "strain": IN_PLANE, "shear_resultant": SHEAR, "shear_strain": SHEAR,
        "layer": np.arange(len(model.laminate.layers)), "layer_property": LAYER_PROPERTIES,
        "mount": [fp.name for fp in fps], "point_axis": ["x", "y", "z"],
        "mode": np.arange(1, n_modes + 1), "field": FIELDS,
        "frequency": build.frequency_hz, "cb_mode": np.arange(1, (len(cb.omega_q) if cb is not None else 0) + 1),
    }
    data = {
        "mesh/nodes": model.nodes,
        "mesh/elements": model.basis.element_dofs.T.astype(np.int64),
        "laminate/A": lam["A_N_per_m"], "laminate/B": lam["B_N"], "laminate/D": lam["D_N_m"], "laminate/As": lam["As_N_per_m"],
        "laminate/layers": np.array([[getattr(ly, k) for k in LAYER_PROPERTIES] for ly in model.laminate.layers]),
        "mounts/reference_points": np.array([[*fp.center, 0.5 * model.laminate.thickness] for fp in fps]).reshape(-1, 3),
        "mounts/size": np.array([fp.size for fp in fps], dtype=float),
        "mounts/shape": [fp.shape for fp in fps],
        "mounts/node_mesh_size": np.array([build.node_mesh_size.get(fp.name, 0.0) for fp in fps], dtype=float),
        "modes/natural_frequency": build.modes.frequency_hz,
        "modes/modal_mass": np.ones(n_modes),
        "modes/shapes": model.expand(build.modes.shapes),  # [N, 5, n]
        "modes/kind": build.mode_kind,
        "modes/membrane_energy_fraction": build.membrane_fraction,
        "modes/mount_shapes": build.mount_shapes,
        "frf/H": build.H,
        "frf/static_receptance": build.static_receptance,  # None for a free plate
        "frf/elastic_flexibility": build.elastic_flexibility if build.free else None,
        "frf/residual_flexibility": build.residual,
        "frf/residual_inertia": build.residual2,
        **({"craig_bampton/K_bb": cb.K_bb, "craig_bampton/M_bb": cb.M_bb, "craig_bampton/M_bq": cb.M_bq,
            "craig_bampton/omega_q": cb.omega_q} if cb is not None else {}),
    }
    # DOF-label coordinates: one unit per DOF, depending on what the dimension indexes
    dof_coords = {
        "mounts": dof_coord("dof", "mount reference DOF", DOF_UNITS * len(fps)),
        "modes": dof_coord("dof", "mount reference DOF (mass-normalized shape)",
                           tuple(u + " kg^-1/2" for u in DOF_UNITS) * len(fps)),
    }

    def fill(f: h5py.File) -> None:
        f.attrs["schema"] = SCHEMA
        f.attrs["schema_version"] = SCHEMA_VERSION
        f.attrs["software_version"] = software_version()
        f.attrs["config_toml"] = build.config.to_toml()
        f.attrs["config_sha256"] = build.config.digest()
        f.attrs["units"] = "SI: m, kg, s, N, rad; every variable and coordinate has a units attribute"
        f.attrs["dof_order"] = "[ux, uy, uz, rx, ry, rz] per mount reference point; nodal fields [u, v, w, rx, ry]"
        f.attrs["harmonic_convention"] = "x(t) = Re{X exp(i w t)}; H = X / F; H[frequency, output, input]"
        w = LayoutWriter(f, {k: (c, np.asarray(values[k])) for k, c in COORDS.items()})
        w.add_coord(dof_coord("output", "response DOF (displacement or rotation)", DOF_UNITS * len(fps)), labels)
        w.add_coord(dof_coord("input", "DOF loaded (force or moment)", LOAD_UNITS * len(fps)), labels)
        nb = len(boundary) // 6
        w.add_coord(dof_coord("interface_row", "interface DOF (mounts, then response points), matrix row",
                              DOF_UNITS * nb), boundary)
        w.add_coord(dof_coord("interface_col", "interface DOF (mounts, then response points), matrix column",
                              DOF_UNITS * nb), boundary)
        f.attrs["free"] = bool(build.free)
        f.attrs["rigid_body_modes"] = int(build.n_rigid)
        f.attrs["has_mounts"] = bool(build.has_mounts)
        f.attrs["notes"] = strings(build.notes)
        for path, spec in VARS.items():
            if data.get(path) is None:  # free plate: no static receptance; modes only: no mount arrays
                continue
            group = path.partition("/")[0]
            if group in ("mounts", "modes"):
                w.add_coord(dof_coords[group], labels)
            w.var(spec, data[path])
        if build.free and "frf" in f:
            f["frf/frequency"].attrs["note"] = "0 Hz omitted: a plate with rigid-body freedom has no static receptance"
        mesh = f["mesh"]
        mesh.attrs["boundary_names"] = strings(sorted(model.edges))
        for name, cond in model.edges.items():
            facets = model.mesh.facets[:, model.mesh.boundaries[name]].T.astype(np.int64)
            w.add_coord(Coord(f"{name}_facet", "", f"facet of boundary '{name}'"), np.arange(len(facets)))
            w.var(Var(f"mesh/boundaries/{name}", (f"{name}_facet", "facet_end"), "",
                           f"corner-node pairs of the facets of boundary '{name}'", {"condition": cond}), facets)
        for k, nodes in enumerate(model.reduction.mount_nodes[: len(fps)]):
            dim = f"footprint_node_{k}"
            w.add_coord(Coord(dim, "", f"node tied to mount {fps[k].name}"), np.arange(len(nodes)))
            w.var(Var(f"mounts/footprint_nodes_{k}", (dim,), "", f"mesh nodes tied to the reference point of mount {fps[k].name}"),
                  nodes.astype(np.int64))
        f["mounts"].attrs["names"] = strings([fp.name for fp in fps])  # also the mount coordinate
        f["mounts"].attrs["shapes"] = strings([fp.shape for fp in fps])
        g = f["laminate"]
        for key in ("thickness_m", "shear_model", "I0_kg_per_m2", "I1_kg_per_m", "I2_kg"):
            g.attrs[key] = lam[key]
        g.attrs["total_mass_kg"] = model.total_mass()
        g.attrs["area_m2"] = model.area()
        f["modes"].attrs["selection_rule"] = (
            f"all modes below {build.config.cutoff_hz():g} Hz (modes.cutoff_factor x frequency.stop_hz), "
            f"at least {build.config.modes.min_modes}"
        )
        g = f.require_group("damping")
        g.attrs["model"] = build.damping.model
        g.attrs["value"] = build.damping.value
        g.attrs["description"] = "modal_ratio: viscous ratio zeta on every retained mode; loss_factor: structural K(1 + i eta)"
        if cb is not None:
            f["craig_bampton"].attrs["description"] = (
                "coordinates [u_b (mount DOFs), q (fixed-interface modes)]: M = [[M_bb, M_bq], [M_bq^T, I]], "
                "K = [[K_bb, 0], [0, diag(omega_q^2)]]"
            )
        write_group(w, build.response, model.laminate.thickness, labels)
        f.attrs["content_sha256"] = checks.content_digest(f, written=w.written)
        f.attrs["content_sha256_covers"] = "config_sha256, software_version and every dataset (name, dtype, shape, bytes)"

    return atomic_h5(path, fill)


@dataclass
class PlateData:
    """A plate file in memory (SI units). FRF arrays are [frequency, out, in]; mode shapes are
    DOF-first, column k = mode k (``mount_shapes`` [6M, n], as ``fem.modal.Modes.shapes``)."""

    path: Path
    schema_version: int
    software_version: str
    config_toml: str
    config_sha256: str
    dof_labels: list[str]  # [] for a plate without mounts
    frequency_hz: np.ndarray | None
    H: np.ndarray | None
    modal_frequency_hz: np.ndarray
    mount_shapes: np.ndarray | None  # [6M, n_modes]
    static_receptance: np.ndarray | None  # None for a free plate
    residual_flexibility: np.ndarray | None
    residual_inertia: np.ndarray | None
    damping: Damping
    reference_points: np.ndarray
    thickness: float
    total_mass: float
    cb_K_bb: np.ndarray | None
    cb_M_bb: np.ndarray | None
    cb_M_bq: np.ndarray | None
    cb_omega_q: np.ndarray | None
    response_points: ResponsePointData | None = None
    file_sha256: str = ""  # SHA-256 of the file bytes that were read
    content_sha256: str = ""  # configuration + software version + arrays (same for identical builds)
    free: bool = False
    rigid_body_modes: int = 0
    mode_kind: list[str] = field(default_factory=list)

    @property
    def has_mounts(self) -> bool:
        return bool(self.dof_labels)

    def receptance(self, frequency_hz: np.ndarray) -> np.ndarray:
        """Mount receptance at any frequencies (Hz), [F, 6M, 6M], from the stored modes + residual.

        A free plate has no receptance at 0 Hz (its rigid-body modes): 0 Hz raises ``ValueError``.
        """
        if not self.has_mounts:
            raise ValueError(f"plate file '{self.path}' has no mounts (built with mounts = []): it holds modes only")
        w = 2 * np.pi * np.asarray(frequency_hz, dtype=float)
        return modal_frf(
            w, 2 * np.pi * self.modal_frequency_hz, self.mount_shapes, self.damping,
            self.residual_flexibility, self.residual_inertia,
        )


def read_plate(path: str | Path) -> PlateData:
    """Read a plate file written by ``write_plate`` and check it (``fem.plate_file_checks``).

    The file is read once into memory, so ``file_sha256`` is the hash of exactly what was read.
    """
    from common.outputs import OutputError, check_member
    from common.resources import MemoryBudgetError, require

    path = Path(path)
    if not path.is_file():
        raise PlateFileError(f"plate file '{path}' does not exist; build it with: python -m pipelines.build_plate --out {path}")
    try:
        require(path.stat().st_size, f"reading plate file '{path}'", "use a smaller plate file")
        raw = path.read_bytes()
        sha = hashlib.sha256(raw).hexdigest()
        check_member(path, sha)
        f = h5py.File(io.BytesIO(raw), "r")
    except (OutputError, MemoryBudgetError) as exc:
        raise PlateFileError(str(exc)) from None
    except OSError as exc:
        raise PlateFileError(f"'{path}' is not an HDF5 file ({exc})") from exc
    try:
        with f:
            data = _read(f, path)
        data.file_sha256 = sha
        checks.check_arrays(data)
    except PlateFileError:
        raise
    except ValueError as exc:  # the checks name the item
        raise PlateFileError(str(exc)) from None
    except (OSError, RuntimeError, TypeError) as exc:
        raise PlateFileError(f"plate file '{path}' is damaged ({exc}); rebuild it with: python -m pipelines.build_plate") from None
    return data


def _read(f: h5py.File, path: Path) -> PlateData:
    from common.resources import require

    schema = f.attrs.get("schema")
    if schema != SCHEMA:
        raise PlateFileError(f"'{path}' is not a plate file (schema attribute {schema!r}, expected '{SCHEMA}')")
    version = checks.schema_version(f.attrs.get("schema_version", -1), path)
    if version != SCHEMA_VERSION:
        newer = version > SCHEMA_VERSION
        raise PlateFileError(
            f"'{path}' has plate schema version {version}; this software reads version {SCHEMA_VERSION}"
            + (" (the file is from a newer release)" if newer else
               " (older layout; its configuration is in the file's config_toml attribute)")
            + f". Rebuild it with: python -m pipelines.build_plate --out {path}"
            + (" --config CONFIG.toml (the configuration it was built from)" if not newer else "")
        )
    ds = checks.datasets(f, path)
    require(checks.declared_bytes(ds), f"plate file '{path}' (its declared array sizes)", "the file is not plausible")
    content = checks.content_digest(f, ds)
    checks.content_identity(f.attrs.get("content_sha256"), content, path)
    mounted = bool(f.attrs.get("has_mounts", True))

    def opt(name: str):  # absent from a modes-only plate (no mounts)
        return f[name][()] if mounted else None

    try:
        return PlateData(
            path=path,
            schema_version=version,
            software_version=text(f.attrs["software_version"]),
            config_toml=text(f.attrs["config_toml"]),
            config_sha256=text(f.attrs["config_sha256"]),
            dof_labels=read_labels(f["frf/output"]) if mounted else [],
            frequency_hz=opt("frf/frequency"),
            H=opt("frf/H"),
            modal_frequency_hz=f["modes/natural_frequency"][()],
            mount_shapes=opt("modes/mount_shapes"),
            static_receptance=f["frf/static_receptance"][()] if "frf/static_receptance" in f else None,
            residual_flexibility=opt("frf/residual_flexibility"),
            residual_inertia=opt("frf/residual_inertia"),
            damping=Damping(text(f["damping"].attrs["model"]), float(f["damping"].attrs["value"])),
            reference_points=f["mounts/reference_points"][()],
            thickness=float(f["laminate"].attrs["thickness_m"]),
            total_mass=float(f["laminate"].attrs["total_mass_kg"]),
            cb_K_bb=opt("craig_bampton/K_bb"),
            cb_M_bb=opt("craig_bampton/M_bb"),
            cb_M_bq=opt("craig_bampton/M_bq"),
            cb_omega_q=opt("craig_bampton/omega_q"),
            response_points=read_group(f),
            content_sha256=content,
            free=bool(f.attrs.get("free", False)),
            rigid_body_modes=int(f.attrs.get("rigid_body_modes", 0)),
            mode_kind=[text(k) for k in f["modes/kind"][()]] if "modes/kind" in f else [],
        )
    except KeyError as exc:
        raise PlateFileError(f"'{path}' is damaged or incomplete: missing {exc}") from exc

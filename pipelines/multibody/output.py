"""``validation.h5`` (schema ``cmgplate.validation`` v2), the CSV table and the printed summary.

validation.h5 layout (docs/files.md; every group opens with
``xr.open_dataset(path, engine="h5netcdf", group=g)``; plate axes; complex
amplitudes at the spin frequency, ``x(t) = Re{X e^{i W t}}``; loads by the CMG
on the plate/base at the mount reference point):

- root: coordinate ``gimbal_angle [T]`` (degree); attributes: schema,
  settings, CMG parameters (TOML), plate and results file identities, Exudyn
  version, wall times;
- for each quantity ``flexible/reaction_load``, ``flexible/mount_accel``,
  ``rigid/reaction_load`` a group with dimensions ``(gimbal_angle, load)`` or
  ``(gimbal_angle, acceleration)``: ``multibody``, ``dsm`` (complex),
  ``complex_error``, ``amplitude_error``, ``group_error`` (relative, see
  :mod:`.compare`), ``significant`` (1 = assessed, int8);
- ``diagnostics`` [T]: per-angle checks (``DIAGNOSTICS``): ``spin_rate_deviation``
  (max |spin - W| / W over the record), ``joint_vs_superelement_load`` (joint
  reaction vs the superelement's own equations),
  ``results_vs_direct_solve_<case>_<quantity>`` (results.h5 vs
  :mod:`.reference`), ``wall_s_flexible``, ``wall_s_rigid`` (integration wall
  time per run).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from common.files import atomic_h5, atomic_write, write_root_attrs
from common.h5layout import Coord, LayoutWriter, Var

from . import ACCEL_LABELS, ACCEL_UNITS, LOAD_LABELS, LOAD_UNITS
from .compare import ACCEPTANCE, Comparison

__all__ = ["ValidationResults", "QUANTITIES", "DIAGNOSTICS", "write_validation_h5", "write_csv", "summary_text"]

SCHEMA = "cmgplate.validation"
SCHEMA_VERSION = 2

# quantity key -> (component labels, units, description)
QUANTITIES: dict[str, tuple[tuple[str, ...], tuple[str, ...], str]] = {
    "flexible/reaction_load": (LOAD_LABELS, LOAD_UNITS, "load by the CMG on the flexible plate"),
    "flexible/mount_accel": (ACCEL_LABELS, ACCEL_UNITS, "mount acceleration on the flexible plate"),
    "rigid/reaction_load": (LOAD_LABELS, LOAD_UNITS, "load by the CMG on the rigid base (blocked load)"),
}
_DIMENSION = {"flexible/reaction_load": "load", "flexible/mount_accel": "acceleration", "rigid/reaction_load": "load"}
_UNITS_TEXT = {
    "load": "N (Fx, Fy, Fz), N m (Mx, My, Mz)",
    "acceleration": "m/s^2 (ax, ay, az), rad/s^2 (alpha_x, alpha_y, alpha_z)",
}
COORDS = {
    "gimbal_angle": Coord("gimbal_angle", "degree", "gimbal angle theta: rotation of frame g about the gimbal axis y0"),
    "load": Coord("load", "", "load applied by the CMG on the plate / rigid base, plate axes, moments about the mount "
                  "reference point", LOAD_UNITS),
    "acceleration": Coord("acceleration", "", "acceleration of the mount reference point, plate axes", ACCEL_UNITS),
}
# comparison arrays of each quantity group: name -> (units, description); "" units = those of the quantity
COMPARISON = {
    "multibody": ("", "spin-frequency harmonic of the multibody simulation (Hann-windowed DFT)"),
    "dsm": ("", "the frequency-domain DSM result (results.h5)"),
    "complex_error": ("1", "|multibody - dsm| / |dsm|"),
    "amplitude_error": ("1", "(|multibody| - |dsm|) / |dsm|"),
    "group_error": ("1", "|multibody - dsm| / largest |dsm| of the component's group of three"),
    "significant": ("1", "1 where the component is at least 1 % of its group's largest at that angle (assessed), else 0"),
}
# per-angle diagnostics: name -> (units, description)
DIAGNOSTICS: dict[str, tuple[str, str]] = {
    "spin_rate_deviation": ("1", "max |spin rate - W| / W over the record"),
    "joint_vs_superelement_load": ("1", "joint reaction vs the load from the superelement's own equations, relative"),
    "wall_s_flexible": ("s", "integration wall time of the flexible-plate run"),
    "wall_s_rigid": ("s", "integration wall time of the rigid-base run"),
    **{f"results_vs_direct_solve_{k.replace('/', '_')}": ("1", f"results.h5 vs the direct frequency-domain solve, {k}, "
                                                         "relative to the largest component")
       for k in QUANTITIES},
}


@dataclass
class ValidationResults:
    """Everything the validation reports. comparisons: keys of QUANTITIES;
    diagnostics: name (a key of DIAGNOSTICS) -> [T] array; attrs: provenance (str or float)."""

    gimbal_angle_deg: NDArray[np.float64]
    spin_speed_rpm: float
    comparisons: dict[str, Comparison]
    diagnostics: dict[str, NDArray[np.float64]] = field(default_factory=dict)
    attrs: dict[str, str | float] = field(default_factory=dict)

    def passed(self) -> bool:
        return all(c.passed() for c in self.comparisons.values())


def write_validation_h5(path: str | Path, res: ValidationResults) -> Path:
    """Atomic write of validation.h5 (layout in the module docstring)."""
    unknown = sorted(set(res.diagnostics) - set(DIAGNOSTICS))
    if unknown:
        raise KeyError(f"diagnostics without a layout entry in pipelines.multibody.output.DIAGNOSTICS: {unknown}")
    values = {"gimbal_angle": res.gimbal_angle_deg, "load": LOAD_LABELS, "acceleration": ACCEL_LABELS}

    def fill(f) -> None:
        write_root_attrs(f, SCHEMA, SCHEMA_VERSION, {
            "spin_speed_rpm": res.spin_speed_rpm,
            "acceptance_relative_error": ACCEPTANCE,
            "harmonic_convention": "x(t) = Re{X exp(i W t)}, t = 0 when the flywheel frame = gimbal frame",
            "frames": "plate axes; loads by the CMG on the plate/base, moments about the mount reference point",
            **res.attrs,
        })
        w = LayoutWriter(f, {k: (c, np.asarray(values[k])) for k, c in COORDS.items()})
        w.coord_in("/", "gimbal_angle")
        for key, comp in res.comparisons.items():
            dim = _DIMENSION[key]
            for name, (units, desc) in COMPARISON.items():
                w.var(Var(f"{key}/{name}", ("gimbal_angle", dim), units or _UNITS_TEXT[dim], desc),
                      getattr(comp, name))
            f[key].attrs["description"] = QUANTITIES[key][2]
        for name, arr in res.diagnostics.items():
            units, desc = DIAGNOSTICS[name]
            w.var(Var(f"diagnostics/{name}", ("gimbal_angle",), units, desc), np.asarray(arr))

    return atomic_h5(path, fill)


def csv_rows(res: ValidationResults) -> list[list[str]]:
    """Header + one row per (case, angle, component)."""
    rows = [["case", "gimbal_angle_deg", "component", "unit", "multibody_amplitude", "dsm_amplitude",
             "multibody_phase_deg", "dsm_phase_deg", "amplitude_error", "complex_error", "significant"]]
    for key, comp in res.comparisons.items():
        labels, units, _ = QUANTITIES[key]
        for i, th in enumerate(res.gimbal_angle_deg):
            for j, lab in enumerate(labels):
                mb, ref = comp.multibody[i, j], comp.dsm[i, j]
                rows.append([key, f"{th:g}", lab, units[j], f"{abs(mb):.9e}", f"{abs(ref):.9e}",
                             f"{np.degrees(np.angle(mb)):.5f}", f"{np.degrees(np.angle(ref)):.5f}",
                             f"{comp.amplitude_error[i, j]:.6e}", f"{comp.complex_error[i, j]:.6e}",
                             str(bool(comp.significant[i, j]))])
    return rows


def write_csv(path: str | Path, res: ValidationResults) -> Path:
    """Atomic write of the per angle/component table."""

    def write(tmp: str) -> None:
        with open(tmp, "w", newline="", encoding="utf-8") as fh:
            csv.writer(fh).writerows(csv_rows(res))

    return atomic_write(path, write)


def _pct(x: float) -> str:
    if not np.isfinite(x):
        return "   n/a"
    return f"{100 * x:6.3f}" if x < 10 else "  >999"


def summary_text(res: ValidationResults) -> str:
    """Table 6 style: mount accelerations per angle (DSM, multibody, error %), then max errors."""
    lines = []
    acc = res.comparisons.get("flexible/mount_accel")
    if acc is not None:
        for half, title in ((slice(0, 3), "translational"), (slice(3, 6), "angular")):
            labs = ACCEL_LABELS[half]
            unit = ACCEL_UNITS[half][0]
            lines.append(f"Table 6: mount {title} acceleration amplitude at {res.spin_speed_rpm / 60:g} Hz [{unit}], "
                         "DSM | multibody | error % (complex; * = below 1 % of the largest, not assessed)")
            lines.append("theta  " + "".join(f"{lab:>36s}" for lab in labs))
            for i, th in enumerate(res.gimbal_angle_deg):
                cells = []
                for j in range(half.start, half.stop):
                    mark = " " if acc.significant[i, j] else "*"
                    cells.append(f"{abs(acc.dsm[i, j]):11.4e} {abs(acc.multibody[i, j]):11.4e} "
                                 f"{_pct(acc.complex_error[i, j])}{mark}")
                lines.append(f"{th:5g}  " + "".join(f"{c:>36s}" for c in cells))
            lines.append("")
    lines.append("max relative error over the gimbal angles (significant components), % complex / % amplitude:")
    for key, comp in res.comparisons.items():
        labels = QUANTITIES[key][0]
        sig_amp = np.where(comp.significant, np.abs(comp.amplitude_error), -np.inf).max(axis=0)
        cells = [f"{lab} {_pct(e)} / {_pct(a if np.isfinite(a) else np.nan)}"
                 for lab, e, a in zip(labels, comp.max_error(), sig_amp)]
        i, j, e = comp.worst()
        lines.append(f"  {key:<24s} " + "  ".join(cells))
        lines.append(f"  {'':<24s} worst: {labels[j]} at {res.gimbal_angle_deg[i]:g} deg, {100 * e:.3f} %  "
                     f"-> {'PASS' if comp.passed() else 'FAIL'} (< {100 * ACCEPTANCE:g} %)")
    return "\n".join(lines)

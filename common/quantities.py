"""Names and units of the 6-component quantities the jobs report (one home for every table, file and plot).

Components follow the DOF order ``[UX, UY, UZ, RX, RY, RZ]``:

- loads ``[Fx, Fy, Fz, Mx, My, Mz]`` in N and N m;
- accelerations ``[ax, ay, az, alpha_x, alpha_y, alpha_z]`` in m/s^2 and rad/s^2;
- transfer inputs: a unit load in gimbal-frame components ``[Fx_g, ..., Mz_g]``.
"""

from __future__ import annotations

from collections.abc import Sequence

LOAD_LABELS: tuple[str, ...] = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")
LOAD_UNITS: tuple[str, ...] = ("N", "N", "N", "N m", "N m", "N m")
ACCEL_LABELS: tuple[str, ...] = ("ax", "ay", "az", "alpha_x", "alpha_y", "alpha_z")
ACCEL_UNITS: tuple[str, ...] = ("m/s^2", "m/s^2", "m/s^2", "rad/s^2", "rad/s^2", "rad/s^2")
GIMBAL_INPUT_LABELS: tuple[str, ...] = tuple(f"{c}_g" for c in LOAD_LABELS)
RECEPTANCE_UNITS = "m/N, m/(N m), rad/N or rad/(N m): the output DOF's unit per the input load's unit"

def with_units(labels: Sequence[str], units: Sequence[str]) -> tuple[str, ...]:
    """``("Fx [N]", ...)``: each label followed by its unit in brackets."""
    if len(labels) != len(units):
        raise ValueError(f"with_units: {len(labels)} labels but {len(units)} units")
    return tuple(f"{c} [{u}]" for c, u in zip(labels, units))

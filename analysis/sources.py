"""Disturbance sources of the coupled analysis: the CMG (`CMGSource`).

A CMG is flywheel-gimbal (substructure I, frame g, gyroscopic at its own
spin), gimbal bearings + servo (rotated by the gimbal angle) and bracket
(frame 0), bolted at its foot c2 to a mount of the structure. Its mounting
orientation ``R_0`` [3, 3] gives frame 0 in plate axes (columns: the frame-0
axes in plate components), ``R_0 = R_z(azimuth - 90 deg) R_x(tilt)``: azimuth
90 deg and tilt 0 give ``R_0 = I`` (gimbal axis along plate y), the single-CMG
default. Its imbalance (static and dynamic, phases already including the
source's ``phase``) loads the flywheel at the 1x spin frequency.

A new source type supplies what the solvers use of a source: its parts at a
spin (`analysis.closed_form` condenses them at the foot), its mount and
orientation, and its loads (`imbalance_load`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

import cmg
from common.rotations import block_rotation, rotation_x, rotation_z


def mounting_rotation(azimuth_rad: float, tilt_rad: float) -> np.ndarray:
    """``R_0 = R_z(azimuth - pi/2) R_x(tilt)`` [3, 3]: frame-0 axes (columns) in plate components."""
    return rotation_z(azimuth_rad - 0.5 * math.pi) @ rotation_x(tilt_rad)


@dataclass(frozen=True)
class CMGSource:
    """One CMG on a mount of the structure (SI inside: rad, rad/s).

    ``params`` carry the wheel speed and the imbalance phases (``phase_rad`` already added);
    ``R0`` [3, 3] frame 0 -> plate axes; ``gimbal_angle_rad`` the operating gimbal angle;
    ``unit_load_1x`` [6] complex (frame g, per Omega^2: kg m, kg m^2), when given, the wheel's 1x flywheel
    load in place of the parameters' imbalance (the h = 1 line of its disturbance model)."""

    name: str
    mount: str
    params: cmg.CMGParams
    R0: np.ndarray
    gimbal_angle_rad: float = 0.0
    phase_rad: float = 0.0
    unit_load_1x: np.ndarray | None = None

    @property
    def spin_rad_s(self) -> float:
        return self.params.spin_rad_s

    @property
    def speed_rpm(self) -> float:
        return float(self.params.speed_rpm)

    @property
    def gimbal_axis(self) -> np.ndarray:
        """Unit gimbal axis ``y0`` in plate axes."""
        return self.R0[:, 1]

    @property
    def T0(self) -> np.ndarray:
        """``blockdiag(R_0, R_0)`` [6, 6]: frame-0 6-DOF components to plate axes."""
        return block_rotation(self.R0)

    @property
    def upright(self) -> bool:
        """``R_0 = I`` exactly (frame 0 is the plate axes)."""
        return bool(np.array_equal(self.R0, np.eye(3)))

    def imbalance_load(self, spin_rad_s=None) -> np.ndarray:
        """The 1x load on the flywheel COM (the imbalance, or ``unit_load_1x``), frame g, [6] (own speed) or
        [S, 6] for spins ``spin_rad_s`` [S]."""
        if self.unit_load_1x is None:
            if spin_rad_s is None:
                return cmg.imbalance_load(self.params)
            unit = cmg.imbalance_load(self.params, 1.0)
        else:
            unit = np.asarray(self.unit_load_1x)
            if spin_rad_s is None:
                return unit * self.spin_rad_s**2
        return unit[None, :] * np.asarray(spin_rad_s, dtype=float)[:, None] ** 2  # load ~ W^2


def single_cmg(params: cmg.CMGParams, mount: str, name: str = "cmg", azimuth_deg: float = 90.0,
               tilt_deg: float = 0.0) -> CMGSource:
    """The CMG of ``python -m pipelines.couple``: on ``mount``, gimbal angle 0, phase 0 (``R_0 = I`` by default)."""
    R0 = np.eye(3) if (azimuth_deg == 90.0 and tilt_deg == 0.0) else \
        mounting_rotation(math.radians(azimuth_deg), math.radians(tilt_deg))
    return CMGSource(name, mount, params, R0)

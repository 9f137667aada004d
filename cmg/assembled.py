"""The assembled CMG (flywheel, gimbal, bracket) as one independent model.

Built directly from the physical elements, not from the substructure code: each
bearing is a 3-D point spring at its actual location (flywheel bearings at
+-d_f along zg, gimbal bearings at +-d_g along y0), the servo a torsional spring
about y0, the bodies' inertia tensors rotated into frame 0 and the flywheel
gyroscopic matrix ``-S(I_p W a)`` about its spin axis a = R_y(theta) e_z.
Damping: every spring c = beta k. Same linearization as
:mod:`cmg.flywheel_gimbal` (gimbal-rate and imbalance-coordinate product terms
dropped).

Coordinates (``frame="0"``, the default): every 6-DOF block in frame-0 (plate)
components, small rotation vectors about each body's COM; all three COMs sit at
c1 (the bracket COM, origin of frame 0). ``frame="g"``: the flywheel and gimbal
blocks in frame-g components (as substructure I), the bracket in frame 0
(x_0 = T(theta) x_g per block).

base="rigid": the bracket is bolted at c2 to a rigid base, hence fixed; 12 DOF
[flywheel, gimbal]. base="free": free-free, 18 DOF [flywheel, gimbal,
bracket_c1].
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ._checks import base_kind
from .frames import dof_labels, gimbal_rotation, point_transfer, rotation_y, skew
from .params import CMGParams

__all__ = ["assembled_matrices", "ASSEMBLED_DOFS"]

ASSEMBLED_DOFS: dict[str, tuple[str, ...]] = {
    "rigid": dof_labels("flywheel", "gimbal"),
    "free": dof_labels("flywheel", "gimbal", "bracket_c1"),
}

_FLY, _GIM, _BRK = 0, 1, 2
_ORIGIN = np.zeros(3)  # all body COMs at c1


def _selector(body: int, n_bodies: int = 3) -> NDArray[np.float64]:
    e = np.zeros((6, 6 * n_bodies))
    e[:, 6 * body : 6 * body + 6] = np.eye(6)
    return e


def _point_spring(k3: NDArray, point: NDArray, a: int, b: int) -> NDArray[np.float64]:
    """18x18 stiffness of a translational spring (3x3 tensor k3) at ``point``
    joining body a to body b (relative displacement of the point on a and on b)."""
    rows = point_transfer(point - _ORIGIN)[:3]
    link = rows @ _selector(a) - rows @ _selector(b)
    return link.T @ k3 @ link


def _torsion_spring(k3: NDArray, a: int, b: int) -> NDArray[np.float64]:
    """18x18 stiffness of a torsional spring (3x3 tensor) on the relative rotation a-b."""
    rows = np.hstack([np.zeros((3, 3)), np.eye(3)])
    link = rows @ _selector(a) - rows @ _selector(b)
    return link.T @ k3 @ link


def _rigid_body_mass(mass: float, inertia: NDArray) -> NDArray[np.float64]:
    m = np.zeros((6, 6))
    m[:3, :3] = mass * np.eye(3)
    m[3:, 3:] = inertia
    return m


def assembled_matrices(
    params: CMGParams,
    spin_rad_s: float | None = None,
    theta_rad: float = 0.0,
    base: str = "rigid",
    frame: str = "0",
) -> tuple[NDArray, NDArray, NDArray, NDArray, tuple[str, ...]]:
    """(M, C, G, K, labels) of the whole CMG at spin W [rad/s] and gimbal angle theta [rad].

    M x'' + (C + G) x' + K x = f. base "rigid" -> 12x12 (bracket fixed),
    "free" -> 18x18. frame "0" (all blocks in frame 0) or "g" (flywheel and
    gimbal blocks in frame g, bracket in frame 0). Labels as ASSEMBLED_DOFS.
    """
    base_kind(base)
    if frame not in ("0", "g"):
        raise ValueError(f"frame must be '0' (plate axes) or 'g' (gimbal frame), got {frame!r}")
    w_spin = params.spin_rad_s if spin_rad_s is None else float(spin_rad_s)
    th = float(theta_rad)
    if not (np.isfinite(w_spin) and np.isfinite(th)):
        raise ValueError("spin_rad_s [rad/s] and theta_rad [rad] must be finite")
    r = rotation_y(th)
    ez, ey = np.array([0.0, 0.0, 1.0]), np.array([0.0, 1.0, 0.0])

    fw, gb, br = params.flywheel, params.gimbal, params.bracket
    m = np.zeros((18, 18))
    blocks = [
        _rigid_body_mass(fw.mass, r @ np.diag([fw.inertia_transverse] * 2 + [fw.inertia_polar]) @ r.T),
        _rigid_body_mass(gb.mass, r @ np.diag([gb.inertia_x, gb.inertia_y, gb.inertia_z]) @ r.T),
        _rigid_body_mass(br.mass, np.diag([br.inertia_x, br.inertia_y, br.inertia_z])),
    ]
    for i, blk in enumerate(blocks):
        m[6 * i : 6 * i + 6, 6 * i : 6 * i + 6] = blk

    g = np.zeros((18, 18))
    spin_axis = r @ ez
    g[3:6, 3:6] = -skew(fw.inertia_polar * w_spin * spin_axis)

    k = np.zeros((18, 18))
    fb = params.flywheel_bearings
    k_fb = r @ np.diag([fb.radial_stiffness, fb.radial_stiffness, fb.axial_stiffness]) @ r.T
    for sign in (1.0, -1.0):
        k += _point_spring(k_fb, sign * fb.half_span * spin_axis, _FLY, _GIM)
    gbr = params.gimbal_bearings
    k_gb = np.diag([gbr.radial_stiffness, gbr.axial_stiffness, gbr.radial_stiffness])
    for sign in (1.0, -1.0):
        k += _point_spring(k_gb, sign * gbr.half_span * ey, _GIM, _BRK)
    k += _torsion_spring(params.servo.stiffness * np.outer(ey, ey), _GIM, _BRK)
    c = params.damping_beta * k

    if frame == "g":
        t = gimbal_rotation(th)
        q = np.zeros((18, 18))
        q[:6, :6] = t
        q[6:12, 6:12] = t
        q[12:, 12:] = np.eye(6)
        m, c, g, k = (q.T @ a @ q for a in (m, c, g, k))

    n = 12 if base == "rigid" else 18
    return m[:n, :n], c[:n, :n], g[:n, :n], k[:n, :n], ASSEMBLED_DOFS[base]


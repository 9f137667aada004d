"""Frames and rigid-body kinematics for 6-DOF coordinates [ux, uy, uz, rx, ry, rz].

Frame 0 (bracket, = plate axes by default), frame g (gimbal) rotated about y0 by
the gimbal angle theta. ``gimbal_rotation(theta)`` maps gimbal-frame components
to frame-0 components: ``x_0 = T x_g`` (loads alike, ``f_0 = T f_g``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["skew", "rotation_y", "gimbal_rotation", "point_transfer", "DIRECTIONS", "dof_labels"]

DIRECTIONS: tuple[str, ...] = ("UX", "UY", "UZ", "RX", "RY", "RZ")


def dof_labels(*points: str) -> tuple[str, ...]:
    """Labels "point+DIR" for 6-DOF coordinates at the given points, in order."""
    return tuple(f"{p}+{d}" for p in points for d in DIRECTIONS)


def skew(r: ArrayLike) -> NDArray[np.float64]:
    """Cross-product matrix S(r) with S(r) v = r x v; r [..., 3] -> [..., 3, 3]."""
    r = np.asarray(r, dtype=float)
    if r.shape[-1:] != (3,):
        raise ValueError(f"skew: r must have last dimension 3 (a vector in m), got shape {r.shape}")
    x, y, z = r[..., 0], r[..., 1], r[..., 2]
    o = np.zeros_like(x)
    return np.stack(
        [np.stack([o, -z, y], -1), np.stack([z, o, -x], -1), np.stack([-y, x, o], -1)], -2
    )


def rotation_y(theta_rad: ArrayLike) -> NDArray[np.float64]:
    """R_y(theta) = [[c,0,s],[0,1,0],[-s,0,c]]; theta scalar -> [3,3], [T] -> [T,3,3]."""
    th = np.asarray(theta_rad, dtype=float)
    if not np.all(np.isfinite(th)):
        raise ValueError("theta_rad must be finite (gimbal angle in rad)")
    c, s = np.cos(th), np.sin(th)
    o, i = np.zeros_like(th), np.ones_like(th)
    return np.stack([np.stack([c, o, s], -1), np.stack([o, i, o], -1), np.stack([-s, o, c], -1)], -2)


def gimbal_rotation(theta_rad: ArrayLike) -> NDArray[np.float64]:
    """T(theta) = blockdiag(R_y, R_y) mapping gimbal-frame (g) components of a 6-DOF
    coordinate or load to frame-0 components: ``x_0 = T x_g``, ``x_g = T.T x_0``.

    theta_rad: gimbal angle [rad], scalar -> [6,6], array [T] -> [T,6,6].
    """
    r = rotation_y(theta_rad)
    out = np.zeros(r.shape[:-2] + (6, 6))
    out[..., :3, :3] = r
    out[..., 3:, 3:] = r
    return out


def point_transfer(r: ArrayLike) -> NDArray[np.float64]:
    """Rigid-body point transfer P(r) = [[I, -S(r)], [0, I]] (6x6).

    A point at offset r [m] from reference point c moves as ``u_P = P(r) u_c``;
    a load at P maps to c as ``f_c = P(r).T f_P`` (moments about c).
    """
    out = np.eye(6)
    out[:3, 3:] = -skew(r)
    return out

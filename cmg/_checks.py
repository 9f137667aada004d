"""Input checks shared by the CMG modules (clear errors, never silent inf/NaN)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


def omega_array(omega_rad_s: ArrayLike, name: str = "omega_rad_s") -> NDArray[np.float64]:
    """1-D array of circular frequencies, each finite and > 0 [rad/s].

    0 rad/s is refused: the flywheel spin axis (and, free-free, the whole CMG) is
    a free rigid-body coordinate with no static receptance.
    """
    w = np.atleast_1d(np.asarray(omega_rad_s, dtype=float))
    if w.ndim != 1:
        raise ValueError(f"{name} must be a scalar or 1-D array [rad/s], got shape {w.shape}")
    if not np.all(np.isfinite(w)):
        raise ValueError(f"{name} must be finite [rad/s]")
    if np.any(w <= 0.0):
        raise ValueError(
            f"{name} must be > 0 rad/s: at 0 Hz the free flywheel spin axis (and a free "
            "body) has no static receptance; drop 0 Hz from the grid"
        )
    return w


def spin_array(spin_rad_s: ArrayLike, n: int, name: str = "spin_rad_s") -> NDArray[np.float64]:
    """Spin speed(s) [rad/s] broadcast to length n: a scalar, or an array of length n."""
    s = np.asarray(spin_rad_s, dtype=float)
    if not np.all(np.isfinite(s)):
        raise ValueError(f"{name} must be finite [rad/s]")
    if s.ndim == 0:
        return np.full(n, float(s))
    if s.shape != (n,):
        raise ValueError(
            f"{name} must be a scalar or have the same length as the frequency array "
            f"({n}), got shape {s.shape}"
        )
    return s


def theta_array(theta_rad: ArrayLike) -> tuple[NDArray[np.float64], bool]:
    """(1-D gimbal angles [rad], was_scalar)."""
    th = np.asarray(theta_rad, dtype=float)
    if th.ndim > 1 or not np.all(np.isfinite(th)):
        raise ValueError(f"theta_rad must be a finite scalar or 1-D array [rad], got {th!r}")
    return np.atleast_1d(th), th.ndim == 0


def base_kind(base: str) -> str:
    if base not in ("rigid", "free"):
        raise ValueError(f"base must be 'rigid' (bracket fixed) or 'free' (free-free), got {base!r}")
    return base

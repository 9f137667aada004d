"""What is reported from the responses: point quantities, coherent sums over phases, power.

Point quantities at a response point (plate axes), complex amplitudes:
``[ax, ay, az]`` translational acceleration (m/s^2) and ``[thx, thy, thz]``
angular displacement (rad; pointing jitter, ``|theta| = |alpha| / w^2``).
Sources at one wheel speed excite one spectral line and add as complex
amplitudes with their phases: the given phases give ``|sum_k q_k|``; the worst
case over the relative phases is ``sum_k |q_k|``, reached with
``phi_k = phi_k0 - arg q_k + arg q_0``. A new metric (e.g. a pointing error
of a payload) is a function here over these arrays.
"""

from __future__ import annotations

import numpy as np

QUANTITIES = ("ax", "ay", "az", "thx", "thy", "thz")
UNITS = ("m/s^2", "m/s^2", "m/s^2", "rad", "rad", "rad")
PERCENTILES = (0.0, 50.0, 90.0, 99.0, 100.0)


def point_quantities(point_disp: np.ndarray, omega) -> np.ndarray:
    """``[..., 6]`` displacement (m, rad) -> ``[ax, ay, az, thx, thy, thz]`` (m/s^2, rad) at ``omega`` rad/s
    (a scalar, or broadcast against the leading axes)."""
    q = np.array(point_disp, dtype=complex, copy=True)
    q[..., :3] *= -np.asarray(omega, dtype=float)[..., None] ** 2
    return q


def pointing_jitter(q: np.ndarray) -> np.ndarray:
    """``|theta| = sqrt(|thx|^2 + |thy|^2 + |thz|^2)`` (rad) of point quantities (complex, or their
    amplitudes) ``q`` [..., 6] -> [...]."""
    return np.sqrt(np.sum(np.abs(q[..., 3:]) ** 2, axis=-1))


def coherent(q: np.ndarray, axis: int) -> tuple[np.ndarray, np.ndarray]:
    """(amplitude with the given phases ``|sum q|``, worst case over relative phases ``sum |q|``)."""
    return np.abs(q.sum(axis=axis)), np.abs(q).sum(axis=axis)


def worst_phases_deg(q: np.ndarray, phase_deg: np.ndarray) -> np.ndarray:
    """Imbalance phases (deg, in [0, 360), first source unchanged) that align all sources.

    ``q`` [S_l, ...] per-source amplitudes at the given phases ``phase_deg`` [S_l] -> [..., S_l]."""
    arg = np.angle(q)
    shift = np.rad2deg(arg[:1] - arg)  # rotate each source onto the first one
    out = (phase_deg.reshape((-1,) + (1,) * (q.ndim - 1)) + shift) % 360.0
    return np.moveaxis(out, 0, -1)


def power_into_structure(load: np.ndarray, accel: np.ndarray, omega) -> np.ndarray:
    """Time-averaged power (W) the CMGs feed into the structure, ``0.5 Re sum conj(F) . v`` over the last axis
    (``v = a / (i w)``); ``load``/``accel`` ``[..., 6]`` at ``omega`` (rad/s, broadcast against ``[...]``)."""
    velocity = accel / (1j * np.asarray(omega, dtype=float)[..., None])
    return 0.5 * np.real(np.sum(np.conj(load) * velocity, axis=-1))

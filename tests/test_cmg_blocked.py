"""Blocked loads on a rigid base: closed forms, limits and symmetries."""

from __future__ import annotations

import numpy as np
import pytest

import cmg

P = cmg.CMGParams.default()
THETA = np.deg2rad(np.arange(0, 360, 30))
STIFF_KEYS = (
    "flywheel_bearings.radial_stiffness",
    "flywheel_bearings.axial_stiffness",
    "gimbal_bearings.radial_stiffness",
    "gimbal_bearings.axial_stiffness",
    "servo.stiffness",
)


def only(static: bool, dynamic: bool, p: cmg.CMGParams = P) -> cmg.CMGParams:
    return p.with_overrides(
        {
            "imbalance.static": 1e-5 if static else 0.0,
            "imbalance.dynamic": 1e-7 if dynamic else 0.0,
            "imbalance.static_phase_rad": 0.3,
            "imbalance.dynamic_phase_rad": 1.2,
        }
    )


def rigid_transfer(p: cmg.CMGParams, theta: float) -> np.ndarray:
    """Load at c2 (frame 0) of a load at the flywheel COM (frame g) passed on rigidly."""
    return cmg.point_transfer([0.0, 0.0, p.com_height]).T @ cmg.gimbal_rotation(theta)


def test_translational_chain_closed_form():
    """At theta = 0 translations decouple: flywheel - bearing pair - gimbal - gimbal
    bearings - ground is a 2-DOF chain per axis; transmitted force in closed form."""
    p = only(True, False)
    w = p.spin_rad_s
    fw, gb = p.flywheel, p.gimbal
    f = cmg.imbalance_load(p)
    got = cmg.blocked_loads(p, 0.0)
    for axis, kf, k1 in (
        (0, 2 * p.flywheel_bearings.radial_stiffness, 2 * p.gimbal_bearings.radial_stiffness),
        (1, 2 * p.flywheel_bearings.radial_stiffness, 2 * p.gimbal_bearings.axial_stiffness),
    ):
        zf = kf * (1 + 1j * w * p.damping_beta)
        z1 = k1 * (1 + 1j * w * p.damping_beta)
        det = (zf - w**2 * fw.mass) * (zf + z1 - w**2 * gb.mass) - zf**2
        transmitted = f[axis] * zf * z1 / det
        assert np.isclose(got[axis], transmitted, rtol=1e-10)
    assert np.isclose(got[3], -p.com_height * got[1], rtol=1e-10)  # Mx = -l Fy at c2
    assert np.isclose(got[4], p.com_height * got[0], rtol=1e-10)  # My = +l Fx


def test_stiff_limit_passes_the_imbalance_through():
    stiff = P.with_overrides({k: 1e4 * P.to_dict()[k] for k in STIFF_KEYS})
    for th in (0.0, 0.8, 2.0):
        got = cmg.blocked_loads(stiff, th)
        ref = rigid_transfer(stiff, th) @ cmg.imbalance_load(stiff)
        assert np.linalg.norm(got - ref) < 1e-4 * np.linalg.norm(ref)
    # about c1 the amplitudes are U_s W^2 and U_d W^2
    w2 = stiff.spin_rad_s**2
    at_c1 = cmg.point_transfer([0.0, 0.0, -stiff.com_height]).T @ cmg.blocked_loads(stiff, 0.0)
    assert np.allclose(np.abs(at_c1[:2]), stiff.imbalance.static * w2, rtol=1e-4)
    # moments converge as (W / w_servo)^2 ~ 5e-4: the stiffened servo mode is the softest
    assert np.allclose(np.abs(at_c1[3:5]), stiff.imbalance.dynamic * w2, rtol=1e-3)


def test_zero_imbalance_gives_zero_loads():
    assert np.all(cmg.blocked_loads(only(False, False), THETA) == 0.0)


def test_loads_scale_with_spin_squared_far_below_resonance():
    lo = cmg.blocked_loads(P, THETA, spin_rad_s=2 * np.pi * 1.0)  # 60 rpm, servo mode 41 Hz
    hi = cmg.blocked_loads(P, THETA, spin_rad_s=2 * np.pi * 2.0)
    assert np.allclose(np.abs(hi), 4.0 * np.abs(lo), rtol=3e-3, atol=1e-12)
    ref = np.stack([rigid_transfer(P, t) @ cmg.imbalance_load(P, 2 * np.pi) for t in THETA])
    assert np.allclose(lo, ref, rtol=5e-3, atol=1e-3 * np.abs(ref).max())


def local_extrema(a: np.ndarray) -> np.ndarray:
    """Indices of strict local maxima/minima on a periodic grid."""
    left, right = np.roll(a, 1), np.roll(a, -1)
    tol = 1e-9 * np.abs(a).max()
    return np.flatnonzero(((a > left + tol) & (a > right + tol)) | ((a < left - tol) & (a < right - tol)))


def test_static_imbalance_symmetry():
    deg = np.arange(0, 360, 1)
    amp = np.abs(cmg.blocked_loads(only(True, False), np.deg2rad(deg)))
    for j in (1, 3):  # Fy, Mx: gimbal axis, constant
        assert np.ptp(amp[:, j]) < 1e-12 * amp[:, j].max()
    for j in (0, 2, 4):  # Fx, Fz, My: extremes at multiples of 90 deg
        ext = deg[local_extrema(amp[:, j])]
        assert len(ext) == 4 and np.all(ext % 90 == 0), (j, ext)
    assert np.all(amp[:, 5] < 1e-12 * amp.max())  # no Mz from a static imbalance


def test_dynamic_imbalance_symmetry():
    amp = np.abs(cmg.blocked_loads(only(False, True), THETA))
    assert np.ptp(amp[:, 4]) < 1e-12 * amp[:, 4].max()  # My constant
    assert np.all(amp[:, :3] < 1e-12 * amp.max())  # no forces


@pytest.mark.parametrize("static, dynamic", [(True, False), (False, True), (True, True)])
def test_theta_and_360_minus_theta_agree(static, dynamic):
    p = only(static, dynamic)
    a = np.abs(cmg.blocked_loads(p, THETA))
    b = np.abs(cmg.blocked_loads(p, 2 * np.pi - THETA))
    assert np.allclose(a, b, rtol=1e-10, atol=1e-12 * a.max())


def test_shapes():
    assert cmg.blocked_loads(P, THETA).shape == (12, 6)
    assert cmg.blocked_loads(P, 0.3).shape == (6,)
    h = cmg.blocked_load_transfer(P, THETA[:3], 2 * np.pi * np.array([50.0, 100.0]))
    assert h.shape == (3, 2, 6, 6) and h.dtype == np.complex128

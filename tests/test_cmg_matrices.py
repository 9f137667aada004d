"""Matrix properties, frames and the substructure receptances against closed forms."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import cmg

P = cmg.CMGParams.default()


def n_zero_modes(k: np.ndarray, m: np.ndarray) -> int:
    """Zero eigenvalues of the mass-scaled stiffness (relative tolerance)."""
    d = 1 / np.sqrt(np.diag(m))
    lam = np.linalg.eigvalsh(d[:, None] * k * d[None])
    return int(np.sum(np.abs(lam) < 1e-9 * lam.max()))


def check_properties(m, c, g, k, spin, n_zero, beta):
    assert np.allclose(m, m.T) and np.all(np.linalg.eigvalsh(m) > 0)
    assert np.allclose(k, k.T, rtol=0, atol=1e-9 * np.abs(k).max())
    lam = np.linalg.eigvalsh(k)
    assert lam.min() > -1e-9 * lam.max()
    assert n_zero_modes(k, m) == n_zero
    assert np.allclose(g, -g.T)
    assert np.allclose(c, beta * k)


@pytest.mark.parametrize("spin", [0.0, 628.3, -300.0])
def test_substructure_I_properties(spin):
    m, c, g, k = cmg.flywheel_gimbal_matrices(P, spin)
    check_properties(m, c, g, k, spin, n_zero=7, beta=P.damping_beta)  # 6 rigid + free spin
    g1 = cmg.flywheel_gimbal_gyroscopic_unit(P)
    assert np.allclose(g, spin * g1)
    assert g1[3, 4] == P.flywheel.inertia_polar


@pytest.mark.parametrize("base, n_zero", [("rigid", 1), ("free", 7)])
@pytest.mark.parametrize("theta", [0.0, 1.1])
def test_assembled_properties(base, n_zero, theta):
    m1, c1, g1, k1, labels = cmg.assembled_matrices(P, 1.0, theta, base=base)
    m2, c2, g2, k2, _ = cmg.assembled_matrices(P, 2.0, theta, base=base)
    check_properties(m1, c1, g1, k1, 1.0, n_zero=n_zero, beta=P.damping_beta)
    assert np.allclose(g2, 2 * g1) and np.allclose(m1, m2) and np.allclose(k1, k2)
    assert len(labels) == m1.shape[0] == (12 if base == "rigid" else 18)
    # frame "g": a congruence with blockdiag(T, T, I) of the frame-0 matrices
    mg, cg, gg, kg, _ = cmg.assembled_matrices(P, 1.0, theta, base=base, frame="g")
    t = cmg.gimbal_rotation(theta)
    q = np.eye(m1.shape[0])
    q[:6, :6] = t
    q[6:12, 6:12] = t
    for a0, ag in ((m1, mg), (c1, cg), (g1, gg), (k1, kg)):
        assert np.allclose(q.T @ a0 @ q, ag)


@settings(max_examples=25, deadline=None)
@given(
    st.floats(0.5, 20.0), st.floats(1e-3, 0.1), st.floats(1.0, 1.9),
    st.floats(1e5, 1e9), st.floats(1e5, 1e9), st.one_of(st.just(0.0), st.floats(100.0, 1e5)),
    st.floats(-3.0, 3.0),
)
def test_properties_random_parameters(mass, it, ratio, kr, ka, ks, theta):
    p = P.with_overrides(
        {
            "flywheel.mass": mass,
            "flywheel.inertia_transverse": it,
            "flywheel.inertia_polar": ratio * it,
            "flywheel_bearings.radial_stiffness": kr,
            "gimbal_bearings.axial_stiffness": ka,
            "servo.stiffness": ks,
        }
    )
    n_rigid = 1 if ks > 0 else 2  # a servo of zero stiffness frees the gimbal axis
    m, c, g, k, _ = cmg.assembled_matrices(p, 500.0, theta, base="rigid")
    check_properties(m, c, g, k, 500.0, n_zero=n_rigid, beta=p.damping_beta)


def test_gimbal_rotation_maps_g_to_0():
    th = 0.4
    t = cmg.gimbal_rotation(th)
    assert np.allclose(t @ t.T, np.eye(6)) and np.isclose(np.linalg.det(t), 1.0)
    # the spin axis zg seen in frame 0: R_y(theta) e_z = [sin, 0, cos]
    x_g = np.array([0, 0, 1.0, 0, 0, 1.0])
    assert np.allclose(t @ x_g, [np.sin(th), 0, np.cos(th)] * 2)
    assert np.allclose(t @ [0, 1, 0, 0, 1, 0], [0, 1, 0, 0, 1, 0])  # gimbal axis fixed
    stack = cmg.gimbal_rotation(np.array([0.0, th, 2.0]))
    assert stack.shape == (3, 6, 6) and np.allclose(stack[1], t) and np.allclose(stack[0], np.eye(6))


def test_point_transfer_is_rigid_body_motion():
    r = np.array([0.1, -0.2, 0.3])
    u_c = np.array([1e-3, 2e-3, -1e-3, 0.01, -0.02, 0.03])
    u_p = cmg.point_transfer(r) @ u_c
    assert np.allclose(u_p[:3], u_c[:3] + np.cross(u_c[3:], r))
    f_p = np.array([1.0, 2.0, 3.0, 0.1, 0.2, 0.3])
    f_c = cmg.point_transfer(r).T @ f_p
    assert np.allclose(f_c[3:], f_p[3:] + np.cross(r, f_p[:3]))
    assert np.isclose(u_p @ f_p, u_c @ f_c)  # virtual work preserved


def test_connection_is_invariant_under_gimbal_rotation():
    k, c = cmg.gimbal_connection(P)
    gb = P.gimbal_bearings
    kr, ka, d = gb.radial_stiffness, gb.axial_stiffness, gb.half_span
    assert np.allclose(np.diag(k), [2 * kr, 2 * ka, 2 * kr, 2 * kr * d**2, P.servo.stiffness, 2 * kr * d**2])
    assert np.allclose(c, P.damping_beta * k)
    t = cmg.gimbal_rotation(1.234)
    assert np.allclose(t @ k @ t.T, k)
    w = np.array([10.0, 600.0])
    z = cmg.gimbal_connection_impedance(P, w)
    assert z.shape == (2, 6, 6) and np.allclose(z[1], k + 600j * c)
    assert np.allclose(cmg.gimbal_connection_receptance(P, w) @ z, np.eye(6))


def test_bracket_receptance_closed_form():
    w = np.array([3.0, 50.0])
    y = cmg.bracket_receptance(P, w)
    b, l = P.bracket, P.com_height
    assert y.shape == (2, 12, 12) and y.dtype == np.complex128
    # Fx at c2 (l below the COM): c1 translates F/m and rotates about y by -l F/Iy
    # (moment r x F = [0,0,-l] x [F,0,0] = [0,-lF,0]); c2 moves x by both
    ux_c2 = -(1 / b.mass + l**2 / b.inertia_y) / w**2
    assert np.allclose(y[:, 6, 6], ux_c2)
    assert np.allclose(y[:, 0, 6], -1 / (b.mass * w**2))
    assert np.allclose(y[:, 4, 6], l / (b.inertia_y * w**2))
    # torsion about z at c1
    assert np.allclose(y[:, 5, 5], -1 / (b.inertia_z * w**2))
    assert np.allclose(y, np.swapaxes(y, 1, 2))  # reciprocity


def test_flywheel_gimbal_receptance_batch_and_reciprocity():
    w = 2 * np.pi * np.array([5.0, 100.0, 700.0])
    y = cmg.flywheel_gimbal_receptance(P, w)
    assert y.shape == (3, 12, 12) and y.dtype == np.complex128
    m, c, g, k = cmg.flywheel_gimbal_matrices(P)
    for i, wi in enumerate(w):  # reference: one dense solve per frequency
        assert np.allclose(y[i] @ (k + 1j * wi * (c + g) - wi**2 * m), np.eye(12), atol=1e-9)
    # gyroscopic reciprocity: Y(W)^T = Y(-W)
    y_rev = cmg.flywheel_gimbal_receptance(P, w, -P.spin_rad_s)
    assert np.allclose(np.swapaxes(y, 1, 2), y_rev)
    # speed sweep: omega = spin, one per speed
    spins = 2 * np.pi * np.array([20.0, 60.0, 100.0])
    ys = cmg.flywheel_gimbal_receptance(P, spins, spins)
    for i, s in enumerate(spins):
        assert np.allclose(ys[i], cmg.flywheel_gimbal_receptance(P, [s], s)[0])


@pytest.mark.parametrize(
    "call",
    [
        lambda: cmg.flywheel_gimbal_receptance(P, [0.0, 10.0]),
        lambda: cmg.bracket_receptance(P, [0.0]),
        lambda: cmg.gimbal_connection_impedance(P, [-1.0]),
        lambda: cmg.blocked_load_transfer(P, 0.0, [0.0]),
        lambda: cmg.flywheel_gimbal_receptance(P, [1.0, 2.0], [1.0, 2.0, 3.0]),
        lambda: cmg.flywheel_gimbal_receptance(P, [np.nan]),
        lambda: cmg.assembled_matrices(P, base="clamped"),
        lambda: cmg.blocked_loads(P, 0.0, spin_rad_s=0.0),
    ],
)
def test_bad_frequency_input_raises(call):
    with pytest.raises(ValueError):
        call()


def test_connection_receptance_needs_stiffness():
    with pytest.raises(ValueError, match="servo.stiffness"):
        cmg.gimbal_connection_receptance(P.with_overrides({"servo.stiffness": 0.0}), [1.0])


def test_labels():
    assert cmg.FLYWHEEL_GIMBAL_DOFS[0] == "flywheel+UX" and cmg.FLYWHEEL_GIMBAL_DOFS[11] == "gimbal+RZ"
    assert cmg.BRACKET_DOFS[0] == "bracket_c1+UX" and cmg.BRACKET_DOFS[8] == "bracket_c2+UZ"
    assert cmg.ASSEMBLED_DOFS["free"][12:] == cmg.BRACKET_DOFS[:6]


def test_neglected_terms_are_small_at_the_operating_point():
    held = {t.name: t.relative_size for t in cmg.neglected_terms(P, gimbal_rate_rad_s=0.0)}
    assert all(v == 0.0 for k, v in held.items() if k.startswith("gimbal-rate"))
    assert max(held.values()) < 1e-4
    slewing = {t.name: t.relative_size for t in cmg.neglected_terms(P, gimbal_rate_rad_s=1.0)}
    assert np.isclose(slewing["gimbal-rate Coriolis 2 m theta'"], 2.0 / P.spin_rad_s)
    h = P.flywheel.inertia_polar * P.spin_rad_s
    assert np.isclose(slewing["gimbal-rate gyroscopic stiffness I_p W theta'"], h / P.servo.stiffness)

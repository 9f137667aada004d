"""Substructures I, CS1 and II coupled by FBS (a few lines of numpy here) must
reproduce the independently assembled CMG, free-free and on a rigid base."""

from __future__ import annotations

import numpy as np
import pytest

import cmg

P = cmg.CMGParams.default()
OMEGA = 2 * np.pi * np.array([7.0, 41.0, 100.0, 233.0, 410.0, 1500.0])


def fbs(y: np.ndarray, b: np.ndarray, gamma: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Y_c = Y - Y B^T (B Y B^T + Gamma)^-1 B Y and the interface matrix (B Y B^T + Gamma)^-1 B Y."""
    byb = b @ y @ b.T + gamma
    lam = np.linalg.solve(byb, b @ y)
    return y - y @ b.T @ lam, lam


def uncoupled(theta: float, omega: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Block-diagonal Y over [flywheel, gimbal, c1, c2] in frame 0, B and Gamma for CS1 + rigid c2."""
    f = omega.size
    t = cmg.gimbal_rotation(theta)
    t12 = np.kron(np.eye(2), t)
    y1 = t12 @ cmg.flywheel_gimbal_receptance(P, omega) @ t12.T  # frame g -> frame 0
    y2 = cmg.bracket_receptance(P, omega)
    y = np.zeros((f, 24, 24), dtype=complex)
    y[:, :12, :12] = y1
    y[:, 12:, 12:] = y2
    gam1 = t @ cmg.gimbal_connection_receptance(P, omega) @ t.T
    b = np.zeros((12, 24))
    b[:6, 6:12] = np.eye(6)  # gimbal COM
    b[:6, 12:18] = -np.eye(6)  # bracket c1
    b[6:, 18:24] = np.eye(6)  # bracket c2 to the (fixed) base
    gamma = np.zeros((f, 12, 12), dtype=complex)
    gamma[:, :6, :6] = gam1
    return y, b, gamma


def assembled_receptance(theta: float, omega: np.ndarray, base: str) -> np.ndarray:
    m, c, g, k, _ = cmg.assembled_matrices(P, None, theta, base=base, frame="0")
    w = omega[:, None, None]
    return np.linalg.inv(k + 1j * w * (c + g) - w**2 * m)


def rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b) / np.max(np.abs(b), axis=(-2, -1), keepdims=True)))


@pytest.mark.parametrize("theta", [0.0, 0.9, np.pi / 2, 4.0])
def test_rigid_base_fbs_equals_assembled(theta):
    y, b, gamma = uncoupled(theta, OMEGA)
    yc, _ = fbs(y, b, gamma)
    ref = assembled_receptance(theta, OMEGA, "rigid")
    assert rel(yc[:, :12, :12], ref) < 1e-8
    # the bolted bracket does not move
    assert np.max(np.abs(yc[:, 12:, :])) < 1e-8 * np.max(np.abs(ref))


@pytest.mark.parametrize("theta", [0.0, 2.5])
def test_free_free_fbs_equals_assembled(theta):
    y, b, gamma = uncoupled(theta, OMEGA)
    yc, _ = fbs(y, b[:6], gamma[:, :6, :6])
    ref = assembled_receptance(theta, OMEGA, "free")
    assert rel(yc[:, :18, :18], ref) < 1e-8
    # c2 follows c1 rigidly
    p = cmg.point_transfer(cmg.bracket_c2_offset(P))
    assert rel(yc[:, 18:, :18], p @ yc[:, 12:18, :18]) < 1e-8


def test_blocked_loads_equal_fbs_interface_force():
    """The rigid joint's interface force lambda at c2 is the load of the CMG on the base."""
    theta = np.deg2rad(np.arange(0, 360, 30))
    w = P.spin_rad_s
    got = cmg.blocked_loads(P, theta)
    fl = cmg.imbalance_load(P)
    for i, th in enumerate(theta):
        y, b, gamma = uncoupled(th, np.array([w]))
        _, lam = fbs(y, b, gamma)
        f = np.zeros(24, dtype=complex)
        f[:6] = cmg.gimbal_rotation(th) @ fl
        load_on_base = (lam @ f)[0, 6:]
        assert np.allclose(got[i], load_on_base, rtol=1e-9, atol=1e-9 * np.max(np.abs(load_on_base)))


def test_blocked_load_transfer_equals_fbs():
    theta, omega = 1.3, 2 * np.pi * np.array([20.0, 100.0, 333.0])
    h = cmg.blocked_load_transfer(P, theta, omega)
    y, b, gamma = uncoupled(theta, omega)
    _, lam = fbs(y, b, gamma)
    ref = lam[:, 6:, :6] @ cmg.gimbal_rotation(theta)  # unit flywheel loads in frame g
    assert h.shape == (3, 6, 6)
    assert rel(h, ref) < 1e-8

"""The unbalanced flywheel geometry reproduces the DSM imbalance forcing, phases included."""

import numpy as np
import pytest

import cmg
from pipelines.multibody.imbalance import rotating_imbalance_load, unbalanced_flywheel


def forcing_in_time(params: cmg.CMGParams, t: np.ndarray) -> np.ndarray:
    """Re{F e^{i W t}} of the DSM forcing, [len(t), 6] (frame g)."""
    w = params.spin_rad_s
    return np.real(cmg.imbalance_load(params, w)[None, :] * np.exp(1j * w * t)[:, None])


@pytest.mark.parametrize("phi_s, phi_d", [(0.0, 0.0), (0.7, -2.1), (3.0, 1.2)])
def test_geometry_gives_the_dsm_forcing(phi_s, phi_d):
    p = cmg.CMGParams.default().with_overrides(
        {"imbalance.static_phase_rad": phi_s, "imbalance.dynamic_phase_rad": phi_d}
    )
    t = np.linspace(0.0, 0.013, 17)
    got = rotating_imbalance_load(unbalanced_flywheel(p), p.spin_rad_s, t)
    want = forcing_in_time(p, t)
    scale = np.abs(want).max(axis=0)
    assert np.allclose(got[:, :3], want[:, :3], atol=1e-9 * scale[:3].max())
    assert np.allclose(got[:, 3:], want[:, 3:], atol=1e-6 * scale[3:].max())  # O(tau^2) from the tilt


def test_prolate_rotor_tilts_the_other_way():
    p = cmg.CMGParams.default().with_overrides({"flywheel.inertia_polar": 0.015})  # I_p < I_t
    fly = unbalanced_flywheel(p)
    assert fly.tilt_rad > 0 > unbalanced_flywheel(cmg.CMGParams.default()).tilt_rad
    t = np.linspace(0.0, 0.01, 5)
    got = rotating_imbalance_load(fly, p.spin_rad_s, t)
    assert np.allclose(got[:, 3:], forcing_in_time(p, t)[:, 3:], atol=1e-6 * p.imbalance.dynamic * p.spin_rad_s**2)


def test_principal_moments_and_offset():
    p = cmg.CMGParams.default()
    fly = unbalanced_flywheel(p)
    fw = p.flywheel
    assert np.allclose(np.sort(np.linalg.eigvalsh(fly.inertia_com)),
                       np.sort([fw.inertia_transverse, fw.inertia_transverse, fw.inertia_polar]), rtol=1e-12)
    assert np.isclose(np.linalg.norm(fly.com_offset) * fw.mass, p.imbalance.static, rtol=1e-12)
    c = fly.com_offset
    assert np.allclose(fly.inertia_reference - fly.inertia_com, fw.mass * (c @ c * np.eye(3) - np.outer(c, c)))
    # product of inertia of the tilted axes = U_d (frame rotated by phi_d = 0 here)
    assert np.isclose(-fly.inertia_com[0, 2], p.imbalance.dynamic, rtol=1e-9)


def test_impossible_dynamic_imbalance_is_refused():
    p = cmg.CMGParams.default().with_overrides({"flywheel.inertia_polar": 0.024})  # I_p = I_t: no tilt helps
    with pytest.raises(ValueError, match="imbalance.dynamic"):
        unbalanced_flywheel(p)
    balanced = p.with_overrides({"imbalance.dynamic": 0.0})
    assert unbalanced_flywheel(balanced).tilt_rad == 0.0

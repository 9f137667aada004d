"""Modal superposition + residual flexibility against the direct harmonic solve."""

from functools import lru_cache

import numpy as np
import pytest

from fem.build import build
from fem.config import PlateConfig
from fem.frf import Damping, direct_frf, modal_frf

SPOT_HZ = np.array([0.0, 37.5, 100.0, 155.25, 217.0, 300.0])


@lru_cache(maxsize=2)
def _coarse(model="modal_ratio"):
    """Build of a coarse default plate with damping ``model`` (shared by the tests of this module; read only)."""
    return build(PlateConfig.load(overrides=[
        "mesh.element_size=0.1", "mesh.edge_size=0.02", "frequency.step_hz=25.0", f'damping.model="{model}"',
    ]))


@pytest.mark.parametrize("model", ["modal_ratio", "loss_factor"])
def test_modal_plus_residual_matches_direct_solve(model):
    res = _coarse(model)
    m = res.model
    d = m.mount_dofs
    w = 2 * np.pi * SPOT_HZ
    Hd = direct_frf(m.Kr, m.Mr, d, w, res.damping, res.modes)
    phi = res.modes.shapes[d]
    Hm = modal_frf(w, res.modes.omega, phi, res.damping, res.residual, res.residual2)
    H1 = modal_frf(w, res.modes.omega, phi, res.damping, res.residual)
    Hn = modal_frf(w, res.modes.omega, phi, res.damping, None)
    scale = np.abs(Hd).max(axis=(1, 2), keepdims=True)
    # per-entry error relative to each frequency's largest entry, and per-diagonal relative error
    err = np.abs(Hm - Hd).max() / scale.min()
    err_diag = np.max(np.abs(np.einsum("fii->fi", Hm) / np.einsum("fii->fi", Hd) - 1))
    err_nores = np.max(np.abs(np.einsum("fii->fi", Hn) / np.einsum("fii->fi", Hd) - 1))
    err_static = np.max(np.abs(np.einsum("fii->fi", H1) / np.einsum("fii->fi", Hd) - 1))
    print(f"\n{model}: modal+residual vs direct: max diag rel err {err_diag:.2e}, max entry err {err:.2e}; "
          f"static residual only: {err_static:.2e}; without residual: {err_nores:.2e} "
          f"({len(res.modes)} modes, top {res.modes.frequency_hz[-1]:.0f} Hz)")
    assert err_diag < 1e-3
    assert err < 1e-3
    assert err_nores > 30 * err_diag  # the residual term is needed
    assert err_static > err_diag


def test_receptance_is_reciprocal_and_passive():
    res = _coarse()
    m = res.model
    w = 2 * np.pi * SPOT_HZ[1:]
    Hd = direct_frf(m.Kr, m.Mr, m.mount_dofs, w, res.damping, res.modes)
    asym = np.abs(Hd - Hd.transpose(0, 2, 1)).max() / np.abs(Hd).max()
    assert asym < 1e-9
    # passive: Re(i w H) positive semi-definite for a damped structure
    for k, wk in enumerate(w):
        Y = 1j * wk * Hd[k]
        herm = 0.5 * (Y + Y.conj().T)
        assert np.linalg.eigvalsh(herm).min() > -1e-12 * np.abs(herm).max()


def test_damping_validation():
    with pytest.raises(ValueError, match="damping.model"):
        Damping("rayleigh", 0.01)
    with pytest.raises(ValueError, match=r"\[0, 1\)"):
        Damping("modal_ratio", -0.1)


def test_two_mounts_cross_terms_square_and_circle():
    """Two footprints (square + circle): the 12x12 FRF holds the cross terms, is reciprocal and
    matches the direct solve; the circle footprint's nodes all lie within its radius."""
    cfg = PlateConfig.load(overrides=[
        "mesh.element_size=0.1", "mesh.edge_size=0.02", "frequency.step_hz=50.0",
        'mounts=[{name="a", shape="square", size=0.1, center=[0.3, 0.25]},'
        ' {name="b", shape="circle", size=0.12, center=[0.7, 0.25]}]',
    ])
    res = build(cfg)
    m = res.model
    assert res.labels[:6] == [f"a+{d}" for d in ("UX", "UY", "UZ", "RX", "RY", "RZ")]
    assert res.labels[6:] == [f"b+{d}" for d in ("UX", "UY", "UZ", "RX", "RY", "RZ")]
    assert res.H.shape[1:] == (12, 12)
    cross = res.H[:, :6, 6:]
    assert np.abs(cross).max() > 1e-3 * np.abs(res.H).max()
    np.testing.assert_allclose(res.H, res.H.transpose(0, 2, 1), rtol=0, atol=1e-12 * np.abs(res.H).max())
    w = 2 * np.pi * np.array([0.0, 150.0, 300.0])
    Hd = direct_frf(m.Kr, m.Mr, m.mount_dofs, w, res.damping, res.modes)
    Hm = modal_frf(w, res.modes.omega, res.modes.shapes[m.mount_dofs], res.damping, res.residual, res.residual2)
    assert np.abs(Hm - Hd).max() / np.abs(Hd).max() < 1e-4
    xy = m.basis.doflocs[:, m.reduction.mount_nodes[1]]
    assert np.hypot(xy[0] - 0.7, xy[1] - 0.25).max() <= 0.06 + 1e-9

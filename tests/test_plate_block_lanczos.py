"""The block Lanczos eigen solve (`fem.modal.block_lanczos`) against ARPACK, an independent method, on small
plates: the same modes (frequencies to 1e-9 relative, shapes to 1e-7 of the largest entry, in the canonical
basis that fixes signs and degenerate pairs), for a clamped plate, a free one (six rigid-body modes at 0 Hz)
and a square one (degenerate pairs); and the thin clamped square against Leissa's Kirchhoff values."""

import numpy as np
import pytest
import scipy.sparse.linalg as spla

from fem.laminate import Laminate, Layer, ahsp
from fem.mesh import rectangle
from fem.modal import EIGENSOLVER_ENV, block_lanczos, eigensolver_for, normal_modes, reference_vectors
from fem.model import PlateModel
from fem.frf import SHIFT
from fem.solvers import ShiftInvert

LEISSA_CLAMPED_SQUARE = np.array([35.99, 73.39, 73.39, 108.2, 131.6, 132.2])  # lambda = w a^2 sqrt(rho h / D), nu = 0.3


def _plate(a, b, lam, edge, size):
    mesh = rectangle(a, b, [], element_size=size, growth=1.0)
    return PlateModel.build(mesh, lam, {k: edge for k in mesh.boundaries} if edge else {})


@pytest.mark.parametrize("b, edge, min_modes", [(0.5, "clamped", 12), (0.6, None, 10), (1.0, "simply_supported", 8)],
                         ids=["clamped", "free", "square"])
def test_block_lanczos_equals_arpack(monkeypatch, b, edge, min_modes):
    pm = _plate(1.0, b, ahsp(), edge, 0.05)
    si = ShiftInvert(pm.Kr, pm.Mr, SHIFT)
    with monkeypatch.context() as mp:  # the block path alone: no ARPACK fallback
        mp.setattr(spla, "eigsh", lambda *a, **k: pytest.fail("ARPACK called on the block path"))
        block = normal_modes(pm.Kr, pm.Mr, cutoff_hz=0.0, min_modes=min_modes, shift_invert=si, eigensolver="block")
    arpack = normal_modes(pm.Kr, pm.Mr, cutoff_hz=0.0, min_modes=min_modes, shift_invert=si, eigensolver="arpack")
    assert block.n_rigid == arpack.n_rigid == (6 if edge is None else 0)
    assert len(block) == len(arpack)
    r = arpack.n_rigid
    assert np.all(block.omega[:r] == 0.0)
    np.testing.assert_allclose(block.frequency_hz[r:], arpack.frequency_hz[r:], rtol=1e-9, atol=0)
    err = np.abs(block.shapes - arpack.shapes).max() / np.abs(arpack.shapes).max()
    print(f"{edge}: {len(block)} modes, {pm.Kr.shape[0]} DOFs, largest shape difference {err:.2e}")
    assert err < 1e-7


def test_block_lanczos_result_is_m_orthonormal_and_converged():
    """Its vectors are M-orthonormal and every pair meets the residual test, checked with solves of its own."""
    pm = _plate(1.0, 0.5, ahsp(), "clamped", 0.05)
    si = ShiftInvert(pm.Kr, pm.Mr, SHIFT)
    lam, X = block_lanczos(si.solve, si.K, si.M, si.sigma, 10, reference_vectors(si.n, 4), 120)
    assert np.all(np.diff(lam) > 0)
    np.testing.assert_allclose(X.T @ (si.M @ X), np.eye(10), atol=1e-12)
    theta = 1.0 / (lam - si.sigma)
    Y = si.solve(si.M @ X)  # S^-1 M x = theta x
    res = np.sqrt(np.einsum("im,im->m", Y - X * theta, si.M @ (Y - X * theta)))
    assert np.all(res <= 1e-10 * theta)


def test_block_lanczos_gives_up_rather_than_return_too_few():
    """A basis cap too small for the modes asked: None (normal_modes then calls ARPACK)."""
    pm = _plate(1.0, 0.5, ahsp(), "clamped", 0.05)
    si = ShiftInvert(pm.Kr, pm.Mr, SHIFT)
    assert block_lanczos(si.solve, si.K, si.M, si.sigma, 10, reference_vectors(si.n, 4), 12) is None


@pytest.mark.parametrize("eigensolver", ["block", "arpack"])
def test_thin_clamped_square_leissa(eigensolver):
    """Span/thickness 1000, clamped square: first 6 within 0.2 % of Kirchhoff (Leissa 1973), both solvers."""
    a, h, E, nu, rho = 1.0, 1e-3, 70e9, 0.3, 2700.0
    pm = _plate(a, a, Laminate((Layer.isotropic(h, E, nu, rho),), shear_model="correction_factor"), "clamped", a / 16)
    fe = normal_modes(pm.Kr, pm.Mr, cutoff_hz=0.0, min_modes=8, eigensolver=eigensolver).frequency_hz[:6]
    D = E * h**3 / (12 * (1 - nu**2))
    err = np.abs(2 * np.pi * fe * a**2 * np.sqrt(rho * h / D) / LEISSA_CLAMPED_SQUARE - 1)
    assert err.max() < 2e-3


def test_eigensolver_choice(monkeypatch):
    monkeypatch.delenv(EIGENSOLVER_ENV, raising=False)
    assert eigensolver_for(100_000) == "block" and eigensolver_for(1000) == "arpack"
    monkeypatch.setenv(EIGENSOLVER_ENV, "arpack")
    assert eigensolver_for(100_000) == "arpack" and eigensolver_for(10, "block") == "block"
    monkeypatch.setenv(EIGENSOLVER_ENV, "lobpcg")
    with pytest.raises(ValueError, match=EIGENSOLVER_ENV):
        eigensolver_for(10)
    with pytest.raises(ValueError, match="eigensolver must be one of"):
        eigensolver_for(10, "fast")


def test_bad_eigensolver_variable_exits_2_before_any_work(monkeypatch, tmp_path, capsys):
    from pipelines import build_plate

    monkeypatch.setenv(EIGENSOLVER_ENV, "fast")
    assert build_plate.main(["--out", str(tmp_path / "plate.h5"), "--quiet"]) == 2
    assert f"environment variable {EIGENSOLVER_ENV} must be one of" in capsys.readouterr().err
    assert not any(tmp_path.iterdir())

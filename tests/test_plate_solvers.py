"""fem.solvers: the shared factorization against direct sparse solves of the same systems."""

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from fem.build import SHIFT, make_mesh
from fem.config import PlateConfig
from fem.model import PlateModel
from fem.modal import normal_modes
from fem.solvers import ShiftInvert, SingularStiffness, SPDFactor, available_backends

SMALL = ["mesh.element_size=0.125", "mesh.edge_size=0.04"]


@pytest.fixture(scope="module")
def small_model():
    cfg = PlateConfig.load(overrides=SMALL)
    mesh = make_mesh(cfg)
    return PlateModel.build(mesh, cfg.make_laminate(), cfg.edges(list(mesh.boundaries or {})), cfg.footprints())


@pytest.mark.parametrize("backend", available_backends())
def test_factor_solves_like_splu(small_model, backend):
    S = (small_model.Kr - SHIFT * small_model.Mr).tocsc()
    b = np.random.default_rng(1).standard_normal((S.shape[0], 3))
    x = SPDFactor(S, backend).solve(b)
    ref = spla.splu(S).solve(b)
    assert np.abs(x - ref).max() <= 1e-10 * np.abs(ref).max()
    assert np.allclose(SPDFactor(S, backend).solve(b[:, 0]), ref[:, 0], rtol=0, atol=1e-10 * np.abs(ref).max())


def test_static_solutions_and_constrained_operator(small_model):
    K, M, b = small_model.Kr.tocsc(), small_model.Mr.tocsc(), small_model.mount_dofs
    si = ShiftInvert(K, M, SHIFT)
    E = np.zeros((K.shape[0], len(b)))
    E[b, np.arange(len(b))] = 1.0
    X0 = si.static_solutions(b)
    ref = spla.splu(K).solve(E)
    assert np.abs(X0 - ref).max() <= 1e-10 * np.abs(ref).max()
    # fixed-interface shift-invert operator = (K_ii - sigma M_ii)^-1 on the interior, zero at b
    i = np.setdiff1d(np.arange(K.shape[0]), b)
    g = np.random.default_rng(2).standard_normal(K.shape[0])
    y = si.constrained(b) @ g
    S_ii = (K - SHIFT * M)[i][:, i].tocsc()
    y_ref = spla.splu(S_ii).solve(g[i])
    assert np.abs(y[b]).max() == 0.0
    assert np.abs(y[i] - y_ref).max() <= 1e-10 * np.abs(y_ref).max()


def test_fixed_interface_modes_match_interior_problem(small_model):
    K, M, b = small_model.Kr.tocsc(), small_model.Mr.tocsc(), small_model.mount_dofs
    i = np.setdiff1d(np.arange(K.shape[0]), b)
    shared = normal_modes(K, M, cutoff_hz=0.0, min_modes=8, shift_invert=ShiftInvert(K, M, SHIFT), fixed_dofs=b)
    direct = normal_modes(K[i][:, i], M[i][:, i], cutoff_hz=0.0, min_modes=8)
    assert np.allclose(shared.omega, direct.omega, rtol=1e-10)
    assert np.abs(shared.shapes[b]).max() == 0.0
    assert np.allclose(np.abs(shared.shapes[i]), np.abs(direct.shapes), atol=1e-8 * np.abs(direct.shapes).max())


def test_singular_stiffness_raises(small_model):
    n = small_model.Kr.shape[0]
    K = sp.csr_matrix(small_model.Kr)
    free = sp.diags(np.r_[0.0, np.ones(n - 1)]) @ K @ sp.diags(np.r_[0.0, np.ones(n - 1)])  # DOF 0 unrestrained
    with pytest.raises(SingularStiffness, match="singular"):
        ShiftInvert(free, small_model.Mr, SHIFT).static_solutions(np.array([0]))


def test_bad_backend():
    with pytest.raises(ValueError, match="backend"):
        SPDFactor(sp.eye(3).tocsc(), "mumps")


@pytest.mark.skipif("pardiso" not in available_backends(), reason="MKL not installed")
def test_pardiso_refuses_indefinite_matrix(small_model):
    from fem.pardiso import PardisoCholesky

    S = (small_model.Kr - SHIFT * small_model.Mr).tocsc()
    assert PardisoCholesky(S).factor_nnz >= sp.triu(S).nnz  # the factor holds at least the matrix's triangle
    A = sp.diags([2.0, -1.0, 3.0]).tocsc()
    with pytest.raises(np.linalg.LinAlgError, match="PARDISO"):
        SPDFactor(A, "pardiso")


def test_backend_order_and_environment(monkeypatch):
    """"auto" takes the first installed backend (pardiso, cholmod, superlu), or the one CMGPLATE_SOLVER names."""
    order = available_backends()
    assert order[-1] == "superlu" and order == [b for b in ("pardiso", "cholmod", "superlu") if b in order]
    A = sp.diags([2.0, 1.0, 3.0]).tocsc()
    assert SPDFactor(A).backend == order[0]
    monkeypatch.setenv("CMGPLATE_SOLVER", "superlu")
    assert SPDFactor(A).backend == "superlu"
    monkeypatch.setenv("CMGPLATE_SOLVER", "mumps")
    with pytest.raises(ValueError, match="CMGPLATE_SOLVER"):
        SPDFactor(A)

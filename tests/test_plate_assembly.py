"""fem.element / fem.assembly / fem.laminate: block assembly against the full strain-matrix formula."""

import numpy as np
import pytest

from fem.assembly import assemble, plate_basis
from fem.element import GAUSS3, NDOF, NNODE, RX, RY, TIE2, U, V, W, _gauss_points, _lagrange_weights, _PointBasis
from fem.element import dense_blocks, element_blocks, global_dofs
from fem.laminate import Laminate, Layer, ahsp
from fem.mesh import rectangle
from fem.mounts import Footprint

SKEWED_PLY = Layer(0.3e-3, 70e9, 20e9, 0.3, 5e9, 4e9, 3e9, 1600.0, angle=0.4, name="ply")


def reference_element_matrices(mesh, laminate):
    """K, M [E, 45, 45] from the full 6 x 45 strain matrix at every Gauss point (the textbook form)."""
    A, Bc, D = laminate.abd()
    ABD = np.block([[A, Bc], [Bc, D]])
    rs, wq = _gauss_points()
    gp = _PointBasis(mesh, rs, wq)
    nel, ng = gp.dx.shape
    dx, dy = gp.grad[:, 0].transpose(1, 2, 0), gp.grad[:, 1].transpose(1, 2, 0)
    B = np.zeros((nel, ng, 6, 5, NNODE))
    B[:, :, 0, U], B[:, :, 1, V], B[:, :, 2, U], B[:, :, 2, V] = dx, dy, dy, dx
    B[:, :, 3, RY], B[:, :, 4, RX], B[:, :, 5, RY], B[:, :, 5, RX] = dx, -dy, dy, -dx
    B = B.reshape(nel, ng, 6, NDOF)
    K = np.einsum("egia,ij,egjb,eg->eab", B, ABD, B, gp.dx)
    ties_r = np.vstack([np.repeat(TIE2, 3), np.tile(GAUSS3, 2)])
    er = _PointBasis(mesh, ties_r).covariant_shear(0)
    es = _PointBasis(mesh, ties_r[::-1].copy()).covariant_shear(1)
    Lr = np.einsum("ga,gb->gab", _lagrange_weights(TIE2, rs[0]), _lagrange_weights(GAUSS3, rs[1])).reshape(ng, 6)
    Ls = np.einsum("ga,gb->gba", _lagrange_weights(GAUSS3, rs[0]), _lagrange_weights(TIE2, rs[1])).reshape(ng, 6)
    e_cov = np.stack([np.einsum("gt,eta->ega", Lr, er), np.einsum("gt,eta->ega", Ls, es)], axis=2)
    Bs = np.einsum("egji,egja->egia", np.linalg.inv(gp.J.transpose(2, 3, 0, 1)), e_cov)
    K += np.einsum("egia,ij,egjb,eg->eab", Bs, laminate.shear(), Bs, gp.dx)
    I0, I1, I2 = laminate.inertias()
    m = np.diag([I0, I0, I0, I2, I2])
    m[U, RY] = m[RY, U] = I1
    m[V, RX] = m[RX, V] = -I1
    phi = gp.phi.transpose(1, 2, 0)
    M = np.einsum("fh,egi,egj,eg->efihj", m, phi, phi, gp.dx).reshape(nel, NDOF, NDOF)
    return K, M


@pytest.fixture(scope="module")
def mesh():
    return rectangle(1.0, 0.5, [Footprint("mount", "square", 0.1, (0.5, 0.25))], element_size=0.2, edge_size=0.05)


@pytest.mark.parametrize("laminate", [ahsp(), Laminate((SKEWED_PLY, ahsp().layers[1])),
                                      Laminate((SKEWED_PLY, ahsp().layers[1], SKEWED_PLY))],
                         ids=["sandwich", "unsymmetric-angle-ply", "symmetric-angle-ply"])
def test_blocks_match_full_strain_matrix(mesh, laminate):
    K_ref, M_ref = reference_element_matrices(mesh, laminate)
    Kb, Mb = element_blocks(mesh, laminate)
    K, M = dense_blocks(Kb), dense_blocks(Mb)
    assert np.abs(K - K_ref).max() <= 1e-13 * np.abs(K_ref).max()
    assert np.abs(M - M_ref).max() <= 1e-13 * np.abs(M_ref).max()
    # global matrices: the sum of the element matrices, exactly symmetric
    basis, Kg, Mg = assemble(mesh, laminate)
    gd = global_dofs(basis)
    n = 5 * basis.N
    dense = np.zeros((n, n))
    np.add.at(dense, (gd[:, :, None], gd[:, None, :]), K_ref)
    assert np.abs(Kg.toarray() - dense).max() <= 1e-13 * np.abs(dense).max()
    assert (Kg != Kg.T).nnz == 0 and (Mg != Mg.T).nnz == 0


def test_symmetric_laminate_has_no_coupling_blocks(mesh):
    """Symmetric stack: B and I1 exactly 0, so membrane (u, v) and bending (w, rx, ry) fields are not coupled."""
    lam = Laminate((SKEWED_PLY, ahsp().layers[1], SKEWED_PLY))
    A, B, D = lam.abd()
    assert np.all(B == 0.0) and lam.inertias()[1] == 0.0
    Kb, Mb = element_blocks(mesh, lam)
    assert not any(f in (U, V) and h in (W, RX, RY) for f, h in Kb)
    assert set(Mb) == {(f, f) for f in range(5)}
    _, K, _ = assemble(mesh, lam)
    N = plate_basis(mesh).N
    assert K[: 2 * N, 2 * N:].nnz == 0


def test_unsymmetric_laminate_coupling_closed_form():
    """Two equal-thickness isotropic layers: B = (Q_top - Q_bottom) t^2 / 2, I1 = (rho_top - rho_bottom) t^2 / 2."""
    t = 1e-3
    bottom, top = Layer.isotropic(t, 70e9, 0.3, 2700.0), Layer.isotropic(t, 200e9, 0.3, 7800.0)
    lam = Laminate((bottom, top))
    _, B, _ = lam.abd()
    assert np.allclose(B, (top.reduced_stiffness() - bottom.reduced_stiffness()) * t**2 / 2, rtol=1e-12, atol=0)
    assert np.isclose(lam.inertias()[1], (7800.0 - 2700.0) * t**2 / 2, rtol=1e-12)

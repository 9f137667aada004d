"""Global stiffness and mass matrices of the plate (scipy sparse CSR)."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from skfem import Basis, ElementQuad2, Mesh

from .element import element_matrices, global_dofs
from .laminate import Laminate


def plate_basis(mesh: Mesh) -> Basis:
    """Q9 scalar basis (3 x 3 Gauss) that defines the node numbering of all five fields."""
    return Basis(mesh, ElementQuad2(), intorder=5)


def assemble(mesh: Mesh, laminate: Laminate) -> tuple[Basis, sp.csr_matrix, sp.csr_matrix]:
    """Assemble K (N/m, N, N m blocks) and M (kg, kg m, kg m^2 blocks), size 5 N.

    Global DOF index ``f * N + node`` for field f in (u, v, w, rx, ry).
    """
    basis = plate_basis(mesh)
    Ke, Me = element_matrices(mesh, laminate)
    gd = global_dofs(basis)  # [E, 45]
    rows = np.repeat(gd, gd.shape[1], axis=1).ravel()
    cols = np.tile(gd, (1, gd.shape[1])).ravel()
    n = 5 * basis.N
    K = sp.coo_matrix((Ke.ravel(), (rows, cols)), shape=(n, n)).tocsr()
    M = sp.coo_matrix((Me.ravel(), (rows, cols)), shape=(n, n)).tocsr()
    # remove round-off asymmetry
    K = ((K + K.T) * 0.5).tocsr()
    M = ((M + M.T) * 0.5).tocsr()
    return basis, K, M

"""Global stiffness and mass matrices of the plate (scipy sparse CSR)."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from skfem import Basis, ElementQuad2, Mesh

from .element import NNODE, Blocks, element_blocks
from .laminate import Laminate


def plate_basis(mesh: Mesh) -> Basis:
    """Q9 scalar basis (3 x 3 Gauss) that defines the node numbering of all five fields."""
    return Basis(mesh, ElementQuad2(), intorder=5)


def assemble(mesh: Mesh, laminate: Laminate) -> tuple[Basis, sp.csr_matrix, sp.csr_matrix]:
    """Assemble K (N/m, N, N m blocks) and M (kg, kg m, kg m^2 blocks), size 5 N.

    Global DOF index ``f * N + node`` for field f in (u, v, w, rx, ry). Only the
    field-pair blocks the laminate couples are stored (`fem.element.element_blocks`);
    both matrices are exactly symmetric.
    """
    basis = plate_basis(mesh)
    Kb, Mb = element_blocks(mesh, laminate)
    edofs = np.asarray(basis.element_dofs, dtype=np.int64).T  # [E, 9]
    n = 5 * basis.N
    return basis, _assemble_blocks(Kb, edofs, basis.N, n), _assemble_blocks(Mb, edofs, basis.N, n)


def _assemble_blocks(blocks: Blocks, edofs: np.ndarray, N: int, n: int) -> sp.csr_matrix:
    """Sum the element field-pair blocks (upper triangle of pairs, mirrored) into a symmetric CSR [n, n]."""
    itype = np.int32 if n < 2**31 - 1 else np.int64
    nel = edofs.shape[0]
    r = np.broadcast_to(edofs[:, :, None], (nel, NNODE, NNODE)).astype(itype)
    c = np.broadcast_to(edofs[:, None, :], (nel, NNODE, NNODE)).astype(itype)
    rows, cols, vals = [], [], []
    for (f, h), b in blocks.items():
        rows.append((r + f * N).ravel())
        cols.append((c + h * N).ravel())
        vals.append(b.ravel())
        if f != h:
            rows.append(cols[-1])
            cols.append(rows[-2])
            vals.append(vals[-1])  # the same entries, row and column swapped
    A = sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)).tocsr()
    del rows, cols, vals
    A.sum_duplicates()
    # duplicates of (i, j) and (j, i) may be summed in different orders: average with the transpose
    # (same pattern, so only the values are combined)
    At = A.T.tocsr()
    At.sort_indices()
    A.data = 0.5 * (A.data + At.data)
    return A

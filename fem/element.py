"""MITC9 laminated Reissner-Mindlin plate element on scikit-fem bases.

Element choice
--------------
Nine-node biquadratic Lagrange quadrilateral (scikit-fem ``ElementQuad2``)
for all five fields ``[u, v, w, rx, ry]`` with the MITC9 transverse shear
interpolation (Bucalem & Bathe 1993; Bathe, *Finite Element Procedures*,
section 5.4): the covariant shear strain ``e_r`` is sampled at the 2 x 3
tying points ``r = +-1/sqrt(3)``, ``s = 0, +-sqrt(3/5)`` and ``e_s`` at the
transposed points, and interpolated from them (linear x quadratic
Lagrange) before integration. This removes shear locking (the thin-plate
limit is reached without the Kirchhoff constraint over-constraining the
displacement space) while keeping the element free of spurious
zero-energy modes, which plain or selective reduced integration of a Q9
does not. All terms (membrane, coupling, bending, assumed shear, mass) are
integrated with the full 3 x 3 Gauss rule. Quadratic shape functions give
eigenvalue convergence of order h^4 on smooth problems.

Kinematics (right-handed rotation vector ``(rx, ry)``)::

    u(z) = u0 + z ry,   v(z) = v0 - z rx,   w(z) = w0
    eps   = [u0,x,  v0,y,  u0,y + v0,x]
    kappa = [ry,x, -rx,y,  ry,y - rx,x]
    gamma = [w,x + ry,  w,y - rx]            (order [xz, yz])

There is no drilling rotation ``rz`` at plate nodes; a rigid footprint's
``rz`` is carried by the membrane field (see ``fem.mounts``).

Element DOFs are ordered field-major: local index ``f * 9 + i`` for field
``f`` (0..4 = u, v, w, rx, ry) and element node ``i``; global index
``f * N + node`` with N the number of Q9 nodes.
"""

from __future__ import annotations

import numpy as np
from skfem import Basis, ElementQuad2, Mesh

from .laminate import Laminate

U, V, W, RX, RY = range(5)
NNODE = 9
NDOF = 5 * NNODE

_G = np.sqrt(3.0 / 5.0)
GAUSS3 = np.array([-_G, 0.0, _G])
GAUSS3_W = np.array([5.0, 8.0, 5.0]) / 9.0
TIE2 = np.array([-1.0, 1.0]) / np.sqrt(3.0)


def _lagrange_weights(nodes: np.ndarray, x: np.ndarray) -> np.ndarray:
    """1-D Lagrange basis through ``nodes`` evaluated at ``x``: shape [len(x), len(nodes)]."""
    L = np.ones((len(x), len(nodes)))
    for j, xj in enumerate(nodes):
        for k, xk in enumerate(nodes):
            if k != j:
                L[:, j] *= (x - xk) / (xj - xk)
    return L


def _gauss_points() -> tuple[np.ndarray, np.ndarray]:
    """3 x 3 Gauss points in [-1, 1]^2 (r fastest) and their weights."""
    r, s = np.meshgrid(GAUSS3, GAUSS3, indexing="xy")
    wr, ws = np.meshgrid(GAUSS3_W, GAUSS3_W, indexing="xy")
    return np.vstack([r.ravel(), s.ravel()]), (wr * ws).ravel()


class _PointBasis:
    """Q9 shape functions, physical gradients and Jacobians at reference points.

    ``rs`` are points in [-1, 1]^2; scikit-fem's reference square is [0, 1]^2.
    Attributes: ``phi`` [9, E, P], ``grad`` [9, 2, E, P] (1/m), ``J`` [2, 2, E, P]
    with ``J[i, j] = dx_i / dX_j`` (X in the [0, 1] reference square).
    """

    def __init__(self, mesh: Mesh, rs: np.ndarray, weights: np.ndarray | None = None):
        X = 0.5 * (rs + 1.0)
        w = np.full(X.shape[1], 1.0) if weights is None else 0.25 * weights
        basis = Basis(mesh, ElementQuad2(), quadrature=(X, w))
        self.basis = basis
        self.phi = np.array([np.asarray(basis.basis[i][0]) for i in range(NNODE)])
        self.grad = np.array([basis.basis[i][0].grad for i in range(NNODE)])
        self.J = basis.mapping.DF(X)
        self.dx = basis.dx
        detJ = self.J[0, 0] * self.J[1, 1] - self.J[0, 1] * self.J[1, 0]
        self.detJ = detJ

    def covariant_shear(self, direction: int) -> np.ndarray:
        """Rows of the covariant shear strain ``e_X = (dx/dX_dir) . gamma``: [E, P, 45]."""
        Jd = self.J[:, direction]  # [2, E, P]: dx/dX_dir, dy/dX_dir
        dphi_ref = np.einsum("iep,niep->nep", Jd, self.grad)  # d phi / d X_dir
        nel, npt = self.phi.shape[1:]
        row = np.zeros((nel, npt, 5, NNODE))
        row[:, :, W, :] = dphi_ref.transpose(1, 2, 0)
        row[:, :, RY, :] = (Jd[0] * self.phi).transpose(1, 2, 0)
        row[:, :, RX, :] = (-Jd[1] * self.phi).transpose(1, 2, 0)
        return row.reshape(nel, npt, NDOF)


def _check_orientation(pb: _PointBasis) -> None:
    detJ = pb.detJ
    bad = ~((detJ > 0).all(axis=1) | (detJ < 0).all(axis=1)) | (np.abs(detJ) < 1e-14 * np.abs(detJ).max()).any(axis=1)
    if bad.any():
        idx = np.flatnonzero(bad)[:5]
        raise ValueError(
            f"mesh: {bad.sum()} element(s) are degenerate or non-convex (Jacobian changes sign), "
            f"e.g. element(s) {idx.tolist()}; fix the mesh (convex quadrilaterals only)"
        )


# generalized strains [eps_xx, eps_yy, gam_xy, kap_xx, kap_yy, kap_xy] as sums of d(field)/d(x_d):
# STRAIN[i, f, d] = coefficient of d(field f)/d(x, y)[d] in strain i (module docstring kinematics)
STRAIN = np.zeros((6, 5, 2))
STRAIN[0, U, 0] = STRAIN[1, V, 1] = STRAIN[2, U, 1] = STRAIN[2, V, 0] = 1.0
STRAIN[3, RY, 0] = STRAIN[5, RY, 1] = 1.0
STRAIN[4, RX, 1] = STRAIN[5, RX, 0] = -1.0
SHEAR_FIELDS = (W, RX, RY)

Blocks = dict[tuple[int, int], np.ndarray]
"""Element matrices by field pair: ``{(f, h): [E, 9, 9]}`` for ``f <= h``, only the pairs that are not zero."""


def element_blocks(mesh: Mesh, laminate: Laminate) -> tuple[Blocks, Blocks]:
    """Element stiffness and mass matrices (N/m, kg; field-major DOFs) as field-pair blocks.

    The stiffness is ``sum_{d, d'} C[f, h, d, d'] G_dd'`` (membrane, coupling and
    bending: ``C`` the ABD matrix seen from the field gradients, ``G_dd'`` the
    Gauss sums of basis-gradient products) plus the MITC9 shear term on the
    ``(w, rx, ry)`` fields. Pairs whose laminate terms are exactly zero (the
    membrane-bending blocks of a symmetric laminate: ``B = 0``, ``I1 = 0``)
    are left out, and so are their entries in the global matrices.
    """
    A, Bc, D = laminate.abd()
    As = laminate.shear()
    I0, I1, I2 = laminate.inertias()
    ABD = np.block([[A, Bc], [Bc, D]])

    rs, wq = _gauss_points()
    gp = _PointBasis(mesh, rs, wq)
    _check_orientation(gp)
    ng = gp.dx.shape[1]
    grad = np.ascontiguousarray(gp.grad.transpose(1, 2, 3, 0))  # [2, E, G, 9]
    wgrad_T = (grad * gp.dx[None, :, :, None]).transpose(0, 1, 3, 2)  # [2, E, 9, G]
    G = np.stack([np.stack([wgrad_T[d] @ grad[k] for k in range(2)]) for d in range(2)])  # [2, 2, E, 9, 9]
    C = np.einsum("ifd,ij,jhk->fhdk", STRAIN, ABD, STRAIN)  # [5, 5, 2, 2]
    K: Blocks = {}
    for f in range(5):
        for h in range(f, 5):
            if np.any(C[f, h]):
                K[f, h] = np.tensordot(C[f, h], G, axes=([0, 1], [0, 1]))

    # MITC9 assumed transverse shear on (w, rx, ry)
    ties_r = np.vstack([np.repeat(TIE2, 3), np.tile(GAUSS3, 2)])  # e_r: r in TIE2, s in GAUSS3
    ties_s = ties_r[::-1].copy()  # e_s: r in GAUSS3, s in TIE2
    er_t = _PointBasis(mesh, ties_r).covariant_shear(0)  # [E, 6, 45]
    es_t = _PointBasis(mesh, ties_s).covariant_shear(1)
    Lr = np.einsum("ga,gb->gab", _lagrange_weights(TIE2, rs[0]), _lagrange_weights(GAUSS3, rs[1])).reshape(ng, 6)
    Ls = np.einsum("ga,gb->gab", _lagrange_weights(GAUSS3, rs[0]), _lagrange_weights(TIE2, rs[1])).reshape(ng, 6)
    # ties_r ordering: index a*3 + b with a over TIE2 (r), b over GAUSS3 (s)
    # ties_s ordering: index a*3 + b with a over TIE2 (s), b over GAUSS3 (r) -> reorder to (r, s)
    Ls = np.einsum("gab->gba", Ls.reshape(ng, 3, 2)).reshape(ng, 6)
    cols = np.concatenate([np.arange(f * NNODE, (f + 1) * NNODE) for f in SHEAR_FIELDS])
    e_cov = np.stack([Lr @ er_t[:, :, cols], Ls @ es_t[:, :, cols]], axis=2)  # [E, G, 2, 27]
    Jinv_T = np.linalg.inv(gp.J.transpose(2, 3, 0, 1)).transpose(0, 1, 3, 2)  # [E, G, 2, 2]
    Bs = (Jinv_T @ e_cov).reshape(-1, 2 * ng, len(cols))  # [E, 2 G, 27]
    AsBs = ((As @ Jinv_T) @ e_cov) * gp.dx[:, :, None, None]
    Ks = Bs.transpose(0, 2, 1) @ AsBs.reshape(Bs.shape)  # [E, 27, 27]
    for i, f in enumerate(SHEAR_FIELDS):
        for j, h in enumerate(SHEAR_FIELDS[i:], start=i):
            block = Ks[:, i * NNODE:(i + 1) * NNODE, j * NNODE:(j + 1) * NNODE]
            K[f, h] = K[f, h] + block if (f, h) in K else block.copy()
    for f in range(5):  # exactly symmetric diagonal blocks
        K[f, f] = 0.5 * (K[f, f] + K[f, f].transpose(0, 2, 1))

    # consistent mass with rotary inertia and membrane-rotation coupling I1
    phi = np.ascontiguousarray(gp.phi.transpose(1, 2, 0))  # [E, G, 9]
    NN = (phi * gp.dx[:, :, None]).transpose(0, 2, 1) @ phi
    NN = 0.5 * (NN + NN.transpose(0, 2, 1))
    M: Blocks = {(U, U): I0 * NN, (V, V): I0 * NN, (W, W): I0 * NN, (RX, RX): I2 * NN, (RY, RY): I2 * NN}
    if I1 != 0.0:
        M[U, RY] = I1 * NN
        M[V, RX] = -I1 * NN
    return K, M


def element_matrices(mesh: Mesh, laminate: Laminate) -> tuple[np.ndarray, np.ndarray]:
    """Element stiffness and mass matrices, each [E, 45, 45] (N/m, kg; field-major DOFs), from `element_blocks`."""
    return tuple(dense_blocks(b) for b in element_blocks(mesh, laminate))


def dense_blocks(blocks: Blocks) -> np.ndarray:
    """Field-pair blocks (upper triangle) to full element matrices [E, 45, 45]."""
    nel = next(iter(blocks.values())).shape[0]
    out = np.zeros((nel, 5, NNODE, 5, NNODE))
    for (f, h), b in blocks.items():
        out[:, f, :, h, :] = b
        if h != f:
            out[:, h, :, f, :] = b.transpose(0, 2, 1)
    return out.reshape(nel, NDOF, NDOF)


def global_dofs(basis: Basis) -> np.ndarray:
    """Global DOF indices of every element, [E, 45] (field-major, see module doc)."""
    edofs = basis.element_dofs  # [9, E]
    return np.concatenate([edofs + f * basis.N for f in range(5)], axis=0).T

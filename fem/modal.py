"""Normal modes: sparse shift-invert generalized eigenproblem ``K phi = w^2 M phi``.

Mode-count rule: every mode with a frequency below ``cutoff_hz`` is kept
(the build step uses ``cutoff_factor x`` the highest analysis frequency,
4 x by default, so 1200 Hz for a 0-300 Hz grid), and at least ``min_modes``
flexible modes. The eigensolver is called with a growing number of modes
until the highest computed frequency exceeds the cut-off. Modes are
mass-normalized (``phi^T M phi = I``). The static contribution of all
truncated modes is recovered by the residual flexibility (``fem.frf``).

Eigensolver: shift-invert Lanczos, by blocks of ``LANCZOS_BLOCK`` solves on
large plates (`block_lanczos`: the factor is read once per block) or by
ARPACK one solve at a time (``scipy.sparse.linalg.eigsh``, the fallback);
both stop at the same Ritz-residual test (``EIGEN_TOL``) and give the same
modes (`tests/test_plate_block_lanczos.py`: frequencies 1e-9, shapes 1e-7).

Rigid-body modes (a free or partly supported plate) are counted by size,
never by sign: the leading eigenvalues ``lambda_i`` are rigid when
``|lambda_i| <= RIGID_TOL x lambda_f``, ``lambda_f`` the first eigenvalue
above them (the first flexible one). They are kept with ``omega = 0``
exactly and come first.

Reproducible shapes: the Lanczos start vector is a fixed deterministic
vector, and the basis of every group of equal eigenvalues (the rigid-body
modes, degenerate pairs of symmetric plates, single modes alike) is fixed
by the reference vectors ``R`` (``reference_vectors``): the shapes are
rotated so that ``Phi^T M R`` is symmetric positive definite (the polar
factor), which for a single mode is the sign rule ``phi^T M r > 0``. The
rule depends only on the eigenspace, not on what the solver returned, so
identical builds give identical arrays, symmetric shapes included.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import scipy.sparse as sp

    from .solvers import ShiftInvert

# SciPy is imported by the functions that solve (`normal_modes`, `membrane_energy_fraction`): `Modes` and
# `count_rigid` serve readers of plate files (the couple job), which then start without SciPy.

RIGID_TOL = 1e-6  # rigid-body mode: |lambda| <= RIGID_TOL x first flexible lambda (frequency ratio 1e-3)
DEGENERATE_TOL = 1e-8  # eigenvalues closer than this (relative) share one canonical basis
EIGEN_TOL = 1e-12  # converged: Ritz residual of S^-1 M below EIGEN_TOL x its eigenvalue (ARPACK's tol, the same test)
LANCZOS_BLOCK = 4  # block size: 4 solves at once cost 1.6x one (CHOLMOD, pyramid plate); needs 1.4x the vectors
EIGENSOLVERS = ("auto", "block", "arpack")
EIGENSOLVER_ENV = "CMGPLATE_EIGENSOLVER"  # forces "block" or "arpack" where normal_modes is asked for "auto"
BLOCK_MIN_DOFS = 40_000  # "auto": block Lanczos from here on (default plate, 22 k DOFs: as fast as ARPACK; pyramid
# plate, 76 k DOFs: 0.8 x ARPACK's CPU time in the build, docs/scale.md)
ILL_CONDITIONED = 1e3  # a Lanczos block whose Cholesky factor is worse conditioned is orthonormalized twice
LANCZOS_BASIS = 3  # block basis capped at 3 x ARPACK's ncv vectors (it needs 1.4-2.1 x), then ARPACK takes over


@dataclass
class Modes:
    """``omega`` [n] rad/s (ascending; the ``n_rigid`` rigid-body modes first, at exactly 0),
    ``shapes`` [ndof, n] mass-normalized.

    Axis order (the one used everywhere: modes, mount shapes, plate file): DOF
    first, mode last, so column ``k`` of ``shapes`` is mode ``k``.
    """

    omega: np.ndarray
    shapes: np.ndarray
    n_rigid: int = 0

    @property
    def frequency_hz(self) -> np.ndarray:
        return self.omega / (2.0 * np.pi)

    def __len__(self) -> int:
        return len(self.omega)


def reference_vectors(n: int, k: int) -> np.ndarray:
    """Fixed, aperiodic reference vectors [n, k] (no symmetry of any mesh numbering)."""
    i = np.arange(1, n + 1, dtype=float)[:, None]
    j = np.arange(1, k + 1, dtype=float)[None, :]
    return np.sin(2.399963229728653 * i * j + 0.5 * j) + 0.3 * np.cos(0.7548776662466927 * i * j**2)


def count_rigid(eigenvalues: np.ndarray, tol: float = RIGID_TOL) -> int:
    """Number of leading rigid-body eigenvalues in ascending ``eigenvalues`` (rad^2/s^2).

    The largest ``r`` such that every ``|lambda_0..r-1| <= tol x lambda_r`` with
    ``lambda_r > 0`` (``lambda_r``: the first flexible eigenvalue). Returns
    ``len(eigenvalues)`` when no computed eigenvalue is clearly flexible.
    """
    lam = np.asarray(eigenvalues, dtype=float)
    top = np.maximum.accumulate(np.abs(lam))  # max |lambda_0..i|
    best = 0
    for r in range(1, len(lam)):
        if lam[r] > 0 and top[r - 1] <= tol * lam[r]:
            best = r
    if best == 0 and len(lam) and np.all(np.abs(lam) <= tol * max(np.abs(lam).max(), 1e-300)):
        return len(lam)
    return best


def canonical_basis(shapes: np.ndarray, M: sp.spmatrix, eigenvalues: np.ndarray, n_rigid: int) -> np.ndarray:
    """Shapes [ndof, n] with the basis of each equal-eigenvalue group fixed (module docstring)."""
    n, m = shapes.shape
    groups: list[list[int]] = [list(range(n_rigid))] if n_rigid else []
    for i in range(n_rigid, m):
        same = i > n_rigid and eigenvalues[i] - eigenvalues[i - 1] <= DEGENERATE_TOL * abs(eigenvalues[i])
        if same:
            groups[-1].append(i)
        else:
            groups.append([i])
    k_max = max((len(g) for g in groups), default=1)
    C_all = (M @ reference_vectors(n, k_max)).T @ shapes  # [k_max, m]: (M R)^T Phi, one product for all groups
    rotation = np.eye(m)
    for g in groups:
        C = C_all[: len(g), g].T  # [k, k] = Phi_g^T M R_k
        U, _, Vt = np.linalg.svd(C)
        rotation[np.ix_(g, g)] = U @ Vt  # polar factor: Phi^T M R becomes symmetric positive definite
    out = shapes @ rotation
    return out


def block_lanczos(solve, K: sp.spmatrix, M: sp.spmatrix, sigma: float, k: int, start: np.ndarray,
                  max_vectors: int, tol: float = EIGEN_TOL) -> tuple[np.ndarray, np.ndarray] | None:
    """The ``k`` lowest eigenpairs of ``(K, M)`` by shift-invert block Lanczos: eigenvalues [k] (rad^2/s^2,
    ascending) and M-orthonormal vectors [n, k]; None when it does not converge (the caller's fallback).

    ``solve(B)``: ``S^-1 B`` for a block ``B`` [n, b], ``S = K - sigma M`` (`fem.solvers.ShiftInvert`). The
    operator ``S^-1 M`` (self-adjoint in the M inner product, eigenvalues ``theta = 1 / (lambda - sigma)``)
    is applied to ``b = start.shape[1]`` vectors per step, so the factor is read once per block instead of
    once per vector: that reading is what a shift-invert eigen solve costs. ``start`` [n, b]: the first
    block (fixed, so results are reproducible). Each new block is taken orthogonal to the last two blocks
    (the block tridiagonal recurrence ``T``) and to the whole basis (classical Gram-Schmidt, a second pass
    when the two left less than ``1/sqrt 2`` of a column's norm after the solve), then M-orthonormalized (Cholesky
    of its Gram matrix: ``W = V R``). A Ritz pair ``(theta, Q y)`` has converged when its residual
    ``|| R y_last ||_M`` is at most ``tol x theta``: the test ARPACK applies to its Ritz estimates. Returned
    only if the vectors are M-orthonormal (1e-8) and their Rayleigh quotients ``x^T K x / x^T M x`` equal the
    eigenvalues (1e-8 of ``max |lambda| + |sigma|``: rigid-body modes' ``x^T K x`` is round-off): a check
    of the result independent of the recurrence. None also when the basis would exceed ``max_vectors``
    vectors, a block loses rank or the basis does not fit in memory. The basis grows by doubling from
    ``max_vectors / LANCZOS_BASIS`` rows (ARPACK's), so memory follows the vectors used.
    """
    import scipy.linalg as sla

    n, b = start.shape
    Q = np.empty((0, n))  # basis vectors as rows, one contiguous row block per step
    T = np.zeros((0, 0))  # the recurrence's projection of S^-1 M: block tridiagonal

    def grow(rows: int) -> bool:
        """Room for ``rows`` basis vectors in ``Q`` and ``T`` (False when memory refuses)."""
        nonlocal Q, T
        if rows <= len(Q):
            return True
        rows = min(max_vectors, max(rows, 2 * len(Q), max_vectors // LANCZOS_BASIS))
        try:
            Q2, T2 = np.empty((rows, n)), np.zeros((rows, rows))
        except MemoryError:
            return False
        Q2[:len(Q)] = Q
        T2[:len(T), :len(T)] = T
        Q, T = Q2, T2
        return True

    def cholesky_qr(W: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        MW = np.asarray(M @ W)
        G = W.T @ MW
        try:
            R = np.linalg.cholesky(0.5 * (G + G.T)).T  # W = V R with V^T M V = I
        except np.linalg.LinAlgError:
            return None
        Rinv = sla.solve_triangular(R, np.eye(b))
        return W @ Rinv, MW @ Rinv, R

    def m_orthonormal(W: np.ndarray, m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """``W = V R``; an ill-conditioned block (Cholesky QR loses ``eps cond(R)^2`` of orthogonality) is
        orthogonalized to the basis ``Q[:m]`` and factored once more (``R = R2 R1``)."""
        out = cholesky_qr(W)
        if out is None or np.linalg.cond(out[2]) < ILL_CONDITIONED:
            return out
        V, MV, R1 = out
        V = V - Q[:m].T @ (Q[:m] @ MV)
        again = cholesky_qr(V)
        return None if again is None else (again[0], again[1], again[2] @ R1)

    block = m_orthonormal(start, 0)
    m = 0
    while block is not None:
        V, MV, _ = block
        if not grow(m + b):
            return None
        Q[m:m + b] = V.T
        W = solve(MV)  # [n, b] = S^-1 M V
        A = MV.T @ W
        T[m:m + b, m:m + b] = 0.5 * (A + A.T)
        m += b
        before = np.einsum("ij,ij->j", W, W)  # squared norms
        W -= V @ T[m - b:m, m - b:m]
        if m > b:
            W -= Q[m - 2 * b:m - b].T @ T[m - 2 * b:m - b, m - b:m]
        for _ in range(2):
            W -= Q[:m].T @ (Q[:m] @ np.asarray(M @ W))
            after = np.einsum("ij,ij->j", W, W)
            if np.all(after >= 0.5 * before):  # kept at least 1/sqrt(2) of its norm (squares: 1/2)
                break
            before = after
        block = m_orthonormal(W, m)
        if block is None:
            return None
        R = block[2]
        theta, Y = np.linalg.eigh(T[:m, :m])
        theta, Y = theta[::-1], Y[:, ::-1]
        if m >= k and np.all(np.linalg.norm(R @ Y[m - b:m, :k], axis=0) <= tol * np.abs(theta[:k])):
            lam = sigma + 1.0 / theta[:k]  # ascending
            X = Q[:m].T @ Y[:, :k]
            MX = np.asarray(M @ X)
            orthonormal = np.abs(X.T @ MX - np.eye(k)).max() <= 1e-8
            rayleigh = np.einsum("im,im->m", X, np.asarray(K @ X)) / np.einsum("im,im->m", X, MX)
            agree = np.abs(rayleigh - lam) <= 1e-8 * (np.abs(lam).max() + abs(sigma))
            return (lam, X) if orthonormal and np.all(agree) else None
        if m + b > max_vectors or not grow(m + b):
            return None
        T[m:m + b, m - b:m] = R
        T[m - b:m, m:m + b] = R.T
    return None


def eigensolver_for(n: int, eigensolver: str = "auto") -> str:
    """``"block"`` or ``"arpack"`` for a problem of ``n`` DOFs (`normal_modes`' ``eigensolver``)."""
    import os

    if eigensolver == "auto":
        eigensolver = os.environ.get(EIGENSOLVER_ENV, "").strip() or ("block" if n >= BLOCK_MIN_DOFS else "arpack")
        where = f"environment variable {EIGENSOLVER_ENV}"
    else:
        where = "eigensolver"
    if eigensolver not in EIGENSOLVERS[1:]:
        raise ValueError(f"{where} must be one of {EIGENSOLVERS[1:]}, got {eigensolver!r}")
    return eigensolver


def normal_modes(
    K: sp.spmatrix,
    M: sp.spmatrix,
    cutoff_hz: float,
    min_modes: int = 20,
    shift_hz: float = -1.0,
    max_modes: int = 2000,
    shift_invert: ShiftInvert | None = None,
    fixed_dofs=None,
    eigensolver: str = "auto",
) -> Modes:
    """Modes of (K, M) up to ``cutoff_hz`` (at least ``min_modes`` flexible ones), rigid-body modes first.

    ``shift_hz``: the shift-invert point; a negative value means the shift
    ``sigma = -(2 pi |shift_hz|)^2``, which keeps ``K - sigma M`` positive
    definite also for free (singular-K) plates. ``shift_invert``: an existing
    factorization of ``K - sigma M`` to reuse (`fem.solvers.ShiftInvert`; its
    shift is used). ``fixed_dofs``: solve the problem with these DOFs fixed
    (fixed-interface modes) from the same factorization (DOF indices, or
    `fem.solvers.References`: every reference DOF ``B^T u`` held at 0); the
    shapes are then full-length vectors, zero at ``fixed_dofs``. The Lanczos start vector is
    fixed (``reference_vectors``), so repeated runs give identical modes.

    ``eigensolver``: ``"block"`` (`block_lanczos`, blocks of ``LANCZOS_BLOCK`` solves; ARPACK if it
    does not converge within ``LANCZOS_BASIS`` x ARPACK's basis, with ``fixed_dofs``, a positive shift
    or fewer than 10 x that basis DOFs), ``"arpack"`` (``scipy.sparse.linalg.eigsh``, one solve at a
    time) or ``"auto"``: the environment variable ``CMGPLATE_EIGENSOLVER`` if set, else block from
    ``BLOCK_MIN_DOFS`` DOFs on (below it the two cost the same, `bench/plate.py --eigen`).
    """
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    from .solvers import References, ShiftInvert, one_blas_thread

    n = K.shape[0]
    method = eigensolver_for(n, eigensolver)
    fixed = None if fixed_dofs is None else References.of(n, fixed_dofs)
    sigma = -((2.0 * np.pi * shift_hz) ** 2) if shift_hz < 0 else (2.0 * np.pi * shift_hz) ** 2
    M = sp.csr_matrix(M)
    if shift_invert is None and sigma < 0:
        shift_invert = ShiftInvert(K, M, sigma)
    if shift_invert is not None:
        sigma = shift_invert.sigma
        op = shift_invert.operator() if fixed is None else shift_invert.constrained(fixed)
    else:  # shift inside the spectrum: K - sigma M is indefinite, general sparse LU
        if fixed_dofs is not None:
            raise ValueError("fixed_dofs needs a negative shift (shift_hz < 0)")
        lu = spla.splu((sp.csc_matrix(K) - sigma * sp.csc_matrix(M)).tocsc())
        op = spla.LinearOperator((n, n), matvec=lu.solve, dtype=float)
    n_free = n - (0 if fixed is None else len(fixed))
    v0 = reference_vectors(n, 1)[:, 0]
    if fixed is not None:
        v0 = fixed.project(v0)
    k_max = min(max_modes, n_free - 2)
    k = min(max(min_modes, 1), k_max)
    while True:
        ncv = min(n_free - 1, max(2 * k + 1, k + 40))
        # the vector work is memory bound: BLAS threads only add contention (10x slower on a busy machine)
        with one_blas_thread():
            found = None
            cap = LANCZOS_BLOCK * (LANCZOS_BASIS * ncv // LANCZOS_BLOCK)
            if shift_invert is not None and fixed is None and n >= 10 * cap and method == "block":
                found = block_lanczos(shift_invert.solve, K, M, sigma, k, reference_vectors(n, LANCZOS_BLOCK), cap)
            if found is not None:
                vals, vecs = found
            else:
                vals, vecs = spla.eigsh(K, k=k, M=M, sigma=sigma, which="LM", OPinv=op, ncv=ncv, tol=EIGEN_TOL, v0=v0)
        order = np.argsort(vals)
        vals, vecs = vals[order], vecs[:, order]
        n_rigid = count_rigid(vals)
        f_top = np.sqrt(max(vals[-1], 0.0)) / (2 * np.pi)
        enough = n_rigid < len(vals) and len(vals) - n_rigid >= min_modes and f_top >= cutoff_hz
        if enough or k >= k_max:
            break
        if f_top >= cutoff_hz and 0 < n_rigid < len(vals):  # short only of flexible modes (rigid-body modes counted)
            k = min(n_rigid + min_modes, k_max)
        else:
            k = min(2 * k, k_max)
    if n_rigid == len(vals):
        raise ValueError(f"no flexible mode among the {len(vals)} lowest: the plate has no stiffness")
    if k_max == max_modes and not enough and f_top < cutoff_hz:
        raise ValueError(f"the mode search reached its cap of {max_modes} modes at {f_top:.4g} Hz, below its cut-off "
                         f"{cutoff_hz:.4g} Hz (modes.cutoff_factor x frequency.stop_hz): lower frequency.stop_hz or "
                         "modes.cutoff_factor, or check that the plate's lengths are in metres")
    vals = vals.copy()
    vals[:n_rigid] = 0.0
    if np.any(vals[n_rigid:] <= 0.0):
        raise ValueError("a flexible eigenvalue is not positive: the stiffness matrix is indefinite")
    keep = np.sqrt(vals) / (2 * np.pi) <= cutoff_hz
    keep[: min(n_rigid + min_modes, len(vals))] = True
    vals, vecs = vals[keep], vecs[:, keep]
    mnorm = np.sqrt(np.einsum("im,im->m", vecs, M @ vecs))
    vecs = canonical_basis(vecs / mnorm, M, vals, n_rigid)
    return Modes(omega=np.sqrt(vals), shapes=vecs, n_rigid=n_rigid)


def membrane_energy_fraction(K: sp.spmatrix, full_shapes: np.ndarray, n_nodes: int) -> np.ndarray:
    """Share of each mode's strain energy in the in-plane (u, v) field, [n] in [0, 1].

    ``K`` is the full plate stiffness (5 N DOFs, index ``field * N + node`` for
    fields u, v, w, rx, ry); ``full_shapes`` [5 N, n]. The energy of the
    (u, v) block over that of the (u, v) block plus the (w, rx, ry) block (the
    membrane-bending coupling of an unsymmetric laminate is not attributed).
    Rigid-body modes (no strain energy) give 0.
    """
    import scipy.sparse as sp

    m = 2 * n_nodes
    K = sp.csr_matrix(K)
    Xm, Xb = full_shapes[:m], full_shapes[m:]
    em = np.einsum("im,im->m", Xm, K[:m, :m] @ Xm)
    eb = np.einsum("im,im->m", Xb, K[m:, m:] @ Xb)
    total = em + eb
    scale = max(np.abs(total).max(), 1e-300)
    return np.where(total > 1e-9 * scale, em / np.where(total > 0, total, 1.0), 0.0)


def mode_kinds(n_rigid: int, membrane_fraction: np.ndarray) -> list[str]:
    """``"rigid"``, ``"in-plane"`` (membrane energy fraction > 0.5) or ``"bending"`` per mode."""
    return ["rigid" if i < n_rigid else ("in-plane" if f > 0.5 else "bending")
            for i, f in enumerate(membrane_fraction)]

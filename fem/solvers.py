"""Sparse factorizations of the plate system, made once and reused.

The plate build needs three kinds of solves with the same matrices: the
shift-invert eigen solve of ``(K, M)``, the static solutions ``K^-1 E`` at the
mount DOFs (residual flexibility, Craig-Bampton constraint modes) and the
shift-invert eigen solve of the fixed-interface problem ``(K_ii, M_ii)``.
`ShiftInvert` factors the symmetric positive definite ``S = K - sigma M``
(``sigma < 0``, so ``S`` is SPD also for a free plate) once and provides all
three:

- ``solve(b)``: ``S^-1 b``;
- ``static_solutions(dofs)``: ``K^-1 E`` by iterative refinement on ``S``
  (``K = S + sigma M``; the error falls by ``|sigma| / (w_1^2 + |sigma|)`` per
  step, about 1e-6 for a clamped plate, so two or three steps reach rounding);
  a singular ``K`` (rigid-body freedom) does not converge and raises;
- ``constrained(dofs)``: the operator ``E_i (S_ii)^-1 E_i^T`` of the problem
  with ``dofs`` fixed, from the same factor by a rank-``len(dofs)``
  correction: ``x = S^-1 g - X (X_b)^-1 (S^-1 g)_b`` with ``X = S^-1 E_b``.

Backends (`SPDFactor`), in the order ``"auto"`` tries them:

1. ``"pardiso"``: Intel MKL PARDISO, sparse Cholesky with nested-dissection
   ordering and MKL's optimized BLAS (`fem.pardiso`; extra ``pardiso``, the
   ~230 MB ``mkl`` wheel).
2. ``"cholmod"``: supernodal Cholesky (CHOLMOD, through the ``cholespy``
   wheel, extra ``fast``; that wheel bundles the reference BLAS).
3. ``"superlu"``: SciPy's SuperLU in symmetric mode (minimum-degree ordering
   of ``A + A^T``, diagonal pivots: an SPD matrix needs no pivoting), always
   available.

``"auto"`` picks the backend named by the environment variable
``CMGPLATE_SOLVER`` if set, else the first installed one.

Sparse factorizations, triangular solves and ARPACK make many small BLAS
calls; with OpenBLAS threads on a busy 2-core machine these spin against
each other (a 4866-DOF complex SuperLU factorization: 15 s instead of 0.4 s
at load 14). `one_blas_thread` runs them with one BLAS thread.
"""

from __future__ import annotations

import os

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from threadpoolctl import threadpool_limits

try:  # optional: pip install cmgplate[fast]
    import cholespy
except ImportError:  # pragma: no cover - depends on the environment
    cholespy = None

from . import pardiso

BACKENDS = ("auto", "pardiso", "cholmod", "superlu")


def one_blas_thread() -> threadpool_limits:
    """Context manager: BLAS limited to one thread inside (see the module docstring)."""
    return threadpool_limits(limits=1, user_api="blas")


class SingularStiffness(ValueError):
    """``K`` has a null space (rigid-body freedom): no static solution exists."""


def available_backends() -> list[str]:
    """Backends installed here, fastest first."""
    return (["pardiso"] if pardiso.available() else []) + (["cholmod"] if cholespy is not None else []) + ["superlu"]


class SPDFactor:
    """Factorization of a sparse symmetric positive definite matrix ``A [n, n]``.

    ``solve(b)`` accepts ``b [n]`` or ``[n, k]`` (float64) and returns ``A^-1 b``
    of the same shape. ``backend`` in `BACKENDS`; ``self.backend`` is the one used.
    """

    def __init__(self, A: sp.spmatrix, backend: str = "auto") -> None:
        if backend not in BACKENDS:
            raise ValueError(f"solver backend must be one of {BACKENDS}, got {backend!r}")
        if backend == "auto":
            backend = os.environ.get("CMGPLATE_SOLVER", "").strip() or available_backends()[0]
            if backend not in BACKENDS[1:]:
                raise ValueError(f"environment variable CMGPLATE_SOLVER must be one of {BACKENDS[1:]}, got {backend!r}")
        if backend == "cholmod" and cholespy is None:
            raise ValueError("solver backend 'cholmod' needs the cholespy package (pip install cmgplate[fast])")
        if backend == "pardiso" and not pardiso.available():
            raise ValueError("solver backend 'pardiso' needs Intel MKL (pip install cmgplate[pardiso])")
        A = sp.csc_matrix(A)
        self.n = A.shape[0]
        self.backend = backend
        if backend == "pardiso":
            self._pardiso = pardiso.PardisoCholesky(A)
        elif backend == "cholmod":
            A.sort_indices()
            try:
                self._chol = cholespy.CholeskySolverD(
                    self.n, A.indptr.astype(np.int32), A.indices.astype(np.int32),
                    np.ascontiguousarray(A.data, dtype=np.float64), cholespy.MatrixType.CSC)
            except (ValueError, RuntimeError) as exc:
                raise np.linalg.LinAlgError(f"sparse Cholesky failed (matrix not positive definite?): {exc}") from exc
        else:
            with one_blas_thread():
                self._lu = spla.splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                                     options={"SymmetricMode": True})

    def solve(self, b: np.ndarray) -> np.ndarray:
        """``A^-1 b`` for ``b [n]`` or ``[n, k]``."""
        b = np.ascontiguousarray(b, dtype=np.float64)
        if self.backend == "superlu":
            return self._lu.solve(b)
        if self.backend == "pardiso":
            return self._pardiso.solve(b)
        x = np.empty_like(b)
        self._chol.solve(b, x)
        return x


class ShiftInvert:
    """One factorization of ``S = K - sigma M`` (``sigma`` [rad^2/s^2], < 0) and the solves built on it."""

    def __init__(self, K: sp.spmatrix, M: sp.spmatrix, sigma: float, backend: str = "auto") -> None:
        if not sigma < 0:
            raise ValueError(f"shift sigma must be < 0 rad^2/s^2 so that K - sigma M is positive definite, got {sigma!r}")
        self.K = sp.csr_matrix(K)
        self.M = sp.csr_matrix(M)
        self.sigma = float(sigma)
        self.n = self.K.shape[0]
        self.factor = SPDFactor((self.K - self.sigma * self.M).tocsc(), backend)
        self.n_solves = 0
        """Number of right-hand sides solved so far (for benchmarks)."""

    def solve(self, b: np.ndarray) -> np.ndarray:
        """``S^-1 b`` for ``b [n]`` or ``[n, k]``."""
        self.n_solves += 1 if b.ndim == 1 else b.shape[1]
        return self.factor.solve(b)

    def operator(self) -> spla.LinearOperator:
        """``S^-1`` as the ``OPinv`` of a shift-invert ``eigsh``."""
        return spla.LinearOperator((self.n, self.n), matvec=self.solve, matmat=self.solve, dtype=float)

    def unit_solutions(self, dofs: np.ndarray) -> np.ndarray:
        """``S^-1 E`` [n, len(dofs)] for unit loads at ``dofs``."""
        E = np.zeros((self.n, len(dofs)))
        E[dofs, np.arange(len(dofs))] = 1.0
        return self.solve(E)

    def static_solutions(self, dofs: np.ndarray, rtol: float = 1e-12, max_steps: int = 20) -> np.ndarray:
        """``X0 = K^-1 E`` [n, len(dofs)] by iterative refinement ``X += S^-1 (E - K X)``.

        Stops when the correction is below ``rtol`` times ``|X|`` (max norms). Raises
        `SingularStiffness` when the corrections stop shrinking before that
        (``K`` singular or nearly so: rigid-body freedom).
        """
        E = np.zeros((self.n, len(dofs)))
        E[dofs, np.arange(len(dofs))] = 1.0
        X = self.solve(E)
        prev = np.inf
        for _ in range(max_steps):
            D = self.solve(E - self.K @ X)
            X += D
            step, size = float(np.abs(D).max()), float(np.abs(X).max())
            if not np.isfinite(step) or not np.isfinite(size):
                break
            if step <= rtol * size:
                return X
            if step > 0.5 * prev:
                break
            prev = step
        raise SingularStiffness(
            "the plate stiffness is singular (rigid-body freedom): clamp or support at least one edge "
            "(boundary.default / boundary.edges)"
        )

    def constrained(self, dofs: np.ndarray) -> spla.LinearOperator:
        """``E_i (S_ii)^-1 E_i^T`` on the full space: the shift-invert operator with ``dofs`` fixed.

        The result of every application is zero at ``dofs``; used with the full
        ``M`` it is the shift-invert operator of the fixed-interface problem
        ``(K_ii, M_ii)`` (module docstring).
        """
        dofs = np.asarray(dofs)
        X = self.unit_solutions(dofs)
        Xb_inv = np.linalg.inv(X[dofs])

        def apply(g: np.ndarray) -> np.ndarray:
            y = self.solve(g)
            y -= X @ (Xb_inv @ y[dofs])
            y[dofs] = 0.0
            return y

        return spla.LinearOperator((self.n, self.n), matvec=apply, matmat=apply, dtype=float)

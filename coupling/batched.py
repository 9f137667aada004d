"""Stacks of small dense matrices stored entry-major: ``[m, n, *samples]`` (the samples last, contiguous).

NumPy's stacked ``solve``/``inv``/``matmul`` make one LAPACK or BLAS call per
6 x 6 matrix, a few microseconds each, however little arithmetic it holds.
Stored entry-major, the same work is a few dozen NumPy passes over
length-``N`` vectors (one per matrix entry or row), which costs about as much
as the arithmetic itself. Used by the fast CMG-on-base coupling
(`pipelines.cmg_receptance`); the generic engine (`coupling.Assembly`) keeps
the stacked layout.

- `solve`: Gaussian elimination with partial pivoting (the LAPACK ``zgesv``
  algorithm, pivots chosen by ``|Re| + |Im|`` as ``izamax`` does), any number
  of right-hand sides eliminated together with the matrix, and the ratio of
  the largest to the smallest pivot magnitude (a cheap lower estimate of the
  condition number) for each sample.
- `equilibration`: the symmetric scaling ``D A D`` of `coupling._linalg`.
- `matmul`: products; `transpose_samples` / `entry_major` convert from and to the
  stacked layout ``[*samples, m, n]``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def entry_major(A: NDArray) -> NDArray:
    """``[*samples, m, n]`` -> ``[m, n, *samples]`` (a copy, contiguous)."""
    return np.ascontiguousarray(np.moveaxis(A, (-2, -1), (0, 1)))


def transpose_samples(A: NDArray) -> NDArray:
    """``[m, n, *samples]`` -> ``[*samples, m, n]`` (a copy, contiguous)."""
    return np.ascontiguousarray(np.moveaxis(A, (0, 1), (-2, -1)))


def _magnitude(a: NDArray) -> NDArray[np.float64]:
    """``|Re| + |Im|``: within a factor sqrt(2) of ``|a|`` and cheaper (the BLAS pivot measure)."""
    if not np.iscomplexobj(a):
        return np.abs(a)
    return np.abs(a.real) + np.abs(a.imag)


def matmul(A: NDArray, B: NDArray, out: NDArray | None = None) -> NDArray:
    """``C[i, k] = sum_j A[i, j] B[j, k]`` per sample; ``A [m, n, ...]``, ``B [n, k, ...]`` broadcast over samples.

    Entries of ``A`` that are zero in every sample (e.g. the zeros of a rotation
    matrix) are skipped when ``A`` is real.
    """
    m, n = A.shape[:2]
    k = B.shape[1]
    shape = np.broadcast_shapes(A.shape[2:], B.shape[2:])
    dtype = np.result_type(A, B)
    if out is None:
        out = np.empty((m, k) + shape, dtype=dtype)
    nonzero = np.ones((m, n), dtype=bool) if np.iscomplexobj(A) else np.any(A != 0, axis=tuple(range(2, A.ndim)))
    tmp = np.empty((k,) + shape, dtype=dtype)
    for i in range(m):
        cols = np.flatnonzero(nonzero[i])
        if cols.size == 0:
            out[i] = 0
            continue
        np.multiply(A[i, cols[0]], B[cols[0]], out=out[i])
        for j in cols[1:]:
            np.multiply(A[i, j], B[j], out=tmp)
            out[i] += tmp
    return out


def equilibration(A: NDArray) -> NDArray[np.float64]:
    """``d [m, ...]`` with ``D A D`` equilibrated: ``d_i = 1 / sqrt(max(row i max, column i max))`` of ``|a|``."""
    a = _magnitude(A)
    s = a.max(axis=1)
    np.maximum(s, a.max(axis=0), out=s)
    s[s <= 0] = 1.0
    return 1.0 / np.sqrt(s)


def _span(idx: list[int]) -> slice | NDArray[np.intp]:
    """A slice for consecutive indices (basic indexing: views, no copies), else the index array."""
    if idx and idx[-1] - idx[0] == len(idx) - 1:
        return slice(idx[0], idx[-1] + 1)
    return np.array(idx, dtype=np.intp)


def solve(A: NDArray, B: NDArray) -> tuple[NDArray[np.complex128], NDArray[np.float64]]:
    """``X = A^-1 B`` per sample and the pivot ratio ``max |u_jj| / min |u_jj|`` of the LU factors.

    ``A [m, m, ...]``, ``B [m, k, ...]`` (same sample shape). Entries that are
    zero in every sample stay untouched: the elimination follows the union of
    the sparsity patterns over the samples (pivoting rows share their
    patterns), so a sparse dynamic stiffness (a few couplings per DOF) costs
    little more than its nonzeros. A sample with an exactly singular matrix
    gets a ratio of ``inf`` (and non-finite ``X``).
    """
    m, k = A.shape[0], B.shape[1]
    samples = A.shape[2:]
    n = int(np.prod(samples, dtype=np.int64))
    M = np.empty((m, m + k, n), dtype=np.complex128)
    M[:, :m] = A.reshape(m, m, n)
    M[:, m:] = B.reshape(m, k, n)
    nz = np.any(M != 0, axis=2)  # [m, m + k] structural pattern (union over samples)
    inv_pivot = np.empty((m, n), dtype=np.complex128)
    pivot_mag = np.empty((m, n))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for j in range(m):
            below = [i for i in range(j + 1, m) if nz[i, j]]
            if below:
                cand = np.array([j] + below)
                p = np.argmax(_magnitude(M[cand, j]), axis=0)
                swap = np.flatnonzero(p)
                if swap.size:
                    rows = cand[p[swap]]
                    row_j = M[j, j:, swap]  # [s, m + k - j] (fancy indexing puts the samples first)
                    M[j, j:, swap] = M[rows, j:, swap]
                    M[rows, j:, swap] = row_j
                    nz[cand, j:] = nz[cand, j:].any(axis=0)
            piv = M[j, j]
            pivot_mag[j] = _magnitude(piv)
            np.divide(1.0, piv, out=inv_pivot[j])
            cols = [c for c in range(j + 1, m + k) if nz[j, c]]
            if below and cols:
                r, c = _span(below), _span(cols)
                l = M[r, j] * inv_pivot[j]  # [rows, n]
                if isinstance(r, slice) and isinstance(c, slice):
                    M[r, c] -= l[:, None] * M[j, None, c]
                else:
                    ix = np.ix_(np.arange(m)[r], np.arange(m + k)[c])
                    M[ix] -= l[:, None] * M[j, c][None]
                nz[np.ix_(below, cols)] = True
        X = M[:, m:]
        row = np.empty((k, n), dtype=np.complex128)
        for i in range(m - 1, -1, -1):
            for c in range(i + 1, m):
                if nz[i, c]:
                    np.multiply(M[i, c], X[c], out=row)
                    X[i] -= row
            X[i] *= inv_pivot[i]
        ratio = pivot_mag.max(axis=0) / pivot_mag.min(axis=0)
    ratio[~np.isfinite(ratio)] = np.inf
    return X.reshape((m, k) + samples), ratio.reshape(samples)

"""Stacks of small dense matrices stored entry-major: ``[m, n, *samples]`` (the samples last, contiguous).

NumPy's stacked ``solve``/``inv``/``matmul`` make one LAPACK or BLAS call per
6 x 6 matrix, a few microseconds each, however little arithmetic it holds.
Stored entry-major, the same work is a few dozen NumPy passes over
length-``N`` vectors (one per matrix entry or row), which costs about as much
as the arithmetic itself. Used by the fast CMG-on-base coupling
(`pipelines.cmg_receptance`); the generic engine (`coupling.Assembly`) keeps
the stacked layout.

- `solve_unpivoted_in_place`: Gaussian elimination without row exchanges of
  the augmented stack ``[A | B]`` in place (any number of right-hand sides,
  one NumPy call per row of each rank-one update, scratch arrays reusable
  from call to call through `workspace_array`), with the growth factor that
  tells which samples to re-solve with a pivoting solver and the ratio of the
  largest to the smallest pivot magnitude (a cheap condition estimate:
  ``kappa >= |u_11| / |u_mm|``) for each sample; `solve_unpivoted` the same
  on a copy. Passive flexibilities and dynamic stiffnesses rarely need row
  exchanges once equilibrated.
- `solve_unpivoted_sparse_in_place`: the same following a structural pattern
  (entries zero in every sample are skipped, with their fill-in), so a
  sparse 12 x 12 dynamic stiffness costs little more than its nonzeros.
- `transpose_samples` / `entry_major` convert from and to the stacked layout
  ``[*samples, m, n]`` (where NumPy's own stacked ``matmul`` is fast).

On the 6 x 6 interface stack of the default couple run (57 600 samples, 6
right-hand sides, blocks of 7200, one thread, 2-core Xeon at load 0.9) the
in-place elimination, growth and back substitution take 1.3-1.4 us of CPU
per sample (about 0.08 s), against 3.6 us for ``np.linalg.solve`` (one
LAPACK call per sample); 1.4 % of the samples have a growth factor above 10
and are re-solved with LAPACK. The results agree with LAPACK's to 1e-13 per
sample.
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


def _augmented(A: NDArray, B: NDArray) -> tuple[NDArray[np.complex128], tuple[int, ...]]:
    """The working copy ``[A | B]`` as ``[m, m + k, N]`` and the sample shape."""
    m, k = A.shape[0], B.shape[1]
    samples = A.shape[2:]
    n = int(np.prod(samples, dtype=np.int64))
    M = np.empty((m, m + k, n), dtype=np.complex128)
    M[:, :m] = A.reshape(m, m, n)
    M[:, m:] = B.reshape(m, k, n)
    return M, samples


def _back_substitute(M: NDArray, inv_pivot: NDArray, nz: NDArray | None = None, work: dict | None = None) -> NDArray:
    """Solve the eliminated ``[U | C]`` in place: ``X = U^-1 C`` (``[m, k, N]``, a view of ``M``); ``nz`` skips
    the structural zeros of U. One product and one subtraction per entry of U, through a small scratch row
    (it stays in cache)."""
    m = M.shape[0]
    X = M[:, m:]
    row = workspace_array(work, "row", X.shape[1:])
    for i in range(m - 1, -1, -1):
        for c in range(i + 1, m):
            if nz is None or nz[i, c]:
                np.multiply(M[i, c], X[c], out=row)
                X[i] -= row
        X[i] *= inv_pivot[i]
    return X


def _span(idx: list[int]) -> slice | NDArray[np.intp]:
    """A slice for consecutive indices (basic indexing: views, no copies), else the index array."""
    if idx and idx[-1] - idx[0] == len(idx) - 1:
        return slice(idx[0], idx[-1] + 1)
    return np.array(idx, dtype=np.intp)


def solve_unpivoted(A: NDArray, B: NDArray) -> tuple[NDArray[np.complex128], NDArray[np.float64], NDArray[np.float64]]:
    """``X = A^-1 B`` by elimination without row exchanges, with its growth factor and pivot ratio per sample.

    For stacks that rarely need row exchanges, e.g. equilibrated interface
    flexibilities of passive structures (the Hermitian part of ``i w A`` is
    positive semidefinite, so no leading block is singular while there is
    damping). Returns ``(X, growth, ratio)``: see `solve_unpivoted_in_place`.
    ``A [m, m, ...]``, ``B [m, k, ...]``.
    """
    M, samples = _augmented(A, B)
    m, k = A.shape[0], B.shape[1]
    X, growth, ratio = solve_unpivoted_in_place(M)
    return X.reshape((m, k) + samples), growth.reshape(samples), ratio.reshape(samples)


def _max_abs_parts(rows: NDArray, out: NDArray | None = None) -> NDArray[np.float64]:
    """``max(|Re|, |Im|)`` over the leading axes of ``rows [..., N]`` (complex, last axis contiguous) as
    ``[2 N]`` (real and imaginary part of each sample side by side); ``out`` accumulates (maximum).
    Row by row through one scratch row (NumPy's reduction over the leading axis is slower)."""
    v = rows.view(np.float64).reshape(-1, 2 * rows.shape[-1])
    if out is None:
        out = np.abs(v[0])
        v = v[1:]
    row = np.empty(v.shape[1])
    for x in v:
        np.maximum(out, np.abs(x, out=row), out=out)
    return out


def workspace_array(work: dict | None, name: str, shape: tuple[int, ...], dtype=np.complex128) -> NDArray:
    """An uninitialised array of ``shape``: a view of the buffer ``work[name]`` (grown as needed) when a
    workspace dict is given, so that repeated blocks reuse memory already mapped, else a new array."""
    size = int(np.prod(shape, dtype=np.int64))
    if work is None:
        return np.empty(shape, dtype=dtype)
    buf = work.get(name)
    if buf is None or buf.size < size or buf.dtype != dtype:
        buf = work[name] = np.empty(size, dtype=dtype)
    return buf[:size].reshape(shape)


def solve_unpivoted_in_place(M: NDArray, work: dict | None = None
                             ) -> tuple[NDArray[np.complex128], NDArray[np.float64], NDArray[np.float64]]:
    """Solve the augmented stack ``M = [A | B]`` ``[m, m + k, N]`` in place, without row exchanges.

    Returns ``(X, growth, ratio)`` per sample: ``X = A^-1 B`` ``[m, k, N]`` (a
    view of ``M``, whose first ``m`` columns then hold U), the growth factor
    ``max |u_ij| / max |a_jj|`` with ``|z|`` measured as ``max(|Re z|, |Im z|)``
    (within a factor 2 of the modulus; the diagonal of A instead of all of it
    is 6 entries instead of 36 and over- rather than underestimates the
    growth; the error is bounded by the growth times that of a
    backward-stable solve: re-solve the samples where it is large) and the
    pivot ratio ``max |u_jj| / min |u_jj|`` as in `solve`.
    Dense: no sparsity bookkeeping; one NumPy product and subtraction per row
    of each rank-one update. ``work``: a dict of scratch buffers reused from
    call to call (`workspace_array`).
    """
    m, n = M.shape[0], M.shape[2]
    k = M.shape[1] - m
    a_max = _max_abs_parts(M[np.arange(m), np.arange(m)])  # diagonal: a lower bound of max |a_ij|
    u_max = np.zeros(2 * n)
    inv_pivot = workspace_array(work, "inv_pivot", (m, n))
    pivot_mag = workspace_array(work, "pivot_mag", (m, n), np.float64)
    l = workspace_array(work, "multiplier", (n,))
    t = workspace_array(work, "update", (m + k - 1, n))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for j in range(m):  # row j of U is final here
            _max_abs_parts(M[j, j:m], u_max)
            piv = M[j, j]
            np.add(np.abs(piv.real), np.abs(piv.imag), out=pivot_mag[j])
            np.divide(1.0, piv, out=inv_pivot[j])
            c = m + k - j - 1
            for r in range(j + 1, m):  # one row at a time: the update stays in cache
                np.multiply(M[r, j], inv_pivot[j], out=l)
                M[r, j + 1:] -= np.multiply(l, M[j, j + 1:], out=t[:c])
        growth = np.maximum(u_max[0::2], u_max[1::2]) / np.maximum(a_max[0::2], a_max[1::2])
        ratio = pivot_mag.max(axis=0) / pivot_mag.min(axis=0)
        X = _back_substitute(M, inv_pivot, work=work)
    growth[~np.isfinite(growth)] = np.inf
    ratio[~np.isfinite(ratio)] = np.inf
    return X, growth, ratio


def solve_unpivoted_sparse_in_place(M: NDArray, pattern: NDArray
                                    ) -> tuple[NDArray[np.complex128], NDArray[np.float64], NDArray[np.float64]]:
    """`solve_unpivoted_in_place` for an augmented ``M = [A | B]`` ``[m, m + k, N]`` with structural zeros:
    ``pattern [m, m + k]`` is True where an entry is nonzero in some sample.

    Entries that are zero in every sample are skipped (the elimination follows
    the union pattern and its fill-in, fixed because rows are never
    exchanged), so a sparse dynamic stiffness costs little more than its
    nonzeros. Same ``(X, growth, ratio)``; the growth is measured on U's
    pattern against the diagonal of A.
    """
    m, n = M.shape[0], M.shape[2]
    nz = np.array(pattern, dtype=bool)
    a_max = _max_abs_parts(M[np.arange(m), np.arange(m)])
    u_max = np.zeros(2 * n)
    inv_pivot = np.empty((m, n), dtype=np.complex128)
    pivot_mag = np.empty((m, n))
    l = np.empty(n, dtype=np.complex128)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for j in range(m):  # row j of U is final here
            for c in range(j, m):
                if nz[j, c]:
                    _max_abs_parts(M[j, c], u_max)
            piv = M[j, j]
            np.add(np.abs(piv.real), np.abs(piv.imag), out=pivot_mag[j])
            np.divide(1.0, piv, out=inv_pivot[j])
            cols = [c for c in range(j + 1, M.shape[1]) if nz[j, c]]
            if not cols:
                continue
            span = _span(cols)
            for i in range(j + 1, m):
                if nz[i, j]:
                    np.multiply(M[i, j], inv_pivot[j], out=l)
                    if isinstance(span, slice):
                        M[i, span] -= l * M[j, span]
                    else:
                        M[i, span] = M[i, span] - l * M[j, span]
                    nz[i, cols] = True
        growth = np.maximum(u_max[0::2], u_max[1::2]) / np.maximum(a_max[0::2], a_max[1::2])
        ratio = pivot_mag.max(axis=0) / pivot_mag.min(axis=0)
        X = _back_substitute(M, inv_pivot, nz)
    growth[~np.isfinite(growth)] = np.inf
    ratio[~np.isfinite(ratio)] = np.inf
    return X, growth, ratio

"""The CMG on the plate or on a rigid base in closed form: the fast path of `pipelines.cmg_plate`.

Same substructures, connections and sign conventions as `cmg_plate.CMGOnBase`
(which couples them with the generic engine and stays the reference), with
the algebra of this one topology written out, so that nothing independent of
the gimbal angle is computed per angle, and every small solve is batched
entry-major (`coupling.batched`). Per sample (frequency, or spin speed for the
imbalance response), with Y_I the receptance of substructure I (frame g) and
Y_B that of the bracket at c1 and its rigid point c2 (frame 0)::

    P = Y_I[g, g] + Gamma        gimbal receptance plus the joint receptance (K_j + i w C_j)^-1, frame g
    b = Y_I[g, fw]               gimbal response per unit flywheel load (Y_I[g, fw] f for given loads f)
    flexible: lambda1 = (Y_B[c2, c2] + H)^-1 Y_B[c2, c1]     mount load per unit load on the bracket at c1
              Q = Y_B[c1, c1] - Y_B[c1, c2] lambda1,  Y_mc1 = H lambda1
    rigid:    lambda1 = Y_B[c2, c2]^-1 Y_B[c2, c1] = T^-T,  Q = 0 (the grounded bracket does not move;
              u_c2 = T u_c1, so its load reaches the base statically, whatever its mass)

and per gimbal angle, with R = blockdiag(R_y, R_y) (x_0 = R x_g)::

    S  = Q + R P R^T             gimbal-joint interface flexibility, frame 0
    nu = S^-1 R b                load of the joint on the bracket at c1, frame 0
    mount load = lambda1 nu,  mount acceleration = -w^2 Y_mc1 nu

(S = R A R^T for the engine's interface matrix A = P + R^T Q R in frame g.)
By Rodrigues, R = a a^T + cos t (I - a a^T) + sin t S(a) with a = e_y, so
R P R^T and R b are angle-independent terms times 1, cos, sin, cos^2,
cos sin, sin^2: one real matrix product builds every angle's S and right-hand
side. On the rigid base S = P does not depend on the angle (one solve per
sample) and the mount load lambda1 R P^-1 b is three such terms.

Every solve is equilibrated, ``D A D`` (for S one D per sample that scales x
and z alike, so that it commutes with R and folds into lambda1, Y_mc1 and b),
and eliminated without row exchanges (`coupling.batched`; structural zeros
skipped, a diagonal matrix divided out). The samples whose growth factor
exceeds `GROWTH_LIMIT` are re-solved with LAPACK (1.4 % of the interface
samples of the default run). Each solve returns its pivot ratio, a cheap
lower estimate of the condition number; where one exceeds
`PIVOT_RATIO_LIMIT` (four orders of magnitude below the engine's limits), or
a sample is singular, `FastPathDeclined` is raised and `cmg_plate` couples
with the engine instead, which checks the exact condition number and names
the ill-posed DOFs.

Work layout: the frequencies are cut into chunks (`_chunks`: they depend on
the grid only), each computed whole, from the parts to its slice of the
results, by one of `THREADS` Python threads (NumPy releases the GIL inside
each pass; one BLAS thread), so the results are the same bit for bit with
any number of threads. Inside a chunk the angle-frequency samples of the
interface go in blocks of at most `BLOCK_SAMPLES`: ``[S | rhs]`` is combined
straight into a scratch array that the thread reuses, solved in place and
multiplied into the outputs. Temporaries stay bounded (`working_bytes`).
"""

from __future__ import annotations

import functools
import os
import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from numpy.typing import NDArray
from threadpoolctl import ThreadpoolController

import cmg
from common.dynamics import dynamic_stiffness_entry_major as dynamic_stiffness
from common.dofs import point_labels
from common.rotations import point_transfer, skew
from coupling import batched as bt

PIVOT_RATIO_LIMIT = 1e8
"""Condition estimate above which a solve is left to the engine (cond_limit 1e12 interfaces, 1e13 parts and joints)."""
BLOCK_SAMPLES = 8192
"""Most angle-frequency samples per block of interface solves (a chunk is cut into blocks of equal size)."""
CHUNK_FREQUENCIES = 2400
"""Most frequencies per chunk: each chunk is computed on its own (one thread) from the parts to the results."""
SPLIT_FREQUENCIES = 256
"""Grids of this many frequencies or more are computed in two chunks at least."""
GROWTH_LIMIT = 10.0
"""Interface samples whose elimination without row exchanges grew more than this are re-solved with LAPACK."""


class FastPathDeclined(Exception):
    """A solve of the closed form is too ill-conditioned to trust without the engine's exact check."""


def _check(estimate: NDArray, what: str) -> None:
    if not np.all(estimate <= PIVOT_RATIO_LIMIT):
        raise FastPathDeclined(f"{what}: condition estimate {np.nanmax(estimate):.3g} > {PIVOT_RATIO_LIMIT:g}")


def _solve(A: NDArray, B: NDArray, what: str) -> NDArray[np.complex128]:
    """``A^-1 B`` for stacked ``A [n, m, m]``, ``B [n, m, k]``: `_solve_entry_major` on the entry-major copies."""
    return bt.transpose_samples(_solve_entry_major(bt.entry_major(A), bt.entry_major(B), what))


def _solve_entry_major(A: NDArray, B: NDArray, what: str, pattern: NDArray | None = None) -> NDArray[np.complex128]:
    """``A^-1 B`` for entry-major ``A [m, m, n]``, ``B [m, k, n]``, equilibrated (``D A D``), checked.

    One magnitude pass gives the scaling and the structural pattern (entries
    zero in every sample are neither scaled nor eliminated). A diagonal ``A``
    (e.g. a lumped mass or uncoupled joint springs) is divided out directly,
    with the same operations as the general path (same bits): its
    equilibrated pivot ratio is 1 (``inf`` where a pivot is 0). ``pattern [m, m]``: where ``A`` may be
    nonzero, when the caller knows it (the others are then not even read)."""
    m, k = A.shape[0], B.shape[1]
    if pattern is None:
        a = bt._magnitude(A)
        nz_a = a.max(axis=-1) != 0  # (NaN counts as nonzero)
        s = np.maximum(a.max(axis=1), a.max(axis=0))  # [m, n]
    else:
        nz_a = np.asarray(pattern, dtype=bool)
        s = np.zeros((m,) + A.shape[2:])
        for i, j in zip(*np.nonzero(nz_a)):
            a_ij = bt._magnitude(A[i, j])
            np.maximum(s[i], a_ij, out=s[i])
            np.maximum(s[j], a_ij, out=s[j])
    if not np.any(nz_a & ~np.eye(m, dtype=bool)):
        _check(np.where(np.all(s > 0, axis=0), 1.0, np.inf), what)
        s[s <= 0] = 1.0
        d = 1.0 / np.sqrt(s)
        with np.errstate(divide="ignore", invalid="ignore"):
            inv_pivot = np.divide(1.0, A[np.arange(m), np.arange(m)] * (d * d))
        return ((B * d[:, None]) * inv_pivot[:, None]) * d[:, None]
    s[s <= 0] = 1.0
    d = 1.0 / np.sqrt(s)
    nz_b = np.any(B != 0, axis=-1)
    M = np.zeros((m, m + k) + A.shape[2:], dtype=np.complex128)
    if nz_a.all() and nz_b.all():
        np.multiply(A, d[:, None] * d[None, :], out=M[:, :m])
        np.multiply(B, d[:, None], out=M[:, m:])
    else:
        for i, j in zip(*np.nonzero(nz_a)):
            np.multiply(A[i, j], d[i] * d[j], out=M[i, j])
        for i, j in zip(*np.nonzero(nz_b)):
            np.multiply(B[i, j], d[i], out=M[i, m + j])
    pattern = np.concatenate([nz_a, nz_b], axis=1)

    def originals(idx):
        dd = d[:, None, idx] * d[None, :, idx]
        return (np.moveaxis(A[:, :, idx] * dd, -1, 0), np.moveaxis(B[:, :, idx] * d[:, None, idx], -1, 0))

    X, estimate = _solve_in_place(M, originals, pattern=None if pattern.all() else pattern)
    _check(estimate, what)
    X *= d[:, None]
    return X


def rotation_terms() -> tuple[NDArray, NDArray, NDArray]:
    """``(R0, Rc, Rs)`` with blockdiag(R_y(t), R_y(t)) = R0 + cos t Rc + sin t Rs exactly (Rodrigues, a = e_y)."""
    a = np.array([0.0, 1.0, 0.0])
    aa = np.outer(a, a)
    out = []
    for m in (aa, np.eye(3) - aa, skew(a)):
        r = np.zeros((6, 6))
        r[:3, :3] = r[3:, 3:] = m
        out.append(r)
    return tuple(out)


def _angle_coefficients(theta: NDArray) -> tuple[NDArray, NDArray]:
    """``[1, cos, sin]`` [T, 3] and ``[1, cos, sin, cos^2, cos sin, sin^2]`` [T, 6]."""
    c, s = np.cos(theta), np.sin(theta)
    one = np.ones_like(c)
    return np.stack([one, c, s], 1), np.stack([one, c, s, c * c, c * s, s * s], 1)


def _solve_in_place(M: NDArray, originals, work: dict | None = None, pattern: NDArray | None = None
                    ) -> tuple[NDArray, NDArray]:
    """Solve the augmented stack ``M = [S | rhs]`` ``[m, m + k, N]`` in place; returns ``(X, estimate)``.

    Elimination without row exchanges (`bt.solve_unpivoted_in_place`); samples
    whose growth exceeds `GROWTH_LIMIT` are re-solved by LAPACK (partial
    pivoting) from ``originals(idx) -> (S [r, m, m], rhs [r, m, k])``, their
    estimate then ``max |y| / max |rhs|`` (a lower bound for ``|S| ~ 1``).
    ``work``: scratch buffers reused between calls (`bt.workspace_array`).
    """
    if pattern is not None:
        X, growth, estimate = bt.solve_unpivoted_sparse_in_place(M, pattern)
    else:
        X, growth, estimate = bt.solve_unpivoted_in_place(M, work)
    redo = np.flatnonzero(growth > GROWTH_LIMIT)
    if redo.size:
        S_r, rhs_r = originals(redo)
        try:
            ys = np.linalg.solve(S_r, rhs_r)
        except np.linalg.LinAlgError as e:  # an exactly singular sample: the engine names the DOFs
            raise FastPathDeclined(f"singular system ({e})") from e
        X[:, :, redo] = np.moveaxis(ys, 0, -1)
        with np.errstate(divide="ignore", invalid="ignore"):
            estimate[redo] = np.nan_to_num(_size(ys) / _size(rhs_r), nan=np.inf)
    return X, estimate


def _combine(coef: NDArray[np.float64], terms: NDArray[np.complex128], out: NDArray | None = None
             ) -> NDArray[np.complex128]:
    """``sum_k coef[t, k] terms[k]`` for every angle t: ``[T, *rest]`` from ``terms [K, *rest]``.

    One real matrix product (real and imaginary parts side by side), written into ``out`` when given
    (any array whose trailing ``rest`` axes are contiguous, e.g. a slice of a larger output)."""
    K, rest = terms.shape[0], terms.shape[1:]
    if out is None:
        out = np.empty((coef.shape[0],) + rest, dtype=np.complex128)
    flat = out.view(np.float64).reshape(out.shape[0], -1)
    if not np.shares_memory(flat, out):
        raise ValueError("_combine: out must have contiguous trailing axes")
    np.matmul(coef, terms.view(np.float64).reshape(K, -1), out=flat)
    return out


def _row_selection(R: NDArray) -> tuple[NDArray[np.intp], NDArray[np.float64]]:
    """``(col, val)`` with ``R x = val * x[col]`` for a matrix with at most one nonzero per row (val 0: zero row)."""
    if np.any(np.count_nonzero(R, axis=1) > 1):
        raise ValueError("rotation term with more than one nonzero per row")
    col = np.argmax(R != 0, axis=1)
    return col, R[np.arange(R.shape[0]), col]


def _rotated(X: NDArray) -> NDArray[np.complex128]:
    """The terms of ``R X R^T`` for `_angle_coefficients`' ``[1, cos, sin, cos^2, cos sin, sin^2]``, entry-major:
    ``[6, 6, 6 terms, n]`` from ``X [6, 6, n]``. Each rotation term has one nonzero per row (a signed selection),
    so ``R_a X R_b^T`` is a gather of rows and columns, scaled; only its nonzero rows and columns are gathered
    (84 of the 216 entries of the six terms are not zero)."""
    sel = [_row_selection(R) for R in rotation_terms()]
    out = np.zeros(X.shape[:2] + (6,) + X.shape[2:], dtype=np.complex128)
    for t, pairs in enumerate(([(0, 0)], [(0, 1), (1, 0)], [(0, 2), (2, 0)], [(1, 1)], [(1, 2), (2, 1)], [(2, 2)])):
        out_t = out[:, :, t]
        for a, b in pairs:
            (ca, va), (cb, vb) = sel[a], sel[b]
            i, j = np.flatnonzero(va), np.flatnonzero(vb)
            out_t[np.ix_(i, j)] += X[np.ix_(ca[i], cb[j])] * (va[i, None] * vb[None, j])[:, :, None]
    return out


def _rotated_vectors(b: NDArray) -> NDArray[np.complex128]:
    """The terms of ``R b`` for ``[1, cos, sin]``, entry-major ``[6, k, 3, n]`` from ``b [6, k, n]``."""
    out = np.empty(b.shape[:2] + (3,) + b.shape[2:], dtype=np.complex128)
    for t, (c, v) in enumerate(_row_selection(R) for R in rotation_terms()):
        out[:, :, t] = b[c] * v[:, None, None]
    return out


def _size(a: NDArray) -> NDArray[np.float64]:
    """Largest ``|Re| + |Im|`` of each stacked matrix ``[..., m, k]``."""
    v = np.abs(np.ascontiguousarray(a).view(np.float64))
    return v.reshape(a.shape[:-2] + (-1,)).max(axis=-1)


class _CMGSide:
    """Angle-independent parts of one set of samples: P, b entry-major (``[6, 6, n]``, ``[6, k, n]``), the bracket.

    ``Y11``, ``Y21``, ``Y12``, ``Y22`` (stacked ``[n, 6, 6]``) are the bracket's receptances at c1 and c2
    (the flexible case only); ``inverse_transfer`` is ``T^-1`` for ``u_c2 = T u_c1``."""

    def __init__(self, params: cmg.CMGParams, omega: NDArray, spin, forces: NDArray | None, flexible: bool = True):
        n = omega.size
        part = cmg.flywheel_gimbal_part(params, spin)
        bracket = cmg.bracket_part(params)
        if (sorted(part.dof_labels) != sorted(point_labels("flywheel", "gimbal"))
                or bracket.dof_labels != point_labels("bracket_c1")
                or set(bracket.rigid_points) != {"bracket_c2"}):
            raise FastPathDeclined("the CMG parts are not the flywheel-gimbal / bracket topology written out here")
        labels = part.dof_labels
        fw = np.array([labels.index(f"flywheel+{d}") for d in cmg.DIRECTIONS])
        g = np.array([labels.index(f"gimbal+{d}") for d in cmg.DIRECTIONS])
        mats = [np.swapaxes(np.asarray(a, dtype=float), -1, -2) for a in (part.M, part.K, part.C, part.G)]
        Zt = dynamic_stiffness(omega, *mats)  # Z^T entry-major [12, 12, n], only its structural nonzeros computed
        E = np.zeros((Zt.shape[0], 6, n), dtype=np.complex128)
        E[g, np.arange(6)] = 1.0
        pattern = np.any([np.any(a != 0, axis=tuple(range(a.ndim - 2))) for a in mats], axis=0)
        X = _solve_entry_major(Zt, E, "substructure I", pattern)  # [12, 6, n]: X[a, i] = Y_I[g_i, a]
        joint = cmg.gimbal_connection_part(params)
        eye = np.broadcast_to(np.eye(6, dtype=np.complex128)[:, :, None], (6, 6, n))
        Gamma = _solve_entry_major(dynamic_stiffness(omega, joint.M, joint.K, joint.C), eye, "gimbal joint")
        self.P = X[g].swapaxes(0, 1) + Gamma  # [6, 6, n]
        Xf = X[fw].swapaxes(0, 1)  # Y_I[g, fw] entry-major
        self.b = np.ascontiguousarray(Xf) if forces is None else np.einsum("ijn,nj->in", Xf, forces)[:, None]
        offset = bracket.rigid_points["bracket_c2"]
        Tr = point_transfer(offset)  # u_c2 = T u_c1
        self.inverse_transfer = point_transfer(-offset)  # T^-1 exactly
        if flexible:
            Zb = dynamic_stiffness(omega, bracket.M, bracket.K, bracket.C, bracket.G)
            Y = bt.transpose_samples(_solve_entry_major(Zb, eye, "bracket"))
            self.Y11, self.Y21, self.Y12 = Y, Tr @ Y, Y @ Tr.T
            self.Y22 = self.Y21 @ Tr.T


def _group_scaling(P: NDArray, Q: NDArray) -> NDArray[np.float64]:
    """``d [6, n]`` equilibrating ``|P| + |Q|`` (entry-major ``[6, 6, n]``) with equal scales for x and z,
    so that D commutes with blockdiag(R_y, R_y)."""
    a = bt._magnitude(P) + bt._magnitude(Q)
    s = np.maximum(a.max(axis=0), a.max(axis=1))
    for i, j in ((0, 2), (3, 5)):
        s[i] = s[j] = np.maximum(s[i], s[j])
    s[s <= 0] = 1.0
    return 1.0 / np.sqrt(s)


THREADS = min(2, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1))
"""Threads over the frequency blocks (NumPy releases the GIL inside each pass; the blocks are independent, so
the result is the same bit for bit with any number of threads)."""


@functools.cache
def _blas_controller() -> ThreadpoolController:
    """The BLAS libraries of this process, found once (``threadpool_limits`` scans them on every call)."""
    return ThreadpoolController()


def _chunks(n: int) -> list[slice]:
    """Frequency chunks: at most `CHUNK_FREQUENCIES` each, and two from `SPLIT_FREQUENCIES` up, so that
    both threads have work; they depend on ``n`` only (never on the number of threads)."""
    if n == 0:
        return []
    count = max(-(-n // CHUNK_FREQUENCIES), 2 if n >= SPLIT_FREQUENCIES else 1)
    size = -(-n // count)
    return [slice(s0, min(n, s0 + size)) for s0 in range(0, n, size)]


WORK_BYTES_PER_FREQUENCY = 6.0e3
"""Temporaries of one chunk per frequency (the parts, bracket-plate step, angle terms; tracemalloc)."""
WORK_BYTES_PER_SAMPLE = {6: 5.1e3, 1: 2.0e3}
"""Interface-solve working set per angle-frequency sample of a block, by right-hand sides (tracemalloc)."""


def working_bytes(n_angles: int, n_freq: int, k: int = 6) -> float:
    """Peak temporaries of `couple` in bytes beyond its three results (``k = 6``: transfers, 1: loads given):
    each thread holds one chunk's per-frequency arrays and one block's interface work, whatever the grid size.
    Measured with ``tracemalloc`` on the defaults (106 and 115 MB for 12 and 72 angles x 4800 frequencies)."""
    chunks = _chunks(n_freq)
    if not chunks:
        return 0.0
    fc = chunks[0].stop - chunks[0].start
    blocks = max(1, -(-fc * n_angles // BLOCK_SAMPLES))
    samples = n_angles * -(-fc // blocks)
    return min(THREADS, len(chunks)) * (WORK_BYTES_PER_FREQUENCY * fc + WORK_BYTES_PER_SAMPLE[k] * samples)


def couple(params: cmg.CMGParams, theta: NDArray, frequency_hz: NDArray, spin, plate_receptance: NDArray | None,
           forces: NDArray | None = None, rigid: bool = True, threads: int | None = None
           ) -> tuple[NDArray | None, NDArray | None, NDArray | None]:
    """Mount loads and accelerations of the CMG on the plate and the loads on the rigid base.

    ``frequency_hz`` [n] (> 0), ``spin`` rad/s (scalar or [n]), ``plate_receptance``
    [n, 6, 6] (None: no flexible case), ``forces`` [n, 6] flywheel loads (frame g)
    or None for unit loads (transfers). Returns ``(flexible_load, flexible_accel,
    rigid_load)``, each ``[T, n, 6, k]`` with ``k = 6`` (transfers) or 1.
    Raises `FastPathDeclined` where a solve needs the engine's checks. Runs
    with one BLAS thread: thousands of tiny LAPACK/BLAS calls are several
    times slower with OpenBLAS threads, more so on a busy machine; the
    frequency blocks of the interface solves and the rigid case run on
    ``threads`` Python threads (default `THREADS`).
    """
    with _blas_controller().limit(limits=1, user_api="blas"):
        return _couple(params, theta, frequency_hz, spin, plate_receptance, forces, rigid,
                       THREADS if threads is None else threads)


def _flexible_block(fs: slice, c6, c3, S_terms, rhs_terms, L, A, out_load, out_acc, work: dict) -> None:
    """Interface solves of the frequencies ``fs`` (of the chunk's per-frequency arrays) at every angle,
    written into ``out_load``/``out_acc`` ``[T, fs, 6, k]``.

    ``[S | rhs]`` is combined straight into the working array, eliminated in
    place, and the solution multiplied by ``L``/``A`` into the outputs; ``work`` holds the scratch arrays
    reused from block to block (fresh memory costs a page fault per 4 kB on first touch)."""
    T, nb, k = c6.shape[0], fs.stop - fs.start, rhs_terms.shape[1]
    M = bt.workspace_array(work, "interface", (6, 6 + k, T, nb))
    Mf = M.view(np.float64)
    np.matmul(c6, S_terms[..., fs].view(np.float64), out=Mf[:, :6])
    np.matmul(c3, rhs_terms[..., fs].view(np.float64), out=Mf[:, 6:])

    def originals(idx):
        t, f = np.divmod(idx, nb)
        f = f + fs.start
        return (np.einsum("rk,ijkr->rij", c6[t], S_terms[:, :, :, f]),
                np.einsum("rk,ijkr->rij", c3[t], rhs_terms[:, :, :, f]))

    X, estimate = _solve_in_place(M.reshape(6, 6 + k, T * nb), originals, work)
    _check(estimate, "gimbal-joint interface")
    y = bt.workspace_array(work, "solution", (T, nb, 6, k))  # D^-1 (joint load on c1)
    np.copyto(y, np.moveaxis(X.reshape(6, k, T, nb), (0, 1), (-2, -1)))
    np.matmul(L[fs], y, out=out_load)
    np.matmul(A[fs], y, out=out_acc)


def _flexible_case(side: _CMGSide, omega: NDArray, H: NDArray, c6, c3, out_load, out_acc, work: dict) -> None:
    """Mount loads and accelerations on the plate ``[T, n, 6, k]`` of one chunk of frequencies, in blocks."""
    lam1 = _solve(side.Y22 + H, side.Y21, "bracket-plate mount")
    Q = bt.entry_major(side.Y11 - side.Y12 @ lam1)
    d = _group_scaling(side.P, Q)  # [6, n]
    dd = d[:, None] * d[None, :]
    S_terms = _rotated(side.P * dd)  # entry-major [6, 6, 6 terms, n]
    S_terms[:, :, 0] += Q * dd
    rhs_terms = _rotated_vectors(side.b * d[:, None])  # [6, k, 3, n]
    dT = d.T[:, None, :]
    L = lam1 * dT  # mount load per scaled joint load [n, 6, 6]
    A = (H @ lam1) * (-(omega**2)[:, None, None] * dT)  # mount acceleration per scaled joint load
    n, T = omega.size, c6.shape[0]
    blocks = max(1, -(-n * T // BLOCK_SAMPLES))
    step = -(-n // blocks)
    for s0 in range(0, n, step):  # frequency blocks of equal size: the working set stays small
        fs = slice(s0, min(n, s0 + step))
        _flexible_block(fs, c6, c3, S_terms, rhs_terms, L, A, out_load[:, fs], out_acc[:, fs], work)


def _rigid_case(side: _CMGSide, c3: NDArray, out: NDArray) -> None:
    """Loads on the rigid base ``T^-T R mu`` (``mu = P^-1 b``: three angle terms) into ``out [T, n, 6, k]``.

    (The grounded bracket passes the joint load at c1 to the base statically: ``lambda1 = Y22^-1 Y21 = T^-T``
    exactly, whatever its mass.)"""
    mu = _solve_entry_major(side.P, side.b, "gimbal joint on the rigid base")  # [6, k, n]
    m, k, n = mu.shape
    C = np.stack([side.inverse_transfer.T @ R for R in rotation_terms()]).reshape(3 * m, m)  # real [3 * 6, 6]
    terms = (C @ mu.view(np.float64).reshape(m, -1)).view(np.complex128).reshape(3, m, k, n)
    _combine(c3, np.ascontiguousarray(np.moveaxis(terms, -1, 1)), out)  # terms as [3, n, 6, k]


def _chunk(params, spin, forces, omega, H, c6, c3, rigid, outputs, ch: slice, work: dict) -> None:
    """Every result of the frequencies ``ch``, written into ``outputs`` (flexible load, accel, rigid load);
    ``work``: the calling thread's scratch buffers."""
    spin_ch = spin if np.ndim(spin) == 0 else np.asarray(spin)[ch]
    side = _CMGSide(params, omega[ch], spin_ch, None if forces is None else forces[ch], flexible=H is not None)
    flex_load, flex_acc, rigid_load = outputs
    if H is not None:
        _flexible_case(side, omega[ch], H[ch], c6, c3, flex_load[:, ch], flex_acc[:, ch], work)
    if rigid:
        _rigid_case(side, c3, rigid_load[:, ch])


def _couple(params, theta, frequency_hz, spin, plate_receptance, forces, rigid, threads):
    theta = np.atleast_1d(np.asarray(theta, dtype=float))
    omega = 2 * np.pi * np.asarray(frequency_hz, dtype=float)
    n, T = omega.size, theta.size
    k = 6 if forces is None else 1
    c3, c6 = _angle_coefficients(theta)
    H = None if plate_receptance is None else np.asarray(plate_receptance, dtype=np.complex128)
    outputs = [np.empty((T, n, 6, k), dtype=np.complex128) if want else None
               for want in (H is not None, H is not None, rigid)]
    chunks = _chunks(n) if T else []  # no angle: nothing to compute
    todo = iter(chunks)  # shared by the workers (next() on a list iterator is atomic under the GIL)
    failed = threading.Event()  # one worker failed (e.g. FastPathDeclined): the others stop

    def worker():
        work: dict = {}
        try:
            for ch in todo:
                if failed.is_set():
                    return
                _chunk(params, spin, forces, omega, H, c6, c3, rigid, outputs, ch, work)
        except BaseException:
            failed.set()
            raise

    threads = min(threads, len(chunks))
    if threads > 1:
        with ThreadPoolExecutor(threads, thread_name_prefix="cmg_receptance") as pool:
            for f in [pool.submit(worker) for _ in range(threads)]:
                f.result()
    else:
        worker()
    return tuple(outputs)

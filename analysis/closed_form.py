"""N CMGs on the structure in closed form: the fast path of the coupled analysis.

Same substructures, connections and sign conventions as the engine path
(`analysis.engine`, which couples them with the generic FBS engine and stays
the reference), with the algebra of this topology written out so that nothing
independent of the gimbal angles is computed per configuration, and every
solve is one stacked LAPACK call (``numpy.linalg.solve``). Per sample
(frequency, or spin speed for the imbalance response), for each CMG i with
Y_I its substructure I (frame g) and Y_B its bracket at c1 and its rigid foot
c2 (frame 0), ``T_i = blockdiag(R_0, R_0)`` of its mounting::

    P_i = Y_I[g, g] + Gamma_i     gimbal receptance plus the joint receptance (K_j + i w C_j)^-1, frame g
    b_i = Y_I[g, fw] (f_i)        gimbal response per unit flywheel load (or to the given loads f_i)

and over all CMGs (block-diagonal ``[6N, 6N]`` matrices of the brackets, the
structure's receptance ``H_mm`` between the CMG mounts and ``H_pm`` from them to
the response points)::

    lambda1 = (blockdiag T_i Y_B22 T_i^T + H_mm)^-1 blockdiag T_i Y_B21   mount loads (plate axes) per c1 load
    Q = blockdiag Y_B11 - blockdiag Y_B12 T_i^T lambda1                      c1 flexibility of the loaded structure

then per gimbal configuration (angles ``theta_i``, ``R_i = blockdiag(R_y, R_y)``)::

    S = Q + blockdiag R_i P_i R_i^T,   nu = S^-1 blockdiag R_i b_i        joint loads on the brackets at c1
    mount loads = lambda1 nu,  mount accelerations = -w^2 H_mm lambda1 nu,  point motion = H_pm lambda1 nu

By Rodrigues ``R_i P R_i^T`` and ``R_i b`` are angle-independent terms times 1, cos,
sin, cos^2, cos sin, sin^2 of the CMG's angle: one real matrix product builds
the diagonal blocks of every configuration. On the rigid base each CMG is
alone: its load is ``T_i T_c^-T R_i P_i^-1 b_i`` (the grounded bracket passes the
joint load statically to its foot, ``u_c2 = T_c u_c1``). For one upright CMG
(``R_0 = I``) this is the single-CMG closed form of earlier versions.

Every solve is equilibrated (``D A D`` with ``D = diag(1/sqrt(max(row, column)))``
per sample) and checked: ``kappa >= |A| |X| / |B|`` is a lower bound of the
condition number; where it exceeds `CONDITION_LIMIT` (four orders of magnitude
below the engine's limits), or LAPACK finds a sample singular,
`FastPathDeclined` is raised and the caller couples with the engine, which
checks the exact condition number and names the ill-posed DOFs.

Work layout: frequencies in chunks (`chunks`, depending on the grid only),
each computed whole (parts, bracket-structure step, configurations in blocks of
at most `BLOCK_BYTES` of interface work) by one of `THREADS` Python threads
(NumPy releases the GIL inside LAPACK), so results are the same bit for bit
with any number of threads; temporaries stay bounded (`working_bytes`).
"""

from __future__ import annotations

import functools
import os
import threading
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from threadpoolctl import ThreadpoolController

import cmg
from common.dofs import point_labels
from common.dynamics import dynamic_stiffness
from common.rotations import point_transfer, skew

from .sources import CMGSource

CONDITION_LIMIT = 1e8
"""Condition estimate above which a solve is left to the engine (cond_limit 1e12 interfaces, 1e13 parts and joints)."""
_MARGIN = 1.0 - 1e-9
"""The whole-stack test of `solve_scaled` passes only this far inside the limit (rounding of the per-sample test)."""
CHUNK_FREQUENCIES = 600
"""Most frequencies per chunk: each chunk is computed on its own (one thread) from the parts to the results."""
SPLIT_FREQUENCIES = 256
"""Grids of this many frequencies or more are computed in two chunks at least."""
BLOCK_BYTES = 4 * 2**20
"""Interface work of one block of configuration-frequency samples (the block is sized to it)."""
THREADS = min(2, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1))
"""Threads over the frequency chunks (the chunks are independent: same bits with any number of threads)."""


class FastPathDeclined(Exception):
    """A solve of the closed form is too ill-conditioned to trust without the engine's exact check."""


@dataclass
class Coupled:
    """Responses of N CMGs on the structure, complex, plate axes; ``k`` = 6 (per unit flywheel load, gimbal-frame
    components of each source) or 1 (the given loads of each source).

    ``mount_load`` [T, F, N, 6, N, k]: load of CMG j on its mount (axis 2) from source i (axis 4), N, N m;
    ``mount_accel`` [T, F, N, 6, N, k]: acceleration of CMG j's mount, m/s^2, rad/s^2;
    ``point_disp`` [T, F, P, 6, N, k]: response-point displacement, m, rad;
    ``rigid_load`` [T, F, N, 6, k]: each CMG alone on a rigid base (plate axes). Absent parts are None."""

    mount_load: NDArray | None
    mount_accel: NDArray | None
    point_disp: NDArray | None
    rigid_load: NDArray | None


def _magnitude(a: NDArray) -> NDArray[np.float64]:
    """``|Re| + |Im|``: within sqrt(2) of ``|a|`` and cheaper."""
    if not np.iscomplexobj(a):
        return np.abs(a)
    out = np.abs(a.real)
    out += np.abs(a.imag)
    return out


def _row_column_max(a: NDArray[np.float64]) -> NDArray[np.float64]:
    """``max(max_k a[..., j, k], max_k a[..., k, j])`` [..., m] of a stack ``a [..., m, m]`` (2m whole-stack
    maxima of columns and rows: faster than reductions over the short axes, and no temporary of a's size)."""
    s, c = a[..., :, 0].copy(), a[..., 0, :].copy()
    for j in range(1, a.shape[-1]):
        np.maximum(s, a[..., :, j], out=s)
        np.maximum(c, a[..., j, :], out=c)
    return np.maximum(s, c, out=s)


def _largest(a: NDArray) -> NDArray[np.float64]:
    """Largest ``max(|Re|, |Im|)`` of each stacked matrix ``[..., m, k]`` (the largest and the smallest real
    and imaginary part: no temporary of a's size)."""
    v = np.ascontiguousarray(a).view(np.float64)
    v = v.reshape(v.shape[:-2] + (-1,))
    return np.maximum(v.max(axis=-1), np.negative(v.min(axis=-1)))


def solve(A: NDArray, B: NDArray, what: str, overwrite_a: bool = False) -> NDArray[np.complex128]:
    """``A^-1 B`` for stacks ``A [..., m, m]``, ``B [..., m, k]`` (broadcast), equilibrated and checked.

    ``D A D y = D B``, ``X = D y`` with ``D = diag(1/sqrt(s))``, ``s_j`` the largest magnitude in row or
    column j (so every row and column of ``DAD`` has an entry of magnitude about 1); `solve_scaled` checks.
    ``overwrite_a``: ``DAD`` is written into A (a temporary of the caller's: one array less to allocate)."""
    a = _magnitude(A)
    s = _row_column_max(a)
    s[~(s > 0)] = 1.0
    d = 1.0 / np.sqrt(s)
    dd = np.multiply(d[..., :, None], d[..., None, :], out=a if a.shape == A.shape else None)  # a done with
    # a constant real B (unit columns): max |B_jk d_j| per sample is max_j (d_j max_k |B_jk|), the same value
    size = None if B.ndim > 2 or np.iscomplexobj(B) else (d * np.abs(B).max(axis=-1)).max(axis=-1)
    y = solve_scaled(np.multiply(A, dd, out=A if overwrite_a else None), B * d[..., :, None], what, size)
    y *= d[..., :, None]
    return y


def solve_scaled(A: NDArray, B: NDArray, what: str, rhs_size: NDArray | None = None) -> NDArray[np.complex128]:
    """``A^-1 B`` of an equilibrated stack (entries of magnitude about 1 in every row and column) by LAPACK;
    raises `FastPathDeclined` where a sample is singular or the condition estimate ``|A^-1 B| / |B|`` (a lower
    bound of the condition number up to a small factor) exceeds `CONDITION_LIMIT`. ``rhs_size``: a bound
    ``>= max |B|`` per sample known to the caller (broadcast against the samples), instead of a pass over B."""
    try:
        y = np.linalg.solve(A, B)
    except np.linalg.LinAlgError as exc:  # an exactly singular sample: the engine names the DOFs
        raise FastPathDeclined(f"{what}: singular system ({exc})") from exc
    if y.size == 0:
        return y
    rhs = _largest(np.broadcast_to(B, y.shape)) if rhs_size is None else np.broadcast_to(rhs_size, y.shape[:-2])
    v = y.view(np.float64)
    if max(v.max(), -v.min()) <= _MARGIN * CONDITION_LIMIT * rhs.min():  # NaN fails: per sample below
        return y  # the largest entry of the whole stack against the smallest bound: every sample passes
    top = _largest(y)
    with np.errstate(divide="ignore", invalid="ignore"):
        estimate = np.where(rhs > 0, top / rhs, np.where(top == 0, 0.0, np.inf))  # a zero right-hand side: y = 0
    if not np.all(estimate <= CONDITION_LIMIT):  # NaN fails too
        raise FastPathDeclined(f"{what}: condition estimate {np.nanmax(estimate):.3g} > {CONDITION_LIMIT:g}")
    return y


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


_PAIRS = ([(0, 0)], [(0, 1), (1, 0)], [(0, 2), (2, 0)], [(1, 1)], [(1, 2), (2, 1)], [(2, 2)])
"""Rotation-term pairs (a, b) of R_a X R_b^T making the coefficients 1, cos, sin, cos^2, cos sin, sin^2."""


def angle_coefficients(theta: NDArray) -> tuple[NDArray, NDArray]:
    """``[1, cos, sin]`` [T, 3] and ``[1, cos, sin, cos^2, cos sin, sin^2]`` [T, 6] of angles ``theta`` [T]."""
    c, s = np.cos(theta), np.sin(theta)
    one = np.ones_like(c)
    return np.stack([one, c, s], 1), np.stack([one, c, s, c * c, c * s, s * s], 1)


def _selections(maps: list[NDArray]) -> tuple[NDArray[np.intp], NDArray[np.float64]]:
    """``(index, sign)`` [K, p] with ``maps[t] @ x == x[index[t]] * sign[t]`` exactly, for maps [p, q] whose
    rows hold at most one nonzero entry, +-1 (a row of zeros: sign 0)."""
    index, sign = np.zeros((len(maps), maps[0].shape[0]), dtype=np.intp), np.zeros((len(maps), maps[0].shape[0]))
    for t, m in enumerate(maps):
        rows, cols = np.nonzero(m)
        assert len(set(rows)) == len(rows) and np.all(np.abs(m[rows, cols]) == 1), "not a signed selection"
        index[t, rows], sign[t, rows] = cols, m[rows, cols]
    return index, sign


_MATRIX_TERMS = [_selections([np.kron(rotation_terms()[a], rotation_terms()[b]) for a, b in pairs])
                 for pairs in _PAIRS]
"""Entries of the products ``R_a X R_b^T = kron(R_a, R_b) x`` (``x`` the row-major ``X [6, 6]``) of each term."""
_VECTOR_TERMS = _selections(list(rotation_terms()))
"""Rows of the three terms of ``R b``."""


def _rotated(X: NDArray) -> NDArray[np.complex128]:
    """The six terms of ``R X R^T`` ``[6, n, 6, 6]`` from ``X [n, 6, 6]`` (coefficients of `angle_coefficients`).

    The rotation terms hold only 0 and +-1 entries: each term is a signed selection of the entries of X, the
    matrix products exactly, without them."""
    flat = np.ascontiguousarray(X, dtype=np.complex128).reshape(-1, 36)
    out = np.empty((6,) + flat.shape, dtype=np.complex128)
    part = np.empty_like(flat)
    for t, (index, sign) in enumerate(_MATRIX_TERMS):
        np.take(flat, index[0], axis=1, out=out[t], mode="clip")
        out[t] *= sign[0]
        for i, s in zip(index[1:], sign[1:]):  # the second product of a pair
            np.take(flat, i, axis=1, out=part, mode="clip")
            part *= s
            out[t] += part
    return out.reshape((6,) + X.shape)


def _rotated_vectors(b: NDArray) -> NDArray[np.complex128]:
    """The three terms of ``R b`` ``[3, n, 6, k]`` from ``b [n, 6, k]`` (signed row selections, as `_rotated`)."""
    index, sign = _VECTOR_TERMS
    out = np.empty((3,) + b.shape, dtype=np.complex128)
    for t in range(3):
        np.take(b, index[t], axis=-2, out=out[t], mode="clip")
        out[t] *= sign[t][:, None]
    return out


def _flat(a: NDArray[np.complex128], rows: int) -> NDArray[np.float64]:
    """The real view ``[rows, -1]`` of a complex array (ValueError where that needs a copy)."""
    return a.view(np.float64).reshape((rows, -1), copy=False)


def combine(coef: NDArray[np.float64], terms: NDArray[np.complex128], out: NDArray | None = None
            ) -> NDArray[np.complex128]:
    """``sum_k coef[t, k] terms[k]`` ``[T, *rest]`` from ``terms [K, *rest]``: one real matrix product
    (into ``out`` [T, *rest] if given)."""
    if out is None:
        out = np.empty((coef.shape[0],) + terms.shape[1:], dtype=np.complex128)
    return _combine_flat(coef, _flat(np.ascontiguousarray(terms), terms.shape[0]), out)


def _combine_flat(coef: NDArray[np.float64], flat: NDArray[np.float64], out: NDArray) -> NDArray[np.complex128]:
    """`combine` from the real view ``flat`` [K, 2 * out[0].size] of the terms (its rows may be strided: the
    samples of a block); in place where ``out``'s entries after its first axis are contiguous, else assigned."""
    try:
        target = _flat(out, coef.shape[0])
    except ValueError:
        out[...] = (coef @ flat).view(np.complex128).reshape(out.shape)
    else:
        np.matmul(coef, flat, out=target)
    return out


class _Side:
    """The angle-independent parts of one CMG over a set of samples (stacked ``[n, ...]``).

    ``P`` [n, 6, 6], ``b`` [n, 6, k] (frame g); ``Y11, Y21, Y12, Y22`` the bracket at c1 and c2 (frame 0);
    ``inverse_transfer`` ``T_c^-1`` for ``u_c2 = T_c u_c1``."""

    def __init__(self, c: CMGSource, omega: NDArray, spin, forces: NDArray | None, flexible: bool):
        params = c.params
        part = cmg.flywheel_gimbal_part(params, spin)
        bracket = cmg.bracket_part(params)
        if (sorted(part.dof_labels) != sorted(point_labels("flywheel", "gimbal"))
                or bracket.dof_labels != point_labels("bracket_c1")
                or set(bracket.rigid_points) != {"bracket_c2"}):
            raise FastPathDeclined("the CMG parts are not the flywheel-gimbal / bracket topology written out here")
        labels = part.dof_labels
        fw = np.array([labels.index(f"flywheel+{d}") for d in cmg.DIRECTIONS])
        g = np.array([labels.index(f"gimbal+{d}") for d in cmg.DIRECTIONS])
        Z = dynamic_stiffness(omega, part.M, part.K, part.C, part.G)  # [n, 12, 12]
        E = np.zeros((len(labels), 6))
        E[g, np.arange(6)] = 1.0
        X = solve(np.swapaxes(Z, -1, -2), E, "substructure I", overwrite_a=True)  # [n, 12, 6]: X[:, a, i] = Y_I[g_i, a]
        Yg = np.swapaxes(X, -1, -2)  # rows g of Y_I [n, 6, 12]
        joint = cmg.gimbal_connection_part(params)
        eye = np.eye(6)
        Gamma = solve(dynamic_stiffness(omega, joint.M, joint.K, joint.C), eye, "gimbal joint", overwrite_a=True)
        self.P = Yg[:, :, g] + Gamma
        b = Yg[:, :, fw]
        self.b = b if forces is None else b @ forces[:, :, None]
        offset = bracket.rigid_points["bracket_c2"]
        self.inverse_transfer = point_transfer(-offset)  # T_c^-1 exactly
        if flexible:
            Tr = point_transfer(offset)
            Y = solve(dynamic_stiffness(omega, bracket.M, bracket.K, bracket.C, bracket.G), eye, "bracket",
                      overwrite_a=True)
            self.Y11, self.Y21, self.Y12 = Y, Tr @ Y, Y @ Tr.T
            self.Y22 = self.Y21 @ Tr.T


@functools.cache
def _blas_controller() -> ThreadpoolController:
    """The BLAS libraries of this process, found once (``threadpool_limits`` scans them on every call)."""
    return ThreadpoolController()


def chunks(n: int) -> list[slice]:
    """Frequency chunks: at most `CHUNK_FREQUENCIES` each, two from `SPLIT_FREQUENCIES` up (both threads have
    work); they depend on ``n`` only (never on the number of threads)."""
    if n == 0:
        return []
    count = max(-(-n // CHUNK_FREQUENCIES), 2 if n >= SPLIT_FREQUENCIES else 1)
    size = -(-n // count)
    return [slice(s0, min(n, s0 + size)) for s0 in range(0, n, size)]


def _sample_bytes(n_cmgs: int, cols: int) -> float:
    """Interface work per configuration-frequency sample: S, its scaled copy and magnitudes, rhs, solution."""
    m = 6 * n_cmgs
    return 16.0 * (4 * m * m + 3 * m * cols)


def _blocks(T: int, n: int, n_cmgs: int, cols: int) -> list[tuple[slice, slice]]:
    """(configurations, frequencies) blocks of about `BLOCK_BYTES` of interface work each."""
    per = max(1, int(BLOCK_BYTES // _sample_bytes(n_cmgs, cols)))
    if T <= per:
        nb = max(1, per // max(T, 1))
        return [(slice(0, T), slice(f0, min(n, f0 + nb))) for f0 in range(0, n, nb)]
    return [(slice(t0, min(T, t0 + per)), slice(f0, f0 + 1)) for f0 in range(n) for t0 in range(0, T, per)]


def working_bytes(n_cmgs: int, n_configs: int, n_freq: int, k: int = 6, n_points: int = 0) -> float:
    """Peak temporaries in bytes beyond the kept results: each thread holds one chunk's per-frequency arrays
    (the parts, the bracket-structure step, the angle terms: about 12 ``[6N, 6N]`` matrices and two of the
    structure's per frequency) and
    one block of interface work (`BLOCK_BYTES` at most), whatever the grid size."""
    cs = chunks(n_freq)
    if not cs:
        return 0.0
    fc = cs[0].stop - cs[0].start
    m = 6 * n_cmgs + 6 * n_points
    per_freq = 16.0 * (12 * (6 * n_cmgs) ** 2 + 2 * m * m) + 1.2e4 * n_cmgs
    block = min(BLOCK_BYTES, n_configs * fc * _sample_bytes(n_cmgs, n_cmgs * k)) * 1.5
    return min(THREADS, len(cs)) * (per_freq * fc + block)


def couple(sources: Sequence[CMGSource], theta: NDArray, frequency_hz: NDArray, spins, receptance: NDArray | None,
           forces: NDArray | None = None, rigid: bool = True, points: bool = True, mounts: bool = True,
           threads: int | None = None) -> Coupled:
    """Mount loads, mount and point motion of the CMGs ``sources`` [N] on the structure, and their rigid-base loads.

    ``theta`` [T, N] gimbal configurations (rad); ``frequency_hz`` [n] (> 0); ``spins`` [N] rad/s, each a
    scalar or [n] (the sweep: one spin per sample); ``receptance`` [n, 6(N+P), 6(N+P)] of the structure over
    the sources' mounts (in source order) then the P response points (None: no flexible case); ``forces``
    [N, n, 6] flywheel loads of each source (frame g) or None for unit loads (transfers). ``points``: compute
    the point motion; ``mounts``: the mount loads and accelerations. Returns a `Coupled`. Raises `FastPathDeclined` where a solve needs the engine's checks.
    Runs with one BLAS thread (thousands of tiny LAPACK calls are several times slower with OpenBLAS
    threads) on ``threads`` Python threads over the frequency chunks (default `THREADS`)."""
    with _blas_controller().limit(limits=1, user_api="blas"):
        return _couple(list(sources), theta, frequency_hz, spins, receptance, forces, rigid, points, mounts,
                       THREADS if threads is None else threads)


def _chunk(sources, spins, forces, omega, H, coefs, rigid, out: Coupled, ch: slice) -> None:
    """Every result of the frequencies ``ch`` written into ``out``."""
    N = len(sources)
    m = 6 * N
    flexible = H is not None
    w = omega[ch]
    n = w.size
    sides = [_Side(c, w, s if np.ndim(s) == 0 else np.asarray(s)[ch], None if forces is None else forces[i][ch],
                   flexible) for i, (c, s) in enumerate(zip(sources, spins))]
    k = sides[0].b.shape[-1]
    T = coefs[0][0].shape[0]
    if rigid:
        for i, (c, side) in enumerate(zip(sources, sides)):
            mu = solve(side.P, side.b, "gimbal joint on the rigid base")  # [n, 6, k]
            to_plate = c.T0 @ side.inverse_transfer.T
            terms = np.empty((3,) + mu.shape, dtype=np.complex128)  # [3, n, 6, k]
            for t, R in enumerate(rotation_terms()):
                np.matmul(to_plate @ R, mu, out=terms[t])
            combine(coefs[i][0], terms, out=out.rigid_load[:, ch, i])
    if not flexible:
        return
    Hc = H[ch]
    B22, B21 = np.zeros((n, m, m), complex), np.zeros((n, m, m), complex)
    B12, Q = np.zeros((n, m, m), complex), np.zeros((n, m, m), complex)
    for i, (c, side) in enumerate(zip(sources, sides)):
        sl = slice(6 * i, 6 * i + 6)
        if c.upright:
            B22[:, sl, sl], B21[:, sl, sl], B12[:, sl, sl] = side.Y22, side.Y21, side.Y12
        else:
            T0 = c.T0
            B22[:, sl, sl], B21[:, sl, sl], B12[:, sl, sl] = T0 @ side.Y22 @ T0.T, T0 @ side.Y21, side.Y12 @ T0.T
        Q[:, sl, sl] = side.Y11
    H_mm, H_pm = Hc[:, :m, :m], Hc[:, m:, :m]
    B22 += H_mm
    lam1 = solve(B22, B21, "bracket-structure mounts", overwrite_a=True)  # mount loads per c1 load [n, 6N, 6N]
    Q -= B12 @ lam1
    accel = (H_mm @ lam1) * (-(w**2))[:, None, None]
    disp_p = H_pm @ lam1 if out.point_disp is not None else None
    # one scaling D per frequency for every configuration: from |Q| + |P_i|, equal for x and z (and for rx, rz)
    # within each CMG, so that it commutes with every R_i and scales the angle terms before they are combined
    d = _interface_scaling(Q, [side.P for side in sides])  # [n, 6N]
    dd = d[:, :, None] * d[:, None, :]
    Q *= dd
    P_terms, b_terms = [], []
    rhs_size = np.zeros(n)  # >= max |R D b| at every angle: the largest column 2-norm (R is orthogonal)
    for i, side in enumerate(sides):
        sl = slice(6 * i, 6 * i + 6)
        P_terms.append(_rotated(side.P * dd[:, sl, sl]))  # [6, n, 6, 6]
        b = side.b * d[:, sl, None]
        b_terms.append(_rotated_vectors(b))  # [3, n, 6, k]
        np.maximum(rhs_size, np.sqrt((b.real**2 + b.imag**2).sum(axis=1)).max(axis=-1), out=rhs_size)
    lam1 *= d[:, None, :]  # the outputs per scaled joint load
    accel *= d[:, None, :]
    if disp_p is not None:
        disp_p *= d[:, None, :]
    cols = N * k
    P_flat = [_flat(t, 6) for t in P_terms]  # [6, n * 72]: a block's samples are a slice of columns
    b_flat = [_flat(t, 3) for t in b_terms]  # [3, n * 12 k]
    own = _own_loop if cols > 1 else (lambda r: r)  # one column: numpy's matrix-vector BLAS call, as before
    outputs = [(a, own(r)) for a, r in ((out.mount_load, lam1), (out.mount_accel, accel),
                                         (out.point_disp, disp_p)) if a is not None and r is not None]
    blocks = _blocks(T, n, N, cols)
    most = max((tb.stop - tb.start) * (fb.stop - fb.start) for tb, fb in blocks)
    S_work, rhs_work = np.empty((most, m, m), dtype=np.complex128), np.empty((most, m, cols), dtype=np.complex128)
    for tb, fb in blocks:
        nt, nf = tb.stop - tb.start, fb.stop - fb.start
        S = S_work[:nt * nf].reshape(nt, nf, m, m)  # D S D
        rhs = rhs_work[:nt * nf].reshape(nt, nf, m, cols)  # D rhs
        if N == 1:  # straight from the combined terms
            _combine_flat(coefs[0][1][tb], P_flat[0][:, 72 * fb.start:72 * fb.stop], S)
            S += Q[None, fb]
            _combine_flat(coefs[0][0][tb], b_flat[0][:, 12 * k * fb.start:12 * k * fb.stop], rhs)
        else:
            S[...] = Q[None, fb]
            rhs[...] = 0.0
            for i in range(N):
                sl = slice(6 * i, 6 * i + 6)
                S[:, :, sl, sl] += combine(coefs[i][1][tb], P_terms[i][:, fb])
                combine(coefs[i][0][tb], b_terms[i][:, fb], out=rhs[:, :, sl, i * k:(i + 1) * k])
        y = solve_scaled(S, rhs, "gimbal-joint interface", rhs_size[fb])  # D^-1 (joint loads on the c1s)
        fs = slice(ch.start + fb.start, ch.start + fb.stop)
        for a, r in outputs:  # [nt, nf, 6 (N or P), N k] views of the results
            np.matmul(r[fb], y, out=a[tb, fs].reshape((nt, nf, -1, cols), copy=False))


def _own_loop(a: NDArray) -> NDArray:
    """``a`` [..., m, k] as a view with an inner stride of two entries (a copy into every other column of a
    buffer): ``numpy.matmul`` then multiplies the small matrices in its own loop instead of one OpenBLAS call per
    matrix, whose buffer lock keeps the two threads waiting on each other. For the 6 x 6 products of the
    transfers its sums are OpenBLAS's bit for bit here; a one-column product (OpenBLAS's matrix-vector kernel)
    rounds differently, so `_chunk` keeps numpy's BLAS call there."""
    buffer = np.empty(a.shape[:-1] + (2 * a.shape[-1],), dtype=a.dtype)
    view = buffer[..., ::2]
    view[...] = a
    return view


def _interface_scaling(Q: NDArray, P: list[NDArray]) -> NDArray[np.float64]:
    """``d [n, 6N]`` equilibrating ``|Q| + blockdiag |P_i|`` with equal scales for x and z (rx and rz) of each
    CMG, so that ``D`` commutes with every ``blockdiag(R_y, R_y)``."""
    a = _magnitude(Q)
    for i, p in enumerate(P):
        a[:, 6 * i:6 * i + 6, 6 * i:6 * i + 6] += _magnitude(p)
    s = _row_column_max(a)
    for i in range(len(P)):
        for x, z in ((0, 2), (3, 5)):
            s[:, 6 * i + x] = s[:, 6 * i + z] = np.maximum(s[:, 6 * i + x], s[:, 6 * i + z])
    s[~(s > 0)] = 1.0
    return 1.0 / np.sqrt(s)


def _couple(sources, theta, frequency_hz, spins, receptance, forces, rigid, points, mounts, threads) -> Coupled:
    N = len(sources)
    theta = np.asarray(theta, dtype=float).reshape(-1, N)
    omega = 2 * np.pi * np.atleast_1d(np.asarray(frequency_hz, dtype=float))
    n, T = omega.size, theta.shape[0]
    k = 6 if forces is None else 1
    coefs = [angle_coefficients(theta[:, i]) for i in range(N)]
    H = None if receptance is None else np.asarray(receptance, dtype=np.complex128)
    n_points = 0 if H is None else (H.shape[-1] - 6 * N) // 6
    flexible = H is not None

    def alloc(shape, want):
        return np.empty(shape, dtype=np.complex128) if want else None

    out = Coupled(alloc((T, n, N, 6, N, k), flexible and mounts), alloc((T, n, N, 6, N, k), flexible and mounts),
                  alloc((T, n, n_points, 6, N, k), flexible and points and n_points > 0),
                  alloc((T, n, N, 6, k), rigid))
    cs = chunks(n) if T else []
    todo = iter(cs)  # shared by the workers (next() on a list iterator is atomic under the GIL)
    failed = threading.Event()  # one worker failed (e.g. FastPathDeclined): the others stop

    def worker():
        try:
            for ch in todo:
                if failed.is_set():
                    return
                _chunk(sources, spins, forces, omega, H, coefs, rigid, out, ch)
        except BaseException:
            failed.set()
            raise

    threads = min(threads, len(cs))
    if threads > 1:
        with ThreadPoolExecutor(threads, thread_name_prefix="closed_form") as pool:
            for f in [pool.submit(worker) for _ in range(threads)]:
                f.result()
    else:
        worker()
    return out

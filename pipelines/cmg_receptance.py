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
    rigid:    lambda1 = Y_B[c2, c2]^-1 Y_B[c2, c1],  Q = 0 (the grounded bracket does not move)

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
and z alike, so that it commutes with R and folds into lambda1, Y_mc1 and b).
Each solve returns its pivot ratio, a cheap lower estimate of the condition
number; where one exceeds `PIVOT_RATIO_LIMIT` (four orders of magnitude below
the engine's limits) `FastPathDeclined` is raised and `cmg_plate` couples
with the engine instead, which checks the exact condition number and names
the ill-posed DOFs.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from threadpoolctl import threadpool_limits

import cmg
from common.dynamics import dynamic_stiffness_entry_major as dynamic_stiffness
from common.dofs import point_labels
from common.rotations import point_transfer, skew
from coupling import batched as bt

PIVOT_RATIO_LIMIT = 1e8
"""Condition estimate above which a solve is left to the engine (cond_limit 1e12 interfaces, 1e13 parts and joints)."""
BLOCK_SAMPLES = 4096
"""Angle-frequency samples per batch of interface solves (the working set stays in cache)."""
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


def _solve_entry_major(A: NDArray, B: NDArray, what: str) -> NDArray[np.complex128]:
    """``A^-1 B`` for entry-major ``A [m, m, n]``, ``B [m, k, n]``, equilibrated (``D A D``), checked."""
    d = bt.equilibration(A)
    X, ratio = bt.solve(A * (d[:, None] * d[None, :]), B * d[:, None])
    _check(ratio, what)
    X *= d[:, None]
    return X


def _group_scaling(*mats: NDArray) -> NDArray[np.float64]:
    """``d [n, 6]`` equilibrating the sum of ``|mats|`` (stacked ``[n, 6, 6]``) with equal scales for x and z,
    so that D commutes with blockdiag(R_y, R_y)."""
    a = sum(np.abs(m.real) + np.abs(m.imag) for m in mats)
    s = np.maximum(a.max(axis=-1), a.max(axis=-2))
    for i, j in ((0, 2), (3, 5)):
        s[:, i] = s[:, j] = np.maximum(s[:, i], s[:, j])
    s[s <= 0] = 1.0
    return 1.0 / np.sqrt(s)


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


def _combine_entry_major(coef: NDArray[np.float64], terms: NDArray[np.complex128]) -> NDArray[np.complex128]:
    """``sum_k coef[t, k] terms[:, :, k]`` for every angle t: ``[a, b, T, n]`` from ``terms [a, b, K, n]``."""
    a, b, K, n = terms.shape
    real = terms.view(np.float64).reshape(a * b, K, 2 * n)
    return np.matmul(coef, real).view(np.complex128).reshape(a, b, coef.shape[0], n)


def _interface_solve(S: NDArray, rhs: NDArray) -> tuple[NDArray, NDArray]:
    """``S^-1 rhs`` entry-major ``[6, k, T, n]`` and a condition estimate ``[T, n]`` of equilibrated ``S``.

    Elimination without row exchanges (`bt.solve_unpivoted`); samples whose
    growth exceeds `GROWTH_LIMIT` are re-solved by LAPACK (partial pivoting),
    their estimate then ``max |y| / max |rhs|`` (a lower bound for ``|S| ~ 1``).
    """
    y, growth, estimate = bt.solve_unpivoted(S, rhs)
    t, f = np.nonzero(growth > GROWTH_LIMIT)
    if t.size:
        S_r, rhs_r = np.moveaxis(S[:, :, t, f], -1, 0), np.moveaxis(rhs[:, :, t, f], -1, 0)  # stacked [redo, 6, .]
        ys = np.linalg.solve(S_r, rhs_r)
        y[:, :, t, f] = np.moveaxis(ys, 0, -1)
        with np.errstate(divide="ignore", invalid="ignore"):
            estimate[t, f] = np.nan_to_num(_size(ys) / _size(rhs_r), nan=np.inf)
    return y, estimate


def _combine(coef: NDArray[np.float64], terms: NDArray[np.complex128]) -> NDArray[np.complex128]:
    """``sum_k coef[t, k] terms[k]`` for every angle t: ``[T, *rest]`` from ``terms [K, *rest]``.

    One real matrix product (real and imaginary parts side by side)."""
    K, rest = terms.shape[0], terms.shape[1:]
    return (coef @ terms.view(np.float64).reshape(K, -1)).view(np.complex128).reshape((coef.shape[0],) + rest)


def _row_selection(R: NDArray) -> tuple[NDArray[np.intp], NDArray[np.float64]]:
    """``(col, val)`` with ``R x = val * x[col]`` for a matrix with at most one nonzero per row (val 0: zero row)."""
    if np.any(np.count_nonzero(R, axis=1) > 1):
        raise ValueError("rotation term with more than one nonzero per row")
    col = np.argmax(R != 0, axis=1)
    return col, R[np.arange(R.shape[0]), col]


def _rotated(X: NDArray) -> NDArray[np.complex128]:
    """The terms of ``R X R^T`` for `_angle_coefficients`' ``[1, cos, sin, cos^2, cos sin, sin^2]``, entry-major:
    ``[6, 6, 6 terms, n]`` from ``X [6, 6, n]``. Each rotation term has one nonzero per row (a signed selection),
    so ``R_a X R_b^T`` is a gather of rows and columns, scaled."""
    sel = [_row_selection(R) for R in rotation_terms()]

    def term(a, b):
        (ca, va), (cb, vb) = sel[a], sel[b]
        return X[ca][:, cb] * (va[:, None] * vb[None, :])[:, :, None]

    out = np.empty(X.shape[:2] + (6,) + X.shape[2:], dtype=np.complex128)
    out[:, :, 0] = term(0, 0)
    out[:, :, 1] = term(0, 1) + term(1, 0)
    out[:, :, 2] = term(0, 2) + term(2, 0)
    out[:, :, 3] = term(1, 1)
    out[:, :, 4] = term(1, 2) + term(2, 1)
    out[:, :, 5] = term(2, 2)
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
    """Angle-independent parts of one set of samples (stacked ``[n, ...]``): P, b and the bracket."""

    def __init__(self, params: cmg.CMGParams, omega: NDArray, spin, forces: NDArray | None):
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
        Z = dynamic_stiffness(omega, part.M, part.K, part.C, part.G)  # entry-major [12, 12, n]
        E = np.zeros((Z.shape[0], 6, n), dtype=np.complex128)
        E[g, np.arange(6)] = 1.0
        Yg = np.ascontiguousarray(_solve_entry_major(Z.swapaxes(0, 1), E, "substructure I").transpose(2, 1, 0))
        # Yg [n, 6, 12]: the gimbal rows of Y_I = Z^-1 (from Z^T X = E_g)
        joint = cmg.gimbal_connection_part(params)
        eye = np.broadcast_to(np.eye(6, dtype=np.complex128)[:, :, None], (6, 6, n))
        Gamma = _solve_entry_major(dynamic_stiffness(omega, joint.M, joint.K, joint.C), eye, "gimbal joint")
        self.P = Yg[:, :, g] + bt.transpose_samples(Gamma)
        Ygf = np.ascontiguousarray(Yg[:, :, fw])
        self.b = Ygf if forces is None else Ygf @ forces[:, :, None]
        Zb = dynamic_stiffness(omega, bracket.M, bracket.K, bracket.C, bracket.G)
        Y = bt.transpose_samples(_solve_entry_major(Zb, eye, "bracket"))
        Tr = point_transfer(bracket.rigid_points["bracket_c2"])  # u_c2 = T u_c1
        self.Y11, self.Y21, self.Y12 = Y, Tr @ Y, Y @ Tr.T
        self.Y22 = self.Y21 @ Tr.T


def couple(params: cmg.CMGParams, theta: NDArray, frequency_hz: NDArray, spin, plate_receptance: NDArray | None,
           forces: NDArray | None = None, rigid: bool = True
           ) -> tuple[NDArray | None, NDArray | None, NDArray | None]:
    """Mount loads and accelerations of the CMG on the plate and the loads on the rigid base.

    ``frequency_hz`` [n] (> 0), ``spin`` rad/s (scalar or [n]), ``plate_receptance``
    [n, 6, 6] (None: no flexible case), ``forces`` [n, 6] flywheel loads (frame g)
    or None for unit loads (transfers). Returns ``(flexible_load, flexible_accel,
    rigid_load)``, each ``[T, n, 6, k]`` with ``k = 6`` (transfers) or 1.
    Raises `FastPathDeclined` where a solve needs the engine's checks. Runs
    with one BLAS thread: thousands of tiny LAPACK/BLAS calls are several
    times slower with OpenBLAS threads, more so on a busy machine.
    """
    with threadpool_limits(limits=1, user_api="blas"):
        return _couple(params, theta, frequency_hz, spin, plate_receptance, forces, rigid)


def _couple(params, theta, frequency_hz, spin, plate_receptance, forces, rigid):
    theta = np.atleast_1d(np.asarray(theta, dtype=float))
    omega = 2 * np.pi * np.asarray(frequency_hz, dtype=float)
    n, T = omega.size, theta.size
    side = _CMGSide(params, omega, spin, forces)
    k = side.b.shape[-1]
    c3, c6 = _angle_coefficients(theta)
    R0, Rc, Rs = rotation_terms()
    flex_load = flex_acc = rigid_load = None
    if plate_receptance is not None:
        H = np.asarray(plate_receptance, dtype=np.complex128)
        lam1 = _solve(side.Y22 + H, side.Y21, "bracket-plate mount")
        Q = side.Y11 - side.Y12 @ lam1
        d = _group_scaling(side.P, Q)  # [n, 6]
        dd = d[:, :, None] * d[:, None, :]
        b = side.b * d[:, :, None]
        S_terms = _rotated(bt.entry_major(side.P * dd))  # entry-major [6, 6, 6 terms, n]
        S_terms[:, :, 0] += bt.entry_major(Q * dd)
        rhs_terms = _rotated_vectors(bt.entry_major(b))  # [6, k, 3, n]
        L = lam1 * d[:, None, :]  # mount load per scaled joint load [n, 6, 6]
        A = (H @ lam1) * (-(omega**2)[:, None, None] * d[:, None, :])  # mount acceleration per scaled joint load
        flex_load = np.empty((T, n, 6, k), dtype=np.complex128)
        flex_acc = np.empty((T, n, 6, k), dtype=np.complex128)
        step = max(1, BLOCK_SAMPLES // max(T, 1))
        for s0 in range(0, n, step):  # frequency blocks: every temporary stays in cache
            fs = slice(s0, min(n, s0 + step))
            y, estimate = _interface_solve(_combine_entry_major(c6, S_terms[..., fs]),
                                           _combine_entry_major(c3, rhs_terms[..., fs]))
            _check(estimate, "gimbal-joint interface")
            y = bt.transpose_samples(y)  # [T, block, 6, k] = D^-1 (joint load on c1)
            np.matmul(L[fs], y, out=flex_load[:, fs])
            np.matmul(A[fs], y, out=flex_acc[:, fs])
    if rigid:
        lam1r = _solve(side.Y22, side.Y21, "bracket on the rigid base")
        mu = _solve(side.P, side.b, "gimbal joint on the rigid base")
        terms = [lam1r @ (v[:, None] * mu[:, c]) for c, v in map(_row_selection, (R0, Rc, Rs))]  # lambda1 R_t mu
        rigid_load = _combine(c3, np.stack(terms))
    return flex_load, flex_acc, rigid_load

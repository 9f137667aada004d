"""Random lumped mass-spring-damper substructures and the independent reference.

The reference assembles the global M, C, K, G of all substructures plus the
flexible joints, eliminates rigid constraints with a null-space basis and
inverts the coupled dynamic stiffness directly (no FBS formula). Other
coupling tests import this module.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla

from coupling import Connection, Substructure, point_labels


def skew(r):
    return np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])


def random_rotation(rng):
    q, r = np.linalg.qr(rng.standard_normal((3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def blk(R):
    return sla.block_diag(R, R)


@dataclass
class Lumped:
    """A lumped substructure: points with 6 DOFs each, canonical label order."""

    name: str
    points: list[str]
    M: np.ndarray
    K: np.ndarray
    C: np.ndarray
    G: np.ndarray = field(default=None)

    @property
    def labels(self):
        return [lab for p in self.points for lab in point_labels(p)]

    @property
    def n(self):
        return 6 * len(self.points)

    def dofs(self, point, dirs=None):
        """Local indices of a point's DOFs (all six, or the given direction indices)."""
        i = self.points.index(point)
        return [6 * i + d for d in (range(6) if dirs is None else dirs)]

    def substructure(self, frequency_hz, name=None):
        return Substructure.from_matrices(
            name or self.name, frequency_hz, self.labels, self.M, self.K, self.C, self.G
        )


def random_spring(rng, kt=(1e5, 1e6), kr=(1e3, 1e4)):
    """A random 6x6 SPD point-to-point spring (rotated principal axes)."""
    D = np.diag(np.r_[rng.uniform(*kt, 3), rng.uniform(*kr, 3)])
    T = blk(random_rotation(rng))
    return T @ D @ T.T


def random_lumped(rng, name, npoints=2, grounded=False, gyroscopic=False, damped=True):
    """Rigid-body-like point masses joined by springs (free unless ``grounded``)."""
    n = 6 * npoints
    M = np.zeros((n, n))
    for p in range(npoints):
        m = rng.uniform(1, 5)
        c = rng.uniform(-0.05, 0.05, 3)
        J = np.diag(rng.uniform(0.01, 0.05, 3))
        Mp = np.block([[m * np.eye(3), -m * skew(c)], [m * skew(c), J - m * skew(c) @ skew(c)]])
        M[6 * p:6 * p + 6, 6 * p:6 * p + 6] = Mp
    K = np.zeros((n, n))
    for p in range(npoints - 1):
        k = random_spring(rng)
        i, j = slice(6 * p, 6 * p + 6), slice(6 * p + 6, 6 * p + 12)
        K[i, i] += k
        K[j, j] += k
        K[i, j] -= k
        K[j, i] -= k
    if grounded:
        K[:6, :6] += random_spring(rng)
    C = (rng.uniform(1e-4, 5e-4) * K + rng.uniform(0.5, 2) * M) if damped else np.zeros((n, n))
    G = None
    if gyroscopic:
        A = rng.standard_normal((n, n))
        G = 0.5 * (A - A.T) * rng.uniform(0.5, 2)
    points = [f"p{i}" for i in range(npoints)]
    return Lumped(name, points, M, K, C, G)


@dataclass
class RefJoint:
    """Reference joint; a side is (substructure index, point, direction indices or None, R or None).

    ``R`` (3x3) maps the side's components to the connection frame; the
    reference applies ``blockdiag(R, R)`` to a 6-DOF side and ``R`` to a triad.
    """

    a: tuple
    b: tuple | None
    K: np.ndarray | None = None
    C: np.ndarray | None = None


def _side_matrix(subs, side, offsets, N):
    s, point, dirs, R = side
    idx = [offsets[s] + i for i in subs[s].dofs(point, dirs)]
    m = len(idx)
    B = np.zeros((m, N))
    if R is None:
        T = np.eye(m)
    else:
        assert m in (3, 6)
        T = blk(R) if m == 6 else R
    B[:, idx] = T
    return B


def reference(subs, joints, frequency_hz):
    """Directly assembled coupled receptance ``(F, N, N)`` and interface force transfers.

    Returns ``Y (F, N, N)`` over all DOFs (substructures in order) and a list
    of ``lambda_j (F, m_j, N)``: the load side a applies on side b per unit input.
    """
    N = sum(s.n for s in subs)
    offsets = np.cumsum([0] + [s.n for s in subs])
    M = sla.block_diag(*[s.M for s in subs])
    K = sla.block_diag(*[s.K for s in subs])
    C = sla.block_diag(*[s.C for s in subs])
    G = sla.block_diag(*[np.zeros((s.n, s.n)) if s.G is None else s.G for s in subs])
    Bs = []
    for j in joints:
        B = _side_matrix(subs, j.a, offsets, N)
        if j.b is not None:
            B = B - _side_matrix(subs, j.b, offsets, N)
        Bs.append(B)
        if j.K is not None:
            K = K + B.T @ j.K @ B
            C = C + B.T @ j.C @ B
    rigid = [B for B, j in zip(Bs, joints) if j.K is None]
    Br = np.vstack(rigid) if rigid else np.zeros((0, N))
    L = sla.null_space(Br) if rigid else np.eye(N)
    Ys, lams = [], [[] for _ in joints]
    for f in frequency_hz:
        w = 2 * np.pi * f
        Z = K - w**2 * M + 1j * w * (C + G)
        Y = L @ np.linalg.solve(L.T @ Z @ L, L.T)
        Ys.append(Y)
        residual = np.eye(N) - Z @ Y  # = Br^T lambda_rigid per unit input
        lam_r = np.linalg.lstsq(Br.T, residual, rcond=None)[0] if rigid else None
        r0 = 0
        for jj, (B, j) in enumerate(zip(Bs, joints)):
            if j.K is not None:
                lams[jj].append((j.K + 1j * w * j.C) @ B @ Y)
            else:
                lams[jj].append(lam_r[r0:r0 + B.shape[0]])
                r0 += B.shape[0]
    return np.array(Ys), [np.array(lj) for lj in lams]


def rel_err(a, b):
    """Worst relative (Frobenius) error over the leading axes; last two axes are compared."""
    a, b = np.broadcast_arrays(a, b)
    num = np.linalg.norm((a - b).reshape(a.shape[:-2] + (-1,)), axis=-1)
    den = np.linalg.norm(b.reshape(b.shape[:-2] + (-1,)), axis=-1)
    return float((num / den).max())


def engine_connection(subs, j, name=None):
    """The `Connection` equivalent of a reference joint (sides given by labels, frames by R)."""
    dirs_all = ["UX", "UY", "UZ", "RX", "RY", "RZ"]

    def side(sd):
        s, point, dirs, R = sd
        return (subs[s].name, [f"{point}+{dirs_all[d]}" for d in (dirs or range(6))]), R

    a, Ra = side(j.a)
    if j.b is None:
        return Connection.to_ground(a, frame_a=Ra, stiffness=j.K, damping=j.C, name=name)
    b, Rb = side(j.b)
    return Connection(a, b, frame_a=Ra, frame_b=Rb, stiffness=j.K, damping=j.C, name=name)


FREQ = np.array([3.0, 17.0, 41.0, 77.0, 130.0, 260.0, 900.0])


def test_reference_matches_unconstrained_inverse():
    """Sanity of the reference itself: with no joint it is the block-diagonal inverse."""
    rng = np.random.default_rng(1)
    s = random_lumped(rng, "A", 2, gyroscopic=True)
    Y, _ = reference([s], [], FREQ)
    sub = s.substructure(FREQ)
    assert rel_err(sub.receptance, Y) < 1e-12

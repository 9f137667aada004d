"""Coupled natural frequencies: the CMGs' 18-DOF models bolted (or on isolators) to the plate's Craig-Bampton model."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

import cmg
from cmg.mounted import mount_embedding
from fem.craig_bampton import FREE_INTERFACE, CraigBampton

from .sources import CMGSource


@dataclass
class CoupledModes:
    """Natural frequencies (Hz) and damping ratios of the CMGs on the plate, [T, n_modes] (NaN padded)."""

    natural_frequency_hz: np.ndarray
    damping_ratio: np.ndarray


def coupled_modes(sources: Sequence[CMGSource], mounts: Sequence[int], theta: np.ndarray, plate, f_max_hz: float,
                  damping_rule: str = FREE_INTERFACE, isolators: Sequence = ()) -> CoupledModes:
    """Complex modes of the CMGs (18 DOFs each, on mounts ``mounts`` of the plate) per configuration ``theta`` [T, N].

    ``plate`` is a ``fem.plate_file.PlateData``; mounts without a CMG and the
    response points stay free. The CB plate model is exact for the undamped
    plate; its damping follows ``damping_rule`` (`fem.craig_bampton`; default the
    free-interface rule, consistent with the FBS plate receptance: the damping
    ratios equal the half-power bandwidths of the FBS transfer). A loss factor is
    matched at the first CMG's spin frequency. Modes up to ``f_max_hz`` are returned.

    ``isolators`` [N] (or empty): `isolators.Isolator` (None: bolted) between source i's bracket base c2
    and its mount. The mount's boundary DOFs then stay plate DOFs; the isolator adds its platform mass at c2
    and ``G^T K G``, ``G^T C G`` with the elongation ``G z = u_c2 - P u_m`` (plate axes), ``K = Re Z``,
    ``C = Im Z / w`` at source i's spin frequency ``w`` (exact for a viscous isolator, as
    `pipelines.isolation.isolated_cmg_matrices`).
    """
    sources = list(sources)
    N = len(sources)
    theta = np.asarray(theta, dtype=float).reshape(-1, N)
    cb = CraigBampton.from_plate(plate)
    nb, nq = cb.n_boundary, cb.n_modes
    Mp, Kp, Cp = cb.mass, cb.stiffness, cb.damping_matrix(damping_rule, omega_ref=sources[0].spin_rad_s)
    isolators = list(isolators) or [None] * N
    carried = [6 * k + d for k, iso in zip(mounts, isolators) if iso is None for d in range(6)]
    free_b = [j for j in range(nb) if j not in carried]
    n = 18 * N + len(free_b) + nq
    L = np.zeros((nb + nq, n))  # plate coordinates [u_b, q] from z = [cmg 18 each, free boundary DOFs, q]
    L[free_b, 18 * N + np.arange(len(free_b))] = 1.0
    L[nb:, 18 * N + len(free_b):] = np.eye(nq)
    # Q_i [18, 18]: source i's three 6-DOF nodes from frame 0 to plate axes (its DOFs are taken in plate axes)
    Q = [None if c.upright else np.kron(np.eye(3), c.T0) for c in sources]
    embed = []  # S_i [6, 18]: motion of source i's c2 in plate axes
    for i, (c, k, iso) in enumerate(zip(sources, mounts, isolators)):
        E = mount_embedding(c.params)  # u_c2 = P(r_c2) u_c1, frame 0
        embed.append(E if Q[i] is None else c.T0 @ E @ Q[i].T)  # u_c2 (plate axes) = T0 E Q^T z
        if iso is None:
            L[6 * k:6 * k + 6, 18 * i:18 * i + 18] = embed[i]
    plate_terms = [L.T @ Mp @ L, L.T @ Cp @ L, None, L.T @ Kp @ L]
    for i, (c, k, iso) in enumerate(zip(sources, mounts, isolators)):
        if iso is None:
            continue
        G = np.zeros((6, n))  # isolator elongation: the top (c2) minus the mount carried rigidly to the top
        G[:, 18 * i:18 * i + 18] = embed[i]
        G[:, 18 * N + np.array([free_b.index(6 * k + d) for d in range(6)])] = -iso.transfer
        w = c.spin_rad_s
        if not w > 0:
            raise ValueError(f"{c.name}: coupled modes on an isolator need a spin speed > 0 rpm (the isolator's "
                             "stiffness and damping are matched at the spin frequency)")
        z = iso.dynamic_stiffness(np.array([w / (2 * np.pi)]))[0]
        top = np.zeros((6, n))
        top[:, 18 * i:18 * i + 18] = embed[i]
        plate_terms[0] += top.T @ iso.platform_mass @ top  # the platform moves with c2
        plate_terms[1] += G.T @ (z.imag / w) @ G
        plate_terms[3] += G.T @ z.real @ G
    stacks = []
    for t in theta:
        full = [np.zeros((n, n)) for _ in range(4)]
        for i, c in enumerate(sources):
            mats = cmg.assembled_matrices(c.params, c.spin_rad_s, float(t[i]), base="free", frame="0")[:4]
            sl = slice(18 * i, 18 * i + 18)
            for z, a in zip(full, mats):
                z[sl, sl] = a if Q[i] is None else Q[i] @ a @ Q[i].T
        for z, p in zip(full, plate_terms):
            if p is not None:
                z += p
        stacks.append(full)
    M, C, G, K = (np.array([s[i] for s in stacks]) for i in range(4))
    modes = cmg.complex_modes(M, C, G, K)
    fn = modes.natural_frequency_hz
    keep = int(np.nanmax(np.sum(fn <= f_max_hz, axis=1))) if fn.size else 0
    fn, zr = fn[:, :keep].copy(), modes.damping_ratio[:, :keep].copy()
    zr[~(fn <= f_max_hz)] = np.nan
    fn[~(fn <= f_max_hz)] = np.nan
    return CoupledModes(fn, zr)

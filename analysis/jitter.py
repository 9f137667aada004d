"""Result assembly of several CMGs seen at the response points: every dataset of a cluster run.

From a `analysis.model.Model` with response points: the operating point (each
source alone at its spectral line), the coherent sums over the imbalance
phases and the phases of the worst case (`analysis.metrics`), the traditional
estimate (rigid-base loads on the bare structure), each CMG's gimbal angle
swept alone, the envelope over every gimbal configuration of the grid
(`analysis.envelope`). The responses over the gimbal-angle grid (fundamentals,
transfers, speed sweep, coupled modes) are those of every run (`analysis.grid`).
The keys and their layout are those of ``pipelines.results_file.VARS``;
`estimate` prices every step before anything is computed.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence

import numpy as np

from common import resources
from disturbance import DisturbanceModel

from . import run as analysis
from .closed_form import working_bytes
from .envelope import angle_sweeps, envelope, memory_bytes
from .grid import cmg_table, point_table
from .harmonics import operating_harmonics
from .metrics import PERCENTILES, coherent, point_quantities, worst_phases_deg
from .model import Model


def assemble(model: Model, envelope_angles: int, disturbances: Sequence[DisturbanceModel | None] = ()
             ) -> tuple[dict[str, np.ndarray], dict[str, float]]:
    """The cluster datasets (``pipelines.results_file.VARS`` keys: the CMG and point tables, ``operating``,
    ``total``, ``traditional``, ``angle_sweep``, ``envelope``, ``harmonics``) and wall times (s) of the CMGs of
    ``model`` on its structure, which has response points; ``envelope_angles`` G: the grid ``0, 360/G, ...`` deg
    of every CMG (the caller has checked its memory, `estimate`); ``disturbances`` [N] (or empty): each CMG's
    wheel disturbance, None for its parameters' imbalance: every harmonic line of every CMG at the operating
    configuration (`analysis.harmonics`)."""
    t: dict[str, float] = {}
    structure = model.structure
    cm = model.sources
    N, P, G = model.n, structure.n_points, envelope_angles
    lines = model.speed_lines()
    theta0 = model.operating_theta()
    grid = np.arange(G) * (2 * math.pi / G)
    L = len(lines)
    d: dict[str, np.ndarray] = {**cmg_table(model), **point_table(model)}
    load = np.zeros((N, N, 6), complex)
    disp = np.zeros((N, P, 6), complex)
    trad = np.zeros((N, P, 6), complex)
    tot = {k: np.zeros((L, P, 6)) for k in ("given", "worst", "trad")}
    phases = np.full((L, P, 6, N), np.nan)
    tot_load = np.zeros((L, N, 6), complex)
    power = np.zeros(L)
    sweep = np.zeros((L, N, G, P, 6))
    env_amp = np.zeros((L, G**N, P, 6))
    env_max = np.zeros((L, P, 6))
    env_cfg = np.zeros((L, P, 6, N))
    env_worst = np.zeros((L, P, 6))
    env_pct = np.zeros((L, P, 6, len(PERCENTILES)))
    t.update(operating=0.0, traditional=0.0, angle_sweep=0.0, envelope=0.0)
    for li, (w, src) in enumerate(lines):
        t0 = time.perf_counter()
        ln = analysis.line(model, theta0[None], w, src)
        load[src], disp[src] = ln.mount_load()[0], ln.point_disp()[0]
        q = point_quantities(disp[src], w)  # [S_l, P, 6]
        tot["given"][li], tot["worst"][li] = coherent(q, axis=0)
        phases[li][..., src] = worst_phases_deg(q, np.rad2deg([cm[i].phase_rad for i in src]))
        tot_load[li] = load[src].sum(axis=0)
        power[li] = ln.power_into_plate()[0]
        t["operating"] += time.perf_counter() - t0
        t0 = time.perf_counter()
        rigid = ln.coupled.rigid_load[0, 0, :, :, 0]  # [N, 6] each CMG on the rigid base, plate axes
        trad_p = analysis.traditional(rigid, ln.H[0], N)[1]  # [P, 6, N_src]
        trad[src] = np.moveaxis(trad_p, -1, 0)[src]
        tot["trad"][li] = coherent(point_quantities(trad[src], w), axis=0)[0]
        t["traditional"] += time.perf_counter() - t0
        t0 = time.perf_counter()
        sw = analysis.line(model, angle_sweeps(theta0, grid), w, src)
        sweep[li] = coherent(point_quantities(sw.point_disp(), w), axis=1)[0].reshape(N, G, P, 6)
        t["angle_sweep"] += time.perf_counter() - t0
        t0 = time.perf_counter()
        env = envelope(model, ln, G)
        env_amp[li] = env.given
        env_max[li], env_cfg[li] = env.worst_configuration_deg()
        env_worst[li] = env.worst.max(axis=0)
        env_pct[li] = np.moveaxis(np.percentile(env.given, PERCENTILES, axis=0), 0, -1)
        t["envelope"] += time.perf_counter() - t0
    t0 = time.perf_counter()
    d.update(operating_harmonics(model, disturbances))
    t["harmonics"] = time.perf_counter() - t0
    omega = 2 * math.pi * d["lines/frequency_hz"][d["cmg/line"]]
    d.update({
        "operating/mount_load": load, "operating/point_disp": disp,
        "operating/point_accel": -(omega**2)[:, None, None] * disp,
        "operating/point_amplitude": np.abs(np.stack([point_quantities(disp[i], omega[i]) for i in range(N)])),
        "total/point_amplitude": tot["given"], "total/point_amplitude_worst_phase": tot["worst"],
        "total/worst_phases_deg": phases, "total/mount_load": tot_load, "total/power_into_plate": power,
        "traditional/point_disp": trad, "traditional/point_amplitude": tot["trad"],
        "angle_sweep/angle_deg": np.rad2deg(grid), "angle_sweep/point_amplitude": sweep,
        "envelope/angle_deg": np.rad2deg(grid), "envelope/configurations": env.configs,
        "envelope/amplitude": env_amp, "envelope/max": env_max, "envelope/worst_configuration_deg": env_cfg,
        "envelope/max_worst_phase": env_worst, "envelope/percentiles": env_pct,
    })
    return d, t


def estimate(model: Model, n_angles: int, plate_bytes: int, n_speeds: int = 0, n_grid: int = 1) -> resources.Estimate:
    """Peak memory of each step of a cluster run, from sizes known before anything is computed (the envelope
    grid included, so that a grid that does not fit is refused before it is allocated); ``n_grid`` T: the
    configurations of the gimbal-angle grid (``--angles``) of the transfers, the speed sweep and the modes."""
    N, P = model.n, model.structure.n_points
    L = len(model.speed_lines())
    n_conf = float(n_angles) ** N
    read = 3.0 * plate_bytes
    sweep = N * n_angles * (P * 6 * 16 * 4 + working_bytes(N, 1, 1, 1, P) / max(N * n_angles, 1))
    env = memory_bytes(N, n_angles, P, L)
    est = resources.Estimate()
    est.add("read plate file", read)
    est.add("operating point and angle sweeps", read + sweep)
    est.add(f"envelope (envelope_angles = {n_angles}: {n_angles}^{N} = {int(n_conf):,} gimbal configurations)",
            read + env, 3e-5 * n_conf * L)
    F = model.structure.frequency_hz.size
    T = n_grid
    kept_tf = 16.0 * T * F * (2 * 36 * N * N + 36 * P * N + 36 * N)  # mount loads, accelerations, points, rigid
    kept_s = 16.0 * T * n_speeds * (2 * 6 * N * N + 6 * P * N + 6 * N)
    est.add("transfer functions", read + kept_tf + working_bytes(N, T, F, 6, P), 2e-6 * T * F * N * N)
    est.add("speed sweep", read + kept_tf + kept_s + working_bytes(N, T, n_speeds, 1, P))
    est.add("coupled modes", read + kept_tf + kept_s + 320e3 * N * N * T)
    kept = n_conf * (L * P * 6 * 8 + N * 8) + kept_tf + kept_s
    est.add("write results", read + 3.0 * kept)
    est.output_bytes = int(kept + 1e6)
    return est



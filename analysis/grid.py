"""Responses over the gimbal-angle grid: the datasets every coupled run writes, for one CMG or many.

A run analyses configurations ``theta[t, i] = operating angle of CMG i + offset[t]``
(`analysis.run.configurations`; for one CMG at operating angle 0 the offsets are its
gimbal angles). Each function returns datasets keyed as ``pipelines.results_file.VARS``,
complex amplitudes ``x(t) = Re{X e^{i w t}}``, plate axes, with the axis order of that
layout: the configuration ``gimbal_angle`` [T] first, then frequency or speed, then
the response (CMG mount ``cmg`` [N] or response point [P] and its 6 components), then
the ``source`` [N] whose flywheel load or imbalance is the input (the other CMGs
present and silent), then the input's 6 components where there is one.

The fundamental of each source is its own wheel speed (its 1x line, `analysis.run.lines`).
"""

from __future__ import annotations

import math

import numpy as np

from . import run as analysis
from .closed_form import Coupled
from .metrics import point_quantities, pointing_jitter
from .model import Model


def cmg_table(model: Model) -> dict[str, np.ndarray]:
    """The CMGs [N] (name, mount, speed, phase, operating angle, R0, gimbal axis, line) and the spectral
    lines [L] (frequency Hz, speed rpm) of the model."""
    cm = model.sources
    lines = model.speed_lines()
    return {
        "cmg/name": np.array(model.names), "cmg/mount": np.array([c.mount for c in cm]),
        "cmg/speed_rpm": np.array([c.params.speed_rpm for c in cm], dtype=float),
        "cmg/phase_deg": np.rad2deg([c.phase_rad for c in cm]),
        "cmg/gimbal_angle_deg": np.rad2deg(model.operating_theta()), "cmg/R0": np.array([c.R0 for c in cm]),
        "cmg/gimbal_axis": np.array([c.gimbal_axis for c in cm]),
        "cmg/line": np.array([next(k for k, (_, s) in enumerate(lines) if i in s) for i in range(model.n)]),
        "lines/frequency_hz": np.array([w / (2 * math.pi) for w, _ in lines]),
        "lines/speed_rpm": np.array([w * 30 / math.pi for w, _ in lines]),
    }


def point_table(model: Model) -> dict[str, np.ndarray]:
    """Names [P], reference positions [P, 3] (m) and kinds [P] of the structure's response points."""
    st = model.structure
    return {"response_point/name": np.array(st.point_names),
            "response_point/position": np.asarray(st.point_positions, dtype=float).reshape(-1, 3),
            "response_point/kind": np.array(st.point_kinds)}


def speed_sweep(model: Model, theta: np.ndarray, rpm: np.ndarray) -> dict[str, np.ndarray]:
    """The 1x order sweep, every wheel at each speed ``rpm`` [S], each source's imbalance alone: mount loads
    and accelerations [T, S, N, 6, N_src], rigid-base loads [T, S, N, 6], point accelerations [T, S, P, 6, N_src]."""
    sw, _ = analysis.speed_sweep(model, theta, rpm)
    d = {"speed_sweep/rpm": np.asarray(rpm, dtype=float), "speed_sweep/flexible_load": sw.mount_load[..., 0],
         "speed_sweep/rigid_load": sw.rigid_load[..., 0], "speed_sweep/flexible_accel": sw.mount_accel[..., 0]}
    if sw.point_disp is not None:
        w2 = (np.asarray(rpm, dtype=float) * np.pi / 30) ** 2
        d["speed_sweep/point_accel"] = -w2[None, :, None, None, None] * sw.point_disp[..., 0]
    return d


def fundamentals(model: Model, theta: np.ndarray) -> dict[str, np.ndarray]:
    """Each source's imbalance alone at its own line, for every configuration ``theta`` [T, N] (rad): the coupled
    mount loads and accelerations, the rigid-base (blocked) loads, the traditional estimate (each CMG's
    rigid-base loads on the bare structure) at the mounts and the points, the point motion and the power fed
    into the structure by each line."""
    lines = analysis.lines(model, theta)
    op = analysis.operating_responses(model, lines)
    N, P = model.n, model.structure.n_points
    omega = op["omega"]  # [N_src] rad/s of each source's line
    rigid = op["rigid_load"]  # [T, N, 6]
    trad_m = np.empty(rigid.shape + (N,), complex)  # [T, N, 6, N_src]
    trad_p = np.empty((len(theta), P, 6, N), complex)
    for ln in lines:
        H = np.broadcast_to(ln.H[0], (len(theta),) + ln.H.shape[1:])
        m, p = analysis.traditional(rigid, H, N)
        trad_m[..., ln.sources] = m[..., ln.sources]
        trad_p[..., ln.sources] = p[..., ln.sources]
    w2 = omega**2
    d = {
        "flexible/reaction_load_fundamental": np.moveaxis(op["mount_load"], 1, -1),
        "rigid/reaction_load_fundamental": rigid,
        "flexible/mount_accel_fundamental": np.moveaxis(op["mount_accel"], 1, -1),
        "traditional/mount_accel_fundamental": -w2 * trad_m,
        "flexible/power_into_plate": np.stack([ln.power_into_plate() for ln in lines], axis=-1),
    }
    if P:
        disp = np.moveaxis(op["point_disp"], 1, -1)  # [T, P, 6, N_src]
        q = point_quantities(np.moveaxis(disp, -1, -2), omega)  # [T, P, N_src, 6]
        q_trad = point_quantities(np.moveaxis(trad_p, -1, -2), omega)
        d.update({
            "flexible/point_disp_fundamental": disp,
            "flexible/point_accel_fundamental": -w2 * disp,
            "flexible/point_amplitude_fundamental": np.moveaxis(np.abs(q), -1, -2),
            "flexible/pointing_jitter_fundamental": pointing_jitter(q),
            "traditional/point_disp_fundamental": trad_p,
            "traditional/point_amplitude_fundamental": np.moveaxis(np.abs(q_trad), -1, -2),
            "traditional/pointing_jitter_fundamental": pointing_jitter(q_trad),
        })
    return d


def transfers(model: Model, theta: np.ndarray) -> dict[str, np.ndarray]:
    """Per unit flywheel load (gimbal-frame components) of each source over the structure's grid: mount loads
    and accelerations [T, F, N, 6, N_src, 6], rigid-base loads [T, F, N, 6, 6], point accelerations
    [T, F, P, 6, N_src, 6] (computed in place of the point displacements: no second copy)."""
    tr: Coupled = analysis.transfer_functions(model, theta)
    d = {"frequency_hz": model.structure.frequency_hz, "flexible/load_transfer": tr.mount_load,
         "flexible/accel_transfer": tr.mount_accel, "rigid/load_transfer": tr.rigid_load}
    if tr.point_disp is not None:
        u = tr.point_disp
        u *= -((2 * np.pi * np.asarray(model.structure.frequency_hz, dtype=float)) ** 2)[:, None, None, None, None]
        tr.point_disp = None
        d["flexible/point_accel_transfer"] = u
    return d


def coupled_modes(model: Model, theta: np.ndarray) -> dict[str, np.ndarray]:
    """Natural frequencies (Hz) and damping ratios [T, modes] of the CMGs on the FE plate up to the top of its
    grid (`analysis.modes`); empty for a structure without an FE model (a measured FRF)."""
    st = model.structure
    if st.fe is None:
        return {}
    from .modes import coupled_modes as modes_of

    m = modes_of(model.sources, model.mounts, theta, st.fe, f_max_hz=float(st.frequency_hz[-1]),
                 isolators=model.isolators)
    return {"flexible/natural_frequency_hz": m.natural_frequency_hz, "flexible/damping_ratio": m.damping_ratio}

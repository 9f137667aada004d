"""Every harmonic line of every CMG at its own wheel speed, at the operating configuration.

Each source i carries a wheel disturbance (`disturbance.DisturbanceModel`; default the imbalance of its
parameters, `disturbance.from_cmg_imbalance`). Its harmonic line l is the flywheel load
``unit_load_l Omega_i^2`` (frame g) at ``f = h_l Omega_i / 2 pi``, the other CMGs present and silent, every
flywheel gyroscopic at its own speed. All (source, line) samples go to the solver in one call: sample k is one
frequency with only its source loaded (`analysis.solve.couple` with ``forces`` [N, K, 6]). Lines outside the
structure model's frequency range are not computed (NaN, ``valid`` False).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from disturbance import DisturbanceModel, from_cmg_imbalance

from .metrics import point_quantities
from .model import Model


def source_models(model: Model, disturbances: Sequence[DisturbanceModel | None] = ()) -> list[DisturbanceModel]:
    """The disturbance of each source [N]: the given model, else its parameters' imbalance."""
    given = list(disturbances) or [None] * model.n
    return [d if d is not None else from_cmg_imbalance(c.params.imbalance) for d, c in zip(given, model.sources)]


def operating_harmonics(model: Model, disturbances: Sequence[DisturbanceModel | None] = ()) -> dict[str, np.ndarray]:
    """The ``harmonics/...`` datasets of a cluster run (``pipelines.results_file.VARS``), K = all lines of all
    sources: ``source`` [K] (CMG names), ``h``, ``frequency_hz``, ``speed_rpm``, ``label``, ``valid`` [K];
    ``flywheel_load`` [K, 6] (frame g), ``mount_load`` [K, N, 6] (every CMG's mount), ``rigid_load`` [K, 6]
    (the source on a rigid base), ``point_disp``/``point_accel`` [K, P, 6], ``point_amplitude`` [K, P, 6]
    (|a| m/s^2, |theta| rad); plate axes."""
    st = model.structure
    N, P = model.n, st.n_points
    src, h, unit, lab = [], [], [], []
    for i, dm in enumerate(source_models(model, disturbances)):
        ln = dm.lines()
        src += [i] * ln.h.size
        h.append(ln.h)
        unit.append(ln.unit_load)
        lab += list(ln.labels)
    src_a = np.array(src, dtype=int)
    h_a = np.concatenate(h) if h else np.zeros(0)
    spin = np.array([model.sources[i].spin_rad_s for i in src], dtype=float)
    f = h_a * spin / (2 * math.pi)
    load_g = np.concatenate(unit).reshape(-1, 6) * (spin**2)[:, None]
    f_lo = 0.0 if st.fe is not None else float(st.frequency_hz[0])
    valid = (f > 0) & (f <= st.frequency_hz[-1] * (1 + 1e-12)) & (f >= f_lo * (1 - 1e-12))
    K = f.size
    mount = np.full((K, N, 6), np.nan, complex)
    rigid = np.full((K, 6), np.nan, complex)
    disp = np.full((K, P, 6), np.nan, complex)
    k = np.flatnonzero(valid)
    if k.size:
        s = src_a[k]
        forces = np.zeros((N, k.size, 6), complex)
        forces[s, np.arange(k.size)] = load_g[k]
        c = model.couple(model.operating_theta()[None], f[k], [c.spin_rad_s for c in model.sources],
                         model.receptance(f[k]), forces=forces)
        n = np.arange(k.size)
        mount[k] = c.mount_load[0][n, :, :, s, 0]
        rigid[k] = c.rigid_load[0][n, s, :, 0]
        disp[k] = c.point_disp[0][n, :, :, s, 0]
    w = 2 * math.pi * f
    return {"harmonics/source": np.array([model.names[i] for i in src]), "harmonics/h": h_a,
            "harmonics/frequency_hz": f, "harmonics/speed_rpm": spin * 30 / math.pi,
            "harmonics/label": np.array(lab), "harmonics/valid": valid, "harmonics/flywheel_load": load_g,
            "harmonics/mount_load": mount, "harmonics/rigid_load": rigid, "harmonics/point_disp": disp,
            "harmonics/point_accel": -(w**2)[:, None, None] * disp,
            "harmonics/point_amplitude": np.abs(point_quantities(disp, w[:, None]))}

"""How well is a coupled transfer at a lightly damped resonance determined? The closed form and the engine
against a 40-digit solve of the directly assembled model (mpmath), at the worst sample of the default run.

    pip install -e .[precision]
    python -m pipelines.build_plate --out out/plate.h5
    python bench/precision.py --plate out/plate.h5 [--old OLD/results.h5]

The reference takes the same float64 data (plate receptance at the mount, the CMG's 18-DOF matrices of
`cmg.assembled_matrices` rotated into plate axes) and solves ``D z = f`` with ``D = L^T H^-1 L + D_cmg``
in 40-digit arithmetic, so its only error is the float64 rounding of those inputs. ``--old`` also compares
a results.h5 written by an earlier version (schema v3, its ``flexible/load_transfer [T, F, 6, 6]``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench._machine import machine  # noqa: E402


def reference(c, H: np.ndarray, w: float, theta: float) -> np.ndarray:
    """Load on the plate per unit flywheel load [6, 6] (mount load, gimbal-frame input), 40 digits."""
    import mpmath as mp

    import cmg

    mp.mp.dps = 40
    L = np.zeros((6, 18))
    L[:, 12:18] = cmg.point_transfer(c.R0 @ cmg.bracket_c2_offset(c.params))
    m_, c_, g_, k_, _ = cmg.assembled_matrices(c.params, c.spin_rad_s, theta, base="free", frame="0")
    Q = np.kron(np.eye(3), c.T0)
    D_cmg = Q @ (k_ + 1j * w * (c_ + g_) - w * w * m_) @ Q.T

    def mat(a):
        return mp.matrix([[mp.mpc(complex(x)) for x in row] for row in np.atleast_2d(a)])

    Z, Lm = mat(H) ** -1, mat(L)
    D = Lm.T * Z * Lm + mat(D_cmg)
    out = np.zeros((6, 6), complex)
    for j in range(6):
        f = np.zeros(18, complex)
        f[:6] = c.T0 @ cmg.gimbal_rotation(theta) @ np.eye(6)[j]
        load = Z * (Lm * mp.lu_solve(D, mat(f[:, None])))
        out[:, j] = [complex(load[i]) for i in range(6)]
    return out, float(np.linalg.cond(np.array(D.tolist(), dtype=complex)))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--plate", type=Path, default=ROOT / "out" / "plate.h5")
    ap.add_argument("--old", type=Path, default=None, help="results.h5 of an earlier version (schema v3)")
    a = ap.parse_args()
    from pipelines import couple

    args = couple.parse_args(["--plate", str(a.plate), "--quiet", "--allow-stale"])
    res, _, _ = couple.run(args)
    tr = res.one("flexible/load_transfer")  # [T, F, 6, 6]
    top = np.abs(tr).max()
    model = couple.single_model(args, couple.load_params(args))
    c = model.sources[0]
    # the worst-conditioned sample: where the engine and the closed form differ most
    from analysis.solve import couple as solve

    th = np.deg2rad(res.gimbal_angle_deg)
    f = res.frequency_hz
    H = model.grid_receptance()
    if a.old is not None:
        import h5py

        with h5py.File(a.old) as h:
            old = h["flexible/load_transfer"][()]
        t, k = np.unravel_index(np.argmax(np.abs(old - tr).max(axis=(2, 3))), old.shape[:2])
    else:
        old = None
        eng = solve(model.sources, th[:, None], f, [c.spin_rad_s], H, method="engine").mount_load[:, :, 0, :, 0, :]
        t, k = np.unravel_index(np.argmax(np.abs(eng - tr).max(axis=(2, 3))), tr.shape[:2])
    w = 2 * np.pi * f[k]
    ref, cond = reference(c, H[k], w, th[t])
    one = (np.array([[th[t]]]), f[k:k + 1], [c.spin_rad_s], H[k:k + 1])
    rows = {"closed form (results.h5)": tr[t, k],
            "engine": solve(model.sources, *one, method="engine").mount_load[0, 0, 0, :, 0, :]}
    if old is not None:
        rows[f"earlier version ({a.old})"] = old[t, k]
    print(f"machine: {machine()}")
    print(f"sample: gimbal angle {res.gimbal_angle_deg[t]:g} deg, {f[k]:g} Hz; condition number of D {cond:.2e} "
          f"(float64 rounding of the inputs alone can move z by up to about cond * 1.1e-16 = {cond * 1.1e-16:.1e})")
    print(f"{'solution':<60s} {'max |x - ref| / max |dataset|':>30s}")
    for name, x in rows.items():
        print(f"{name:<60s} {np.abs(x - ref).max() / top:30.2e}")
    for (n1, x1), (n2, x2) in ((p, q) for i, p in enumerate(rows.items()) for q in list(rows.items())[i + 1:]):
        print(f"{n1 + ' vs ' + n2:<60s} {np.abs(x1 - x2).max() / top:30.2e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

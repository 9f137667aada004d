"""Where the multibody-vs-DSM error comes from, and that it goes when its cause goes.

``python bench/validate_convergence.py [--plate out/plate.h5] [--out out/validation_convergence.png]``

Three panels, one gimbal angle (30 deg unless --theta), each error = max over the
six components of |X_mb - X_ref| / max|X_ref| of the group:

1. integration step h (2^-12 .. 2^-16 s): flexible loads and accelerations and
   rigid-base loads against the frequency-domain reference with the *same*
   superelement plate (no CB truncation in the difference) and with the DSM
   plate receptance (modal + residual, what results.h5 uses): the O(h^2)
   period error of the implicit integrator dominates and falls 4x per halving
   until it meets the floor of the superelement-vs-DSM plate difference;
2. window: the Hann-squared (default), Hann and rectangular windowed DFTs on
   1 s records (the default length) after 0.25 .. 4 s of settling: the leakage of the barely damped
   start-up transient (coupled modes at 84-87 and 112 Hz) falls with the window's
   side lobes (1/k^5, 1/k^3, 1/k);
3. theta = 0, rigid base: Lie-group nodes with and without the constant
   node-frame offset (rotation vectors at zero lose precision: a spurious
   ~1 kHz oscillation, an erratic ~2-7e-4 error).
Prints the numbers and the wall time.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from _machine import machine  # noqa: E402  (before the bench folder leaves sys.path)

sys.path = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).resolve().parent]

import cmg  # noqa: E402
from fem.plate_file import read_plate  # noqa: E402
from pipelines.multibody import model as mb_model  # noqa: E402
from pipelines.multibody.fft import WINDOWS, Record, harmonic_amplitude, select_record  # noqa: E402
from pipelines.multibody.model import IntegrationSettings, simulate  # noqa: E402
from pipelines.multibody.plate_body import plate_superelement  # noqa: E402
from cmg.mounted import frequency_domain_reference  # noqa: E402


def group_error(x: np.ndarray, ref: np.ndarray) -> float:
    scale = np.r_[np.repeat(np.abs(ref[:3]).max(), 3), np.repeat(np.abs(ref[3:]).max(), 3)]
    return float((np.abs(x - ref) / scale).max())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--plate", type=Path, default=Path("out/plate.h5"))
    ap.add_argument("--theta", type=float, default=30.0, help="gimbal angle [deg] for panels 1-2")
    ap.add_argument("--out", type=Path, default=Path("out/validation_convergence.png"))
    args = ap.parse_args()
    t_start = time.perf_counter()
    p = cmg.CMGParams.default()
    w = p.spin_rad_s
    plate = read_plate(args.plate)
    se = plate_superelement(plate, w)
    th = np.deg2rad(args.theta)
    ref_dsm = frequency_domain_reference(p, [th], plate.receptance([w / (2 * np.pi)])[0, :6, :6])
    ref_se = frequency_domain_reference(p, [th], se.mount_receptance([w])[0, :6, :6])

    # 1. step size
    steps = 2.0 ** -np.arange(12, 17)
    rows = []
    for h in steps:
        st = IntegrationSettings(step_s=h, duration_s=2.0, settle_s=0.5)
        flex, rigid = simulate(p, th, se, st), simulate(p, th, None, st)
        rec = select_record(flex.t, w, st.settle_s)
        load = harmonic_amplitude(flex.t, flex.load, w, rec)
        acc = harmonic_amplitude(flex.t, flex.accel, w, rec)
        rl = harmonic_amplitude(rigid.t, rigid.load, w, rec)
        rows.append([group_error(load, ref_se.flexible_load[0]), group_error(acc, ref_se.flexible_accel[0]),
                     group_error(rl, ref_se.rigid_load[0]), group_error(load, ref_dsm.flexible_load[0]),
                     group_error(acc, ref_dsm.flexible_accel[0])])
        print(f"h = 2^{np.log2(h):.0f} s: flexible load {rows[-1][0]:.2e} accel {rows[-1][1]:.2e} rigid {rows[-1][2]:.2e}"
              f" | vs DSM plate: load {rows[-1][3]:.2e} accel {rows[-1][4]:.2e}  ({flex.wall_s:.1f} s)", flush=True)
    rows = np.array(rows)

    # 2. window and settling time (one long run)
    st = IntegrationSettings(step_s=2.0**-15, duration_s=6.0, settle_s=0.25)
    flex = simulate(p, th, se, st)
    settles = np.array([0.25, 0.5, 1.0, 2.0, 3.0, 4.0])
    win = []
    for s0 in settles:
        rec = Record(int(np.searchsorted(flex.t, s0 - 1e-9)), 2048, 100, True)  # 1 s = 100 periods from s0
        win.append([group_error(harmonic_amplitude(flex.t, flex.accel, w, rec, name), ref_se.flexible_accel[0])
                    for name in WINDOWS])
        print(f"settle {s0:g} s, 1 s record: " + ", ".join(f"{n} {e:.2e}" for n, e in zip(WINDOWS, win[-1])),
              flush=True)
    win = np.array(win)

    # 3. theta = 0, rigid base, node-frame offset on/off
    ref0 = cmg.blocked_loads(p, 0.0)
    offs = {}
    for name, q in (("with offset", mb_model.NODE_FRAME_OFFSET), ("without offset", np.eye(3))):
        saved = mb_model.NODE_FRAME_OFFSET
        mb_model.NODE_FRAME_OFFSET = q
        try:
            e = []
            for h in steps[:4]:
                r = simulate(p, 0.0, None, IntegrationSettings(step_s=h, duration_s=2.0, settle_s=0.5))
                rec = select_record(r.t, w, 0.5)
                e.append(group_error(harmonic_amplitude(r.t, r.load, w, rec), ref0))
            offs[name] = np.array(e)
        finally:
            mb_model.NODE_FRAME_OFFSET = saved
        print(f"theta = 0 rigid, {name}: " + ", ".join(f"{v:.1e}" for v in offs[name]), flush=True)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 3, figsize=(15, 4.5))
    a = ax[0]
    for k, lab in enumerate(["flexible loads", "flexible accelerations", "rigid-base loads"]):
        a.loglog(steps, rows[:, k], "o-", label=f"{lab} (vs same CB plate)")
    a.loglog(steps, rows[:, 3], "s--", mfc="none", label="flexible loads (vs DSM plate receptance)")
    a.loglog(steps, rows[:, 4], "^--", mfc="none", label="flexible accelerations (vs DSM plate receptance)")
    a.loglog(steps, rows[0, 0] * (steps / steps[0]) ** 2, "k:", label="slope 2")
    a.axhline(0.01, color="r", lw=0.8)
    a.set_xlabel("integration step h [s]")
    a.set_ylabel("max error / largest of group")
    a.set_title(f"1. time step (theta = {args.theta:g} deg)")
    a.legend(fontsize=7)
    a = ax[1]
    for k, (name, mark) in enumerate(zip(WINDOWS, "o^s")):
        a.semilogy(settles, win[:, k], mark + "-", label=f"{name} window")
    a.set_xlabel("settling time before a 1 s record [s]")
    a.set_title("2. start-up transient leakage (accelerations)")
    a.legend(fontsize=8)
    a = ax[2]
    for name, e in offs.items():
        a.loglog(steps[:4], e, "o-", label=name)
    a.set_xlabel("integration step h [s]")
    a.set_title("3. theta = 0, rigid base: Lie-group node-frame offset")
    a.legend(fontsize=8)
    for a in (ax[0], ax[2]):
        a.minorticks_off()
        a.set_xticks(steps, [f"$2^{{{np.log2(h):.0f}}}$" for h in steps])
    for a in ax:
        a.grid(alpha=0.3, which="both")
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=120)
    print(f"written {args.out}; wall time {time.perf_counter() - t_start:.1f} s on {machine()}")


if __name__ == "__main__":
    main()

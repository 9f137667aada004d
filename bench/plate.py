"""Plate benchmark: ``python bench/plate.py [--direct-mesh coarse|default]``.

Prints, per mesh (coarse, default, fine), the DOFs and the wall time of
assembly, eigen-solution and the 4801-point FRF (modal + residual), and the
peak resident memory of the process that built it (each mesh runs in its
own subprocess). Then, on one mesh, compares the modal-plus-residual FRF
with the direct harmonic solve on the full 0-300 Hz / 0.0625 Hz grid: time
ratio and maximum error (baseline = direct solve, same run).
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time

import numpy as np
from _machine import machine

MESHES = {
    "coarse": ["mesh.element_size=0.1", "mesh.edge_size=0.02"],
    "default": [],
    "fine": ["mesh.element_size=0.025", "mesh.edge_size=0.002", "mesh.growth=1.2"],
}


def one(name: str) -> dict:
    """Build one mesh in this process and report timings."""
    from fem.build import build
    from fem.config import PlateConfig

    cfg = PlateConfig.load(overrides=MESHES[name])
    res = build(cfg)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return {"name": name, "elements": int(res.model.mesh.t.shape[1]), "dofs": int(res.model.Kr.shape[0]),
            "modes": len(res.modes), **{f"t_{k}": float(v) for k, v in res.timings.items()}, "peak_MB": peak}


def direct_vs_modal(name: str) -> dict:
    from fem.build import build
    from fem.config import PlateConfig
    from fem.frf import direct_frf

    res = build(PlateConfig.load(overrides=MESHES[name]))
    m = res.model
    w = 2 * np.pi * res.frequency_hz
    t0 = time.perf_counter()
    Hd = direct_frf(m.Kr, m.Mr, m.mount_dofs, w, res.damping, res.modes.omega, res.modes.shapes, progress=True)
    t_direct = time.perf_counter() - t0
    from fem.frf import modal_frf

    t0 = time.perf_counter()
    Hm = modal_frf(w, res.modes.omega, res.modes.shapes[m.mount_dofs], res.damping, res.residual, res.residual2)
    t_modal = time.perf_counter() - t0
    diag_err = np.abs(np.einsum("fii->fi", Hm) / np.einsum("fii->fi", Hd) - 1).max()
    entry_err = (np.abs(Hm - Hd).max(axis=(1, 2)) / np.abs(Hd).max(axis=(1, 2))).max()
    return {"mesh": name, "dofs": int(m.Kr.shape[0]), "freqs": len(w), "t_direct": t_direct, "t_modal": t_modal,
            "t_modal_incl_eigen": t_modal + res.timings["eigen"] + res.timings["frf"],
            "diag_err": float(diag_err), "entry_err": float(entry_err)}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--direct-mesh", default="coarse", choices=list(MESHES))
    p.add_argument("--child", help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.child:
        print(json.dumps(one(args.child)))
        return
    print(f"machine: {machine()}")
    rows = []
    for name in MESHES:
        out = subprocess.run([sys.executable, __file__, "--child", name], capture_output=True, text=True, check=True)
        rows.append(json.loads(out.stdout.strip().splitlines()[-1]))
    print(f"\n{'mesh':<8s} {'elements':>8s} {'DOFs':>7s} {'modes':>5s} {'assembly':>9s} {'eigen':>7s} {'FRF':>6s} "
          f"{'CB':>6s} {'peak MB':>8s}")
    for r in rows:
        print(f"{r['name']:<8s} {r['elements']:8d} {r['dofs']:7d} {r['modes']:5d} {r['t_assembly']:9.2f} {r['t_eigen']:7.2f} "
              f"{r['t_frf']:6.2f} {r['t_craig_bampton']:6.2f} {r['peak_MB']:8.0f}")
    print("(seconds; FRF = static solve + residual terms + 4801-point modal synthesis)")
    d = direct_vs_modal(args.direct_mesh)
    print(f"\nFRF on the full grid, {d['mesh']} mesh ({d['dofs']} DOFs), {d['freqs']} frequencies, 6x6 mount receptance:")
    print(f"  direct harmonic solve (baseline)   {d['t_direct']:9.2f} s")
    print(f"  modal + residual synthesis         {d['t_modal']:9.4f} s   ratio {d['t_direct'] / d['t_modal']:9.0f}x")
    print(f"  modal incl. eigen + static solves  {d['t_modal_incl_eigen']:9.2f} s   ratio {d['t_direct'] / d['t_modal_incl_eigen']:9.1f}x")
    print(f"  max error: diagonal {d['diag_err']:.2e} (relative), any entry {d['entry_err']:.2e} (relative to |H|max)")


if __name__ == "__main__":
    main()

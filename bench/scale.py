"""Scale benchmark: ``python bench/scale.py [--cases 20k,100k,300k,1M] [--solvers pardiso,cholmod] [--png out/scale.png]``.

Builds the default plate (Craig-Bampton included, no VTU/PNG/HDF5 output)
on meshes of about 20 k, 100 k, 300 k and 1 M DOFs, each case and sparse
solver (``fem.solvers`` backends; default: the first installed) in its own
subprocess, and prints the wall time of every step and the peak resident
memory (total and per DOF). The Craig-Bampton step runs in a forked child
beside the eigen solve (its own time in the CB column); ``peak GB`` is the
build process, ``CB GB`` that child (they share the factorization's pages,
so the machine needs less than the sum). Then it fits ``t = a n^p`` and
``memory = b n^q`` over the cases of each solver (least squares in log-log)
and draws both in a log-log PNG. Each case is stopped after ``--timeout``
seconds (reported as such). The machine line and the load column give the
load: other jobs on the machine inflate every time.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from _machine import load, machine

ROOT = Path(__file__).resolve().parent.parent
CASES = {  # mesh overrides of the default rectangle (far-field size, footprint-edge size)
    "20k": ["mesh.element_size=0.05", "mesh.edge_size=0.004"],
    "100k": ["mesh.element_size=0.0125", "mesh.edge_size=0.002"],
    "300k": ["mesh.element_size=0.0065", "mesh.edge_size=0.001"],
    "1M": ["mesh.element_size=0.0032", "mesh.edge_size=0.001"],
}
STEPS = ("mesh", "assembly", "factorization", "eigen", "frf", "craig_bampton")


def child(case: str, solver: str) -> dict:
    os.environ["CMGPLATE_SOLVER"] = solver
    from fem.build import build
    from fem.config import PlateConfig

    t0 = time.perf_counter()
    res = build(PlateConfig.load(overrides=CASES[case] + ["output.vtu=false", "output.png=false"]))
    total = time.perf_counter() - t0
    return {"case": case, "solver": solver, "dofs": int(res.model.Kr.shape[0]), "nnz": int(res.model.Kr.nnz),
            "modes": len(res.modes), "cb_modes": len(res.craig_bampton.omega_q),
            **{f"t_{k}": float(res.timings.get(k, 0.0)) for k in STEPS}, "t_total": total,
            "peak_MB": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
            "cb_peak_MB": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0}


def fit(n: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """``(p, a)`` of ``y = a n^p`` (least squares on logs)."""
    p, loga = np.polyfit(np.log(n), np.log(y), 1)
    return float(p), float(np.exp(loga))


def plot(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    solvers = list(dict.fromkeys(r["solver"] for r in rows))
    main = [r for r in rows if r["solver"] == solvers[0]]
    n = np.array([r["dofs"] for r in main], dtype=float)
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    for key in ("assembly", "factorization", "eigen", "frf", "craig_bampton", "total"):
        y = np.array([r[f"t_{key}"] for r in main])
        label = f"{key} ({solvers[0]})" if key == "total" else key
        if len(main) >= 2 and np.all(y > 0):
            p, _ = fit(n, y)
            label += f" (n^{p:.2f})"
        ax1.loglog(n, y, "o-", label=label)
    for other in solvers[1:]:
        sub = [r for r in rows if r["solver"] == other]
        for key, style in (("total", "k--"), ("factorization", "k:")):
            ns = np.array([r["dofs"] for r in sub], dtype=float)
            y = np.array([r[f"t_{key}"] for r in sub])
            label = f"{key} ({other})" + (f" (n^{fit(ns, y)[0]:.2f})" if len(sub) >= 2 and np.all(y > 0) else "")
            ax1.loglog(ns, y, style, marker="x", label=label)
    ax1.set_xlabel("DOFs")
    ax1.set_ylabel("wall time [s]")
    ax1.grid(True, which="both", alpha=0.3)
    ax1.legend(fontsize=7)
    m = np.array([r["peak_MB"] for r in main])
    label = f"peak resident memory, build process ({solvers[0]})"
    if len(main) >= 2:
        q, _ = fit(n, m)
        label += f" (n^{q:.2f})"
    ax2.loglog(n, m / 1024, "s-", label=label)
    ax2.loglog(n, np.array([r["cb_peak_MB"] for r in main]) / 1024, "^:", label="Craig-Bampton child")
    ax2.set_xlabel("DOFs")
    ax2.set_ylabel("GB")
    ax2.grid(True, which="both", alpha=0.3)
    ax2.legend(fontsize=8)
    fig.suptitle(f"plate build scaling ({load()})", fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.png")
    fig.savefig(tmp, dpi=110)
    os.replace(tmp, path)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--cases", default=",".join(CASES), help="comma-separated subset of " + ",".join(CASES))
    p.add_argument("--solvers", help="comma-separated fem.solvers backends (default: the first installed); "
                   "the first one is fitted and drawn in full")
    p.add_argument("--others-up-to", metavar="CASE", help="run the solvers after the first only up to this case "
                   "(e.g. 300k: the 1 M case with the first solver only)")
    p.add_argument("--png", type=Path, default=Path("out/scale.png"))
    p.add_argument("--timeout", type=float, default=900.0, help="seconds per case")
    p.add_argument("--child", nargs=2, help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.child:
        print(json.dumps(child(*args.child)))
        return
    from fem.solvers import available_backends

    solvers = args.solvers.split(",") if args.solvers else available_backends()[:1]
    missing = [s for s in solvers if s not in available_backends()]
    if missing:
        p.error(f"--solvers: not installed here: {missing} (installed: {available_backends()})")
    cases = [c for c in args.cases.split(",") if c]
    bad = [c for c in cases if c not in CASES]
    if bad:
        p.error(f"--cases: unknown {bad}; choose from {list(CASES)}")
    print(f"machine: {machine()}")
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    rows = []
    print(f"\n{'case':<5s} {'solver':<8s} {'DOFs':>8s} {'modes':>5s} {'CB':>4s} " + " ".join(f"{k[:8]:>8s}" for k in STEPS)
          + f" {'total':>8s} {'peak GB':>8s} {'CB GB':>6s} {'kB/DOF':>7s}  load", flush=True)
    last_other = cases.index(args.others_up_to) if args.others_up_to in cases else len(cases) - 1
    for i, case in enumerate(cases):
        for solver in solvers if i <= last_other else solvers[:1]:
            try:
                run = subprocess.run([sys.executable, __file__, "--child", case, solver], capture_output=True, text=True,
                                     env=env, cwd=ROOT, timeout=args.timeout)
            except subprocess.TimeoutExpired:
                print(f"{case:<5s} {solver:<8s} stopped after {args.timeout:.0f} s ({load()})", flush=True)
                continue
            if run.returncode:
                print(f"{case:<5s} {solver:<8s} failed (exit {run.returncode}): {run.stderr.strip().splitlines()[-1:]}",
                      flush=True)
                continue
            r = json.loads(run.stdout.strip().splitlines()[-1])
            rows.append(r)
            print(f"{case:<5s} {solver:<8s} {r['dofs']:8d} {r['modes']:5d} {r['cb_modes']:4d} "
                  + " ".join(f"{r[f't_{k}']:8.1f}" for k in STEPS)
                  + f" {r['t_total']:8.1f} {r['peak_MB'] / 1024:8.2f} {r['cb_peak_MB'] / 1024:6.2f} "
                  f"{r['peak_MB'] * 1024 / r['dofs']:7.1f}  {os.getloadavg()[0]:.1f}", flush=True)
    for solver in solvers:
        sub = [r for r in rows if r["solver"] == solver]
        if len(sub) >= 2:
            n = np.array([r["dofs"] for r in sub], dtype=float)
            print(f"\nfitted exponents, {solver} (t ~ n^p over its cases above):")
            for key in ("assembly", "factorization", "eigen", "craig_bampton", "total"):
                y = np.array([r[f"t_{key}"] for r in sub])
                if np.all(y > 0):
                    print(f"  {key:<14s} p = {fit(n, y)[0]:.2f}")
            print(f"  peak memory    q = {fit(n, np.array([r['peak_MB'] for r in sub]))[0]:.2f}")
    print(f"\n{load()} at the end")
    if rows:
        plot(rows, args.png)
        print(f"\nfigure: {args.png}")


if __name__ == "__main__":
    main()

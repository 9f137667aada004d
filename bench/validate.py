"""Validation benchmark: ``python bench/validate.py [--plate out/plate.h5] [--results out/results.h5]``.

Runs the whole multibody validation (``pipelines.validate.run``: every gimbal angle of
the results file, flexible plate and rigid base, ``--jobs`` processes, no files
written) twice in this run on the same inputs:

- baseline: the earlier settings, 4 s from rest, 1 s settling, a 3 s Hann record;
- default: 1.25 s from rest, 0.25 s settling, a 1 s Hann-squared record;

and prints per setting the wall and CPU time (this process and its workers), the
largest complex error per quantity against the DSM, and the largest change of any
multibody amplitude between the two settings (relative to the largest DSM amplitude
of its three-component group). Needs the outputs of ``python -m pipelines.build_plate``
and ``python -m pipelines.couple``; ``--only`` runs one of the two.
"""

from __future__ import annotations

import argparse
import resource
import sys
import time
from pathlib import Path

import numpy as np

from _machine import load, machine  # noqa: E402  (before the bench folder leaves sys.path)

sys.path = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).resolve().parent]

from pipelines import validate  # noqa: E402

SETTINGS = {
    "baseline": ["--duration", "4", "--settle", "1", "--window", "hann"],
    "default": [],
}


def cpu_s() -> float:
    """User + system CPU time of this process and its finished children [s]."""
    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def group_scale(dsm: np.ndarray) -> np.ndarray:
    """[T, 6] -> [T, 6]: the largest |DSM| amplitude of each component's group of three."""
    a = np.abs(dsm)
    return np.hstack([np.repeat(a[:, :3].max(1, keepdims=True), 3, 1), np.repeat(a[:, 3:].max(1, keepdims=True), 3, 1)])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--plate", type=Path, default=Path("out/plate.h5"))
    ap.add_argument("--results", type=Path, default=Path("out/results.h5"))
    ap.add_argument("--angles", default=None, help="gimbal angles [deg] (default: all of the results file)")
    ap.add_argument("--jobs", type=int, default=0, help="processes (default: one per core)")
    ap.add_argument("--only", choices=list(SETTINGS), help="run one setting only")
    a = ap.parse_args()
    print(f"machine: {machine()}")
    common = ["--plate", str(a.plate), "--results", str(a.results), "--quiet", "--jobs", str(a.jobs)]
    if a.angles:
        common += ["--angles", a.angles]
    out = {}
    for name, extra in SETTINGS.items():
        if a.only and name != a.only:
            continue
        args = validate.parse_args(common + extra)
        c0, t0 = cpu_s(), time.perf_counter()
        res, timings = validate.run(args)
        wall, cpu = time.perf_counter() - t0, cpu_s() - c0
        out[name] = res
        errors = "  ".join(f"{k} {100 * np.nanmax(c.max_error()):.4f} %" for k, c in res.comparisons.items())
        print(f"{name:9s} {args.duration:5.2f} s from rest, settle {args.settle:4.2f} s, {args.window:6s}: "
              f"wall {wall:6.1f} s (multibody {timings['multibody']:6.1f} s), CPU {cpu:6.1f} s, "
              f"{len(res.gimbal_angle_deg)} angles x 2 runs, {res.attrs['jobs']} process(es); {load()}")
        print(f"          max complex error vs DSM: {errors}")
    if len(out) == 2:
        b, d = out["baseline"].comparisons, out["default"].comparisons
        change = {k: float(np.max(np.abs(d[k].multibody - b[k].multibody) / group_scale(b[k].dsm))) for k in b}
        print("largest change of a multibody amplitude, default vs baseline (of its group's largest DSM amplitude): "
              + "  ".join(f"{k} {v:.1e}" for k, v in change.items()))

if __name__ == "__main__":
    main()

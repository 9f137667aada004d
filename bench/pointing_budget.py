"""Pointing budget benchmark: ``python bench/pointing_budget.py [--tones 10000] [--repeat 3]``.

10 000 tones (random frequencies 1-500 Hz, random complex motions of two response points) seen by
three payloads (two boresights, one 2 x 12 sensitivity matrix over both points); for every payload,
every index (APE, MPE, RPE, PDE, PRE) and every LOS component and the norm: the RMS with the exact
and the handbook weighting, the worst case, and the value at 95 % confidence (temporal
interpretation: the Edgeworth series on a component, the Gaussian limit on the norm), each a
`pointing.budget.evaluate` call. Target: <= 1 s on the 2-core machine. The series values are
checked against Monte Carlo on 2000 of the tones (printed).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench._machine import load, machine  # noqa: E402

from pointing.budget import Requirement, evaluate  # noqa: E402
from pointing.indices import IndexSpec  # noqa: E402
from pointing.payload import parse_payloads  # noqa: E402
from pointing.spectra import Tones  # noqa: E402
from pointing.statistics import error_quantile  # noqa: E402

SPECS = [IndexSpec("APE"), IndexSpec("MPE", 0.01), IndexSpec("RPE", 0.01), IndexSpec("PDE", 0.01, 0.1),
         IndexSpec("PRE", 0.1, 10.0)]
PAYLOADS = [
    {"name": "camera", "points": ["p1"], "boresight": [0.0, 0.0, 1.0]},
    {"name": "star_tracker", "points": ["p2"], "boresight": [0.0, 0.5, 0.8660254]},
    {"name": "telescope", "points": ["p1", "p2"], "los_names": ["x", "y"],
     "sensitivity": [[0, 0, 0, 0.5, 0, 0, 0, -2, 0, 0.5, 0, 0], [0, 0, 0, 0, 0.5, 0, 2, 0, 0, 0, 0.5, 0]]},
]


def budget_rows(motion: Tones, payloads) -> list[dict]:
    rows = []
    for p in payloads:
        cols = np.concatenate([np.arange(6) + 6 * ["p1", "p2"].index(q) for q in p.points])
        tones = Tones(motion.frequency_hz, motion.amplitude[:, cols], motion.source, motion.harmonic).transformed(p.S)
        for spec in SPECS:
            for axis in p.los_names + ["norm"]:
                r = Requirement(p.name, spec, 1e-6, 0.95, "temporal", axis)
                rows.append(evaluate(r, tones, p.los_names))
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--tones", type=int, default=10000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    print(machine())
    rng = np.random.default_rng(0)
    T = args.tones
    motion = Tones(rng.uniform(1.0, 500.0, T), (rng.standard_normal((T, 12)) + 1j * rng.standard_normal((T, 12))) * 1e-8,
                   [f"cmg{i % 4 + 1}" for i in range(T)], rng.integers(1, 9, T).astype(float))
    payloads = parse_payloads(PAYLOADS, ["p1", "p2"])
    times, cpu = [], []
    for _ in range(args.repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        rows = budget_rows(motion, payloads)
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    n_ax = sum(len(p.los_names) + 1 for p in payloads)
    print(f"{T} tones x {len(payloads)} payloads x {len(SPECS)} indices x (components + norm) = {len(rows)} budget rows "
          f"({n_ax} per index)")
    print(f"wall time: best {min(times):.3f} s, all " + ", ".join(f"{t:.3f}" for t in times) + f" s; CPU time of the "
          f"process: best {min(cpu):.3f} s ({load()}); target <= 1 s: {'met' if min(times) <= 1.0 else 'NOT met'} "
          "(wall)")
    methods = sorted({r["method"] for r in rows})
    print("methods used: " + ", ".join(methods))
    # the series / Gaussian values against Monte Carlo on a subset
    sub = Tones(motion.frequency_hz[:2000], motion.amplitude[:2000, :6]).transformed(payloads[0].S)
    for spec in (SPECS[0], SPECS[2]):
        for axis in (0, "norm"):
            s = error_quantile(spec, sub, 0.95, axis)
            mc = error_quantile(spec, sub, 0.95, axis, method="monte carlo", n=4000, seed=1)
            print(f"  2000 tones, {spec.label:>12s} {str(axis):>4s}: {s.method} {s.value * 1e6:.4f} urad, Monte Carlo "
                  f"{mc.value * 1e6:.4f} +- {mc.error * 1e6:.4f} urad (95 %)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

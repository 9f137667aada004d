"""Benchmark of design studies on Dask against a plain serial loop over the same cases.

    python bench/study.py            # 1 000 CMG-only cases; 20 plates x 50 CMG variants
    python bench/study.py --quick    # 200 cases; 4 plates x 25 CMG variants

Rows: the study on a local Dask cluster with 1 and 2 worker processes, the study runner without Dask
(``--workers 0``: the same journal and study file, cases run in this process), and the serial loop (``pipelines.study.case.analyse`` called in this process, each
plate built once, as a careful script would), in one run on the same cases.
Plates are the coarse test plate (0.1 m elements) so that the plate-varying
study measures orchestration and reuse, not one large FE build.
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench._machine import machine  # noqa: E402
from pipelines.study.case import analyse  # noqa: E402
from pipelines.study.plate_cache import ensure_plate  # noqa: E402
from pipelines.study.runner import case_inputs, run_study  # noqa: E402
from pipelines.study.spec import parse_spec  # noqa: E402

PLATE = {"mesh.element_size": 0.1, "mesh.edge_size": 0.025, "frequency.step_hz": 5.0}


def spec_text(n_cmg: int, n_plates: int) -> str:
    lines = ['[study]', 'name = "bench"', 'method = "grid"', 'outputs = ["table5", "fundamental_loads", "mount_accel"]',
             "max_cases = 100000", "[plate]"]
    lines += [f'"{k}" = {v}' for k, v in PLATE.items()]
    stiff = [5e7 * (1 + 3 * i / max(n_cmg - 1, 1)) for i in range(n_cmg)]
    lines += ["[[vary]]", 'key = "cmg.gimbal_bearings.radial_stiffness"', f"values = {stiff}"]
    if n_plates > 1:
        ratios = [0.005 + 0.02 * i / (n_plates - 1) for i in range(n_plates)]
        lines += ["[[vary]]", 'key = "plate.damping.ratio"', f"values = {ratios}"]
    return "\n".join(lines) + "\n"


def serial(spec, cache: Path) -> float:
    """The same cases in a plain loop, plate by plate as a careful script would: each plate built once, then
    its cases analysed (in case order the plates alternate, and with more plates than
    `pipelines.study.case.cached_plate` keeps, every case would read its plate file again)."""
    t0 = time.perf_counter()
    by_plate: dict[tuple, list[dict]] = {}
    for c in case_inputs(spec):
        by_plate.setdefault(tuple(c["plate"]), []).append(c)
    for cases in by_plate.values():
        path = ensure_plate(cases[0]["plate"], None, str(cache))["path"]
        for c in cases:
            analyse(c, path)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--only", choices=("CMG-only", "plate-varying"), help="run one of the two studies")
    args = ap.parse_args()
    import tomllib

    print(f"machine: {machine()}; load average {os.getloadavg()[0]:.2f} at start")
    studies = [("CMG-only", 200 if args.quick else 1000, 1), ("plate-varying", 25 if args.quick else 50, 4 if args.quick else 20)]
    if args.only:
        studies = [s for s in studies if s[0] == args.only]
    rows = []
    for label, n_cmg, n_plates in studies:
        text = spec_text(n_cmg, n_plates)
        spec = parse_spec(tomllib.loads(text), text)
        n = n_cmg * n_plates
        for runner in ("serial loop", "runner, --workers 0 (no Dask)", "dask, 1 worker", "dask, 2 workers"):
            tmp = Path(tempfile.mkdtemp(prefix="bench_study_"))
            try:
                if runner == "serial loop":
                    wall = serial(spec, tmp / "cache")
                else:
                    w = 0 if "--workers 0" in runner else int(runner.split(",")[1].split()[0])
                    t0 = time.perf_counter()
                    run = run_study(spec, tmp / "out", cache=tmp / "cache", workers=w, progress=False)
                    wall = time.perf_counter() - t0
                    assert run.n_done == n, (run.n_done, run.n_failed)
            finally:
                shutil.rmtree(tmp, ignore_errors=True)
            rows.append((label, n, n_plates, runner, wall))
            print(f"  {label:14s} {runner:30s} {wall:8.1f} s", flush=True)
    print(f"\nload average {os.getloadavg()[0]:.2f} at the end (2-core machine: ~2 means both cores busy)\n")
    print("| study | cases | plate builds | runner | wall [s] | cases/s | vs serial |")
    print("|---|---|---|---|---|---|---|")
    for label, n, n_plates, runner, wall in rows:
        base = next(r[4] for r in rows if r[0] == label and r[3] == "serial loop")
        print(f"| {label} | {n} | {n_plates} | {runner} | {wall:.1f} | {n / wall:.1f} | {base / wall:.2f}x |")


if __name__ == "__main__":
    main()

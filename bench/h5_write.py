"""Write time and size of results.h5 / plate.h5 datasets per HDF5 storage choice.

Reads the large arrays of an existing results file (default out/results.h5,
made by ``python -m pipelines.couple``) and plate file (out/plate.h5), writes
them again with each candidate filter and chunk shape, and prints one table
against the uncompressed contiguous baseline of the same run. The project's
choice (``common.h5layout``: chunks of about 1 MiB, gzip level 1 + shuffle) is
marked. Also checks that every candidate reads back bit-identical.

    python bench/h5_write.py [--results out/results.h5] [--plate out/plate.h5] [--repeat 2]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench._machine import machine  # noqa: E402
from common.h5layout import COMPRESSION, chunks_for  # noqa: E402

CANDIDATES = {
    "contiguous, no filter (baseline)": None,
    "lzf": {"compression": "lzf"},
    "lzf + shuffle": {"compression": "lzf", "shuffle": True},
    "gzip 1": {"compression": "gzip", "compression_opts": 1},
    "gzip 1 + shuffle (chosen)": dict(COMPRESSION),
    "gzip 4 + shuffle": {"compression": "gzip", "compression_opts": 4, "shuffle": True},
}


def load(results: Path, plate: Path) -> dict[str, np.ndarray]:
    arrays = {}
    with h5py.File(results) as f:
        for name in ("flexible/load_transfer", "flexible/accel_transfer", "rigid/load_transfer"):
            arrays[name] = f[name][()]
    if plate.is_file():
        with h5py.File(plate) as f:
            for name in ("modes/shapes", "frf/H"):
                if name in f:
                    arrays["plate:" + name] = f[name][()]
    return arrays


def write(path: str, arrays: dict[str, np.ndarray], opts: dict | None, chunk_rule) -> float:
    t0 = time.perf_counter()
    with h5py.File(path, "w") as f:
        for name, a in arrays.items():
            if opts is None:
                f.create_dataset(name, data=a)
            else:
                f.create_dataset(name, data=a, chunks=chunk_rule(a), **opts)
    return time.perf_counter() - t0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results", type=Path, default=Path("out/results.h5"))
    ap.add_argument("--plate", type=Path, default=Path("out/plate.h5"))
    ap.add_argument("--repeat", type=int, default=2, help="writes per candidate (best time is reported)")
    args = ap.parse_args()
    if not args.results.is_file():
        print(f"error: {args.results} does not exist; make it with: python -m pipelines.couple", file=sys.stderr)
        return 2
    arrays = load(args.results, args.plate)
    raw = sum(a.nbytes for a in arrays.values())
    print(f"machine: {machine()}; load average {os.getloadavg()[0]:.1f}")
    print(f"arrays: {', '.join(f'{k} {a.shape} {a.dtype}' for k, a in arrays.items())}; {raw / 1e6:.1f} MB raw\n")

    rules = {
        "~1 MiB (chosen)": lambda a: chunks_for(a.shape, a.dtype.itemsize),
        "one leading index": lambda a: (1,) + a.shape[1:],
    }
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "bench.h5")
        base_t = None
        for label, opts in CANDIDATES.items():
            for rule_name, rule in (rules.items() if opts is not None else [("contiguous", None)]):
                t = min(write(path, arrays, opts, rule) for _ in range(args.repeat))
                size = os.path.getsize(path)
                with h5py.File(path) as f:
                    assert all(np.array_equal(f[n][()], a) for n, a in arrays.items()), label
                if base_t is None:
                    base_t, base_size = t, size
                rows.append((label, rule_name, t, size))
    print(f"{'filter':34s} {'chunks':20s} {'write [s]':>10s} {'x baseline':>11s} {'size [MB]':>10s} {'% of raw':>9s}")
    for label, rule_name, t, size in rows:
        print(f"{label:34s} {rule_name:20s} {t:10.2f} {t / base_t:11.1f} {size / 1e6:10.1f} {100 * size / base_size:9.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

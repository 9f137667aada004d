"""Timing of the CMG substructure functions on the project's standard grids.

    python bench/cmg_bench.py

Grid: 0.0625-300 Hz at 0.0625 Hz (4800 frequencies; 0 Hz is excluded, see
docs/cmg.md), 12 gimbal angles, 201 Campbell speeds.
"""

from __future__ import annotations

import time

import numpy as np

import cmg


def timed(label: str, fn, repeat: int = 3) -> None:
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    shape = getattr(out, "shape", None)
    print(f"{label:<52} {best * 1e3:9.1f} ms  {shape if shape is not None else ''}")


def main() -> None:
    p = cmg.CMGParams.default()
    w = 2 * np.pi * np.arange(1, 4801) * 0.0625
    theta = np.deg2rad(np.arange(0, 360, 30))
    timed("flywheel_gimbal_receptance [4800,12,12]", lambda: cmg.flywheel_gimbal_receptance(p, w))
    timed("bracket_receptance [4800,12,12]", lambda: cmg.bracket_receptance(p, w))
    timed("gimbal_connection_impedance [4800,6,6]", lambda: cmg.gimbal_connection_impedance(p, w))
    timed("blocked_load_transfer [12,4800,6,6]", lambda: cmg.blocked_load_transfer(p, theta, w))
    timed("blocked_loads [12,6]", lambda: cmg.blocked_loads(p, theta))
    timed("campbell rigid, 201 speeds", lambda: cmg.campbell(p, np.linspace(0, 1e4, 201)).frequency_hz)
    timed("campbell free, 201 speeds", lambda: cmg.campbell(p, np.linspace(0, 1e4, 201), base="free").frequency_hz)


if __name__ == "__main__":
    main()

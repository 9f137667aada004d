"""Benchmark of the coupling engine against two common script recipes.

Problem (the size of the paper's analysis): 12 frame angles x 4801 frequencies,
three lumped substructures (12 + 12 + 6 = 30 DOFs), a flexible 6-DOF joint whose
side-a frame rotates with the angle, and a rigid 6-DOF joint (12 interface DOFs).

Tasks: (1) the full 30 x 30 coupled receptance for every angle and frequency;
(2) the response at all 30 DOFs (and the interface forces) to one force vector.

Methods: the engine (`coupling.Assembly`, timed from the substructures to the
result, assembly and interface inversion included); (a) the pyFBS-style recipe
``Y - Y B^T pinv(B Y B^T + Gamma) B Y`` on stacked frequency arrays with the
full block-diagonal Y and Boolean B, one angle at a time; (b) a Python loop
over angles and frequencies with np.linalg.solve. For (a) and (b) the full Y
and Gamma are built once beforehand and not timed.

Run: python bench/coupling.py [--repeat N] [--angles 12] [--frequencies 4801]
"""

from __future__ import annotations

import argparse
import os
import sys
import time

# This file is named like the package: make `import coupling` find the package
# (repository root), not this script's own directory.
_here = os.path.dirname(os.path.abspath(__file__))
from _machine import machine  # noqa: E402  (before this folder leaves sys.path)

sys.path = [p for p in sys.path if os.path.abspath(p or os.curdir) != _here]
sys.path.insert(0, os.path.dirname(_here))

import numpy as np  # noqa: E402
import scipy.linalg as sla  # noqa: E402

from coupling import Assembly, Connection, Substructure, point_labels, rotation_y  # noqa: E402


def lumped(rng, npoints, grounded):
    """Random lumped masses joined by springs (the benchmark's substructures)."""
    n = 6 * npoints
    M = np.zeros((n, n))
    K = np.zeros((n, n))
    for p in range(npoints):
        M[6 * p:6 * p + 6, 6 * p:6 * p + 6] = np.diag(np.r_[[rng.uniform(1, 5)] * 3, rng.uniform(0.01, 0.05, 3)])
    for p in range(npoints - 1 + grounded):
        k = np.diag(np.r_[rng.uniform(1e5, 1e6, 3), rng.uniform(1e3, 1e4, 3)])
        i = slice(6 * p, 6 * p + 6)
        K[i, i] += k
        if p < npoints - 1:
            j = slice(6 * p + 6, 6 * p + 12)
            K[j, j] += k
            K[i, j] -= k
            K[j, i] -= k
    C = 2e-4 * K + 0.5 * M
    return M, K, C


def problem(n_angles, n_freq, seed=0):
    """Substructures on the grid 0.0625..(n_freq * 0.0625) Hz, angles, joint K and C."""
    rng = np.random.default_rng(seed)
    f = 0.0625 * np.arange(1, n_freq + 1)
    theta = np.linspace(0, 2 * np.pi, n_angles, endpoint=False)
    specs = {"rotor": (["g", "w"], False), "bracket": (["c1", "c2"], False), "base": (["mount"], True)}
    subs = []
    for name, (points, grounded) in specs.items():
        M, K, C = lumped(rng, len(points), grounded)
        G = None
        if name == "rotor":
            G = np.zeros_like(M)
            G[9, 10], G[10, 9] = 8.0, -8.0  # spin-axis gyroscopic coupling of point w
        labels = [lab for p in points for lab in point_labels(p)]
        subs.append(Substructure.from_matrices(name, f, labels, M, K, C, G))
    Kj = np.diag([2e8, 1e8, 2e8, 2e6, 5e3, 2e6])
    Cj = 1.6e-5 * Kj
    return f, theta, subs, Kj, Cj


def engine_assembly(subs, theta, Kj, Cj):
    return Assembly(subs, [
        Connection(("rotor", "g"), ("bracket", "c1"), frame_a=rotation_y(theta), stiffness=Kj, damping=Cj),
        Connection(("bracket", "c2"), ("base", "mount")),
    ])


ALL = [("rotor", None), ("bracket", None), ("base", None)]


def run_engine_full(subs, theta, Kj, Cj, force):
    return engine_assembly(subs, theta, Kj, Cj).receptance(ALL, ALL)


def run_engine_force(subs, theta, Kj, Cj, force):
    return engine_assembly(subs, theta, Kj, Cj).response(force, ("rotor", "w"), ALL).displacement


def global_arrays(subs, Kj, Cj, f):
    """Full block-diagonal Y (F, 30, 30) and Gamma (F, 12, 12), built once (not timed)."""
    Y = np.zeros((f.size, 30, 30), dtype=complex)
    Y[:, :12, :12] = subs[0].receptance
    Y[:, 12:24, 12:24] = subs[1].receptance
    Y[:, 24:, 24:] = subs[2].receptance
    Gamma = np.zeros((f.size, 12, 12), dtype=complex)
    Gamma[:, :6, :6] = np.linalg.inv(Kj + 1j * 2 * np.pi * f[:, None, None] * Cj)
    return Y, Gamma


def boolean(theta_i):
    """Signed Boolean matrix B (12, 30) with the rotor-side rotation for one angle."""
    R = rotation_y(theta_i)
    B = np.zeros((12, 30))
    B[:6, 0:6] = sla.block_diag(R, R)
    B[:6, 12:18] = -np.eye(6)
    B[6:, 18:24] = np.eye(6)
    B[6:, 24:30] = -np.eye(6)
    return B


def run_pinv(Y, Gamma, theta, force, vector):
    """pyFBS-style: full coupled matrix with np.linalg.pinv, stacked over frequency, per angle."""
    out = []
    for th in theta:
        B = boolean(th)
        Yc = Y - Y @ B.T @ np.linalg.pinv(B @ Y @ B.T + Gamma) @ B @ Y
        out.append(Yc[..., 6:12] @ force if vector else Yc)
    return np.array(out)


def run_loop(Y, Gamma, theta, force, vector):
    """Python loop over angles and frequencies, np.linalg.solve per frequency."""
    out = []
    for th in theta:
        B = boolean(th)
        res = []
        for k in range(Y.shape[0]):
            Yk = Y[k]
            A = B @ Yk @ B.T + Gamma[k]
            if vector:
                u = Yk[:, 6:12] @ force
                res.append(u - Yk @ B.T @ np.linalg.solve(A, B @ u))
            else:
                res.append(Yk - Yk @ B.T @ np.linalg.solve(A, B @ Yk))
        out.append(res)
    return np.array(out)


def best_time(fn, repeat):
    """Best wall time and best process CPU time (user + sys, all threads) of ``repeat`` runs."""
    wall, cpu, result = np.inf, np.inf, None
    for _ in range(repeat):
        result = None
        t0, c0 = time.perf_counter(), time.process_time()
        result = fn()
        wall = min(wall, time.perf_counter() - t0)
        cpu = min(cpu, time.process_time() - c0)
    return (wall, cpu), result


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--angles", type=int, default=12)
    ap.add_argument("--frequencies", type=int, default=4801)
    ap.add_argument("--repeat", type=int, default=3, help="best of N runs per method")
    args = ap.parse_args()
    f, theta, subs, Kj, Cj = problem(args.angles, args.frequencies)
    force = np.array([1.0, -1j, 0.0, 0.3j, 0.3, 0.0])
    print(f"machine: {machine()}")
    print(f"problem: {theta.size} angles x {f.size} frequencies, 30 DOFs, 12 interface DOFs\n")
    Y, Gamma = global_arrays(subs, Kj, Cj, f)
    rows = []
    for task, vector in (("full coupled receptance", False), ("response to one force vector", True)):
        eng = run_engine_force if vector else run_engine_full
        t_e, r_e = best_time(lambda: eng(subs, theta, Kj, Cj, force), args.repeat)
        t_p, r_p = best_time(lambda: run_pinv(Y, Gamma, theta, force, vector), args.repeat)
        t_l, r_l = best_time(lambda: run_loop(Y, Gamma, theta, force, vector), args.repeat)
        dev = max(np.abs(r - r_e).max() / np.abs(r_e).max() for r in (r_p, r_l))
        rows.append((task, t_e, t_p, t_l, dev))
        del r_e, r_p, r_l
    print(f"best of {args.repeat} runs; wall-clock seconds, process CPU seconds in brackets\n")
    head = (f"{'task':<29} {'engine':>15} {'(a) pinv':>15} {'(b) loop':>15} "
            f"{'a/engine':>9} {'b/engine':>9} {'max rel dev':>12}")
    print(head)
    print("-" * len(head))
    for task, t_e, t_p, t_l, dev in rows:
        cells = " ".join(f"{w:6.2f} ({c:6.2f})" for w, c in (t_e, t_p, t_l))
        print(f"{task:<29} {cells} {t_p[0] / t_e[0]:9.1f} {t_l[0] / t_e[0]:9.1f} {dev:12.1e}")
    print("\nmax rel dev: largest |difference| between the engine and (a) or (b), "
          "relative to the largest |entry| of the engine's result")

if __name__ == "__main__":
    main()

"""Couple benchmark: ``python bench/couple.py [--plate out/plate.h5]``.

Times the whole default coupled analysis (12 gimbal angles x 4800 frequencies,
flexible and rigid: load and acceleration transfers, fundamentals, no
plotting or file output) in one run, on the same data: the project's closed
form (``analysis.closed_form``, what ``couple`` uses: stacked LAPACK solves
through ``numpy.linalg.solve``) on its threads and on one thread, the previous
closed form (as it was at commit `PREVIOUS`, read from the git history: the
hand-written entry-major elimination of ``coupling/batched.py``), the generic
path (``method="engine"``: `analysis.engine` on the ``coupling`` engine), and
the common script recipe: stack all substructure
receptances block-diagonally, form the full coupled receptance
``Y - Y B^T pinv(B Y B^T + Gamma) B Y`` with ``np.linalg.pinv`` (vectorized over
frequency, as in pyFBS examples) for every gimbal angle, then read the
interface forces and the mount response off it. All run in this process on
the same data; their results are compared. The closed form as it was at commit
`BASELINE` (before the removal of its copies and small products, read from the
git history) runs alternately with this tree's, 5 runs each by default: best
and median.

``--previous-end-to-end`` runs ``python -m pipelines.couple`` (every file, then
``--no-plots``) of this tree and of commit `PREVIOUS` or ``--against COMMIT``
(extracted with ``git archive``) alternately on the same plate file and prints the best wall time of
each and of its steps: the end-to-end effect of the solver choice (and of the
figure workers now starting after the inputs are checked).

``--end-to-end`` then times every step of ``python -m pipelines.couple`` on its
own (import, compute steps, results.h5 with each filter, its SHA-256 for the
manifest, CSV, each figure) and the whole command in a fresh process with and
without ``--no-plots``, in wall and CPU seconds (CPU of all processes: on a
busy machine the comparable figure).

``--timeline`` only runs the command three times with ``CMGPLATE_TIMELINE`` set
(`common.timeline`) and prints the fastest run's events, process by process.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
import types
from pathlib import Path
from unittest import mock

import numpy as np

from _machine import load, machine  # noqa: E402  (before the bench folder leaves sys.path)

sys.path = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).resolve().parent]
ROOT = Path(__file__).resolve().parents[1]

import cmg  # noqa: E402
from pipelines.cmg_plate import drop_zero, harmonic_response, transfers  # noqa: E402


PREVIOUS = "63d2bd6"
"""The commit whose closed form (``pipelines/cmg_receptance.py`` + ``coupling/batched.py``, the hand-written
entry-major elimination) is the baseline: the last one before `analysis.closed_form`."""
BASELINE = "68dead7"
"""The commit whose `analysis.closed_form` (LAPACK, before the removal of its copies and small products) is
timed beside this tree's in the same run."""


def baseline_closed_form(commit: str = BASELINE) -> types.ModuleType | None:
    """``analysis.closed_form`` as it was at ``commit``, read from the git history (None without it); it raises
    this tree's `FastPathDeclined`, so that `analysis.solve` falls back to the engine as with this tree's."""
    from analysis import closed_form

    try:
        code = subprocess.run(["git", "-C", str(ROOT), "show", f"{commit}:analysis/closed_form.py"], check=True,
                              capture_output=True, text=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return None
    module = types.ModuleType("analysis._baseline_closed_form")
    module.__package__ = "analysis"
    sys.modules[module.__name__] = module  # dataclasses look their module up
    exec(compile(code, f"{commit}:analysis/closed_form.py", "exec"), module.__dict__)
    module.FastPathDeclined = closed_form.FastPathDeclined
    return module


def previous_closed_form() -> types.ModuleType | None:
    """``pipelines.cmg_receptance`` as it was at `PREVIOUS`, read from the git history (None without it)."""
    try:
        src = {path: subprocess.run(["git", "-C", str(ROOT), "show", f"{PREVIOUS}:{path}"], check=True,
                                    capture_output=True, text=True).stdout
               for path in ("coupling/batched.py", "pipelines/cmg_receptance.py")}
    except (OSError, subprocess.CalledProcessError):
        return None
    batched = types.ModuleType("previous_batched")
    exec(compile(src["coupling/batched.py"], f"{PREVIOUS}:coupling/batched.py", "exec"), batched.__dict__)
    sys.modules["previous_batched"] = batched
    code = src["pipelines/cmg_receptance.py"].replace("from coupling import batched as bt",
                                                      "import previous_batched as bt")
    module = types.ModuleType("previous_cmg_receptance")
    exec(compile(code, f"{PREVIOUS}:pipelines/cmg_receptance.py", "exec"), module.__dict__)
    return module


def project_analysis(params, theta, freq, H, W, H_spin, method="closed_form", threads=None, module=None):
    """Transfers and fundamentals through `pipelines.cmg_plate` (`analysis.closed_form`, or the engine;
    ``module``: another closed form in its place, e.g. `baseline_closed_form`)."""
    from analysis import closed_form, solve

    module = module or closed_form
    with mock.patch.object(solve, "closed_form", module), \
            mock.patch.object(module, "THREADS", threads or closed_form.THREADS):
        tr = transfers(params, theta, freq, H, method=method)
        fund = harmonic_response(params, theta, np.array([W]), H_spin, method=method)
    return tr, fund


def previous_analysis(previous, params, theta, freq, H, W, H_spin, threads=None):
    """The same with the previous closed form (its ``couple(params, theta, f, spin, H, forces)``)."""
    fl, fa, rl = previous.couple(params, theta, freq, params.spin_rad_s, H, threads=threads)
    force = cmg.imbalance_load(params, 1.0)[None, :] * W**2
    f = np.array([W / (2 * np.pi)])
    l1, a1, r1 = (a[..., 0] for a in previous.couple(params, theta, f, np.array([W]), H_spin, forces=force,
                                                   threads=threads))
    trad = -(W**2) * np.einsum("sij,tsj->tsi", H_spin, r1)
    return (types.SimpleNamespace(flexible_load=fl, flexible_accel=fa, rigid_load=rl),
            types.SimpleNamespace(flexible_load=l1, flexible_accel=a1, rigid_load=r1, traditional_accel=trad))


def pinv_recipe(params, theta, freq, H, W, H_spin):
    """Full coupled matrix with pinv per angle (frequencies stacked), flexible and rigid."""
    out = {}
    for kind, f, Hp, spin in (("grid", freq, H, params.spin_rad_s), ("fund", np.array([W / (2 * np.pi)]), H_spin, W)):
        w = 2 * np.pi * f
        YI = cmg.flywheel_gimbal_receptance(params, w, spin)  # [F,12,12] frame g
        YB = cmg.bracket_receptance(params, w)  # [F,12,12] frame 0
        Gam = cmg.gimbal_connection_receptance(params, w)  # [F,6,6] frame g
        n = 30
        Y = np.zeros((len(f), n, n), dtype=complex)
        Y[:, :12, :12], Y[:, 12:24, 12:24], Y[:, 24:, 24:] = YI, YB, Hp
        loads, accs, rigid = [], [], []
        for t in theta:
            R = cmg.gimbal_rotation(t)  # x_0 = T x_g
            # flexible: 12 interface rows: gimbal(g) - R^T bracket_c1(0) ; bracket_c2 - plate mount
            B = np.zeros((12, n))
            B[:6, 6:12] = np.eye(6)
            B[:6, 12:18] = -R.T
            B[6:, 18:24] = np.eye(6)
            B[6:, 24:30] = -np.eye(6)
            G = np.zeros((len(f), 12, 12), dtype=complex)
            G[:, :6, :6] = Gam
            YBt = Y @ B.T
            Yc = Y - YBt @ np.linalg.pinv(B @ YBt + G) @ (B @ Y)
            lam = np.linalg.pinv(B @ YBt + G) @ (B @ Y[:, :, :6])  # interface forces per unit flywheel load
            loads.append(lam[:, 6:])
            accs.append(-(w**2)[:, None, None] * Yc[:, 24:30, :6])
            # rigid base: drop the plate, bracket_c2 to ground
            Br = B[:, :24].copy()
            Br[6:, 18:24] = np.eye(6)
            Yr = Y[:, :24, :24]
            YBr = Yr @ Br.T
            lam_r = np.linalg.pinv(Br @ YBr + G) @ (Br @ Yr[:, :, :6])
            rigid.append(lam_r[:, 6:])
        out[kind] = (np.array(loads), np.array(accs), np.array(rigid))
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--plate", type=Path, default=Path("out/plate.h5"))
    p.add_argument("--repeat", type=int, default=5,
                   help="runs of each method (best and median; the recipe runs once; the closed forms alternate)")
    p.add_argument("--end-to-end", action="store_true", help="also time every step of python -m pipelines.couple")
    p.add_argument("--only-end-to-end", action="store_true", help="skip the compute comparison")
    p.add_argument("--previous-end-to-end", action="store_true",
                   help="only python -m pipelines.couple of this tree against commit --against")
    p.add_argument("--against", default=PREVIOUS, metavar="COMMIT",
                   help=f"the commit of --previous-end-to-end (default {PREVIOUS}, the hand-written solver; "
                        f"{BASELINE}: the closed form before its last rework)")
    p.add_argument("--timeline", action="store_true", help="only the event timeline of the couple command")
    args = p.parse_args()
    if args.plate.is_file():
        from fem.plate_file import read_plate

        plate = read_plate(args.plate)
        f_all, H_all, rec = plate.frequency_hz, plate.H, plate.receptance
    else:
        print(f"{args.plate} not found: building the default plate in memory (python -m pipelines.build_plate makes it)")
        from fem.build import build
        from fem.config import PlateConfig
        from fem.frf import modal_frf

        b = build(PlateConfig.load())
        f_all, H_all = b.frequency_hz, b.H
        rec = lambda fr: modal_frf(2 * np.pi * np.asarray(fr), b.modes.omega, b.mount_shapes, b.damping,  # noqa: E731
                                   b.residual, b.residual2)
    params = cmg.CMGParams.default()
    theta = np.deg2rad(np.arange(0, 360, 30))
    freq = drop_zero(f_all)
    H = H_all[f_all > 0][:, :6, :6]
    W = params.spin_rad_s
    H_spin = rec([W / (2 * np.pi)])[:, :6, :6]
    if args.timeline:
        return timeline(args.plate)
    if args.only_end_to_end:
        return end_to_end(args.plate)
    if args.previous_end_to_end:
        return previous_end_to_end(args.plate, args.repeat, args.against)
    print(f"machine: {machine()} at the start; {len(theta)} angles x {len(freq)} frequencies, 30 DOFs, 12 interface DOFs")

    timings: dict[str, list[tuple[float, float]]] = {}
    results = {}

    def timed(name, fn, repeat):
        """``repeat`` runs of ``fn`` recorded under ``name`` (wall, CPU of all threads); returns the last result."""
        for _ in range(repeat):
            t0, c0 = time.perf_counter(), time.process_time()
            results[name] = fn()
            timings.setdefault(name, []).append((time.perf_counter() - t0, time.process_time() - c0))
        return results[name]

    from analysis import closed_form

    previous = previous_closed_form()
    baseline = baseline_closed_form()
    fast = {f"closed form (analysis.closed_form, LAPACK, used by couple), {closed_form.THREADS} threads":
            lambda: project_analysis(params, theta, freq, H, W, H_spin),
            "closed form, one thread": lambda: project_analysis(params, theta, freq, H, W, H_spin, threads=1)}
    if baseline is not None:
        fast[f"closed form as at commit {BASELINE}, {closed_form.THREADS} threads"] = \
            lambda: project_analysis(params, theta, freq, H, W, H_spin, module=baseline)
        fast[f"closed form as at commit {BASELINE}, one thread"] = \
            lambda: project_analysis(params, theta, freq, H, W, H_spin, threads=1, module=baseline)
    if previous is not None:
        fast[f"previous closed form (commit {PREVIOUS}, hand-written solver), {closed_form.THREADS} threads"] = \
            lambda: previous_analysis(previous, params, theta, freq, H, W, H_spin)
        fast["previous closed form, one thread"] = \
            lambda: previous_analysis(previous, params, theta, freq, H, W, H_spin, threads=1)
    for _ in range(args.repeat):  # alternately: a change of load hits every closed form alike
        for name, fn in fast.items():
            timed(name, fn, 1)
    names = list(fast)
    tr, fund = results[names[0]]
    tr_e, fund_e = timed("analysis.engine on the coupling engine",
                         lambda: project_analysis(params, theta, freq, H, W, H_spin, "engine"), args.repeat)
    ref = timed("full coupled matrix, np.linalg.pinv per angle",
                lambda: pinv_recipe(params, theta, freq, H, W, H_spin), 1)
    lf, af, lr = ref["grid"]
    repeat = args.repeat

    def rel(a, b):
        return float(np.max(np.abs(a - b).max(axis=(-1, -2)) / np.abs(b).max(axis=(-1, -2))))

    def whole(a, b):
        return float(np.abs(a - b).max() / np.abs(b).max())

    t_proj, c_proj = np.min(timings[names[0]], axis=0)
    print(f"\n{'method':<68s} {'wall best':>9s} {'median':>7s} {'x':>6s} {'CPU best':>9s} {'median':>7s} {'x':>6s}")
    for name, runs in timings.items():
        (t, c), (tm, cm) = np.min(runs, axis=0), np.median(runs, axis=0)
        print(f"{name:<68s} {t:9.3f} {tm:7.3f} {t / t_proj:6.1f} {c:9.3f} {cm:7.3f} {c / c_proj:6.1f}")
    print(f"(seconds; best and median of {repeat} runs, the closed forms alternately, the recipe once; x = best / "
          f"this closed form's best; CPU = process time of all threads; {load()} at the end)")
    if baseline is None:
        print(f"(closed form at commit {BASELINE} not shown: it is not in this checkout's git history)")
    else:
        tr_b, fund_b = results[names[2]]
        print(f"\nclosed form vs the closed form at commit {BASELINE} (max |difference| / max |{BASELINE}| over the "
              "whole array):")
        for k in ("flexible_load", "flexible_accel", "rigid_load"):
            print(f"  transfers {k}: {whole(getattr(tr, k), getattr(tr_b, k)):.1e}")
        for k in ("flexible_load", "flexible_accel", "rigid_load", "traditional_accel"):
            print(f"  fundamental {k}: {whole(getattr(fund, k), getattr(fund_b, k)):.1e}")
    if previous is None:
        print(f"(previous closed form not shown: commit {PREVIOUS} is not in this checkout's git history)")
    else:
        tr_p, fund_p = results[next(n for n in names if n.startswith("previous closed form (commit"))]
        print("\nclosed form vs the previous closed form (max |difference| / max |previous| over the whole array):")
        for k in ("flexible_load", "flexible_accel", "rigid_load"):
            print(f"  transfers {k}: {whole(getattr(tr, k), getattr(tr_p, k)):.1e}")
        for k in ("flexible_load", "flexible_accel", "rigid_load", "traditional_accel"):
            print(f"  fundamental {k}: {whole(getattr(fund, k), getattr(fund_p, k)):.1e}")
    print("\nclosed form vs the engine (max |difference| / max |engine| over the whole array):")
    for k in ("flexible_load", "flexible_accel", "rigid_load"):
        print(f"  transfers {k}: {whole(getattr(tr, k), getattr(tr_e, k)):.1e}")
    for k in ("flexible_load", "flexible_accel", "rigid_load", "traditional_accel"):
        print(f"  fundamental {k}: {whole(getattr(fund, k), getattr(fund_e, k)):.1e}")
    print("\nagreement with the pinv recipe (max over angles/frequencies of the per-sample error relative to the "
          "largest entry), closed form / engine:")
    for name, a, key in (("flexible load transfer", lf, "flexible_load"), ("accel transfer", af, "flexible_accel"),
                         ("rigid load transfer", lr, "rigid_load")):
        print(f"  {name} {rel(getattr(tr, key), a):.1e} / {rel(getattr(tr_e, key), a):.1e}")
    fl = ref["fund"][0][:, 0] @ cmg.imbalance_load(params)
    print(f"  fundamental flexible loads {np.abs(fund.flexible_load[:, 0] - fl).max() / np.abs(fl).max():.1e} / "
          f"{np.abs(fund_e.flexible_load[:, 0] - fl).max() / np.abs(fl).max():.1e}")
    if args.end_to_end:
        end_to_end(args.plate)


def _cpu() -> float:
    """CPU seconds of this process and its finished children."""
    me, ch = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + ch.ru_utime + ch.ru_stime


def _timed(fn):
    t0, c0 = time.perf_counter(), _cpu()
    out = fn()
    return time.perf_counter() - t0, _cpu() - c0, out


def _fresh(code: list[str], repeat: int = 2) -> tuple[float, float]:
    """Best wall and CPU of a fresh Python process running ``code`` (argv after the interpreter)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    runs = [_timed(lambda: subprocess.run([sys.executable, *code], check=True, cwd=ROOT, env=env,
                                          stdout=subprocess.DEVNULL))[:2] for _ in range(repeat)]
    return min(r[0] for r in runs), min(r[1] for r in runs)


def compare_datasets(args, res) -> None:
    """Every results.h5 dataset of the closed form against the engine (forced by declining the closed form
    as an ill-conditioned case would)."""
    from unittest import mock

    from analysis import closed_form
    from pipelines import couple

    with mock.patch.object(closed_form, "couple", side_effect=closed_form.FastPathDeclined("bench")):
        old, _, _ = couple.run(args)
    print("results.h5 datasets, closed form vs the engine (max |closed form - engine| / max |engine|):")
    for name, a in res.datasets.items():
        b = old.datasets[name]
        if b.dtype.kind in "USO":  # names (CMG, mount, points): equal or not
            print(f"  {name:<40s} {'equal' if np.array_equal(a, b) else 'DIFFERENT'}")
            continue
        top = np.nanmax(np.abs(b))
        print(f"  {name:<40s} {np.nanmax(np.abs(a - b)) / top if top > 0 else np.nanmax(np.abs(a - b)):.1e}")


def end_to_end(plate: Path) -> None:
    """Every step of the couple command on its own, then the command itself."""
    from common.files import file_sha256
    from pipelines import couple
    from pipelines.couple_report import write_csv
    from pipelines.results_file import COMPRESSIONS, write_results

    print(f"\ncouple end to end, step by step ({load()}):")
    rows = [("import pipelines.couple (fresh process)", *_fresh(["-c", "import pipelines.couple"])),
            ("import matplotlib.pyplot after numpy (the figure workers, once)",
             *(a - b for a, b in zip(_fresh(["-c", "import numpy, matplotlib.pyplot"]), _fresh(["-c", "import numpy"]))))]
    args = couple.parse_args(["--plate", str(plate), "--quiet"])
    wall, cpu, (res, steps, tables) = _timed(lambda: couple.run(args))
    compare_datasets(args, res)
    rows.append((f"analysis (couple.run; wall by step: {', '.join(f'{k} {v:.2f}' for k, v in steps.items())})",
                 wall, cpu))
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        for c in COMPRESSIONS:
            w, cp, path = _timed(lambda: write_results(out / f"results_{c}.h5", res, c))
            rows.append((f"results.h5, --compress {c} ({path.stat().st_size / 1e6:.1f} MB)", w, cp))
        rows.append(("SHA-256 of results.h5 for the manifest (in a thread, beside the figures)",
                     *_timed(lambda: file_sha256(out / "results_none.h5"))[:2]))
        rows.append(("table5.csv + traditional_error.csv",
                     *_timed(lambda: (write_csv(out / "t5.csv", tables["table5"]),
                                      write_csv(out / "te.csv", tables["traditional"])))[:2]))
        import matplotlib.pyplot  # noqa: F401  (import counted above)

        for func, fargs in couple.figure_jobs(res, out, 0):
            rows.append((f"figure {fargs[0].name} (one process)", *_timed(lambda: func(*fargs))[:2]))
    print(f"{'step':<100s} {'wall [s]':>9s} {'CPU [s]':>8s}")
    for name, w, c in rows:
        print(f"{name:<100s} {w:9.2f} {c:8.2f}")
    print("\npython -m pipelines.couple, fresh process, every file (best of 2; CPU of all processes):")
    for extra in ([], ["--no-plots"]):
        with tempfile.TemporaryDirectory() as tmp:
            w, c = _fresh(["-m", "pipelines.couple", "--plate", str(plate.resolve()), "--out", tmp, "--quiet", *extra])
        print(f"  {' '.join(['couple', *extra]):<22s} wall {w:6.2f} s, CPU {c:6.2f} s")
    timeline(plate)
    print(f"machine: {machine()} at the end")


def _wall_steps(stdout: str) -> dict[str, float]:
    """The ``wall time [s]: step t, ...`` line of the couple command's summary as a dict."""
    line = next(ln for ln in stdout.splitlines() if ln.startswith("wall time [s]:"))
    return {k: float(v) for k, v in (item.rsplit(" ", 1) for item in line.split(":", 1)[1].split(", "))}


def previous_end_to_end(plate: Path, repeat: int = 5, commit: str = PREVIOUS) -> None:
    """``python -m pipelines.couple`` (every file, then ``--no-plots``) of this tree and of ``commit``,
    alternately, in fresh processes on the same plate file: best and median wall time of the command, and the
    steps of its best run."""
    with tempfile.TemporaryDirectory() as tmp:
        old = Path(tmp) / "previous"
        old.mkdir()
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", commit], check=True, capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", str(old)], input=archive, check=True)
        trees = {"this tree": ROOT, f"commit {commit}" + (" (hand-written solver)" if commit == PREVIOUS else ""): old}
        for extra in ([], ["--no-plots"]):
            best: dict[str, tuple[float, dict]] = {}
            walls: dict[str, list[float]] = {}
            for _ in range(repeat):
                for name, root in trees.items():
                    env = {**os.environ, "PYTHONPATH": str(root)}
                    t0 = time.perf_counter()
                    r = subprocess.run([sys.executable, "-m", "pipelines.couple", "--plate", str(plate.resolve()),
                                        "--out", str(Path(tmp) / "out"), "--quiet", "--allow-stale", *extra],
                                       check=True, cwd=root, env=env, capture_output=True, text=True)
                    wall = time.perf_counter() - t0
                    walls.setdefault(name, []).append(wall)
                    if name not in best or wall < best[name][0]:
                        best[name] = (wall, _wall_steps(r.stdout))
            print(f"python -m pipelines.couple {' '.join(extra) or '(every file)'}, best of {repeat} alternating "
                  f"fresh runs ({load()}):")
            for name, (wall, steps) in best.items():
                print(f"  {name:<32s} wall best {wall:5.2f} s, median {np.median(walls[name]):5.2f} s; steps of the "
                      "best: " + ", ".join(f"{k} {v:.2f}" for k, v in steps.items()))


def timeline(plate: Path, repeat: int = 3) -> None:
    """The events of ``python -m pipelines.couple`` (every file) in its fastest of ``repeat`` runs, process by
    process (`common.timeline`): what runs beside what, and what the wall time waits for."""
    from common.timeline import ENV, read

    best = None
    for _ in range(repeat):
        with tempfile.TemporaryDirectory() as tmp:
            log = Path(tmp) / "timeline.txt"
            env = {**os.environ, "PYTHONPATH": str(ROOT), ENV: str(log)}
            t0 = time.time()
            subprocess.run([sys.executable, "-m", "pipelines.couple", "--plate", str(plate.resolve()), "--out",
                            str(Path(tmp) / "out"), "--quiet"], check=True, cwd=ROOT, env=env,
                           stdout=subprocess.DEVNULL)
            wall = time.time() - t0
            if best is None or wall < best[0]:
                best = (wall, t0, read(log))
    wall, t0, events = best
    names: dict[int, str] = {}
    for _, pid, event in events:
        names.setdefault(pid, "main" if event.startswith("couple:") else f"figure worker {len(names)}")
    print(f"\ntimeline of the fastest of {repeat} runs of python -m pipelines.couple ({wall:.2f} s wall, "
          f"{load()}); t from the launch:")
    print(f"{'t [s]':>7s}  {'process':<16s} event")
    for t, pid, event in events:
        print(f"{t - t0:7.2f}  {names[pid]:<16s} {event}")
    print(f"{wall:7.2f}  {'main':<16s} exited")


if __name__ == "__main__":
    main()

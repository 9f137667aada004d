"""Figure-writing benchmark of the couple step: ``python bench/figures.py [--plate out/plate.h5] [--all]``.

Runs the default couple analysis once (12 angles x 4800 frequencies, 1000
sweep speeds), then, in this one process after matplotlib is imported,
writes its five figures with

- before: the figure code as it was before static ticks, the PNG encoder of
  `common.plotting.png_bytes` and figure reuse (copied below as
  ``before_*``: matplotlib's Tick objects, ``set_xticks``, ``savefig``
  through PIL on RGBA, a new figure every time; the log panels are
  `common.plotting.log_magnitude_panel`, whose only change, no y locator
  instead of ``set_yticks([])`` on empty panels, costs nothing);
- now: `pipelines.couple_report` as it is (each pass starts without spare
  figures, like a fresh figure worker: the first figure of a layout builds
  its Axes, the next ones of that layout reuse them),

each figure before and then now (the same machine load for both), in
``--repeat`` passes, and prints per figure the least CPU seconds (process
time) over the passes, the total, and the PNG sizes. The figures are timed
with the garbage collector off, as in the figure workers (``--collector``:
on, as in a plain process).

``--all`` adds the older comparison: the recipe before the project style
(constrained layout, every point of every curve, log axes with minor ticks
and mathtext labels) against the style, serial; the figures in
`FigureWriter` workers while results.h5 and the CSV files are written; and
``python -m pipelines.couple`` end to end (fresh process, every file) with
and without ``--no-plots``. Prints the machine and its load.
"""

from __future__ import annotations

import argparse
import gc
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from _machine import load, machine  # noqa: E402  (before the bench folder leaves sys.path)

sys.path = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).resolve().parent]
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from common import plotting as ps  # noqa: E402
from pipelines import couple_report as report  # noqa: E402


# ---------------------------------------------------------------- baseline: the previous figure code

def _old_plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcdefaults()
    return plt


def _old_save(fig, path):
    plt = _old_plt()
    fig.savefig(path, dpi=110, format="png")
    plt.close(fig)


def old_versus_angle(path, theta_deg, curves, labels, units, title):
    plt = _old_plt()
    fig, axes = plt.subplots(2, 3, figsize=(12, 6.5), constrained_layout=True)
    for j, ax in enumerate(axes.ravel()):
        for (name, arr), st in zip(curves.items(), ["o-", "s--"]):
            ax.plot(theta_deg, np.abs(arr[:, j]), st, label=name, ms=4)
        ax.set_title(f"{labels[j]} [{units[j]}]", fontsize=10)
        ax.set_xlabel("gimbal angle [deg]")
        ax.set_xticks(np.arange(0, 361, 60))
        ax.grid(alpha=0.3)
        ax.set_ylim(bottom=0)
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(title)
    _old_save(fig, path)


def _old_log_panel(ax, x, curves, span):
    top = max(float(np.abs(c).max()) for c in curves.values())
    for name, c in curves.items():
        y = np.abs(c).astype(float)
        y[y <= top * span * 1e-3] = np.nan
        ax.semilogy(x, y, label=name, lw=1)
    if top > 0:
        ax.set_ylim(top * span, top * 3)
    ax.grid(alpha=0.3, which="both")


def old_transfers(path, freq, curves, labels, units, title, input_name):
    plt = _old_plt()
    fig, axes = plt.subplots(2, 3, figsize=(13, 6.5), constrained_layout=True, sharex=True)
    for j, ax in enumerate(axes.ravel()):
        _old_log_panel(ax, freq, {n: c[:, j] for n, c in curves.items()}, span=1e-6)
        ax.set_title(f"{labels[j]} per unit {input_name} [{units[j]}/N]", fontsize=9)
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(title)
    _old_save(fig, path)


def old_sweep(path, rpm, loads, accels, title, marker_rpm):
    plt = _old_plt()
    fig, axes = plt.subplots(4, 3, figsize=(13, 11), constrained_layout=True, sharex=True)
    for block, curves in ((0, loads), (1, accels)):
        for j in range(6):
            ax = axes[2 * block + j // 3, j % 3]
            _old_log_panel(ax, rpm, {n: c[:, j] for n, c in curves.items()}, span=1e-7)
            ax.axvline(marker_rpm, color="k", lw=0.6, ls=":")
            ax.set_title(f"component {j}", fontsize=10)
        axes[2 * block, 0].legend(fontsize=8)
    fig.suptitle(title)
    _old_save(fig, path)


OLD = {"plot_versus_angle": old_versus_angle, "plot_transfers": old_transfers, "plot_speed_sweep": old_sweep}


# ---------------------------------------------------------------- before: the project style before static ticks

def before_panels(nrows, ncols, panel_size, *, title):
    plt = ps.pyplot()
    pw, ph = panel_size
    left, right, bottom, top, wspace, hspace = 0.75, 0.2, 0.55, 0.45, 0.65, 0.55
    width = left + right + ncols * pw + (ncols - 1) * wspace
    height = bottom + top + nrows * ph + (nrows - 1) * hspace + 0.3
    fig, axes = plt.subplots(nrows, ncols, figsize=(width, height), sharex=True, squeeze=False)
    from matplotlib.ticker import MaxNLocator

    for ax in axes.flat:
        ax.xaxis.set_major_locator(MaxNLocator(ps.X_TICKS))
        ax.yaxis.set_major_locator(MaxNLocator(ps.X_TICKS))
        ax.xaxis.set_label_coords(0.5, -ps.LABEL_GAP[0] / ph)
        ax.yaxis.set_label_coords(-ps.LABEL_GAP[1] / pw, 0.5)
    fig.subplots_adjust(left=left / width, right=1 - right / width, bottom=bottom / height,
                        top=1 - (top + 0.3) / height, wspace=wspace / pw, hspace=hspace / ph)
    fig.suptitle(title, y=1 - 0.12 / height, va="top", fontsize=10)
    return fig, axes


def before_save(fig, path):
    fig.savefig(path, dpi=ps.DPI, format="png", pil_kwargs={"compress_level": 1})
    ps.pyplot().close(fig)
    return path


def before_versus_angle(path, theta_deg, curves, labels, units, title):
    fig, axes = before_panels(2, 3, (3.6, 2.4), title=title)
    for j, ax in enumerate(axes.ravel()):
        for k, ((name, arr), st) in enumerate(zip(curves.items(), ["o-", "s--", "^:", "d-."])):
            ax.plot(theta_deg, np.abs(arr[:, j]), st, color=ps.COLORS[k], label=name, ms=3.5)
        ax.set_title(f"{labels[j]} [{units[j]}]")
        ax.set_xticks(np.arange(0, 361, 60))
        ax.set_xlim(-10, 370)
        ax.set_ylim(bottom=0)
        if j >= 3:
            ax.set_xlabel("gimbal angle [deg]")
    report._figure_legend(fig)
    return before_save(fig, path)


def before_transfers(path, freq, curves, labels, units, title, input_name):
    fig, axes = before_panels(2, 3, (3.6, 2.4), title=title)
    peaks = {(n, j): float(np.abs(c[:, j]).max()) for n, c in curves.items() for j in range(6)}
    zero = dict(zip(peaks, ps.zero_by_symmetry(list(peaks.values()))))
    for j, ax in enumerate(axes.ravel()):
        ps.log_magnitude_panel(ax, freq, {n: c[:, j] for n, c in curves.items()},
                               {n: bool(zero[(n, j)]) for n in curves}, span=6)
        u = f"({units[j]})" if "/" in units[j] else units[j]
        ax.set_title(f"{labels[j]} per unit {input_name} [{u}/N]")
        if j >= 3:
            ax.set_xlabel("frequency [Hz]")
    report._figure_legend(fig)
    return before_save(fig, path)


def before_sweep(path, rpm, loads, accels, title, marker_rpm):
    from common.quantities import ACCEL_LABELS, ACCEL_UNITS, LOAD_LABELS, LOAD_UNITS

    fig, axes = before_panels(4, 3, (3.6, 2.0), title=title)
    for block, curves, labels, units in ((0, loads, LOAD_LABELS, LOAD_UNITS), (1, accels, ACCEL_LABELS, ACCEL_UNITS)):
        peaks = {(n, j): float(np.abs(c[:, j]).max()) for n, c in curves.items() for j in range(6)}
        zero = dict(zip(peaks, ps.zero_by_symmetry(list(peaks.values()))))
        for j in range(6):
            ax = axes[2 * block + j // 3, j % 3]
            ps.log_magnitude_panel(ax, rpm, {n: c[:, j] for n, c in curves.items()},
                                   {n: bool(zero[(n, j)]) for n in curves}, span=7)
            ax.axvline(marker_rpm, color="k", lw=0.6, ls=":")
            ax.set_title(f"{labels[j]} [{units[j]}]")
    for ax in axes[-1]:
        ax.set_xlabel("wheel speed [rpm] (1x order: f = rpm/60)")
    report._figure_legend(fig)
    return before_save(fig, path)


BEFORE = {"plot_versus_angle": before_versus_angle, "plot_transfers": before_transfers,
          "plot_speed_sweep": before_sweep}


def before_and_now(jobs, out: Path, repeat: int, collector: bool) -> None:
    """Per figure: least CPU seconds over ``repeat`` passes of the before and the now code, PNG sizes.

    Without ``collector`` each figure is timed with the cyclic garbage
    collector off (as in the figure workers) and garbage is collected between
    figures, untimed: a full collection (about 0.1 s) otherwise falls on
    whichever figure happens to cross its threshold, the same one every pass.
    """
    cpu: dict[tuple[str, str], list[float]] = {}
    size: dict[tuple[str, str], int] = {}
    for _ in range(repeat):
        ps.close_spare_figures()  # every pass as in a fresh figure worker
        for func, fargs in jobs:  # each figure before and now in turn: both under the same machine load
            for way, draw in (("before", BEFORE[func.__name__]), ("now", func)):
                path = out / way / fargs[0].name
                path.parent.mkdir(exist_ok=True)
                if not collector:
                    gc.collect()
                    gc.disable()
                c0 = time.process_time()
                draw(path, *fargs[1:])
                cpu.setdefault((way, path.name), []).append(time.process_time() - c0)
                gc.enable()
                size[(way, path.name)] = path.stat().st_size
    ps.close_spare_figures()
    print(f"\nfive couple figures, CPU seconds in this process (least of {repeat} passes, garbage collector "
          f"{'on' if collector else 'off as in the figure workers'}; {load()}):")
    print(f"{'figure':<28s} {'before [s]':>10s} {'now [s]':>8s} {'now/before':>10s} {'PNG before':>11s} {'PNG now':>9s}")
    total = {"before": 0.0, "now": 0.0}
    for _, fargs in jobs:
        name = fargs[0].name
        b, n = min(cpu[("before", name)]), min(cpu[("now", name)])
        total["before"] += b
        total["now"] += n
        print(f"{name:<28s} {b:10.3f} {n:8.3f} {n / b:9.0%} {size[('before', name)] / 1e3:8.0f} kB "
              f"{size[('now', name)] / 1e3:6.0f} kB")
    print(f"{'total':<28s} {total['before']:10.3f} {total['now']:8.3f} {total['now'] / total['before']:9.0%}")


def _cpu() -> float:
    """CPU seconds of this process and its finished children (less sensitive to machine load than wall time)."""
    me, ch = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + ch.ru_utime + ch.ru_stime


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--plate", type=Path, default=Path("out/plate.h5"))
    ap.add_argument("--repeat", type=int, default=3, help="passes over the five figures (default 3)")
    ap.add_argument("--collector", action="store_true", help="time the figures with the garbage collector on")
    ap.add_argument("--all", action="store_true", help="also the older recipe, the workers and end to end")
    ap.add_argument("--skip-end-to-end", action="store_true", help="with --all: not the couple command")
    a = ap.parse_args()
    from common.plotting import FigureWriter
    from pipelines import couple
    from pipelines.couple_report import write_csv
    from pipelines.results_file import write_results

    print(f"machine: {machine()}")
    args = couple.parse_args(["--plate", str(a.plate), "--quiet"])
    res, _, tables = couple.run(args)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        jobs = couple.figure_jobs(res, out, 0)
        ps.pyplot()  # matplotlib imported outside the timings (the figure workers import it before their jobs)
        before_and_now(jobs, out, max(1, a.repeat), a.collector)
        if not a.all:
            print(f"load average after: {os.getloadavg()[0]:.2f}")
            return 0

        t0, c0 = time.perf_counter(), _cpu()
        for func, fargs in jobs:
            OLD[func.__name__](*fargs)
        rows.append(("baseline: constrained layout, all points, serial", time.perf_counter() - t0, _cpu() - c0))

        t0, c0 = time.perf_counter(), _cpu()
        for func, fargs in jobs:
            func(*fargs)
        rows.append(("project style, serial (this process)", time.perf_counter() - t0, _cpu() - c0))
        ps.close_spare_figures()

        t0, c0 = time.perf_counter(), _cpu()
        write_results(out / "results.h5", res)
        write_csv(out / "table5.csv", tables["table5"])
        write_csv(out / "traditional_error.csv", tables["traditional"])
        rows.append(("results.h5 + CSV alone", time.perf_counter() - t0, _cpu() - c0))

        t0, c0 = time.perf_counter(), _cpu()
        w = FigureWriter()  # what couple does: workers started early, figures while results.h5 is written
        t_start = time.perf_counter() - t0
        for func, fargs in jobs:
            w.submit(func, *fargs)
        write_results(out / "results.h5", res)
        write_csv(out / "table5.csv", tables["table5"])
        write_csv(out / "traditional_error.csv", tables["traditional"])
        w.wait()
        rows.append((f"project: figures in {w.workers} worker processes + results.h5 + CSV "
                     f"(worker start {t_start:.2f} s)", time.perf_counter() - t0, _cpu() - c0))

    print(f"\nfive couple figures ({len(res.gimbal_angle_deg)} angles, {len(res.frequency_hz)} frequencies, "
          f"{len(res.datasets['speed_sweep/rpm'])} speeds)")
    print(f"{'method':<80s} {'wall [s]':>9s} {'vs baseline':>12s} {'CPU [s]':>8s}")
    for name, t, c in rows:
        print(f"{name:<80s} {t:9.2f} {rows[0][1] / t:11.1f}x {c:8.2f}")

    if not a.skip_end_to_end:
        env = {**os.environ, "PYTHONPATH": str(ROOT)}
        print("\npython -m pipelines.couple end to end (fresh process, every file):")
        for extra in ([], ["--no-plots"]):
            with tempfile.TemporaryDirectory() as tmp:
                cmd = [sys.executable, "-m", "pipelines.couple", "--plate", str(a.plate.resolve()), "--out", tmp,
                       "--quiet", *extra]
                t0, c0 = time.perf_counter(), _cpu()
                subprocess.run(cmd, check=True, cwd=ROOT, env=env, stdout=subprocess.DEVNULL)
                print(f"  {' '.join(['couple', *extra]):<30s} wall {time.perf_counter() - t0:6.2f} s, "
                      f"CPU {_cpu() - c0:6.2f} s (all processes)")
    print(f"load average after: {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

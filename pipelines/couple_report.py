"""Tables, CSV files and figures of the couple step (the UFF files: :mod:`pipelines.uff`).

Table definitions (also in the CSV headers and the README):

- Table 5: ``flexible_mean`` / ``rigid_mean`` = mean over the gimbal angles of
  the reaction-load amplitude |F(theta)| (unit in the ``unit`` column);
  ``flexible_to_rigid`` their ratio.
- Traditional method (rigid-base loads applied to the bare plate FRF) versus
  the coupled (DSM) mount acceleration, per component, in percent:
  ``mean_error = 100 (mean|a_trad| / mean|a_coupled| - 1)`` (signed: negative
  means the traditional method underestimates);
  ``max_error = 100 max|a_trad - a_coupled| / max|a_coupled|`` (complex
  difference, worst angle, relative to the largest coupled amplitude).

Figures are drawn by module-level functions (picklable for
`common.plotting.FigureWriter`) in the style of :mod:`common.plotting`.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

from common import plotting as ps
from common.files import atomic_write
from common.quantities import ACCEL_LABELS, ACCEL_UNITS, LOAD_LABELS, LOAD_UNITS

INPUT_UNITS = LOAD_UNITS

MEAN_ERROR = "mean_error [%]: 100*(mean|a_trad|/mean|a_coupled|-1)"
MAX_ERROR = "max_error [%]: 100*max|a_trad-a_coupled|/max|a_coupled|"


def table5(flexible: np.ndarray, rigid: np.ndarray) -> list[dict]:
    """Mean amplitude over the gimbal angles of each load component, flexible vs rigid. Inputs [T, 6]."""
    mf, mr = np.abs(flexible).mean(axis=0), np.abs(rigid).mean(axis=0)
    return [
        {"component": c, "unit": u, "flexible_mean [unit]": float(a), "rigid_mean [unit]": float(b),
         "flexible_to_rigid [-]": float(a / b) if b > 0 else float("nan")}
        for c, u, a, b in zip(LOAD_LABELS, LOAD_UNITS, mf, mr)
    ]


def traditional_errors(coupled: np.ndarray, traditional: np.ndarray) -> list[dict]:
    """Error of the traditional prediction per acceleration component, in percent (module docstring). Inputs [T, 6]."""
    mc, mt = np.abs(coupled).mean(axis=0), np.abs(traditional).mean(axis=0)
    mx = np.abs(traditional - coupled).max(axis=0) / np.abs(coupled).max(axis=0)
    return [
        {"component": c, "unit": u, "coupled_mean [unit]": float(a), "traditional_mean [unit]": float(b),
         MEAN_ERROR: float(100 * (b / a - 1)), MAX_ERROR: float(100 * e)}
        for c, u, a, b, e in zip(ACCEL_LABELS, ACCEL_UNITS, mc, mt, mx)
    ]


def point_table(res, k: int) -> list[dict]:
    """Per response point of a one-CMG run (``res`` a `pipelines.results_file.CoupleResults`) at the fundamental:
    kind, translational acceleration ``|a| = sqrt(sum |a_k|^2)`` (m/s^2), pointing jitter ``|theta|`` (urad) at the
    plot angle (index ``k``) coupled and by the traditional estimate (rigid-base loads on the bare plate), the
    largest coupled ``|theta|`` over the gimbal angles and its angle."""
    amp = res.one("flexible/point_amplitude_fundamental")  # [T, P, 6]
    jit = res.one("flexible/pointing_jitter_fundamental")  # [T, P]
    trad = res.one("traditional/pointing_jitter_fundamental")  # [T, P]
    acc = np.sqrt(np.sum(amp[..., :3] ** 2, axis=-1))
    worst = np.argmax(jit, axis=0)
    d = res.datasets
    return [{"point": str(name), "kind": str(kind), "|a| [m/s^2]": float(acc[k, p]),
             "|theta| [urad]": float(1e6 * jit[k, p]), "traditional |theta| [urad]": float(1e6 * trad[k, p]),
             "max |theta| [urad]": float(1e6 * jit[worst[p], p]), "at angle [deg]": float(res.gimbal_angle_deg[worst[p]])}
            for p, (name, kind) in enumerate(zip(d["response_point/name"], d["response_point/kind"]))]


def format_table(rows: list[dict], title: str) -> str:
    """A fixed-width console table (column headers cut at the first ':')."""
    keys = list(rows[0])
    heads = [k.split(":")[0] for k in keys]
    width = [max([len(h), 10] + [len(r[k]) for r in rows if isinstance(r[k], str)]) for h, k in zip(heads, keys)]
    out = [title, "  ".join(f"{h:<{w}s}" if i < 2 else f"{h:>{w}s}" for i, (h, w) in enumerate(zip(heads, width)))]
    for r in rows:
        cells = []
        for i, (k, w) in enumerate(zip(keys, width)):
            v = r[k]
            cells.append(f"{v:<{w}s}" if isinstance(v, str) else f"{v:>{w}.4g}")
        out.append("  ".join(cells))
    return "\n".join(out)


def csv_text(rows: list[dict]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    return buf.getvalue()


def write_csv(path: Path, rows: list[dict]) -> Path:
    text = csv_text(rows)
    return atomic_write(path, lambda tmp: Path(tmp).write_text(text))


# ---------------------------------------------------------------- figures

def _figure_legend(fig, ax=None) -> None:
    """The curves' legend above the panels (it never hides data): every label once, from all panels."""
    seen: dict[str, object] = {}
    for a in fig.axes:
        for h, n in zip(*a.get_legend_handles_labels()):
            seen.setdefault(n, h)
    names, handles = list(seen), list(seen.values())
    if handles:
        fig.legend(handles, names, loc="upper right", ncol=len(names), frameon=False, fontsize=8)

def versus_angle_figure(theta_deg: np.ndarray, curves: dict[str, np.ndarray], labels, units, title: str):
    """Six panels of amplitude vs gimbal angle; ``curves`` name -> [T, 6] complex."""
    from matplotlib.ticker import FixedLocator

    fig, axes = ps.panels(2, 3, (3.6, 2.4), sharex=True, title=title, reuse=True)
    # the x axis is shared: its limits and ticks once for all panels (set_xticks would build Tick objects)
    axes[0, 0].xaxis.set_major_locator(FixedLocator(np.arange(0, 361, 60)))
    axes[0, 0].set_xlim(-10, 370)
    styles = ["o-", "s--", "^:", "d-."]
    for j, ax in enumerate(axes.ravel()):
        for k, ((name, arr), st) in enumerate(zip(curves.items(), styles)):
            ax.plot(theta_deg, np.abs(arr[:, j]), st, color=ps.COLORS[k], label=name, ms=3.5)
        ax.set_title(f"{labels[j]} [{units[j]}]")
        ax.set_ylim(bottom=0)
        if j >= 3:
            ax.set_xlabel("gimbal angle [deg]")
    ps.static_ticks(fig, axes.flat)
    _figure_legend(fig, axes[0, 0])
    return fig


def plot_versus_angle(path: Path, theta_deg, curves, labels, units, title: str) -> Path:
    return ps.save(versus_angle_figure(theta_deg, curves, labels, units, title), path)


def transfer_figure(freq: np.ndarray, curves: dict[str, np.ndarray], labels, units, title: str, input_name: str,
                    input_unit: str = "N"):
    """Six panels of |transfer| vs frequency; ``curves`` name -> [F, 6] (one input column).

    A curve below `common.plotting.ZERO_REL` of the figure's largest is drawn
    as "zero by symmetry".
    """
    fig, axes = ps.panels(2, 3, (3.6, 2.4), sharex=True, title=title, reuse=True)
    peaks = {(n, j): float(np.abs(c[:, j]).max()) for n, c in curves.items() for j in range(6)}
    zero = dict(zip(peaks, ps.zero_by_symmetry(list(peaks.values()))))
    for j, ax in enumerate(axes.ravel()):
        ps.log_magnitude_panel(ax, freq, {n: c[:, j] for n, c in curves.items()},
                               {n: bool(zero[(n, j)]) for n in curves}, span=6)
        u = f"({units[j]})" if "/" in units[j] else units[j]
        ax.set_title(f"{labels[j]} per unit {input_name} [{u}/{input_unit}]")
        if j >= 3:
            ax.set_xlabel("frequency [Hz]")
    ps.static_ticks(fig, axes.flat)
    _figure_legend(fig, axes[0, 0])
    return fig


def plot_transfers(path: Path, freq, curves, labels, units, title: str, input_name: str) -> Path:
    return ps.save(transfer_figure(freq, curves, labels, units, title, input_name), path)


def speed_sweep_figure(rpm: np.ndarray, loads: dict[str, np.ndarray], accels: dict[str, np.ndarray], title: str,
                       marker_rpm: float):
    """1x order amplitude vs wheel speed: loads (rows 1-2) and mount accelerations (rows 3-4); curves [S, 6]."""
    fig, axes = ps.panels(4, 3, (3.6, 2.0), sharex=True, title=title, reuse=True)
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
    ps.static_ticks(fig, axes.flat)
    _figure_legend(fig)
    return fig


def plot_speed_sweep(path: Path, rpm, loads, accels, title: str, marker_rpm: float) -> Path:
    return ps.save(speed_sweep_figure(rpm, loads, accels, title, marker_rpm), path)

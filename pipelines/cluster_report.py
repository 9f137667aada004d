"""Tables and figures of a cluster run: the jitter table, jitter vs gimbal angle per CMG,
the envelope histogram and a map of the panel with mounts, gimbal axes and response points."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import h5py
import numpy as np

from analysis.metrics import pointing_jitter
from common.files import atomic_write

URAD = 1e6


def _row(point: str, line_hz: float, case: str, amp: np.ndarray) -> dict:
    return {"point": point, "line_hz": float(line_hz), "case": case,
            "ax_m_s2": amp[0], "ay_m_s2": amp[1], "az_m_s2": amp[2],
            "thx_urad": amp[3] * URAD, "thy_urad": amp[4] * URAD, "thz_urad": amp[5] * URAD}


def jitter_table(d: dict) -> list[dict]:
    """Rows per point and line: each CMG alone (others present), total with the given phases, worst
    relative phases, the traditional estimate, and the envelope: each component's own maximum over the
    gimbal configurations (the components peak in different configurations, so a row of these maxima is
    not one state of the system; the true maximum of |theta| is `theta_envelope_max`)."""
    rows = []
    names, lines = d["cmg/name"], d["cmg/line"]
    for li, f in enumerate(d["lines/frequency_hz"]):
        for p, point in enumerate(d["response_point/name"]):
            for i in np.flatnonzero(lines == li):
                rows.append(_row(point, f, f"{names[i]} alone", d["operating/point_amplitude"][i, p]))
            rows.append(_row(point, f, "total, given phases", d["total/point_amplitude"][li, p]))
            rows.append(_row(point, f, "total, worst phases", d["total/point_amplitude_worst_phase"][li, p]))
            rows.append(_row(point, f, "traditional", d["traditional/point_amplitude"][li, p]))
            rows.append(_row(point, f, "envelope max per component", d["envelope/max"][li, p]))
            rows.append(_row(point, f, "envelope max per component, worst phases",
                             d["envelope/max_worst_phase"][li, p]))
    return rows


def format_table(rows: list[dict], title: str) -> str:
    keys = list(rows[0])
    out = [title, f"{'point':<15s} {'line Hz':>8s} {'case':<41s}" + "".join(f"{k:>11s}" for k in keys[3:])]
    for r in rows:
        out.append(f"{r['point']:<15s} {r['line_hz']:8.3g} {r['case']:<41s}" + "".join(f"{r[k]:11.4g}" for k in keys[3:]))
    return "\n".join(out)


def write_csv(path: Path, rows: list[dict]) -> Path:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]))
    w.writeheader()
    w.writerows(rows)
    return atomic_write(path, lambda tmp: Path(tmp).write_text(buf.getvalue()))


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> Path:
    def write(tmp: str) -> None:
        fig.savefig(tmp, dpi=110, format="png")

    out = atomic_write(path, write)
    _plt().close(fig)
    return out


def theta_envelope_max(d: dict) -> np.ndarray:
    """[P] the true maximum of |theta| (rad) over the gimbal configurations and the lines, given phases:
    |theta| of each configuration first, then the maximum (not the magnitude of the per-component maxima
    ``envelope/max``, which are reached in different configurations)."""
    return pointing_jitter(d["envelope/amplitude"]).max(axis=(0, 1))


def plot_jitter_vs_angle(path: Path, d: dict) -> Path:
    plt = _plt()
    names, points = d["cmg/name"], d["response_point/name"]
    grid = d["angle_sweep/angle_deg"]
    n = len(names)
    fig, axes = plt.subplots(1, n, figsize=(3.6 * n, 3.4), sharey=True, squeeze=False)
    for j, ax in enumerate(axes[0]):
        li = d["cmg/line"][j]
        for p, point in enumerate(points):
            ax.plot(grid, pointing_jitter(d["angle_sweep/point_amplitude"][li, j, :, p]) * URAD, "o-", ms=3,
                    label=point)
        ax.axvline(d["cmg/gimbal_angle_deg"][j] % 360, color="0.6", lw=0.8, ls="--")
        ax.set_title(f"{names[j]} swept ({d['lines/frequency_hz'][li]:g} Hz line)", fontsize=9)
        ax.set_xlabel("gimbal angle [deg]")
        ax.set_xticks(np.arange(0, 361, 90))
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("angular jitter |theta| [urad]")
    axes[0][0].legend(fontsize=8)
    fig.suptitle("Pointing jitter at the response points vs one CMG's gimbal angle (others at their operating angles)",
                 fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def plot_envelope_histogram(path: Path, d: dict) -> Path:
    plt = _plt()
    points = d["response_point/name"]
    L = len(d["lines/frequency_hz"])
    fig, axes = plt.subplots(1, L, figsize=(6 * L, 3.6), squeeze=False)
    n_conf = d["envelope/configurations"].shape[0]
    for li, ax in enumerate(axes[0]):
        mags = pointing_jitter(d["envelope/amplitude"][li]) * URAD  # [C, P]
        bins = np.linspace(0.0, mags.max() * 1.02, 60)
        for p, point in enumerate(points):
            ax.hist(mags[:, p], bins=bins, histtype="step", lw=1.4,
                    label=f"{point} (max |theta| {mags[:, p].max():.3g})")
        ax.set_xlabel("angular jitter |theta| = sqrt(thx^2 + thy^2 + thz^2) of each configuration [urad]")
        ax.set_ylabel("configurations")
        ax.set_title(f"{d['lines/frequency_hz'][li]:g} Hz line: {n_conf:,} gimbal configurations, given phases",
                     fontsize=9)
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    return _save(fig, path)


def plot_panel_map(path: Path, d: dict, plate_path: Path) -> Path:
    plt = _plt()
    with h5py.File(plate_path, "r") as f:
        nodes = f["mesh/nodes"][()]
        m_names = [s.decode() if isinstance(s, bytes) else str(s) for s in f["mounts"].attrs["names"]]
        m_ref = f["mounts/reference_points"][()]
        m_size = f["mounts/size"][()]
        rp_size = f["response_points/size"][()]
    fig, ax = plt.subplots(figsize=(8, 4.6))
    ax.plot(nodes[:, 0], nodes[:, 1], ",", color="0.8")
    ax.add_patch(plt.Rectangle((nodes[:, 0].min(), nodes[:, 1].min()), np.ptp(nodes[:, 0]), np.ptp(nodes[:, 1]),
                               fill=False, lw=1.5))
    carried = dict(zip(d["cmg/mount"], d["cmg/name"]))
    for k, name in enumerate(m_names):
        x, y, s = m_ref[k, 0], m_ref[k, 1], m_size[k]
        ax.add_patch(plt.Rectangle((x - s / 2, y - s / 2), s, s, color="tab:blue", alpha=0.35))
        label = f"{name}: {carried[name]}" if name in carried else f"{name} (free)"
        ax.annotate(label, (x, y - s / 2), textcoords="offset points", xytext=(0, -11), ha="center", fontsize=8)
    for i, mount in enumerate(d["cmg/mount"]):
        k = m_names.index(mount)
        g = d["cmg/gimbal_axis"][i]
        ax.annotate("", xy=(m_ref[k, 0] + 0.08 * g[0], m_ref[k, 1] + 0.08 * g[1]), xytext=(m_ref[k, 0], m_ref[k, 1]),
                    arrowprops=dict(arrowstyle="->", color="tab:blue", lw=1.5))
    for p, name in enumerate(d["response_point/name"]):
        x, y = d["response_point/position"][p, :2]
        s = rp_size[p]
        ax.add_patch(plt.Rectangle((x - s / 2, y - s / 2), s, s, color="tab:red", alpha=0.35))
        ax.annotate(f"{name}\nmax |theta| {theta_envelope_max(d)[p] * URAD:.3g} urad", (x, y + s / 2),
                    textcoords="offset points", xytext=(0, 3), ha="center", fontsize=8, color="tab:red")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("Panel: mounts with their CMGs (arrows: gimbal axis, plate-plane projection) and response points\n"
                 "(max |theta|: the largest |theta| of any gimbal configuration, given phases)", fontsize=9)
    fig.tight_layout()
    return _save(fig, path)


def figure_jobs(out, d: dict, plate_path: Path) -> list[tuple]:
    """(function, args) of the three figures (``args[0]``: its path in ``out``, a folder or an output set),
    for `common.plotting.FigureWriter.submit`."""
    return [(plot_jitter_vs_angle, (out / "cluster_jitter_vs_angle.png", d)),
            (plot_envelope_histogram, (out / "cluster_envelope_histogram.png", d)),
            (plot_panel_map, (out / "cluster_panel_map.png", d, Path(plate_path)))]

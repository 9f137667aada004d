"""The plotting style's rules: zero by symmetry below 1e-9 of a figure's largest, envelopes that keep the
extremes, mode-shape colour scales centred on zero, and the couple figures built from real transfers."""

import os

import numpy as np
import pytest

import cmg
from common import plotting as ps
from common.quantities import LOAD_LABELS
from fem.plate_file import read_plate
from pipelines import couple_report as report
from pipelines.cmg_plate import transfers


def test_zero_by_symmetry_rule():
    peaks = np.array([2.0, 2.0e-9, 2.0001e-9, 0.0, 1e-3])
    assert ps.zero_by_symmetry(peaks).tolist() == [False, True, False, True, False]
    assert ps.zero_by_symmetry([0.0, 0.0]).tolist() == [True, True]
    assert ps.zero_by_symmetry([-5.0, 1e-12]).tolist() == [False, True]


def test_envelope_keeps_every_extreme_and_the_order():
    rng = np.random.default_rng(0)
    x = np.arange(4801.0)
    y = np.abs(rng.standard_normal(4801)) + 1e-3
    y[1234], y[3000] = 50.0, 1e-9  # a resonance peak and an antiresonance notch
    xe, ye = ps.envelope(x, y, 400)
    assert ye.size == 800 and np.all(np.diff(xe) >= 0)
    for lo, hi in zip(np.linspace(0, 4801, 401).astype(int)[:-1], np.linspace(0, 4801, 401).astype(int)[1:]):
        inside = (xe >= lo) & (xe < hi)
        assert ye[inside].max() == y[lo:hi].max() and ye[inside].min() == y[lo:hi].min()
    assert 50.0 in ye and 1e-9 in ye
    xs, ys = ps.envelope(x[:700], y[:700], 400)  # few points: unchanged
    assert np.array_equal(ys, y[:700])


def test_diverging_norm_is_centred():
    n = ps.diverging_norm(np.array([-0.2, 0.5, 0.1]))
    assert (n.vmin, n.vmax) == (-0.5, 0.5) and n(0.0) == 0.5


@pytest.fixture(scope="module")
def theta0_transfers(coarse_plate_file):
    plate = read_plate(coarse_plate_file)
    f = plate.frequency_hz[1:]
    return f, transfers(cmg.CMGParams.default(), np.array([0.0]), f, plate.H[1:, :6, :6])


def test_transfer_figure_marks_symmetry_zeros_instead_of_scaling_noise(theta0_transfers):
    """At theta = 0 a unit Fx_g gives no Fz and no Mz on the plate (symmetry about the x-z plane through the
    mount): the computed values are round-off (< 1e-9 of Fx) and must not be drawn."""
    f, tr = theta0_transfers
    flex, rigid = tr.flexible_load[0][:, :, 0], tr.rigid_load[0][:, :, 0]
    top = np.abs(flex).max()
    assert np.abs(flex[:, 2]).max() < 1e-9 * top and np.abs(flex[:, 5]).max() < 1e-9 * top
    fig = report.transfer_figure(f, {"flexible plate": flex, "rigid base": rigid}, LOAD_LABELS, report.LOAD_UNITS,
                                 "t", "Fx_g")
    axes = fig.axes[:6]
    texts = [" ".join(t.get_text() for t in ax.texts) for ax in axes]
    for j in (2, 5):  # Fz, Mz: nothing drawn, the panel says why
        assert not axes[j].lines and "zero by symmetry" in texts[j]
    assert len(axes[0].lines) == 2 and "zero by symmetry" not in texts[0]  # Fx: both drawn
    assert len(axes[1].lines) == 1 and texts[1].startswith("rigid base: zero by symmetry")  # Fy rigid = 0
    # envelope: at most 2 points per column, and the resonance peak is kept
    y = axes[0].lines[0].get_ydata()
    assert y.size <= 800 and np.nanmax(y) == np.abs(flex[:, 0]).max()
    ps.pyplot().close(fig)


def test_figures_write_in_worker_processes(theta0_transfers, tmp_path):
    f, tr = theta0_transfers
    w = ps.FigureWriter(workers=2)
    curves = {"flexible plate": tr.flexible_load[0][:, :, 0]}
    for k in range(2):
        w.submit(report.plot_transfers, tmp_path / f"t{k}.png", f, curves, LOAD_LABELS, report.LOAD_UNITS, "t", "Fx_g")
    paths = w.wait()
    assert [p.name for p in paths] == ["t0.png", "t1.png"]
    assert all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in paths)
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary files left


def _collector_enabled(path):
    import gc

    return gc.isenabled()


def test_figure_workers_run_without_the_garbage_collector():
    import gc

    w = ps.FigureWriter(workers=2)
    for k in range(3):
        w.submit(_collector_enabled, f"x{k}.png")
    assert w.wait() == [False, False, False] and gc.isenabled()  # this process keeps it


def _failing_figure(path):
    raise ValueError(f"cannot draw {path}")


def _dying_figure(path):
    os._exit(3)


def test_figure_workers_reraise_failures_and_report_dead_workers(tmp_path):
    w = ps.FigureWriter(workers=2)
    w.submit(_failing_figure, tmp_path / "x.png")
    with pytest.raises(ValueError, match="cannot draw"):
        w.wait()
    w = ps.FigureWriter(workers=2)
    w.submit(_dying_figure, tmp_path / "y.png")
    with pytest.raises(RuntimeError, match="figure worker"):
        w.wait()


def test_plate_summary_figure(tmp_path):
    """Mode shapes centred on zero with a colour bar, axes in m, the receptance panel log-log up to the first mode."""
    from fem.build import build
    from fem.config import PlateConfig
    from fem.export import summary_figure

    b = build(PlateConfig.load(overrides=["mesh.element_size=0.125", "mesh.edge_size=0.025", "frequency.step_hz=10.0",
                                          "frequency.stop_hz=100.0", "output.vtu=false", "output.png=false"]))
    fig = summary_figure(b)
    mode_axes = [ax for ax in fig.axes if ax.get_title().startswith("mode ")]
    assert len(mode_axes) == 6
    for k, ax in enumerate(mode_axes):
        assert f"{b.modes.frequency_hz[k]:.1f} Hz" in ax.get_title()
        assert ax.get_xlabel() == "x [m]" and ax.get_ylabel() == "y [m]"
        lo, hi = ax.collections[0].get_clim()
        assert lo == -hi and hi == pytest.approx(np.abs(b.model.expand(b.modes.shapes[:, k:k + 1])[:, 2, 0]).max())
    assert sum(1 for ax in fig.axes if ax.get_ylabel().startswith("w [")) == 6  # six colour bars
    frf = [ax for ax in fig.axes if ax.get_xscale() == "log"]
    assert len(frf) == 1 and frf[0].get_yscale() == "log"
    assert frf[0].get_xlim()[1] >= b.modes.frequency_hz[0]
    assert any("first plate mode" in t.get_text() for t in frf[0].texts)
    ps.pyplot().close(fig)


def _tick_panels(static: bool):
    """Panels covering the tick cases: shared x with hidden inner labels, ScalarFormatter with an offset, a
    log axis of decades, fixed ticks, an axis without ticks."""
    from matplotlib.ticker import FixedLocator, NullLocator

    fig, axes = ps.panels(2, 2, (2.5, 1.8), sharex=True, title="ticks")
    x = np.linspace(3.0, 297.0, 50)
    axes[0, 0].plot(x, 1e-5 * (2 + np.sin(x / 30)))  # labels 1.0 ... 3.0 and the offset text 1e-5
    ps.log_axis(axes[0, 1], "y")
    axes[0, 1].plot(x, 10.0 ** (-3 + x / 60))
    axes[0, 1].set_ylim(2e-4, 3e2)
    axes[1, 0].plot(x, -x)
    axes[1, 0].yaxis.set_major_locator(FixedLocator([-250, -100, -40, 10]))  # 10 is outside: not drawn
    axes[1, 1].yaxis.set_major_locator(NullLocator())
    axes[1, 1].set_xlim(-10, 310)
    if static:
        ps.static_ticks(fig, axes.flat)
    fig.canvas.draw()
    return fig, axes


def _anchor(text):
    return tuple(np.round(text.get_transform().transform(text.get_position()), 3))


def test_static_ticks_draw_what_matplotlib_ticks_would():
    """Same label strings at the same anchor points (display pixels) and grid/tick lines at the same places as
    matplotlib's own ticks; inner panels of shared x without labels; the offset text kept."""
    plt = ps.pyplot()
    fig, axes = _tick_panels(static=False)
    expected, grid = set(), []
    for ax in axes.flat:
        box = ax.get_window_extent()
        for axis, lo, hi in ((ax.xaxis, box.x0, box.x1), (ax.yaxis, box.y0, box.y1)):
            k = 0 if axis is ax.xaxis else 1
            for tick in axis.get_major_ticks():
                at = tick.gridline.get_transform().transform(tick.gridline.get_xydata())[0, k]
                if tick.gridline.get_visible() and lo - 0.01 <= at <= hi + 0.01:
                    grid.append(round(at, 2))
                    if tick.label1.get_visible() and tick.label1.get_text():
                        expected.add((tick.label1.get_text(), _anchor(tick.label1)))
    offset = axes[0, 0].yaxis.get_offset_text().get_text()
    plt.close(fig)
    assert offset == "1e\u22125" and {"1e-3", "1e1", "0", "300", "\u2212250"} <= {s for s, _ in expected}

    fig, axes = _tick_panels(static=True)
    drawn = {(t.get_text(), _anchor(t)) for t in fig.texts if t.get_text() != "ticks"}
    assert drawn == expected
    assert axes[0, 0].yaxis.get_offset_text().get_text() == offset
    lines = []
    for ax in axes.flat:
        assert len(ax.xaxis.get_majorticklocs()) == len(ax.yaxis.get_majorticklocs()) == 0  # none of its own
        segs = [ax.transAxes.transform(s) for s in ax.collections[0].get_segments()]
        lines += [round(s[0, 0], 2) if s[0, 0] == s[1, 0] else round(s[0, 1], 2) for s in segs if
                  np.hypot(*(s[1] - s[0])) > 10]  # grid lines (tick marks are 5 pixels)
    assert sorted(lines) == sorted(grid)
    plt.close(fig)


def test_reused_figures_are_the_figures_drawn_fresh(theta0_transfers, tmp_path):
    """A figure drawn on a blanked figure of the same layout writes the same PNG bytes as one drawn from scratch,
    whatever was drawn before (log transfers after linear angle curves and the other way round)."""
    f, tr = theta0_transfers
    theta = np.arange(0.0, 360.0, 30.0)
    angle_curves = {"flexible plate": np.outer(1 + np.cos(np.radians(theta)), np.arange(1.0, 7.0))}
    transfers = {"flexible plate": tr.flexible_load[0][:, :, 0], "rigid base": tr.rigid_load[0][:, :, 0]}
    jobs = [(report.plot_transfers, (f, transfers, LOAD_LABELS, report.LOAD_UNITS, "t", "Fx_g")),
            (report.plot_versus_angle, (theta, angle_curves, LOAD_LABELS, report.LOAD_UNITS, "a"))]
    fresh = []
    for k, (func, args) in enumerate(jobs):
        ps.close_spare_figures()
        fresh.append(func(tmp_path / f"fresh{k}.png", *args).read_bytes())
    ps.close_spare_figures()
    reused = [func(tmp_path / f"reused{k}.png", *args).read_bytes() for k, (func, args) in enumerate(jobs * 2)]
    ps.close_spare_figures()
    assert reused == fresh * 2
    # a figure that gained other axes (a colour bar) is not handed out again
    fig, axes = ps.panels(1, 2, title="c", reuse=True)
    fig.colorbar(axes[0, 0].imshow(np.eye(3)), ax=axes[0, 0])
    ps.save(fig, tmp_path / "c.png")
    again, _ = ps.panels(1, 2, title="c", reuse=True)
    assert again is not fig and len(again.axes) == 2
    ps.pyplot().close(again)


def test_png_bytes_decode_to_the_image():
    from PIL import Image
    import io

    rng = np.random.default_rng(1)
    rgba = rng.integers(0, 256, (7, 5, 4), dtype=np.uint8)
    rgba[..., 3] = 255
    png = ps.png_bytes(rgba, 110, "test")
    img = Image.open(io.BytesIO(png))
    assert img.mode == "RGB" and np.array_equal(np.asarray(img), rgba[..., :3])
    assert round(img.info["dpi"][0]) == 110 and img.info["Software"] == "test"
    rgba[2, 3, 3] = 7  # not opaque: RGBA
    img = Image.open(io.BytesIO(ps.png_bytes(rgba, 110)))
    assert img.mode == "RGBA" and np.array_equal(np.asarray(img), rgba)
    with pytest.raises(ValueError, match=r"rgba: expected an array \[height, width, 4\]"):
        ps.png_bytes(rgba[..., :3], 110)

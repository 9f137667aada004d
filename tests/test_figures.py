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

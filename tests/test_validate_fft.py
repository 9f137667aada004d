"""Amplitude at the spin frequency: exact on the FFT bin, blind to the start-up transient."""

import numpy as np
import pytest

from pipelines.multibody.fft import WINDOWS, harmonic_amplitude, select_record

FS = 2048.0
W = 2 * np.pi * 100.0


def samples(duration: float) -> np.ndarray:
    return np.arange(int(round(duration * FS)) + 1) / FS


@pytest.mark.parametrize("window", WINDOWS)
def test_exact_bin_equals_numpy_fft(window):
    t = samples(2.0)
    x = np.cos(W * t + 0.3)[:, None] * [1.0, -2.0]
    rec = select_record(t, W, settle_s=0.5)
    assert rec.exact_bin and rec.n_periods % 25 == 0 and rec.stop == t.size
    got = harmonic_amplitude(t, x, W, rec, window)
    assert np.allclose(got, np.exp(0.3j) * np.array([1.0, -2.0]), atol=1e-12)
    seg = x[rec.start : rec.stop, 0]
    n = np.arange(seg.size)
    w = {"hann2": np.sin(np.pi * n / seg.size) ** 4, "hann": np.sin(np.pi * n / seg.size) ** 2,
         "rectangular": np.ones(seg.size)}[window]
    fft_bin = 2 * np.fft.rfft(seg * w)[rec.n_periods] / w.sum()
    assert np.isclose(fft_bin * np.exp(-1j * W * t[rec.start]), got[0], atol=1e-12)  # rfft: t = 0 at the record start


@pytest.mark.parametrize("mode_hz", [84.0, 86.3, 87.0, 112.0])
def test_transient_and_harmonics_are_rejected(mode_hz):
    """A decaying free vibration three times the steady amplitude at a coupled mode near the
    spin frequency (zeta = 5e-4) plus 2x and 3x harmonics barely touch the Hann-squared estimate
    on the default record (1 s after 0.25 s); Hann leaks 10x more, a rectangular window 1e-3."""
    t = samples(1.25)
    x0 = 1.0 + 0.5j
    steady = np.real(x0 * np.exp(1j * W * t))
    wm = 2 * np.pi * mode_hz
    transient = 3.0 * np.exp(-5e-4 * wm * t) * np.cos(wm * t + 1.0)
    harmonics = 0.4 * np.cos(2 * W * t) + 0.2 * np.sin(3 * W * t)
    rec = select_record(t, W, settle_s=0.25)
    assert rec.n_periods == 100
    err = {win: abs(harmonic_amplitude(t, steady + transient + harmonics, W, rec, win) - x0) / abs(x0)
           for win in WINDOWS}
    assert err["hann2"] < 1e-5
    assert err["hann"] > 10 * err["hann2"]
    assert err["rectangular"] > 1e-3


def test_unknown_window():
    t = samples(1.0)
    with pytest.raises(ValueError, match="window must be one of hann2, hann, rectangular"):
        harmonic_amplitude(t, np.sin(W * t), W, select_record(t, W, 0.0), "kaiser")


def test_incommensurate_speed_still_accurate():
    w = 2 * np.pi * 5123.0 / 60.0
    t = samples(2.0)
    rec = select_record(t, w, settle_s=0.25)
    got = harmonic_amplitude(t, np.sin(w * t), w, rec)
    assert abs(got - (-1j)) < 1e-5


def test_bad_records():
    t = samples(0.1)
    with pytest.raises(ValueError, match="record too short"):
        select_record(t, W, settle_s=0.09)
    with pytest.raises(ValueError, match="uniformly"):
        select_record(np.r_[t, t[-1] + 1.0], W, 0.0)
    with pytest.raises(ValueError, match="> 0"):
        select_record(t, 0.0, 0.0)

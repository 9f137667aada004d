"""Amplitude at the spin frequency: exact on the FFT bin, blind to the start-up transient."""

import numpy as np
import pytest

from pipelines.multibody.fft import harmonic_amplitude, select_record

FS = 2048.0
W = 2 * np.pi * 100.0


def samples(duration: float) -> np.ndarray:
    return np.arange(int(round(duration * FS)) + 1) / FS


def test_exact_bin_equals_numpy_fft():
    t = samples(2.0)
    x = np.cos(W * t + 0.3)[:, None] * [1.0, -2.0]
    rec = select_record(t, W, settle_s=0.5)
    assert rec.exact_bin and rec.n_periods % 25 == 0 and rec.stop == t.size
    got = harmonic_amplitude(t, x, W, rec)
    assert np.allclose(got, np.exp(0.3j) * np.array([1.0, -2.0]), atol=1e-12)
    seg = x[rec.start : rec.stop, 0]
    hann = 0.5 - 0.5 * np.cos(2 * np.pi * np.arange(seg.size) / seg.size)
    fft_bin = 2 * np.fft.rfft(seg * hann)[rec.n_periods] / hann.sum()
    assert np.isclose(fft_bin * np.exp(-1j * W * t[rec.start]), got[0], atol=1e-12)  # rfft: t = 0 at the record start


def test_transient_and_harmonics_are_rejected():
    """A decaying free vibration three times the steady amplitude at 87 Hz (a coupled mode
    near the spin frequency, zeta = 5e-4) plus 2x and 3x harmonics barely touch the estimate."""
    t = samples(4.0)
    x0 = 1.0 + 0.5j
    steady = np.real(x0 * np.exp(1j * W * t))
    wm = 2 * np.pi * 87.0
    transient = 3.0 * np.exp(-5e-4 * wm * t) * np.cos(wm * t + 1.0)
    harmonics = 0.4 * np.cos(2 * W * t) + 0.2 * np.sin(3 * W * t)
    rec = select_record(t, W, settle_s=1.0)
    got = harmonic_amplitude(t, steady + transient + harmonics, W, rec)
    assert abs(got - x0) / abs(x0) < 1e-4
    # a rectangular window over the same record would be off by ~1e-3 (1/k side lobes)
    seg = slice(rec.start, rec.stop)
    rect = 2 * np.mean((steady + transient)[seg] * np.exp(-1j * W * t[seg]))
    assert abs(rect - x0) / abs(x0) > 1e-3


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

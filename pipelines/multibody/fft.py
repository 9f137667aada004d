"""Complex amplitude at the spin frequency from a sampled time history.

Record: the samples after the settling time, cut to an integer number of
spin periods; when that many periods hold an integer number of samples
(6000 rpm at 2048 Hz: every 25 periods = 512 samples) the longest such record
is used and the estimate *is* the FFT bin ``n_periods`` of ``numpy.fft.rfft``
of the windowed record.

Window (``WINDOWS``): on an exact bin every periodic window here returns the
steady-state harmonic exactly (coherent gain divided out; the 2W, 3W harmonics
sit >= 100 bins away on a 1 s record). What differs is the leakage of the free
vibration left from the start-up at the coupled modes (84-87 and 112 Hz at the
defaults, damping ratios 5e-4 to 1.6e-3, so it decays over seconds to tens of
seconds), 13 Hz or more from W, i.e. 13 or more bins on a 1 s record:

- ``"hann2"`` (default): Hann squared, ``sin^4(pi n / N)``, side lobes falling as
  1/k^5: a tone half a bin off at 13.5 bins leaks 2.9e-6 of its amplitude;
- ``"hann"``: ``sin^2(pi n / N)``, side lobes 1/k^3: 1.3e-4 there (1e-5 at 39
  bins, the 3 s record the validation used with it);
- ``"rectangular"`` (none): 1/k, 2.4e-2 there.

So the transient need not have decayed: with ``hann2`` a 1 s record after 0.25 s
changes the validation amplitudes by < 1e-5 (of the group's largest) from a 3 s
Hann record after 1 s (docs/validation.md).

Convention ``x(t) = Re{X e^{i W t}}``: ``X = 2 sum(w_n x_n e^{-i W t_n}) / sum(w_n)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["Record", "WINDOWS", "select_record", "harmonic_amplitude", "window"]

WINDOWS = ("hann2", "hann", "rectangular")
"""Periodic windows of :func:`harmonic_amplitude` (see the module docstring)."""


def window(name: str, n: int) -> NDArray[np.float64]:
    """Periodic window ``name`` (one of ``WINDOWS``) of n samples."""
    hann = 0.5 - 0.5 * np.cos(2.0 * np.pi * np.arange(n) / n)
    if name == "hann2":
        return hann * hann
    if name == "hann":
        return hann
    if name == "rectangular":
        return np.ones(n)
    raise ValueError(f"window must be one of {', '.join(WINDOWS)}, got {name!r}")


@dataclass(frozen=True)
class Record:
    """Slice of samples used for the amplitude: ``start:start + n_samples``."""

    start: int
    n_samples: int
    n_periods: int
    exact_bin: bool  # True: n_periods periods hold exactly n_samples samples

    @property
    def stop(self) -> int:
        return self.start + self.n_samples


def select_record(t: ArrayLike, omega_rad_s: float, settle_s: float, min_periods: int = 4) -> Record:
    """Choose the record (see module docstring) from uniform sample times t [s]."""
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise ValueError("sample times must be a 1-D array with at least two samples")
    dt = float(np.mean(np.diff(t)))
    if not np.allclose(np.diff(t), dt, rtol=1e-6, atol=1e-12):
        raise ValueError("samples are not uniformly spaced in time")
    if not omega_rad_s > 0.0:
        raise ValueError(f"spin frequency must be > 0 rad/s, got {omega_rad_s!r}")
    start = int(np.searchsorted(t, settle_s - 0.5 * dt))
    avail = t.size - start
    per_samples = 2.0 * np.pi / omega_rad_s / dt  # samples per spin period
    n_max = int(np.floor(avail / per_samples + 1e-9))
    if n_max < min_periods:
        raise ValueError(
            f"record too short: {avail * dt:.4g} s after the {settle_s:g} s settling time holds {n_max} spin "
            f"periods (< {min_periods}); increase the duration"
        )
    for n in range(n_max, (n_max + 1) // 2 - 1, -1):  # longest record with an integer sample count
        ns = n * per_samples
        if abs(ns - round(ns)) < 1e-6 and round(ns) <= avail:
            return Record(start + avail - int(round(ns)), int(round(ns)), n, True)
    ns = min(int(round(n_max * per_samples)), avail)
    return Record(start + avail - ns, ns, n_max, False)


def harmonic_amplitude(t: ArrayLike, x: ArrayLike, omega_rad_s: float, record: Record,
                       window_name: str = "hann2") -> NDArray[np.complex128]:
    """Complex amplitude X [...] at omega of samples x [N, ...] (windowed DFT over ``record``)."""
    t = np.asarray(t, dtype=float)[record.start : record.stop]
    x = np.asarray(x, dtype=float)[record.start : record.stop]
    w = window(window_name, t.size)
    kernel = w * np.exp(-1j * omega_rad_s * t)
    return 2.0 * np.tensordot(kernel, x, axes=(0, 0)) / w.sum()

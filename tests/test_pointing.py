"""pointing/: weighting functions, tone closed forms, distributions, Parseval, line of sight,
time-domain synthesis against the frequency-domain indices."""

import numpy as np
import pytest

from analysis.metrics import coherent, point_quantities
from analysis.metrics import pointing_jitter as angular_magnitude
from pointing import timedomain
from pointing.indices import IndexSpec, index_mean_square, tone_peak, worst_case
from pointing.los import apply_sensitivity, boresight_axes, boresight_sensitivity, los_amplitude, rotation_sensitivity
from pointing.spectra import Broadband, Tones, cumulative_mean_square, periodogram
from pointing.statistics import (error_quantile, error_samples, phasor_sum_quantile, phasor_sum_samples,
                                 rayleigh_cdf, two_phasor_cdf, two_tone_abs_cdf)
from pointing.weighting import weighting

SPECS = [IndexSpec("APE"), IndexSpec("MPE", 0.004), IndexSpec("RPE", 0.004), IndexSpec("PDE", 0.004, 0.011),
         IndexSpec("PRE", 0.003, 0.017)]


def test_weighting_values_quoted_in_the_issue():
    assert weighting("RPE", 0.5, 1.0, kind="handbook") == pytest.approx(0.600, abs=1e-3)
    assert weighting("RPE", 0.5, 1.0, kind="exact") == pytest.approx(1 - (2 / np.pi) ** 2, abs=1e-15)
    assert weighting("RPE", 0.5, 1.0, kind="exact") == pytest.approx(0.595, abs=1e-3)
    assert weighting("MPE", 1.0, 1.0, kind="handbook") == pytest.approx(0.139, abs=1e-3)
    assert weighting("MPE", 1.0, 1.0, kind="exact") < 1e-30
    # both sets agree where the window is short against the period: RPE ~ (pi f dt)^2 / 3, MPE ~ 1
    f = np.array([1e-4, 1e-3])
    np.testing.assert_allclose(weighting("RPE", f, 1.0, kind="handbook"), (np.pi * f) ** 2 / 3, rtol=1e-4)
    np.testing.assert_allclose(weighting("RPE", f, 1.0, kind="exact"), (np.pi * f) ** 2 / 3, rtol=1e-4)
    np.testing.assert_allclose(weighting("PDE", f, 1.0, 2.0, kind="handbook"),
                               weighting("PDE", f, 1.0, 2.0, kind="exact"), rtol=1e-4)


def _extra_samples(spec, fs):
    """Samples a record needs beyond the averaging span so that every window position is used once."""
    w = 0 if spec.index == "APE" else int(round(spec.dt * fs))
    d = int(round(spec.dts * fs)) if spec.index in ("PDE", "PRE") else 0
    return w + d


def _periodic_record(tones, fs, n_span, spec):
    """A record whose window positions cover exactly ``n_span`` samples (a whole number of periods)."""
    n = n_span + _extra_samples(spec, fs)
    return timedomain.synthesize(tones, np.arange(n) / fs)


@pytest.mark.parametrize("fdt", [0.1, 0.37, 0.5, 1.0, 2.3])
def test_single_tone_windowed_statistics_match_the_closed_forms(fdt):
    """One tone, 2000 samples per period, window positions over whole periods: the windowed mean squares
    computed from the samples equal |A|^2/2 x the exact weighting (1e-4; trapezoidal window means), and
    the peaks equal |A| x tone_peak."""
    f = 37.0
    fs = 2000 * f
    A = 1.7 * np.exp(0.4j)
    tones = Tones([f], [[A]])
    for spec in (IndexSpec("APE"), IndexSpec("MPE", fdt / f), IndexSpec("RPE", fdt / f),
                 IndexSpec("PDE", fdt / f, 0.37 / f)):
        x = _periodic_record(tones, fs, 2 * 2000, spec)
        ms = timedomain.mean_square(spec, x, fs)[0]
        ref = index_mean_square(spec, tones)[0]
        assert ms == pytest.approx(ref, rel=1e-4, abs=1e-9), spec.label
        if spec.index != "RPE":
            peak = np.abs(timedomain.windowed(spec, x, fs)[:, 0]).max()
            assert peak == pytest.approx(abs(A) * tone_peak(spec, np.array([f]))[0], rel=1e-4, abs=1e-6), spec.label
        else:
            w = int(round(spec.dt * fs))
            win = np.lib.stride_tricks.sliding_window_view(x[:, 0], w + 1)
            m = (win.sum(axis=1) - 0.5 * (win[:, 0] + win[:, -1])) / w
            peak = np.abs(win - m[:, None]).max()
            assert peak == pytest.approx(abs(A) * tone_peak(spec, np.array([f]))[0], rel=1e-4), spec.label


def test_tone_mean_squares_over_whole_periods_are_exact():
    """Three tones and two LOS components over 1 s (whole periods of each, so the cross terms vanish): the
    record's windowed mean squares equal the closed forms (trapezoidal window means at 40 kHz, 121 samples per
    period of the 330 Hz tone: 6e-5 measured)."""
    fs = 40000.0
    tones = Tones([50.0, 120.0, 330.0], [[1.0, 0.2j], [0.5 - 0.3j, 0.7], [0.25j, -0.4]])
    for spec in (IndexSpec("APE"), IndexSpec("MPE", 0.0025), IndexSpec("RPE", 0.0025), IndexSpec("PDE", 0.0025, 0.01)):
        x = _periodic_record(tones, fs, 40000, spec)
        np.testing.assert_allclose(timedomain.mean_square(spec, x, fs), index_mean_square(spec, tones), rtol=2e-4,
                                   err_msg=spec.label)


def test_two_phasor_amplitude_monte_carlo_within_its_sampling_error():
    """Two equal phasors with independent phases: R = 2a|cos(d/2)|, P(R <= r) = (2/pi) arcsin(r/2a); two
    unequal: the general closed form. Monte Carlo CDFs agree within 4 binomial standard deviations."""
    n = 20000
    for a in ([1.0, 1.0], [1.0, 0.4]):
        q = phasor_sum_samples(np.array(a), n, seed=3)
        r = np.linspace(0.05, sum(a) - 0.05, 25)
        F = two_phasor_cdf(r, *a)
        if a[0] == a[1]:
            np.testing.assert_allclose(F, 2 / np.pi * np.arcsin(r / 2), atol=1e-14)
        Fn = (q[:, None] <= r).mean(axis=0)
        assert np.all(np.abs(Fn - F) <= 4 * np.sqrt(F * (1 - F) / n) + 1e-12)
        for P in (0.5, 0.95):
            exact = phasor_sum_quantile(np.array(a), P)
            assert exact.method == "exact"
            assert two_phasor_cdf(exact.value, *a) == pytest.approx(P, abs=1e-12)
    # many phasors: the Rayleigh law (its deviation at N = 64 is O(1/N))
    a = np.ones(64)
    q = phasor_sum_samples(a, n, seed=4)
    r = np.linspace(1, 16, 16)
    assert np.abs((q[:, None] <= r).mean(axis=0) - rayleigh_cdf(r, a)).max() < 0.015
    mc = phasor_sum_quantile(a, 0.95, n=n, seed=5)
    assert mc.method == "monte carlo" and mc.error > 0
    assert abs(mc.value - np.sqrt(-64 * np.log(0.05))) < 3 * mc.error + 0.02 * mc.value


def test_instantaneous_value_closed_forms_against_monte_carlo():
    """One tone: |X| quantile b sin(pi P / 2) (arcsine law); two tones: one quadrature of it. Monte Carlo
    agrees within its stated 95 % interval (x 1.5) for APE, MPE, PDE."""
    tones = Tones([40.0, 97.0], [[1.0 + 0.5j], [0.6j]])
    one = Tones([40.0], [[1.0 + 0.5j]])
    for spec in (IndexSpec("APE"), IndexSpec("MPE", 0.004), IndexSpec("PDE", 0.004, 0.011)):
        for t in (one, tones):
            for P in (0.6, 0.95, 0.997):
                ex = error_quantile(spec, t, P, axis=0)
                mc = error_quantile(spec, t, P, axis=0, method="monte carlo", n=40000, seed=7)
                assert ex.method == "exact"
                assert abs(ex.value - mc.value) <= 1.5 * mc.error + 1e-12, (spec.label, P)
    x = np.linspace(0.0, 1.7, 30)
    q = error_samples(IndexSpec("APE"), tones, 0, n=40000, seed=8)
    F = two_tone_abs_cdf(x, abs(1.0 + 0.5j), 0.6)
    assert np.all(np.abs((q[:, None] <= x).mean(axis=0) - F) <= 4 * np.sqrt(F * (1 - F) / 40000) + 1e-9)


def test_many_tones_series_and_gaussian_against_monte_carlo():
    """120 tones: the Edgeworth series (a component) and the Gaussian limit (the norm) agree with Monte Carlo
    within twice its 95 % interval plus 1 %."""
    rng = np.random.default_rng(11)
    T = 120
    tones = Tones(rng.uniform(20, 400, T), rng.standard_normal((T, 2)) + 1j * rng.standard_normal((T, 2)))
    for spec in (IndexSpec("APE"), IndexSpec("RPE", 0.004), IndexSpec("PDE", 0.004, 0.011)):
        for axis in (0, "norm"):
            s = error_quantile(spec, tones, 0.95, axis=axis, method="series")
            assert s.method == ("series" if axis == 0 else "gaussian")
            mc = error_quantile(spec, tones, 0.95, axis=axis, method="monte carlo", n=20000, seed=2)
            assert abs(s.value - mc.value) <= 2.0 * mc.error + 0.01 * mc.value, (spec.label, axis, s, mc)


def test_parseval_periodogram_and_line_spectrum():
    rng = np.random.default_rng(0)
    for n in (4096, 4095):
        x = rng.standard_normal((n, 2)) * [1e-6, 3e-6]
        f, S = periodogram(x, 1000.0)
        np.testing.assert_allclose(S.sum(axis=0) * (f[1] - f[0]), np.mean(x**2, axis=0), rtol=1e-10)
    # tones on the DFT bins: the periodogram's integral is the tones' mean square sum |A|^2 / 2
    fs, n = 1024.0, 8192
    tones = Tones([8.0, 33.125, 100.0], [[1e-6, 2e-6j], [3e-6 + 1e-6j, 0.0], [0.5e-6, -1e-6]])
    f, S = periodogram(timedomain.synthesize(tones, np.arange(n) / fs), fs)
    np.testing.assert_allclose(S.sum(axis=0) * fs / n, tones.mean_square(), rtol=1e-10)
    # broadband: trapezoid of a linear PSD is exact; cumulative curves end at the totals
    bb = Broadband([0.0, 10.0, 50.0], [[1e-12], [2e-12], [0.0]])
    assert bb.mean_square()[0] == pytest.approx(0.5 * 10 * 3e-12 + 0.5 * 40 * 2e-12, rel=1e-14)
    _, cum = cumulative_mean_square(Tones([5.0], [[1e-6]]), bb)
    assert cum[-1, 0] == pytest.approx(bb.mean_square()[0] + 0.5e-12, rel=1e-12)
    bb2 = Broadband([0.0, 10.0, 50.0], [[1e-12, 0.0], [2e-12, 1e-12], [0.0, 1e-12]])
    for spec in SPECS:
        both = index_mean_square(spec, tones, bb2)
        np.testing.assert_allclose(both, index_mean_square(spec, tones) + index_mean_square(spec, broadband=bb2))
    with pytest.raises(ValueError, match="2 LOS components, the broadband PSD 1"):
        index_mean_square(SPECS[0], tones, bb)


def test_los_with_the_rigid_rotation_is_todays_theta_magnitude():
    """S = the rigid rotation: the LOS amplitude per source and of the coherent sum equals the cluster
    report's |theta| (sqrt(|thx|^2 + |thy|^2 + |thz|^2)) bit for bit."""
    rng = np.random.default_rng(5)
    disp = (rng.standard_normal((4, 3, 6)) + 1j * rng.standard_normal((4, 3, 6))) * 1e-6
    omega = 2 * np.pi * 100.0
    q = point_quantities(disp, omega)
    today = angular_magnitude(np.abs(q))  # [N, P]
    los = apply_sensitivity(rotation_sensitivity(), disp)
    np.testing.assert_array_equal(los_amplitude(los), today)
    given, _ = coherent(q, axis=0)
    np.testing.assert_array_equal(los_amplitude(los.sum(axis=0)), angular_magnitude(given))


def test_boresight_axes_and_los():
    for b in ([0, 0, 1], [0, 0.5, 0.8660254], [1, 1, 1], [-1, 0, 0]):
        bb, u, v = boresight_axes(b)
        np.testing.assert_allclose(np.array([u, v, bb]) @ np.array([u, v, bb]).T, np.eye(3), atol=1e-15)
        np.testing.assert_allclose(np.cross(u, v), bb, atol=1e-15)
        S = boresight_sensitivity(b)
        assert np.allclose(S @ np.r_[0, 0, 0, bb], 0.0, atol=1e-15)  # rotation about the boresight: no LOS error
        np.testing.assert_allclose(S @ np.r_[5, 6, 7, u], [1, 0], atol=1e-15)  # translations do not move the LOS
    with pytest.raises(ValueError, match="non-zero 3-vector"):
        boresight_axes([0, 0, 0])


def test_time_domain_synthesis_matches_the_frequency_domain_for_10_seeds():
    """Random phases, 10 seeds: the windowed mean squares computed from a 20 s, 8 kHz record agree with
    the exact-weighting frequency-domain values within 1 %."""
    fs = 8000.0
    t = np.arange(int(20 * fs)) / fs
    rng = np.random.default_rng(1)
    f = np.array([31.7, 77.0, 100.0, 143.3, 200.0, 262.9])
    A = (rng.standard_normal((6, 2)) + 1j * rng.standard_normal((6, 2))) * 1e-6
    tones = Tones(f, A)
    specs = [IndexSpec("APE"), IndexSpec("MPE", 0.004), IndexSpec("RPE", 0.004), IndexSpec("PDE", 0.004, 0.011),
             IndexSpec("RPE", 0.05)]
    worst = 0.0
    for seed in range(10):
        phase = 2 * np.pi * np.random.default_rng(100 + seed).random(f.size)
        x = timedomain.synthesize(tones, t, phase)
        for spec in specs:
            ms_t = timedomain.mean_square(spec, x, fs)
            ms_f = index_mean_square(spec, tones)
            err = np.abs(np.sqrt(ms_t) / np.sqrt(ms_f) - 1).max()
            worst = max(worst, err)
            assert err < 0.01, (seed, spec.label, err)
        # the worst case bounds every sample of the record
        for spec in specs[:2]:
            assert np.abs(timedomain.windowed(spec, x, fs)[:, 0]).max() <= worst_case(spec, tones, 0) * (1 + 1e-12)


def test_check_records_have_whole_windows():
    tones = Tones([100.0, 133.0], [[1.0], [0.5]])
    specs = [IndexSpec("MPE", 0.0075), IndexSpec("PDE", 0.0025, 0.005), IndexSpec("RPE", 0.002)]
    fs, n = timedomain.record_design(tones, specs)
    for t in (0.0075, 0.0025, 0.005, 0.002):
        assert abs(t * fs - round(t * fs)) < 1e-9 * t * fs
    assert fs >= 50 * 133.0 and n / fs >= 200 / 33.0
    with pytest.raises(ValueError, match="whole number of intervals"):
        timedomain.mean_square(IndexSpec("MPE", 0.0075), np.zeros((1000, 1)), 5000.0)


def test_gaussian_norm_cdf_from_round_to_one_dimensional():
    """The norm of a 2-D Gaussian: the angle integral and, for eigenvalue ratios below 1e-3, the Hermite form,
    against 4e5 samples (4 binomial sigma) and the limits (Rayleigh for equal, erf for one-dimensional)."""
    from scipy import special
    from pointing.statistics import _gaussian_norm_cdf
    rng = np.random.default_rng(0)
    n = 400_000
    for ratio in (1.0, 0.1, 2e-3, 5e-4, 1e-8):
        lam = np.array([[ratio, 1.0]])
        q = np.linalg.norm(rng.standard_normal((n, 2)) * np.sqrt(lam[0]), axis=1)
        for R in (0.5, 1.5, 2.5):
            F = _gaussian_norm_cdf(R, lam)
            assert abs(F - (q <= R).mean()) <= 4 * np.sqrt(F * (1 - F) / n), (ratio, R)
    assert _gaussian_norm_cdf(1.3, np.array([[1.0, 1.0]])) == pytest.approx(1 - np.exp(-1.3**2 / 2), abs=1e-12)
    assert _gaussian_norm_cdf(1.3, np.array([[1e-12, 1.0]])) == pytest.approx(special.erf(1.3 / np.sqrt(2)), abs=1e-6)

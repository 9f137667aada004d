"""pointing.budget and pointing.payload: requirements and payload entries, interpretations, verdicts,
contributors; python -m pipelines.pointing end to end and on bad input."""

import csv

import numpy as np
import pytest
from scipy.special import ndtri

from pipelines import pointing as cli
from pipelines.results_file import CoupleResults, write_results
from pointing.budget import RequirementError, contributors, evaluate, line_table, parse_requirements
from pointing.indices import IndexSpec, index_mean_square, tone_peak
from pointing.payload import PayloadError, parse_payloads
from pointing.spectra import Broadband, Tones
from pointing.statistics import error_quantile

URAD = 1e6
BASE = {"payload": "cam", "index": "RPE", "window_s": 0.01, "limit_urad": 2.0, "confidence": 0.95,
        "interpretation": "temporal"}


@pytest.mark.parametrize("change, message", [
    ({"payload": "x"}, "requirement.0.payload: 'x' is not a payload"),
    ({"index": "ABC"}, "requirement.0.index: 'ABC'; expected one of APE"),
    ({"window_s": -1.0}, "requirement.0.RPE: window_s must be a positive time"),
    ({"index": "PDE"}, "requirement.0.PDE: separation_s must be a positive time"),
    ({"limit_urad": 0}, "requirement.0.limit_urad: expected a positive number"),
    ({"confidence": 1.5}, "requirement.0.confidence: expected a probability in (0, 1)"),
    ({"interpretation": "always"}, "requirement.0.interpretation: 'always'; expected one of temporal"),
    ({"axis": "w"}, "requirement.0.axis: 'w'; expected 'norm' or one of u, v"),
    ({"colour": 1}, "requirement.0: unknown key(s) colour"),
    ({"window_s": "1 s"}, "requirement.0.window_s: expected a number"),
    ({"interpretation": "worst_case"}, "requirement.0.confidence: a worst_case requirement takes no confidence"),
])
def test_bad_requirements_name_the_field(change, message):
    with pytest.raises(RequirementError) as e:
        parse_requirements([{**BASE, **change}], {"cam": ["u", "v"]})
    assert message in str(e.value)


@pytest.mark.parametrize("entry, message", [
    ({"name": "a", "points": ["p1"]}, "give either boresight (a 3-vector) or sensitivity (a matrix), not neither"),
    ({"name": "a", "points": ["p1"], "boresight": [0, 0, 1], "sensitivity": [[0] * 6]}, "not both"),
    ({"name": "a", "points": ["p1", "p2"], "boresight": [0, 0, 1]}, "a boresight needs exactly one point"),
    ({"name": "a", "points": ["p9"], "boresight": [0, 0, 1]}, "'p9' not among the response points (p1, p2)"),
    ({"name": "a", "points": ["p1"], "boresight": [0, 0, 0]}, "boresight must be a non-zero 3-vector"),
    ({"name": "a", "points": ["p1", "p2"], "sensitivity": [[1.0] * 6]}, "expected rows of 6 x 2 = 12 numbers"),
    ({"name": "a", "points": ["p1"], "sensitivity": [[1.0] * 6], "los_names": ["a", "b"]}, "los_names: expected 1"),
    ({"points": ["p1"], "boresight": [0, 0, 1]}, "payload.0.name is missing"),
    ({"name": "a", "points": ["p1"], "boresight": [0, 0, 1], "gain": 2}, "unknown key(s) gain"),
])
def test_bad_payloads_name_the_field(entry, message):
    with pytest.raises(PayloadError) as e:
        parse_payloads([entry], ["p1", "p2"])
    assert message in str(e.value)


def _two_cmgs_one_line():
    """Two phasors at 100 Hz (one line, given phases) and one at 137 Hz, on two LOS components."""
    return Tones([100.0, 100.0, 137.0], [[2e-6, 1e-6j], [1e-6j, 0.5e-6], [0.3e-6, 0.2e-6]],
                 ["cmg1", "cmg2", "cmg3"], [1.0, 1.0, 1.0])


def test_interpretations_and_verdicts():
    tones = _two_cmgs_one_line()
    names = ["u", "v"]
    reqs = parse_requirements([
        {"payload": "cam", "index": "APE", "limit_urad": 2.0, "confidence": 0.9, "interpretation": "temporal",
         "axis": "u"},
        {"payload": "cam", "index": "APE", "limit_urad": 2.0, "confidence": 0.9, "interpretation": "ensemble",
         "axis": "u"},
        {"payload": "cam", "index": "APE", "limit_urad": 4.0, "interpretation": "worst_case", "axis": "u"},
        {"payload": "cam", "index": "MPE", "window_s": 0.003, "limit_urad": 10.0, "interpretation": "worst_case"},
    ], {"cam": names})
    temporal, ensemble, worst, worst_mpe = (evaluate(r, tones, names, n=40000) for r in reqs)
    # temporal: the 100 Hz line is one tone |2 + 1j| (given phases), plus the 137 Hz tone -> two-tone closed form
    assert temporal["method"] == "exact"
    from pointing.statistics import two_tone_abs_cdf
    assert two_tone_abs_cdf(temporal["value_urad"], abs(2 + 1j), 0.3)[0] == pytest.approx(0.9, abs=1e-9)
    # ensemble: three independent phasors -> Monte Carlo with its interval
    assert ensemble["method"] == "monte carlo" and ensemble["error"] > 0
    # the worst case is the sum of the amplitudes on u, and the margin its complement to the limit
    assert worst["value_urad"] == pytest.approx(2.0 + 1.0 + 0.3, rel=1e-12)
    assert worst["margin_urad"] == pytest.approx(4.0 - 3.3, rel=1e-12) and worst["verdict"] == "PASS"
    assert temporal["verdict"] == ("PASS" if temporal["value_urad"] <= 2.0 else "FAIL")
    assert temporal["margin_pct"] == pytest.approx(100 * (2.0 - temporal["value_urad"]) / 2.0)
    # MPE worst case of the norm: each ellipse's semi-major x |sinc(f dt)|
    spec = IndexSpec("MPE", 0.003)
    semi = [np.sqrt(0.5 * (np.sum(np.abs(a) ** 2) + abs(np.sum(a * a)))) for a in tones.amplitude]
    assert worst_mpe["value_urad"] == pytest.approx(np.dot(semi, tone_peak(spec, tones.frequency_hz)) * URAD,
                                                    rel=1e-12)
    c = contributors(reqs[1], tones, names)
    assert [r["source"] for r in c] == ["cmg1", "cmg2", "cmg3"]
    assert c[-1]["cumulative_pct"] == pytest.approx(100.0)
    assert sum(r["share_pct"] for r in c) == pytest.approx(100.0)


def test_line_table_given_worst_and_random_relative_phases():
    """The 100 Hz line of two phasors: given phases |a1 + a2|, worst |a1| + |a2|, quantiles from the
    two-phasor closed form; the 137 Hz line is one phasor (all three equal its amplitude)."""
    tones = _two_cmgs_one_line()
    rows = {(r["line_hz"], r["axis"]): r for r in line_table("cam", tones, ["u", "v"], n=20000)}
    r = rows[(100.0, "u")]
    assert r["given_urad"] == pytest.approx(abs(2 + 1j), rel=1e-12)
    assert r["worst_urad"] == pytest.approx(3.0, rel=1e-12)
    assert r["method"] == "exact"
    from pointing.statistics import two_phasor_cdf
    assert two_phasor_cdf(r["p95_urad"] / URAD, 2e-6, 1e-6) == pytest.approx(0.95, abs=1e-9)
    one = rows[(137.0, "amplitude")]
    assert one["given_urad"] == one["worst_urad"] == one["p50_urad"] == pytest.approx(np.hypot(0.3, 0.2), rel=1e-12)
    amp = rows[(100.0, "amplitude")]  # vector phasors: Monte Carlo between the given-phase value's range and the bound
    assert amp["method"] == "monte carlo" and amp["p95_urad"] <= amp["worst_urad"] * (1 + 1e-12)


def _results_file(path, attrs=None):
    """A minimal cluster results file: two CMGs at one line and one at another, two response points."""
    rng = np.random.default_rng(0)
    disp = (rng.standard_normal((3, 2, 6)) + 1j * rng.standard_normal((3, 2, 6))) * 1e-6
    d = {"gimbal_angle_deg": np.array([0.0]), "cmg/name": np.array(["cmg1", "cmg2", "cmg3"]), "cmg/line": np.array([1, 1, 0]),
         "lines/frequency_hz": np.array([90.0, 100.0]), "response_point/name": np.array(["p1", "p2"]),
         "operating/point_disp": disp}
    write_results(path, CoupleResults(d, attrs or {}))
    return disp


TOML = """
[[payload]]
name = "cam"
points = ["p1"]
boresight = [0.0, 0.0, 1.0]

[[payload]]
name = "scope"
points = ["p1", "p2"]
sensitivity = [[0, 0, 0, 1, 0, 0,  0, 0, 0, -1, 0, 0]]
los_names = ["dx"]

[[requirement]]
payload = "cam"
index = "RPE"
window_s = 0.002
limit_urad = 3.0
confidence = 0.95
interpretation = "ensemble"

[[requirement]]
payload = "scope"
index = "APE"
limit_urad = 1.0
interpretation = "worst_case"
"""


def test_cli_end_to_end(tmp_path):
    disp = _results_file(tmp_path / "results.h5")
    (tmp_path / "p.toml").write_text(TOML)
    out = tmp_path / "out"
    assert cli.main([str(tmp_path / "results.h5"), "--payloads", str(tmp_path / "p.toml"), "--out", str(out),
                     "--quiet", "--time-check", "3"]) == 0
    check = list(csv.DictReader((out / "pointing_time_check.csv").open()))
    assert len(check) == 2 * 3
    assert max(abs(float(r["rms_rel_error"])) for r in check) < 0.01  # synthesized records vs frequency domain
    for name in ("pointing_budget.csv", "pointing_contributors.csv", "pointing_tones.csv", "pointing_lines.csv", "pointing_contributors.png",
                 "pointing_cumulative_rms.png", "pointing.manifest.json"):
        assert (out / name).stat().st_size > 50, name
    rows = list(csv.DictReader((out / "pointing_budget.csv").open()))
    assert [r["payload"] for r in rows] == ["cam", "scope"]
    assert not (out / "pointing_modes.csv").exists()  # the results name no plate file: attribution skipped
    # scope: LOS = rx(p1) - rx(p2); its worst case is the sum over the CMGs of |rx1 - rx2|
    assert float(rows[1]["value_urad"]) == pytest.approx(np.abs(disp[:, 0, 3] - disp[:, 1, 3]).sum() * URAD, rel=1e-5)
    tones = list(csv.DictReader((out / "pointing_tones.csv").open()))
    cam_u = [r for r in tones if r["payload"] == "cam" and r["axis"] == "u"]
    np.testing.assert_allclose([float(r["amplitude_urad"]) for r in cam_u], np.abs(disp[:, 0, 3]) * URAD, rtol=1e-5)
    np.testing.assert_allclose([float(r["frequency_hz"]) for r in cam_u], [100.0, 100.0, 90.0])


@pytest.mark.parametrize("edit, message", [
    (lambda t: t.replace('points = ["p1"]', 'points = ["p7"]'), "'p7' not among the response points"),
    (lambda t: t.replace("limit_urad = 3.0", "limit_urad = -3.0"), "requirement.0.limit_urad"),
    (lambda t: t.replace("[[requirement]]", "[[requirements]]"), "no [[requirement]] tables"),
    (lambda t: t + "\n[[payload\n", "not valid TOML"),
])
def test_cli_bad_input_exits_2_and_writes_nothing(tmp_path, capsys, edit, message):
    _results_file(tmp_path / "results.h5")
    (tmp_path / "p.toml").write_text(edit(TOML))
    out = tmp_path / "out"
    assert cli.main([str(tmp_path / "results.h5"), "--payloads", str(tmp_path / "p.toml"), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and message in err and "Traceback" not in err
    assert not out.exists()


def test_cli_refuses_a_file_that_is_not_cluster_results(tmp_path, capsys):
    (tmp_path / "x.h5").write_bytes(b"not hdf5")
    (tmp_path / "p.toml").write_text(TOML)
    assert cli.main([str(tmp_path / "x.h5"), "--payloads", str(tmp_path / "p.toml"), "--out", str(tmp_path / "o")]) == 2
    assert "error: " in capsys.readouterr().err


def test_cli_reads_the_payloads_of_the_cluster_file(tmp_path, capsys):
    """Without --payloads the [[payload]] and [[requirement]] tables come from the cluster file stored in the
    results; a cluster file without them is refused naming the option."""
    _results_file(tmp_path / "results.h5", {"cluster_toml": TOML})
    out = tmp_path / "out"
    assert cli.main([str(tmp_path / "results.h5"), "--out", str(out), "--quiet", "--no-plots"]) == 0
    assert len(list(csv.DictReader((out / "pointing_budget.csv").open()))) == 2
    _results_file(tmp_path / "bare.h5", {"cluster_toml": "envelope_angles = 4\n"})
    assert cli.main([str(tmp_path / "bare.h5"), "--out", str(tmp_path / "o2")]) == 2
    assert "has no [[payload]] tables: give --payloads FILE.toml" in capsys.readouterr().err


def test_broadband_alone_is_gaussian_and_adds_to_the_tones():
    """A flat PSD alone: RMS = sqrt(int S W df) and the 95 % value of a component is 1.96 sigma (erf
    inverse), of the norm of two equal components sigma sqrt(-2 ln 0.05) (Rayleigh); with tones the
    Monte Carlo value agrees with the series / Gaussian route within its interval."""
    bb = Broadband([0.0, 200.0], [[2e-14, 2e-14], [2e-14, 2e-14]])
    empty = Tones(np.zeros(0), np.zeros((0, 2)))
    names = ["u", "v"]
    reqs = parse_requirements([
        {"payload": "cam", "index": "APE", "limit_urad": 9.0, "confidence": 0.95, "interpretation": "ensemble",
         "axis": "u"},
        {"payload": "cam", "index": "APE", "limit_urad": 9.0, "confidence": 0.95, "interpretation": "ensemble"},
        {"payload": "cam", "index": "RPE", "window_s": 0.01, "limit_urad": 9.0, "confidence": 0.95,
         "interpretation": "mixed", "axis": "v"}], {"cam": names})
    sig = np.sqrt(2e-14 * 200.0)
    r = evaluate(reqs[0], empty, names, broadband=bb)
    assert r["rms_exact_urad"] == pytest.approx(sig * URAD, rel=1e-12)
    assert r["value_urad"] == pytest.approx(sig * ndtri(0.975) * URAD, rel=1e-9)
    r = evaluate(reqs[1], empty, names, broadband=bb)
    assert r["value_urad"] == pytest.approx(sig * np.sqrt(-2 * np.log(0.05)) * URAD, rel=1e-6)
    tones = _two_cmgs_one_line()
    for req in reqs:
        series = evaluate(req, tones, names, broadband=bb)
        bbv = index_mean_square(req.spec, broadband=bb)
        ax = "norm" if req.axis == "norm" else names.index(req.axis)
        mc = error_quantile(req.spec, tones, 0.95, ax, method="monte carlo", n=40000, seed=3, broadband_var=bbv)
        assert abs(series["value_urad"] / URAD - mc.value) <= 1.5 * mc.error + 1e-3 * mc.value, req.label
    with pytest.raises(RequirementError, match="broadband content has no worst case"):
        evaluate(parse_requirements([{"payload": "cam", "index": "APE", "limit_urad": 1.0,
                                      "interpretation": "worst_case"}], {"cam": names})[0], tones, names, broadband=bb)


def test_cluster_envelope_definitions():
    """The panel map's value is the true maximum of |theta| over the configurations: reached by one of them,
    not exceeded by any, and below the magnitude of the per-component maxima (reached in different ones)."""
    from analysis.metrics import pointing_jitter as angular_magnitude
    from pipelines.cluster_report import jitter_table, theta_envelope_max

    rng = np.random.default_rng(3)
    amp = np.abs(rng.standard_normal((2, 50, 3, 6)))  # [L, C, P, 6]
    d = {"envelope/amplitude": amp, "envelope/max": amp.max(axis=1)}
    true = theta_envelope_max(d)
    mags = angular_magnitude(amp)  # [L, C, P]
    np.testing.assert_array_equal(true, mags.max(axis=(0, 1)))
    assert np.all(true < angular_magnitude(d["envelope/max"]).max(axis=0))
    d.update({"cmg/name": np.array(["a"]), "cmg/line": np.array([0]), "lines/frequency_hz": np.array([100.0, 90.0]),
              "response_point/name": np.array(["p1", "p2", "p3"]), "operating/point_amplitude": amp[0, :1],
              "total/point_amplitude": amp[:, 0], "total/point_amplitude_worst_phase": amp[:, 1],
              "traditional/point_amplitude": amp[:, 2], "envelope/max_worst_phase": amp.max(axis=1)})
    cases = {r["case"] for r in jitter_table(d)}
    assert "envelope max per component" in cases and "envelope max" not in cases


def test_payloads_of_a_cluster_file_text():
    text = "envelope_angles = 2\n" + TOML
    payloads, reqs = cli.from_cluster_text(text, ["p1", "p2"])
    assert [p.name for p in payloads] == ["cam", "scope"] and len(reqs) == 2
    assert cli.from_cluster_text("envelope_angles = 2\n", ["p1", "p2"]) is None
    with pytest.raises(PayloadError, match="'p1' not among the response points"):
        cli.from_cluster_text(text, ["q1", "p2"])
    with pytest.raises(ValueError, match="--cluster: no \\[\\[payload\\]\\] tables"):
        cli.from_cluster_text("[[requirement]]\npayload = 'cam'\n", ["p1"])


def test_single_cmg_results_need_gimbal_angle_zero(tmp_path, capsys):
    """A one-CMG results file is read at its gimbal angle 0 (the operating angle); without that angle, or without
    response points, the command stops naming what to rerun."""
    rng = np.random.default_rng(1)
    disp = (rng.standard_normal((1, 2, 6, 1)) + 1j * rng.standard_normal((1, 2, 6, 1))) * 1e-6
    base = {"gimbal_angle_deg": np.array([30.0]), "cmg/name": np.array(["cmg"]), "cmg/line": np.array([0]),
            "lines/frequency_hz": np.array([100.0]), "response_point/name": np.array(["p1", "p2"])}
    (tmp_path / "p.toml").write_text(TOML)
    write_results(tmp_path / "a30.h5", CoupleResults({**base, "flexible/point_disp_fundamental": disp,
                                                      "flexible/reaction_load_fundamental": np.zeros((1, 1, 6, 1))},
                                                     {}))
    assert cli.main([str(tmp_path / "a30.h5"), "--payloads", str(tmp_path / "p.toml"), "--out", str(tmp_path / "o")]) == 2
    assert "gimbal angle 0 (the operating configuration) is not among its --angles" in capsys.readouterr().err
    write_results(tmp_path / "none.h5", CoupleResults(base, {}))
    assert cli.main([str(tmp_path / "none.h5"), "--payloads", str(tmp_path / "p.toml"), "--out", str(tmp_path / "o")]) == 2
    assert "has no response-point results" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()

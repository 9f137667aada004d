"""The ``disturbance`` key of a cluster file: every harmonic line of every CMG at the operating configuration,
against the cluster run without the key (the imbalance file) and the directly assembled model (18-DOF CMGs on the
plate impedance, solved at the line frequency); bad keys exit 2 naming ``cmg.N.disturbance``."""

import math

import numpy as np
import pytest

import cmg
from fem.plate_file import read_plate
from pipelines import couple
from pipelines.cluster_config import ClusterError, load_cluster
from pipelines.results_file import SCHEMA_VERSION, read_results
from pipelines.cluster_run import analyse

from _cluster_plate import cluster_plate
from test_cluster_cli import cluster_toml, cmg_entry
from test_cluster_coupling import direct_response, model_of

pytestmark = pytest.mark.xdist_group("cluster_harmonics")
P0 = cmg.CMGParams.default().imbalance
IMBALANCE = (f"[imbalance]\nstatic = {P0.static!r}\ndynamic = {P0.dynamic!r}\n"
             f"static_phase_deg = {math.degrees(P0.static_phase_rad)!r}\n"
             f"dynamic_phase_deg = {math.degrees(P0.dynamic_phase_rad)!r}\n")
HARMONICS = IMBALANCE + ('[radial_force]\nunit = "N/(rad/s)^2"\nh = [2.7, 4.0]\nC = [3e-7, 1e-7]\nphase_deg = [30.0, 0.0]\n'
                         'whirl = ["backward", "forward"]\n[axial_force]\nunit = "N/(rad/s)^2"\nh = [0.43]\n'
                         'C = [2e-7]\nphase_deg = [10.0]\n[radial_moment]\nunit = "N m/(rad/s)^2"\nh = [3.0]\n'
                         'C = [1e-8]\nphase_deg = [0.0]\nwhirl = "backward"\n')


@pytest.fixture(scope="module")
def plate():
    return cluster_plate()[1], read_plate(cluster_plate()[1])


def _cluster(tmp_path, name, disturbances, speeds=(6000.0, 4500.0), phases=(0.0, 45.0)):
    entries = [cmg_entry(i, speed_rpm=s, phase_deg=phases[i], **({"disturbance": disturbances[i]} if disturbances[i] else {}))
               for i, s in enumerate(speeds)]
    f = tmp_path / name
    f.write_text(cluster_toml(entries, envelope_angles=2))
    return f


def test_imbalance_file_reproduces_the_run_without_the_key(tmp_path, plate):
    """A file holding the parameters' imbalance: every dataset equals the run without the key (1e-12), and its
    h = 1 lines equal the operating point of the 1x analysis."""
    (tmp_path / "imb.toml").write_text(IMBALANCE)
    with_key = load_cluster(_cluster(tmp_path, "a.toml", ["imb.toml", "imb.toml"]))
    assert len(with_key.disturbances) == 2
    d1, _ = analyse(with_key, plate[1])
    d0, _ = analyse(load_cluster(_cluster(tmp_path, "b.toml", ["", ""])), plate[1])
    assert set(d0) == set(d1)
    for k, v in d0.items():
        if np.asarray(v).dtype.kind in "fc":
            assert np.array_equal(np.isnan(d1[k]), np.isnan(v)), k
            assert np.nanmax(np.abs(d1[k] - v), initial=0.0) <= 1e-12 * np.nanmax(np.abs(v), initial=1e-300), k
        else:
            assert np.array_equal(d1[k], v), k
    np.testing.assert_array_equal(d0["harmonics/h"], [1.0, 1.0])
    for key in ("mount_load", "point_disp"):
        ref = d0[f"operating/{key}"]
        assert np.abs(d0[f"harmonics/{key}"] - ref).max() <= 1e-12 * np.abs(ref).max(), key


def test_every_line_equals_the_direct_assembly_at_its_frequency(tmp_path, plate):
    """Sub-, non-integer and integer lines of CMG 1 (6000 rpm) with CMG 2 (4500 rpm) present and silent, and CMG 2's
    imbalance: loads on every mount and response-point motion equal the direct 18-DOF-per-CMG model on the plate
    impedance solved at each line frequency."""
    (tmp_path / "harm.toml").write_text(HARMONICS)
    cluster = load_cluster(_cluster(tmp_path, "c.toml", ["harm.toml", ""], phases=(20.0, 45.0)))
    d, _ = analyse(cluster, plate[1])
    np.testing.assert_allclose(d["harmonics/h"], [0.43, 1.0, 2.7, 3.0, 4.0, 1.0])
    assert list(d["harmonics/source"]) == ["cmg1"] * 5 + ["cmg2"]
    # 4 x 100 Hz lies beyond the plate model's 300 Hz: not computed (NaN)
    np.testing.assert_array_equal(d["harmonics/valid"], [True, True, True, True, False, True])
    assert np.isnan(d["harmonics/mount_load"][4]).all() and np.isnan(d["harmonics/point_disp"][4]).all()
    model = model_of(cluster, plate[1])
    theta = model.operating_theta()
    worst = 0.0
    for k in np.flatnonzero(d["harmonics/valid"]):
        i = 0 if d["harmonics/source"][k] == "cmg1" else 1
        f = d["harmonics/frequency_hz"][k]
        np.testing.assert_allclose(f, d["harmonics/h"][k] * cluster.cmgs[i].speed_rpm / 60, rtol=1e-14)
        load_g = d["harmonics/flywheel_load"][k]

        def force(j, w, i=i, load_g=load_g):
            out = np.zeros(18, complex)
            if j == i:
                out[:6] = model.sources[j].T0 @ cmg.gimbal_rotation(theta[j]) @ load_g
            return out

        pts, loads = direct_response(model, theta, np.array([f]), force)
        for got, ref in ((d["harmonics/point_disp"][k].reshape(-1), pts[0]), (d["harmonics/mount_load"][k], loads[0])):
            err = np.abs(got - ref).max() / np.abs(ref).max()
            worst = max(worst, err)
            assert err <= 1e-10, (k, err)
    print(f"worst relative error against the direct assembly: {worst:.2e}")
    # phase_deg of the cluster file (20 deg) is added to every tone of the disturbance file (forward h = 4, phase 0)
    e = d["harmonics/flywheel_load"][4]
    np.testing.assert_allclose(e[:2], 1e-7 * (6000 * math.pi / 30) ** 2 * np.exp(1j * math.radians(20.0)) * np.array(
        [1, -1j]), rtol=1e-12)


@pytest.mark.parametrize("value,match", [(5, "string"), ('"missing.toml"', "no such"), ('"bad.toml"', "unknown key")])
def test_bad_disturbance_key_exits_2_naming_it(tmp_path, plate, capsys, value, match):
    (tmp_path / "bad.toml").write_text("[radial_forse]\nunit = 'kg m'\nh = [1.0]\nC = [1.0]\n")
    f = tmp_path / "c.toml"
    f.write_text(cluster_toml([cmg_entry(0)], envelope_angles=2).replace("[[cmg]]", f"[[cmg]]\ndisturbance = {value}"))
    with pytest.raises(ClusterError, match=r"cmg\.0\.disturbance"):
        load_cluster(f)
    out = tmp_path / "out"
    assert couple.main(["--cluster", str(f), "--plate", str(plate[0]), "--out", str(out), "--quiet", "--no-plots"]) == 2
    err = capsys.readouterr().err
    assert "cmg.0.disturbance" in err and match in err
    assert not (out / "results.h5").exists()


def test_cli_writes_the_harmonic_lines(tmp_path, plate):
    (tmp_path / "harm.toml").write_text(HARMONICS)
    f = _cluster(tmp_path, "c.toml", ["harm.toml", ""])
    out = tmp_path / "out"
    assert couple.main(["--cluster", str(f), "--plate", str(plate[0]), "--out", str(out), "--quiet", "--no-plots"]) == 0
    res = read_results(out / "results.h5")
    assert int(res.attrs["schema_version"]) == SCHEMA_VERSION == 4
    d = res.datasets
    assert list(d["harmonics/source"]) == ["cmg1"] * 5 + ["cmg2"]
    assert d["harmonics/mount_load"].shape == (6, 2, 6) and d["harmonics/point_amplitude"].shape == (6, 3, 6)
    rows = (out / "cluster_harmonics.csv").read_text().splitlines()
    assert len(rows) == 1 + 6 * (3 + 2)


def test_pointing_budget_takes_every_harmonic_line_as_a_tone(tmp_path, plate):
    """The pointing tones of a payload are the computed harmonic lines (the line beyond the plate's range left out
    with a note); the 2.7x tone of CMG 1 equals the payload's sensitivity applied to the direct assembly's motion."""
    import tomllib

    from pipelines import pointing

    (tmp_path / "harm.toml").write_text(HARMONICS)
    cluster = load_cluster(_cluster(tmp_path, "c.toml", ["harm.toml", ""], phases=(20.0, 45.0)))
    d, _ = analyse(cluster, plate[1])
    doc = tomllib.loads('[[payload]]\nname = "cam"\npoints = ["camera"]\nboresight = [0.0, 0.0, 1.0]\n'
                        '[[requirement]]\npayload = "cam"\nindex = "APE"\nlimit_urad = 100.0\n'
                        'interpretation = "worst_case"\n')
    payloads, reqs = pointing.parse_inputs(doc, doc, list(d["response_point/name"]), "test")
    b = pointing.compute(d, payloads, reqs, samples=200)
    tones = b.tones["cam"]
    np.testing.assert_allclose(tones.harmonic, [0.43, 1.0, 2.7, 3.0, 1.0])
    assert tones.source == ["cmg1"] * 4 + ["cmg2"]
    assert any("h = 4" in n for n in b.notes)
    model = model_of(cluster, plate[1])
    theta = model.operating_theta()
    k = 2
    load_g = d["harmonics/flywheel_load"][k]

    def force(j, w):
        out = np.zeros(18, complex)
        if j == 0:
            out[:6] = model.sources[0].T0 @ cmg.gimbal_rotation(theta[0]) @ load_g
        return out

    pts = direct_response(model, theta, d["harmonics/frequency_hz"][[k]], force)[0][0].reshape(-1, 6)
    cam = list(d["response_point/name"]).index("camera")
    ref = payloads[0].S @ pts[cam]
    assert np.abs(tones.amplitude[2] - ref).max() <= 1e-10 * np.abs(ref).max()


def test_shipped_harmonics_example_loads():
    """pipelines/clusters/pyramid4_harmonics.toml: every CMG carries wheel_harmonics.toml, whose 1x line is the
    imbalance of cmg/defaults.toml (plus the cluster file's phase)."""
    from pathlib import Path

    c = load_cluster(Path(__file__).resolve().parents[1] / "pipelines" / "clusters" / "pyramid4_harmonics.toml")
    assert len(c.disturbances) == 4
    for src, dm in zip(c.cmgs, c.disturbances):
        ln = dm.lines()
        np.testing.assert_allclose(ln.h, [0.43, 1.0, 2.0, 2.7, 3.0])
        np.testing.assert_allclose(ln.unit_load[1], cmg.imbalance_load(src.params, 1.0), rtol=1e-12, atol=1e-20)


def test_plate_mode_shares_cover_every_harmonic_tone(tmp_path, plate):
    """With harmonic tones the plate-mode attribution decomposes every tone: the modal superposition of each
    line's mount loads reproduces the FBS point motion (the attribution refuses otherwise, 1e-8) and the shares of
    each requirement sum to 100 %."""
    import tomllib

    from pipelines import pointing

    (tmp_path / "harm.toml").write_text(HARMONICS)
    d, _ = analyse(load_cluster(_cluster(tmp_path, "c.toml", ["harm.toml", ""])), plate[1])
    doc = tomllib.loads('[[payload]]\nname = "cam"\npoints = ["camera"]\nboresight = [0.0, 0.0, 1.0]\n'
                        '[[requirement]]\npayload = "cam"\nindex = "APE"\nlimit_urad = 100.0\n'
                        'interpretation = "worst_case"\n')
    payloads, reqs = pointing.parse_inputs(doc, doc, list(d["response_point/name"]), "test")
    b = pointing.compute(d, payloads, reqs, plate[0], samples=200)
    assert not any("attribution skipped" in n for n in b.notes), b.notes
    shares = [r["share_pct"] for r in b.tables["pointing_modes.csv"]]
    assert abs(sum(shares) - 100.0) <= 1e-8
    from pipelines import pointing_modes

    ok = d["harmonics/valid"]
    parts = pointing_modes.modal_parts(pointing.tone_view(d), plate[1])[1]
    assert parts.shape[0] == int(ok.sum()) == 5  # one decomposition per computed line, not per CMG
    ref = d["harmonics/point_disp"][ok].reshape(5, -1)
    assert np.abs(parts.sum(axis=1) - ref).max() <= 1e-8 * np.abs(ref).max()


def test_the_1x_datasets_take_the_wheel_models_1x_line(tmp_path, plate):
    """CMG 1's wheel model has three times the parameters' static imbalance and a 1x axial tone: the 1x datasets
    (operating point, coherent sums, speed sweep at the operating speed) follow the model's h = 1 line, not the
    parameters. Its operating mount loads and point motion equal the direct 18-DOF model driven by that 1x load
    (1e-10) and the model's own h = 1 harmonic line (1e-12); CMG 2 (no file) keeps its parameters' imbalance."""
    three = IMBALANCE.replace(f"static = {P0.static!r}", f"static = {3 * P0.static!r}")
    (tmp_path / "w.toml").write_text(three + '[axial_force]\nunit = "N/(rad/s)^2"\nh = [1.0]\nC = [2e-7]\nphase_deg = [0.0]\n')
    cluster = load_cluster(_cluster(tmp_path, "c.toml", ["w.toml", ""], speeds=(6000.0, 6000.0)))
    assert cluster.cmgs[0].unit_load_1x is not None and cluster.cmgs[1].unit_load_1x is None
    d, _ = analyse(cluster, plate[1], sweep_rpm=np.array([6000.0]))
    plain, _ = analyse(load_cluster(_cluster(tmp_path, "p.toml", ["", ""], speeds=(6000.0, 6000.0))), plate[1])
    k1 = int(np.flatnonzero((d["harmonics/source"] == "cmg1") & (d["harmonics/h"] == 1.0))[0])
    for key in ("mount_load", "point_disp"):
        ref = d[f"harmonics/{key}"][k1]
        assert np.abs(d[f"operating/{key}"][0] - ref).max() <= 1e-12 * np.abs(ref).max(), key
        # CMG 2 unchanged; CMG 1 three times the static imbalance plus the axial tone: clearly different
        assert np.abs(d[f"operating/{key}"][1] - plain[f"operating/{key}"][1]).max() \
            <= 1e-12 * np.abs(plain[f"operating/{key}"][1]).max(), key
        assert np.abs(d[f"operating/{key}"][0]).max() > 1.5 * np.abs(plain[f"operating/{key}"][0]).max(), key
    model = model_of(cluster, plate[1])
    theta = model.operating_theta()
    w = 6000.0 * math.pi / 30
    load_g = d["harmonics/flywheel_load"][k1]

    def force(j, w_, load_g=load_g):
        out = np.zeros(18, complex)
        if j == 0:
            out[:6] = model.sources[0].T0 @ cmg.gimbal_rotation(theta[0]) @ load_g
        return out

    pts, loads = direct_response(model, theta, np.array([w / (2 * math.pi)]), force)
    assert np.abs(d["operating/mount_load"][0] - loads[0]).max() <= 1e-10 * np.abs(loads[0]).max()
    assert np.abs(d["operating/point_disp"][0].reshape(-1) - pts[0]).max() <= 1e-10 * np.abs(pts[0]).max()
    # the 1x speed sweep at the operating speed is the operating point (every wheel at 6000 rpm)
    sw = d["speed_sweep/flexible_load"][0, 0]  # [cmg, load, source]
    assert np.abs(np.moveaxis(sw, -1, 0) - d["operating/mount_load"]).max() <= 1e-10 * np.abs(sw).max()

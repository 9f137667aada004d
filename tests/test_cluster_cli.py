"""python -m pipelines.couple --cluster: end to end, the results file against the direct
model, and bad input (exit 2, a message naming the field, nothing written)."""

import math
from pathlib import Path

import h5py
import numpy as np
import pytest

from fem.plate_file import read_plate
from pipelines import couple
from pipelines.cluster_config import load_cluster
from pipelines.results_file import SCHEMA, read_results

from _cluster_plate import cluster_plate
from test_cluster_coupling import direct_response, imbalance_force, model_of

SKEW = math.degrees(math.acos(1 / math.sqrt(3)))
POINTING = Path(__file__).resolve().parents[1] / "pipelines" / "clusters" / "pyramid4_pointing.toml"


def cluster_toml(cmgs, envelope_angles=4, plate=""):
    lines = [f"envelope_angles = {envelope_angles}"] + ([f'plate = "{plate}"'] if plate else [])
    for c in cmgs:
        lines.append("[[cmg]]")
        lines += [f"{k} = {v!r}".replace("'", '"') for k, v in c.items()]
    return "\n".join(lines) + "\n"


def cmg_entry(i, **kw):
    e = {"name": f"cmg{i + 1}", "mount": f"m{i + 1}", "gimbal_azimuth_deg": 90.0 * i, "wedge_tilt_deg": 90.0 - SKEW,
         "gimbal_angle_deg": 30.0 * i, "speed_rpm": 6000.0 if i < 3 else 5400.0, "phase_deg": 45.0 * i}
    e.update(kw)
    return e


@pytest.fixture(scope="module")
def plate_path():
    return cluster_plate()[1]


def test_cli_end_to_end_two_lines(tmp_path, plate_path):
    f = tmp_path / "c.toml"
    f.write_text(cluster_toml([cmg_entry(i) for i in range(4)], plate=str(plate_path)))
    out = tmp_path / "out"
    assert couple.main(["--cluster", str(f), "--out", str(out), "--quiet"]) == 0
    for name in ("results.h5", "cluster_jitter.csv", "cluster_jitter_vs_angle.png", "cluster_envelope_histogram.png",
                 "cluster_panel_map.png"):
        assert (out / name).stat().st_size > 100, name
    with h5py.File(out / "results.h5") as h:
        assert h.attrs["schema"] == SCHEMA
        assert all("units" in h[k].attrs for k in ("total/point_amplitude", "envelope/max"))
    d = read_results(out / "results.h5").datasets
    np.testing.assert_allclose(d["lines/speed_rpm"], [5400.0, 6000.0])
    assert d["envelope/amplitude"].shape == (2, 4**4, 3, 6)
    assert list(d["cmg/line"]) == [1, 1, 1, 0]
    assert np.isnan(d["total/worst_phases_deg"][1, ..., 3]).all()
    # an independent check of what was written: the direct model for source cmg2
    model = model_of(load_cluster(f), read_plate(plate_path))
    th = model.operating_theta()
    w = 6000.0 * math.pi / 30
    pts, loads = direct_response(model, th, [w / (2 * math.pi)], imbalance_force(model, th, 1))
    assert np.abs(d["operating/point_disp"][1].ravel() - pts[0]).max() < 1e-8 * np.abs(pts).max()
    assert np.abs(d["operating/mount_load"][1] - loads[0]).max() < 1e-8 * np.abs(loads).max()
    assert np.all(d["envelope/max"] >= d["envelope/percentiles"][..., 2])
    assert np.all(d["total/power_into_plate"] > 0)


@pytest.mark.parametrize("change, message", [
    ({"mount": "m9"}, "cmg.1.mount: 'm9' is not a mount of the plate"),
    ({"mount": "m1"}, "cmg.1.mount: mount 'm1' already carries CMG 'cmg1'"),
    ({"speed_rpm": None}, "cmg.1.speed_rpm is missing"),
    ({"phase_deg": None}, "cmg.1.phase_deg is missing"),
    ({"speed_rpm": -5.0}, r"cmg.1.speed_rpm must be a number > 0 and <= 1e\+06 \[rpm\]"),
    ({"phase_deg": 1e300}, r"cmg.1.phase_deg must be a number >= -360 and <= 360 \[deg\], got 1e\+300"),
    ({"gimbal_azimuth_deg": 1e300}, r"cmg.1.gimbal_azimuth_deg must be a number >= -360 and <= 360 \[deg\]"),
    ({"gimbal_angle_deg": -400.0}, r"cmg.1.gimbal_angle_deg must be a number >= -360 and <= 360 \[deg\]"),
    ({"wedge_tilt_deg": 95.0}, r"cmg.1.wedge_tilt_deg must be in \(-90, 90\)"),
    ({"spin": 1.0}, "unknown key 'cmg.1.spin'"),
    ({"overrides": {"flywheel.mass": -1.0}}, "cmg.1"),
])
def test_bad_cluster_input(tmp_path, plate_path, capsys, change, message):
    e = cmg_entry(1)
    for k, v in change.items():
        if v is None:
            e.pop(k)
        else:
            e[k] = v
    f = tmp_path / "c.toml"
    f.write_text(cluster_toml([cmg_entry(0), e], plate=str(plate_path)).replace('overrides = {"flywheel.mass": -1.0}',
                                                                                 'overrides = {"flywheel.mass" = -1.0}'))
    out = tmp_path / "out"
    assert couple.main(["--cluster", str(f), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and __import__("re").search(message, err), err
    assert "Traceback" not in err and not out.exists()


@pytest.mark.parametrize("angles, text", [(300, "300^4 = 8,100,000,000 gimbal configurations"),
                                          (178, "178^4 = 1,003,875,856 gimbal configurations")])
def test_grid_beyond_memory_is_refused_with_the_estimate(tmp_path, plate_path, capsys, angles, text):
    """The memory guard prices the envelope grid with the other steps before anything is allocated or the
    output folder is touched (10^9 configurations: refused, not allocated)."""
    f = tmp_path / "c.toml"
    f.write_text(cluster_toml([cmg_entry(i) for i in range(4)], envelope_angles=angles, plate=str(plate_path)))
    assert couple.main(["--cluster", str(f), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert f"step 'envelope (envelope_angles = {angles}: {text})' needs about" in err, err
    assert "use fewer envelope_angles" in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()


def test_plate_without_response_points_is_refused(tmp_path, coarse_plate_file, capsys):
    f = tmp_path / "c.toml"
    f.write_text(cluster_toml([cmg_entry(0, mount="mount")], plate=str(coarse_plate_file)))
    assert couple.main(["--cluster", str(f), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    assert "has no response points" in capsys.readouterr().err


# ----------------------------------------------------------------------------
# the cluster run's output set: the same guarantees as the single path (tests/test_fuzz_cli.py)
# ----------------------------------------------------------------------------
@pytest.fixture(scope="module")
def cluster_run(tmp_path_factory, plate_path):
    """A folder holding a published cluster run (and its cluster file)."""
    d = tmp_path_factory.mktemp("cluster_set")
    f = d.parent / f"{d.name}.toml"
    f.write_text(cluster_toml([cmg_entry(i) for i in range(2)], envelope_angles=3, plate=str(plate_path)))
    assert couple.main(["--cluster", str(f), "--out", str(d), "--quiet", "--no-plots"]) == 0
    return d, f


@pytest.fixture
def cluster_work(cluster_run, tmp_path):
    import shutil

    d = tmp_path / "out"
    shutil.copytree(cluster_run[0], d)
    return d, cluster_run[1]


def test_cluster_run_publishes_an_output_set(cluster_run):
    from test_fuzz_cli import leftovers, manifest_consistent

    d, _ = cluster_run
    assert (d / "couple.manifest.json").is_file()
    manifest_consistent(d)
    assert leftovers(d) == []


@pytest.mark.parametrize("point, sig", [("prepared", "SIGKILL"), ("computed", "SIGKILL"), ("written", "SIGKILL"),
                                        ("committed", "SIGKILL"), ("computed", "SIGINT")])
def test_killed_cluster_run_keeps_previous_outputs(cluster_work, point, sig):
    """A kill at any step: the previous outputs stay byte-identical (or, killed after the commit point, the
    next run into the folder publishes the new set whole); a signal that is honoured ends in one line."""
    import signal

    from common.outputs import OutputSet
    from test_fuzz_cli import _final_files, cli, leftovers, manifest_consistent, snapshot

    work, f = cluster_work
    before = snapshot(work)
    r = cli("pipelines.couple", ["--cluster", str(f), "--out", str(work), "--quiet", "--no-plots"],
            fault=f"{point}:{sig}")
    signum = getattr(signal, sig)
    if sig == "SIGKILL":
        assert r.returncode == -signum
    else:
        assert r.returncode == 128 + signum and f"interrupted by {sig}" in r.stderr, r.stderr
        assert len(r.stderr.strip().splitlines()) == 1 and leftovers(work) == []
    assert _final_files(snapshot(work)) == _final_files(before)
    with OutputSet(work, "next") as oset:  # the next run cleans up (or rolls a committed set forward)
        oset.prepare()
    manifest_consistent(work)
    assert leftovers(work) == []
    assert snapshot(work).keys() == before.keys()


def test_second_cluster_run_into_a_locked_folder_fails_at_once(cluster_work):
    import signal
    import time

    from common.outputs import LOCK_NAME, STAGING_PREFIX
    from test_fuzz_cli import cli, leftovers, manifest_consistent

    work, f = cluster_work
    args = ["--cluster", str(f), "--out", str(work), "--quiet", "--no-plots"]
    first = cli("pipelines.couple", args, fault="prepared:SIGSTOP", popen=True)
    try:
        for _ in range(600):
            if (work / LOCK_NAME).exists() and any(p.name.startswith(STAGING_PREFIX) for p in work.iterdir()):
                break
            time.sleep(0.1)
        second = cli("pipelines.couple", args)
        assert second.returncode == 2 and "in use by another run" in second.stderr, second.stderr
        assert "Traceback" not in second.stderr
    finally:
        first.send_signal(signal.SIGCONT)
        _, err = first.communicate(timeout=600)
    assert first.returncode == 0, err
    manifest_consistent(work)
    assert leftovers(work) == []


def test_unusable_out_is_refused_before_the_computation(tmp_path, plate_path, capsys, monkeypatch):
    """--out naming a file: exit 2 with the option named, before anything is computed, nothing written."""
    from pipelines import cluster_run

    f = tmp_path / "c.toml"
    f.write_text(cluster_toml([cmg_entry(0)], envelope_angles=2, plate=str(plate_path)))
    target = tmp_path / "a_file"
    target.write_text("mine")
    computed = []
    monkeypatch.setattr(cluster_run, "analyse", lambda *a, **k: computed.append(1))
    assert couple.main(["--cluster", str(f), "--out", str(target), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --out") and "is a file" in err and "Traceback" not in err, err
    assert computed == [] and target.read_text() == "mine"


def test_one_cmg_cluster_equals_the_single_couple_on_every_common_dataset(tmp_path, plate_path):
    """``couple --cluster`` with one upright CMG on m2 and ``couple --mount m2``, both over the gimbal angles 0 and 90
    deg: every dataset the two files have in common (transfers over the grid, speed sweep, fundamentals, point
    motion, traditional estimates, coupled modes, the CMG table) equal to 1e-12; the cluster's operating point
    equals the fundamentals at gimbal angle 0."""
    f = tmp_path / "one.toml"
    f.write_text(cluster_toml([{"name": "cmg", "mount": "m2", "speed_rpm": 6000.0, "phase_deg": 0.0}],
                              envelope_angles=4, plate=str(plate_path)))
    grid = ["--sweep", "500:9000:500", "--angles", "0,90"]
    assert couple.main(["--cluster", str(f), "--out", str(tmp_path / "c"), "--quiet", "--no-plots", *grid]) == 0
    assert couple.main(["--plate", str(plate_path), "--mount", "m2", "--out", str(tmp_path / "s"),
                        "--quiet", "--no-plots", *grid]) == 0
    c = read_results(tmp_path / "c" / "results.h5").datasets
    s = read_results(tmp_path / "s" / "results.h5").datasets
    common = sorted(set(c) & set(s))
    assert len(common) >= 30 and "flexible/natural_frequency_hz" in common and "flexible/point_accel_transfer" in common
    for name in common:
        a, b = c[name], s[name]
        assert a.shape == b.shape, name
        if b.dtype.kind in "USO":
            assert np.array_equal(a, b), name
        else:
            assert np.nanmax(np.abs(a - b)) <= 1e-12 * max(np.nanmax(np.abs(b)), 1e-300), name
    assert np.abs(c["operating/mount_load"] - np.moveaxis(s["flexible/reaction_load_fundamental"][0], -1, 0)).max() \
        <= 1e-12 * np.abs(c["operating/mount_load"]).max()
    # the pointing budget reads either file: the single run's gimbal angle 0 is its operating point
    from pipelines import pointing

    for run in ("c", "s"):
        assert pointing.main([str(tmp_path / run / "results.h5"), "--payloads", str(POINTING), "--out",
                              str(tmp_path / run / "budget"), "--quiet", "--no-plots", "--time-check", "0"]) == 0
    a, b = ((tmp_path / run / "budget" / "pointing_tones.csv").read_text() for run in ("c", "s"))
    assert a == b and len(a.splitlines()) > 3
    np.testing.assert_array_equal(c["speed_sweep/rpm"], s["speed_sweep/rpm"])


def test_angle_offsets_of_a_cluster_equal_the_direct_model(tmp_path, plate_path):
    """``--angles 0,45``: at the offset 45 deg every CMG's gimbal sits 45 deg beyond its operating angle; the
    fundamental mount loads and point motion from source cmg2 equal the directly assembled model there."""
    f = tmp_path / "c.toml"
    f.write_text(cluster_toml([cmg_entry(0), cmg_entry(1)], envelope_angles=2, plate=str(plate_path)))
    assert couple.main(["--cluster", str(f), "--out", str(tmp_path / "o"), "--quiet", "--no-plots",
                        "--sweep", "3000:6000:3000", "--angles", "0,45"]) == 0
    d = read_results(tmp_path / "o" / "results.h5").datasets
    assert list(d["gimbal_angle_deg"]) == [0.0, 45.0] and d["flexible/load_transfer"].shape[:1] == (2,)
    model = model_of(load_cluster(f), read_plate(plate_path))
    w = 6000.0 * math.pi / 30
    for k, off in enumerate((0.0, 45.0)):
        th = model.operating_theta() + np.deg2rad(off)
        pts, loads = direct_response(model, th, [w / (2 * math.pi)], imbalance_force(model, th, 1))
        got_l = d["flexible/reaction_load_fundamental"][k, :, :, 1]  # [cmg, load] from source cmg2
        got_p = d["flexible/point_disp_fundamental"][k, :, :, 1].ravel()
        assert np.abs(got_l - loads[0]).max() < 1e-8 * np.abs(loads).max(), off
        assert np.abs(got_p - pts[0]).max() < 1e-8 * np.abs(pts).max(), off
    # the cluster's own operating datasets stay at the operating configuration
    assert np.array_equal(d["operating/mount_load"], np.moveaxis(d["flexible/reaction_load_fundamental"][0], -1, 0))


def test_angle_grid_beyond_memory_is_refused_before_any_work(tmp_path, plate_path, capsys):
    """36 000 gimbal-angle offsets of the full-spectrum transfers: the estimate stops the run naming --angles,
    before the output folder is made."""
    f = tmp_path / "c.toml"
    f.write_text(cluster_toml([cmg_entry(0), cmg_entry(1)], envelope_angles=2, plate=str(plate_path)))
    out = tmp_path / "o"
    assert couple.main(["--cluster", str(f), "--out", str(out), "--quiet", "--no-plots",
                        "--angles", "0:360:0.01", "--max-memory", "2G"]) == 2
    err = capsys.readouterr().err
    assert "--angles" in err and "Traceback" not in err, err
    assert not out.exists()


@pytest.mark.parametrize("option", [["--mount", "m1"], ["--gimbal-azimuth", "30"], ["--wedge-tilt", "10"],
                                    ["--set", "speed_rpm=5000"], ["--plot-angle", "30"], ["--uff"],
                                    ["--plate-frf", "x.uff"]])
def test_single_cmg_options_with_a_cluster_are_refused(tmp_path, plate_path, capsys, option):
    """An option of the single CMG given with --cluster would be ignored: it stops the run naming it, exit 2,
    nothing written."""
    f = tmp_path / "c.toml"
    f.write_text(cluster_toml([cmg_entry(0)], envelope_angles=2, plate=str(plate_path)))
    out = tmp_path / "o"
    assert couple.main(["--cluster", str(f), "--out", str(out), "--quiet", *option]) == 2
    err = capsys.readouterr().err
    assert f"{option[0]}: for the single CMG" in err and "cluster file" in err and "Traceback" not in err, err
    assert not out.exists()


def test_cluster_results_take_the_compression_option(tmp_path, plate_path):
    """--compress gzip applies to the cluster's results.h5 too (the large transfers gzip-filtered, same values)."""
    f = tmp_path / "c.toml"
    f.write_text(cluster_toml([cmg_entry(0), cmg_entry(1)], envelope_angles=2, plate=str(plate_path)))
    runs = {}
    for c in ("none", "gzip"):
        assert couple.main(["--cluster", str(f), "--out", str(tmp_path / c), "--quiet", "--no-plots",
                            "--sweep", "3000:6000:3000", "--compress", c]) == 0
        with h5py.File(tmp_path / c / "results.h5") as h:
            runs[c] = (h["flexible/load_transfer"].compression, h["flexible/load_transfer"][()])
    assert runs["none"][0] is None and runs["gzip"][0] == "gzip"
    assert np.array_equal(runs["none"][1], runs["gzip"][1])

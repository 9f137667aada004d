"""couple and validate command lines: what they print, record and refuse."""

import csv
from pathlib import Path

import h5py
import numpy as np
import pytest

from fem.plate_file import read_plate
from pipelines import couple, validate
from pipelines.results_file import read_results

QUICK = ["--angles", "0,90", "--sweep", "0:6000:3000", "--quiet", "--no-plots"]


@pytest.fixture(scope="module")
def run_dir(coarse_plate_file, tmp_path_factory):
    out = tmp_path_factory.mktemp("cli")
    assert couple.main(["--plate", str(coarse_plate_file), "--out", str(out), *QUICK]) == 0
    return out


def test_csv_headers_carry_units_and_error_definitions(run_dir):
    with open(run_dir / "table5.csv") as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == ["component", "unit", "flexible_mean [unit]", "rigid_mean [unit]", "flexible_to_rigid [-]"]
    assert [r["unit"] for r in rows] == ["N", "N", "N", "N m", "N m", "N m"]
    with open(run_dir / "traditional_error.csv") as f:
        rows = list(csv.DictReader(f))
    keys = list(rows[0])
    assert keys[4] == "mean_error [%]: 100*(mean|a_trad|/mean|a_coupled|-1)"
    assert keys[5] == "max_error [%]: 100*max|a_trad-a_coupled|/max|a_coupled|"
    # the percentages follow the stated definitions
    res = read_results(run_dir / "results.h5")
    a_c = res.one("flexible/mount_accel_fundamental")
    a_t = res.one("traditional/mount_accel_fundamental")
    mean_err = 100 * (np.abs(a_t).mean(0) / np.abs(a_c).mean(0) - 1)
    max_err = 100 * np.abs(a_t - a_c).max(0) / np.abs(a_c).max(0)
    np.testing.assert_allclose([float(r[keys[4]]) for r in rows], mean_err, rtol=1e-12)
    np.testing.assert_allclose([float(r[keys[5]]) for r in rows], max_err, rtol=1e-12)


def test_command_line_attribute_is_what_was_typed(run_dir, coarse_plate_file):
    with h5py.File(run_dir / "results.h5") as f:
        cmd = f.attrs["command_line"]
    assert cmd == " ".join(["python -m pipelines.couple", "--plate", str(coarse_plate_file), "--out", str(run_dir),
                            *QUICK])


def test_plot_angle_must_be_an_analysed_angle(coarse_plate_file, tmp_path, capsys):
    rc = couple.main(["--plate", str(coarse_plate_file), "--out", str(tmp_path / "o"), *QUICK, "--plot-angle", "15"])
    assert rc == 2
    err = capsys.readouterr().err
    assert "--plot-angle 15" in err and "0, 90" in err
    assert not (tmp_path / "o").exists()
    assert couple.main(["--plate", str(coarse_plate_file), "--out", str(tmp_path / "o"), *QUICK,
                        "--plot-angle", "450"]) == 0  # 450 = 90 modulo 360


def test_zero_hz_message_only_when_the_grid_has_it(run_dir, coarse_plate_file, tmp_path, capsys):
    assert couple.main(["--plate", str(coarse_plate_file), "--out", str(tmp_path), *QUICK]) == 0
    out = capsys.readouterr().out
    assert "(0 Hz skipped)" in out  # the plate grid starts at 0 Hz
    with h5py.File(run_dir / "results.h5") as f:
        assert f.attrs["zero_hz"].startswith("0 Hz excluded")


def test_non_default_plate_file_is_used_with_its_differences_printed(coarse_plate_file, tmp_path, capsys,
                                                                     monkeypatch):
    """The same rule at the default path and at an explicit one: proceed, print how the configuration differs."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "plate.h5").write_bytes(Path(coarse_plate_file).read_bytes())  # coarse, not the defaults
    outs = []
    for extra in ([], ["--plate", "out/plate.h5"], ["--plate", str(tmp_path / "out" / "plate.h5")]):
        assert couple.main([*QUICK, "--out", "res", *extra]) == 0
        outs.append(capsys.readouterr().out)
    for out in outs:
        assert "non-default configuration" in out and "mesh.element_size = 0.1 (default" in out
        assert "frequency.step_hz = 5.0" in out
    with h5py.File(tmp_path / "res" / "results.h5") as f:
        assert "mesh.element_size" in f.attrs["plate_config_differences"]


def test_validate_takes_cmg_parameters_and_plate_from_results(coarse_plate_file, tmp_path):
    out = tmp_path / "r"
    assert couple.main(["--plate", str(coarse_plate_file), "--out", str(out), *QUICK,
                        "--set", "imbalance.static=2e-5"]) == 0
    res = read_results(out / "results.h5")
    args = validate.parse_args(["--results", str(out / "results.h5")])
    params = validate.validation_params(args, res)
    assert params.to_dict()["imbalance.static"] == 2e-5
    assert validate.plate_path(args, res) == Path(coarse_plate_file).resolve()
    plate = read_plate(validate.plate_path(args, res))
    validate.check_inputs(params, validate.plate_path(args, res), res, False, plate)  # consistent: no error
    args = validate.parse_args(["--results", str(out / "results.h5"), "--set", "imbalance.static=3e-5"])
    with pytest.raises(validate.InputMismatch, match="imbalance.static"):
        validate.check_inputs(validate.validation_params(args, res), validate.plate_path(args, res), res, False, plate)
    assert args.command_line.startswith("python -m pipelines.validate --results ")


def test_the_command_draws_in_forked_workers_and_matches_the_in_process_run(run_dir, coarse_plate_file, tmp_path):
    """``python -m pipelines.couple`` (figure workers forked before the analysis modules load, one OpenBLAS
    thread, figures fed as their data appears) writes every figure from worker processes, in a timeline whose
    analysis steps come in order, and results equal to the in-process, no-figure run."""
    import os
    import subprocess
    import sys

    from common.timeline import ENV, read

    root = Path(__file__).resolve().parents[1]
    log, out = tmp_path / "timeline.txt", tmp_path / "o"
    argv = ["--plate", str(coarse_plate_file), "--out", str(out), *[a for a in QUICK if a != "--no-plots"]]
    env = {**os.environ, "PYTHONPATH": str(root), ENV: str(log)}
    env.pop("OPENBLAS_NUM_THREADS", None)
    subprocess.run([sys.executable, "-m", "pipelines.couple", *argv], check=True, cwd=tmp_path, env=env,
                   stdout=subprocess.DEVNULL)
    events = read(log)
    main_pid = next(pid for _, pid, e in events if e == "couple: main")
    steps = [e for _, pid, e in events if pid == main_pid]
    assert steps == ["couple: import started", "couple: main", "couple: inputs read",
                     "couple: speed_sweep computed", "couple: fundamental computed", "couple: transfers computed",
                     "couple: coupled_modes computed", "couple: results.h5 written", "couple: figures written",
                     "couple: published"]
    pngs = sorted(p.name for p in out.glob("*.png"))
    assert len(pngs) == 5
    drawn = sorted(e.split()[1] for _, pid, e in events if e.endswith(" written") and e.startswith("figures:"))
    assert drawn == pngs and all(pid != main_pid for _, pid, e in events if e.startswith("figures:"))
    a, b = read_results(out / "results.h5"), read_results(run_dir / "results.h5")
    assert a.datasets.keys() == b.datasets.keys()
    for name in a.datasets:
        x, y = a.datasets[name], b.datasets[name]
        if y.dtype.kind in "USO":
            assert np.array_equal(x, y), name
            continue
        assert np.nanmax(np.abs(x - y)) <= 1e-12 * np.nanmax(np.abs(y)), name


def test_mount_choice_on_a_plate_with_several_mounts(tmp_path, capsys):
    """A plate with several mounts: without --mount the run stops naming them; --mount picks one."""
    from _cluster_plate import cluster_plate

    plate = str(cluster_plate()[1])
    assert couple.main(["--plate", plate, "--out", str(tmp_path / "a"), "--quiet", "--no-plots"]) == 2
    err = capsys.readouterr().err
    assert "--mount: the plate has 4 mounts (m1, m2, m3, m4)" in err and "Traceback" not in err
    assert not (tmp_path / "a").exists()
    assert couple.main(["--plate", plate, "--mount", "m9", "--out", str(tmp_path / "a"), "--quiet"]) == 2
    assert "--mount 'm9': not a mount of the plate (its mounts: m1, m2, m3, m4)" in capsys.readouterr().err


def test_gimbal_azimuth_of_one_cmg_against_the_direct_model():
    """One CMG with its gimbal axis turned (--gimbal-azimuth, --wedge-tilt: R_0 != I) on mount m2 of the
    four-mount plate: the fundamental loads against the directly assembled model (18-DOF CMG rotated by R_0
    on the plate impedance)."""
    from _cluster_plate import cluster_plate
    from analysis.model import Model
    from analysis.structure import Structure
    from test_cluster_coupling import direct_response, imbalance_force

    plate = str(cluster_plate()[1])
    args = couple.parse_args(["--plate", plate, "--mount", "m2", "--gimbal-azimuth", "30", "--wedge-tilt", "20",
                              "--angles", "0,70", "--sweep", "100:200:50", "--quiet"])
    res, _, _ = couple.run(args)
    model = couple.single_model(args, couple.load_params(args))
    assert model.mounts == [1] and not model.sources[0].upright
    W = model.sources[0].spin_rad_s
    for k, th in enumerate(np.deg2rad([0.0, 70.0])):
        m = Model(model.sources, Structure.from_plate(model.structure.fe))
        _, loads = direct_response(m, [th], [W / (2 * np.pi)], imbalance_force(m, [th], 0))
        got = res.one("flexible/reaction_load_fundamental")[k]
        assert np.abs(got - loads[0, 0]).max() < 1e-8 * np.abs(loads).max()
    assert res.attrs["mount"] == "m2"


@pytest.mark.parametrize("option, value", [("--gimbal-azimuth", "1e300"), ("--wedge-tilt", "95")])
def test_bad_orientation_is_refused(tmp_path, coarse_plate_file, capsys, option, value):
    assert couple.main(["--plate", str(coarse_plate_file), option, value, "--out", str(tmp_path / "o"),
                        "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {option}") and not (tmp_path / "o").exists()

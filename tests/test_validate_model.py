"""The Exudyn multibody model against the independent frequency-domain reference (short runs,
coarse plate), the joint-reaction convention, and the validate pipeline end to end."""

import csv

import h5py
import numpy as np
import pytest

exudyn = pytest.importorskip(
    "exudyn", reason="Exudyn is not installed (pip install -e .[validate]): multibody validation tests skipped"
)

import cmg  # noqa: E402
from fem.plate_file import read_plate  # noqa: E402
from pipelines import couple, validate  # noqa: E402
from pipelines.multibody.model import JOINT_TORQUE_SIGNS, IntegrationSettings  # noqa: E402
from pipelines.multibody.plate_body import plate_superelement  # noqa: E402
from cmg.mounted import frequency_domain_reference  # noqa: E402
from pipelines.multibody.runner import run_angle  # noqa: E402

SHORT = IntegrationSettings(step_s=2.0**-13, duration_s=1.0, settle_s=0.25)


@pytest.fixture(scope="module")
def plate_file(coarse_plate_file):
    return coarse_plate_file


@pytest.fixture(scope="module")
def short_runs(plate_file):
    """theta = 0 (symmetric attitude, rotation vectors at the identity) and 250 deg."""
    p = cmg.CMGParams.default()
    plate = read_plate(plate_file)
    w = p.spin_rad_s
    se = plate_superelement(plate, w)
    theta = [0.0, 250.0]
    runs = [run_angle(p, t, se, SHORT) for t in theta]
    ref = frequency_domain_reference(p, np.deg2rad(theta), plate.receptance([w / (2 * np.pi)])[0, :6, :6])
    return runs, ref


def rel(mb, ref):
    """Error of each component relative to the largest of its group (forces/moments, a/alpha)."""
    scale = np.r_[np.repeat(np.abs(ref[:3]).max(), 3), np.repeat(np.abs(ref[3:]).max(), 3)]
    return np.abs(mb - ref) / scale


def test_flexible_plate_within_two_percent(short_runs):
    runs, ref = short_runs
    for k, r in enumerate(runs):
        for mb, dsm in ((r.flexible_load, ref.flexible_load[k]), (r.flexible_accel, ref.flexible_accel[k])):
            big = np.abs(dsm) >= 0.01 * np.r_[[np.abs(dsm[:3]).max()] * 3, [np.abs(dsm[3:]).max()] * 3]
            err = np.abs(mb - dsm) / np.abs(dsm)
            assert np.all(err[big] < 0.02), (r.theta_deg, err)
            assert np.all(rel(mb, dsm) < 0.02)


def test_rigid_base_blocked_loads(short_runs):
    runs, ref = short_runs
    for k, r in enumerate(runs):
        # 2^-13 s steps: the O(h^2) error is ~1e-4; theta = 0 once showed a 1 kHz chatter (rotation
        # vectors at the identity) worth 2-7e-4 on Mx: keep it out
        assert np.all(rel(r.rigid_load, ref.rigid_load[k]) < 3e-4), (r.theta_deg, rel(r.rigid_load, ref.rigid_load[k]))


def test_internal_consistency(short_runs):
    runs, _ = short_runs
    for r in runs:
        assert r.record.exact_bin and r.record.n_periods == 75
        assert r.spin_deviation < 1e-6  # free spin stays at W
        # joint reaction (with the Exudyn torque-sign convention) = load from the superelement equations
        assert np.abs(r.flexible_load - r.flexible_plate_load).max() < 1e-6 * np.abs(r.flexible_plate_load).max()


def test_joint_reaction_convention():
    """A body held by the rigid generic joint at its base under a known static load."""
    exu, it = exudyn, exudyn.itemInterface
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    ground = mbs.AddObject(it.ObjectGround())
    node = mbs.AddNode(it.NodeRigidBodyRxyz(referenceCoordinates=[0, 0, 0.15, 0, 0, 0]))
    body = mbs.AddObject(it.ObjectRigidBody(mass=1.0, inertia=[1, 1, 1, 0, 0, 0], nodeNumber=node))
    m0 = mbs.AddMarker(it.MarkerBodyRigid(bodyNumber=ground, localPosition=[0, 0, 0]))
    m1 = mbs.AddMarker(it.MarkerBodyRigid(bodyNumber=body, localPosition=[0, 0, -0.15]))
    joint = mbs.AddObject(it.ObjectJointGeneric(markerNumbers=[m0, m1]))
    mc = mbs.AddMarker(it.MarkerBodyRigid(bodyNumber=body, localPosition=[0, 0, 0]))
    f, m = np.array([1.0, 2.0, 3.0]), np.array([0.1, 0.2, 0.3])
    mbs.AddLoad(it.LoadForceVector(markerNumber=mc, loadVector=list(f)))
    mbs.AddLoad(it.LoadTorqueVector(markerNumber=mc, loadVector=list(m)))
    s = [mbs.AddSensor(it.SensorObject(objectNumber=joint, outputVariableType=ov, storeInternal=True,
                                       writeToFile=False))
         for ov in (exu.OutputVariableType.ForceLocal, exu.OutputVariableType.TorqueLocal)]
    mbs.Assemble()
    ss = exu.SimulationSettings()
    ss.solution.file.write = False
    ss.timeIntegration.numberOfSteps, ss.timeIntegration.endTime = 4, 0.004
    mbs.SolveDynamic(ss)
    force = mbs.GetSensorStoredData(s[0])[-1, 1:]
    torque = mbs.GetSensorStoredData(s[1])[-1, 1:] * JOINT_TORQUE_SIGNS
    assert np.allclose(force, f, atol=1e-9)  # load on the base (marker 0 side)
    assert np.allclose(torque, m + np.cross([0, 0, 0.15], f), atol=1e-9)  # moment about the joint point


@pytest.fixture(scope="module")
def results_file(plate_file, tmp_path_factory):
    out = tmp_path_factory.mktemp("validate_couple")
    assert couple.main(["--plate", str(plate_file), "--out", str(out), "--angles", "0,30,250",
                        "--sweep", "0:200:100", "--no-plots", "--quiet", "--allow-stale"]) == 0
    return out / "results.h5"


def test_pipeline_end_to_end(plate_file, results_file, tmp_path, capsys):
    out = tmp_path / "val"
    code = validate.main(["--plate", str(plate_file), "--results", str(results_file), "--out", str(out),
                          "--angles", "30", "--duration", "0.5", "--settle", "0.125", "--step", str(2.0**-13),
                          "--jobs", "1", "--quiet"])
    text = capsys.readouterr().out
    assert code == 0, text
    assert "Table 6" in text and "wall time" in text and "PASS" in text
    with h5py.File(out / "validation.h5", "r") as f:
        assert f.attrs["schema"] == "cmgplate.validation"
        assert f.attrs["software_version"] and "hann2" in f.attrs["settings"]
        assert list(f["gimbal_angle"][()]) == [30.0]
        for key in ("flexible/reaction_load", "flexible/mount_accel", "rigid/reaction_load"):
            for name in ("multibody", "dsm", "complex_error", "amplitude_error", "group_error", "significant"):
                assert f[f"{key}/{name}"].shape == (1, 6)
            assert f[f"{key}/dsm"].dtype == np.complex128
        assert f["diagnostics/spin_rate_deviation"].shape == (1,)
    with open(out / "validation.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    assert len(rows) == 1 + 3 * 6 and rows[0][:3] == ["case", "gimbal_angle_deg", "component"]
    assert (out / "fig16_mount_accel_validation.png").stat().st_size > 10_000
    assert (out / "validation_loads.png").is_file()


@pytest.mark.parametrize("extra, message", [
    (["--angles", "45"], "not in the results file"),
    (["--set", "flywheel.mass=5.5"], "CMG parameters differ"),
    (["--set", "speed_rpm=5000"], "speed_rpm"),
    (["--set", "nonsense=1"], "unknown CMG parameter"),
    (["--step", "0.0001"], "integer number of times"),
    (["--duration", "1", "--settle", "2"], "settle time"),
    (["--duration", "0.5", "--settle", "0.49"], "record too short"),
])
def test_bad_input(plate_file, results_file, tmp_path, capsys, extra, message):
    code = validate.main(["--plate", str(plate_file), "--results", str(results_file), "--out", str(tmp_path),
                          "--quiet"] + extra)
    assert code == 2
    assert message in capsys.readouterr().err


def test_missing_files(plate_file, tmp_path, capsys):
    assert validate.main(["--plate", str(plate_file), "--results", str(tmp_path / "none.h5"), "--quiet"]) == 2
    assert "python -m pipelines.couple" in capsys.readouterr().err


def test_cluster_results_are_refused_naming_the_one_cmg_run(tmp_path, capsys):
    """A results file of a cluster run (same layout, N CMGs) is refused with exit 2 before any multibody run."""
    import numpy as np

    from pipelines.results_file import CoupleResults, write_results

    d = {"gimbal_angle_deg": np.array([0.0]), "cmg/name": np.array(["cmg1", "cmg2"]),
         "cmg/speed_rpm": np.array([6000.0, 6000.0])}
    write_results(tmp_path / "results.h5", CoupleResults(d, {}))
    assert validate.main(["--results", str(tmp_path / "results.h5"), "--out", str(tmp_path / "v"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "holds 2 CMGs (a cluster run)" in err and "Traceback" not in err
    assert not (tmp_path / "v").exists()

"""The coupled analysis against independently assembled models and physical limits."""

from pathlib import Path

import h5py
import numpy as np
import pytest

import cmg
from analysis import structure
from fem.plate_file import read_plate
from pipelines import couple
from pipelines.cmg_plate import drop_zero, harmonic_response, transfers
from cmg.mounted import assembled_response

THETA = np.deg2rad([0.0, 30.0, 135.0, 250.0])


@pytest.fixture(scope="module")
def plate_file(coarse_plate_file):
    return coarse_plate_file


@pytest.fixture(scope="module")
def plate(plate_file):
    return read_plate(plate_file)


def relerr(a, b):
    return np.abs(a - b).max() / np.abs(b).max()


def test_fbs_equals_assembled_model_at_fundamental(plate):
    p = cmg.CMGParams.default()
    W = p.spin_rad_s
    Hp = plate.receptance([W / (2 * np.pi)])
    fbs = harmonic_response(p, THETA, np.array([W]), Hp)
    ref_l, ref_a = assembled_response(p, THETA, [W / (2 * np.pi)], Hp, cmg.imbalance_load(p)[:, None])
    e_l = relerr(fbs.flexible_load[:, 0], ref_l[:, 0, :, 0])
    e_a = relerr(fbs.flexible_accel[:, 0], ref_a[:, 0, :, 0])
    print(f"\nFBS vs assembled at the fundamental: loads {e_l:.1e}, accelerations {e_a:.1e}")
    assert e_l < 1e-8 and e_a < 1e-8


def test_fbs_transfers_equal_assembled_model_at_spot_frequencies(plate):
    p = cmg.CMGParams.default()
    f = np.array([0.0625, 17.0, 41.3, 83.0, 100.0, 212.5, 300.0])
    Hp = plate.receptance(f)
    tr = transfers(p, THETA, f, Hp)
    ref_l, ref_a = assembled_response(p, THETA, f, Hp, np.eye(6))
    # per frequency, relative to the largest entry at that frequency
    el = max(relerr(tr.flexible_load[:, k], ref_l[:, k]) for k in range(len(f)))
    ea = max(relerr(tr.flexible_accel[:, k], ref_a[:, k]) for k in range(len(f)))
    print(f"FBS vs assembled transfers at spot frequencies: loads {el:.1e}, accelerations {ea:.1e}")
    assert el < 1e-8 and ea < 1e-8


def test_rigid_base_equals_cmg_blocked_loads(plate):
    p = cmg.CMGParams.default()
    W = p.spin_rad_s
    fbs = harmonic_response(p, THETA, np.array([W]), plate.receptance([W / (2 * np.pi)]))
    ref = cmg.blocked_loads(p, THETA)
    assert relerr(fbs.rigid_load[:, 0], ref) < 1e-10
    f = np.array([10.0, 100.0, 250.0])
    tr = transfers(p, THETA, f, plate.receptance(f))
    ref_t = cmg.blocked_load_transfer(p, THETA, 2 * np.pi * f)
    assert relerr(tr.rigid_load, ref_t) < 1e-10


def _amplitudes_vs_angle(params, plate):
    theta = np.deg2rad(np.arange(0.0, 360.0, 30.0))
    W = params.spin_rad_s
    return harmonic_response(params, theta, np.array([W]), plate.receptance([W / (2 * np.pi)]))


def test_rigid_base_symmetries(plate):
    p = cmg.CMGParams.default()
    static_only = p.with_overrides({"imbalance.dynamic": 0.0})
    r = np.abs(_amplitudes_vs_angle(static_only, plate).rigid_load[:, 0])
    for j in (1, 3):  # Fy, Mx constant
        assert np.ptp(r[:, j]) / r[:, j].mean() < 1e-6
    angles = np.arange(0, 360, 30)
    for j in (0, 2, 4):  # Fx, Fz, My: extremes at multiples of 90 deg
        assert angles[np.argmax(r[:, j])] % 90 == 0
        assert angles[np.argmin(r[:, j])] % 90 == 0
    d = np.abs(_amplitudes_vs_angle(p, plate).rigid_load[:, 0])
    assert np.ptp(d[:, 1]) / d[:, 1].mean() < 1e-6  # Fy constant with the defaults
    mx = d[:, 3]
    print("defaults, rigid Mx over theta: mean", mx.mean(), "max deviation", np.abs(mx / mx.mean() - 1).max())
    assert np.abs(mx / mx.mean() - 1).max() < 0.12
    f = np.abs(_amplitudes_vs_angle(p, plate).flexible_load[:, 0])
    assert np.all(np.ptp(f, axis=0) / f.mean(axis=0) > 0.05)  # on the flexible plate all six vary


def test_very_stiff_plate_gives_rigid_base_loads(plate):
    p = cmg.CMGParams.default()
    W = p.spin_rad_s
    stiff = 1e-6 * plate.receptance([W / (2 * np.pi)])
    res = harmonic_response(p, THETA, np.array([W]), stiff)
    err = np.abs(res.flexible_load - res.rigid_load).max() / np.abs(res.rigid_load).max()
    print(f"stiff plate (receptance x 1e-6) vs rigid base: {err:.1e}")
    assert err < 1e-3


def test_power_into_damped_plate_is_non_negative(plate):
    p = cmg.CMGParams.default()
    res = _amplitudes_vs_angle(p, plate)
    power = res.power_into_plate()
    print("power into the plate [W]:", power.ravel())
    assert np.all(power >= 0)
    # also along the speed sweep
    rpm = np.linspace(100, 10000, 199)
    sweep = harmonic_response(p, np.deg2rad([0.0, 60.0]), rpm * np.pi / 30, plate.receptance(rpm / 60))
    assert np.all(sweep.power_into_plate() >= -1e-12 * np.abs(sweep.power_into_plate()).max())


def test_traditional_method_is_blocked_load_on_bare_plate(plate):
    p = cmg.CMGParams.default()
    W = p.spin_rad_s
    Hp = plate.receptance([W / (2 * np.pi)])
    res = harmonic_response(p, THETA, np.array([W]), Hp)
    ref = -(W**2) * np.einsum("ij,tj->ti", Hp[0], cmg.blocked_loads(p, THETA))
    assert relerr(res.traditional_accel[:, 0], ref) < 1e-12


def test_zero_hz_is_skipped_not_nan():
    f = drop_zero(np.array([0.0, 0.5, 1.0]))
    assert f.tolist() == [0.5, 1.0]
    with pytest.raises(ValueError):
        cmg.flywheel_gimbal_receptance(cmg.CMGParams.default(), np.array([0.0]))


def test_pipeline_end_to_end(plate_file, tmp_path):
    out = tmp_path / "res"
    rc = couple.main(["--plate", str(plate_file), "--out", str(out), "--angles", "0,90,200", "--sweep", "0:10000:500",
                      "--uff", "--quiet"])
    assert rc == 0
    with h5py.File(out / "results.h5") as f:
        T, F, S = 3, len(f["frequency"]), len(f["speed_sweep/speed"])
        assert f["frequency"][0] > 0 and S == 20
        assert f.attrs["schema"] == "cmgplate.results" and list(f["cmgs/speed_rpm"][()]) == [6000.0]
        assert "plate_file_sha256" in f.attrs and "cmg_parameters_toml" in f.attrs
        shapes = {  # one CMG: the cmg and source dimensions have length 1
            "gimbal_angle": (T,), "cmg": (1,), "flexible/reaction_load_fundamental": (T, 1, 6, 1),
            "rigid/reaction_load_fundamental": (T, 1, 6),
            "flexible/mount_accel_fundamental": (T, 1, 6, 1), "traditional/mount_accel_fundamental": (T, 1, 6, 1),
            "flexible/load_transfer": (T, F, 1, 6, 1, 6), "flexible/accel_transfer": (T, F, 1, 6, 1, 6),
            "rigid/load_transfer": (T, F, 1, 6, 6),
            "speed_sweep/speed": (S,), "speed_sweep/flexible_load": (T, S, 1, 6, 1),
            "speed_sweep/rigid_load": (T, S, 1, 6), "speed_sweep/flexible_accel": (T, S, 1, 6, 1),
        }
        for name, shape in shapes.items():
            assert f[name].shape == shape, name
        assert f["flexible/load_transfer"].dtype == np.complex128
        # the fundamental equals the transfer at 100 Hz times the imbalance load (100 Hz is on the 5 Hz grid)
        k = int(np.argmin(np.abs(f["frequency"][()] - 100.0)))
        imb = cmg.imbalance_load(cmg.CMGParams.default())
        np.testing.assert_allclose(f["flexible/load_transfer"][:, k, 0, :, 0] @ imb,
                                   f["flexible/reaction_load_fundamental"][:, 0, :, 0], rtol=1e-6, atol=1e-9)
    for name in ("table5.csv", "traditional_error.csv", "fig15_reaction_loads.png", "mount_accel_vs_angle.png",
                 "load_transfer_theta0.png", "accel_transfer_theta0.png", "speed_sweep_theta0.png"):
        assert (out / name).stat().st_size > 100, name
    import pyuff

    with h5py.File(out / "results.h5") as f:
        ref = {"flexible_load": f["flexible/load_transfer"][0, :, 0, :, 0],
               "flexible_accel": f["flexible/accel_transfer"][0, :, 0, :, 0],
               "rigid_load": f["rigid/load_transfer"][0, :, 0]}
    keys = set()
    for case, (family, H) in enumerate(ref.items(), start=1):
        sets = pyuff.UFF(str(out / f"transfers_theta0_{family}.uff")).read_sets()
        assert len(sets) == 37 and sets[0]["type"] == 164 and sets[1]["type"] == 58
        for s in sets[1:]:
            assert s["load_case_id"] == case and s["abscissa_spacing"] == 1 and "gimbal frame g" in s["id4"]
            keys.add((s["rsp_node"], s["rsp_dir"], s["ref_node"], s["ref_dir"], s["load_case_id"]))
            h = H[:, s["rsp_dir"] - 1, s["ref_dir"] - 1]
            assert np.abs(s["data"] - h).max() <= 1e-11 * max(np.abs(H).max(), 1e-300)
    assert len(keys) == 108  # distinct keys across the three families


def test_missing_and_stale_plate_file(tmp_path, plate_file, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert couple.main(["--quiet"]) == 2
    assert "python -m pipelines.build_plate" in capsys.readouterr().err
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "plate.h5").write_bytes(Path(plate_file).read_bytes())
    monkeypatch.setattr(structure, "software_version", lambda: "99.0")  # the file was built by another version
    assert couple.main(["--quiet", "--no-plots", "--angles", "0", "--sweep", "0:1000:500"]) == 2
    err = capsys.readouterr().err
    assert "stale" in err and "build_plate" in err and "this is 99.0" in err
    assert not (tmp_path / "out" / "results.h5").exists()
    assert couple.main(["--quiet", "--no-plots", "--angles", "0", "--sweep", "0:1000:500", "--allow-stale"]) == 0


@pytest.mark.parametrize("args, match", [
    (["--set", "flywheel.mas=5"], "flywheel.mas"),
    (["--set", "flywheel.mass=-1"], "flywheel.mass"),
    (["--angles", "ten"], "--angles"),
    (["--sweep", "100:0:10"], "--sweep"),
])
def test_bad_input(plate_file, tmp_path, capsys, args, match):
    rc = couple.main(["--plate", str(plate_file), "--out", str(tmp_path / "o"), "--quiet", *args])
    assert rc == 2
    assert match in capsys.readouterr().err
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())


def test_coupled_modes_are_the_peaks_of_the_fbs_transfer(plate):
    """Undamped CMG + plate: the Craig-Bampton eigenvalue model and the FBS (modal plate receptance)
    are independent routes; each natural frequency is where the FBS transfer peaks."""
    from dataclasses import replace

    from fem.frf import Damping
    from pipelines.cmg_plate import coupled_modes

    p = cmg.CMGParams.default().with_overrides({"damping_beta": 0.0})
    undamped = replace(plate, damping=Damping("modal_ratio", 0.0))
    th = np.deg2rad([0.0, 60.0])
    modes = coupled_modes(p, th, undamped, f_max_hz=250.0)
    fn = modes.natural_frequency_hz
    print("coupled natural frequencies [Hz]:", fn.round(3))
    assert np.all(np.nan_to_num(modes.damping_ratio) < 1e-9)
    for t in range(len(th)):
        for f0 in fn[t][np.isfinite(fn[t])]:
            f = f0 * (1 + np.linspace(-3e-3, 3e-3, 600))  # no sample at f0: the undamped system is singular there
            tr = transfers(p, th[t:t + 1], f, undamped.receptance(f))
            mag = np.abs(tr.flexible_load[0]).max(axis=(1, 2))
            assert abs(f[np.argmax(mag)] / f0 - 1) < 2e-5, (t, f0)
            assert mag.max() > 100 * min(mag[0], mag[-1])

"""``python -m pipelines.couple --isolator``: results.h5 against the direct assembly of CMG + isolator + plate."""

import h5py
import numpy as np
import pytest

import cmg
from fem.plate_file import read_plate
from isolators.file import load_isolator
from pipelines.couple import main
from test_isolation_cmg import _direct

PARAMS = cmg.CMGParams.default()
ISO_TOML = ('kind = "hexapod"\noffset = [0.0, 0.0, 0.06]\nplatform_mass = 0.6\nplatform_inertia = [1.5e-3, 1.5e-3, 2.5e-3]\n'
            '[hexapod]\nbase_radius = 0.12\ntop_radius = 0.09\nheight = 0.06\n'
            '[strut]\nmodel = "zener"\nk_series = 1.2e5\nk_parallel = 4.0e4\nc = 250.0\n')


@pytest.fixture(scope="module")
def isolated_run(coarse_plate_file, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("couple_iso")
    iso_file = tmp / "iso.toml"
    iso_file.write_text(ISO_TOML)
    out = tmp / "out"
    assert main(["--plate", str(coarse_plate_file), "--isolator", str(iso_file), "--angles", "0,135",
                 "--sweep", "3000:6000:1500", "--no-plots", "--quiet", "--out", str(out)]) == 0
    return iso_file, out / "results.h5"


def test_couple_isolator_equals_the_direct_assembly(coarse_plate_file, isolated_run, capsys):
    iso_file, results = isolated_run
    iso = load_isolator(iso_file)
    plate = read_plate(coarse_plate_file)
    with h5py.File(results) as f:
        freq = f["frequency"][()]
        theta = np.deg2rad(f["gimbal_angle"][()])
        got = {k: f[k][()] for k in ("flexible/reaction_load_fundamental", "rigid/reaction_load_fundamental",
                                     "flexible/mount_accel_fundamental", "flexible/load_transfer",
                                     "flexible/accel_transfer", "rigid/load_transfer")}
        attrs = dict(f.attrs)
        assert np.isfinite(f["flexible/natural_frequency_hz"][()][:, 0]).all()  # the isolated modes (next test)
    f1 = np.array([PARAMS.spin_rad_s / (2 * np.pi)])
    force = cmg.imbalance_load(PARAMS, PARAMS.spin_rad_s)
    load1, acc1 = _direct(PARAMS, iso, theta, f1, plate.receptance(f1)[:, :6, :6])
    rigid1, _ = _direct(PARAMS, iso, theta, f1, None)
    load, acc = _direct(PARAMS, iso, theta, freq, plate.receptance(freq)[:, :6, :6])
    rigid, _ = _direct(PARAMS, iso, theta, freq, None)
    pairs = {"flexible/reaction_load_fundamental": load1[:, 0] @ force, "rigid/reaction_load_fundamental": rigid1[:, 0] @ force,
             "flexible/mount_accel_fundamental": acc1[:, 0] @ force, "flexible/load_transfer": load,
             "flexible/accel_transfer": acc, "rigid/load_transfer": rigid}
    for key, ref in pairs.items():
        err = np.abs(got[key].reshape(ref.shape) - ref).max() / np.abs(ref).max()
        assert err <= 1e-10, (key, err)
    assert attrs["isolator_toml"] == ISO_TOML
    import hashlib
    assert attrs["isolator_sha256"] == hashlib.sha256(ISO_TOML.encode()).hexdigest()
    assert attrs["isolator_file"] == str(iso_file.resolve())


@pytest.mark.parametrize("text, extra, match", [
    ('kind = "spring"\n', [], r"--isolator: .*kind"),
    (None, [], r"--isolator: cannot read"),
    (ISO_TOML, ["--cluster", "c.toml"], r"--isolator is for the single CMG"),
])
def test_couple_isolator_bad_input_exits_2(coarse_plate_file, tmp_path, capsys, text, extra, match):
    import re

    iso_file = tmp_path / "iso.toml"
    if text is not None:
        iso_file.write_text(text)
    out = tmp_path / "out"
    assert main(["--plate", str(coarse_plate_file), "--isolator", str(iso_file), "--no-plots", "--quiet",
                 "--out", str(out), *extra]) == 2
    assert re.search(match, capsys.readouterr().err)
    assert not out.exists() or not any(out.iterdir())


def test_couple_isolator_on_a_plate_frf_equals_the_fe_plate(coarse_plate_file, tmp_path):
    """--plate-frf with --isolator: the isolator on the measured mount receptance (here the coarse plate's own
    FRF written as UFF 58) gives the FE plate's isolated results."""
    from pipelines import couple, uff

    plate = read_plate(coarse_plate_file)
    frf = uff.write_uff(tmp_path / "p.uff", uff.plate_frf_records(plate.frequency_hz, plate.H[:, :6, :6], "coarse"))
    (tmp_path / "iso.toml").write_text(ISO_TOML)
    common = ["--isolator", str(tmp_path / "iso.toml"), "--angles", "0,135", "--sweep", "3000:6000:1500", "--quiet"]
    fe, _, _ = couple.run(couple.parse_args(["--plate", str(coarse_plate_file), *common]))
    mf, _, _ = couple.run(couple.parse_args(["--plate-frf", str(frf), *common]))
    for name, ref in fe.datasets.items():
        if name in ("flexible/natural_frequency_hz", "flexible/damping_ratio"):
            assert name not in mf.datasets  # the coupled modes need the Craig-Bampton plate
            continue
        if ref.dtype.kind in "USO" or name.startswith("cmg/"):  # the CMG table: the same CMG, names and angles
            np.testing.assert_array_equal(mf.datasets[name], ref)
            continue
        assert np.abs(mf.datasets[name] - ref).max() <= 1e-10 * np.abs(ref).max(), name


@pytest.mark.parametrize("azimuth_deg, tilt_deg", [(90.0, 0.0), (30.0, 20.0)])
def test_isolated_coupled_modes_sit_at_the_fbs_resonances(coarse_plate_file, azimuth_deg, tilt_deg):
    """The Craig-Bampton modal assembly with the isolator (analysis.modes) against the FBS route: every coupled
    mode apart from its neighbours (> 5 %) is a peak of the isolated load transfer (plate receptance through the
    isolator: pipelines.isolation.isolated_transfers for the upright CMG, analysis.isolation.couple_isolated for
    one turned and tilted on its mount, R0 != I), found by zooming in. Viscous struts: the modal assembly's
    isolator is exact at every frequency."""
    from analysis.isolation import couple_isolated
    from analysis.modes import coupled_modes
    from analysis.sources import CMGSource, mounting_rotation
    from isolators import Hexapod, Isolator, Viscous
    from pipelines.isolation import isolated_transfers

    plate = read_plate(coarse_plate_file)
    iso = Isolator.from_hexapod(Hexapod.symmetric(0.12, 0.09, 0.06, Viscous(4.0e5, 20.0)), offset=np.array([0.0, 0.0, 0.06]),
                                platform_mass=np.diag([0.6, 0.6, 0.6, 1.5e-3, 1.5e-3, 2.5e-3]))
    theta = 0.3
    R0 = mounting_rotation(np.deg2rad(azimuth_deg), np.deg2rad(tilt_deg))
    src = CMGSource("c", "mount", PARAMS, R0)
    modes = coupled_modes([src], [0], np.array([[theta]]), plate, 280.0, isolators=[iso])
    bolted = coupled_modes([src], [0], np.array([[theta]]), plate, 280.0)
    fn, zeta = modes.natural_frequency_hz[0], modes.damping_ratio[0]
    fn, zeta = fn[np.isfinite(fn)], zeta[np.isfinite(fn)]
    assert abs(fn[0] / np.nanmin(bolted.natural_frequency_hz) - 1) > 0.1  # the isolator moves the modes

    def magnitude(f):
        if src.upright:
            t = isolated_transfers(PARAMS, np.array([theta]), f, plate.receptance(f)[:, :6, :6], iso)
            return np.abs(t.flexible_load[0]).sum(axis=(1, 2))
        t = couple_isolated([src], [iso], np.array([[theta]]), f, [src.spin_rad_s], plate.receptance(f)[:, :6, :6])
        return np.abs(t.mount_load[0]).sum(axis=(1, 2, 3, 4))

    checked = 0
    for j, (f0, z) in enumerate(zip(fn, zeta)):
        gap = min(abs(np.delete(fn, j) / f0 - 1))
        if gap < 0.05:
            continue
        lo, hi = f0 * (1 - 5 * z), f0 * (1 + 5 * z)
        for _ in range(4):  # each pass narrows the bracket 50x
            f = np.linspace(lo, hi, 201)
            i = int(np.argmax(magnitude(f)))
            assert 0 < i < f.size - 1, f"no resonance peak near {f0:.3f} Hz"
            lo, hi = f[i - 2], f[i + 2]
        # measured: <= 5e-6 for zeta < 0.5 %, <= 1.8e-3 for the plate-dominated modes (zeta ~ 1-1.5 %)
        assert abs(f[i] / f0 - 1) <= (2e-5 if z < 5e-3 else 2.5e-3), (f0, z, f[i])
        checked += 1
    assert checked >= 5


def test_study_case_on_the_isolator_reproduces_couple_isolator(coarse_plate_file, isolated_run):
    """A study case with study.isolator_file gives the couple step's isolated fundamentals and coupled modes."""
    from pipelines.study.case import analyse

    iso_file, results = isolated_run
    case = {"case_id": 0, "cmg": {}, "cmg_file": None, "analysis": {}, "angles_deg": [0.0, 135.0],
            "outputs": ["fundamental_loads", "mount_accel", "natural_frequencies"],
            "isolator_file": str(iso_file), "isolator": {}}
    out = analyse(case, str(coarse_plate_file))
    with h5py.File(results) as f:
        pairs = {"load_flexible": f["flexible/reaction_load_fundamental"][()][:, 0, :, 0],  # one cmg, one source
                 "load_rigid": f["rigid/reaction_load_fundamental"][()][:, 0],
                 "accel_flexible": f["flexible/mount_accel_fundamental"][()][:, 0, :, 0],
                 "accel_traditional": f["traditional/mount_accel_fundamental"][()][:, 0, :, 0],
                 "natural_frequency_hz": f["flexible/natural_frequency_hz"][()]}
    for name, ref in pairs.items():
        np.testing.assert_allclose(out[name], ref, rtol=1e-10, atol=1e-12 * np.nanmax(np.abs(ref)), err_msg=name)

"""UFF 58 both ways: the record text against the format, pyuff reading our files, the FE plate through a
UFF file coupled to the same result as from the plate file, unit conversions, import errors, and a noisy
"measured" FRF giving Table 5 within the scatter predicted by linear error propagation."""

import csv
import re

import numpy as np
import pytest

import cmg
from fem.plate_file import read_plate
from pipelines import couple, uff
from pipelines.cmg_plate import harmonic_response

pyuff = pytest.importorskip("pyuff", reason="pyuff is not installed (pip install -e .[uff])")

FE_ARGS = ["--angles", "0,30,120,250", "--sweep", "300:9000:300", "--quiet", "--no-plots"]


@pytest.fixture(scope="module")
def plate(coarse_plate_file):
    return read_plate(coarse_plate_file)


@pytest.fixture(scope="module")
def plate_uff(plate, tmp_path_factory):
    path = tmp_path_factory.mktemp("uff") / "plate_frf.uff"
    uff.write_uff(path, uff.plate_frf_records(plate.frequency_hz, plate.H[:, :6, :6], "coarse plate"))
    return path


def _records(text: str) -> list[list[str]]:
    """Blocks between '    -1' delimiter lines."""
    blocks, cur, inside = [], [], False
    for line in text.splitlines():
        if line == "    -1":
            if inside:
                blocks.append(cur)
                cur = []
            inside = not inside
        elif inside:
            cur.append(line)
    return blocks


def test_record_text_follows_the_uff58_layout(plate, plate_uff):
    """Parse the text by the UFF column layout (no pyuff, no code of the writer) and compare with the FE FRF."""
    blocks = _records(plate_uff.read_text())
    assert blocks[0][0] == "   164" and len(blocks) == 37
    code, desc = int(blocks[0][1][:10]), blocks[0][1][10:30]
    factors = [float(v.replace("D", "E")) for v in re.findall(r"\S+", blocks[0][2])]
    assert code == 1 and desc.startswith("SI") and factors == [1.0, 1.0, 1.0]
    H = plate.H[:, :6, :6]
    f = plate.frequency_hz
    seen = set()
    for b in blocks[1:]:
        assert b[0] == "    58"
        r6 = b[6]  # I5,I10,I5,I10,1X,10A1,I10,I4,1X,10A1,I10,I4
        func, case = int(r6[0:5]), int(r6[20:30])
        rnode, rdir, qnode, qdir = int(r6[41:51]), int(r6[51:55]), int(r6[66:76]), int(r6[76:80])
        assert (func, case, rnode, qnode) == (4, 1, 1, 1) and r6[31:41].strip() == "mount"
        seen.add((rdir, qdir))
        r7 = b[7]  # 3I10,3E13.5
        assert int(r7[0:10]) == 6 and int(r7[10:20]) == f.size and int(r7[20:30]) == 1  # complex double, even
        assert float(r7[30:43]) == f[0] and float(r7[43:56]) == f[1] - f[0]
        # I10,3I5,2(1X,20A1): specific type, length/force/temperature exponents, label, units
        ab, num, den = b[8], b[9], b[10]
        assert int(ab[:10]) == 18 and ab[42:62].strip() == "Hz"
        rot_out, rot_in = rdir > 3, qdir > 3
        assert (int(num[:10]), int(num[10:15]), int(num[15:20])) == (8, 0 if rot_out else 1, 0)
        assert num[42:62].strip() == ("rad" if rot_out else "m")
        assert (int(den[:10]), int(den[10:15]), int(den[15:20])) == (13, 1 if rot_in else 0, 1)
        assert den[42:62].strip() == ("N m" if rot_in else "N")
        assert "UX UY UZ RX RY RZ".split()[rdir - 1] in b[1] and "plate axes" in b[4]
        vals = np.array([float(line[20 * k:20 * k + 20]) for line in b[12:] for k in range(len(line) // 20)])
        data = vals[0::2] + 1j * vals[1::2]  # 4E20.12: Re, Im pairs
        assert np.max(np.abs(data - H[:, rdir - 1, qdir - 1])) <= 1e-11 * np.abs(H[:, rdir - 1, qdir - 1]).max()
    assert seen == {(i, j) for i in range(1, 7) for j in range(1, 7)}


def test_pyuff_reads_our_records(plate, plate_uff):
    sets = pyuff.UFF(str(plate_uff)).read_sets()
    assert sets[0]["type"] == 164 and sets[0]["length"] == 1.0
    r = sets[1 + 6 * 2 + 3]  # UZ / RX
    assert r["type"] == 58 and r["func_type"] == 4 and r["abscissa_spacing"] == 1 and r["ord_data_type"] == 6
    assert (r["rsp_dir"], r["ref_dir"]) == (3, 4)
    assert r["ordinate_spec_data_type"] == 8 and r["orddenom_spec_data_type"] == 13
    np.testing.assert_allclose(r["x"], plate.frequency_hz, rtol=0, atol=1e-12)
    H = plate.H[:, 2, 3]
    assert np.abs(r["data"] - H).max() <= 1e-11 * np.abs(H).max()


def _datasets(argv):
    res, _, tables = couple.run(couple.parse_args(argv))
    return res, tables


def test_fe_plate_through_uff_couples_to_the_fe_result(coarse_plate_file, plate_uff):
    fe, _ = _datasets(["--plate", str(coarse_plate_file), *FE_ARGS])
    mf, tables = _datasets(["--plate-frf", str(plate_uff), *FE_ARGS])
    np.testing.assert_array_equal(fe.frequency_hz, mf.frequency_hz)
    worst = 0.0
    for name, ref in fe.datasets.items():
        if name.startswith("flexible/natural") or name.startswith("flexible/damping"):
            assert name not in mf.datasets  # needs the Craig-Bampton model
            continue
        if ref.dtype.kind in "USO" or name.startswith("cmg/"):  # the CMG table: the same CMG, names and angles
            np.testing.assert_array_equal(mf.datasets[name], ref)
            continue
        err = np.abs(mf.datasets[name] - ref).max() / np.abs(ref).max()
        worst = max(worst, err)
        assert err < 1e-10, name
    print(f"\nFE plate via UFF 58 vs plate file: worst relative difference {worst:.1e}")
    assert any("interpolated" in n for n in tables["notes"])
    assert mf.attrs["plate_frf_quantity"] == "receptance" and "plate_file" not in mf.attrs


@pytest.mark.parametrize("spec, length, force", [(11, 1000.0, 1.0), (12, 1.0, 1.0), (12, 1000.0, 1e-3)])
def test_mobility_and_accelerance_with_units_are_converted(plate, tmp_path, spec, length, force):
    """Velocity/acceleration per force in scaled units (UFF 164 factors): back to the SI receptance."""
    f = plate.frequency_hz[1:]
    H = plate.H[1:, :6, :6]
    w = 2 * np.pi * f
    Y = H * (1j * w if spec == 11 else -(w**2))[:, None, None]
    # file value = SI value x factor^(numerator exponents) / factor^(denominator exponents)
    out_len = np.array([1, 1, 1, 0, 0, 0])
    in_len = np.array([0, 0, 0, 1, 1, 1])
    Yf = Y * (length ** out_len[None, :, None]) / (force * length ** in_len[None, None, :])
    recs = uff.frf_records(f, Yf, response=("panel", 7), reference=("panel", 7), num_spec=spec, den_spec=13,
                           load_case=1, first_id=1, title="tap test", comment="", frames="panel axes")
    path = uff.write_uff(tmp_path / "m.uff", recs, units=uff.units_record(length, force, "test units", 5))
    m = uff.read_driving_point_frf(path)
    assert m.node == 7 and m.quantity == {11: "mobility", 12: "accelerance"}[spec]
    assert np.abs(m.H - H).max() < 1e-11 * np.abs(H).max()


def _write(tmp_path, f, H, **kw):
    recs = uff.plate_frf_records(f, H, "test")
    keep = kw.get("keep")
    if keep is not None:
        recs = [r for k, r in enumerate(recs) if keep(k)]
    return uff.write_uff(tmp_path / "p.uff", recs)


def test_import_errors(plate, tmp_path, capsys):
    f, H = plate.frequency_hz, plate.H[:, :6, :6]
    path = _write(tmp_path, f, H, keep=lambda k: k != 6 * 1 + 4)  # UY/RY missing
    with pytest.raises(ValueError, match=r"incomplete 6x6 set at node 1: 1 of 36 .*UY/RY"):
        uff.read_driving_point_frf(path)
    assert couple.main(["--plate-frf", str(path), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    assert "UY/RY" in capsys.readouterr().err and not (tmp_path / "o").exists()

    recs = uff.plate_frf_records(f, H, "test")
    recs[5] = uff.plate_frf_records(f[:-1], H[:-1], "test")[5]  # one record on another grid
    path = uff.write_uff(tmp_path / "g.uff", recs)
    with pytest.raises(ValueError, match="another frequency grid"):
        uff.read_driving_point_frf(path)

    recs = uff.frf_records(f, H, response=("a", 1), reference=("b", 2), num_spec=8, den_spec=13, load_case=1,
                           first_id=1, title="t", comment="", frames="")
    with pytest.raises(ValueError, match="no driving-point FRF"):
        uff.read_driving_point_frf(uff.write_uff(tmp_path / "t.uff", recs))

    with pytest.raises(FileNotFoundError):
        uff.read_driving_point_frf(tmp_path / "none.uff")
    (tmp_path / "junk.uff").write_text("not a universal file\n")
    with pytest.raises(ValueError):
        uff.read_driving_point_frf(tmp_path / "junk.uff")


def test_frequency_range_and_reciprocity(plate, tmp_path, capsys):
    f, H = plate.frequency_hz, plate.H[:, :6, :6]
    band = (f >= 50) & (f <= 200)
    path = _write(tmp_path, f[band], H[band])
    # default sweep starts at 10 rpm (0.17 Hz): outside 50-200 Hz
    assert couple.main(["--plate-frf", str(path), "--out", str(tmp_path / "o"), "--quiet", "--no-plots"]) == 2
    err = capsys.readouterr().err
    assert "--sweep" in err and "outside the measured range 50-200 Hz" in err
    assert couple.main(["--plate-frf", str(path), "--out", str(tmp_path / "o"), "--quiet", "--no-plots",
                        "--sweep", "3000:15000:300"]) == 2
    assert "--sweep" in capsys.readouterr().err
    assert couple.main(["--plate-frf", str(path), "--out", str(tmp_path / "o"), "--quiet", "--no-plots",
                        "--sweep", "3000:6000:300", "--set", "speed_rpm=13000"]) == 2
    assert "speed_rpm" in capsys.readouterr().err
    rc = couple.main(["--plate-frf", str(path), "--out", str(tmp_path / "o"), "--quiet", "--no-plots",
                      "--sweep", "3000:6000:300"])
    out = capsys.readouterr().out
    assert rc == 0 and "(0 Hz skipped)" not in out and "coupled modes not computed" in out

    Hn = H.copy()
    Hn[:, 0, 4] *= 1.5  # UX/RY 50 % off its reciprocal partner
    path = _write(tmp_path, f, Hn)
    with pytest.warns(UserWarning, match="not reciprocal"):
        m = uff.read_driving_point_frf(path)
    assert m.reciprocity_error > uff.RECIPROCITY_TOL


def test_noisy_measured_frf_gives_table5_within_the_predicted_scatter(plate, coarse_plate_file, tmp_path):
    """FE + 1 % complex noise on every FRF entry: Table 5 from the UFF route vs the FE Table 5, within
    4 sigma of the first-order propagated scatter (sigma from the sensitivities at the spin frequency)."""
    p = cmg.CMGParams.default()
    W = p.spin_rad_s
    theta = np.deg2rad(np.arange(0.0, 360.0, 30.0))
    f, H = plate.frequency_hz, plate.H[:, :6, :6]
    rng = np.random.default_rng(1)
    noise = 0.01 * (rng.standard_normal(H.shape) + 1j * rng.standard_normal(H.shape)) / np.sqrt(2)
    path = _write(tmp_path, f, H * (1 + noise))
    out = tmp_path / "o"
    assert couple.main(["--plate-frf", str(path), "--out", str(out), "--sweep", "300:6000:300", "--quiet",
                        "--no-plots"]) == 0
    with open(out / "table5.csv") as fh:
        noisy = np.array([float(r["flexible_mean [unit]"]) for r in csv.DictReader(fh)])

    # first-order scatter: dT/d(Re H_ik), dT/d(Im H_ik) by central differences, batched as 144 'speeds' at W
    H0 = plate.receptance([W / (2 * np.pi)])[:, :6, :6][0]
    h = 1e-6 * np.abs(H0).max()
    pert = []
    for i in range(6):
        for k in range(6):
            for d in (h, 1j * h):
                for s in (1, -1):
                    P = H0.copy()
                    P[i, k] += s * d
                    pert.append(P)
    pert = np.array([H0, *pert])
    r = harmonic_response(p, theta, np.full(len(pert), W), pert)
    T = np.abs(r.flexible_load).mean(axis=0)  # [S, 6]
    g = ((T[1::2] - T[2::2]) / (2 * h)).reshape(36, 2, 6)  # [entry, re/im, component]
    sigma = 0.01 * np.sqrt(0.5 * np.sum(np.abs(H0.reshape(36))[:, None] ** 2 * (g**2).sum(axis=1), axis=0))
    dev = noisy - T[0]
    print("\nTable 5 flexible means: FE", T[0].round(4), "noisy", noisy.round(4))
    print("deviation / predicted sigma:", (dev / sigma).round(2), " sigma / mean [%]:", (100 * sigma / T[0]).round(2))
    assert np.all(np.abs(dev) <= 4 * sigma)


@pytest.mark.parametrize("length, force", [("-1.00000000000000000D+00", "1.00000000000000000D+00"),
                                           ("0.00000000000000000D+00", "1.00000000000000000D+00"),
                                           ("1.00000000000000000D+00", "-1.00000000000000000D+03")])
def test_unit_factors_must_be_finite_and_positive(plate, tmp_path, capsys, length, force):
    """Issue 21: a negative length factor flipped H (exit 0), a zero one raised ZeroDivisionError."""
    si = "  1.00000000000000000D+00  1.00000000000000000D+00  1.00000000000000000D+00"
    units = uff.units_record().replace(si, f"  {length}  {force}  1.00000000000000000D+00")
    assert units != uff.units_record()
    path = uff.write_uff(tmp_path / "u.uff", uff.plate_frf_records(plate.frequency_hz, plate.H[:, :6, :6], "t"),
                         units=units)
    name = "length" if length.startswith(("-", "0")) else "force"
    with pytest.raises(ValueError, match=f"{name} factor .* must be a finite number > 0"):
        uff.read_driving_point_frf(path)
    assert couple.main(["--plate-frf", str(path), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    assert f"{name} factor" in capsys.readouterr().err and not (tmp_path / "o").exists()
    with pytest.raises(ValueError, match=f"{name} factor"):
        uff.units_record(float(length.replace("D", "E")), float(force.replace("D", "E")))

"""plate.h5, results.h5 and validation.h5 open with xarray (h5netcdf): every group,
named dimensions with coordinates, units everywhere, one output DOF against all inputs.

The values read through xarray/h5netcdf are compared with the arrays the
writers were given (h5py is not involved on the reading side), and the
per-component units of every DOF or component coordinate are checked against
what its labels say (a translation is in m, a moment in N m, ...).
"""

import warnings

import h5py
import numpy as np
import pytest

xr = pytest.importorskip("xarray")
pytest.importorskip("h5netcdf")

from common.h5layout import COMPRESS_ABOVE_BYTES, chunks_for  # noqa: E402
from fem.plate_file import PlateFileError, read_plate  # noqa: E402
from pipelines import couple  # noqa: E402
from pipelines.multibody.compare import compare  # noqa: E402
from pipelines.multibody.output import DIAGNOSTICS, ValidationResults, write_validation_h5  # noqa: E402
from pipelines.results_file import CoupleResults, read_results, write_results  # noqa: E402

# expected unit of a label, from the label alone
DOF_UNIT = {"UX": "m", "UY": "m", "UZ": "m", "RX": "rad", "RY": "rad", "RZ": "rad"}
LOAD_UNIT = {"Fx": "N", "Fy": "N", "Fz": "N", "Mx": "N m", "My": "N m", "Mz": "N m"}
ACCEL_UNIT = {"ax": "m/s^2", "ay": "m/s^2", "az": "m/s^2", "alpha_x": "rad/s^2", "alpha_y": "rad/s^2", "alpha_z": "rad/s^2"}


def groups(path):
    names = ["/"]
    with h5py.File(path) as f:
        f.visititems(lambda n, o: names.append("/" + n) if isinstance(o, h5py.Group) else None)
    return names


def open_every_group(path):
    """Open the tree and each group on its own; check units and coordinates; return {group: Dataset}."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no silent fallbacks (phony dimensions, undecodable attributes)
        tree = xr.open_datatree(path, engine="h5netcdf")
        assert {node.path for node in tree.subtree} == set(groups(path))
        out = {}
        for g in groups(path):
            ds = xr.open_dataset(path, engine="h5netcdf", group=g).load()
            for name, var in {**ds.data_vars, **ds.coords}.items():
                assert "units" in var.attrs and "description" in var.attrs, (g, name)
            for dim in ds.dims:
                assert dim in ds.coords, (g, dim)  # a coordinate variable for every dimension
            out[g] = ds
        tree.close()
    return out


def check_component_units(coord, unit_of):
    """component_units of a label coordinate agree with the labels."""
    units = [str(u) for u in coord.attrs["component_units"]]
    assert units == [unit_of(str(lab)) for lab in coord.values]


def test_plate_file_opens_with_xarray(coarse_plate_file):
    plate = read_plate(coarse_plate_file)
    ds = open_every_group(coarse_plate_file)
    frf = ds["/frf"]
    assert frf.H.dims == ("frequency", "output", "input") and frf.H.dtype == np.complex128
    assert frf.frequency.attrs["units"] == "Hz"
    check_component_units(frf.output, lambda s: DOF_UNIT[s.split("+")[1]])
    check_component_units(frf.input, lambda s: {"m": "N", "rad": "N m"}[DOF_UNIT[s.split("+")[1]]])
    # one output DOF against all inputs: a full row, not the diagonal
    row = frf.H.sel(output="mount+UZ")
    assert row.dims == ("frequency", "input") and row.shape == (len(plate.frequency_hz), 6)
    np.testing.assert_array_equal(row.values, plate.H[:, 2, :])
    np.testing.assert_array_equal(frf.H.sel(output="mount+RX", input="mount+UY").values, plate.H[:, 3, 1])
    np.testing.assert_array_equal(frf.static_receptance.values, plate.static_receptance)
    modes = ds["/modes"]
    assert modes.shapes.dims == ("node", "field", "mode") and list(modes.field.values) == ["u", "v", "w", "rx", "ry"]
    np.testing.assert_array_equal(modes.natural_frequency.values, plate.modal_frequency_hz)
    assert modes.natural_frequency.attrs["units"] == "Hz"
    assert ds["/mesh"].nodes.sizes["node"] == modes.sizes["node"]
    lam = ds["/laminate"]
    layer_units = dict(zip(lam.layer_property.values, lam.layer_property.attrs["component_units"]))
    assert layer_units["E1"] == "Pa" and layer_units["rho"] == "kg/m^3" and layer_units["thickness"] == "m"
    cb = ds["/craig_bampton"]
    np.testing.assert_array_equal(cb.K_bb.values, plate.cb_K_bb)
    # large datasets are chunked and gzip-compressed, small ones contiguous
    with h5py.File(coarse_plate_file) as f:
        big = f["modes/shapes"]
        assert big.nbytes > COMPRESS_ABOVE_BYTES and big.compression == "gzip" and big.shuffle
        assert f["craig_bampton/K_bb"].chunks is None


def test_chunk_shape_rule():
    assert chunks_for((12, 4800, 6, 6), 16) == (1, 1820, 6, 6)  # about 1 MiB, trailing axes whole
    assert chunks_for((100, 3), 8) == (100, 3)  # small: one chunk
    assert chunks_for((20, 200000, 5), 8) == (1, 26214, 5)


@pytest.mark.parametrize("version", [1, 2])  # v2: mode-first shapes [mode, ...]; v3 is DOF-first
def test_old_plate_schema_is_refused_with_the_rebuild_command(coarse_plate_file, tmp_path, version):
    old = tmp_path / f"v{version}.h5"
    old.write_bytes(coarse_plate_file.read_bytes())
    with h5py.File(old, "a") as f:
        f.attrs["schema_version"] = version
    with pytest.raises(PlateFileError, match=rf"version {version}; this software reads version 3.*"
                                             rf"python -m pipelines\.build_plate --out .*v{version}\.h5"):
        read_plate(old)


@pytest.fixture(scope="module")
def results_file(coarse_plate_file, tmp_path_factory):
    out = tmp_path_factory.mktemp("xr_results")
    assert couple.main(["--plate", str(coarse_plate_file), "--out", str(out), "--angles", "0,90,200",
                        "--sweep", "0:10000:2500", "--no-plots", "--quiet"]) == 0
    return out / "results.h5"


def test_results_file_opens_with_xarray(results_file):
    res = read_results(results_file)
    ds = open_every_group(results_file)
    assert set(ds) == {"/", "/flexible", "/rigid", "/traditional", "/speed_sweep", "/cmgs", "/lines"}
    assert ds["/"].gimbal_angle.attrs["units"] == "degree" and list(ds["/"].gimbal_angle.values) == [0.0, 90.0, 200.0]
    assert list(ds["/"].cmg.values) == ["cmg"] and ds["/cmgs"].speed_rpm.attrs["units"] == "rpm"
    flex = ds["/flexible"]
    assert flex.load_transfer.dims == ("gimbal_angle", "frequency", "cmg", "load", "source", "input")
    assert flex.accel_transfer.dims == ("gimbal_angle", "frequency", "cmg", "acceleration", "source", "input")
    check_component_units(flex["load"], LOAD_UNIT.__getitem__)
    check_component_units(flex.acceleration, ACCEL_UNIT.__getitem__)
    check_component_units(flex.input, lambda s: LOAD_UNIT[s.removesuffix("_g")])
    # one output against all inputs, every angle and frequency
    fz = flex.load_transfer.sel(load="Fz").squeeze(["cmg", "source"])  # one CMG: drop its length-1 dimensions
    assert fz.dims == ("gimbal_angle", "frequency", "input")
    np.testing.assert_array_equal(fz.values, res.one("flexible/load_transfer")[:, :, 2, :])
    az = flex.accel_transfer.sel(gimbal_angle=90.0, acceleration="az", cmg="cmg", source="cmg")
    np.testing.assert_array_equal(az.values, res.one("flexible/accel_transfer")[1, :, 2, :])
    np.testing.assert_array_equal(ds["/rigid"].reaction_load_fundamental.values,
                                  res.datasets["rigid/reaction_load_fundamental"])
    sweep = ds["/speed_sweep"]
    assert sweep.speed.attrs["units"] == "rpm"
    assert sweep.flexible_load.dims == ("gimbal_angle", "speed", "cmg", "load", "source")
    np.testing.assert_array_equal(sweep.speed.values, res.datasets["speed_sweep/rpm"])
    assert flex.natural_frequency_hz.dims == ("gimbal_angle", "coupled_mode")
    assert flex.damping_ratio.attrs["units"] == "1"


def test_results_writer_needs_explicit_metadata(tmp_path):
    res = CoupleResults({"gimbal_angle_deg": np.array([0.0]), "cmg/name": np.array(["cmg"]),
                         "flexible/something_new": np.zeros((1, 6))}, {})
    with pytest.raises(KeyError, match="something_new"):
        write_results(tmp_path / "r.h5", res)
    assert not (tmp_path / "r.h5").exists()


def test_validation_file_opens_with_xarray(tmp_path):
    rng = np.random.default_rng(1)
    theta = np.array([0.0, 30.0])

    def amplitudes():
        return rng.normal(size=(2, 6)) + 1j * rng.normal(size=(2, 6))

    comps = {}
    for key in ("flexible/reaction_load", "flexible/mount_accel", "rigid/reaction_load"):
        dsm = amplitudes()
        comps[key] = compare(dsm * (1 + 1e-4 * rng.normal(size=(2, 6))), dsm)
    diag = {name: rng.random(2) for name in DIAGNOSTICS}
    path = write_validation_h5(tmp_path / "validation.h5",
                               ValidationResults(theta, 6000.0, comps, diag, {"settings": "synthetic"}))
    ds = open_every_group(path)
    acc = ds["/flexible/mount_accel"]
    assert acc.dsm.dims == ("gimbal_angle", "acceleration") and acc.dsm.dtype == np.complex128
    check_component_units(acc.acceleration, ACCEL_UNIT.__getitem__)
    check_component_units(ds["/rigid/reaction_load"]["load"], LOAD_UNIT.__getitem__)
    np.testing.assert_array_equal(acc.multibody.sel(acceleration="az").values, comps["flexible/mount_accel"].multibody[:, 2])
    np.testing.assert_array_equal(acc.significant.values.astype(bool), comps["flexible/mount_accel"].significant)
    assert ds["/diagnostics"].wall_s_rigid.attrs["units"] == "s"
    np.testing.assert_array_equal(ds["/diagnostics"].spin_rate_deviation.values, diag["spin_rate_deviation"])
    with pytest.raises(KeyError, match="not_declared"):
        write_validation_h5(tmp_path / "v2.h5", ValidationResults(theta, 6000.0, comps, {"not_declared": np.zeros(2)}))


def test_plate_file_with_several_mounts_and_response_points_opens_with_xarray():
    from _cluster_plate import cluster_plate

    build, path = cluster_plate()
    ds = open_every_group(path)
    rp = ds["/response_points"]
    mounts = list(ds["/frf"].output.values)
    points = list(rp.output.values)
    assert mounts == build.labels and points == build.response.labels and len(mounts) == 24 and len(points) >= 12
    assert list(rp.input.values) == mounts  # transfer inputs are the mount DOFs, outputs the point DOFs
    check_component_units(rp.output, lambda s: DOF_UNIT[s.split("+")[1]])
    check_component_units(rp.point_input, lambda s: {"m": "N", "rad": "N m"}[DOF_UNIT[s.split("+")[1]]])
    row = rp.H.sel(output=points[2])  # one point DOF against all mount inputs
    assert row.dims == ("frequency", "input") and row.shape == (len(build.frequency_hz), len(mounts))
    np.testing.assert_array_equal(row.values, build.response.H_pm[:, 2, :])
    cb = ds["/craig_bampton"]
    assert list(cb.interface_row.values) == mounts + points
    assert list(ds["/mounts"]["mount"].values) == [lab.split("+")[0] for lab in mounts[::6]]


def test_cluster_results_open_with_xarray(tmp_path):
    """The cluster run's results.h5 (two CMGs at two speeds on the four-mount panel): every group opens with
    named dimensions and coordinates (no phony dimension), units everywhere; values equal the reader's."""
    from _cluster_plate import cluster_plate
    from test_cluster_cli import cluster_toml, cmg_entry

    f = tmp_path / "c.toml"
    f.write_text(cluster_toml([cmg_entry(0), cmg_entry(3)], envelope_angles=3, plate=str(cluster_plate()[1])))
    out = tmp_path / "out"
    assert couple.main(["--cluster", str(f), "--out", str(out), "--quiet", "--no-plots", "--sweep", "600:6000:600",
                        "--angles", "0,45"]) == 0
    ds = open_every_group(out / "results.h5")
    d = read_results(out / "results.h5").datasets
    assert list(ds["/"].cmg.values) == ["cmg1", "cmg4"] and list(ds["/"].point.values) == list(d["response_point/name"])
    env = ds["/envelope"]
    assert env.amplitude.dims == ("line", "configuration", "point", "quantity") and env.angle.size == 3
    check_component_units(env.quantity, lambda s: {"a": "m/s^2", "t": "rad"}[s[0]])
    # cmg1's flywheel -> cmg4's mount, both gimbals 45 deg beyond their operating angles
    lt = ds["/flexible"].load_transfer.sel(cmg="cmg4", load="Fz", source="cmg1", gimbal_angle=45.0)
    assert lt.dims == ("frequency", "input")
    np.testing.assert_array_equal(lt.values, d["flexible/load_transfer"][1, :, 1, 2, 0, :])
    check_component_units(ds["/flexible"]["load"], lambda s: LOAD_UNIT[s])
    sw = ds["/speed_sweep"]
    np.testing.assert_array_equal(sw.speed.values, np.arange(600.0, 6001.0, 600.0))
    assert sw.point_accel.dims == ("gimbal_angle", "speed", "point", "acceleration", "source")
    assert ds["/cmgs"].R0.dims == ("cmg", "axis", "frame_axis")
    kinds = list(ds["/response_point"].kind.values)  # the points' kind travels with them (sensor or footprint)
    assert kinds == list(d["response_point/kind"]) and set(kinds) <= {"sensor", "footprint"} and kinds


def test_single_results_with_response_points_open_with_xarray(tmp_path):
    """The single couple on a plate with response points (v3): the point datasets open with named dimensions
    and coordinates (point, dof, quantity), units everywhere, values equal the reader's."""
    from _cluster_plate import cluster_plate

    plate = cluster_plate()[1]
    out = tmp_path / "out"
    assert couple.main(["--plate", str(plate), "--mount", "m1", "--angles", "0,120", "--out", str(out),
                        "--sweep", "0:6000:3000", "--no-plots", "--quiet"]) == 0
    res = read_results(out / "results.h5")
    ds = open_every_group(out / "results.h5")
    assert set(ds) == {"/", "/flexible", "/rigid", "/traditional", "/speed_sweep", "/response_point", "/cmgs",
                       "/lines"}
    names = list(res.datasets["response_point/name"])
    assert list(ds["/"].point.values) == names and len(names) == 3
    flex = ds["/flexible"]
    assert flex.point_disp_fundamental.dims == ("gimbal_angle", "point", "dof", "source")
    check_component_units(flex.dof, DOF_UNIT.__getitem__)
    check_component_units(flex.quantity, lambda s: {"a": "m/s^2", "t": "rad"}[s[0]])
    assert flex.pointing_jitter_fundamental.attrs["units"] == "rad"
    tr = flex.point_accel_transfer.sel(point=names[1], acceleration="az", gimbal_angle=120.0, source="cmg")
    assert tr.dims == ("frequency", "input")
    np.testing.assert_array_equal(tr.values, res.one("flexible/point_accel_transfer")[1, :, 1, 2, :])
    np.testing.assert_array_equal(flex.point_amplitude_fundamental.sel(quantity="thz", source="cmg").values,
                                  res.one("flexible/point_amplitude_fundamental")[..., 5])
    assert ds["/speed_sweep"].point_accel.dims == ("gimbal_angle", "speed", "point", "acceleration", "source")
    assert ds["/traditional"].pointing_jitter_fundamental.dims == ("gimbal_angle", "point", "source")
    rp = ds["/response_point"]
    assert list(rp.kind.values) == list(res.datasets["response_point/kind"]) and rp.position.attrs["units"] == "m"


def test_single_and_cluster_results_share_one_layout(tmp_path):
    """Every variable that the single couple and a cluster run both write has the same dimensions, units and
    description in both files: one layout, the single CMG as a cluster of one."""
    from _cluster_plate import cluster_plate
    from test_cluster_cli import cluster_toml, cmg_entry

    plate = str(cluster_plate()[1])
    f = tmp_path / "c.toml"
    f.write_text(cluster_toml([cmg_entry(0), cmg_entry(3)], envelope_angles=2, plate=plate))
    assert couple.main(["--cluster", str(f), "--out", str(tmp_path / "c"), "--quiet", "--no-plots",
                        "--sweep", "3000:6000:3000"]) == 0
    assert couple.main(["--plate", plate, "--mount", "m1", "--angles", "0,120", "--out", str(tmp_path / "s"),
                        "--sweep", "3000:6000:3000", "--no-plots", "--quiet"]) == 0

    def variables(path):
        out = {}
        with h5py.File(path) as h:
            h.visititems(lambda n, o: out.__setitem__(n, (
                tuple(o.dims[k].label for k in range(o.ndim)), o.attrs["units"], o.attrs["description"]))
                if isinstance(o, h5py.Dataset) and not o.is_scale else None)
            assert h.attrs["schema"] == "cmgplate.results"
        return out

    single, cluster = variables(tmp_path / "s" / "results.h5"), variables(tmp_path / "c" / "results.h5")
    common = set(single) & set(cluster)
    assert len(common) >= 30 and set(single) <= set(cluster) | {"flexible/natural_frequency_hz", "flexible/damping_ratio"}
    for name in common:
        assert single[name] == cluster[name], name

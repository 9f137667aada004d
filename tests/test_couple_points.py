"""The single couple's response-point outputs (results.h5): against the one-CMG cluster path and against the
plate receptance from the points to the mount times the coupled mount loads (and, for the traditional estimate,
the rigid-base loads) written in the same file."""

import numpy as np
import pytest

from fem.plate_file import read_plate
from fem.response_points import reference_receptance
from pipelines import couple
from pipelines.results_file import VARS, read_results

from _cluster_plate import cluster_plate
from test_cluster_cli import cluster_toml

SWEEP = ["--sweep", "500:9000:500"]
MOUNT = 1  # m2


def rel(a, b):
    return float(np.abs(a - b).max() / np.abs(b).max())


def one_cmg(path) -> dict:
    """The datasets of a one-CMG results file without the length-1 cmg and source axes."""
    res = read_results(path)
    return {k: res.one(k) if k in VARS and {"cmg", "source"} & set(VARS[k].dims) else v
            for k, v in res.datasets.items()}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The single couple on m2 at four gimbal angles and the one-CMG cluster on m2 (gimbal angle 90 deg)."""
    tmp = tmp_path_factory.mktemp("couple_points")
    plate = cluster_plate()[1]
    f = tmp / "one.toml"
    f.write_text(cluster_toml([{"name": "cmg", "mount": "m2", "speed_rpm": 6000.0, "phase_deg": 0.0,
                                "gimbal_angle_deg": 90.0}], envelope_angles=2, plate=str(plate)))
    assert couple.main(["--cluster", str(f), "--out", str(tmp / "c"), "--quiet", "--no-plots", *SWEEP]) == 0
    assert couple.main(["--plate", str(plate), "--mount", "m2", "--angles", "0:360:90", "--plot-angle", "90",
                        "--out", str(tmp / "s"), "--quiet", "--no-plots", *SWEEP]) == 0
    return plate, one_cmg(tmp / "s" / "results.h5"), one_cmg(tmp / "c" / "results.h5"), tmp / "s" / "results.h5"


def test_single_point_outputs_equal_the_one_cmg_cluster(runs):
    _, s, c, _ = runs
    assert list(s["response_point/name"]) == list(c["response_point/name"])
    assert list(s["response_point/kind"]) == list(c["response_point/kind"])
    np.testing.assert_array_equal(s["response_point/position"], c["response_point/position"])
    k = 1  # 90 deg, the cluster's operating angle
    pairs = {"flexible/point_disp_fundamental": (s["flexible/point_disp_fundamental"][k], c["operating/point_disp"]),
             "flexible/point_accel_fundamental": (s["flexible/point_accel_fundamental"][k], c["operating/point_accel"]),
             "flexible/point_amplitude_fundamental": (s["flexible/point_amplitude_fundamental"][k],
                                                      c["operating/point_amplitude"]),
             "flexible/point_accel_transfer": (s["flexible/point_accel_transfer"][k],
                                               c["flexible/point_accel_transfer"][0]),  # the cluster's offset 0
             "speed_sweep/point_accel": (s["speed_sweep/point_accel"][k], c["speed_sweep/point_accel"][0]),
             "traditional/point_disp_fundamental": (s["traditional/point_disp_fundamental"][k],
                                                    c["traditional/point_disp"])}
    for name, (a, b) in pairs.items():
        assert a.shape == b.shape, name
        assert rel(a, b) <= 1e-12, (name, rel(a, b))
    th = c["operating/point_amplitude"][:, 3:]  # |theta| from the cluster's per-axis amplitudes
    assert rel(s["flexible/pointing_jitter_fundamental"][k], np.sqrt((th**2).sum(axis=-1))) <= 1e-12


def check_points_from_mount_loads(path, s):
    """The point datasets of results ``s`` equal ``H_pm(f) F_mount`` (plate file ``path``, the loads on the plate
    at m2 read from the same results) to 1e-10 of the largest entry."""
    plate = read_plate(path)
    P = len(s["response_point/name"])
    m = slice(6 * MOUNT, 6 * MOUNT + 6)
    w = 6000.0 * np.pi / 30
    H = reference_receptance(plate, np.array([w / (2 * np.pi)]))[0]  # [6(M+P), 6(M+P)] mounts then points
    nm = 6 * len(plate.dof_labels) // 6
    H_pm = H[nm:, m]
    F = s["flexible/reaction_load_fundamental"]  # [T, 6]
    u = np.einsum("ij,tj->ti", H_pm, F).reshape(-1, P, 6)
    assert rel(s["flexible/point_disp_fundamental"], u) <= 1e-10
    assert rel(s["flexible/point_accel_fundamental"], -w**2 * u) <= 1e-10
    # transfers over the grid: the stored point-to-mount FRF times the load transfers
    keep = plate.frequency_hz > 0
    Hg = plate.response_points.H[keep][:, :, m]  # [F, 6P, 6]
    f = plate.frequency_hz[keep]
    a = -(2 * np.pi * f)[None, :, None, None] ** 2 * np.einsum("fij,tfjk->tfik", Hg, s["flexible/load_transfer"])
    assert rel(s["flexible/point_accel_transfer"], a.reshape(a.shape[:2] + (P, 6, 6))) <= 1e-10
    # the pointing jitter is the norm of the angular amplitudes
    th = np.abs(u[..., 3:])
    assert rel(s["flexible/pointing_jitter_fundamental"], np.sqrt((th**2).sum(axis=-1))) <= 1e-10
    # the traditional estimate: the same receptance times the rigid-base (blocked) loads
    u_t = np.einsum("ij,tj->ti", H_pm, s["rigid/reaction_load_fundamental"]).reshape(-1, P, 6)
    assert rel(s["traditional/point_disp_fundamental"], u_t) <= 1e-10
    assert rel(s["traditional/pointing_jitter_fundamental"], np.sqrt((np.abs(u_t[..., 3:]) ** 2).sum(axis=-1))) <= 1e-10


def test_single_point_outputs_equal_the_receptance_times_the_mount_loads(runs):
    """Independent of the coupled solve's point rows: u_p = H_pm(f) F_mount, the loads read from results.h5."""
    check_points_from_mount_loads(runs[0], runs[1])


def test_isolated_single_point_outputs_equal_the_receptance_times_the_mount_loads(runs, tmp_path):
    """The CMG on a hexapod (``--isolator``): the loads on the plate are the isolator's at the mount, and the
    points still move as H_pm times those loads."""
    from test_couple_isolator import ISO_TOML

    iso = tmp_path / "iso.toml"
    iso.write_text(ISO_TOML)
    assert couple.main(["--plate", str(runs[0]), "--mount", "m2", "--isolator", str(iso), "--angles", "0,135",
                        "--out", str(tmp_path / "o"), "--quiet", "--no-plots", "--sweep", "3000:6000:3000"]) == 0
    s = one_cmg(tmp_path / "o" / "results.h5")
    assert s["flexible/point_accel_transfer"].shape[:3] == (2, s["flexible/load_transfer"].shape[1], 3)
    check_points_from_mount_loads(runs[0], s)


def test_point_table_is_printed(runs, tmp_path, capsys):
    path = runs[0]
    assert couple.main(["--plate", str(path), "--mount", "m2", "--angles", "0,90", "--plot-angle", "90",
                        "--out", str(tmp_path), "--quiet", "--no-plots", "--sweep", "3000:6000:3000"]) == 0
    out = capsys.readouterr().out
    assert "Response points at the 100 Hz fundamental" in out and "max |theta|" in out
    for name in runs[1]["response_point/name"]:
        assert str(name) in out

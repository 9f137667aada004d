"""The N-CMG coupling (closed form and engine) against independent references: a directly assembled
model (each CMG's 18-DOF matrices rotated into plate axes, bolted to the plate's impedance at its
reference points, solved directly), the single-CMG couple step, symmetry, power flow."""

import math
from dataclasses import replace

import numpy as np
import pytest

import cmg
from analysis import run
from analysis.model import Model
from analysis.solve import couple
from analysis.sources import mounting_rotation
from analysis.structure import Structure
from fem.plate_file import read_plate
from fem.response_points import reference_receptance
from pipelines.cluster_config import parse_cluster
from pipelines.cmg_plate import harmonic_response, transfers

from _cluster_plate import cluster_plate

TOL_DIRECT = 1e-8
SPOT_HZ = np.array([20.0, 77.0, 150.0, 280.0])
SKEW = math.degrees(math.acos(1 / math.sqrt(3)))


def pyramid(n=4, speeds=(6000.0,) * 4, phases=(0.0, 90.0, 45.0, 200.0), angles=(0.0, 30.0, 120.0, 250.0)):
    entries = [{"name": f"cmg{i + 1}", "mount": f"m{i + 1}", "gimbal_azimuth_deg": 90.0 * i,
                "wedge_tilt_deg": 90.0 - SKEW, "gimbal_angle_deg": angles[i], "speed_rpm": speeds[i],
                "phase_deg": phases[i]} for i in range(n)]
    return parse_cluster({"cmg": entries}, ".")


def model_of(cluster, plate) -> Model:
    return Model(cluster.cmgs, Structure.from_plate(plate))


def direct_response(model, theta, frequency_hz, force_of):
    """Independent direct solve; ``force_of(i, w)`` -> [18] plate-axes load on CMG i's 18 DOFs.

    Returns (point displacement [F, 6P], load on the plate at each CMG mount [F, N, 6])."""
    plate = model.structure.fe
    N, M = model.n, len(model.structure.mount_names)
    nref = 6 * M + (0 if plate.response_points is None else len(plate.response_points.labels))
    carried = [6 * k + d for k in model.mounts for d in range(6)]
    free = [j for j in range(nref) if j not in carried]
    n = 18 * N + len(free)
    L = np.zeros((nref, n))
    for i, c in enumerate(model.sources):
        k = model.mounts[i]
        L[6 * k:6 * k + 6, 18 * i + 12:18 * i + 18] = cmg.point_transfer(c.R0 @ cmg.bracket_c2_offset(c.params))
    L[free, 18 * N + np.arange(len(free))] = 1.0
    Hs = reference_receptance(plate, frequency_hz)
    pts, loads = [], []
    for f, H in zip(frequency_hz, Hs):
        w = 2 * np.pi * f
        Z = np.linalg.inv(H)
        D = L.T @ Z @ L
        rhs = np.zeros(n, dtype=complex)
        for i, c in enumerate(model.sources):
            m_, c_, g_, k_, _ = cmg.assembled_matrices(c.params, c.spin_rad_s, theta[i], base="free", frame="0")
            Q = np.kron(np.eye(3), c.T0)
            D[18 * i:18 * i + 18, 18 * i:18 * i + 18] += Q @ (k_ + 1j * w * (c_ + g_) - w * w * m_) @ Q.T
            rhs[18 * i:18 * i + 18] = force_of(i, w)
        z = np.linalg.solve(D, rhs)
        u = L @ z
        fp = Z @ u
        pts.append(u[6 * M:])
        loads.append(np.array([fp[6 * k:6 * k + 6] for k in model.mounts]))
    return np.array(pts), np.array(loads)


def imbalance_force(model, theta, source, scale=None):
    """The imbalance of ``source`` on its flywheel (18-DOF vector, plate axes); ``scale(w)`` the loads' factor."""
    def force(i, w):
        f = np.zeros(18, dtype=complex)
        if i == source:
            c = model.sources[i]
            load = cmg.imbalance_load(c.params) if scale is None else cmg.imbalance_load(c.params, 1.0) * w**2
            f[:6] = c.T0 @ cmg.gimbal_rotation(theta[i]) @ load
        return f
    return force


def unit_force(model, theta, source, j):
    """Unit load j (gimbal-frame components) on the flywheel of ``source``."""
    def force(i, w):
        f = np.zeros(18, dtype=complex)
        if i == source:
            e = np.zeros(6)
            e[j] = 1.0
            f[:6] = model.sources[i].T0 @ cmg.gimbal_rotation(theta[i]) @ e
        return f
    return force


def rel(a, b):
    return float(np.abs(a - b).max() / np.abs(b).max())


@pytest.fixture(scope="module")
def plate():
    return read_plate(cluster_plate()[1])


def test_mounting_rotation_gives_the_pyramid_gimbal_axes():
    b = math.radians(SKEW)
    for i, a in enumerate(np.deg2rad([0.0, 90.0, 180.0, 270.0])):
        R0 = mounting_rotation(a, math.radians(90.0 - SKEW))
        np.testing.assert_allclose(R0[:, 1], [math.sin(b) * math.cos(a), math.sin(b) * math.sin(a), math.cos(b)], atol=1e-15)
        np.testing.assert_allclose(R0 @ R0.T, np.eye(3), atol=1e-15)
        assert np.linalg.det(R0) == pytest.approx(1.0)
    np.testing.assert_allclose(mounting_rotation(math.pi / 2, 0.0), np.eye(3), atol=1e-16)


@pytest.mark.parametrize("n", [2, 4])
def test_cluster_matches_directly_assembled_model_at_the_fundamental(plate, n):
    model = model_of(pyramid(n), plate)
    theta = model.operating_theta()
    (w, sources), = model.speed_lines()
    line = run.line(model, theta[None], w, sources)
    for s in sources:
        pts, loads = direct_response(model, theta, [w / (2 * np.pi)], imbalance_force(model, theta, s))
        k = line.sources.index(s)
        err_p = np.abs(line.point_disp()[0, k].ravel() - pts[0]).max() / np.abs(pts).max()
        err_l = np.abs(line.mount_load()[0, k] - loads[0]).max() / np.abs(loads).max()
        assert err_p < TOL_DIRECT and err_l < TOL_DIRECT, (s, err_p, err_l)
        # the CMGs interact through the panel: the source loads every other mount
        assert np.abs(loads[0]).max(axis=1).min() > 1e-4 * np.abs(loads[0]).max()


@pytest.mark.parametrize("n", [2, 4])
def test_cluster_transfers_over_the_full_grid_match_the_direct_model(plate, n):
    """Closed form over the plate file's whole grid (0-300 Hz, stored FRFs) against the direct model, for a unit
    Fz_g and a unit My_g at the flywheel of the last CMG; the engine path gives the same."""
    model = model_of(pyramid(n), plate)
    theta = model.operating_theta()
    f = model.structure.frequency_hz
    spins = [c.spin_rad_s for c in model.sources]
    r = couple(model.sources, theta[None], f, spins, model.grid_receptance())
    src = n - 1
    for j in (2, 4):
        pts, loads = direct_response(model, theta, f, unit_force(model, theta, src, j))
        P = pts.shape[1] // 6
        err_p = rel(r.point_disp[0, :, :, :, src, j].reshape(len(f), 6 * P), pts)
        err_l = rel(r.mount_load[0, :, :, :, src, j], loads)
        print(f"{n} CMGs, {len(f)} frequencies, input {j}: points {err_p:.1e}, mount loads {err_l:.1e}")
        assert err_p < TOL_DIRECT and err_l < TOL_DIRECT, (j, err_p, err_l)
    e = couple(model.sources, theta[None], SPOT_HZ, spins, model.receptance(SPOT_HZ), method="engine")
    c = couple(model.sources, theta[None], SPOT_HZ, spins, model.receptance(SPOT_HZ))
    for a, b in ((c.mount_load, e.mount_load), (c.mount_accel, e.mount_accel), (c.point_disp, e.point_disp),
                 (c.rigid_load, e.rigid_load)):
        assert rel(a, b) < 1e-10


@pytest.mark.parametrize("n", [2, 4])
def test_cluster_speed_sweep_matches_the_direct_model(plate, n):
    """Every wheel at each sweep speed (the gyroscopic terms follow), each source's imbalance alone."""
    model = model_of(pyramid(n), plate)
    theta = model.operating_theta()
    rpm = np.linspace(600.0, 17000.0, 9)
    r, _ = run.speed_sweep(model, theta[None], rpm)
    f = rpm / 60
    for s in (0, n - 1):
        ptss, loadss = [], []
        for k, spd in enumerate(rpm):
            at = Model([replace(c, params=c.params.with_overrides({"speed_rpm": float(spd)})) for c in model.sources],
                       model.structure)
            p_, l_ = direct_response(at, theta, [f[k]], imbalance_force(at, theta, s, scale=True))
            ptss.append(p_[0])
            loadss.append(l_[0])
        pts, loads = np.array(ptss), np.array(loadss)
        P = pts.shape[1] // 6
        err_p, err_l = rel(r.point_disp[0, :, :, :, s, 0].reshape(len(rpm), 6 * P), pts), rel(r.mount_load[0, :, :, :, s, 0], loads)
        print(f"{n} CMGs, sweep of {len(rpm)} speeds, source {s}: points {err_p:.1e}, mount loads {err_l:.1e}")
        assert err_p < TOL_DIRECT and err_l < TOL_DIRECT


def test_one_cmg_cluster_reproduces_the_couple_step(coarse_plate_file):
    plate = read_plate(coarse_plate_file)
    cl = parse_cluster({"cmg": [{"name": "cmg", "mount": "mount", "speed_rpm": 6000.0, "phase_deg": 0.0,
                                 "gimbal_angle_deg": 0.0}]}, ".")
    params = cmg.CMGParams.default()
    th = np.deg2rad(np.arange(0.0, 360.0, 30.0))
    model = model_of(cl, plate)
    W = params.spin_rad_s
    line = run.line(model, th[:, None], W, [0])
    ref = harmonic_response(params, th, np.array([W]), plate.receptance([W / (2 * np.pi)])[:, :6, :6])
    assert rel(line.mount_load()[:, 0, 0], ref.flexible_load[:, 0]) < 1e-12
    assert rel(line.mount_accel()[:, 0, 0], ref.flexible_accel[:, 0]) < 1e-12
    # transfers over the grid, against the engine
    f = plate.frequency_hz[plate.frequency_hz > 0]
    tr = transfers(params, th[:2], f, plate.H[plate.frequency_hz > 0][:, :6, :6], method="engine")
    r = run.transfer_functions(model, th[:2, None])
    assert rel(r.mount_load[:, :, 0, :, 0], tr.flexible_load) < 1e-10
    assert rel(r.rigid_load[:, :, 0], tr.rigid_load) < 1e-10
    # the rigid base against the independently assembled 18-DOF model's blocked loads
    blocked = np.array([np.asarray(cmg.blocked_loads(params, t)).reshape(6) for t in th])
    assert rel(line.coupled.rigid_load[:, 0, 0, :, 0], blocked) < 1e-10


def test_power_into_the_damped_panel_is_positive(plate):
    model = model_of(pyramid(4), plate)
    rng = np.random.default_rng(3)
    theta = rng.uniform(0, 2 * np.pi, (16, 4))
    (w, sources), = model.speed_lines()
    p = run.line(model, theta, w, sources).power_into_plate()
    assert np.all(p > 0), p.min()


def test_half_turn_symmetry_of_the_pyramid(plate):
    """The panel, mounts and points are symmetric under a half turn about the plate normal through
    the centre (a rotation keeps the wheels' spin sense; a mirror would reverse it). cmg1 on m1 and
    cmg3 on m3 (azimuths 0 and 180 deg, same gimbal angle) are images: cmg3's responses are cmg1's
    rotated by C = diag(-1, -1, 1), at the image points (star_tracker_a <-> star_tracker_b, camera fixed)."""
    model = model_of(pyramid(4, phases=(0.0,) * 4, angles=(40.0, 10.0, 40.0, 10.0)), plate)
    (w, sources), = model.speed_lines()
    line = run.line(model, model.operating_theta()[None], w, sources)
    C = np.diag([-1.0, -1.0, 1.0, -1.0, -1.0, 1.0])
    p1, p3 = line.point_disp()[0, 0], line.point_disp()[0, 2]
    image = {0: 2, 1: 1, 2: 0}
    scale = np.abs(p1).max()
    for a, b in image.items():
        assert np.abs(p3[b] - C @ p1[a]).max() < 1e-6 * scale, (a, b)
    l1, l3 = line.mount_load()[0, 0], line.mount_load()[0, 2]  # loads on mounts [cmg1..cmg4] = [m1..m4]
    mount_image = {0: 2, 1: 3, 2: 0, 3: 1}
    for a, b in mount_image.items():
        assert np.abs(l3[b] - C @ l1[a]).max() < 1e-6 * np.abs(l1).max()
    # and the response is not trivially symmetric: cmg1 moves star_tracker_a and _b differently
    assert np.abs(p1[0] - C @ p1[2]).max() > 1e-2 * scale


def test_cluster_coupled_modes_are_the_peaks_of_the_fbs_transfer(plate):
    """Two undamped CMGs on the undamped four-mount plate: each natural frequency of the Craig-Bampton eigenvalue
    model (`analysis.grid.coupled_modes`, 36 CMG DOFs) is where the FBS transfer of the closed form (modal plate
    receptance, an independent route) peaks."""
    from analysis import grid
    from fem.frf import Damping

    undamped = replace(plate, damping=Damping("modal_ratio", 0.0))
    cl = pyramid(2)
    cl = replace(cl, cmgs=tuple(replace(c, params=c.params.with_overrides({"damping_beta": 0.0})) for c in cl.cmgs))
    model = model_of(cl, undamped)
    theta = model.operating_theta()[None]
    d = grid.coupled_modes(model, theta)
    fn = d["flexible/natural_frequency_hz"][0]
    fn = fn[np.isfinite(fn) & (fn < 250.0)]
    assert fn.size >= 6 and np.all(np.nan_to_num(d["flexible/damping_ratio"]) < 1e-9)
    spins = [c.spin_rad_s for c in model.sources]
    for k, f0 in enumerate(fn):
        gap = np.min(np.abs(np.delete(fn, k) / f0 - 1))  # the two CMGs give close pairs: stay clear of the neighbour
        half = min(3e-3, 0.4 * gap)
        f = f0 * (1 + np.linspace(-half, half, 600))  # no sample at f0: the undamped system is singular there
        r = couple(model.sources, theta, f, spins, model.receptance(f))
        mag = np.abs(r.mount_load[0]).max(axis=(1, 2, 3, 4))
        assert abs(f[np.argmax(mag)] / f0 - 1) < 2e-5 + 2 * half / 600, f0
        assert mag.max() > 100 * min(mag[0], mag[-1]), f0

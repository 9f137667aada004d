"""The closed-form coupling of N CMGs (analysis.closed_form) against the generic engine and LAPACK."""

from dataclasses import replace

import numpy as np
import pytest

import cmg
from analysis import closed_form
from analysis.sources import CMGSource
from common.rotations import block_rotation, rotation_y
from fem.plate_file import read_plate
from pipelines.cmg_plate import harmonic_response, transfers


def rel(a, b):
    return float(np.abs(a - b).max() / np.abs(b).max())


@pytest.fixture(scope="module")
def plate(coarse_plate_file):
    return read_plate(coarse_plate_file)


def one(p):
    return [CMGSource("cmg", "mount", p, np.eye(3))]


def test_checked_solve_equals_lapack_and_declines_singular_or_ill_conditioned_samples():
    rng = np.random.default_rng(5)
    n = 300
    A = rng.standard_normal((n, 6, 6)) + 1j * rng.standard_normal((n, 6, 6)) + 4 * np.eye(6)
    A[5, 0, 0] = 0.0  # needs a row exchange: LAPACK pivots
    d = np.array([1e3, 1, 1, 1, 1, 1e-3])
    A[6] *= d[:, None] * d[None, :]  # mixed units (m and rad): equilibrated away
    B = rng.standard_normal((n, 6, 6)) + 1j * rng.standard_normal((n, 6, 6))
    assert rel(closed_form.solve(A, B, "test"), np.linalg.solve(A, B)) < 1e-12
    B[3] = 0.0  # a zero right-hand side solves to zero (no false decline)
    assert np.all(closed_form.solve(A, B, "test")[3] == 0)
    S = A.copy()
    S[7, 5] = S[7, 4]  # two equal rows: exactly singular
    with pytest.raises(closed_form.FastPathDeclined, match="test: singular"):
        closed_form.solve(S, B, "test")
    S = A.copy()
    S[9, 5] = S[9, 4] * (1 + 1e-12)  # nearly singular: condition far above the limit
    with pytest.raises(closed_form.FastPathDeclined, match="test: condition estimate"):
        closed_form.solve(S, B, "test")


def test_rotation_terms_rebuild_the_gimbal_rotation():
    theta = np.deg2rad(np.array([0.0, 17.0, 90.0, 133.0, 250.0, 330.0]))
    R0, Rc, Rs = closed_form.rotation_terms()
    R = R0 + np.cos(theta)[:, None, None] * Rc + np.sin(theta)[:, None, None] * Rs
    assert np.abs(R - block_rotation(rotation_y(theta))).max() == 0.0
    P = np.random.default_rng(2).standard_normal((3, 6, 6)) + 0j
    c3, c6 = closed_form.angle_coefficients(theta)
    RPR = closed_form.combine(c6, closed_form._rotated(P))  # [T, 3, 6, 6]
    assert rel(RPR, R[:, None] @ P[None] @ np.swapaxes(R, -1, -2)[:, None]) < 1e-14


def _engine_and_closed_form(params, theta, plate):
    f = np.linspace(0.5, 300.0, 57)
    H = plate.receptance(f)[:, :6, :6]
    tr_e = transfers(params, theta, f, H, method="engine")
    tr_c = transfers(params, theta, f, H)
    spins = params.spin_rad_s * np.array([0.5, 1.0, 1.7])
    Hs = plate.receptance(spins / (2 * np.pi))[:, :6, :6]
    ha_e = harmonic_response(params, theta, spins, Hs, method="engine")
    ha_c = harmonic_response(params, theta, spins, Hs)
    return [(getattr(tr_e, k), getattr(tr_c, k)) for k in ("flexible_load", "flexible_accel", "rigid_load")] + \
           [(getattr(ha_e, k), getattr(ha_c, k)) for k in ("flexible_load", "flexible_accel", "rigid_load")]


def test_closed_form_equals_engine_on_the_plate(plate):
    p = cmg.CMGParams.default()
    theta = np.deg2rad([0.0, 30.0, 77.0, 180.0, 301.0])  # not a uniform set
    errs = [rel(c, e) for e, c in _engine_and_closed_form(p, theta, plate)]
    print("closed form vs engine (loads, accel, rigid; then the harmonic response):", [f"{e:.1e}" for e in errs])
    assert max(errs) < 1e-10


def test_closed_form_equals_engine_with_fully_coupled_parts(plate, monkeypatch):
    """Random symmetric couplings between every DOF of each part (the defaults are nearly diagonal):
    the closed form must not rely on their sparsity."""
    rng = np.random.default_rng(11)
    p = cmg.CMGParams.default()

    def sym(n, size):  # one fixed perturbation per part (every call must see the same part)
        E = rng.standard_normal((n, n)) * size
        return E + E.T

    E_joint, E_mass = sym(6, 0.02), sym(12, 0.01)
    make_joint, make_fw = cmg.gimbal_connection_part, cmg.flywheel_gimbal_part

    def joint(*args, **kw):
        part = make_joint(*args, **kw)
        D = np.sqrt(np.diag(part.K))
        dK = D[:, None] * E_joint * D[None, :]
        return replace(part, K=part.K + dK, C=part.C + 1.6e-5 * dK)

    def fw(*args, **kw):
        part = make_fw(*args, **kw)
        Ms = np.sqrt(np.diag(part.M))
        return replace(part, M=part.M + Ms[:, None] * E_mass * Ms[None, :])

    monkeypatch.setattr(cmg, "gimbal_connection_part", joint)
    monkeypatch.setattr(cmg, "flywheel_gimbal_part", fw)
    theta = np.deg2rad([0.0, 45.0, 200.0])
    errs = [rel(c, e) for e, c in _engine_and_closed_form(p, theta, plate)]
    print("fully coupled parts, closed form vs engine:", [f"{e:.1e}" for e in errs])
    assert max(errs) < 1e-9


def test_ill_conditioned_solves_go_to_the_engine(plate, monkeypatch):
    p = cmg.CMGParams.default()
    theta = np.deg2rad([0.0, 90.0])
    f = np.array([3.0, 100.0, 250.0])
    H = plate.receptance(f)[:, :6, :6]
    monkeypatch.setattr(closed_form, "CONDITION_LIMIT", 1.0)
    with pytest.raises(closed_form.FastPathDeclined, match="condition estimate"):
        closed_form.couple(one(p), theta[:, None], f, [p.spin_rad_s], H)
    fallback = transfers(p, theta, f, H)
    engine = transfers(p, theta, f, H, method="engine")
    assert np.array_equal(fallback.flexible_load, engine.flexible_load)
    assert np.array_equal(fallback.rigid_load, engine.rigid_load)
    with pytest.raises(ValueError, match="method"):
        transfers(p, theta, f, H, method="pinv")


@pytest.mark.parametrize("compression, h5_filter", [("none", None), ("lzf", "lzf"), ("gzip", "gzip")])
def test_results_file_compression_round_trip(tmp_path, compression, h5_filter):
    import h5py

    from pipelines.results_file import CoupleResults, read_results, write_results

    rng = np.random.default_rng(0)
    big = rng.standard_normal((2, 400, 6, 6)) + 1j * rng.standard_normal((2, 400, 6, 6))  # above the 64 kB threshold
    big = big[:, :, None, :, None, :]  # one CMG: [T, F, cmg, load, source, input]
    res = CoupleResults({"gimbal_angle_deg": np.array([0.0, 90.0]), "frequency_hz": np.linspace(1, 300, 400),
                         "cmg/name": np.array(["cmg"]), "flexible/load_transfer": big,
                         "rigid/reaction_load_fundamental": big[:, 0, :, :, 0, 0]}, {})
    path = write_results(tmp_path / "r.h5", res, compression)
    with h5py.File(path) as f:
        assert f["flexible/load_transfer"].compression == h5_filter
    back = read_results(path)
    assert np.array_equal(back.datasets["flexible/load_transfer"], big)
    with pytest.raises(ValueError, match="compression"):
        write_results(tmp_path / "x.h5", res, "zstd")


def test_other_part_topologies_go_to_the_engine(plate, monkeypatch):
    """A bracket with one more rigid point is not the topology written out: the engine couples it."""
    p = cmg.CMGParams.default()
    make = cmg.bracket_part
    monkeypatch.setattr(cmg, "bracket_part", lambda params: replace(
        make(params), rigid_points={**make(params).rigid_points, "sensor": np.array([0.05, 0.0, 0.0])}))
    f = np.array([10.0, 100.0])
    H = plate.receptance(f)[:, :6, :6]
    with pytest.raises(closed_form.FastPathDeclined, match="topology"):
        closed_form.couple(one(p), np.zeros((1, 1)), f, [p.spin_rad_s], H)
    assert np.array_equal(transfers(p, np.array([0.0]), f, H).flexible_load,
                          transfers(p, np.array([0.0]), f, H, method="engine").flexible_load)


def test_chunks_and_threads_match_the_engine_and_each_other_bit_for_bit(plate, monkeypatch):
    """Several frequency chunks (stitched into the outputs) on two threads: the engine's result, and the
    one-thread result exactly (fixed chunks: the thread count only changes who computes which)."""
    p = cmg.CMGParams.default()
    theta = np.deg2rad([0.0, 130.0, 250.0])
    f = np.linspace(0.5, 300.0, 2 * closed_form.CHUNK_FREQUENCIES + 37)
    H = plate.receptance(f)[:, :6, :6]
    args = (one(p), theta[:, None], f, [p.spin_rad_s], H)
    a = closed_form.couple(*args, threads=1)
    b = closed_form.couple(*args, threads=2)
    two = [b.mount_load[:, :, 0, :, 0], b.mount_accel[:, :, 0, :, 0], b.rigid_load[:, :, 0]]
    assert all(np.array_equal(x, y) for x, y in zip((a.mount_load, a.mount_accel, a.rigid_load),
                                                    (b.mount_load, b.mount_accel, b.rigid_load)))
    engine = transfers(p, theta, f, H, method="engine")
    errs = [rel(c, getattr(engine, k)) for c, k in zip(two, ("flexible_load", "flexible_accel", "rigid_load"))]
    print("chunked closed form vs engine:", [f"{e:.1e}" for e in errs])
    assert max(errs) < 1e-10
    monkeypatch.setattr(closed_form, "CONDITION_LIMIT", 1.0)  # a declining chunk stops both threads
    with pytest.raises(closed_form.FastPathDeclined):
        closed_form.couple(*args, threads=2)

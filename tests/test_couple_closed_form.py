"""The closed-form CMG-on-base coupling (pipelines.cmg_receptance) against the generic engine and LAPACK."""

from dataclasses import replace

import numpy as np
import pytest

import cmg
from common.dynamics import dynamic_stiffness, dynamic_stiffness_entry_major
from common.rotations import block_rotation, rotation_y
from coupling import batched as bt
from fem.plate_file import read_plate
from pipelines import cmg_receptance
from pipelines.cmg_plate import harmonic_response, transfers


def rel(a, b):
    return float(np.abs(a - b).max() / np.abs(b).max())


@pytest.fixture(scope="module")
def plate(coarse_plate_file):
    return read_plate(coarse_plate_file)


def test_unpivoted_solve_flags_and_the_checked_solve_redoes_samples_that_need_row_exchanges():
    rng = np.random.default_rng(5)
    n = 300
    A = rng.standard_normal((n, 6, 6)) + 1j * rng.standard_normal((n, 6, 6)) + 4 * np.eye(6)
    A[5, 0, 0] = 0.0  # no elimination without a row exchange
    A[6, 0, 0] = 1e-9  # a tiny first pivot: huge growth
    B = rng.standard_normal((n, 6, 6)) + 1j * rng.standard_normal((n, 6, 6))
    ref = np.linalg.solve(A, B)
    X, growth, _ = bt.solve_unpivoted(bt.entry_major(A), bt.entry_major(B))
    ok = growth <= cmg_receptance.GROWTH_LIMIT
    assert not ok[5] and not ok[6] and ok.sum() >= n - 10
    assert rel(bt.transpose_samples(X)[ok], ref[ok]) < 1e-13
    y = cmg_receptance._solve_entry_major(bt.entry_major(A), bt.entry_major(B), "test")  # LAPACK where flagged
    assert rel(bt.transpose_samples(y), ref) < 1e-13


def test_entry_major_dynamic_stiffness_equals_the_stacked_formula():
    rng = np.random.default_rng(1)
    M, K, C = (rng.standard_normal((5, 5)) for _ in range(3))
    K[1, 3] = K[3, 1] = M[1, 3] = M[3, 1] = C[1, 3] = C[3, 1] = 0.0
    G = rng.standard_normal((7, 5, 5))  # one gyroscopic matrix per sample
    w = np.linspace(1.0, 50.0, 7)
    ref = dynamic_stiffness(w, M, K, C, G)
    Z = dynamic_stiffness_entry_major(w, M, K, C, G)
    assert np.array_equal(bt.transpose_samples(Z), ref)


def test_rotation_terms_rebuild_the_gimbal_rotation():
    theta = np.deg2rad(np.array([0.0, 17.0, 90.0, 133.0, 250.0, 330.0]))
    R0, Rc, Rs = cmg_receptance.rotation_terms()
    R = R0 + np.cos(theta)[:, None, None] * Rc + np.sin(theta)[:, None, None] * Rs
    assert np.abs(R - block_rotation(rotation_y(theta))).max() == 0.0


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
    monkeypatch.setattr(cmg_receptance, "PIVOT_RATIO_LIMIT", 1.0)
    with pytest.raises(cmg_receptance.FastPathDeclined, match="condition estimate"):
        cmg_receptance.couple(p, theta, f, p.spin_rad_s, H)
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
    res = CoupleResults(np.array([0.0, 90.0]), 6000.0, np.linspace(1, 300, 400),
                        {"flexible/load_transfer": big, "rigid/reaction_load_fundamental": big[:, 0, :, 0]}, {})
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
    with pytest.raises(cmg_receptance.FastPathDeclined, match="topology"):
        cmg_receptance.couple(p, np.array([0.0]), f, p.spin_rad_s, H)
    assert np.array_equal(transfers(p, np.array([0.0]), f, H).flexible_load,
                          transfers(p, np.array([0.0]), f, H, method="engine").flexible_load)


def test_chunks_and_threads_match_the_engine_and_each_other_bit_for_bit(plate, monkeypatch):
    """Several frequency chunks (stitched into the outputs) on two threads: the engine's result, and the
    one-thread result exactly (fixed chunks: the thread count only changes who computes which)."""
    p = cmg.CMGParams.default()
    theta = np.deg2rad([0.0, 130.0, 250.0])
    f = np.linspace(0.5, 300.0, 2 * cmg_receptance.CHUNK_FREQUENCIES + 37)
    H = plate.receptance(f)[:, :6, :6]
    one = cmg_receptance.couple(p, theta, f, p.spin_rad_s, H, threads=1)
    two = cmg_receptance.couple(p, theta, f, p.spin_rad_s, H, threads=2)
    assert all(np.array_equal(a, b) for a, b in zip(one, two))
    engine = transfers(p, theta, f, H, method="engine")
    errs = [rel(c, getattr(engine, k)) for c, k in zip(two, ("flexible_load", "flexible_accel", "rigid_load"))]
    print("chunked closed form vs engine:", [f"{e:.1e}" for e in errs])
    assert max(errs) < 1e-10
    monkeypatch.setattr(cmg_receptance, "PIVOT_RATIO_LIMIT", 1.0)  # a declining chunk stops both threads
    with pytest.raises(cmg_receptance.FastPathDeclined):
        cmg_receptance.couple(p, theta, f, p.spin_rad_s, H, threads=2)


def test_sparse_unpivoted_solve_equals_lapack_and_flags_what_needs_row_exchanges():
    """The structural-zero elimination (the dynamic stiffness of substructure I) against LAPACK."""
    rng = np.random.default_rng(8)
    n = 400
    S = np.zeros((n, 12, 12), dtype=complex)
    i = np.arange(12)
    S[:, i, i] = rng.uniform(1, 2, (n, 12)) + 0.1j
    S[:, i[:-1], i[1:]] = S[:, i[1:], i[:-1]] = -0.4 * rng.uniform(0.5, 1, (n, 11))
    S[:, 0, 11] = 0.9  # fill-in across the whole last column
    S[3, 0, 0] = 1e-10  # a tiny first pivot: huge growth, must be flagged
    E = np.zeros((n, 12, 6))
    E[:, 6 + np.arange(6), np.arange(6)] = 1.0
    M = np.concatenate([bt.entry_major(S), bt.entry_major(E.astype(complex))], axis=1)
    X, growth, _ = bt.solve_unpivoted_sparse_in_place(M, np.any(M != 0, axis=2))
    ok = growth <= cmg_receptance.GROWTH_LIMIT
    assert not ok[3] and ok.sum() >= n - 5
    assert rel(bt.transpose_samples(X)[ok], np.linalg.solve(S, E)[ok]) < 1e-13
    # the checked entry-major solve re-solves the flagged sample with LAPACK
    Y = cmg_receptance._solve_entry_major(bt.entry_major(S), bt.entry_major(E.astype(complex)), "test")
    assert rel(bt.transpose_samples(Y), np.linalg.solve(S, E)) < 1e-13
    S[7, 5] = S[7, 4]  # two equal rows: exactly singular
    with pytest.raises(cmg_receptance.FastPathDeclined, match="test|singular"):
        cmg_receptance._solve_entry_major(bt.entry_major(S), bt.entry_major(E.astype(complex)), "test")

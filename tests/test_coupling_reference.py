"""Coupling engine vs the directly assembled and inverted system (1e-9 relative)."""

import numpy as np
import pytest

import test_coupling_lumped as lm
from coupling import Assembly, Connection, CouplingError, Substructure, decouple, rotation_y

TOL = 1e-9
F = lm.FREQ


def three_body(seed=0, R1=None, R2=None, R3=None):
    """A (gyroscopic, free) -flex(R1)- B (free) -rigid(R2)- C (grounded), and A.p0 -rigid 3-DOF(R3)- C.p1."""
    rng = np.random.default_rng(seed)
    A = lm.random_lumped(rng, "A", 2, gyroscopic=True)
    B = lm.random_lumped(rng, "B", 2)
    C = lm.random_lumped(rng, "C", 2, grounded=True)
    K1 = lm.random_spring(rng, kt=(1e6, 5e6), kr=(1e4, 5e4))
    joints = [
        lm.RefJoint((0, "p1", None, R1), (1, "p0", None, None), K1, 3e-4 * K1),
        lm.RefJoint((1, "p1", None, None), (2, "p0", None, R2)),
        lm.RefJoint((0, "p0", [0, 1, 2], R3), (2, "p1", [0, 1, 2], None)),
    ]
    return [A, B, C], joints


def engine(subs, joints, **kw):
    return Assembly([s.substructure(F) for s in subs],
                    [lm.engine_connection(subs, j, name=f"J{i}") for i, j in enumerate(joints)], **kw)


ALL = [("A", None), ("B", None), ("C", None)]


def test_three_substructures_rigid_flexible_frames():
    rng = np.random.default_rng(7)
    R = [lm.random_rotation(rng) for _ in range(3)]
    subs, joints = three_body(0, *R)
    Yref, lamref = lm.reference(subs, joints, F)
    asm = engine(subs, joints)
    Y = asm.receptance(ALL, ALL)
    assert lm.rel_err(Y, Yref) < TOL
    transfer = asm.interface_force_transfer(ALL)
    for i, lr in enumerate(lamref):
        assert lm.rel_err(transfer[f"J{i}"], lr) < TOL
    # one force vector: response and interface forces from one solve
    f = rng.standard_normal(36) + 1j * rng.standard_normal(36)
    res = asm.response(f, ALL, [("C", "p0"), ("A", "p1+RZ")])
    uref = Yref @ f
    assert lm.rel_err(res.displacement[..., None], np.r_[uref[:, 24:30].T, uref[:, 11:12].T].T[..., None]) < TOL
    for i, lr in enumerate(lamref):
        assert lm.rel_err(res.interface_forces[f"J{i}"][..., None], (lr @ f)[..., None]) < TOL


def test_selected_blocks_equal_full_matrix():
    subs, joints = three_body(3, R1=rotation_y(0.3))
    asm = engine(subs, joints)
    full = asm.receptance(ALL, ALL)
    blockY = asm.receptance([("C", "p1+UZ"), ("A", "p0")], [("B", ["p1+RX", "p0+UY"])])
    rows = [30 + 2] + list(range(6))
    cols = [12 + 9, 12 + 1]
    assert lm.rel_err(blockY, full[:, rows][:, :, cols]) < 1e-12


def test_batched_frame_rotation_gives_one_result_per_angle():
    theta = np.deg2rad(np.arange(0, 360, 90.0))
    subs, joints = three_body(1)
    joints[0].a = (0, "p1", None, rotation_y(theta))  # batched R (4, 3, 3) on side a of J0
    asm = engine(subs, joints)
    assert asm.batch_shape == (4,)
    Y = asm.receptance(ALL, ALL)
    lam = asm.interface_force_transfer(ALL)
    f = np.arange(36.0)
    res = asm.response(f, ALL, ALL)
    assert Y.shape == (4, F.size, 36, 36)
    for t, th in enumerate(theta):
        joints[0].a = (0, "p1", None, rotation_y(th))
        Yref, lamref = lm.reference(subs, joints, F)
        assert lm.rel_err(Y[t], Yref) < TOL
        assert lm.rel_err(lam["J0"][t], lamref[0]) < TOL
        assert lm.rel_err(res.displacement[t][..., None], (Yref @ f)[..., None]) < TOL


def test_batched_forces_broadcast():
    subs, joints = three_body(2)
    asm = engine(subs, joints)
    f = np.random.default_rng(0).standard_normal((5, 1, 6))
    res = asm.response(f, ("A", "p0"), ("C", "p0"))
    assert res.displacement.shape == (5, F.size, 6)
    H = asm.receptance(("C", "p0"), ("A", "p0"))
    assert lm.rel_err(res.displacement[..., None], (H @ f[..., None])) < 1e-12


def test_order_independence():
    """Coupling A with B, then the result with C equals coupling all at once."""
    rng = np.random.default_rng(11)
    subs, joints = three_body(4, lm.random_rotation(rng), lm.random_rotation(rng), lm.random_rotation(rng))
    SA, SB, SC = (s.substructure(F) for s in subs)
    at_once = engine(subs, joints)
    AB = Assembly([SA, SB], [lm.engine_connection(subs, joints[0])]).coupled("AB")
    assert AB.dof_labels[0] == "A/p0+UX"
    j1, j2 = joints[1], joints[2]
    c1 = Connection(("AB", "B/p1"), ("C", "p0"), frame_b=j1.b[3])
    c2 = Connection(("AB", ["A/p0+UX", "A/p0+UY", "A/p0+UZ"]), ("C", ["p1+UX", "p1+UY", "p1+UZ"]), frame_a=j2.a[3])
    stepwise = Assembly([AB, SC], [c1, c2])
    Y1 = stepwise.receptance([("AB", None), ("C", None)], [("AB", "A/p1"), ("C", "p1")])
    Y2 = at_once.receptance(ALL, [("A", "p1"), ("C", "p1")])
    assert lm.rel_err(Y1, Y2) < TOL
    # same result when listing substructures and connections in another order
    rev = Assembly([SC, SB, SA], [lm.engine_connection(subs, j) for j in joints[::-1]])
    assert lm.rel_err(rev.receptance(ALL, ALL), at_once.receptance(ALL, ALL)) < 1e-11


def test_stiff_joint_tends_to_rigid():
    rng = np.random.default_rng(5)
    subs, joints = three_body(5, lm.random_rotation(rng))
    rigid = list(joints)
    rigid[0] = lm.RefJoint(joints[0].a, joints[0].b)
    Yrigid = engine(subs, rigid).receptance(ALL, ALL)
    K0, errs = joints[0].K, []
    for scale in (1e2, 1e4, 1e6, 1e8):
        joints[0].K, joints[0].C = scale * K0, scale * 1e-4 * K0
        errs.append(lm.rel_err(engine(subs, joints).receptance(ALL, ALL), Yrigid))
    assert errs[0] > 1e-2  # the joint matters at all
    for e0, e1 in zip(errs, errs[1:]):
        assert 0.5e-2 * e0 < e1 < 2e-2 * e0  # converges like 1/k
    assert errs[-1] < 1e-6


def test_joint_receptance_is_exactly_as_given():
    """Elongation T_A u_A - T_B u_B equals Gamma lambda; impedance, K/C and receptance inputs agree."""
    rng = np.random.default_rng(8)
    Ra, Rb = lm.random_rotation(rng), lm.random_rotation(rng)
    subs, joints = three_body(6, Ra)
    joints[0].b = (1, "p0", None, Rb)
    asm = engine(subs, joints)
    f = rng.standard_normal(36)
    res = asm.response(f, ALL, [("A", "p1"), ("B", "p0")])
    u_a, u_b = res.displacement[:, :6], res.displacement[:, 6:]
    elong = u_a @ lm.blk(Ra).T - u_b @ lm.blk(Rb).T
    w = 2 * np.pi * F
    Z = joints[0].K + 1j * w[:, None, None] * joints[0].C
    lam = res.interface_forces["J0"]
    assert lm.rel_err(elong[..., None], np.linalg.solve(Z, lam[..., None])) < 1e-10
    # the same joint as impedance Z[F], and as receptance Gamma[F]
    base = asm.receptance(ALL, ALL)
    S = [s.substructure(F) for s in subs]
    for kw in ({"impedance": Z}, {"receptance": np.linalg.inv(Z)}):
        c0 = Connection(("A", "p1"), ("B", "p0"), frame_a=Ra, frame_b=Rb, **kw)
        others = [lm.engine_connection(subs, j) for j in joints[1:]]
        assert lm.rel_err(Assembly(S, [c0] + others).receptance(ALL, ALL), base) < 1e-12
    # force_on gives the load on each side in its own coordinates: equal and opposite
    conn = asm.connections["J0"]
    on_b = conn.force_on("b", lam) @ lm.blk(Rb).T
    on_a = conn.force_on("a", lam) @ lm.blk(Ra).T
    assert np.allclose(on_a, -on_b, rtol=0, atol=1e-12 * np.abs(lam).max())


def test_ground_connection_equals_constrained_system():
    rng = np.random.default_rng(9)
    A = lm.random_lumped(rng, "A", 2, gyroscopic=True)
    B = lm.random_lumped(rng, "B", 2)
    R = lm.random_rotation(rng)
    Kg = lm.random_spring(rng)
    joints = [
        lm.RefJoint((0, "p1", None, None), (1, "p0", None, None)),
        lm.RefJoint((1, "p1", None, R), None),                       # rigid to ground, rotated
        lm.RefJoint((0, "p0", [3, 4, 5], None), None, Kg[3:, 3:], 1e-4 * Kg[3:, 3:]),  # torsional springs
    ]
    Yref, lamref = lm.reference([A, B], joints, F)
    asm = engine([A, B], joints)
    both = [("A", None), ("B", None)]
    assert lm.rel_err(asm.receptance(both, both), Yref) < TOL
    tr = asm.interface_force_transfer(both)
    for i, lr in enumerate(lamref):
        assert lm.rel_err(tr[f"J{i}"], lr) < TOL
    # rigidly grounded DOFs do not move (up to round-off of the uncoupled receptance)
    u = asm.receptance(("B", "p1"), both)
    assert np.abs(u).max() < 1e-12 * np.abs(asm.substructures["B"].receptance).max()


def test_blocked_force_is_reaction_on_ground():
    """A single free mass on a rigid base: the blocked force equals the applied force."""
    M = np.diag([2.0, 2.0, 2.0, 0.1, 0.1, 0.1])
    sub = Substructure.from_matrices("body", F, [f"c+{d}" for d in ("UX", "UY", "UZ", "RX", "RY", "RZ")],
                                     M, np.zeros((6, 6)))
    asm = Assembly([sub], [Connection.to_ground(("body", "c"))])
    f = np.array([1.0, -2.0, 3.0, 0.1, 0.2, 0.3])
    res = asm.response(f, ("body", "c"), ("body", "c"))
    assert np.allclose(res.interface_forces["body-ground"], f, rtol=1e-12, atol=1e-12)
    assert np.abs(res.displacement).max() < 1e-15


def test_decoupling_round_trip():
    rng = np.random.default_rng(12)
    A = lm.random_lumped(rng, "A", 2, gyroscopic=True)
    B = lm.random_lumped(rng, "B", 2, grounded=True)
    K = lm.random_spring(rng)
    joints = [
        lm.RefJoint((0, "p1", None, lm.random_rotation(rng)), (1, "p0", None, None), K, 1e-4 * K),
        lm.RefJoint((0, "p0", [0, 1, 2], None), (1, "p1", [0, 1, 2], lm.random_rotation(rng))),
    ]
    conns = [lm.engine_connection([A, B], j) for j in joints]
    # exact assembled FRF (reference) -> decoupled A, on the whole grid
    Yref, _ = lm.reference([A, B], joints, F)
    SA, SB = A.substructure(F), B.substructure(F)
    back = decouple(Substructure("A", F, Yref[:, :12, :12], SA.dof_labels), SB, conns)
    assert back.name == "A" and back.dof_labels == SA.dof_labels
    assert lm.rel_err(back.receptance, SA.receptance) < TOL
    # engine round trip couple -> decouple. Below ~10 Hz the free body A
    # (receptance ~ 1/w^2) is 1e4 times more flexible than the grounded
    # assembly, which amplifies the coupling round-off by as much; start at 17 Hz.
    Fh = F[1:]
    SA, SB = A.substructure(Fh), B.substructure(Fh)
    AB = Assembly([SA, SB], conns).coupled("A", dofs=("A", None))
    assert AB.dof_labels == SA.dof_labels
    assert lm.rel_err(decouple(AB, SB, conns).receptance, SA.receptance) < TOL


def test_speed_sweep_paired_samples_nonmonotonic():
    """Frequency axis as a sample axis: per-sample gyroscopic matrix, non-monotonic grid."""
    subs, joints = three_body(14)
    fs = np.array([100.0, 40.0, 250.0, 40.0, 5.0])
    spin = np.array([1.0, 0.2, 3.0, 0.7, 0.0])
    G0 = subs[0].G
    A = subs[0]
    SA = Substructure.from_matrices("A", fs, A.labels, A.M, A.K, A.C, spin[:, None, None] * G0)
    others = [s.substructure(fs + 1e-3) for s in subs[1:]]  # grids differ on purpose
    conns = [lm.engine_connection(subs, j) for j in joints]
    with pytest.raises(CouplingError, match="check_grid=False"):
        Assembly([SA] + others, conns)
    others = [s.substructure(fs) for s in subs[1:]]
    Y = Assembly([SA] + others, conns, check_grid=False).receptance(ALL, ALL)
    for i, (f, s) in enumerate(zip(fs, spin)):
        subs[0].G = s * G0
        Yref, _ = lm.reference(subs, joints, [f])
        assert lm.rel_err(Y[i], Yref[0]) < TOL


def test_redundant_interface_error_and_tsvd():
    subs, joints = three_body(15)
    S = [s.substructure(F) for s in subs]
    conns = [lm.engine_connection(subs, j, name=f"J{i}") for i, j in enumerate(joints)]
    dup = Connection(("B", "p1"), ("C", "p0"), name="again")
    with pytest.raises(CouplingError, match="used .*also in connection"):
        Assembly(S, conns + [dup])
    with pytest.raises(CouplingError, match="redundant"):
        Assembly(S, conns + [dup], allow_shared_dofs=True).receptance(ALL, ALL)
    asm = Assembly(S, conns + [dup], allow_shared_dofs=True, tsvd_rcond=1e-10)
    Y = asm.receptance(ALL, ALL)
    Yref, lamref = lm.reference(subs, joints, F)
    assert lm.rel_err(Y, Yref) < 1e-8
    tr = asm.interface_force_transfer(ALL)
    # the redundant constraint shares the load: the sum is the true interface force
    assert lm.rel_err(tr["J1"] + tr["again"], lamref[1]) < 1e-8
    assert np.all(asm.interface_condition > 1e12)


def test_from_matrices_matches_direct_inverse():
    rng = np.random.default_rng(16)
    s = lm.random_lumped(rng, "A", 2, gyroscopic=True)
    w = 2 * np.pi * F[:, None, None]
    Yd = np.linalg.inv(s.K - w**2 * s.M + 1j * w * (s.C + s.G))
    assert lm.rel_err(s.substructure(F).receptance, Yd) < 1e-12


def test_batched_receptances_joints_and_frames_pair_up():
    """Batch dims of Y, of joint stiffness and of frames broadcast together (entry by entry)."""
    rng = np.random.default_rng(17)
    subs, joints = three_body(18)
    S = [s.substructure(F) for s in subs]
    # two variants of B (stiffer copy), two joint stiffnesses, two frames: all paired on axis 0
    B2 = subs[1].K * 1.7
    YB = np.stack([S[1].receptance, Substructure.from_matrices("B", F, subs[1].labels, subs[1].M, B2, subs[1].C).receptance])
    SB = Substructure("B", F, YB, S[1].dof_labels)
    K = np.stack([joints[0].K, 3 * joints[0].K])[:, None]       # (2, 1, 6, 6)
    R = np.stack([lm.random_rotation(rng), lm.random_rotation(rng)])  # (2, 3, 3)
    conns = [Connection(("A", "p1"), ("B", "p0"), frame_a=R, stiffness=K, damping=3e-4 * K, name="J0")]
    conns += [lm.engine_connection(subs, j, name=f"J{i + 1}") for i, j in enumerate(joints[1:])]
    asm = Assembly([S[0], SB, S[2]], conns)
    assert asm.batch_shape == (2,)
    Y = asm.receptance(ALL, ALL)
    for b in range(2):
        subs[1].K = subs[1].K if b == 0 else B2
        joints[0].K, joints[0].C = K[b, 0], 3e-4 * K[b, 0]
        joints[0].a = (0, "p1", None, R[b])
        Yref, _ = lm.reference(subs, joints, F)
        assert lm.rel_err(Y[b], Yref) < TOL


def test_substructure_frame_equals_connection_frame():
    rng = np.random.default_rng(19)
    R = lm.random_rotation(rng)
    subs, joints = three_body(20)
    S = [s.substructure(F) for s in subs]
    c_frame = Connection(("A", "p1"), ("B", "p0"), frame_a=R, stiffness=joints[0].K, damping=joints[0].C)
    c_plain = Connection(("A", "p1"), ("B", "p0"), stiffness=joints[0].K, damping=joints[0].C)
    others = [lm.engine_connection(subs, j) for j in joints[1:2]]
    Y1 = Assembly(S, [c_frame] + others).receptance(("C", None), ("C", None))
    Y2 = Assembly([S[0].transformed(R)] + S[1:], [c_plain] + others).receptance(("C", None), ("C", None))
    assert lm.rel_err(Y1, Y2) < 1e-12
    # a (3, 3) rotation and the equivalent (6, 6) point transformation agree
    c6 = Connection(("A", "p1"), ("B", "p0"), frame_a=lm.blk(R), stiffness=joints[0].K, damping=joints[0].C)
    Y3 = Assembly(S, [c6] + others).receptance(("C", None), ("C", None))
    assert lm.rel_err(Y3, Y1) < 1e-14


def test_offset_transformation_blocked_load_obeys_statics():
    """A T6 with a rigid offset moves the connection point: the blocked moment about P is M - r x F."""
    r = np.array([0.02, -0.01, 0.15])  # P relative to the body point c
    L = np.block([[np.eye(3), -lm.skew(r)], [np.zeros((3, 3)), np.eye(3)]])
    M = np.diag([3.0, 3.0, 3.0, 0.03, 0.03, 0.04])
    body = Substructure.from_matrices("body", F, [f"c+{d}" for d in ("UX", "UY", "UZ", "RX", "RY", "RZ")],
                                      M, np.zeros((6, 6)))
    asm = Assembly([body], [Connection.to_ground(("body", "c"), frame_a=L, name="base")])
    load = np.array([1.0, 2.0, -0.5, 0.1, 0.0, 0.3])
    lam = asm.response(load, ("body", "c")).interface_forces["base"]
    expected = np.r_[load[:3], load[3:] - np.cross(r, load[:3])]
    assert np.allclose(lam, expected, rtol=1e-10, atol=1e-12)


def test_without_connections_the_receptance_is_block_diagonal():
    subs, _ = three_body(21)
    S = [s.substructure(F) for s in subs]
    asm = Assembly(S, [])
    assert asm.n_interface == 0
    assert lm.rel_err(asm.receptance(("B", None), ("B", None)), S[1].receptance) < 1e-15
    assert np.all(asm.receptance(("A", "p0"), ("C", "p1")) == 0)

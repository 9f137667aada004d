"""Free-free and partly supported plates, modes-only plates, mode types, reproducible builds.

References: the rigid-body mass matrix at the mount from closed-form mass
and inertia of the rectangle (not from the FE mass matrix); the direct
harmonic solve on the singular free system; the number of rigid-body
motions an edge set leaves, counted by hand; the in-plane eigenproblem of
the (u, v) field alone for the flags.
"""

import h5py
import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from fem.build import build
from fem.config import PlateConfig
from fem.frf import direct_frf, modal_frf, static_solutions
from fem.solvers import SingularStiffness
from fem.laminate import ahsp
from fem.plate_file import read_plate, write_plate
from pipelines import build_plate, couple

COARSE = ["mesh.element_size=0.1", "mesh.edge_size=0.025", "frequency.step_hz=5.0", "output.vtu=false", "output.png=false"]
FREE = COARSE + ['boundary.default="free"']
SPOT_HZ = np.array([2.5, 60.0, 137.5, 206.0, 300.0])  # > 0 Hz; 206 Hz is next to the first flexible mode


@pytest.fixture(scope="module")
def free_build():
    return build(PlateConfig.load(overrides=FREE))


def rigid_mass_at_mount(lx, ly, center, lam):
    """Closed-form 6x6 rigid-body mass matrix of a uniform rectangular plate about (cx, cy, +h/2)."""
    I0, I1, I2 = lam.inertias()
    h = lam.thickness
    A = lx * ly
    m = I0 * A
    # COM at the mid-plane centre (symmetric laminate: I1 = 0); offset from the reference point
    c = np.array([lx / 2 - center[0], ly / 2 - center[1], -h / 2])
    # inertia about the COM: in-plane second moments of area times I0, rotary inertia I2 for rx, ry
    Jc = np.diag([I0 * A * ly**2 / 12 + I2 * A, I0 * A * lx**2 / 12 + I2 * A, I0 * A * (lx**2 + ly**2) / 12])
    S = np.array([[0, -c[2], c[1]], [c[2], 0, -c[0]], [-c[1], c[0], 0]])
    J = Jc + m * (c @ c * np.eye(3) - np.outer(c, c))  # parallel axis theorem
    return np.block([[m * np.eye(3), -m * S], [m * S, J]])


def test_rigid_body_mass_line_is_total_mass_and_inertia_at_mount(free_build):
    b = free_build
    assert b.free and b.n_rigid == 6 and b.mode_kind[:6] == ["rigid"] * 6
    assert np.all(b.modes.omega[:6] == 0.0) and b.modes.omega[6] > 2 * np.pi * 100
    phi = b.mount_shapes[:, :6]  # [6, 6] rigid-body modes at the mount
    mass_line = phi @ phi.T  # H_rigid = -mass_line / w^2
    ref = rigid_mass_at_mount(1.0, 0.5, (0.5, 0.25), ahsp())
    err = np.abs(np.linalg.inv(mass_line) - ref).max() / np.abs(ref).max()
    err_inv = np.abs(mass_line - np.linalg.inv(ref)).max() / np.abs(np.linalg.inv(ref)).max()
    print(f"\nrigid-body mass at the mount vs closed form: {err:.2e} (mass line {err_inv:.2e}); "
          f"m = {ref[0, 0]:.6f} kg, J = {np.diag(ref)[3:]}")
    assert err < 1e-6 and err_inv < 1e-6
    assert b.static_receptance is None and b.frequency_hz[0] > 0
    assert any("0 Hz omitted" in n for n in b.notes)


@pytest.mark.parametrize("model", ["modal_ratio", "loss_factor"])
def test_free_receptance_equals_direct_solve_on_the_singular_system(free_build, model):
    b = free_build
    m = b.model
    d = m.mount_dofs
    damping = b.damping if model == "modal_ratio" else type(b.damping)("loss_factor", 0.02)
    w = 2 * np.pi * SPOT_HZ
    Hd = direct_frf(m.Kr, m.Mr, d, w, damping, b.modes)
    Hm = modal_frf(w, b.modes.omega, b.mount_shapes, damping, b.residual, b.residual2)
    Hnorelief = modal_frf(w, b.modes.omega, b.mount_shapes, damping, None, None)
    diag = np.einsum("fii->fi", Hm) / np.einsum("fii->fi", Hd) - 1
    entry = np.abs(Hm - Hd).max(axis=(1, 2)) / np.abs(Hd).max(axis=(1, 2))
    e_nores = np.max(np.abs(np.einsum("fii->fi", Hnorelief) / np.einsum("fii->fi", Hd) - 1))
    print(f"\nfree plate, {model}: modal + elastic residual vs direct solve at {SPOT_HZ} Hz: "
          f"max diag rel err {np.abs(diag).max():.2e}, max entry err {entry.max():.2e}; without residual {e_nores:.2e}")
    assert np.abs(diag).max() < 1e-4 and entry.max() < 1e-4
    assert e_nores > 30 * np.abs(diag).max()


def test_singular_static_solves_raise(free_build):
    m = free_build.model
    with pytest.raises(SingularStiffness, match="singular"):
        static_solutions(m.Kr, m.mount_dofs, m.Mr)
    with pytest.raises(SingularStiffness, match="rigid-body freedom"):
        static_solutions(m.Kr, m.mount_dofs)
    with pytest.raises(SingularStiffness):
        direct_frf(m.Kr, m.Mr, m.mount_dofs, np.array([0.0]), free_build.damping,
                   free_build.modes)
    # an exactly singular K (a zero row) is caught too
    K = sp.diags([2.0, 1.0, 0.0]).tocsc()
    with pytest.raises(SingularStiffness):
        static_solutions(K, np.array([0]))
    # and a supported plate passes the check
    K = sp.diags([2.0, 1.0, 1e-6]).tocsc()
    np.testing.assert_allclose(static_solutions(K, np.array([2]))[:, 0], [0, 0, 1e6])


@pytest.mark.parametrize("edges, n_rigid", [
    ({}, 6),
    ({"left": "simply_supported"}, 3),  # translation normal to the edge, rotation about it, in-plane rotation
    ({"left": "clamped"}, 0),
    ({"left": "simply_supported", "right": "simply_supported"}, 1),  # translation along x only
])
def test_rigid_body_count_of_partly_supported_plates(edges, n_rigid):
    cfg = PlateConfig.load(overrides=["mesh.element_size=0.125", "mounts=[]", "modes.min_modes=4",
                                      "frequency.step_hz=50.0", 'boundary.default="free"',
                                      "boundary.edges={" + ", ".join(f'{k}="{v}"' for k, v in edges.items()) + "}"])
    b = build(cfg)
    assert b.n_rigid == n_rigid, b.modes.frequency_hz[:8]
    assert b.free == (n_rigid > 0)
    assert b.modes.frequency_hz[n_rigid] > 10.0  # the first flexible mode is clearly flexible


def test_modes_only_plate_flags_in_plane_modes_and_couple_refuses(tmp_path, capsys):
    b = build(PlateConfig.load(overrides=FREE + ["mounts=[]"]))
    out = write_plate(tmp_path / "modes.h5", b)
    summary = build_plate.summary_table(b, out, {})
    assert "modes only" in summary and "in-plane modes" in summary
    p = read_plate(out)
    assert not p.has_mounts and p.H is None and p.free and p.rigid_body_modes == 6
    with h5py.File(out) as f:
        kind = [k.decode() if isinstance(k, bytes) else str(k) for k in f["modes/kind"][()]]
        freq = f["modes/natural_frequency"][()]
        assert "frf" not in f and "craig_bampton" not in f
    # independent reference: the in-plane modes of a symmetric laminate are those of the (u, v) field alone
    m = b.model
    N = m.n_nodes
    Kuv, Muv = m.K[: 2 * N, : 2 * N].tocsc(), m.M[: 2 * N, : 2 * N].tocsc()
    lam = spla.eigsh(Kuv, k=12, M=Muv, sigma=-1.0, which="LM")[0]
    f_uv = np.sqrt(np.clip(np.sort(lam), 0, None)) / (2 * np.pi)
    f_uv = f_uv[f_uv > 1.0]  # drop the 3 in-plane rigid-body modes
    inplane = freq[[k == "in-plane" for k in kind]]
    assert len(inplane) >= 2
    np.testing.assert_allclose(inplane, f_uv[: len(inplane)], rtol=1e-6)
    bending = freq[[k == "bending" for k in kind]]
    assert not np.any(np.isclose(bending[:, None], f_uv[None, : len(inplane) + 3], rtol=1e-6))
    rc = couple.main(["--plate", str(out), "--out", str(tmp_path / "c"), "--quiet", "--no-plots", "--allow-stale"])
    err = capsys.readouterr().err
    assert rc == 2 and "has no mounts" in err and "Traceback" not in err
    assert not (tmp_path / "c").exists() or not any((tmp_path / "c").iterdir())


def test_identical_builds_give_identical_arrays(tmp_path, free_build):
    """Fixed Lanczos start vector + eigenspace sign/basis rule: bitwise-equal rebuilds, symmetric shapes included."""
    cfg = PlateConfig.load(overrides=FREE)  # free plate: a 6-fold rigid-body eigenspace and symmetric shapes
    a, b = free_build, build(cfg)  # the module's build and a second one of the same configuration
    np.testing.assert_array_equal(a.modes.shapes, b.modes.shapes)
    np.testing.assert_array_equal(a.H, b.H)
    np.testing.assert_array_equal(a.craig_bampton.M_bq, b.craig_bampton.M_bq)
    pa, pb = write_plate(tmp_path / "a.h5", a), write_plate(tmp_path / "b.h5", b)
    with h5py.File(pa) as fa, h5py.File(pb) as fb:
        for name in ("modes/shapes", "modes/mount_shapes", "frf/H", "craig_bampton/M_bq"):
            np.testing.assert_array_equal(fa[name][()], fb[name][()])


def test_couple_runs_on_a_free_plate(tmp_path, free_build, capsys):
    path = write_plate(tmp_path / "free.h5", free_build)
    rc = couple.main(["--plate", str(path), "--out", str(tmp_path / "c"), "--quiet", "--no-plots",
                      "--angles", "0,90", "--sweep", "100:6000:100"])
    assert rc == 0, capsys.readouterr().err
    with h5py.File(tmp_path / "c" / "results.h5") as f:
        load = f["flexible/reaction_load_fundamental"][()]
        assert np.all(np.isfinite(load)) and np.abs(load).max() > 0

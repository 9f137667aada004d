"""Mesh convergence of the default plate (clamped AHSP, 0.1 m rigid footprint
at the centre): frequencies and mount receptances converge monotonically on
uniformly refined meshes, the observed orders are reported, and the default
(graded) mesh is within 0.5 % of the Richardson-extrapolated values. A
single-node mount, by contrast, does not converge."""

import numpy as np
import pytest

from fem.build import make_mesh
from fem.config import PlateConfig
from fem.constraints import build_reduction
from fem.laminate import ahsp
from fem.mesh import rectangle
from fem.modal import normal_modes
from fem.model import PlateModel
from fem.mounts import Footprint
from fem.solvers import SPDFactor

FOOTPRINT = Footprint("mount", "square", 0.1, (0.5, 0.25))
H_UNIFORM = (0.05, 0.025, 0.0125)
NAMES = [f"f{i + 1}" for i in range(6)] + [f"G0_{d}" for d in ("UX", "UY", "UZ", "RX", "RY", "RZ")] + [
    f"G100_{d}" for d in ("UX", "UY", "UZ", "RX", "RY", "RZ")
]


def solve_dofs(K, M, dofs, omega):
    """Undamped receptance diagonal at ``dofs`` at ``omega`` rad/s by a direct sparse solve
    (``omega`` below the first natural frequency, so ``K - omega^2 M`` is positive definite)."""
    rhs = np.zeros((K.shape[0], len(dofs)))
    rhs[dofs, np.arange(len(dofs))] = 1.0
    X = SPDFactor((K - omega**2 * M).tocsc()).solve(rhs)
    return X[dofs, np.arange(len(dofs))]


def uniform_mesh(h):
    return rectangle(1.0, 0.5, [FOOTPRINT], element_size=h, edge_size=h, growth=1.0)


def footprint_model(mesh):
    return PlateModel.build(mesh, ahsp(), {k: "clamped" for k in mesh.boundaries}, [FOOTPRINT])


def mount_quantities(pm):
    """[f1..f6 (Hz), static diag receptance (6), 100 Hz diag receptance (6)] for the footprint mount of model ``pm``."""
    d = pm.mount_dofs
    f = normal_modes(pm.Kr, pm.Mr, cutoff_hz=0.0, min_modes=6).frequency_hz[:6]
    return np.concatenate([f, solve_dofs(pm.Kr, pm.Mr, d, 0.0), solve_dofs(pm.Kr, pm.Mr, d, 2 * np.pi * 100.0)])


def richardson(q):
    """Observed order p and extrapolated value from three levels with refinement ratio 2."""
    d1, d2 = q[1] - q[0], q[2] - q[1]
    p = np.log2(d1 / d2)
    return p, q[2] + d2 / (2.0**p - 1.0)


@pytest.fixture(scope="module")
def uniform_models():
    """(mesh, footprint model) per uniform level ``H_UNIFORM``, shared by the tests of this module."""
    meshes = [uniform_mesh(h) for h in H_UNIFORM]
    return [(mesh, footprint_model(mesh)) for mesh in meshes]


@pytest.fixture(scope="module")
def uniform_levels(uniform_models):
    return np.array([mount_quantities(pm) for _, pm in uniform_models])


def test_mount_quantities_converge_and_default_mesh_is_within_half_percent(uniform_levels):
    q = uniform_levels
    default = mount_quantities(footprint_model(make_mesh(PlateConfig.load())))
    d1, d2 = q[1] - q[0], q[2] - q[1]
    rows = []
    for j, name in enumerate(NAMES):
        p, ext = richardson(q[:, j])
        err = default[j] / ext - 1
        rows.append((name, q[0, j], q[1, j], q[2, j], p, ext, default[j], err))
    print("\nquantity     h=0.05        h=0.025       h=0.0125      order   extrapolated  default      default err")
    for r in rows:
        print(f"{r[0]:<9s} {r[1]:13.6e} {r[2]:13.6e} {r[3]:13.6e} {r[4]:6.2f} {r[5]:13.6e} {r[6]:13.6e} {100 * r[7]:+.3f} %")
    # monotone: same sign of successive changes, and shrinking
    assert np.all(np.sign(d1) == np.sign(d2)), "non-monotone convergence"
    assert np.all(np.abs(d2) < np.abs(d1))
    orders = np.array([r[4] for r in rows])
    assert np.all(orders > 0.9), orders
    # footprint-edge singularity: receptances converge at order ~1.1-1.6 on uniform meshes
    assert np.all(orders[6:] < 2.0)
    assert np.max(np.abs([r[7] for r in rows])) < 5e-3


def test_bare_plate_frequencies_converge_at_high_order():
    """Without the footprint singularity the Q9/MITC9 frequencies converge at order ~4."""
    fs = []
    for n in (4, 8, 16):
        mesh = rectangle(1.0, 0.5, [], element_size=0.5 / n, growth=1.0)
        pm = PlateModel.build(mesh, ahsp(), {k: "clamped" for k in mesh.boundaries})
        fs.append(normal_modes(pm.Kr, pm.Mr, cutoff_hz=0.0, min_modes=3).frequency_hz[:3])
    fs = np.array(fs)
    p = np.log2((fs[1] - fs[0]) / (fs[2] - fs[1]))
    print("bare clamped plate f1..f3 [Hz]", fs[-1].round(3), "observed orders", p.round(2))
    assert np.all(p > 3.0)


def test_single_node_mount_does_not_converge_but_footprint_does(uniform_models, uniform_levels):
    """A point force on a Mindlin plate has a log-singular deflection: the nodal driving-point
    receptance keeps growing by a roughly constant amount per halving of h, while the footprint's
    increments shrink geometrically."""
    point = []
    for mesh, pm in uniform_models:
        # the same assembled K, M (they do not depend on the mounts), only clamped edges and no footprint
        red = build_reduction(mesh, pm.basis, pm.edges, [], pm.laminate.thickness)
        bare = PlateModel(mesh, pm.basis, pm.laminate, pm.edges, [], pm.K, pm.M, red, red.reduce(pm.K), red.reduce(pm.M))
        node = int(np.argmin(np.hypot(*(bare.basis.doflocs - np.array([[0.5], [0.25]])))))
        full = 2 * bare.n_nodes + node  # w DOF of the centre node
        col = bare.reduction.T[full].indices[0]
        point.append(solve_dofs(bare.Kr, bare.Mr, np.array([col]), 0.0)[0])
    point, patch = np.array(point), uniform_levels[:, 6 + 2]  # footprint static uz/Fz, same meshes
    dp, df = np.diff(point), np.diff(patch)
    print("nodal w/F [m/N]", point, "increments", dp, "ratio", dp[1] / dp[0])
    print("footprint uz/Fz [m/N]", patch, "increments", df, "ratio", df[1] / df[0])
    assert np.all(dp > 0) and dp[1] / dp[0] > 0.7  # keeps growing: no convergence
    assert df[1] / df[0] < 0.5  # converges
    assert dp[1] / point[-1] > 5 * df[1] / patch[-1]

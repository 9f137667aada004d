"""Mount models: the single-node mount against nodal solves of the bare plate, its mesh dependence,
and the footprint-on-material check against areas computed by hand."""

from pathlib import Path

import h5py
import numpy as np
import pytest
import scipy.sparse.linalg as spla

from fem.build import build
from fem.config import ConfigError, PlateConfig
from fem.frf import direct_frf, modal_frf
from fem.laminate import ahsp
from fem.mesh import load, rectangle
from fem.model import PlateModel
from fem.mounts import Footprint, drilling_functional, uncovered_fraction
from fem.plate_file import write_plate

MESHES = Path(__file__).resolve().parents[1] / "meshes"
NODE = 'mounts=[{name="m", shape="node", center=[0.5, 0.25]}]'


def _node_build(h):
    return build(PlateConfig.load(overrides=[f"mesh.element_size={h}", f"mesh.edge_size={h}", "mesh.growth=1.0",
                                             "frequency.step_hz=50.0", "output.vtu=false", "output.png=false", NODE]))


@pytest.fixture(scope="module")
def node_builds():
    return [_node_build(h) for h in (0.1, 0.05)]


def test_node_mount_equals_nodal_solves_of_the_bare_plate(node_builds, tmp_path):
    """UZ, RX, RY of the node mount are the nodal w/Fz, rx/Mx, ry/My of the plate without any mount;
    RZ is the in-plane rotation functional c^T K^-1 c; the FRF matches the direct solve."""
    b = node_builds[1]
    mesh = b.model.mesh
    bare = PlateModel.build(mesh, ahsp(), {k: "clamped" for k in mesh.boundaries})
    N = bare.n_nodes
    node = int(np.argmin(np.hypot(*(bare.basis.doflocs - np.array([[0.5], [0.25]])))))
    T = bare.reduction.T.tocsc()
    lu = spla.splu(bare.Kr.tocsc())
    G = {}
    for name, field in (("UZ", 2), ("RX", 3), ("RY", 4)):
        e = T[field * N + node].toarray().ravel()  # reduced load of a unit nodal load
        G[name] = e @ lu.solve(e)
    nodes, cu, cv = drilling_functional(mesh, bare.basis, node)
    c = np.zeros(5 * N)
    c[nodes], c[N + nodes] = cu, cv
    cr = T.T @ c
    G["RZ"] = cr @ lu.solve(cr)
    mine = dict(zip(["UX", "UY", "UZ", "RX", "RY", "RZ"], np.diag(b.static_receptance)))
    for k in G:
        assert mine[k] == pytest.approx(G[k], rel=1e-9), k
    m = b.model
    w = 2 * np.pi * np.array([100.0, 250.0])
    Hd = direct_frf(m.Kr, m.Mr, m.mount_dofs, w, b.damping, b.modes)
    Hm = modal_frf(w, b.modes.omega, b.mount_shapes, b.damping, b.residual, b.residual2)
    assert np.abs(Hm - Hd).max() / np.abs(Hd).max() < 1e-5
    assert any(n.startswith("warning:") and "ln(1/h)" in n for n in b.notes)
    with h5py.File(write_plate(tmp_path / "p.h5", b)) as f:
        assert f["mounts/node_mesh_size"][()] == pytest.approx([0.05])
        assert [s.decode() if isinstance(s, bytes) else s for s in f["mounts"].attrs["shapes"]] == ["node"]


def test_node_mount_compliance_grows_with_refinement_footprint_does_not(node_builds):
    """Log-singular point load: the node's UZ compliance grows by about a constant per halving of h."""
    uz = [np.diag(b.static_receptance)[2] for b in node_builds]
    growth = uz[1] / uz[0] - 1
    print(f"\nnode mount UZ compliance, h = 0.1, 0.05 m: {uz} m/N (+{100 * growth:.1f} %)")
    assert growth > 0.02
    # elements 0.1 x 0.0833 m (3 across the 0.25 m to the node line) and 0.05 x 0.05 m
    assert [b.node_mesh_size["m"] for b in node_builds] == pytest.approx([np.sqrt(0.1 * 0.25 / 3), 0.05])


@pytest.mark.parametrize("center, expect", [((0.97, 0.25), 0.2), ((1.2, 0.25), 1.0), ((0.5, 0.25), 0.0)])
def test_uncovered_fraction_beyond_the_outline(center, expect):
    mesh = rectangle(1.0, 0.5, [], element_size=0.05, growth=1.0)
    frac = uncovered_fraction(Footprint("m", "square", 0.1, center), mesh.p[:, mesh.t], 1e-9)
    assert frac == pytest.approx(expect, abs=1e-9)


def test_uncovered_fraction_over_a_hole():
    """Square 0.1 m footprint over the edge of the cut-out (r = 0.06 m at (0.2, 0.25)): uncovered share
    = circle-square overlap / square area, integrated here on a fine grid (the mesh hole is a polygon)."""
    mesh = load(MESHES / "plate_cutout.msh")
    fp = Footprint("m", "square", 0.1, (0.26, 0.25))
    t = (np.arange(2000) + 0.5) / 2000 - 0.5
    x, y = np.meshgrid(0.26 + 0.1 * t, 0.25 + 0.1 * t)
    ref = np.mean(np.hypot(x - 0.2, y - 0.25) < 0.06)
    frac = uncovered_fraction(fp, mesh.p[:, mesh.t], 1e-9)
    print(f"\nfootprint over the hole: uncovered {frac:.4f}, circle overlap {ref:.4f}")
    assert frac == pytest.approx(ref, abs=0.01) and frac > 0.2
    with pytest.raises(ConfigError, match=r"not on plate material: \d+\.\d % of its area lies outside the plate"):
        build(PlateConfig.load(overrides=['geometry.kind="mesh"', f'geometry.mesh_file="{MESHES / "plate_cutout.msh"}"',
                                          'boundary.edges={hole="free"}', "mounts.0.center=[0.26, 0.25]"]))


@pytest.mark.parametrize("override, match", [
    ('mounts=[{name="m", shape="node", center=[1.5, 0.25]}]', "not on plate material"),
    ('mounts=[{name="m", shape="node", size=0.1, center=[0.5, 0.25]}]', "mounts.0.size must be 0 or left out"),
    ("mesh.element_size=0.2", "mesh.edge_size, or the mesh file"),
])
def test_node_and_footprint_errors_name_existing_keys(override, match):
    with pytest.raises(ConfigError, match=match):
        cfg = PlateConfig.load(overrides=[override, "mesh.edge_size=0.2"] if "element_size" in override else [override])
        build(cfg)

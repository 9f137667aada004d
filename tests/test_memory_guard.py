"""The memory guard's size model and the frequency-blocked transfers, against what they stand for."""

import numpy as np
import pytest

import cmg
from common import resources
from fem.build import make_mesh
from fem.config import PlateConfig
from fem.config import ConfigError
from fem.estimate import axis_count, check_mode_search, modes_below, plate_build
from fem.laminate import Laminate, Layer
from fem.mesh import rectangle
from fem.modal import normal_modes
from fem.model import PlateModel
from fem.mesh import graded_axis
from fem.plate_file import read_plate
from pipelines.cmg_plate import transfers
from pipelines.estimate import couple_run


PYRAMID = "pipelines/clusters/pyramid4_plate.toml"  # four mounts, three sensor points (which do not grade the mesh)


@pytest.mark.parametrize("path, sets", [(None, []), (None, ["mesh.element_size=0.1", "mesh.edge_size=0.025"]),
                                        (None, ["mesh.edge_size=0.002", "mesh.growth=1.2"]), (PYRAMID, []),
                                        (PYRAMID, ["response_points.0.kind=footprint"])])
def test_dof_count_before_meshing_is_the_mesh(path, sets):
    """DOFs estimated from the configuration = 5 x Q9 nodes of the mesh the mesher makes (sensor points leave
    the mesh alone, a footprint point grades it)."""
    from pathlib import Path

    cfg = PlateConfig.load(None if path is None else Path(__file__).resolve().parents[1] / path, sets)
    _, n = plate_build(cfg)
    m = make_mesh(cfg)
    assert n == 5 * (m.nvertices + m.nfacets + m.nelements)


@pytest.mark.parametrize("h_fine", [0.004, 1e-4, 1e-6])
def test_axis_count_matches_the_generator(h_fine):
    """The node-free count equals the generator's, including its over-count for tiny edge sizes."""
    lines = [(0.45, h_fine), (0.55, h_fine)]
    assert axis_count(1.0, lines, 0.05, 1.3) == len(graded_axis(1.0, lines, 0.05, 1.3)) - 1


def test_tiny_edge_size_is_refused_before_meshing():
    cfg = PlateConfig.load(overrides=["mesh.edge_size=1e-7"])
    est, n = plate_build(cfg)
    assert n > 10**7
    with pytest.raises(resources.MemoryBudgetError, match="mesh.edge_size"):
        resources.check(est, {k: "coarsen the mesh (mesh.edge_size)" for k in est.steps})


ALUMINIUM_SHEET = ['laminate.preset="custom"', "geometry.length_x=0.3", "geometry.length_y=0.2",
                   'boundary.default="simply_supported"', "laminate.layers=[{thickness=0.0005, E1=7e10, E2=7e10, "
                   "nu12=0.3, G12=2.6923e10, G13=2.6923e10, G23=2.6923e10, rho=2700}]"]


@pytest.mark.parametrize("f_hz", [3e3, 3e4])
def test_mode_count_estimate_against_the_navier_count(f_hz):
    """The asymptotic count below f against the count of Navier FSDT frequencies (bending and in-plane
    families, tests/test_plate_references.py) of the simply supported 0.3 x 0.2 x 0.0005 m aluminium sheet."""
    from test_plate_references import navier_fsdt

    cfg = PlateConfig.load(overrides=ALUMINIUM_SHEET)
    exact = int(np.sum(navier_fsdt(cfg.make_laminate(), 0.3, 0.2, 10**6, mn_max=120) <= f_hz))
    est = modes_below(cfg, f_hz, 0.06)
    print(f"\nmodes below {f_hz:g} Hz: Navier {exact}, estimate {est:.1f}")
    assert exact > 30 and abs(est - exact) <= 0.05 * exact


def test_mode_search_is_priced_and_capped_before_it_starts():
    """Issue 21: a huge frequency.stop_hz ran the search toward 2000 modes for minutes; now refused up front."""
    cfg = PlateConfig.load()
    assert check_mode_search(cfg) == cfg.modes.min_modes  # the default: 20 modes (about 5 below 1200 Hz)
    with pytest.raises(ConfigError, match=r"mode search would need about .* modes below its cut-off 4e\+06 Hz"):
        plate_build(PlateConfig.load(overrides=["frequency.stop_hz=1e6", "frequency.step_hz=100"]))
    sheet = PlateConfig.load(overrides=ALUMINIUM_SHEET + ["frequency.stop_hz=3000", "frequency.step_hz=10"])
    m = check_mode_search(sheet)
    assert 200 < m < 2000  # priced: the Lanczos vectors of m modes are in the estimate
    base = PlateConfig.load(overrides=ALUMINIUM_SHEET + ["frequency.stop_hz=100", "frequency.step_hz=10"])
    assert plate_build(sheet)[0].peak_bytes > plate_build(base)[0].peak_bytes
    # min_modes = 2000 on the default plate: hours of mode search, priced (and announced by build_plate)
    est, n = plate_build(PlateConfig.load(overrides=["modes.min_modes=2000"]))
    assert est.seconds > 2 * 1.5e-7 * n * 2000**2 > 3600


def test_thick_laminate_on_a_mesh_file_is_refused_before_meshing():
    """A 0.3 m laminate on the 0.5 m L-shaped mesh (a thickness in mm would be 1000x larger still): no plate."""
    from pathlib import Path

    mesh = Path(__file__).parent / "data" / "lshape_quad.msh"
    layer = "{thickness=0.3, E1=7e10, E2=7e10, nu12=0.3, G12=2.6923e10, G13=2.6923e10, G23=2.6923e10, rho=2700}"
    cfg = PlateConfig.load(overrides=['geometry.kind="mesh"', f'geometry.mesh_file="{mesh}"',
                                      'laminate.preset="custom"', f"laminate.layers=[{layer}]", "mounts=[]"])
    with pytest.raises(ConfigError, match="against the mesh's smaller bounding-box side 0.5 m is no plate"):
        plate_build(cfg)
    est, n = plate_build(cfg.with_overrides(["laminate.layers.0.thickness=0.003"]))
    assert n > 0


def test_mode_search_that_cannot_reach_its_cut_off_stops():
    mesh = rectangle(0.3, 0.2, [], element_size=0.05, growth=1.0)
    lam = Laminate((Layer.isotropic(0.002, 7e10, 0.3, 2700.0),))
    pm = PlateModel.build(mesh, lam, {k: "clamped" for k in mesh.boundaries})
    with pytest.raises(ValueError, match=r"reached its cap of 12 modes at .* Hz, below its cut-off 1e\+06 Hz"):
        normal_modes(pm.Kr, pm.Mr, cutoff_hz=1e6, min_modes=3, max_modes=12)


def test_budget_option_and_message():
    resources.set_budget(resources.parse_bytes("1M"))
    try:
        with pytest.raises(resources.MemoryBudgetError, match=r"--max-memory budget 1\.0 MiB"):
            resources.require(2 * 2**20, "step 'x'", "use less")
    finally:
        resources.set_budget(None)
    assert resources.parse_bytes("1.5G") == int(1.5 * 2**30)
    with pytest.raises(ValueError, match="--max-memory 'lots'"):
        resources.parse_bytes("lots")


def test_couple_estimate_grows_with_the_kept_arrays():
    """Kept results [T, F, 6, 6] x 3 complex dominate a large run: the estimate is at least their size."""
    est = couple_run(3600, 4800, 1000, 10**7)
    assert est.peak_bytes >= 3 * 36 * 16 * 3600 * 4800


def test_engine_frequency_blocks_equal_one_block(coarse_plate_file, monkeypatch):
    """The engine path in frequency blocks (bounded temporaries) gives the one-block result."""
    from analysis import solve

    plate = read_plate(coarse_plate_file)
    keep = plate.frequency_hz > 0
    f, H = plate.frequency_hz[keep], plate.H[keep][:, :6, :6]
    theta = np.deg2rad([0.0, 45.0, 120.0])
    params = cmg.CMGParams.default()
    one = transfers(params, theta, f, H, method="engine")
    monkeypatch.setattr(solve, "ENGINE_BLOCK_BYTES", 7 * solve.ENGINE_BYTES_PER_SAMPLE * len(theta))
    assert solve.engine_block(1, len(theta)) < len(f)
    blocked = transfers(params, theta, f, H, method="engine")
    for name in ("flexible_load", "flexible_accel", "rigid_load"):
        a, b = getattr(one, name), getattr(blocked, name)
        assert a.shape == b.shape == (3, len(f), 6, 6)
        assert np.array_equal(a, b) or np.abs(a - b).max() <= 1e-12 * np.abs(a).max()

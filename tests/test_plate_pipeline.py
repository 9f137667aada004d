"""build_plate end to end: HDF5 round trip, mesh files, outputs, bad inputs."""

from pathlib import Path

import h5py
import numpy as np
import pytest

from fem.build import build
from fem.config import ConfigError, PlateConfig
from fem.plate_file import SCHEMA, PlateFileError, read_plate, write_plate
from pipelines import build_plate

MESHES = Path(__file__).resolve().parents[1] / "meshes"
COARSE = ["--set", "mesh.element_size=0.1", "--set", "mesh.edge_size=0.025", "--set", "frequency.step_hz=5.0"]


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    out = tmp_path_factory.mktemp("plate") / "plate.h5"
    assert build_plate.main(COARSE + ["--out", str(out), "--quiet"]) == 0
    return out


def test_cli_writes_h5_vtu_png(built):
    assert built.is_file()
    assert (built.parent / "plate_modes.vtu").stat().st_size > 1000
    png = (built.parent / "plate_summary.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    import meshio

    m = meshio.read(built.parent / "plate_modes.vtu")
    names = [k for k in m.point_data if not k.endswith("_rot")]
    assert names[0].startswith("mode_01_") and names[0].endswith("Hz")


def test_h5_round_trip_and_schema(built, tmp_path):
    cfg = PlateConfig.load(overrides=[s for s in COARSE if s != "--set"])
    res = build(cfg)
    plate = read_plate(write_plate(tmp_path / "rt.h5", res))
    assert plate.config_sha256 == cfg.digest() == read_plate(built).config_sha256
    assert PlateConfig.from_dict(__import__("tomllib").loads(plate.config_toml)).digest() == cfg.digest()
    assert plate.dof_labels == [f"mount+{d}" for d in ("UX", "UY", "UZ", "RX", "RY", "RZ")]
    np.testing.assert_array_equal(plate.frequency_hz, res.frequency_hz)
    np.testing.assert_array_equal(plate.H, res.H)
    np.testing.assert_array_equal(plate.residual_flexibility, res.residual)
    np.testing.assert_array_equal(plate.mount_shapes, res.mount_shapes)
    assert plate.H.dtype == np.complex128 and plate.H.shape == (len(res.frequency_hz), 6, 6)
    np.testing.assert_allclose(read_plate(built).H, res.H, rtol=0, atol=1e-8 * np.abs(res.H).max())
    # the reader reconstructs the stored FRF from modes + residual at any frequency
    np.testing.assert_allclose(plate.receptance(plate.frequency_hz), plate.H, rtol=1e-10, atol=1e-22)
    with h5py.File(built) as f:
        assert f.attrs["schema"] == SCHEMA
        assert f["frf/H"].dims[0][0].name == "/frf/frequency"
        assert f["modes/shapes"].shape[:2] == (len(f["mesh/nodes"]), 5)
        assert "mesh" in f and "laminate" in f and "craig_bampton" in f
        assert f["laminate"].attrs["total_mass_kg"] == pytest.approx(3.09 * 0.5)


def test_craig_bampton_reproduces_static_and_dynamic_mount_receptance(built):
    """Independent second reduction: CB model's mount receptance equals the modal one (undamped)."""
    p = read_plate(built)
    Kbb, Mbb, Mbq, wq = p.cb_K_bb, p.cb_M_bb, p.cb_M_bq, p.cb_omega_q
    np.testing.assert_allclose(np.linalg.inv(Kbb), p.static_receptance, rtol=1e-8, atol=1e-16)
    w = 2 * np.pi * 200.0
    nb, nq = Mbq.shape
    K = np.block([[Kbb, np.zeros((nb, nq))], [np.zeros((nq, nb)), np.diag(wq**2)]])
    M = np.block([[Mbb, Mbq], [Mbq.T, np.eye(nq)]])
    Hcb = np.linalg.inv(K - w**2 * M)[:nb, :nb]
    from fem.frf import Damping, modal_frf

    Hm = modal_frf(np.array([w]), 2 * np.pi * p.modal_frequency_hz, p.mount_shapes, Damping("loss_factor", 0.0),
                   p.residual_flexibility, p.residual_inertia)[0]
    assert np.abs(Hcb - Hm.real).max() / np.abs(Hm).max() < 1e-5


def test_reader_rejects_foreign_and_wrong_version(tmp_path, built):
    foreign = tmp_path / "foreign.h5"
    with h5py.File(foreign, "w") as f:
        f.attrs["schema"] = "something.else"
    with pytest.raises(PlateFileError, match="not a plate file"):
        read_plate(foreign)
    text = tmp_path / "text.h5"
    text.write_text("hello")
    with pytest.raises(PlateFileError, match="not an HDF5 file"):
        read_plate(text)
    newer = tmp_path / "newer.h5"
    newer.write_bytes(built.read_bytes())
    with h5py.File(newer, "a") as f:
        f.attrs["schema_version"] = 99
    with pytest.raises(PlateFileError, match="schema version 99"):
        read_plate(newer)
    with pytest.raises(PlateFileError, match="build_plate"):
        read_plate(tmp_path / "missing.h5")


@pytest.mark.parametrize(
    "mesh, center, extra",
    [
        ("plate_default.msh", [0.5, 0.25], []),
        ("plate_cutout.msh", [0.5, 0.25], ['boundary.edges={hole="free"}']),
        ("plate_skew.msh", [0.625, 0.21650635094610965], []),
    ],
)
def test_meshes_from_files_load_and_solve(mesh, center, extra):
    cfg = PlateConfig.load(overrides=[
        'geometry.kind="mesh"', f'geometry.mesh_file="{MESHES / mesh}"', f"mounts.0.center={center}",
        # few frequencies and modes: the checks below hold for any mode count (the residual makes the 0 Hz FRF
        # the static receptance)
        "frequency.step_hz=50.0", "modes.min_modes=6", "modes.cutoff_factor=1.0", *extra,
    ])
    res = build(cfg)
    m = res.model
    assert set(m.mesh.boundaries) >= {"left", "right", "bottom", "top"}
    assert res.modes.frequency_hz[0] > 100.0
    np.testing.assert_allclose(res.H[0].real, res.static_receptance, rtol=1e-6, atol=1e-18)
    # mass = I0 x area (area from the mesh; the cut-out plate is lighter)
    assert m.total_mass() == pytest.approx(m.laminate.inertias()[0] * m.area(), rel=1e-10)
    if "cutout" in mesh:
        assert m.area() == pytest.approx(0.5 - np.pi * 0.06**2, rel=2e-3)  # polygonal hole


BAD = [
    (["--set", "mesh.bogus=1"], "mesh.bogus"),
    (["--set", "laminate.preset=\"custom\"", "--set",
      "laminate.layers=[{thickness=-0.01, E1=7e10, E2=7e10, nu12=0.3, G12=2.6e10, G13=2.6e10, G23=2.6e10, rho=2700}]"],
     "laminate.layers.0.thickness"),
    (["--set", "mounts.0.center=[1.2, 0.25]"], "outside the plate"),
    (["--set", "mesh.element_size=0.2", "--set", "mesh.edge_size=0.2"], "not resolved"),
    (["--set", "mesh.growth=0.5"], "mesh.growth"),
    (["--set", "boundary.edges={hole=\"clamped\"}"], "no boundary named 'hole'"),
    (["--set", "frequency.stop_hz=-5"], "frequency.stop_hz"),
    (["--set", "damping.model=\"viscous\""], "damping.model"),
    (["--set", "mounts.0.size=0"], "mounts.0.size"),
    (["--set", "geometry.kind=\"mesh\"", "--set", "geometry.mesh_file=\"nope.msh\""], "no such file"),
    (["--set", "mounts.0.center=[0.97, 0.25]"], "outside the plate"),
]


@pytest.mark.parametrize("args, match", BAD, ids=[b[1] for b in BAD])
def test_bad_input_clear_error_and_no_output(tmp_path, capsys, args, match):
    out = tmp_path / "plate.h5"
    rc = build_plate.main(COARSE + args + ["--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert rc == 2
    assert match in err, err
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []


def test_config_file_unknown_key(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[geometry]\nlenght_x = 2.0\n")
    with pytest.raises(ConfigError, match="geometry.lenght_x"):
        PlateConfig.load(cfg)

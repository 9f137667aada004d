"""python -m pipelines.couple --disturbance FILE.toml: the disturbance files in the couple's output set."""

import numpy as np

from disturbance import data_file
from pipelines.couple import main


def test_couple_with_a_disturbance_model(coarse_plate_file, tmp_path, capsys):
    """HR16 imbalance as the model and as the CMG's own imbalance: the model's 1x line over the run-up equals
    the couple step's 1x speed sweep at the same speeds; the design loads sit beside Table 5."""
    out = tmp_path / "out"
    hr16 = ["--set", "imbalance.static=4.8e-6", "--set", "imbalance.dynamic=1.54e-6"]
    rc = main(["--plate", str(coarse_plate_file), "--angles", "0,90", "--sweep", "0:8000:200", "--no-plots",
               "--out", str(out), "--disturbance", str(data_file("hr16_imbalance.toml")), *hr16])
    assert rc == 0
    text = capsys.readouterr().out
    assert "Table 5" in text and "Design loads" in text and "Honeywell HR16-100" in text
    for name in ("results.h5", "table5.csv", "disturbance.h5", "design_loads.csv", "design_loads_by_angle.csv"):
        assert (out / name).is_file(), name
    import h5py
    with h5py.File(out / "results.h5") as r, h5py.File(out / "disturbance.h5") as d:
        rpm = r["speed_sweep/speed"][()]
        sweep = r["speed_sweep/flexible_load"][()][:, :, 0, :, 0]  # [T, S, cmg, 6, source] -> [T, S, 6]
        lines = d["lines/flexible_load"][()][:, :, 0]  # [T, S', 6], speeds up to speed_rpm = 6000
        speeds = d["lines/speed"][()]
    assert speeds.max() == 6000.0
    idx = np.searchsorted(rpm, speeds)
    np.testing.assert_allclose(lines, sweep[:, idx], rtol=1e-9, atol=1e-9 * np.abs(sweep).max())


def test_disturbance_with_cluster_is_refused(tmp_path, capsys):
    assert main(["--cluster", "x.toml", "--disturbance", "y.toml", "--out", str(tmp_path / "o")]) == 2
    assert "--disturbance with --cluster" in capsys.readouterr().err


def test_disturbance_with_another_mounting_is_refused(coarse_plate_file, tmp_path, capsys):
    assert main(["--plate", str(coarse_plate_file), "--wedge-tilt", "20", "--no-plots", "--out", str(tmp_path / "o"),
                 "--disturbance", str(data_file("hr16_imbalance.toml"))]) == 2
    assert "--wedge-tilt not supported" in capsys.readouterr().err and not (tmp_path / "o" / "results.h5").exists()

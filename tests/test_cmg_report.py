"""The CMG report CLI: printed tables, written files, errors."""

from __future__ import annotations

import numpy as np

import cmg
from pipelines import cmg_report


def test_report_writes_files_and_tables(tmp_path, capsys):
    cfg = tmp_path / "cmg.toml"
    cfg.write_text("[flywheel]\nmass = 5.2\n")
    out = tmp_path / "out"
    rc = cmg_report.main(["--cmg", str(cfg), "--set", "speed_rpm=8000", "--out", str(out)])
    assert rc == 0
    text = capsys.readouterr().out
    assert "CMG at 8000 rpm" in text and "rigid base" in text and "free-free" in text
    for name in ("cmg_campbell.png", "cmg_blocked_loads_polar.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    params = cmg.CMGParams.from_toml(out / "cmg_params.toml")
    assert params.speed_rpm == 8000.0 and params.flywheel.mass == 5.2
    rows = np.loadtxt(out / "cmg_blocked_loads.csv", delimiter=",", skiprows=1)
    assert np.allclose(rows[:, 0], np.arange(0, 360, 30))
    loads = cmg.blocked_loads(params, np.deg2rad(rows[:, 0]))
    assert np.allclose(rows[:, 3::3], np.abs(loads), rtol=1e-8)
    assert np.allclose(rows[:, 1::3] + 1j * rows[:, 2::3], loads, rtol=1e-8)
    table = text[text.index("theta [deg]"):].splitlines()
    assert table[1].split()[0] == "0" and table[12].split()[0] == "330" and table[13].startswith("       mean")
    assert not list(out.glob(".*"))  # no temporary files left behind


def test_report_rejects_bad_input(tmp_path, capsys):
    assert cmg_report.main(["--set", "flywheel.masss=3", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "flywheel.masss" in err and "flywheel.mass," in err
    assert cmg_report.main(["--set", "flywheel.mass=heavy", "--out", str(tmp_path)]) == 2
    assert "flywheel.mass" in capsys.readouterr().err
    assert cmg_report.main(["--set", "flywheel.mass=-1", "--out", str(tmp_path)]) == 2
    assert "> 0" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())

"""The validate CLI without Exudyn: a clear error, not a traceback."""

import sys

from pipelines import validate


def test_missing_exudyn_is_reported(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "exudyn", None)  # import exudyn -> ImportError
    code = validate.main(["--plate", str(tmp_path / "p.h5"), "--results", str(tmp_path / "r.h5"), "--quiet"])
    assert code == 2
    assert "pip install -e .[validate]" in capsys.readouterr().err

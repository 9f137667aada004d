"""TOML input files (common.files.read_toml) and the three readers built on it: the CMG
parameter file, the cluster file and the study file name the file and the problem."""

from __future__ import annotations

import pytest

from cmg import CMGParams
from common.files import read_toml
from pipelines.cluster_config import ClusterError, load_cluster
from pipelines.study.spec import StudyError, load_spec


def test_read_toml_returns_data_and_text(tmp_path):
    f = tmp_path / "a.toml"
    f.write_text('speed_rpm = 8000.0\n[flywheel]\nmass = 4.0\n')
    data, text = read_toml(f, "--cmg")
    assert data == {"speed_rpm": 8000.0, "flywheel": {"mass": 4.0}}
    assert text == f.read_text()


@pytest.mark.parametrize("content, match", [
    (None, "no such file"),  # missing
    ("folder", "no such file"),  # a directory
    (b"\xff\xfe\x00binary", "cannot read it as a TOML text file"),
    ("a = = 1", "not valid TOML"),
])
def test_read_toml_errors_name_the_option_and_path(tmp_path, content, match):
    f = tmp_path / "c.toml"
    if content == "folder":
        f.mkdir()
    elif isinstance(content, bytes):
        f.write_bytes(content)
    elif content is not None:
        f.write_text(content)
    with pytest.raises(KeyError, match=match) as info:
        read_toml(f, "--thing", KeyError, hint="keys as in x.toml")
    msg = str(info.value)
    assert "--thing" in msg and str(f) in msg and "keys as in x.toml" in msg
    assert info.value.__cause__ is None


@pytest.mark.parametrize("reader, error, name", [
    (CMGParams.from_toml, ValueError, "--cmg"),
    (load_cluster, ClusterError, "--cluster"),
    (load_spec, StudyError, "study file"),
])
@pytest.mark.parametrize("content, match", [(None, "no such file"), ("x = [", "not valid TOML")])
def test_readers_report_bad_files(tmp_path, reader, error, name, content, match):
    f = tmp_path / "in.toml"
    if content is not None:
        f.write_text(content)
    with pytest.raises(error, match=match) as info:
        reader(f)
    assert name in str(info.value) and str(f) in str(info.value)

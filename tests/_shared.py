"""Files built once per test run and shared by every pytest-xdist worker.

The xdist-documented pattern for expensive session fixtures: the first
worker that asks builds the file under a lock in the run's common temporary
folder; the others wait for the lock and reuse it. Without xdist the folder
is the run's own base temporary folder. Either way pytest removes it with its
old runs (it keeps the last three). The files are read-only to tests.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import pytest
from filelock import FileLock

_RUN_DIR: list[Path] = []  # set once per process by tests/conftest.py (session fixture)


def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Temporary folder common to all workers of this test run."""
    base = tmp_path_factory.getbasetemp()
    return base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base


def use_run_dir(path: Path) -> None:
    _RUN_DIR[:] = [path]


def process_dir(key: str) -> Path:
    """``<run dir>/<key>_<worker>``: a folder of this test process (for helpers outside fixtures)."""
    if not _RUN_DIR:
        raise RuntimeError("tests/_shared.py: the run folder is set by the session fixture in tests/conftest.py")
    folder = _RUN_DIR[0] / f"{key}_{os.environ.get('PYTEST_XDIST_WORKER', 'main')}"
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def shared_file(tmp_path_factory: pytest.TempPathFactory, key: str, make: Callable[[Path], object]) -> Path:
    """``<run dir>/shared/<key>/<file>``: ``make(folder)`` returns the path of the file it wrote into
    ``folder``, called by the first worker only; the others get the same path."""
    folder = run_dir(tmp_path_factory) / "shared" / key
    folder.mkdir(parents=True, exist_ok=True)
    done = folder / ".done"
    with FileLock(str(folder) + ".lock"):
        if not done.is_file():
            path = Path(make(folder))
            done.write_text(path.name)
    return folder / done.read_text()

"""Files built once per test run and shared by every pytest-xdist worker.

The xdist-documented pattern for expensive session fixtures: the first
worker that asks builds the file under a lock in the run's common temporary
folder; the others wait for the lock and reuse it. Without xdist the folder
is the run's own base temporary folder. The files are read-only to tests.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import pytest
from filelock import FileLock


def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Temporary folder common to all workers of this test run (removed with pytest's old runs)."""
    base = tmp_path_factory.getbasetemp()
    return base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base


def shared_file(tmp_path_factory: pytest.TempPathFactory, key: str, make: Callable[[Path], object]) -> Path:
    """``<run dir>/<key>/<file>``: ``make(folder)`` returns the path of the file it wrote into ``folder``,
    called by the first worker only; the others get the same path."""
    folder = run_dir(tmp_path_factory) / "shared" / key
    folder.mkdir(parents=True, exist_ok=True)
    done = folder / ".done"
    with FileLock(str(folder) + ".lock"):
        if not done.is_file():
            path = Path(make(folder))
            done.write_text(path.name)
    return folder / done.read_text()

"""Shared fixtures; BLAS limited to one thread for the whole session.

The suite makes many small dense and sparse solves; OpenBLAS threads only
spin against each other (and against pytest's other work) on 2 cores, which
made single tests up to 30x slower on a busy machine. Results do not depend
on the thread count.
"""

import os

import pytest
from threadpoolctl import threadpool_limits

from _shared import run_dir, shared_file, use_run_dir

from fem.build import build
from fem.config import PlateConfig
from fem.plate_file import write_plate

_BLAS_LIMIT = threadpool_limits(limits=1, user_api="blas")  # kept for the session
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # and for the CLI subprocesses

COARSE_PLATE = ["mesh.element_size=0.1", "mesh.edge_size=0.025", "frequency.step_hz=5.0",
                "output.vtu=false", "output.png=false"]


# Modules whose module-scoped fixture builds a plate, runs a CLI or a simulation: their tests run on one
# xdist worker (``--dist loadgroup``) so that the fixture is built once; every other test is load-balanced.
ONE_WORKER_MODULES = {
    "test_plate_convergence", "test_fuzz_cli", "test_plate_pipeline", "test_plate_free", "test_plate_mounts",
    "test_study", "test_validate_model", "test_couple_cli", "test_cluster_cli", "test_files_xarray",
}


def pytest_addoption(parser, pluginmanager):
    """Without pytest-xdist (not installed, or ``-p no:xdist``) accept the ``-n`` / ``--dist`` of pyproject's
    addopts and run in one process."""
    if not pluginmanager.has_plugin("xdist"):
        group = parser.getgroup("xdist", "distributed testing (inactive)")
        # _addoption: the short option -n is reserved to pytest's own; pytest-xdist registers it the same way
        group._addoption("-n", "--numprocesses", dest="numprocesses", default=None,
                         help="ignored: pytest-xdist is not active, tests run in one process")
        group.addoption("--dist", dest="dist", default="no", help="ignored: pytest-xdist is not active")


def pytest_configure(config):
    if not config.pluginmanager.has_plugin("xdist"):
        config.addinivalue_line("markers", "xdist_group(name): tests run on one pytest-xdist worker")


def pytest_collection_modifyitems(config, items):
    for item in items:
        module = item.path.stem
        if module in ONE_WORKER_MODULES:
            item.add_marker(pytest.mark.xdist_group(module))


@pytest.fixture(scope="session", autouse=True)
def _run_dir(tmp_path_factory):
    """This run's temporary folder, for the helpers that build files outside fixtures (tests/_cluster_plate.py)."""
    use_run_dir(run_dir(tmp_path_factory))


@pytest.fixture(scope="session")
def coarse_plate_file(tmp_path_factory):
    """A coarse default-geometry plate file (0-300 Hz at 5 Hz), built once per test run (shared by the workers)."""
    def make(folder):
        return write_plate(folder / "plate.h5", build(PlateConfig.load(overrides=COARSE_PLATE)))

    return shared_file(tmp_path_factory, "coarse_plate", make)

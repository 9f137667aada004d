"""Shared fixtures."""

import pytest

from fem.build import build
from fem.config import PlateConfig
from fem.plate_file import write_plate

COARSE_PLATE = ["mesh.element_size=0.1", "mesh.edge_size=0.025", "frequency.step_hz=5.0",
                "output.vtu=false", "output.png=false"]


@pytest.fixture(scope="session")
def coarse_plate_file(tmp_path_factory):
    """A coarse default-geometry plate file (0-300 Hz at 5 Hz), built once per test session."""
    path = tmp_path_factory.mktemp("coarse_plate") / "plate.h5"
    write_plate(path, build(PlateConfig.load(overrides=COARSE_PLATE)))
    return path

"""The coarse four-mount, two-response-point panel shared by the cluster tests (built once per test process,
written into the run's temporary folder)."""

from functools import lru_cache
from pathlib import Path

from fem.build import PlateBuild, build
from fem.config import PlateConfig
from fem.plate_file import write_plate

from _shared import process_dir

ROOT = Path(__file__).resolve().parents[1]
PLATE_TOML = ROOT / "pipelines" / "clusters" / "pyramid4_plate.toml"
COARSE = ["mesh.element_size=0.125", "mesh.edge_size=0.03", "mesh.growth=1.3", "frequency.step_hz=5.0",
          "modes.min_modes=10", "modes.cutoff_factor=2.0", "output.vtu=false", "output.png=false"]


@lru_cache(maxsize=1)
def cluster_plate() -> tuple[PlateBuild, Path]:
    """(build, plate file) of pipelines/clusters/pyramid4_plate.toml on a coarse mesh, 0-300 Hz at 5 Hz."""
    b = build(PlateConfig.load(PLATE_TOML, COARSE))
    return b, write_plate(process_dir("cluster_plate") / "plate.h5", b)

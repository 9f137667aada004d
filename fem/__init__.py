"""Laminated Reissner-Mindlin plate FE (scikit-fem, MITC9): from a configuration to the plate file.

Public API (imported lazily, so ``import fem.plate_file`` stays light):

- configuration: `PlateConfig`, `ConfigError` (`fem.config`);
- build: ``fem.build.build(config)`` -> `PlateBuild` (mesh, model, modes, mount FRF, Craig-Bampton)
  (the function is not re-exported: its name is the module's);
- plate file: `write_plate`, `read_plate` -> `PlateData`, `PlateFileError` (`fem.plate_file`);
- Craig-Bampton model: `CraigBampton` with the damping rules `FREE_INTERFACE`,
  `FIXED_INTERFACE` (`fem.craig_bampton`);
- receptances: `Damping`, `modal_frf` (modal + residual), `direct_frf` (direct
  harmonic solve, the reference), `fem.frf`; `reference_receptance` at the
  response points (`fem.response_points`);
- modes: `normal_modes` -> `Modes` (``omega [n]``, ``shapes [ndof, n]``: column k is mode k, the
  order of every mode-shape array, plate file included), `fem.modal`;
- parts of the model: `Footprint` (`fem.mounts`), `Laminate`, `Layer` (`fem.laminate`);
- companion files: `write_modes_vtu`, `write_summary_png` (`fem.export`).
"""

from __future__ import annotations

import importlib
from typing import Any

_API = {
    "PlateConfig": "config", "ConfigError": "config",
    "PlateBuild": "build",
    "write_plate": "plate_file", "read_plate": "plate_file", "PlateData": "plate_file",
    "PlateFileError": "plate_file",
    "CraigBampton": "craig_bampton", "FREE_INTERFACE": "craig_bampton", "FIXED_INTERFACE": "craig_bampton",
    "Damping": "frf", "modal_frf": "frf", "direct_frf": "frf",
    "reference_receptance": "response_points",
    "Modes": "modal", "normal_modes": "modal",
    "Footprint": "mounts", "Laminate": "laminate", "Layer": "laminate",
    "write_modes_vtu": "export", "write_summary_png": "export",
}

__all__ = sorted(_API)


def __getattr__(name: str) -> Any:
    module = _API.get(name)
    if module is None:
        raise AttributeError(f"module 'fem' has no attribute {name!r}")
    return getattr(importlib.import_module(f"fem.{module}"), name)


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))

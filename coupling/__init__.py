"""Frequency-based substructuring (FBS) of substructures given by receptances.

Generic: knows nothing of the structures it couples. See ``docs/coupling.md``.

- `Substructure`: receptance ``Y (..., F, n, n)`` over DOF labels ``"point+DIR"``.
- `Connection`: rigid or flexible joint between two DOF groups, or to the ground,
  each side in its own frame; ``lambda`` = load applied by side A on side B.
- `Assembly`: couples them (batched, only what is asked); `decouple` removes one.
"""

from .assembly import Assembly, Response
from .connection import Connection
from .decouple import decouple
from .frames import frame_transformation, rotation_x, rotation_y, rotation_z
from .labels import DIRECTIONS, CouplingError, point_labels
from .substructure import Substructure

__all__ = [
    "DIRECTIONS",
    "Assembly",
    "Connection",
    "CouplingError",
    "Response",
    "Substructure",
    "decouple",
    "frame_transformation",
    "point_labels",
    "rotation_x",
    "rotation_y",
    "rotation_z",
]

"""Equivalent 6x6 springs of symmetric bearing pairs, at the rotor COM.

A pair of bearings at +-d along a shaft axis, each with radial stiffness k_r and
axial stiffness k_a, is equivalent at the COM to translational
``diag`` (2 k_r radial, 2 k_a axial) and torsional (2 k_r d^2 about each radial
axis, none about the shaft axis). Damping alike with c = beta k.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .params import Bearings

__all__ = ["bearing_pair_stiffness"]


def bearing_pair_stiffness(bearings: Bearings, axis: int) -> NDArray[np.float64]:
    """6x6 stiffness [N/m, N m/rad] of a bearing pair along shaft ``axis`` (0=x, 1=y, 2=z)."""
    if axis not in (0, 1, 2):
        raise ValueError(f"axis must be 0, 1 or 2 (x, y, z), got {axis!r}")
    kr, ka, d = bearings.radial_stiffness, bearings.axial_stiffness, bearings.half_span
    trans = np.full(3, 2.0 * kr)
    trans[axis] = 2.0 * ka
    tors = np.full(3, 2.0 * kr * d * d)
    tors[axis] = 0.0
    return np.diag(np.concatenate([trans, tors]))

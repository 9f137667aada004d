"""Multibody versus DSM: relative errors, which components count, summaries.

Each quantity is a [T, 6] complex array (gimbal angle, component). Components
come in groups of three with one unit (forces, moments; translational,
angular accelerations). A component is *significant* at an angle when its DSM
amplitude is at least ``threshold`` (1 %) of the largest DSM amplitude of its
group at that angle; the acceptance (< 1 %) applies to those. Errors:

- ``complex_error = |X_mb - X_dsm| / |X_dsm|`` (amplitude and phase together),
- ``amplitude_error = (|X_mb| - |X_dsm|) / |X_dsm|`` (signed, what Table 6 quotes),
- ``group_error = |X_mb - X_dsm| / max_group |X_dsm|`` (finite for every component).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["Comparison", "compare", "ACCEPTANCE"]

ACCEPTANCE = 0.01  # relative error limit for significant components


@dataclass(frozen=True)
class Comparison:
    """Errors of one quantity, arrays [T, 6] (see module docstring)."""

    multibody: NDArray[np.complex128]
    dsm: NDArray[np.complex128]
    complex_error: NDArray[np.float64]
    amplitude_error: NDArray[np.float64]
    group_error: NDArray[np.float64]
    significant: NDArray[np.bool_]

    def max_error(self) -> NDArray[np.float64]:
        """Per component [6]: max complex error over the angles where it is significant (NaN: never)."""
        e = np.where(self.significant, self.complex_error, -np.inf).max(axis=0)
        return np.where(np.isfinite(e), e, np.nan)

    def worst(self) -> tuple[int, int, float]:
        """(angle index, component, complex error) of the largest significant error."""
        e = np.where(self.significant, self.complex_error, -np.inf)
        i, j = np.unravel_index(int(np.argmax(e)), e.shape)
        return int(i), int(j), float(e[i, j])

    def passed(self, limit: float = ACCEPTANCE) -> bool:
        return bool(np.all(self.complex_error[self.significant] < limit))


def compare(multibody: NDArray, dsm: NDArray, threshold: float = 0.01) -> Comparison:
    """Compare [T, 6] complex amplitudes (groups: components 0-2 and 3-5)."""
    mb = np.asarray(multibody, dtype=complex)
    ref = np.asarray(dsm, dtype=complex)
    if mb.shape != ref.shape or mb.ndim != 2 or mb.shape[1] != 6:
        raise ValueError(f"compare needs two [T, 6] arrays, got {mb.shape} and {ref.shape}")
    a_ref = np.abs(ref)
    group_max = np.hstack([np.repeat(a_ref[:, :3].max(1, keepdims=True), 3, 1),
                           np.repeat(a_ref[:, 3:].max(1, keepdims=True), 3, 1)])
    diff = np.abs(mb - ref)
    with np.errstate(divide="ignore", invalid="ignore"):
        cplx = np.where(a_ref > 0, diff / a_ref, np.inf)
        amp = np.where(a_ref > 0, (np.abs(mb) - a_ref) / a_ref, np.inf)
        grp = np.where(group_max > 0, diff / group_max, np.inf)
    significant = (a_ref >= threshold * group_max) & (group_max > 0)
    return Comparison(mb, ref, cplx, amp, grp, significant)

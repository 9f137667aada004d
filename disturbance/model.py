"""The empirical wheel disturbance: harmonic tones per load component in the wheel frame.

Wheel frame = the gimbal frame g with its origin at the flywheel COM (z_g the
spin axis, the wheel spinning about +z_g). At wheel speed Omega [rad/s] each
tone i of component c is a load of amplitude ``C_i Omega^2`` at the frequency
``h_i Omega`` (h_i sub-, super- or non-integer), in the project's harmonic
convention ``x(t) = Re{X e^{i h Omega t}}``:

- axial force / axial torque: ``F_z = C Omega^2 cos(h Omega t + phi)``,
  ``X = C Omega^2 e^{i phi} e_z`` (``e_rz`` for the torque);
- radial force, a vector rotating in the wheel plane: forward whirl (with the
  spin) ``F = C Omega^2 [cos psi, sin psi, 0]``, ``psi = h Omega t + phi``,
  ``X = C Omega^2 e^{i phi} [1, -i, 0]``; backward whirl ``[cos psi, -sin psi, 0]``,
  ``X = C Omega^2 e^{i phi} [1, i, 0]``;
- radial moment: the moment of a tilt toward psi is about the axis 90 deg ahead,
  forward ``M = C Omega^2 [-sin psi, cos psi, 0]``, ``X = C Omega^2 e^{i phi} [i, 1, 0]``;
  backward (the mirror image y -> -y of the forward one) ``X = C Omega^2 e^{i phi} [-i, 1, 0]``.

The static and dynamic imbalance are the forward h = 1 radial force and
moment with C = U_s [kg m] and U_d [kg m^2]: exactly `cmg.imbalance_load`.
Phases are given (``phase_reference = "sin"``: the tables' phases refer to
``sin(h Omega t + phi)``, stored here as ``phi - pi/2``) or drawn uniformly in
[0, 2 pi) from the model's ``seed``.

Tones with the same harmonic number excite the same frequency and add as
complex amplitudes: `DisturbanceModel.lines` merges them into one harmonic
line per distinct h (its flywheel load pattern per Omega^2, frame g).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .units import FORCE, MOMENT

__all__ = ["COMPONENTS", "ToneTable", "Broadband", "DisturbanceModel", "HarmonicLines", "tone_pattern",
           "imbalance_tables"]

COMPONENTS: dict[str, str] = {"radial_force": FORCE, "axial_force": FORCE, "radial_moment": MOMENT,
                              "axial_torque": MOMENT}
"""The four load components of the wheel model and their kind (force or moment)."""
RADIAL = ("radial_force", "radial_moment")
WHIRLS = ("forward", "backward")
_PATTERNS: dict[tuple[str, str], NDArray[np.complex128]] = {
    ("radial_force", "forward"): np.array([1, -1j, 0, 0, 0, 0]),
    ("radial_force", "backward"): np.array([1, 1j, 0, 0, 0, 0]),
    ("axial_force", "axial"): np.array([0, 0, 1, 0, 0, 0], dtype=complex),
    ("radial_moment", "forward"): np.array([0, 0, 0, 1j, 1, 0]),
    ("radial_moment", "backward"): np.array([0, 0, 0, -1j, 1, 0]),
    ("axial_torque", "axial"): np.array([0, 0, 0, 0, 0, 1], dtype=complex),
}
H_MERGE_TOL = 1e-9
"""Tones whose harmonic numbers differ by less than this (relative) share one line."""


def tone_pattern(component: str, whirl: str = "forward") -> NDArray[np.complex128]:
    """Unit complex load [6] (frame g, flywheel COM) of a tone with C Omega^2 = 1 and phase 0."""
    key = (component, "axial" if component not in RADIAL else whirl)
    if key not in _PATTERNS:
        raise ValueError(f"{component}: whirl must be one of {', '.join(WHIRLS)}, got {whirl!r}")
    return _PATTERNS[key].astype(complex)


@dataclass(frozen=True)
class ToneTable:
    """The tones of one component: h [n], C [n] in SI (kg m or kg m^2 = per (rad/s)^2), phase [n] rad
    (cos reference, drawn where ``random_phase``), whirl [n] ("forward"/"backward"; "axial" for axial ones)."""

    component: str
    h: NDArray[np.float64]
    C: NDArray[np.float64]
    phase_rad: NDArray[np.float64]
    random_phase: NDArray[np.bool_]
    whirl: tuple[str, ...]
    unit: str = "SI"

    def __post_init__(self) -> None:
        n = len(self.h)
        if not (len(self.C) == len(self.phase_rad) == len(self.random_phase) == len(self.whirl) == n):
            raise ValueError(f"{self.component}: h, C, phase and whirl must have the same length ({n})")

    def patterns(self) -> NDArray[np.complex128]:
        """Complex flywheel load per Omega^2 of each tone, [n, 6] (frame g)."""
        base = np.array([tone_pattern(self.component, w) for w in self.whirl]).reshape(len(self.h), 6)
        return (self.C * np.exp(1j * self.phase_rad))[:, None] * base


@dataclass(frozen=True)
class Broadband:
    """A broadband PSD of one component: ``psd`` [F] in N^2/Hz or (N m)^2/Hz at ``frequency_hz`` [F]
    (for a radial component: on each of the two wheel-plane axes, uncorrelated)."""

    component: str
    frequency_hz: NDArray[np.float64]
    psd: NDArray[np.float64]

    def axes(self) -> tuple[int, ...]:
        """The wheel-frame load DOFs this PSD acts on."""
        return {"radial_force": (0, 1), "axial_force": (2,), "radial_moment": (3, 4), "axial_torque": (5,)}[
            self.component]


@dataclass(frozen=True)
class HarmonicLines:
    """Distinct harmonic lines: h [L] and the flywheel load per Omega^2 of each, ``unit_load`` [L, 6]
    complex (frame g; N/(rad/s)^2 = kg m and kg m^2). ``labels`` [L] name the tones merged in each line."""

    h: NDArray[np.float64]
    unit_load: NDArray[np.complex128]
    labels: tuple[str, ...]

    def unit_load_at(self, h: float) -> NDArray[np.complex128]:
        """The flywheel load per Omega^2 [6] of line ``h`` (zero when the model has no tone there)."""
        k = np.flatnonzero(np.isclose(self.h, h, rtol=0.0, atol=1e-12))
        return self.unit_load[k].sum(axis=0) if k.size else np.zeros(6, complex)

    def frequency_hz(self, rpm: ArrayLike) -> NDArray[np.float64]:
        """Line frequencies h Omega / 2 pi, [S, L] for speeds ``rpm`` [S]."""
        return np.asarray(rpm, dtype=float)[:, None] / 60.0 * self.h[None, :]

    def flywheel_load(self, rpm: ArrayLike) -> NDArray[np.complex128]:
        """Complex flywheel loads [S, L, 6] (frame g, N and N m) at speeds ``rpm`` [S]: unit_load Omega^2."""
        w = np.asarray(rpm, dtype=float) * 2 * np.pi / 60.0
        return (w**2)[:, None, None] * self.unit_load[None]


@dataclass(frozen=True)
class DisturbanceModel:
    """A wheel disturbance: tone tables per component, optional broadband PSDs, where it came from."""

    tables: tuple[ToneTable, ...]
    broadband: tuple[Broadband, ...] = ()
    name: str = ""
    source: str = ""
    seed: int = 0
    notes: tuple[str, ...] = field(default_factory=tuple)

    def lines(self) -> HarmonicLines:
        """The tones merged per distinct harmonic number (sorted by h)."""
        hs, loads, labels = [], [], []
        for tab in self.tables:
            for i, (h, p) in enumerate(zip(tab.h, tab.patterns())):
                w = "" if tab.component not in RADIAL else f" {tab.whirl[i]}"
                hs.append(float(h))
                loads.append(p)
                labels.append(f"{tab.component}{w}")
        if not hs:
            return HarmonicLines(np.zeros(0), np.zeros((0, 6), dtype=complex), ())
        order = np.argsort(hs, kind="stable")
        out_h, out_load, out_lab = [], [], []
        for k in order:
            if out_h and abs(hs[k] - out_h[-1]) <= H_MERGE_TOL * max(1.0, abs(hs[k])):
                out_load[-1] = out_load[-1] + loads[k]
                out_lab[-1] = out_lab[-1] + " + " + labels[k]
            else:
                out_h.append(hs[k])
                out_load.append(loads[k])
                out_lab.append(labels[k])
        return HarmonicLines(np.array(out_h), np.array(out_load), tuple(out_lab))

    def table(self, component: str) -> ToneTable | None:
        for t in self.tables:
            if t.component == component:
                return t
        return None


def imbalance_tables(static_kg_m: float, dynamic_kg_m2: float, static_phase_rad: float = 0.0,
                     dynamic_phase_rad: float = 0.0) -> tuple[ToneTable, ToneTable]:
    """The static / dynamic imbalance as forward h = 1 radial force and radial moment tones."""
    def one(component: str, c: float, phi: float) -> ToneTable:
        return ToneTable(component, np.array([1.0]), np.array([float(c)]), np.array([float(phi)]),
                         np.array([False]), ("forward",), "kg m" if component == "radial_force" else "kg m^2")

    return one("radial_force", static_kg_m, static_phase_rad), one("radial_moment", dynamic_kg_m2, dynamic_phase_rad)


def from_cmg_imbalance(imbalance) -> DisturbanceModel:
    """The model of a `cmg.Imbalance` (today's 1x forcing)."""
    return DisturbanceModel(imbalance_tables(imbalance.static, imbalance.dynamic, imbalance.static_phase_rad,
                                             imbalance.dynamic_phase_rad),
                            name="imbalance of the CMG parameters", source="CMG parameters [imbalance]")

"""DOF directions and ``"point+DIR"`` labels of 6-DOF points.

A point carries ``[UX, UY, UZ, RX, RY, RZ]`` (m, m, m, rad, rad, rad; loads
``[Fx, Fy, Fz, Mx, My, Mz]``). A label is ``"point+DIR"``, e.g. ``"mount+UZ"``.
A *DOF spec* selects labels: a full label, a point name (its six labels in
the order UX..RZ), or a sequence of those (concatenated in the given order).
"""

from __future__ import annotations

from collections.abc import Sequence

DIRECTIONS: tuple[str, ...] = ("UX", "UY", "UZ", "RX", "RY", "RZ")
"""Coordinate order of a 6-DOF point: translations then small rotations."""

DOF_UNITS: tuple[str, ...] = ("m", "m", "m", "rad", "rad", "rad")
"""SI unit of each DOF in ``DIRECTIONS`` order (the loads' units: ``common.quantities.LOAD_UNITS``)."""

DofSpec = str | Sequence[str]


class LabelError(ValueError):
    """A DOF label or DOF spec that is not of the form ``point+DIR``."""


def point_labels(*points: str) -> tuple[str, ...]:
    """The six labels of each point, in the order UX..RZ: ``point_labels("c")`` -> ``("c+UX", ..., "c+RZ")``."""
    return tuple(f"{p}+{d}" for p in points for d in DIRECTIONS)


def parse_label(label: object, field: str = "DOF label") -> tuple[str, str]:
    """Split ``"point+DIR"`` into ``(point, DIR)``; raise `LabelError` naming ``field`` on a bad label."""
    if not isinstance(label, str) or "+" not in label:
        raise LabelError(f"{field} {label!r}: expected a string 'point+DIR' with DIR in {', '.join(DIRECTIONS)}")
    point, _, direction = label.rpartition("+")
    if not point or direction not in DIRECTIONS:
        raise LabelError(
            f"{field} {label!r}: expected 'point+DIR' with a non-empty point name and DIR in {', '.join(DIRECTIONS)}"
        )
    return point, direction


def expand_spec(spec: DofSpec, field: str = "DOF spec") -> tuple[str, ...]:
    """Expand a DOF spec (label, point name, or a sequence of these) into labels."""
    items = [spec] if isinstance(spec, str) else spec
    try:
        items = list(items)
    except TypeError:
        raise LabelError(f"{field} {spec!r}: expected a label 'point+DIR', a point name or a list of these") from None
    labels: list[str] = []
    for item in items:
        if not isinstance(item, str) or not item:
            raise LabelError(f"{field}: item {item!r} is not a label 'point+DIR' or a point name")
        if "+" in item:
            parse_label(item, field)
            labels.append(item)
        else:
            labels.extend(point_labels(item))
    if not labels:
        raise LabelError(f"{field} {spec!r} selects no DOF")
    return tuple(labels)


def check_unique(labels: Sequence[str], field: str) -> None:
    """Raise `LabelError` if a label occurs twice in ``labels``."""
    seen: set[str] = set()
    for label in labels:
        if label in seen:
            raise LabelError(f"{field}: DOF label {label!r} occurs more than once")
        seen.add(label)


def is_point_group(labels: Sequence[str]) -> bool:
    """True if ``labels`` are exactly the six labels of one point, in the order UX..RZ."""
    if len(labels) != len(DIRECTIONS) or not all(isinstance(s, str) and "+" in s for s in labels):
        return False
    return tuple(labels) == point_labels(labels[0].rpartition("+")[0])

"""DOF labels: ``"point+DIR"`` with DIR in UX, UY, UZ, RX, RY, RZ.

A *DOF spec* selects labels: a full label (``"mount+UZ"``), a point name
(``"mount"``, meaning its six labels in the order UX..RZ), or a sequence of
those (concatenated in the given order).
"""

from __future__ import annotations

from collections.abc import Sequence

DIRECTIONS: tuple[str, ...] = ("UX", "UY", "UZ", "RX", "RY", "RZ")
"""Coordinate order of a 6-DOF point: translations then small rotations."""

DofSpec = str | Sequence[str]


class CouplingError(ValueError):
    """Invalid input to the coupling engine, or an ill-posed coupling problem."""


def parse_label(label: object, field: str = "DOF label") -> tuple[str, str]:
    """Split ``"point+DIR"`` into ``(point, DIR)``; raise `CouplingError` on a bad label."""
    if not isinstance(label, str) or "+" not in label:
        raise CouplingError(
            f"{field} {label!r}: expected a string 'point+DIR' with DIR in {', '.join(DIRECTIONS)}"
        )
    point, _, direction = label.rpartition("+")
    if not point or direction not in DIRECTIONS:
        raise CouplingError(
            f"{field} {label!r}: expected 'point+DIR' with a non-empty point name and "
            f"DIR in {', '.join(DIRECTIONS)}"
        )
    return point, direction


def point_labels(point: str) -> tuple[str, ...]:
    """The six labels of a point, in the order UX, UY, UZ, RX, RY, RZ."""
    return tuple(f"{point}+{d}" for d in DIRECTIONS)


def expand_spec(spec: DofSpec, field: str = "DOF spec") -> tuple[str, ...]:
    """Expand a DOF spec (label, point name, or a sequence of these) into labels."""
    items = [spec] if isinstance(spec, str) else spec
    try:
        items = list(items)
    except TypeError:
        raise CouplingError(
            f"{field} {spec!r}: expected a label 'point+DIR', a point name or a list of these"
        ) from None
    labels: list[str] = []
    for item in items:
        if not isinstance(item, str) or not item:
            raise CouplingError(
                f"{field}: item {item!r} is not a label 'point+DIR' or a point name"
            )
        if "+" in item:
            parse_label(item, field)
            labels.append(item)
        else:
            labels.extend(point_labels(item))
    if not labels:
        raise CouplingError(f"{field} {spec!r} selects no DOF")
    return tuple(labels)


def check_unique(labels: Sequence[str], field: str) -> None:
    """Raise if a label occurs twice in ``labels``."""
    seen: set[str] = set()
    for label in labels:
        if label in seen:
            raise CouplingError(f"{field}: DOF label {label!r} occurs more than once")
        seen.add(label)

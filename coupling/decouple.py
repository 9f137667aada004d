"""Decoupling (inverse substructuring): remove a known substructure from an assembly."""

from __future__ import annotations

from collections.abc import Sequence

from .assembly import Assembly
from .connection import Connection
from .labels import CouplingError
from .substructure import Substructure


def decouple(
    assembled: Substructure,
    removed: Substructure,
    connections: Sequence[Connection],
    *,
    name: str | None = None,
    **assembly_options,
) -> Substructure:
    """Residual substructure after removing ``removed`` from ``assembled``.

    ``assembled`` is the coupled receptance over the residual's DOFs (including
    its interface DOFs); ``connections`` are the joints through which
    ``removed`` was attached, each between ``assembled.name`` and
    ``removed.name`` (flexible joints are removed together with it). The
    decoupling is the coupling of ``assembled`` with ``-Y_removed`` through
    joints with ``-Gamma``; it is exact when ``removed`` includes every DOF
    where it was connected. ``assembly_options`` go to `Assembly`
    (e.g. ``tsvd_rcond``). Returns a substructure named ``name``
    (default ``assembled.name``) with ``assembled``'s DOF labels.
    """
    if assembled.name == removed.name:
        raise CouplingError("decouple: assembled and removed substructures need different names")
    pair = {assembled.name, removed.name}
    for conn in connections:
        if conn.b is None or {conn.a, conn.b} != pair:
            raise CouplingError(
                f"decouple: connection {conn.name!r} must join {assembled.name!r} and {removed.name!r}, "
                f"it joins {conn.a!r} and {conn.b or 'ground'!r}"
            )
    negative = Substructure(removed.name, removed.frequency_hz, -removed.receptance, removed.dof_labels)
    asm = Assembly([assembled, negative], [c.negated() for c in connections], **assembly_options)
    return asm.coupled(name or assembled.name, dofs=(assembled.name, None))

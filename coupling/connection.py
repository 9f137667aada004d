"""Connections (joints) between DOF groups of substructures, or to the rigid ground.

Sign convention
---------------
Each side ``s`` of a connection has a transformation ``T_s`` from its
substructure's coordinates to the *connection frame* (``u_conn = T_s u_s``;
identity when no frame is given). With ``Gamma`` the joint receptance
(``0`` for a rigid connection, ``Z^-1`` for a flexible one) the interface
force ``lambda`` (``m`` components, connection frame, ordered like the labels
of side A) satisfies::

    T_A u_A - T_B u_B = Gamma lambda        (joint elongation, A relative to B)
    load on B = +T_B^T lambda,  load on A = -T_A^T lambda

so ``lambda`` is **the load applied by side A on side B, in the connection
frame**. For a ground connection (``b=None``, ``u_B = 0``) it is the load the
substructure applies on the rigid ground (the blocked reaction load). The
i-th DOF of side A is joined to the i-th DOF of side B.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._linalg import equilibrated_inverse
from .frames import frame_transformation
from .labels import CouplingError, DofSpec, check_unique, expand_spec
from .substructure import _describe_frequencies

Side = tuple[str, DofSpec]
"""One side of a connection: ``(substructure name, DOF spec)``."""


def _side(side: object, field: str) -> tuple[str, tuple[str, ...]]:
    if (
        not isinstance(side, tuple)
        or len(side) != 2
        or not isinstance(side[0], str)
        or not side[0]
    ):
        raise CouplingError(
            f"{field}: expected (substructure name, DOF spec), e.g. ('plate', 'mount') or "
            f"('plate', ['mount+UX', 'mount+UY']), got {side!r}"
        )
    labels = expand_spec(side[1], field)
    check_unique(labels, field)
    return side[0], labels


def _matrix(value: ArrayLike | None, m: int, field: str) -> NDArray | None:
    if value is None:
        return None
    a = np.asarray(value)
    if not np.issubdtype(a.dtype, np.number) or a.ndim < 2 or a.shape[-2:] != (m, m):
        raise CouplingError(
            f"{field}: expected a numeric array of shape (..., {m}, {m}) for {m} connection DOFs, "
            f"got shape {a.shape}"
        )
    if not np.all(np.isfinite(a)):
        raise CouplingError(f"{field}: contains inf or NaN")
    return a


class Connection:
    """A rigid or flexible joint between side A and side B (or the ground).

    Parameters
    ----------
    a, b : ``(substructure name, DOF spec)``; ``b=None`` connects A to the rigid ground.
        Both sides select the same number ``m`` of DOFs, joined position by position.
    frame_a, frame_b : optional frame of each side, mapping that side's
        coordinates to the connection frame: a rotation ``R (..., 3, 3)``
        (``x_conn = R x_side``, applied to every translational/rotational
        triad) or a 6-DOF point transformation ``(..., 6, 6)``. Leading ``...``
        are batch dimensions (e.g. one rotation per gimbal angle).
    stiffness, damping : flexible joint ``Z = K + i w C`` [N/m, N s/m, ...],
        ``(..., m, m)`` broadcast against ``(..., F, m, m)``, in the connection frame.
    impedance : flexible joint given directly, ``Z (..., F, m, m)`` (or ``(m, m)``).
    receptance : flexible joint given by its receptance ``Gamma (..., F, m, m)``.
    name : key of this connection's interface forces (default ``"A-B"`` / ``"A-ground"``).

    With none of ``stiffness``, ``damping``, ``impedance``, ``receptance`` the
    connection is rigid (``Gamma = 0``). See the module docstring for the sign
    of the interface force.
    """

    def __init__(
        self,
        a: Side,
        b: Side | None,
        *,
        frame_a: ArrayLike | None = None,
        frame_b: ArrayLike | None = None,
        stiffness: ArrayLike | None = None,
        damping: ArrayLike | None = None,
        impedance: ArrayLike | None = None,
        receptance: ArrayLike | None = None,
        name: str | None = None,
    ) -> None:
        self.a, self.labels_a = _side(a, "connection side a")
        if b is None:
            if frame_b is not None:
                raise CouplingError("connection: frame_b given for a ground connection (b=None)")
            self.b: str | None = None
            self.labels_b: tuple[str, ...] | None = None
        else:
            self.b, self.labels_b = _side(b, "connection side b")
            if len(self.labels_b) != len(self.labels_a):
                raise CouplingError(
                    f"connection {self.a!r}-{self.b!r}: side a has {len(self.labels_a)} DOFs, "
                    f"side b {len(self.labels_b)}; both sides must select the same number"
                )
        self._auto_name = name is None
        self.name = name if name is not None else f"{self.a}-{self.b if self.b else 'ground'}"
        if not isinstance(self.name, str) or not self.name:
            raise CouplingError(f"connection name: expected a non-empty string, got {name!r}")
        where = f"connection {self.name!r}"
        m = len(self.labels_a)
        self.transform_a = frame_transformation(self.labels_a, frame_a, f"{where}: frame_a")
        self.transform_b = (
            None if self.labels_b is None
            else frame_transformation(self.labels_b, frame_b, f"{where}: frame_b")
        )
        given = [k for k, v in (("stiffness", stiffness), ("damping", damping),
                                ("impedance", impedance), ("receptance", receptance)) if v is not None]
        if ("impedance" in given or "receptance" in given) and len(given) > 1:
            raise CouplingError(
                f"{where}: give either stiffness/damping, or impedance, or receptance; got {', '.join(given)}"
            )
        self._stiffness = _matrix(stiffness, m, f"{where}: stiffness")
        self._damping = _matrix(damping, m, f"{where}: damping")
        self._impedance = _matrix(impedance, m, f"{where}: impedance")
        self._receptance = _matrix(receptance, m, f"{where}: receptance")
        self._sign = 1.0

    @classmethod
    def to_ground(cls, a: Side, **kwargs) -> Connection:
        """Connection of side ``a`` to the rigid ground (same keywords as the constructor)."""
        return cls(a, None, **kwargs)

    @property
    def n_dofs(self) -> int:
        """Number of connection DOFs ``m``."""
        return len(self.labels_a)

    @property
    def is_rigid(self) -> bool:
        """True when ``Gamma = 0``."""
        return all(v is None for v in (self._stiffness, self._damping, self._impedance, self._receptance))

    def __repr__(self) -> str:
        kind = "rigid" if self.is_rigid else "flexible"
        return f"Connection({self.name!r}: {self.a} -> {self.b or 'ground'}, {self.n_dofs} DOFs, {kind})"

    def negated(self) -> Connection:
        """Copy with the joint receptance negated (``Gamma -> -Gamma``), used by decoupling."""
        new = object.__new__(Connection)
        new.__dict__.update(self.__dict__)
        new._sign = -self._sign
        return new

    def joint_receptance(self, frequency_hz: NDArray[np.float64]) -> NDArray[np.complex128] | None:
        """``Gamma (..., F, m, m)`` at the given frequencies [Hz], or ``None`` when rigid."""
        if self.is_rigid:
            return None
        where = f"connection {self.name!r}"
        F, m = frequency_hz.size, self.n_dofs
        if self._receptance is not None:
            gamma, field = self._receptance.astype(np.complex128), "receptance"
        else:
            if self._impedance is not None:
                Z, field = self._impedance.astype(np.complex128), "impedance"
            else:
                w = 2 * np.pi * frequency_hz[:, None, None]
                Z = np.zeros((F, m, m), dtype=np.complex128)
                if self._stiffness is not None:
                    Z = Z + self._frequency_broadcast(self._stiffness, F, f"{where}: stiffness")
                if self._damping is not None:
                    Z = Z + 1j * w * self._frequency_broadcast(self._damping, F, f"{where}: damping")
                field = "stiffness/damping"
            Z = self._frequency_broadcast(Z, F, f"{where}: {field}")
            gamma, cond = equilibrated_inverse(Z)
            bad = cond > 1e13
            if gamma is None or bad.any():
                bad_f = bad.reshape(-1, F).any(axis=0)
                raise CouplingError(
                    f"{where}: joint impedance Z = K + i w C is singular {_describe_frequencies(frequency_hz, bad_f)}; "
                    "a flexible joint needs an invertible Z (use a rigid connection, or fewer "
                    "connection DOFs, for directions without a spring)"
                )
        gamma = self._frequency_broadcast(gamma, F, f"{where}: {field}")
        return self._sign * gamma

    @staticmethod
    def _frequency_broadcast(a: NDArray, F: int, field: str) -> NDArray:
        if a.ndim == 2:
            a = a[None]
        if a.shape[-3] not in (1, F):
            raise CouplingError(
                f"{field}: frequency axis (third from last) has length {a.shape[-3]}, expected 1 or F={F}"
            )
        return np.broadcast_to(a, a.shape[:-3] + (F,) + a.shape[-2:])

    def force_on(self, side: str, interface_force: ArrayLike, transfer: bool = False) -> NDArray[np.complex128]:
        """Load on ``side`` (``"a"`` or ``"b"``) in that substructure's own coordinates.

        ``interface_force`` is this connection's ``lambda``: vectors ``(..., F, m)``
        or, with ``transfer=True``, transfers ``(..., F, m, k)``. Returns
        ``+T_B^T lambda`` for ``"b"`` and ``-T_A^T lambda`` for ``"a"``.
        """
        if side not in ("a", "b") or (side == "b" and self.b is None):
            raise CouplingError(f"connection {self.name!r}: side must be 'a' or 'b' (not 'b' for ground), got {side!r}")
        lam = np.asarray(interface_force, dtype=np.complex128)
        T = self.transform_a if side == "a" else self.transform_b
        sign = -1.0 if side == "a" else 1.0
        if T is None:
            return sign * lam
        Tt = np.swapaxes(T, -1, -2)[..., None, :, :]
        return sign * (Tt @ lam if transfer else (Tt @ lam[..., None])[..., 0])

"""The plate's Craig-Bampton model: one object, built by ``fem.build`` and read back from the plate file.

Coordinates ``x = [u_b (6 per reference point: mounts, then response points), q (n_q
fixed-interface modes, mass-normalized)]``::

    M = [[M_bb, M_bq], [M_bq^T, I]],   K = blockdiag(K_bb, diag(omega_q^2))

``K_bb`` is the static stiffness at the reference points (inverse of the static
receptance). The plate build makes the model from the Ritz model on the retained
modes and the static solutions (`subspace_craig_bampton`,
`fem.build.ritz_craig_bampton`): exact constraint modes, every retained
free-interface mode exactly, Ritz fixed-interface modes. The plate file stores the damping of the free plate
(`fem.frf.Damping`, on its retained free-interface modes); a CB model can carry
it in two ways, named here and chosen explicitly by every user:

- `FREE_INTERFACE` (``"free_interface"``): the CB model's own free-interface
  modes ``Phi`` (eigenvectors of K, M) standing for the plate file's retained
  modes (the first ``n_retained``) get the modal damping,
  ``C = (M Phi_r) diag(c_r) (M Phi_r)^T``; the rest stay undamped, as the
  residual flexibility of the modal + residual receptance is. Consistent with
  ``PlateData.receptance`` (the FBS plate). ``modal_ratio`` zeta:
  ``c_r = 2 zeta omega_r``; ``loss_factor`` eta has no viscous form, the
  equivalent viscous damping at ``omega_ref`` is used, ``c_r = eta omega_r^2 / omega_ref``.
  Used by the multibody superelement.
- `FIXED_INTERFACE` (``"fixed_interface"``): the ratio on the fixed-interface
  modes q, ``C = blockdiag(0, diag(2 zeta omega_q))`` (``zeta = eta / 2`` for a
  loss factor); the boundary block undamped. Cheaper (no eigensolution) and
  frequency-independent, but it damps other shapes than the FBS plate. Used by
  the coupled natural frequencies and damping ratios of the couple step.

The difference between the two rules on the coupled modes of the default CMG on
the plate is measured in ``tests/test_craig_bampton.py`` and quoted in docs/plate.md.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from common.dynamics import dynamic_stiffness

from .frf import Damping
from .modal import count_rigid, reference_vectors

def symmetric_definite_eigh(K: NDArray[np.float64], M: NDArray[np.float64]
                            ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Eigenvalues (ascending) and M-normalized eigenvectors (columns) of ``K x = lam M x``, M positive definite.

    LAPACK's ``sygv`` recipe with NumPy alone (SciPy's import would cost the couple job 0.3 s): ``M = L L^T``,
    ``A = L^-1 K L^-T`` symmetric, ``A y = lam y``, ``x = L^-T y``.
    """
    L = np.linalg.cholesky(M)
    Li = np.linalg.inv(L)
    A = Li @ K @ Li.T
    lam, y = np.linalg.eigh(0.5 * (A + A.T))
    return lam, Li.T @ y


FREE_INTERFACE = "free_interface"
FIXED_INTERFACE = "fixed_interface"
DAMPING_RULES = (FREE_INTERFACE, FIXED_INTERFACE)


@dataclass(frozen=True, eq=False)
class CraigBampton:
    """Craig-Bampton blocks (SI): ``K_bb, M_bb [nb, nb]``, ``M_bq [nb, nq]``, ``omega_q [nq]`` rad/s.

    ``damping`` and ``n_retained`` (number of retained free-interface plate modes)
    are known once the model is read back from a plate file (`from_plate`).
    """

    K_bb: NDArray[np.float64]
    M_bb: NDArray[np.float64]
    M_bq: NDArray[np.float64]
    omega_q: NDArray[np.float64]
    damping: Damping | None = None
    n_retained: int = 0

    def __post_init__(self) -> None:
        nb, nq = self.K_bb.shape[0], np.asarray(self.omega_q).size
        if nb % 6 or self.K_bb.shape != (nb, nb) or self.M_bb.shape != (nb, nb) or self.M_bq.shape != (nb, nq):
            raise ValueError(
                f"inconsistent Craig-Bampton blocks (K_bb {self.K_bb.shape}, M_bb {self.M_bb.shape}, "
                f"M_bq {self.M_bq.shape}, {nq} modes): expected K_bb, M_bb [nb, nb] with nb = 6 x points "
                "and M_bq [nb, nq]"
            )

    @classmethod
    def from_plate(cls, plate) -> "CraigBampton":
        """From a ``fem.plate_file.PlateData`` (its ``cb_*`` blocks, damping and retained modes)."""
        try:
            return cls(plate.cb_K_bb, plate.cb_M_bb, plate.cb_M_bq, plate.cb_omega_q, plate.damping,
                       int(plate.modal_frequency_hz.size))
        except ValueError as exc:
            raise ValueError(f"plate file '{plate.path}': {exc}") from None

    @property
    def n_boundary(self) -> int:
        """Boundary DOFs ``nb`` (6 per reference point)."""
        return self.K_bb.shape[0]

    @property
    def n_modes(self) -> int:
        """Fixed-interface modal coordinates ``nq``."""
        return self.omega_q.size

    @cached_property
    def mass(self) -> NDArray[np.float64]:
        """M [nb + nq, nb + nq], symmetric."""
        m = np.block([[self.M_bb, self.M_bq], [self.M_bq.T, np.eye(self.n_modes)]])
        return 0.5 * (m + m.T)

    @cached_property
    def stiffness(self) -> NDArray[np.float64]:
        """K [nb + nq, nb + nq] = blockdiag(K_bb, diag(omega_q^2)), symmetric."""
        nb = self.n_boundary
        k = np.zeros((nb + self.n_modes,) * 2)
        k[:nb, :nb] = self.K_bb
        k[nb:, nb:] = np.diag(self.omega_q**2)
        return 0.5 * (k + k.T)

    @cached_property
    def free_modes(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Free-interface natural frequencies [n] rad/s and mass-normalized shapes [n, n] (column k = mode k)
        of the CB model (a free plate's rigid-body modes first, at 0 rad/s)."""
        lam, phi = symmetric_definite_eigh(self.stiffness, self.mass)
        r = count_rigid(lam)  # a free plate: its rigid-body modes (counted by size) at exactly 0, undamped
        lam[:r] = 0.0
        if np.any(lam[r:] <= 0.0):
            raise ValueError("the Craig-Bampton stiffness is indefinite")
        return np.sqrt(lam), phi

    def damping_matrix(self, rule: str, omega_ref: float | None = None) -> NDArray[np.float64]:
        """Viscous C [nb + nq, nb + nq] of the plate's damping by ``rule`` (module docstring).

        ``omega_ref`` [rad/s, > 0]: the frequency at which a loss factor is matched (free-interface rule).
        """
        if self.damping is None:
            raise ValueError("this Craig-Bampton model carries no damping (read it with CraigBampton.from_plate)")
        d, nb = self.damping, self.n_boundary
        if rule == FIXED_INTERFACE:
            zeta = d.value if d.model == "modal_ratio" else 0.5 * d.value
            c = np.zeros_like(self.stiffness)
            c[nb:, nb:] = np.diag(2 * zeta * self.omega_q)
            return c
        if rule != FREE_INTERFACE:
            raise ValueError(f"Craig-Bampton damping rule must be one of {DAMPING_RULES}, got {rule!r}")
        omega, phi = self.free_modes
        n_ret = min(self.n_retained, omega.size)
        if d.model == "modal_ratio":
            c_modal = 2.0 * d.value * omega[:n_ret]
        else:
            if omega_ref is None or not omega_ref > 0.0:
                raise ValueError("loss-factor plate damping needs a reference frequency > 0 rad/s "
                                 "(equivalent viscous damping there)")
            c_modal = d.value * omega[:n_ret] ** 2 / omega_ref
        mphi = self.mass @ phi[:, :n_ret]
        c = mphi @ np.diag(c_modal) @ mphi.T
        return 0.5 * (c + c.T)

    def receptance(self, omega_rad_s: ArrayLike, damping: ArrayLike | None = None) -> NDArray[np.complex128]:
        """Receptance at the boundary DOFs [F, nb, nb] of ``(K + i w C - w^2 M)^-1`` (C = None: undamped)."""
        z = dynamic_stiffness(np.atleast_1d(np.asarray(omega_rad_s, dtype=float)), self.mass, self.stiffness, damping)
        return np.linalg.inv(z.astype(np.complex128))[:, : self.n_boundary, : self.n_boundary]


def subspace_craig_bampton(K: NDArray[np.float64], M: NDArray[np.float64], C: NDArray[np.float64],
                           Psi: NDArray[np.float64], K_bb: NDArray[np.float64] | None = None,
                           rigid: NDArray[np.float64] | None = None) -> CraigBampton:
    """Craig-Bampton blocks of a reduced (Ritz) model ``K, M [m, m]`` with boundary DOFs ``u_b = C x``, ``C [nb, m]``.

    ``Psi [m, nb]``: the constraint modes in the reduced coordinates (``C Psi = I``,
    static equilibrium with the boundary held; the caller knows them from the
    static solutions); ``K_bb`` their stiffness ``Psi^T K Psi`` when known more
    accurately (the inverse of the static receptance). Fixed-interface modes:
    ``(Z^T K Z, Z^T M Z)`` with ``Z`` an orthonormal basis of ``ker C``,
    mass-normalized, each with the sign that makes ``r^T M q > 0`` for the fixed
    reference vector ``r`` (`fem.modal.reference_vectors`): the signs of ``M_bq``
    do not follow the round-off of the inputs. ``rigid`` [nb, r]: a free structure's rigid-body motion at
    the boundary, whose round-off is projected out of ``K_bb``. `ValueError`
    when ``C`` does not have full row rank.
    """
    nb, m = C.shape
    _, s, Vt = np.linalg.svd(C)
    if nb > m or s[-1] <= 1e-12 * s[0]:
        raise ValueError(f"the {nb} boundary DOFs are not independent in the {m}-dimensional reduced model")
    Z = Vt[nb:].T  # [m, m - nb]
    lam, Y = symmetric_definite_eigh(Z.T @ K @ Z, Z.T @ M @ Z)
    Q = Z @ Y  # fixed-interface modes, mass-normalized
    Q *= np.where(reference_vectors(m, 1)[:, 0] @ M @ Q < 0, -1.0, 1.0)  # sign rule r^T M q > 0 (as fem.modal's)
    K_bb = Psi.T @ K @ Psi if K_bb is None else K_bb
    if rigid is not None and rigid.shape[1]:
        Qr, _ = np.linalg.qr(rigid)
        P = np.eye(nb) - Qr @ Qr.T
        K_bb = P @ (0.5 * (K_bb + K_bb.T)) @ P
    M_bb = Psi.T @ M @ Psi
    return CraigBampton(0.5 * (K_bb + K_bb.T), 0.5 * (M_bb + M_bb.T), Psi.T @ M @ Q, np.sqrt(np.maximum(lam, 0.0)))

"""The plate as a Craig-Bampton superelement for the time-domain model.

Coordinates ``x = [u_b (6 per mount), q (n_q fixed-interface modes)]`` from
the plate file: ``M = [[M_bb, M_bq], [M_bq^T, I]]``, ``K = blockdiag(K_bb,
diag(omega_q^2))``; u_b is the small 6-DOF motion ``[ux, uy, uz, rx, ry, rz]``
of each mount reference point in plate axes.

Damping, consistent with the DSM plate receptance (``PlateData.receptance``):

- ``modal_ratio`` zeta: the superelement's own free-interface modes
  ``Phi`` (eigenvectors of K, M, mass-normalized) that stand for the plate
  file's retained modes (the first ``n_retained``) get the viscous ratio zeta,
  ``C = (M Phi_r) diag(2 zeta omega_r) (M Phi_r)^T``; the rest stay undamped,
  as the DSM's residual flexibility is undamped. This is the physical damping
  matrix ``fem.frf.direct_frf`` uses for its reference.
- ``loss_factor`` eta: structural damping has no time-domain form; the
  retained modes get the viscous damping that matches ``eta`` at the spin
  frequency (``c_r = eta omega_r^2 / W``); the residual's 1/(1 + i eta) is not
  represented (a difference of order eta x the residual share of the response).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
from numpy.typing import ArrayLike, NDArray

from fem.plate_file import PlateData

__all__ = ["PlateSuperelement", "plate_superelement"]


@dataclass(frozen=True)
class PlateSuperelement:
    """Craig-Bampton plate model (SI). M, K, C: [n, n] with n = 6 n_mounts + n_q.

    free_frequency_hz [n]: its free-interface natural frequencies;
    n_retained: how many of them carry the DSM modal damping;
    reference_points [n_mounts, 3] m (plate axes).
    """

    M: NDArray[np.float64]
    K: NDArray[np.float64]
    C: NDArray[np.float64]
    free_frequency_hz: NDArray[np.float64]
    n_retained: int
    reference_points: NDArray[np.float64]
    damping_note: str

    @property
    def n_mounts(self) -> int:
        return self.reference_points.shape[0]

    @property
    def n_modes(self) -> int:
        """Number of fixed-interface modal coordinates q."""
        return self.M.shape[0] - 6 * self.n_mounts

    def mount_receptance(self, omega_rad_s: ArrayLike) -> NDArray[np.complex128]:
        """Receptance [F, 6 n_mounts, 6 n_mounts] at the mount DOFs, (K + i w C - w^2 M)^-1."""
        w = np.atleast_1d(np.asarray(omega_rad_s, dtype=float))
        z = self.K[None] + 1j * w[:, None, None] * self.C[None] - (w * w)[:, None, None] * self.M[None]
        nb = 6 * self.n_mounts
        return np.linalg.inv(z)[:, :nb, :nb]


def plate_superelement(plate: PlateData, spin_rad_s: float) -> PlateSuperelement:
    """Build the superelement of ``plate`` (spin W [rad/s] only matters for loss-factor damping)."""
    nb = plate.cb_K_bb.shape[0]
    nq = plate.cb_omega_q.size
    if nb % 6 or plate.cb_M_bb.shape != (nb, nb) or plate.cb_M_bq.shape != (nb, nq):
        raise ValueError(
            f"plate file '{plate.path}': inconsistent Craig-Bampton blocks (K_bb {plate.cb_K_bb.shape}, "
            f"M_bb {plate.cb_M_bb.shape}, M_bq {plate.cb_M_bq.shape}, {nq} modes)"
        )
    m = np.block([[plate.cb_M_bb, plate.cb_M_bq], [plate.cb_M_bq.T, np.eye(nq)]])
    k = sla.block_diag(plate.cb_K_bb, np.diag(plate.cb_omega_q**2))
    lam, phi = sla.eigh(k, m)
    if lam[0] <= 0.0:
        raise ValueError(f"plate file '{plate.path}': the Craig-Bampton model has a rigid-body mode (plate not supported)")
    omega = np.sqrt(lam)
    n_ret = min(plate.modal_frequency_hz.size, omega.size)
    mphi = m @ phi[:, :n_ret]
    d = plate.damping
    if d.model == "modal_ratio":
        c_modal = 2.0 * d.value * omega[:n_ret]
        note = f"modal_ratio zeta = {d.value:g} on the {n_ret} superelement modes standing for the retained plate modes"
    else:
        if not spin_rad_s > 0.0:
            raise ValueError("loss-factor plate damping needs a spin speed > 0 (equivalent viscous damping at W)")
        c_modal = d.value * omega[:n_ret] ** 2 / spin_rad_s
        note = (f"loss_factor eta = {d.value:g} as equivalent viscous damping at W on {n_ret} modes; "
                "residual structural damping not represented")
    c = mphi @ np.diag(c_modal) @ mphi.T
    return PlateSuperelement(
        M=0.5 * (m + m.T), K=0.5 * (k + k.T), C=0.5 * (c + c.T),
        free_frequency_hz=omega / (2 * np.pi), n_retained=n_ret,
        reference_points=np.asarray(plate.reference_points, dtype=float).reshape(-1, 3),
        damping_note=note,
    )

"""The dynamic stiffness of a linear second-order system, batched over frequency (one formula for all).

``M x'' + (C + G) x' + K x = f`` with ``x(t) = Re{X e^{i w t}}`` gives
``Z(w) X = F``, ``Z = K - w^2 M + i w (C + G)``; the receptance is ``Z^-1``.
Matrices in SI (kg, N s/m, N/m and their rotational counterparts); ``G`` is
the gyroscopic matrix already multiplied by the spin rate.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


def dynamic_stiffness(
    omega_rad_s: ArrayLike,
    mass: ArrayLike,
    stiffness: ArrayLike,
    damping: ArrayLike | None = None,
    gyroscopic: ArrayLike | None = None,
) -> NDArray:
    """``Z = K - w^2 M + i w (C + G)`` of shape ``broadcast(..., F, n, n)``.

    ``omega_rad_s`` [F]; each matrix ``(..., n, n)`` broadcast against ``(..., F, n, n)``:
    ``(n, n)`` is the same at every frequency, ``(F, n, n)`` one matrix per sample,
    ``(B, 1, n, n)`` adds a batch dimension. Real when ``C`` and ``G`` are None.
    """
    w = np.asarray(omega_rad_s, dtype=float)[:, None, None]
    K, M = np.asarray(stiffness), np.asarray(mass)
    extras = [np.asarray(a) for a in (damping, gyroscopic) if a is not None]
    if not extras or any(np.iscomplexobj(a) for a in (K, M, *extras)):
        Z = K - w**2 * M
        for extra in extras:
            Z = Z + 1j * w * extra
        return Z
    # real matrices: real and imaginary parts written in place (the same values, without complex temporaries)
    Z = np.empty(np.broadcast_shapes(w.shape, K.shape, M.shape, *(a.shape for a in extras)), dtype=np.complex128)
    np.multiply(w**2, M, out=Z.real)
    np.subtract(K, Z.real, out=Z.real)
    np.multiply(w, extras[0], out=Z.imag)
    for extra in extras[1:]:
        Z.imag += w * extra
    return Z


def dynamic_stiffness_entry_major(
    omega_rad_s: ArrayLike,
    mass: ArrayLike,
    stiffness: ArrayLike,
    damping: ArrayLike | None = None,
    gyroscopic: ArrayLike | None = None,
) -> NDArray[np.complex128]:
    """The same ``Z`` stored entry-major, ``[n, n, F]`` complex (the layout of `coupling.batched`).

    Matrices ``(n, n)``, or ``(F, n, n)`` for one matrix per sample; only the
    entries that are nonzero in some matrix are computed (the others stay 0).
    """
    w = np.asarray(omega_rad_s, dtype=float)
    mats = [np.asarray(a, dtype=float) for a in (mass, stiffness, damping, gyroscopic) if a is not None]
    n = mats[0].shape[-1]
    Z = np.zeros((n, n, w.size), dtype=np.complex128)
    terms = [(-(w**2), mass), (None, stiffness)] + [(w, a) for a in (damping, gyroscopic) if a is not None]
    for i, j in zip(*np.nonzero(np.any([np.any(m != 0, axis=tuple(range(m.ndim - 2))) for m in mats], axis=0))):
        z = Z[i, j]
        for factor, a in terms:
            v = np.asarray(a, dtype=float)[..., i, j]
            if factor is None:
                z.real += v
            elif factor is w:
                z.imag += w * v
            else:
                z.real += factor * v
    return Z

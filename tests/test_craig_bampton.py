"""The one Craig-Bampton plate object (fem.craig_bampton) and its damping rules.

The coupled natural frequencies of the CMG on the plate come from the CB model's
complex eigenvalues; the FBS transfer (modal + residual plate receptance) is an
independent route: its half-power bandwidths give the damping ratios. The
free-interface rule (the one both the coupled-modes step and the multibody plate
use) matches them; the fixed-interface rule is measured against them.
"""

import numpy as np
import pytest

import cmg
from fem.craig_bampton import FIXED_INTERFACE, FREE_INTERFACE, CraigBampton
from fem.plate_file import read_plate
from pipelines.cmg_plate import coupled_modes, transfers


@pytest.fixture(scope="module")
def plate(coarse_plate_file):
    return read_plate(coarse_plate_file)


def half_power_damping(params, theta, plate, f0, zeta_guess, n=801):
    """zeta = (f2 - f1) / (2 f_peak) of the largest load-transfer magnitude around f0."""
    f = f0 * (1 + np.linspace(-4 * zeta_guess, 4 * zeta_guess, n))
    mag = np.abs(transfers(params, np.array([theta]), f, plate.receptance(f)).flexible_load[0]).max(axis=(1, 2))
    k = np.argmax(mag)
    above = np.flatnonzero(mag >= mag[k] / np.sqrt(2))
    assert above.size == above[-1] - above[0] + 1 and 0 < above[0] and above[-1] < n - 1
    return (f[above[-1]] - f[above[0]]) / (2 * f[k])


def test_coupled_mode_damping_equals_the_fbs_half_power_bandwidth(plate):
    p = cmg.CMGParams.default()
    free = coupled_modes(p, np.array([0.0]), plate, f_max_hz=250.0)
    fixed = coupled_modes(p, np.array([0.0]), plate, f_max_hz=250.0, damping_rule=FIXED_INTERFACE)
    fn, z_free, z_fixed = free.natural_frequency_hz[0], free.damping_ratio[0], fixed.damping_ratio[0]
    keep = np.isfinite(fn)
    assert keep.sum() >= 4
    # damping hardly moves the frequencies: the two rules give the same ones
    assert np.nanmax(np.abs(fixed.natural_frequency_hz[0] / fn - 1)) < 1e-5
    rows = []
    for f0, zf, zx in zip(fn[keep], z_free[keep], z_fixed[keep]):
        zhp = half_power_damping(p, 0.0, plate, f0, zf)
        rows.append((f0, zhp, zf / zhp - 1, zx / zhp - 1))
        assert abs(zf / zhp - 1) < 0.03, (f0, zf, zhp)
    print("f [Hz], half-power zeta, free-interface rule error, fixed-interface rule error")
    for r in rows:
        print(f"{r[0]:9.3f} {r[1]:.4e} {r[2]:+.3%} {r[3]:+.3%}")
    # the fixed-interface rule (the couple step's rule before one CB object) misses the plate-dominated modes
    assert max(abs(r[3]) for r in rows) > 0.2


def test_rules_and_bad_input(plate):
    cb = CraigBampton.from_plate(plate)
    nb = cb.n_boundary
    fixed = cb.damping_matrix(FIXED_INTERFACE)
    assert np.array_equal(fixed[:nb], np.zeros_like(fixed[:nb]))
    assert np.allclose(np.diag(fixed)[nb:], 2 * plate.damping.value * cb.omega_q, rtol=1e-15)
    free = cb.damping_matrix(FREE_INTERFACE)
    omega, phi = cb.free_modes
    modal = np.diag(phi.T @ free @ phi)
    r = cb.n_retained
    assert np.allclose(modal[:r], 2 * plate.damping.value * omega[:r], rtol=1e-8)
    with pytest.raises(ValueError, match="damping rule must be one of"):
        cb.damping_matrix("rayleigh")
    with pytest.raises(ValueError, match="inconsistent Craig-Bampton blocks"):
        CraigBampton(cb.K_bb[:5, :5], cb.M_bb, cb.M_bq, cb.omega_q)
    with pytest.raises(ValueError, match="carries no damping"):
        CraigBampton(cb.K_bb, cb.M_bb, cb.M_bq, cb.omega_q).damping_matrix(FREE_INTERFACE)


def test_numpy_generalized_eigh_equals_lapack_sygvd(plate):
    """The NumPy-only K x = lam M x of the CB model (no SciPy import in the couple job) against scipy.linalg.eigh."""
    import scipy.linalg as sla

    from fem.craig_bampton import symmetric_definite_eigh

    cb = CraigBampton.from_plate(plate)
    lam, phi = symmetric_definite_eigh(cb.stiffness, cb.mass)
    ref, phi_ref = sla.eigh(cb.stiffness, cb.mass)
    assert np.max(np.abs(lam - ref)) <= 1e-12 * np.abs(ref).max()
    assert np.allclose(phi.T @ cb.mass @ phi, np.eye(lam.size), atol=1e-10)  # M-normalized
    # same vectors up to sign (the spectrum of the CB model is simple)
    sign = np.sign(np.sum(phi * phi_ref, axis=0))
    assert np.max(np.abs(phi * sign - phi_ref)) <= 1e-8 * np.abs(phi_ref).max()

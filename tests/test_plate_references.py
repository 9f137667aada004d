"""Plate element against independent references: Navier FSDT closed form
(simply supported), Leissa's Kirchhoff values (thin clamped: no shear
locking), rigid-body modes of a free plate, total mass."""

import numpy as np
import pytest

from fem.laminate import Laminate, Layer, ahsp
from fem.mesh import rectangle
from fem.modal import normal_modes
from fem.model import PlateModel


def navier_fsdt(lam: Laminate, a: float, b: float, n_modes: int, mn_max: int = 8) -> np.ndarray:
    """Natural frequencies (Hz) of a simply supported (SS-1) rectangular FSDT plate.

    Reddy, *Mechanics of Laminated Composite Plates and Shells*, 2nd ed., sec. 6.6 /
    7.3: specially orthotropic symmetric laminate (A16 = A26 = D16 = D26 = 0,
    B = 0), w = W sin(al x) sin(be y), phi_x = X cos(al x) sin(be y),
    phi_y = Y sin(al x) cos(be y), u = U cos sin, v = V sin cos, al = m pi/a,
    be = n pi/b, m, n >= 0 (for m = 0 or n = 0 only the amplitudes whose trial
    function is not identically zero remain: in-plane shear and twist-shear
    families). Bending: 3x3 eigenproblem per (m, n); membrane: 2x2.
    Returns the lowest ``n_modes`` frequencies over all (m, n) and both families.
    """
    A, B, D = lam.abd()
    As = lam.shear()
    I0, I1, I2 = lam.inertias()
    assert np.allclose(B, 0, atol=1e-6 * np.abs(D).max())
    A55, A44 = As[0, 0], As[1, 1]
    out = []
    for m in range(0, mn_max + 1):
        for n in range(0, mn_max + 1):
            if m == 0 and n == 0:
                continue
            al, be = m * np.pi / a, n * np.pi / b
            S = np.array([
                [A55 * al**2 + A44 * be**2, A55 * al, A44 * be],
                [A55 * al, D[0, 0] * al**2 + D[2, 2] * be**2 + A55, (D[0, 1] + D[2, 2]) * al * be],
                [A44 * be, (D[0, 1] + D[2, 2]) * al * be, D[2, 2] * al**2 + D[1, 1] * be**2 + A44],
            ])
            # amplitudes whose trial function is not identically zero for this (m, n)
            keep = np.array([m > 0 and n > 0, n > 0, m > 0])
            S, Mm = S[np.ix_(keep, keep)], np.diag([I0, I2, I2])[np.ix_(keep, keep)]
            out.extend(np.sqrt(np.linalg.eigvals(np.linalg.solve(Mm, S)).real))
            Sm = np.array([
                [A[0, 0] * al**2 + A[2, 2] * be**2, (A[0, 1] + A[2, 2]) * al * be],
                [(A[0, 1] + A[2, 2]) * al * be, A[2, 2] * al**2 + A[1, 1] * be**2],
            ])
            keep = np.array([n > 0, m > 0])  # u = U cos sin, v = V sin cos
            out.extend(np.sqrt(np.linalg.eigvalsh(Sm[np.ix_(keep, keep)] / I0)))
    return np.sort(out)[:n_modes] / (2 * np.pi)


def fe_frequencies(lam, a, b, edges, n_x, n_y, n_modes=6):
    mesh = rectangle(a, b, [], element_size=max(a / n_x, b / n_y), growth=1.0)
    pm = PlateModel.build(mesh, lam, {k: edges for k in mesh.boundaries})
    return normal_modes(pm.Kr, pm.Mr, cutoff_hz=0.0, min_modes=n_modes + 2).frequency_hz[:n_modes], pm


def test_navier_isotropic_thick_plate():
    """Isotropic square plate a/h = 10 (k = 5/6), simply supported: first 6 within 0.1 %."""
    a, h = 1.0, 0.1
    lam = Laminate((Layer.isotropic(h, 210e9, 0.3, 7850.0),), shear_model="correction_factor")
    ref = navier_fsdt(lam, a, a, 6)
    fe, _ = fe_frequencies(lam, a, a, "simply_supported", 12, 12)
    err = np.abs(fe / ref - 1)
    print("Navier isotropic a/h=10 [Hz]", ref.round(3), "FE", fe.round(3), "max rel err", err.max())
    assert err.max() < 1e-3


def test_navier_sandwich_plate():
    """The AHSP sandwich laminate on a 1.0 x 0.5 m simply supported plate: first 6 within 0.1 %."""
    lam = ahsp()
    ref = navier_fsdt(lam, 1.0, 0.5, 6)
    fe, _ = fe_frequencies(lam, 1.0, 0.5, "simply_supported", 20, 10)
    err = np.abs(fe / ref - 1)
    print("Navier sandwich [Hz]", ref.round(3), "FE", fe.round(3), "max rel err", err.max())
    assert err.max() < 1e-3


LEISSA_CLAMPED_SQUARE = np.array([35.99, 73.39, 73.39, 108.2, 131.6, 132.2])  # lambda = w a^2 sqrt(rho h / D), nu = 0.3


def test_thin_clamped_plate_leissa_no_shear_locking():
    """Span/thickness 1000, clamped square: first 6 within 0.2 % of Kirchhoff (Leissa 1973)."""
    a, h, E, nu, rho = 1.0, 1e-3, 70e9, 0.3, 2700.0
    lam = Laminate((Layer.isotropic(h, E, nu, rho),), shear_model="correction_factor")
    fe, _ = fe_frequencies(lam, a, a, "clamped", 16, 16)
    D = E * h**3 / (12 * (1 - nu**2))
    lam_fe = 2 * np.pi * fe * a**2 * np.sqrt(rho * h / D)
    err = np.abs(lam_fe / LEISSA_CLAMPED_SQUARE - 1)
    print("Leissa", LEISSA_CLAMPED_SQUARE, "FE", lam_fe.round(3), "max rel err", err.max())
    assert err.max() < 2e-3


def test_thin_plate_same_mesh_accuracy_as_thick():
    """Locking check: going from a/h = 100 to a/h = 1000 on the same coarse 8 x 8 mesh does not
    degrade the fundamental (a locking element stiffens as h -> 0)."""
    E, nu, rho = 70e9, 0.3, 2700.0
    errs = []
    for h in (1e-2, 1e-3, 1e-4):
        lam = Laminate((Layer.isotropic(h, E, nu, rho),), shear_model="correction_factor")
        fe, _ = fe_frequencies(lam, 1.0, 1.0, "clamped", 8, 8, n_modes=1)
        D = E * h**3 / (12 * (1 - nu**2))
        errs.append(2 * np.pi * fe[0] * np.sqrt(rho * h / D) / 35.985 - 1)
    print("fundamental rel. deviation from Kirchhoff for a/h = 100, 1000, 10000:", errs)
    assert abs(errs[2]) < 1e-3 and abs(errs[1]) < 1e-3


@pytest.mark.parametrize("lam", [ahsp(), Laminate((Layer.isotropic(0.01, 200e9, 0.3, 7800.0),))], ids=["ahsp", "steel"])
def test_free_plate_has_exactly_six_rigid_modes(lam):
    mesh = rectangle(1.0, 0.6, [], element_size=0.1, growth=1.0)
    pm = PlateModel.build(mesh, lam, {})
    f = normal_modes(pm.Kr, pm.Mr, cutoff_hz=0.0, min_modes=10).frequency_hz
    print("free plate frequencies [Hz]", f.round(4))
    assert np.all(f[:6] < 1e-3 * f[6])
    assert f[6] > 1.0


def test_total_mass_equals_laminate_mass_times_area():
    lam = ahsp()
    mesh = rectangle(1.0, 0.5, [], element_size=0.07, growth=1.0)
    pm = PlateModel.build(mesh, lam, {k: "clamped" for k in mesh.boundaries})
    I0 = lam.inertias()[0]
    assert pm.area() == pytest.approx(0.5, rel=1e-12)
    assert pm.total_mass() == pytest.approx(I0 * 0.5, rel=1e-12)
    # sandwich: 2 skins 0.3 mm Al + 29.4 mm core at 50 kg/m^3
    assert I0 == pytest.approx(2 * 0.3e-3 * 2700 + 29.4e-3 * 50, rel=1e-12)


def test_sandwich_shear_and_bending_stiffness_closed_form():
    """A_s = G d^2/h_c, D = E t d^2 / (2 (1 - nu^2)) + skin self-bending (thin-skin sandwich formulas)."""
    lam = ahsp()
    A, B, D = lam.abd()
    t, hc, E, nu = 0.3e-3, 29.4e-3, 70e9, 0.33
    d = hc + t
    assert lam.shear()[0, 0] == pytest.approx(310e6 * d**2 / hc, rel=1e-12)
    assert lam.shear()[1, 1] == pytest.approx(152e6 * d**2 / hc, rel=1e-12)
    Qskin = E / (1 - nu**2)
    D11 = Qskin * (t * d**2 / 2 + t**3 / 6) + 1e6 / (1 - 0.0) * hc**3 / 12
    assert D[0, 0] == pytest.approx(D11, rel=1e-9)
    assert np.abs(B).max() < 1e-6

"""Independent derivation of the CMG equations of motion with symengine (symbolic algebra).

Kinetic energy of rigid bodies with finite rotations (the flywheel spinning at W),
potential energy of 3-D bearing springs at the real bearing points (stiffness
in the outer-race body frame) and of the servo, and a Rayleigh dissipation
function; linearized Lagrange equations from the second-order Taylor terms.
Compared entry by entry with the hand-written substructure-I matrices and with
the point-spring assembled model. SymEngine (a C++ computer-algebra library
with a sympy-like Python API) expands these products in 0.2 s of CPU where
sympy took 18 s; the derivation is the one first written with sympy, and both give
the same matrices to 1e-15.
"""

from __future__ import annotations

import numpy as np
import pytest
import symengine as se

import cmg

EPS = se.Symbol("eps")  # bookkeeping: every coordinate and velocity carries one EPS
W = se.Symbol("W")


def trunc(e: se.Expr, order: int = 2) -> se.Expr:
    """Drop powers of EPS above ``order`` (exact Taylor truncation)."""
    e = se.expand(e)
    return sum((e.coeff(EPS, k) * EPS**k for k in range(order + 1)), se.Integer(0))


def mtrunc(m: se.Matrix, order: int = 2) -> se.Matrix:
    return m.applyfunc(lambda e: trunc(e, order))


def cross(v) -> se.Matrix:
    return se.Matrix([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def rot(axis: int, a: se.Expr) -> se.Matrix:
    """Finite rotation about a coordinate axis (numeric or symbolic angle)."""
    c, s = se.cos(a), se.sin(a)
    if axis == 0:
        return se.Matrix([[1, 0, 0], [0, c, -s], [0, s, c]])
    if axis == 1:
        return se.Matrix([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return se.Matrix([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def rot_eps(axis: int, a: se.Symbol, order: int = 2) -> se.Matrix:
    """rot(axis, EPS a) = exp(EPS a S(e_axis)) to ``order`` in EPS (exact Taylor)."""
    s = cross(se.eye(3)[:, axis])
    out, term = se.eye(3), se.eye(3)
    for n in range(1, order + 1):
        term = term * (EPS * a) * s / n
        out += term
    return out


def vee(a: se.Matrix) -> se.Matrix:
    return se.Matrix([a[2, 1] - a[1, 2], a[0, 2] - a[2, 0], a[1, 0] - a[0, 1]]) / 2


class Body:
    """Rigid body: COM displacement EPS u, finite rotation R(EPS a) = Rx Ry Rz
    (first-order rotation vector EPS a, reference-frame components)."""

    def __init__(self, name: str, nominal: se.Matrix, order: int = 2):
        self.u = se.Matrix(se.symbols(f"{name}_u0:3"))
        self.a = se.Matrix(se.symbols(f"{name}_a0:3"))
        self.ud = se.Matrix(se.symbols(f"{name}_ud0:3"))
        self.ad = se.Matrix(se.symbols(f"{name}_ad0:3"))
        self.order = order
        rx, ry, rz = (rot_eps(i, self.a[i], order) for i in range(3))
        self.r_pert = mtrunc(mtrunc(rx * ry, order) * rz, order)
        self.r = mtrunc(self.r_pert * nominal, order)  # body -> reference frame
        self.pos = EPS * self.u

    @property
    def q(self) -> list:
        return list(self.u) + list(self.a)

    @property
    def qd(self) -> list:
        return list(self.ud) + list(self.ad)

    def rate(self, m: se.Matrix) -> se.Matrix:
        """Time derivative of an expression in the coordinates (chain rule)."""
        out = sum((m.diff(ui) * udi for ui, udi in zip(self.u, self.ud)), se.zeros(*m.shape))
        return out + sum((m.diff(ai) * adi for ai, adi in zip(self.a, self.ad)), se.zeros(*m.shape))

    def omega(self, spin_axis_body: se.Matrix | None = None) -> se.Matrix:
        """Angular velocity (reference-frame components); optional spin W about a body axis."""
        om = vee(mtrunc(self.rate(self.r_pert) * self.r_pert.T, self.order))
        if spin_axis_body is not None:
            om += W * self.r * spin_axis_body
        return om

    def kinetic(self, mass, inertia_body: se.Matrix, spin_axis_body=None) -> se.Expr:
        om = self.omega(spin_axis_body)
        j = mtrunc(self.r * inertia_body * self.r.T, self.order)
        v = EPS * self.ud
        return trunc((mass * (v.T * v)[0] + (om.T * j * om)[0]) / 2, self.order)


def spring_energy(delta: se.Matrix, frame: se.Matrix, k: se.Matrix) -> se.Expr:
    d = mtrunc(frame.T * delta)
    return trunc((d.T * k * d)[0] / 2)


def derive(p: cmg.CMGParams, theta: float, with_connection: bool):
    """Linearized (M, C, G(W=1), K, K_centrifugal) of [flywheel, gimbal(, bracket)]."""
    fw, gb, br = p.flywheel, p.gimbal, p.bracket
    ry = rot(1, se.Float(theta))
    fly, gim = Body("f", ry), Body("g", ry)
    bodies = [fly, gim]
    ez = se.Matrix([0, 0, 1])
    t_kin = fly.kinetic(fw.mass, se.diag(fw.inertia_transverse, fw.inertia_transverse, fw.inertia_polar), ez)
    t_kin += gim.kinetic(gb.mass, se.diag(gb.inertia_x, gb.inertia_y, gb.inertia_z))
    fb = p.flywheel_bearings
    k_fb = se.diag(fb.radial_stiffness, fb.radial_stiffness, fb.axial_stiffness)
    springs = []  # (relative displacement of the bearing point, outer-race frame, stiffness)
    for sgn in (1, -1):
        pt = se.Matrix([0, 0, sgn * fb.half_span])
        springs.append(((fly.pos + fly.r * pt) - (gim.pos + gim.r * pt), gim.r, k_fb))
    servo = None
    if with_connection:
        brk = Body("b", se.eye(3))
        bodies.append(brk)
        t_kin += brk.kinetic(br.mass, se.diag(br.inertia_x, br.inertia_y, br.inertia_z))
        gbr = p.gimbal_bearings
        k_gb = se.diag(gbr.radial_stiffness, gbr.axial_stiffness, gbr.radial_stiffness)
        for sgn in (1, -1):
            pt = se.Matrix([0, sgn * gbr.half_span, 0])
            springs.append(((gim.pos + gim.r * ry.T * pt) - (brk.pos + brk.r * pt), brk.r, k_gb))
        rel = mtrunc(brk.r.T * gim.r * ry.T)  # gimbal rotation relative to its nominal on the bracket
        servo = vee(rel)[1]
    q = sum((b.q for b in bodies), [])
    qd = sum((b.qd for b in bodies), [])
    n = len(q)

    def rate(e: se.Matrix) -> se.Matrix:
        return sum((e.diff(qi) * qdi for qi, qdi in zip(q, qd)), se.zeros(*e.shape))

    v = sum(spring_energy(d, f, k) for d, f, k in springs)
    diss = sum(spring_energy(rate(mtrunc(f.T * d)), se.eye(3), p.damping_beta * k) for d, f, k in springs)
    if servo is not None:
        v += p.servo.stiffness * trunc(servo**2) / 2
        diss += p.damping_beta * p.servo.stiffness * trunc(rate(se.Matrix([servo]))[0] ** 2) / 2

    t2, v2, d2 = (se.expand(e).coeff(EPS, 2) for e in (t_kin, v, diss))
    t1 = se.expand(t_kin).coeff(EPS, 1)
    def num(e) -> np.ndarray:
        return np.array([[float(x.subs({W: 1})) for x in row] for row in e], dtype=float)

    def hessian(e, xs) -> list:
        return [[e.diff(a).diff(b) for b in xs] for a in xs]

    m = num(hessian(t2, qd))
    n_mix = num([[t2.diff(q[i]).diff(qd[j]) for j in range(n)] for i in range(n)])
    k_t = num(hessian(t2, q))  # centrifugal part of T (enters K with a minus sign)
    k = num(hessian(v2, q)) - k_t
    c = num(hessian(d2, qd))
    # first-order terms of T may only be constant-coefficient velocity terms (no static load): their
    # coordinate derivatives vanish up to rounding of the floating-point coefficients
    static = [abs(float(c_)) for s in q if (d := se.expand(t1.diff(s))) != 0
              for c_ in d.as_coefficients_dict().values()]
    assert max(static, default=0.0) < 1e-12 * np.abs(m).max(), max(static)
    # Lagrange: T1 = q^T N qd gives d/dt dT/dqd - dT/dq = (N^T - N) qd; N ~ W
    g1 = n_mix.T - n_mix
    return m, c, g1, k, k_t


def rel_err(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


@pytest.fixture(scope="module")
def params() -> cmg.CMGParams:
    # distinct, non-round values so that no entry can match by coincidence
    return cmg.CMGParams.default().with_overrides(
        {
            "flywheel.mass": 5.3,
            "gimbal.inertia_x": 0.051,
            "gimbal.inertia_y": 0.037,
            "gimbal.inertia_z": 0.029,
            "flywheel_bearings.axial_stiffness": 1.3e7,
            "gimbal_bearings.axial_stiffness": 4.1e7,
            "bracket.inertia_x": 0.031,
            "bracket.inertia_z": 0.043,
        }
    )


def test_substructure_I_matches_lagrange(params):
    m, c, g1, k, k_t = derive(params, 0.0, with_connection=False)
    spin = 777.0
    m0, c0, g0, k0 = cmg.flywheel_gimbal_matrices(params, spin)
    assert np.allclose(k_t, 0.0, atol=1e-12)  # no centrifugal stiffness (axisymmetric rotor)
    for mine, ref in ((m0, m), (c0, c), (k0, k), (g0, spin * g1)):
        assert rel_err(mine, ref) < 1e-12
    assert np.count_nonzero(np.abs(g1) > 1e-12) == 2  # only the flywheel tilt pair


@pytest.mark.parametrize("theta", [0.7])
def test_assembled_matches_lagrange(params, theta):
    m, c, g1, k, k_t = derive(params, theta, with_connection=True)
    assert np.allclose(k_t, 0.0, atol=1e-12)
    spin = 555.0
    mf, cf, gf, kf, labels = cmg.assembled_matrices(params, spin, theta, base="free", frame="0")
    assert labels == cmg.ASSEMBLED_DOFS["free"]
    for mine, ref in ((mf, m), (cf, c), (kf, k), (gf, spin * g1)):
        assert rel_err(mine, ref) < 1e-12
    mr, cr, gr, kr, _ = cmg.assembled_matrices(params, spin, theta, base="rigid", frame="0")
    for mine, ref in ((mr, m), (cr, c), (kr, k), (gr, spin * g1)):
        assert rel_err(mine, ref[:12, :12]) < 1e-12


def test_imbalance_load_from_rotating_imbalance():
    """Static imbalance: COM offset e at angle phi_s in the rotor frame (U_s = m e).
    Dynamic imbalance: rotor-frame products of inertia J_xz + i J_yz = -U_d e^{i phi_d}.
    The load on the structure is minus the inertial (Lagrange) terms at zero response,
    to first order in the imbalance."""
    t, e, ud = se.symbols("t e ud")
    m_f, it, ip = 5.0, 0.024, 0.04
    phs, phd, spin = 0.4, -1.1, 300.0
    p = cmg.CMGParams.default().with_overrides(
        {
            "flywheel.mass": m_f,
            "imbalance.static": m_f * 1.0,  # e = 1 m per unit of the e-coefficient
            "imbalance.dynamic": 1.0,
            "imbalance.static_phase_rad": phs,
            "imbalance.dynamic_phase_rad": phd,
        }
    )
    fly = Body("f", se.eye(3), order=1)
    r_spin = rot(2, W * t)
    r = fly.r_pert * r_spin
    r_dot = fly.rate(fly.r_pert) * r_spin + fly.r_pert * r_spin.diff(t)
    e_vec = se.Matrix([e * se.cos(phs), e * se.sin(phs), 0])
    v_com = EPS * fly.ud + r_dot * e_vec
    j = se.Matrix([[it, 0, -ud * se.cos(phd)], [0, it, -ud * se.sin(phd)], [-ud * se.cos(phd), -ud * se.sin(phd), ip]])
    om = vee(mtrunc(fly.rate(fly.r_pert) * fly.r_pert.T, 1)) + W * fly.r_pert * se.Matrix([0, 0, 1])
    t_kin = (m_f * (v_com.T * v_com)[0] + (om.T * r * j * r.T * om)[0]) / 2
    t1 = se.expand(trunc(t_kin, 1)).coeff(EPS, 1)
    t1 = se.expand(se.diff(t1, e).subs({e: 0, ud: 0}) + se.diff(t1, ud).subs({e: 0, ud: 0}))
    # T1 = sum A_i(t) q_i + B_i(t) qd_i  ->  generalized load f_i = -(dB_i/dt - A_i)
    loads = [-(se.diff(t1.coeff(qdi), t) - t1.coeff(qi)) for qi, qdi in zip(fly.q, fly.qd)]
    f_ref = cmg.imbalance_load(p, spin)
    for tt in np.linspace(0.0, 0.02, 7):
        expected = np.real(f_ref * np.exp(1j * spin * tt))
        got = np.array([float(x.subs({W: spin, t: tt})) for x in loads])
        assert np.allclose(got, expected, rtol=1e-12, atol=1e-9 * np.max(np.abs(f_ref)))

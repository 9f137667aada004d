"""The nonlinear multibody model of the CMG on the plate (or on a rigid base), in Exudyn.

Global frame = plate axes, origin at the mount reference point (frame a).
No gravity (the DSM has none). Nothing here uses the linearized CMG
matrices: only the parameters.

Bodies (all rigid, full nonlinear rigid-body dynamics):

- flywheel: :class:`~.imbalance.UnbalancedFlywheel` (COM offset, tilted
  principal axes), origin at its geometric centre, attitude ``R_y(theta)`` at
  t = 0, on a rotation-vector Lie-group node (exact rotation update for the
  100 Hz spin). **Free spin**: initial angular velocity W about zf and no
  drive torque. The bearings have no torsional stiffness about the spin axis,
  as in the DSM, so the spin is a free coordinate; only the tiny torque of the
  bearing forces on the offset COM acts on it (the recorded spin rate shows it:
  |dW/W| ~ 1e-9 at the defaults). A speed drive (motor constraint relative to
  the gimbal, as in the paper's Adams model) would tie the flywheel's polar
  inertia to the gimbal's zg rotation, which the DSM does not do.
- gimbal: principal inertias about its COM in frame g, Lie-group node (its
  attitude ``R_y(theta)`` takes any angle), held there by the servo spring.
- bracket: principal inertias about its COM, Tait-Bryan node (its rotations
  stay ~1e-7 rad about the identity, where Tait-Bryan angles are regular).

Lie-group nodes carry their body frame turned by ``NODE_FRAME_OFFSET``: the
rotation-vector formulas lose precision when the rotation vector is near zero
and the motion is a ~1e-7 rad vibration (exudyn 1.13.6; without the offset a
Lie-group bracket gives mount accelerations off by up to 60 %, and at
theta = 0 the gimbal and flywheel drove a spurious 1 kHz oscillation).

COMs of all three at ``[0, 0, l]`` (coincide at every theta: the gimbal turns
about its COM). Connections, each damping ``c = beta k``:

- flywheel bearings: two point spring-dampers at ``+-d_f`` on zf (flywheel
  geometric axis to gimbal housing), radial k_r, axial k_a, axes of frame g;
  none about the spin axis (zero rotational stiffness).
- gimbal bearings: two point spring-dampers at ``+-d_g`` on y0 (gimbal to
  bracket), radial k_r (x0, z0), axial k_a (y0).
- servo: torsional spring-damper k_s about y0 between gimbal and bracket,
  zero at the initial attitude.
- bracket base c2 (``[0, 0, -l]`` from its COM) joined rigidly (generic joint,
  all six axes) to the plate's mount node, or to the ground (rigid base).

Plate: :class:`~.plate_body.PlateSuperelement` as an ``ObjectGenericODE2`` on
one Tait-Bryan node per mount (u_b: its coordinates are the small
displacement and rotation of the mount reference point) plus a generic node
with the modal coordinates q.

Outputs, sampled at 2048 Hz: the joint reaction (load by the CMG on the
plate/base at the mount point); on the plate also the mount node's
coordinate accelerations (= ``[a, alpha]`` to first order) and the load from
the superelement's own equations ``f_b = M_b x'' + C_b x' + K_b x`` (a check of
the joint reaction), and the flywheel spin rate.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from cmg import CMGParams
from common.rotations import rotation_x, rotation_y

from .fft import WINDOWS
from .imbalance import unbalanced_flywheel
from .plate_body import PlateSuperelement

__all__ = [
    "IntegrationSettings",
    "TimeHistory",
    "JOINT_TORQUE_SIGNS",
    "exudyn_version",
    "simulate",
]

# Exudyn's rigid generic joint writes its rotation constraints as
# [z0.y1, z0.x1, x0.y1] = [phi_x, -phi_y, -phi_z] for a small relative rotation
# phi, so its TorqueLocal multipliers are [tau_x, -tau_y, -tau_z] of the torque
# on marker 0's body (ForceLocal is the force on marker 0's body as it is).
# tests/test_validate_model.py pins this on a static case.
JOINT_TORQUE_SIGNS = np.array([1.0, -1.0, -1.0])

# Lie-group nodes carry their body frame turned by this constant rotation
# (R_x(90 deg)), so their rotation vectors never come near zero (see the module
# docstring): R_y(theta) R_z(psi) R_x(90 deg) is never the identity.
NODE_FRAME_OFFSET = rotation_x(0.5 * np.pi)


def _exudyn():
    try:
        import exudyn
        import exudyn.itemInterface as items
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(
            "the multibody validation needs Exudyn: pip install -e .[validate]"
        ) from exc
    return exudyn, items


def exudyn_version() -> str:
    """Installed Exudyn version (ImportError with the install hint if missing)."""
    return str(_exudyn()[0].__version__)


@dataclass(frozen=True)
class IntegrationSettings:
    """Fixed-step implicit integration (generalized-alpha), sampling and the record's window.

    step_s: integration step [s] (an integer fraction of the sample period);
    duration_s: simulated time [s] from rest; settle_s: start-up time not used
    for the amplitudes [s]; sample_rate_hz: sensor sampling [Hz];
    spectral_radius: generalized-alpha rho_inf (1 = trapezoidal rule, no
    numerical damping); window: of the DFT at W (``fft.WINDOWS``).

    Defaults: 1.25 s from rest, the last 1 s (100 spin periods at 6000 rpm) analysed
    with the Hann-squared window, whose 1/k^5 side lobes keep the barely damped
    start-up transient out of the W bin (``fft`` module docstring; docs/validation.md
    measures it against a 4 s run with a 3 s Hann record).
    """

    step_s: float = 2.0**-15
    duration_s: float = 1.25
    settle_s: float = 0.25
    sample_rate_hz: float = 2048.0
    spectral_radius: float = 0.9
    window: str = "hann2"

    def __post_init__(self) -> None:
        for name in ("step_s", "duration_s", "sample_rate_hz"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be > 0, got {v!r}")
        if not (np.isfinite(self.settle_s) and 0.0 <= self.settle_s < self.duration_s):
            raise ValueError(
                f"settle time must be in [0, duration) = [0, {self.duration_s:g}) s, got {self.settle_s!r}"
            )
        if not 0.0 <= self.spectral_radius <= 1.0:
            raise ValueError(f"spectral_radius must be in [0, 1], got {self.spectral_radius!r}")
        if self.window not in WINDOWS:
            raise ValueError(f"window must be one of {', '.join(WINDOWS)}, got {self.window!r}")
        ratio = 1.0 / (self.sample_rate_hz * self.step_s)
        if ratio < 1.0 - 1e-9 or abs(ratio - round(ratio)) > 1e-6:
            raise ValueError(
                f"the step {self.step_s:g} s must divide the sample period 1/{self.sample_rate_hz:g} s "
                "an integer number of times"
            )

    @property
    def n_steps(self) -> int:
        """Steps to cover duration_s (rounded up: the run ends at n_steps x step_s)."""
        return int(np.ceil(self.duration_s / self.step_s - 1e-9))


@dataclass
class TimeHistory:
    """Sampled results of one run (plate axes, SI).

    t [N] s; load [N, 6]: joint reaction = load by the CMG on the plate/base
    at the mount point, moments about it; accel [N, 6] mount acceleration
    (plate only); plate_load [N, 6] the same load from the superelement
    equations (plate only); spin_rate [N] rad/s; wall_s: integration wall time.
    """

    t: NDArray[np.float64]
    load: NDArray[np.float64]
    accel: NDArray[np.float64] | None
    plate_load: NDArray[np.float64] | None
    spin_rate: NDArray[np.float64]
    wall_s: float
    n_steps: int


def _inertia6(j: NDArray) -> list[float]:
    """Exudyn inertia order [Jxx, Jyy, Jzz, Jyz, Jxz, Jxy]."""
    return [float(j[0, 0]), float(j[1, 1]), float(j[2, 2]), float(j[1, 2]), float(j[0, 2]), float(j[0, 1])]


def _rotvec(r: NDArray) -> list[float]:
    """Rotation vector of a rotation matrix (for the Lie-group node reference)."""
    from scipy.spatial.transform import Rotation

    return list(Rotation.from_matrix(r).as_rotvec())


class _Builder:
    """Adds the items of one CMG (and its base) to an Exudyn system (see module docstring).

    The CMG sits at ``position`` [3] m (plate axes, relative to the global origin = mount 0)
    with its frame 0 = ``R0`` [3, 3] (frame-0 axes as columns in plate axes): every body
    position is ``position + R0 x`` and every attitude ``R0 A`` for the model's ``x`` and
    ``A`` at the origin. The single-CMG model is ``position = 0``, ``R0 = I``. ``share``:
    another builder whose system this one adds to (several CMGs in one model).
    """

    def __init__(self, params: CMGParams, theta_rad: float, position: NDArray | None = None,
                 R0: NDArray | None = None, share: "_Builder | None" = None):
        self.exu, self.items = _exudyn()
        if share is None:
            self.sc = self.exu.SystemContainer()
            self.mbs = self.sc.AddSystem()
        else:
            self.sc, self.mbs = share.sc, share.mbs
        self.p = params
        self.theta = float(theta_rad)
        self.position = np.zeros(3) if position is None else np.asarray(position, dtype=float)
        self.R0 = np.eye(3) if R0 is None else np.asarray(R0, dtype=float)
        self.sensors: dict[str, list[int]] = {}
        self.offset: dict[int, NDArray] = {}  # body -> rotation from body frame to node frame
        self.nodes: dict[int, int] = {}

    def sensor_node(self, name: str, node: int, kind: str) -> None:
        ov = getattr(self.exu.OutputVariableType, kind)
        s = self.mbs.AddSensor(self.items.SensorNode(nodeNumber=node, outputVariableType=ov,
                                                     storeInternal=True, writeToFile=False))
        self.sensors.setdefault(name, []).append(s)

    def sensor_object(self, name: str, obj: int, kind: str) -> None:
        ov = getattr(self.exu.OutputVariableType, kind)
        s = self.mbs.AddSensor(self.items.SensorObject(objectNumber=obj, outputVariableType=ov,
                                                       storeInternal=True, writeToFile=False))
        self.sensors.setdefault(name, []).append(s)

    def marker(self, body: int, position, rotation=None) -> int:
        """Rigid marker at ``position`` [m] with axes ``rotation`` (3x3), both in the body frame."""
        q = self.offset.get(body, np.eye(3))  # body frame -> node frame
        r = np.eye(3) if rotation is None else np.asarray(rotation, dtype=float)
        ht = self.exu.HT(rotation=q.T @ r, translation=list(q.T @ np.asarray(position, dtype=float)))
        return self.mbs.AddMarker(self.items.MarkerBodyRigid(bodyNumber=body, localHT=ht))

    def spring(self, body0: int, pos0, rot0, body1: int, pos1, rot1, k6) -> int:
        """Spring-damper on the relative motion of two body frames (components in marker 0's frame)."""
        k = np.diag(np.asarray(k6, dtype=float))
        return self.mbs.AddObject(self.items.ObjectConnectorRigidBodySpringDamper(
            markerNumbers=[self.marker(body0, pos0, rot0), self.marker(body1, pos1, rot1)],
            stiffness=k, damping=self.p.damping_beta * k))

    def com_position(self) -> list[float]:
        """Where the three COMs sit [3] m, plate axes: ``position + R0 [0, 0, l]``."""
        return list(self.position + self.R0 @ [0.0, 0.0, self.p.com_height])

    def lie_group_body(self, mass: float, inertia: NDArray, com: NDArray, attitude: NDArray,
                       omega_body: NDArray) -> int:
        """Rigid body on a rotation-vector Lie-group node at the COM position. inertia [3, 3]
        about the body origin, com [3], omega_body [3] rad/s: body-frame quantities; attitude:
        body frame -> frame 0. The node frame is the body frame turned by NODE_FRAME_OFFSET."""
        it, q = self.items, NODE_FRAME_OFFSET
        node = self.mbs.AddNode(it.NodeRigidBodyRotVecLG(
            referenceCoordinates=self.com_position() + _rotvec(self.R0 @ attitude @ q),
            initialVelocities=[0.0, 0.0, 0.0] + list(q.T @ omega_body)))  # local angular velocity
        body = self.mbs.AddObject(it.ObjectRigidBody(
            mass=mass, inertia=_inertia6(q.T @ inertia @ q), centerOfMass=list(q.T @ com), nodeNumber=node))
        self.offset[body] = q
        self.nodes[body] = node
        return body

    def bodies(self) -> tuple[int, int, int]:
        """Flywheel, gimbal and bracket bodies with their bearing and servo connections.

        The bracket's node frame is the plate axes (its body frame, frame 0, is carried as
        the constant offset ``R0``), so its Tait-Bryan rotations stay small."""
        it, p = self.items, self.p
        rg = rotation_y(self.theta)
        fly = unbalanced_flywheel(p)
        b_f = self.lie_group_body(fly.mass, fly.inertia_reference, fly.com_offset, rg,
                                  np.array([0.0, 0.0, p.spin_rad_s]))
        g = p.gimbal
        b_g = self.lie_group_body(g.mass, np.diag([g.inertia_x, g.inertia_y, g.inertia_z]), np.zeros(3), rg,
                                  np.zeros(3))
        b = p.bracket
        n_b = self.mbs.AddNode(it.NodeRigidBodyRxyz(referenceCoordinates=self.com_position() + [0.0, 0.0, 0.0]))
        J = self.R0 @ np.diag([b.inertia_x, b.inertia_y, b.inertia_z]) @ self.R0.T  # about its COM, plate axes
        b_b = self.mbs.AddObject(it.ObjectRigidBody(mass=b.mass, inertia=_inertia6(J), nodeNumber=n_b))
        self.offset[b_b] = self.R0.T  # body frame (frame 0) -> node frame (plate axes): v_node = R0 v_body

        fb = p.flywheel_bearings
        for s in (1.0, -1.0):  # housing (gimbal, frame g) -> shaft point on the flywheel axis
            pos = [0.0, 0.0, s * fb.half_span]
            self.spring(b_g, pos, None, b_f, pos, None,
                        [fb.radial_stiffness, fb.radial_stiffness, fb.axial_stiffness, 0.0, 0.0, 0.0])
        gb = p.gimbal_bearings
        for s in (1.0, -1.0):  # bracket (frame 0) -> gimbal trunnion on y0
            pos0 = np.array([0.0, s * gb.half_span, 0.0])
            self.spring(b_b, pos0, None, b_g, rg.T @ pos0, rg.T,
                        [gb.radial_stiffness, gb.axial_stiffness, gb.radial_stiffness, 0.0, 0.0, 0.0])
        self.spring(b_b, [0.0, 0.0, 0.0], None, b_g, [0.0, 0.0, 0.0], rg.T,
                    [0.0, 0.0, 0.0, 0.0, p.servo.stiffness, 0.0])
        self.sensor_node("spin", self.nodes[b_f], "AngularVelocityLocal")
        return b_f, b_g, b_b

    def joint(self, base_marker: int, bracket: int, record: bool = True) -> None:
        """Rigid joint bracket base c2 -> base marker (marker 0 = base side); joint frames = plate axes.
        record: sensors of the joint reaction ("force", "torque")."""
        m_c2 = self.marker(bracket, [0.0, 0.0, -self.p.com_height], self.R0.T)
        j = self.mbs.AddObject(self.items.ObjectJointGeneric(markerNumbers=[base_marker, m_c2]))
        if record:
            self.sensor_object("force", j, "ForceLocal")
            self.sensor_object("torque", j, "TorqueLocal")

    def superelement(self, se: PlateSuperelement) -> list[int]:
        """Superelement: one Tait-Bryan node per boundary point (relative to point 0, the global
        origin), then the modal node; returns the node numbers in that order."""
        it = self.items
        origin = se.reference_points[0]
        nodes = [self.mbs.AddNode(it.NodeRigidBodyRxyz(referenceCoordinates=list(r - origin) + [0.0, 0.0, 0.0]))
                 for r in se.reference_points]
        nq = se.n_modes
        n_q = self.mbs.AddNode(it.NodeGenericODE2(
            referenceCoordinates=[0.0] * nq, initialCoordinates=[0.0] * nq,
            initialCoordinates_t=[0.0] * nq, numberOfODE2Coordinates=nq))
        self.mbs.AddObject(it.ObjectGenericODE2(
            nodeNumbers=nodes + [n_q], massMatrix=se.M, stiffnessMatrix=se.K, dampingMatrix=se.C))
        return nodes + [n_q]

    def plate(self, se: PlateSuperelement) -> int:
        """Superelement with sensors on all its coordinates; returns the rigid marker of mount 0."""
        nodes = self.superelement(se)
        for n in nodes:
            for kind in ("Coordinates", "Coordinates_t", "Coordinates_tt"):
                self.sensor_node(kind, n, kind)
        return self.node_marker(nodes[0])

    def node_marker(self, node: int) -> int:
        return self.mbs.AddMarker(self.items.MarkerNodeRigid(nodeNumber=node))

    def ground_marker(self) -> int:
        ground = self.mbs.AddObject(self.items.ObjectGround())
        return self.marker(ground, [0.0, 0.0, 0.0])

    def solve(self, settings: "IntegrationSettings", what: str) -> float:
        """Assemble and integrate the system; returns the wall time [s]. what: where, for the error message."""
        exu = self.exu
        self.mbs.Assemble()
        ss = exu.SimulationSettings()
        ti = ss.timeIntegration
        ti.numberOfSteps = settings.n_steps
        ti.endTime = settings.n_steps * settings.step_s
        ti.verboseMode = 0
        ti.generalizedAlpha.spectralRadius = settings.spectral_radius
        ss.solution.sensors.writePeriod = 1.0 / settings.sample_rate_hz
        ss.solution.file.write = False
        ss.linearSolver.solverType = exu.LinearSolverType.EXUdense
        t0 = time.perf_counter()
        try:
            self.mbs.SolveDynamic(ss)
        except Exception as exc:  # exudyn.SolverError and friends
            raise RuntimeError(f"Exudyn time integration {what} failed: {exc}; try a smaller --step") from exc
        return time.perf_counter() - t0


def _stored(mbs, ids: list[int]) -> tuple[NDArray, NDArray]:
    """Sample times [N] and the stored values of several sensors side by side [N, sum(k)]."""
    data = [np.asarray(mbs.GetSensorStoredData(s)) for s in ids]
    return data[0][:, 0], np.hstack([d[:, 1:] for d in data])


def simulate(
    params: CMGParams, theta_rad: float, plate: PlateSuperelement | None, settings: IntegrationSettings
) -> TimeHistory:
    """Build and integrate one model: on the plate superelement, or on a rigid base (plate=None)."""
    b = _Builder(params, theta_rad)
    _, _, bracket = b.bodies()
    b.joint(b.ground_marker() if plate is None else b.plate(plate), bracket)
    wall = b.solve(settings, f"at gimbal angle {np.degrees(theta_rad):g} deg "
                             f"({'plate' if plate is not None else 'rigid base'})")

    t, force = _stored(b.mbs, b.sensors["force"])
    _, torque = _stored(b.mbs, b.sensors["torque"])
    load = np.hstack([force, torque * JOINT_TORQUE_SIGNS])
    _, spin = _stored(b.mbs, b.sensors["spin"])
    spin = spin @ NODE_FRAME_OFFSET.T  # node-frame -> flywheel-frame components
    accel = plate_load = None
    if plate is not None:
        x = {k: _stored(b.mbs, b.sensors[k])[1] for k in ("Coordinates", "Coordinates_t", "Coordinates_tt")}
        accel = x["Coordinates_tt"][:, :6]
        plate_load = (x["Coordinates_tt"] @ plate.M[:6].T + x["Coordinates_t"] @ plate.C[:6].T
                      + x["Coordinates"] @ plate.K[:6].T)
    return TimeHistory(t, load, accel, plate_load, spin[:, 2], wall, settings.n_steps)

"""The CMG-on-plate analysis: builds the substructures and connections and
asks the generic coupling engine for what the couple step reports.

Substructures (DOF labels ``point+DIR``):

- ``flywheel_gimbal`` (I): points ``flywheel`` and ``gimbal``, frame g;
- ``bracket`` (II): points ``bracket_c1`` (COM) and ``bracket_c2`` (base centre), frame 0;
- ``plate``: point ``mount`` (reference point on the plate top surface), plate axes = frame 0.

Connections (see ``CMGOnBase`` for the order in which they are made):

- ``gimbal_joint`` (connection 1, flexible: gimbal bearings + servo), joint
  matrices in frame g; the bracket side is rotated into frame g by
  ``R_y(theta)^T`` (batched over gimbal angles);
- ``mount`` (connection 2, rigid): bracket base c2 to the plate mount, or to
  the rigid ground. Its interface force is the load applied **by the CMG on
  the plate** (or on the rigid base), plate axes, moments about the mount
  reference point.

``transfers`` and ``harmonic_response`` compute this coupling in closed form
(`pipelines.cmg_receptance`, the same equations written out for this
topology and batched over the gimbal angles); ``method="engine"`` couples
with ``CMGOnBase`` on the generic engine instead (the reference, also used
wherever the closed form's condition estimate asks for the exact check).

0 Hz is never analysed: the free flywheel spin axis (and the free bracket,
before coupling) has no static receptance; grids that contain 0 Hz are used
without it (``drop_zero``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import cmg
from cmg.mounted import mount_embedding
from common.dofs import point_labels
from common.rotations import rotation_y
from coupling import Assembly, Connection, Substructure
from coupling.frames import frame_transformation
from fem.craig_bampton import FREE_INTERFACE, CraigBampton

from . import cmg_receptance

FLYWHEEL = ("flywheel_gimbal", "flywheel")
MOUNT_JOINT = "mount"


def drop_zero(frequency_hz: np.ndarray) -> np.ndarray:
    """The grid without 0 Hz (see module docstring); raises on negative frequencies."""
    f = np.asarray(frequency_hz, dtype=float)
    if np.any(f < 0) or not np.all(np.isfinite(f)):
        raise ValueError("frequency grid must be finite and >= 0 Hz")
    return f[f > 0]


def part_substructure(part: cmg.Part, frequency_hz: np.ndarray, name: str | None = None) -> Substructure:
    """A CMG part's receptance over [F] samples (``Substructure.from_matrices``), rigid points appended;
    ``name`` defaults to the part's."""
    sub = Substructure.from_matrices(name or part.name, frequency_hz, part.dof_labels, part.M, part.K, part.C, part.G)
    origin = part.dof_labels[0].rpartition("+")[0]
    for point, offset in part.rigid_points.items():
        sub = sub.with_rigid_point(point, origin, offset)
    return sub


def cmg_substructures(params: cmg.CMGParams, frequency_hz: np.ndarray, spin_rad_s) -> list[Substructure]:
    """Substructure I at spin ``spin_rad_s`` (scalar, or one per sample) and the bracket, [F] samples."""
    f = np.asarray(frequency_hz, dtype=float)
    return [part_substructure(cmg.flywheel_gimbal_part(params, spin_rad_s), f),
            part_substructure(cmg.bracket_part(params), f)]


def gimbal_joint(params: cmg.CMGParams, theta_rad: np.ndarray, base: str = "base") -> Connection:
    """Connection 1 between the gimbal COM (frame g) and the bracket COM c1 (frame 0) of ``base``, per angle."""
    if not params.servo.stiffness > 0:
        raise ValueError(
            "servo.stiffness = 0 N m/rad (a free gimbal axis) cannot be coupled: the gimbal joint then has neither "
            "stiffness nor damping about the gimbal axis, so its impedance is singular at every frequency (and the free "
            "rotation has no static receptance at 0 Hz); give a small positive value, e.g. --set servo.stiffness=1 "
            "(its resonance with the gimbal inertia lies far below the analysed frequencies)")
    joint = cmg.gimbal_connection_part(params)
    to_g = np.swapaxes(rotation_y(np.asarray(theta_rad, dtype=float)), -1, -2)  # x_g = R_y^T x_0
    return Connection(("flywheel_gimbal", "gimbal"), (base, "bracket_c1"), frame_b=to_g,
                      stiffness=joint.K, damping=joint.C, name=joint.name)


def plate_substructure(frequency_hz: np.ndarray, receptance: np.ndarray) -> Substructure:
    """The plate's 6x6 mount receptance [F, 6, 6] as a substructure with point ``mount``."""
    return Substructure("plate", frequency_hz, receptance, point_labels("mount"))


class CMGOnBase:
    """The CMG on the flexible plate (``plate_receptance`` given) or on a rigid base (None).

    Coupled in two steps with the generic engine (order independence makes
    this identical to coupling all at once, and it keeps the gimbal-angle
    dependent interface at 6 DOFs instead of 12):

    1. ``base`` = bracket + plate through the rigid mount connection (or the
       bracket bolted to the rigid ground): independent of the gimbal angle;
       its mount interface force per unit load at c1 is kept;
    2. substructure I + ``base`` through the gimbal joint (batched over angles).
       On the rigid base the bracket does not move, so the joint ends on the
       ground: its interface matrix is independent of the gimbal angle (one
       6x6 solve per frequency) and the joint load is rotated into frame 0
       afterwards.

    The mount reaction load (load of the CMG on the plate or base, plate
    axes, moments about the mount point) is the step-1 interface force driven
    by the step-2 joint load on the bracket at c1.
    """

    def __init__(self, params: cmg.CMGParams, theta_rad: np.ndarray, parts: list[Substructure],
                 plate_receptance: np.ndarray | None):
        """``parts`` = ``cmg_substructures(params, frequency_hz, spin)`` (shared by the flexible and rigid cases)."""
        fw, bracket = parts
        frequency_hz = fw.frequency_hz
        self.flexible = plate_receptance is not None
        c1 = ("bracket", "bracket_c1")
        if self.flexible:
            plate = plate_substructure(frequency_hz, plate_receptance)
            step1 = Assembly([bracket, plate], [Connection(("bracket", "bracket_c2"), ("plate", "mount"), name=MOUNT_JOINT)])
            self.base = step1.coupled("base", [c1, ("plate", "mount")], list(point_labels("bracket_c1", "mount")))
            self.joint = gimbal_joint(params, theta_rad)
            self.assembly = Assembly([fw, self.base], [self.joint])
        else:
            step1 = Assembly([bracket], [Connection.to_ground(("bracket", "bracket_c2"), name=MOUNT_JOINT)])
            joint = cmg.gimbal_connection_part(params)
            self.joint = Connection.to_ground(("flywheel_gimbal", "gimbal"), stiffness=joint.K, damping=joint.C,
                                              name=joint.name)
            self.assembly = Assembly([fw], [self.joint])
            R = rotation_y(np.asarray(theta_rad, dtype=float))  # x_0 = R_y x_g
            self._g_to_0 = frame_transformation(point_labels("gimbal"), R)[..., None, :, :]  # [T, 1, 6, 6]
        self._mount_per_c1 = step1.interface_force_transfer(c1)[MOUNT_JOINT]  # [F, 6, 6]

    def _on_c1(self, lam: np.ndarray, transfer: bool) -> np.ndarray:
        """Gimbal-joint load on the bracket at c1, frame 0, from the joint's interface force."""
        if self.flexible:
            return self.joint.force_on("b", lam, transfer=transfer)
        return self._g_to_0 @ lam if transfer else (self._g_to_0 @ lam[..., None])[..., 0]

    def _unit_responses(self) -> np.ndarray:
        """Per unit flywheel load: [mount load; mount displacement] (flexible) or the mount load, [T, F, 12 or 6, 6].

        Both are linear in the joint load on the bracket at c1, so they come from
        one product with ``[mount load per c1 load; Y_base(mount, c1)]``; cached.
        """
        if getattr(self, "_unit", None) is None:
            lam = self.assembly.interface_force_transfer(FLYWHEEL)["gimbal_joint"]
            per_c1 = self._mount_per_c1
            if self.flexible:
                Y = self.base.receptance
                Y_mc1 = Y[..., self.base.index("mount")[:, None], self.base.index("bracket_c1")[None, :]]
                per_c1 = np.concatenate([per_c1, Y_mc1], axis=-2)
            self._unit = per_c1 @ self._on_c1(lam, transfer=True)
        return self._unit

    def load_transfer(self) -> np.ndarray:
        """Load on the plate/base per unit flywheel load (frame g), [T, F, 6, 6]."""
        return self._unit_responses()[..., :6, :]

    def mount_receptance(self) -> np.ndarray:
        """Plate mount displacement per unit flywheel load, [T, F, 6, 6] (flexible only)."""
        if not self.flexible:
            raise ValueError("mount_receptance: the rigid base does not move")
        return self._unit_responses()[..., 6:, :]

    def response(self, force: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """(mount load [T, F, 6], mount displacement [T, F, 6] or None) for flywheel loads ``force`` [F, 6]."""
        out = ("base", "mount") if self.flexible else None
        r = self.assembly.response(force, FLYWHEEL, out)
        on_c1 = self._on_c1(r.interface_forces["gimbal_joint"], transfer=False)
        return (self._mount_per_c1 @ on_c1[..., None])[..., 0], r.displacement


@dataclass
class Transfers:
    """Per unit flywheel load (frame g components), batched [T, F, 6, 6].

    ``flexible_load``/``rigid_load``: load on the plate / rigid base (N per N, N m per N m ...);
    ``flexible_accel``: mount acceleration (m/s^2 per N, rad/s^2 per N m ...).
    """

    frequency_hz: np.ndarray
    flexible_load: np.ndarray
    flexible_accel: np.ndarray
    rigid_load: np.ndarray


METHODS = ("closed_form", "engine")


def _closed_form(method: str, *args, **kwargs):
    """The closed-form result, or None where it declines (or ``method="engine"``)."""
    if method not in METHODS:
        raise ValueError(f"method: expected one of {', '.join(METHODS)}, got {method!r}")
    if method == "engine":
        return None
    try:
        return cmg_receptance.couple(*args, **kwargs)
    except cmg_receptance.FastPathDeclined:
        return None


def transfers(params: cmg.CMGParams, theta_rad: np.ndarray, frequency_hz: np.ndarray,
              plate_receptance: np.ndarray, method: str = "closed_form") -> Transfers:
    """Transfer functions over a grid (0 Hz must already be removed); ``method`` see the module docstring."""
    fast = _closed_form(method, params, theta_rad, frequency_hz, params.spin_rad_s, plate_receptance)
    if fast is not None:
        return Transfers(np.asarray(frequency_hz), *fast)
    parts = cmg_substructures(params, frequency_hz, params.spin_rad_s)
    flex = CMGOnBase(params, theta_rad, parts, plate_receptance)
    rigid = CMGOnBase(params, theta_rad, parts, None)
    w2 = (2 * np.pi * np.asarray(frequency_hz)) ** 2
    accel_f = -w2[:, None, None] * flex.mount_receptance()
    return Transfers(np.asarray(frequency_hz), flex.load_transfer(), accel_f, rigid.load_transfer())


@dataclass
class Harmonic:
    """Responses to the imbalance at the 1x spin frequency, [T, 6] complex (or [T, S, 6] for a sweep)."""

    frequency_hz: np.ndarray  # [] or [S]
    flexible_load: np.ndarray
    rigid_load: np.ndarray
    flexible_accel: np.ndarray
    traditional_accel: np.ndarray  # rigid-base loads applied to the bare plate's receptance

    def power_into_plate(self) -> np.ndarray:
        """Time-averaged power (W) the CMG feeds into the plate: 0.5 Re{conj(F) . i w u}."""
        w = 2 * np.pi * np.asarray(self.frequency_hz)
        velocity = self.flexible_accel / (1j * w[..., None])  # v = a / (i w)
        return 0.5 * np.real(np.sum(np.conj(self.flexible_load) * velocity, axis=-1))


def harmonic_response(params: cmg.CMGParams, theta_rad: np.ndarray, spin_rad_s: np.ndarray,
                      plate_receptance: np.ndarray, method: str = "closed_form") -> Harmonic:
    """Imbalance response at the spin frequency for each spin speed ``spin_rad_s`` [S] (rad/s, > 0).

    ``plate_receptance`` [S, 6, 6] at the spin frequencies. Results [T, S, 6].
    ``method`` see the module docstring.
    """
    spin = np.asarray(spin_rad_s, dtype=float)
    if np.any(spin <= 0):
        raise ValueError("spin speeds must be > 0 rad/s (0 rpm has no imbalance load)")
    f = spin / (2 * np.pi)
    force = cmg.imbalance_load(params, 1.0)[None, :] * spin[:, None] ** 2  # [S, 6], frame g (load ~ W^2)
    w2 = spin**2
    fast = _closed_form(method, params, theta_rad, f, spin, plate_receptance, forces=force)
    if fast is not None:
        load_f, accel_f, load_r = (a[..., 0] for a in fast)
    else:
        parts = cmg_substructures(params, f, spin)
        load_f, disp_f = CMGOnBase(params, theta_rad, parts, plate_receptance).response(force)
        load_r, _ = CMGOnBase(params, theta_rad, parts, None).response(force)
        accel_f = -w2[:, None] * disp_f
    accel_t = -w2[:, None] * np.einsum("sij,tsj->tsi", plate_receptance, load_r)
    return Harmonic(f, load_f, load_r, accel_f, accel_t)


@dataclass
class CoupledModes:
    """Natural frequencies (Hz) and damping ratios of the CMG on the plate, [T, N] (NaN padded)."""

    natural_frequency_hz: np.ndarray
    damping_ratio: np.ndarray


def coupled_modes(params: cmg.CMGParams, theta_rad: np.ndarray, plate, f_max_hz: float,
                  spin_rad_s: float | None = None, damping_rule: str = FREE_INTERFACE) -> CoupledModes:
    """Complex modes of the 18-DOF CMG bolted to the plate's Craig-Bampton model, per gimbal angle.

    ``plate`` is a ``fem.plate_file.PlateData`` (its first mount carries the CMG;
    other mounts stay free). The CB plate model is exact for the undamped
    plate; its damping follows ``damping_rule`` (`fem.craig_bampton`; default the
    free-interface rule, consistent with the FBS plate receptance and the
    multibody superelement: the damping ratios equal the half-power bandwidths
    of the FBS transfer), so the frequencies are those of the FBS model. A loss
    factor is matched at the spin frequency. Modes up to ``f_max_hz`` are returned.
    """
    spin_rad_s = params.spin_rad_s if spin_rad_s is None else spin_rad_s
    cb = CraigBampton.from_plate(plate)
    nb, nq = cb.n_boundary, cb.n_modes
    Mp, Kp, Cp = cb.mass, cb.stiffness, cb.damping_matrix(damping_rule, omega_ref=spin_rad_s)
    n = 18 + (nb - 6) + nq
    L = np.zeros((nb + nq, n))  # plate coordinates [u_b, q] from z = [cmg 18, other mounts, q]
    L[:6, :18] = mount_embedding(params)  # u_mount = P(r_c2) u_c1
    L[6:, 18:] = np.eye(nb - 6 + nq)
    stacks = []
    for t in np.atleast_1d(theta_rad):
        mats = cmg.assembled_matrices(params, spin_rad_s, float(t), base="free", frame="0")[:4]
        full = []
        for a, p in zip(mats, (Mp, Cp, None, Kp)):
            z = np.zeros((n, n))
            z[:18, :18] = a
            if p is not None:
                z += L.T @ p @ L
            full.append(z)
        stacks.append(full)
    M, C, G, K = (np.array([s[i] for s in stacks]) for i in range(4))
    modes = cmg.complex_modes(M, C, G, K)
    fn = modes.natural_frequency_hz
    keep = int(np.nanmax(np.sum(fn <= f_max_hz, axis=1))) if fn.size else 0
    fn, zr = fn[:, :keep].copy(), modes.damping_ratio[:, :keep].copy()
    zr[~(fn <= f_max_hz)] = np.nan
    fn[~(fn <= f_max_hz)] = np.nan
    return CoupledModes(fn, zr)

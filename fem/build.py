"""Build a plate substructure from a configuration: mesh, FE model, modes,
mount receptance (modal + residual), Craig-Bampton reduction at the mounts
(from the retained modes and the static solutions, `ritz_craig_bampton`)."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from common.background import ForkedCall

from . import mesh as meshes
from .config import ConfigError, PlateConfig
from .craig_bampton import CraigBampton, subspace_craig_bampton
from .frf import SHIFT, Damping, elastic_solutions, modal_frf, residual_terms
from .mesh_quality import locking_warning
from .modal import Modes, membrane_energy_fraction, mode_kinds, normal_modes
from .model import PlateModel
from .mounts import node_mesh_size
from .response_points import ResponseFRF, rename_footprint_error, synthesize
from .solvers import References, ShiftInvert, SingularStiffness, one_blas_thread


@dataclass
class PlateBuild:
    """Everything the plate file stores.

    Mode shapes are DOF-first, column k = mode k: ``modes.shapes`` [ndof, n],
    ``mount_shapes`` [6M, n] (as in the plate file).

    A plate without mounts (``mounts = []``) is a modal survey: the mount
    arrays, the FRF and the Craig-Bampton model are None. A plate with
    rigid-body freedom (``n_rigid > 0``) has no static receptance (None);
    ``elastic_flexibility`` is then its inertia-relief flexibility.
    """

    config: PlateConfig
    model: PlateModel
    damping: Damping
    modes: Modes
    mode_kind: list[str]  # [n] "rigid", "bending" or "in-plane"
    membrane_fraction: np.ndarray  # [n] share of the strain energy in the in-plane field
    mount_shapes: np.ndarray | None  # [6 n_mounts, n_modes]
    static_receptance: np.ndarray | None  # [6M, 6M] K^-1 at the mounts (supported plates)
    elastic_flexibility: np.ndarray | None  # [6M, 6M] sum over all flexible modes of phi phi^T / w^2
    residual: np.ndarray | None  # [6M, 6M] residual flexibility of the truncated modes
    residual2: np.ndarray | None  # [6M, 6M] its first inertia correction (x w^2)
    frequency_hz: np.ndarray  # [F] (0 Hz dropped for a free plate)
    H: np.ndarray | None  # [F, 6M, 6M]
    craig_bampton: CraigBampton | None
    notes: list[str] = field(default_factory=list)
    timings: dict[str, float] = field(default_factory=dict)
    response: ResponseFRF | None = None  # response points (None: the plate has none)
    node_mesh_size: dict[str, float] = field(default_factory=dict)  # node mounts: mesh size (m) at the node
    cpu_timings: dict[str, float] = field(default_factory=dict)  # CPU s of this process per step (threads included)

    @property
    def labels(self) -> list[str]:
        """Mount DOF labels (response points excluded)."""
        return self.model.mount_labels[: 6 * len(self.config.mounts)]

    @property
    def n_rigid(self) -> int:
        """Number of rigid-body modes (0: the plate is supported)."""
        return self.modes.n_rigid

    @property
    def free(self) -> bool:
        """True when the plate has rigid-body freedom (free-free or partly supported)."""
        return self.modes.n_rigid > 0

    @property
    def has_mounts(self) -> bool:
        return len(self.model.footprints) > 0


def make_mesh(config: PlateConfig):
    """The mesh a configuration asks for."""
    g, m = config.geometry, config.mesh
    if g.kind == "rectangle":
        # sensor points measure the mesh they are given: the mesh (and so the structure) does not depend on them
        return meshes.rectangle(
            g.length_x, g.length_y, config.footprints() + [fp for fp in config.response_points_footprints()
                                                           if fp.kind != "sensor"],
            element_size=m.element_size, edge_size=m.edge_size, growth=m.growth,
        )
    if g.kind == "nastran":  # fem/nastran_deck.py
        return meshes.from_raw(config.deck().raw, config.mesh_path().name, f"geometry.mesh_file '{config.mesh_path()}'")
    return meshes.load(config.mesh_path())


def ritz_craig_bampton(model: PlateModel, modes: Modes, X0: np.ndarray) -> CraigBampton:
    """The plate's Craig-Bampton model at its reference points (mounts, then response points) from the
    retained free modes and the static solutions: no second eigen solve.

    Ritz basis ``V = [Phi, X0']``: the retained modes ``Phi`` (rigid-body modes
    included) and the static (free plate: inertia-relief) solutions ``X0`` at the
    reference points, M-orthogonalized against ``Phi`` (``X0'``). The
    Craig-Bampton transformation of the reduced model ``(V^T K V, V^T M V)``
    with boundary ``B^T V`` (`fem.craig_bampton.subspace_craig_bampton`) is a
    change of coordinates inside ``span V``: its constraint modes are the exact
    ones (they lie in ``span V``), so ``K_bb`` is the inverse of the static
    receptance; its free-interface modes include every retained plate mode
    exactly, and its boundary receptance has the static and first inertia
    terms of the stored FRF (``G_static``, ``G_res2``). The fixed-interface
    modes are the Ritz approximations in ``span V`` (upper bounds of the exact
    ones; `tests/test_craig_bampton_ritz.py` measures them). ``K V`` comes from
    ``K Phi = M Phi diag(w^2)`` and ``K X0 = B`` (the loads; balanced by the
    rigid-body inertia for a free plate), so only ``M`` is applied to the basis.
    """
    refs = model.references
    Phi = modes.shapes
    w2 = modes.omega**2
    MPhi = np.asarray(model.Mr @ Phi)
    C = MPhi.T @ X0  # [n_modes, nb]
    Xs = X0 - Phi @ C  # the static shapes without their retained-mode part (M-orthogonal to Phi)
    MXs = np.asarray(model.Mr @ X0) - MPhi @ C
    r = modes.n_rigid
    Phi_b = refs.take(Phi)  # [nb, n_modes]
    # Phi^T K X0 = Phi_b^T (K X0 = B); a free plate's inertia-relief solutions: K X0 = B - M Phi_r Phi_r^T B
    PtKX0 = Phi_b.T.copy()
    if r:
        PtKX0[:r] = 0.0
    PtKXs = PtKX0 - w2[:, None] * C  # Phi^T K Xs (rounding: Phi^T K Xs = 0 in exact arithmetic)
    XtKX0 = refs.take(Xs).T  # Xs^T B
    if r:
        XtKX0 -= (Xs.T @ MPhi[:, :r]) @ Phi_b[:, :r].T
    XtKXs = XtKX0 - (Xs.T @ MPhi) @ (w2[:, None] * C)
    K = np.block([[np.diag(w2), PtKXs], [PtKXs.T, XtKXs]])
    M = np.block([[np.eye(len(w2)), Phi.T @ MXs], [MXs.T @ Phi, Xs.T @ MXs]])
    # constraint modes Phi_c = X0 Lambda + Phi_r alpha (coordinates of X0 in V: [C; I]): B^T Phi_c = I and, for a
    # free plate, loads B Lambda balanced (Phi_r^T B Lambda = 0); Lambda = K_bb = G^-1 for a supported plate
    nb = X0.shape[1]
    G = refs.take(X0)
    G = 0.5 * (G + G.T)
    kkt = np.block([[G, Phi_b[:, :r]], [Phi_b[:, :r].T, np.zeros((r, r))]])
    sol = np.linalg.solve(kkt, np.vstack([np.eye(nb), np.zeros((r, nb))]))
    Lam, alpha = sol[:nb], sol[nb:]
    Psi = np.vstack([C @ Lam, Lam])
    Psi[:r] += alpha
    d = 1.0 / np.sqrt(np.diag(M))  # unit modal mass for every basis vector: x = d x'
    K, M = d[:, None] * K * d, d[:, None] * M * d
    return subspace_craig_bampton(0.5 * (K + K.T), 0.5 * (M + M.T), np.hstack([Phi_b, refs.take(Xs)]) * d,
                                  Psi / d[:, None], None if r else 0.5 * (Lam + Lam.T), Phi_b[:, :r] if r else None)


def build(config: PlateConfig, progress: bool = False) -> PlateBuild:
    """Run every step; ``timings`` holds the wall time (s) of each, ``cpu_timings`` this process's CPU time
    (user + system, s; ``static``: the forked child's own)."""
    t: dict[str, float] = {}
    c: dict[str, float] = {}
    notes: list[str] = config.warnings()  # likely mistaken inputs, said before anything else
    t0, c0 = time.perf_counter(), time.process_time()
    mesh = make_mesh(config)
    notes += locking_warning(mesh, config.make_laminate())
    t["mesh"] = time.perf_counter() - t0
    c["mesh"] = time.process_time() - c0

    t0, c0 = time.perf_counter(), time.process_time()
    mounts = config.footprints()
    points = config.response_points_footprints()
    if points and not mounts:
        raise ConfigError("response_points need at least one [[mounts]] entry (a plate without mounts builds modes only)")
    try:
        model = PlateModel.build(mesh, config.make_laminate(), config.edges(list(mesh.boundaries or {})), mounts + points)
    except ValueError as exc:
        if isinstance(exc, ConfigError):
            raise
        raise ConfigError(str(rename_footprint_error(exc, len(mounts)))) from exc
    t["assembly"] = time.perf_counter() - t0
    c["assembly"] = time.process_time() - c0
    node_h = {}
    for fp, nodes in zip(model.footprints[: len(mounts)], model.reduction.mount_nodes):
        if fp.shape == "node":
            elems = np.flatnonzero(np.any(model.basis.element_dofs == nodes[0], axis=0))
            node_h[fp.name] = node_mesh_size(model.mesh.p[:, model.mesh.t], elems)
            notes.append(f"warning: mount '{fp.name}' is a single-node mount (node at ({fp.center[0]:.6g}, {fp.center[1]:.6g}) m, "
                         f"mesh size there {node_h[fp.name]:.4g} m): a point mount's compliance grows like ln(1/h) "
                         "under mesh refinement (its moment compliances faster), so its receptance depends on the mesh; "
                         "a footprint converges")

    t0, c0 = time.perf_counter(), time.process_time()
    si = ShiftInvert(model.Kr, model.Mr, SHIFT)  # the one factorization of the build
    t["factorization"] = time.perf_counter() - t0
    c["factorization"] = time.process_time() - c0

    # the static solutions at the reference points need no free-plate result: a forked child computes them
    # from the same factorization while this process solves the free modes (a guess: a free plate's are redone
    # as inertia-relief solutions once the modes count its rigid-body freedom)
    # one BLAS thread for every dense product from here on (the child inherits it): the rounding, and so
    # the plate file bit for bit, does not depend on the thread count (a Dask worker runs with one)
    with one_blas_thread():
        X0 = shared_array((si.n, len(model.references))) if mounts else None
        static_job = ForkedCall(_supported_static_solutions, si, model.references, X0) if mounts else None
        try:
            return _modes_frf_cb(config, model, si, static_job, X0, mounts, points, t, c, notes, node_h)
        except BaseException:
            if static_job is not None:
                static_job.cancel()
            raise


def shared_array(shape: tuple[int, int]) -> np.ndarray:
    """A float64 array in anonymous shared memory: a forked child writes it, the parent reads it (no copy)."""
    import mmap

    size = int(np.prod(shape))
    return np.frombuffer(mmap.mmap(-1, max(8, 8 * size)), dtype=np.float64, count=size).reshape(shape)


def _supported_static_solutions(si: ShiftInvert, refs: References, out: np.ndarray) -> tuple[bool, float]:
    """``out[:] = K^-1 B`` at the reference points; (False when the pivot test finds ``K`` singular (a free
    plate), the CPU seconds it took)."""
    c0 = time.process_time()
    try:
        out[:] = si.static_solutions(refs, check_rank=True)
        return True, time.process_time() - c0
    except SingularStiffness:
        return False, time.process_time() - c0


def _modes_frf_cb(config: PlateConfig, model: PlateModel, si: ShiftInvert, static_job: ForkedCall | None,
                  shared: np.ndarray | None, mounts: list,
                  points: list, t: dict[str, float], c: dict[str, float], notes: list[str],
                  node_h: dict[str, float]) -> PlateBuild:
    """The steps after the factorization: free modes, mount FRF, response points, then the Craig-Bampton result."""
    cutoff = config.cutoff_hz()
    min_modes = config.modes.min_modes
    t0, c0 = time.perf_counter(), time.process_time()
    modes = normal_modes(model.Kr, model.Mr, cutoff_hz=cutoff, min_modes=min_modes, shift_invert=si)
    membrane = membrane_energy_fraction(model.K, model.reduction.T @ modes.shapes, model.n_nodes)
    kinds = mode_kinds(modes.n_rigid, membrane)
    t["eigen"] = time.perf_counter() - t0
    c["eigen"] = time.process_time() - c0
    r = modes.n_rigid
    if r:
        notes.append(f"the plate has {r} rigid-body mode{'s' if r > 1 else ''} (its supports leave it free): "
                     "kept in the modal model at 0 Hz; residual flexibility with the rigid-body modes projected out")

    freq = config.frequency_hz()
    if r and freq[0] == 0.0:
        freq = freq[1:]
        notes.append("0 Hz omitted from the FRF grid: a plate with rigid-body freedom has no static receptance")
    if len(freq) and freq[-1] < config.frequency.stop_hz:
        notes.append(f"the grid ends at {freq[-1]:g} Hz: frequency.step_hz does not divide the range up to "
                     f"frequency.stop_hz = {config.frequency.stop_hz:g} Hz")
    damping = config.make_damping()
    if static_job is None:
        notes.append("no mounts: modes only (no FRF, no Craig-Bampton model); couple needs a plate with a mount")
        return PlateBuild(config, model, damping, modes, kinds, membrane, None, None, None, None, None,
                          freq, None, None, notes, t, None, node_h, c)

    t0, c0 = time.perf_counter(), time.process_time()
    dofs = model.mount_dofs[: 6 * len(mounts)]
    phi_m = modes.shapes[dofs]  # [6M, n]
    rigid = modes.shapes[:, :r] if r else None
    try:
        if r:  # all reference points: mounts, then response points
            static_job.cancel()
            X0 = elastic_solutions(model.Kr, model.Mr, model.references, rigid, si)
        else:  # supported (no rigid-body mode among the eigenvalues): a stalled refinement solves directly
            t1 = time.perf_counter()
            supported, c["static"] = static_job.result()
            X0 = shared if supported else None
            t["static_wait"] = time.perf_counter() - t1
            t["static"] = static_job.seconds  # its own time (in parallel with the eigen solve when forked)
            if X0 is None:  # the child's pivot test said singular, the eigenvalues say supported: they decide
                X0 = si.static_solutions(model.references, check_rank=False)
        G0, Gres, Gres2 = residual_terms(model.Kr, model.Mr, dofs, modes.omega[r:], phi_m[:, r:],
                                         X0[:, : len(dofs)], rigid)
    except ValueError as exc:
        raise ConfigError(f"boundary: {exc}") from exc
    H = modal_frf(2 * np.pi * freq, modes.omega, phi_m, damping, Gres, Gres2)
    response = synthesize(model, modes, len(mounts), freq, damping, X0) if points else None
    t["frf"] = time.perf_counter() - t0
    c["frf"] = time.process_time() - c0

    t0, c0 = time.perf_counter(), time.process_time()
    cb = ritz_craig_bampton(model, modes, X0)
    t["craig_bampton"] = time.perf_counter() - t0
    c["craig_bampton"] = time.process_time() - c0
    return PlateBuild(config, model, damping, modes, kinds, membrane, phi_m, None if r else G0, G0,
                      Gres, Gres2, freq, H, cb, notes, t, response, node_h, c)

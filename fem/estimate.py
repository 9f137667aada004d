"""Memory and time of a plate build, from the configuration alone (nothing meshed or assembled).

Sizes known up front: the element count of the built-in rectangle comes from
the same 1-D grading the mesher uses (``fem.mesh.graded_axis``, cheap: two
axes, not the 2-D mesh), so a tiny ``mesh.edge_size`` is priced at what the
generator would really make; a mesh file is counted from its cells. From the
counts: Q9 nodes ``(2 nx + 1)(2 ny + 1)``, 5 DOFs per node.

Peak memory of the build (bytes beyond the running interpreter) is modelled as

    PEAK_BYTES_PER_DOF * n_dof * (n_dof / N_REF) ** PEAK_EXPONENT      (matrices, factor, static solves, modes)
    + 2 * 16 * F * (6 P)^2 + 2 * 16 * F * m                              (FRF: H and the modal denominators)

with ``P`` reference points, ``F`` frequencies, ``m`` modes (``check_mode_search``:
``modes.min_modes`` or the asymptotic count below the cut-off, whichever is larger;
beyond ``MODES_REF`` each mode adds its Lanczos vectors, ``5 x 8 n`` bytes). A mode
search that would need more than ``fem.config.MAX_MODES`` modes is refused here,
before anything is built; a search of more modes is priced at ``2 MODE_SECONDS n m^2``
seconds (the free- and fixed-interface searches). The coefficients are fitted to measured peaks
(``bench/memory.py`` re-measures them against this model). Time: a power law
in ``n_dof`` fitted to ``bench/scale.py`` on the shared 2-core machine (load about 6).
"""

from __future__ import annotations

import numpy as np

from common.resources import Estimate

from .config import PlateConfig

N_REF = 26145  # field DOFs of the default plate (before constraints)
PEAK_BYTES_PER_DOF = 5.0e3  # at N_REF; refitted to the field-pair assembly (bench/memory.py, default and fine builds:
# estimate / measured 1.13-1.16 with SuperLU, 0.94-0.97 with PARDISO)
PEAK_EXPONENT = -0.05
SECONDS_REF = 9.0  # default build (compute) on the shared 2-core development machine at load ~6 (bench/scale.py)
SECONDS_EXPONENT = 0.9  # fitted over 22 k - 1 M DOFs there (PARDISO; 1 M DOFs: 273 s)
MODES_REF = 20  # modes of the builds the coefficients were fitted to (modes.min_modes, default cut-off)
FRF_SECONDS = 4e-9  # s per frequency, mode and reference-DOF pair of the modal FRF and the Craig-Bampton step (the
# pyramid plate, 4801 frequencies x 20 modes x 42^2: 0.30 s measured quiet on the 2-core AMD EPYC VM; 2x margin)
MODE_SECONDS = 1.5e-7  # s per DOF and mode^2 of one mode search (bench/mode_search.py: 5e-8 .. 1.44e-7 at load 9-11)
LONG_RUN_S = 60.0  # a build estimated longer than this is announced before it starts
ELEMENT_BYTES = 2.0e3  # per element: connectivity, quadrature data (mesh step)


def axis_count(length: float, lines: list[tuple[float, float]], h_far: float, growth: float) -> int:
    """Elements ``fem.mesh.graded_axis`` makes on one axis, counted without making the nodes.

    Same sampled integral of 1/size as the generator (4001 samples per interval), so its over-count
    for a tiny ``edge_size`` (the size function is under-resolved next to the line) is priced too.
    """
    lines = [(min(max(p, 0.0), length), h) for p, h in lines]
    breaks = sorted({0.0, length, *[p for p, _ in lines]})
    total = 0
    for a, b in zip(breaks[:-1], breaks[1:]):
        if b - a < 1e-12 * max(length, 1.0):
            continue
        s = np.linspace(a, b, 4001)
        h = np.full_like(s, h_far)
        for p, hf in lines:
            h = np.minimum(h, hf + (growth - 1.0) * np.abs(s - p))
        d = 1.0 / h
        total += max(1, int(np.ceil(np.sum(0.5 * (d[1:] + d[:-1]) * np.diff(s)) - 1e-6)))
    return total


def rectangle_elements(config: PlateConfig) -> tuple[int, int]:
    """(nx, ny) elements of the built-in rectangle mesh, by the mesher's 1-D grading (2-D mesh not made)."""
    from .mesh import graded_axis

    g, m = config.geometry, config.mesh
    lx, ly = [], []
    # the footprints that grade the mesh (fem.build.make_mesh): sensor points measure the mesh, they do not shape it
    for fp in config.footprints() + [fp for fp in config.response_points_footprints() if fp.kind != "sensor"]:
        x0, x1, y0, y1 = fp.bounds()
        hf = min(fp.size / 4.0 if m.edge_size is None else m.edge_size, m.element_size)
        lx += [(x0, hf), (x1, hf)]
        ly += [(y0, hf), (y1, hf)]
    counts = []
    for length, lines in ((g.length_x, lx), (g.length_y, ly)):
        n = axis_count(length, lines, m.element_size, m.growth)
        if n < 10**6:  # cheap: ask the generator itself (exact even if its grading changes)
            n = len(graded_axis(length, lines, m.element_size, m.growth)) - 1
        counts.append(n)
    return counts[0], counts[1]


def mesh_elements(config: PlateConfig) -> int:
    """Quadrilateral elements the configuration's mesh will have (triangles count 3)."""
    return _mesh_cells(config)[0]


def plate_area(config: PlateConfig) -> float:
    """Plate area (m^2): the rectangle's, or the sum of the mesh file's cell areas (0 if it cannot be read)."""
    if config.geometry.kind == "rectangle":
        return config.geometry.length_x * config.geometry.length_y
    return _mesh_cells(config)[1]


def _mesh_cells(config: PlateConfig) -> tuple[int, float, float]:
    """(quadrilaterals, area m^2, smaller bounding-box side m) of the configuration's mesh; a mesh file outside
    1 mm .. 100 m raises ``MeshError``."""
    g = config.geometry
    if g.kind == "rectangle":
        nx, ny = rectangle_elements(config)
        return nx * ny, g.length_x * g.length_y, min(g.length_x, g.length_y)
    import meshio

    from .mesh_intake import check_extent

    try:
        msh = meshio.read(config.mesh_path())
        pts = np.asarray(msh.points, dtype=float)[:, :2]
    except Exception:  # missing or unreadable: the mesher itself reports it with the key named
        return 0, 0.0, np.inf
    check_extent(pts, f"geometry.mesh_file '{config.mesh_path()}'")
    span = float(np.min(np.ptp(pts, axis=0))) if len(pts) else np.inf
    n, area = 0, 0.0
    for block in msh.cells:
        corners = 4 if block.type.startswith("quad") else 3 if block.type.startswith("triangle") else 0
        if not corners or len(block.data) == 0:
            continue
        n += len(block.data) * (1 if corners == 4 else 3)
        xy = pts[np.asarray(block.data)[:, :corners]]  # [cells, corners, 2]
        x, y = xy[..., 0], xy[..., 1]
        area += 0.5 * float(np.abs(np.sum(x * np.roll(y, -1, axis=1) - np.roll(x, -1, axis=1) * y, axis=1)).sum())
    return n, area, span


def modes_below(config: PlateConfig, frequency_hz: float, area: float, perimeter: float | None = None) -> float:
    """Asymptotic (Weyl) count of plate modes below ``frequency_hz``: ``area k^2 / (4 pi)`` summed over the
    flexural wave (Timoshenko-Mindlin dispersion without rotary inertia, ``k^2 = k_s^2/2 + sqrt(k_s^4/4 + k_b^4)``,
    ``k_b^4 = I0 w^2 / D``, ``k_s^2 = I0 w^2 / A_s``) and the two in-plane waves (``k^2 = I0 w^2 / A11, I0 w^2 / A66``),
    less the supported-edge term ``perimeter k / (4 pi)`` of the flexural wave (``perimeter`` m: the rectangle's, or
    ``2 sqrt(pi area)``, the smallest any outline of that area has, so that the count is not under-estimated).

    Exact to the lattice count of a simply supported Kirchhoff rectangle within a few modes
    (``tests/test_memory_guard.py``); the count of a clamped plate is lower (its edge term is larger).
    """
    lam = config.make_laminate()
    A, _, D = lam.abd()
    I0 = lam.inertias()[0]
    w2 = (2 * np.pi * frequency_hz) ** 2
    As = float(np.sqrt(np.prod(np.diag(lam.shear()))))
    kb4 = I0 * w2 / float(np.sqrt(D[0, 0] * D[1, 1]))
    ks2 = I0 * w2 / As
    kf2 = 0.5 * ks2 + np.sqrt(0.25 * ks2**2 + kb4)
    if perimeter is None:
        g = config.geometry
        perimeter = 2 * (g.length_x + g.length_y) if g.kind == "rectangle" else 2 * np.sqrt(np.pi * area)
    n = area * (kf2 + I0 * w2 / A[0, 0] + I0 * w2 / A[2, 2]) / (4 * np.pi) - perimeter * np.sqrt(kf2) / (4 * np.pi)
    return float(max(n, 0.0))


def check_mode_search(config: PlateConfig, area: float | None = None) -> int:
    """Modes the search will compute (``max(modes.min_modes, modes_below(cut-off))``); ``ConfigError`` before any
    work when that is more than ``MAX_MODES``, naming the keys and the likely unit mistake."""
    from .config import MAX_MODES, ConfigError

    area = plate_area(config) if area is None else area
    cutoff = config.cutoff_hz()
    n = modes_below(config, cutoff, area)
    if n > MAX_MODES:
        raise ConfigError(
            f"the mode search would need about {n:.3g} modes below its cut-off {cutoff:g} Hz (modes.cutoff_factor "
            f"{config.modes.cutoff_factor:g} x frequency.stop_hz {config.frequency.stop_hz:g} Hz) on this plate "
            f"({area:.4g} m^2, {config.make_laminate().thickness:g} m thick); it computes at most {MAX_MODES}: lower "
            "frequency.stop_hz (in Hz, not rad/s) or modes.cutoff_factor, or check the plate's lengths are in "
            "metres (a mesh or length in millimetres is 1000 x too large)")
    return max(config.modes.min_modes, int(np.ceil(n)))


def dofs_from_elements(n_elements: int, nx_ny: tuple[int, int] | None = None) -> int:
    """Q9 field DOFs (5 per node) before constraints."""
    if nx_ny is not None:
        nx, ny = nx_ny
        return 5 * (2 * nx + 1) * (2 * ny + 1)
    return int(5 * (4 * n_elements + 4 * np.sqrt(n_elements) + 1))


def plate_build(config: PlateConfig) -> tuple[Estimate, int]:
    """(estimate of each step, DOFs) of ``fem.build.build(config)``."""
    from .config import check_slenderness

    if config.geometry.kind == "rectangle":
        nx_ny = rectangle_elements(config)
        n_el, area = nx_ny[0] * nx_ny[1], config.geometry.length_x * config.geometry.length_y
    else:
        nx_ny = None
        n_el, area, span = _mesh_cells(config)
        check_slenderness(config.make_laminate().thickness, span, "the mesh's smaller bounding-box side")
    n = dofs_from_elements(n_el, nx_ny)
    F = _grid_points(config)
    P = len(config.footprints()) + len(config.response_points_footprints())
    m = check_mode_search(config, area)
    est = Estimate()
    est.add("mesh", ELEMENT_BYTES * n_el, 1e-5 * n_el)
    solve = PEAK_BYTES_PER_DOF * n * (n / N_REF) ** PEAK_EXPONENT
    seconds = SECONDS_REF * (n / N_REF) ** SECONDS_EXPONENT
    if m > MODES_REF:  # Lanczos basis (block Lanczos: about 3.4 m vectors of n DOFs, ARPACK's ncv = 2 m + 1) and
        solve += 8.0 * n * 5 * (m - MODES_REF)  # the m shapes, beyond the fitted builds'
        seconds += MODE_SECONDS * n * m * m  # the free-interface search; the fixed-interface one costs as much
        seconds += MODE_SECONDS * n * m * m
    frf = 2 * 16.0 * F * (6 * P) ** 2 + 2 * 16.0 * F * m
    est.add("model, modes, static solves", solve, seconds)
    est.add("FRF", 0.5 * solve + frf, FRF_SECONDS * F * m * (6 * P) ** 2)
    return est, n


def _grid_points(config: PlateConfig) -> float:
    f = config.frequency
    return np.floor((f.stop_hz - f.start_hz) / f.step_hz + 1e-9) + 1


WRITE_FACTOR = 4.0  # plate-file write per byte of its arrays: the arrays kept, the HDF5 core image and its bytes
# (`common.files.atomic_h5`); measured 3.8-4.2 x with H dominating (TINY mesh, 30 k-300 k frequencies) when the
# content hash still read every dataset back; it now hashes the arrays in memory, so this is an upper bound


def plate_file_write(config: PlateConfig, n_dof: int) -> float:
    """Peak additional bytes of writing the plate file (``fem.plate_file.write_plate``) after the build:
    ``WRITE_FACTOR`` x its arrays (H ``16 F (6P)^2``, mode shapes ``40 n_nodes m``, the mesh) plus half the
    build's solve estimate for the model the build result still holds."""
    F = _grid_points(config)
    P = len(config.footprints()) + len(config.response_points_footprints())
    m = config.modes.min_modes
    n_nodes = n_dof / 5.0
    arrays = 16.0 * F * (6 * P) ** 2 + 40.0 * n_nodes * m + 16.0 * n_nodes + 18.0 * n_nodes
    return WRITE_FACTOR * arrays + 0.5 * PEAK_BYTES_PER_DOF * n_dof * (n_dof / N_REF) ** PEAK_EXPONENT

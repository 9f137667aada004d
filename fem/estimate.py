"""Memory and time of a plate build, from the configuration alone (nothing meshed or assembled).

Sizes known up front: the element count of the built-in rectangle comes from
the same 1-D grading the mesher uses (``fem.mesh.graded_axis``, cheap: two
axes, not the 2-D mesh), so a tiny ``mesh.edge_size`` is priced at what the
generator would really make; a mesh file is counted from its cells. From the
counts: Q9 nodes ``(2 nx + 1)(2 ny + 1)``, 5 DOFs per node.

Peak memory of the build (bytes beyond the running interpreter) is modelled as

    PEAK_BYTES_PER_DOF * n_dof * (n_dof / N_REF) ** PEAK_EXPONENT      (matrices, factor, static solves, modes)
    + 2 * 16 * F * (6 P)^2 + 2 * 16 * F * m                              (FRF: H and the modal denominators)

with ``P`` reference points, ``F`` frequencies, ``m`` modes (``modes.min_modes``
for the estimate). The coefficients are fitted to measured peaks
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
    for fp in config.footprints() + config.response_points_footprints():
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
    if config.geometry.kind == "rectangle":
        nx, ny = rectangle_elements(config)
        return nx * ny
    import meshio

    try:
        msh = meshio.read(config.mesh_path())
    except Exception:  # missing or unreadable: the mesher itself reports it with the key named
        return 0
    n = 0
    for block in msh.cells:
        if block.type.startswith("quad"):
            n += len(block.data)
        elif block.type.startswith("triangle"):
            n += 3 * len(block.data)
    return n


def dofs_from_elements(n_elements: int, nx_ny: tuple[int, int] | None = None) -> int:
    """Q9 field DOFs (5 per node) before constraints."""
    if nx_ny is not None:
        nx, ny = nx_ny
        return 5 * (2 * nx + 1) * (2 * ny + 1)
    return int(5 * (4 * n_elements + 4 * np.sqrt(n_elements) + 1))


def plate_build(config: PlateConfig) -> tuple[Estimate, int]:
    """(estimate of each step, DOFs) of ``fem.build.build(config)``."""
    if config.geometry.kind == "rectangle":
        nx_ny = rectangle_elements(config)
        n_el = nx_ny[0] * nx_ny[1]
    else:
        nx_ny, n_el = None, mesh_elements(config)
    n = dofs_from_elements(n_el, nx_ny)
    F = _grid_points(config)
    P = len(config.footprints()) + len(config.response_points_footprints())
    m = config.modes.min_modes
    est = Estimate()
    est.add("mesh", ELEMENT_BYTES * n_el, 1e-5 * n_el)
    solve = PEAK_BYTES_PER_DOF * n * (n / N_REF) ** PEAK_EXPONENT
    seconds = SECONDS_REF * (n / N_REF) ** SECONDS_EXPONENT
    frf = 2 * 16.0 * F * (6 * P) ** 2 + 2 * 16.0 * F * m
    est.add("model, modes, static solves", solve, seconds)
    est.add("FRF", 0.5 * solve + frf, 2e-7 * F * m * (6 * P) ** 2)
    return est, n


def _grid_points(config: PlateConfig) -> float:
    f = config.frequency
    return np.floor((f.stop_hz - f.start_hz) / f.step_hz + 1e-9) + 1

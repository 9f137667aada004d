"""Consistency checks made on every plate file read (``fem.plate_file.read_plate``).

A plate file is the only link between ``build_plate`` and the coupling step,
so the reader trusts nothing in it:

- before reading: no external links, no external or virtual storage (the file
  must be self-contained), and the declared dataset sizes must fit in memory
  (a small crafted file can declare tens of GB of compressed zeros);
- ``schema_version`` an exact integer match (1.9 is not 1);
- content identity: ``content_sha256`` (configuration hash + software version
  + SHA-256 of every dataset) recomputed from the file as read; a file without
  it is refused (every file ``build_plate`` writes carries it, and without it
  an edit of H at one frequency or of the Craig-Bampton matrices would pass);
- on the arrays as read: shapes and lengths agree with each other, every array
  finite, the frequency grid finite, strictly increasing and equal to the grid
  defined by the stored configuration, H complex, natural frequencies positive
  and sorted, and H at a few grid frequencies equal to the modal synthesis from
  the stored modes and residuals (relative tolerance ``SYNTHESIS_RTOL``), and
  the Craig-Bampton boundary stiffness ``K_bb`` the inverse of the stored static
  receptance (``K_bb G - I`` within ``STATIC_RTOL`` plus the round-off of
  ``cond(K_bb)``; a supported plate only, a free one has no static receptance).

Every failure raises ``ValueError`` with a message naming the file and the
offending item; the reader turns it into ``PlateFileError``.
"""

from __future__ import annotations

import hashlib
import tomllib
from collections.abc import Mapping
from pathlib import Path

import h5py
import numpy as np

SYNTHESIS_RTOL = 1e-6  # |H_file - H_modal| / max|H| at the spot-check frequencies
N_SPOT = 5  # spot-check frequencies spread over the grid
STATIC_RTOL = 1e-6  # max|K_bb G_static - I|, on top of 100 eps cond(K_bb)
GRID_RTOL = 1e-9  # frequency grid vs its definition, relative to stop_hz


def _fail(path: Path, what: str) -> None:
    raise ValueError(f"plate file '{path}': {what}; rebuild it with: python -m pipelines.build_plate")


# ----------------------------------------------------------------------------
# before reading
# ----------------------------------------------------------------------------
def schema_version(value, path: Path) -> int:
    """The stored ``schema_version`` as an int, only if it is an exact integer."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        _fail(path, f"schema_version {value!r} is not an integer")
    return int(value)


def datasets(f: h5py.File, path: Path | None = None) -> dict[str, h5py.Dataset]:
    """Every dataset by path; refuses external links and external or virtual storage."""
    found: dict[str, h5py.Dataset] = {}
    path = Path(f.filename) if path is None else path

    def walk(group: h5py.Group, prefix: str) -> None:
        for name in group:
            link = group.get(name, getlink=True)
            full = f"{prefix}{name}"
            if isinstance(link, h5py.ExternalLink):
                _fail(path, f"'{full}' is an external link to '{link.filename}' (plate files must be self-contained)")
            if isinstance(link, h5py.SoftLink):
                _fail(path, f"'{full}' is a soft link (not written by build_plate)")
            obj = group[name]
            if isinstance(obj, h5py.Group):
                walk(obj, full + "/")
            elif isinstance(obj, h5py.Dataset):
                if obj.external:
                    _fail(path, f"dataset '{full}' keeps its data in external files {obj.external}")
                if obj.is_virtual:
                    _fail(path, f"dataset '{full}' is a virtual dataset (data in other files)")
                found[full] = obj

    walk(f, "")
    return found


def declared_bytes(ds: dict[str, h5py.Dataset]) -> int:
    """Bytes the datasets occupy once read (from their declared shapes, nothing read)."""
    return int(sum(int(np.prod(d.shape, dtype=np.float64)) * d.dtype.itemsize for d in ds.values()))


def content_digest(f: h5py.File, ds: dict[str, h5py.Dataset] | None = None,
                   written: Mapping[str, np.ndarray] | None = None) -> str:
    """SHA-256 of the configuration hash, software version and every dataset (name, dtype, shape, bytes).

    ``written``: arrays just written, by dataset path (`common.h5layout.LayoutWriter.written`); a dataset
    whose array is there with the stored dtype and shape is hashed from memory instead of being read back
    (decompressed): the same bytes, so the same digest.
    """
    h = hashlib.sha256()
    h.update(str(f.attrs.get("config_sha256", "")).encode())
    h.update(b"\0" + str(f.attrs.get("software_version", "")).encode())
    written = written or {}
    for name, d in sorted((ds if ds is not None else datasets(f)).items()):
        arr = written.get(name)
        if arr is None or arr.dtype.str != d.dtype.str or arr.shape != d.shape:
            arr = d[()]
        arr = np.ascontiguousarray(arr)
        if arr.dtype.kind == "O":  # variable-length strings
            arr = np.array([v.decode() if isinstance(v, bytes) else str(v) for v in arr.ravel()], dtype="U")
        h.update(f"\0{name}\0{arr.dtype.str}\0{arr.shape}\0".encode())
        h.update(arr.reshape(-1).view(np.uint8))  # the bytes of tobytes(), without the copy
    return h.hexdigest()


def content_identity(stored, content: str, path: Path) -> None:
    """The recorded ``content_sha256`` is present and equals ``content`` (recomputed from the file as read)."""
    if stored is None:
        _fail(path, "it has no content hash (attribute content_sha256, written with every plate file): "
                    "its arrays cannot be verified")
    if str(stored) != content:
        _fail(path, "its arrays do not match the content hash it records (content_sha256): "
                    "the file was changed after it was built")


# ----------------------------------------------------------------------------
# on the arrays as read
# ----------------------------------------------------------------------------
def _shape(path: Path, name: str, arr: np.ndarray, shape: tuple) -> None:
    if arr.shape != shape:
        _fail(path, f"{name} has shape {arr.shape}, expected {shape} (lengths do not agree)")


def _finite(path: Path, name: str, arr: np.ndarray) -> None:
    if not np.all(np.isfinite(arr)):
        _fail(path, f"{name} contains NaN or inf")


def expected_grid(config_toml: str, path: Path) -> tuple[float, float, float]:
    """(start_hz, stop_hz, step_hz) of the stored configuration."""
    try:
        fr = tomllib.loads(config_toml)["frequency"]
        return float(fr["start_hz"]), float(fr["stop_hz"]), float(fr["step_hz"])
    except (tomllib.TOMLDecodeError, KeyError, TypeError, ValueError) as exc:
        _fail(path, f"the stored configuration (config_toml) has no readable frequency grid ({exc})")
        raise  # unreachable


def check_grid(path: Path, f_hz: np.ndarray, config_toml: str, free: bool = False) -> None:
    """The FRF grid is finite, strictly increasing and the one the configuration defines
    (``free``: a plate with rigid-body freedom, whose grid omits 0 Hz)."""
    if f_hz.ndim != 1 or f_hz.size == 0:
        _fail(path, f"frf frequency_hz has shape {f_hz.shape}, expected a non-empty vector")
    _finite(path, "frf frequency_hz", f_hz)
    if f_hz.size > 1 and not np.all(np.diff(f_hz) > 0):
        _fail(path, "frf frequency_hz is not strictly increasing")
    start, stop, step = expected_grid(config_toml, path)
    if free and start == 0.0:
        start = step  # 0 Hz omitted: no static receptance
    k = np.arange(f_hz.size)
    tol = GRID_RTOL * max(abs(stop), step)
    dev = np.abs(f_hz - (start + step * k)).max()
    if dev > tol or f_hz[-1] > stop + 0.5 * step + tol or f_hz[-1] + step <= stop - tol:
        _fail(path, f"frf frequency_hz ({f_hz.size} points, {f_hz[0]:g}..{f_hz[-1]:g} Hz) is not the grid of its "
                    f"configuration (frequency.start_hz {start:g}, stop_hz {stop:g}, step_hz {step:g}); "
                    f"largest deviation {dev:.3g} Hz")


def check_arrays(data) -> None:
    """Shapes, finiteness, modal data and the modal-synthesis spot check on a ``PlateData``."""
    p = data.path
    n = len(data.dof_labels)
    r = data.rigid_body_modes
    fn = data.modal_frequency_hz
    m = fn.shape[0] if fn.ndim == 1 else -1
    if m <= r or np.any(fn[:r] != 0) or np.any(fn[r:] <= 0) or np.any(np.diff(fn) < 0) or not np.all(np.isfinite(fn)):
        _fail(p, f"modes frequency_hz must be sorted ascending, {r} rigid-body modes at 0 Hz first and the rest positive")
    if n == 0 and not data.has_mounts:  # a modes-only plate: no mount arrays
        if data.mode_kind and len(data.mode_kind) != m:
            _fail(p, f"modes kind has {len(data.mode_kind)} entries for {m} modes")
        return
    if n == 0 or n % 6:
        _fail(p, f"{n} mount DOF labels, expected 6 per mount")
    F = data.frequency_hz.shape[0] if data.frequency_hz.ndim == 1 else -1
    if not np.iscomplexobj(data.H):
        _fail(p, f"frf H is {data.H.dtype}, expected complex (a receptance has a phase)")
    _shape(p, "frf H", data.H, (F, n, n))
    check_grid(p, data.frequency_hz, data.config_toml, data.free)
    _shape(p, "modes mount_shapes", data.mount_shapes, (n, m))
    if data.mode_kind and len(data.mode_kind) != m:
        _fail(p, f"modes kind has {len(data.mode_kind)} entries for {m} modes")
    if data.static_receptance is None and not data.free:
        _fail(p, "static_receptance is missing (only a free plate has none)")
    for name in ("static_receptance", "residual_flexibility", "residual_inertia"):
        if getattr(data, name) is not None:
            _shape(p, name, getattr(data, name), (n, n))
    rp = getattr(data, "response_points", None)
    nb = n + (0 if rp is None else len(rp.labels))  # CB boundary: mounts, then response points
    if rp is not None:
        _shape(p, "response_points H", rp.H, (F, nb - n, n))
        _shape(p, "response_points H_points", rp.H_points, (F, nb - n, nb - n))
        _shape(p, "response_points mode_shapes", rp.mode_shapes, (nb - n, m))
        for name in ("static_receptance", "residual_flexibility", "residual_inertia"):
            _shape(p, f"response_points {name}", getattr(rp, name), (nb, nb))
    for name in ("cb_K_bb", "cb_M_bb"):
        _shape(p, name, getattr(data, name), (nb, nb))
    q = data.cb_omega_q.shape[0] if data.cb_omega_q.ndim == 1 else -1
    _shape(p, "craig_bampton omega_q", data.cb_omega_q, (q,))
    _shape(p, "craig_bampton M_bq", data.cb_M_bq, (nb, q))
    _shape(p, "mounts reference_points", data.reference_points, (n // 6, 3))
    for name in ("H", "modal_frequency_hz", "mount_shapes", "static_receptance", "residual_flexibility",
                 "residual_inertia", "cb_K_bb", "cb_M_bb", "cb_M_bq", "cb_omega_q", "reference_points"):
        if getattr(data, name) is not None:
            _finite(p, name, getattr(data, name))
    if not (np.isfinite(data.thickness) and data.thickness > 0 and np.isfinite(data.total_mass) and data.total_mass > 0):
        _fail(p, f"laminate thickness {data.thickness!r} m / total mass {data.total_mass!r} kg must be positive")
    idx = np.unique(np.linspace(0, F - 1, min(N_SPOT, F)).round().astype(int))
    H_modal = data.receptance(data.frequency_hz[idx])
    scale = np.abs(data.H[idx]).max(axis=(1, 2))
    err = (np.abs(data.H[idx] - H_modal).max(axis=(1, 2)) / np.where(scale > 0, scale, 1.0)).max()
    if not err <= SYNTHESIS_RTOL:
        _fail(p, f"frf H differs from the modal synthesis of its stored modes and residuals by {err:.3g} (relative, "
                 f"at {', '.join(f'{v:g}' for v in data.frequency_hz[idx])} Hz; tolerance {SYNTHESIS_RTOL:g}): "
                 "H, the grid or the modes were changed")
    check_static_stiffness(data)


def check_static_stiffness(data) -> None:
    """``cb_K_bb`` [nb, nb] is the inverse of the static receptance at the same boundary (mounts, then
    response points); a free plate (no static receptance) is not checked."""
    rp = getattr(data, "response_points", None)
    G = data.static_receptance if rp is None else rp.static_receptance
    if G is None or data.free:
        return
    K = data.cb_K_bb
    err = float(np.abs(K @ G - np.eye(K.shape[0])).max())
    tol = STATIC_RTOL + 100 * np.finfo(float).eps * float(np.linalg.cond(K))
    if not err <= tol:
        _fail(data.path, f"craig_bampton K_bb is not the inverse of the static receptance (max|K_bb G - I| = "
                         f"{err:.3g}, tolerance {tol:.3g}): the Craig-Bampton matrices or the static receptance "
                         "were changed")

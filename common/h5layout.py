"""HDF5 layout that xarray and netCDF tools open: named dimensions, coordinates, units.

Every output file of the project (``plate.h5``, ``results.h5``,
``validation.h5``) is written through this module so that each group opens
with ``xr.open_dataset(path, engine="h5netcdf", group=g)`` and the whole file
with ``xr.open_datatree(path, engine="h5netcdf")``:

- every dimension of every dataset has a name and a *coordinate variable* (an
  HDF5 dimension scale of the same name) **in the dataset's own group**, so a
  group opened on its own has all its coordinates;
- every variable and coordinate carries ``units`` (a full string; ``"1"`` for
  dimensionless numbers, ``""`` for labels and indices) and ``description``;
  coordinates of DOF or component labels carry ``component_units`` (one unit
  per label) when the units differ along the dimension;
- datasets above ``COMPRESS_ABOVE_BYTES`` are chunked (leading axes 1, about
  ``CHUNK_BYTES`` per chunk, trailing axes whole) and compressed with gzip
  level 1 plus byte shuffle: gzip is readable by every HDF5 tool (MATLAB,
  HDFView, netCDF-C), level 1 keeps writing fast (``bench/h5_write.py``
  measures the choice).

A layout is a table of ``Coord`` and ``Var`` specs, so a module adds a dataset
by adding one row (name, dims, units, description). Physics-free: the
tables themselves live with their files (``fem.plate_file``,
``pipelines.results_file``, ...).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Sequence

import h5py
import numpy as np

COMPRESS_ABOVE_BYTES = 64 * 1024
CHUNK_BYTES = 1 << 20
COMPRESSION = {"compression": "gzip", "compression_opts": 1, "shuffle": True}

STRING = h5py.string_dtype()


@dataclass(frozen=True)
class Coord:
    """A dimension coordinate: ``name`` is both the dimension and the variable name."""

    name: str
    units: str
    description: str
    component_units: Sequence[str] | None = None


@dataclass(frozen=True)
class Var:
    """A data variable at ``path`` (``"group/name"``) over the named dimensions ``dims``."""

    path: str
    dims: tuple[str, ...]
    units: str
    description: str
    attrs: dict[str, Any] = field(default_factory=dict)


def strings(values) -> np.ndarray:
    """Variable-length UTF-8 strings for HDF5 (xarray reads them as ``str``)."""
    return np.array([str(v) for v in values], dtype=STRING)


def chunks_for(shape: tuple[int, ...], itemsize: int) -> tuple[int, ...]:
    """Chunk shape: trailing axes whole, leading axes 1, one middle axis cut to about CHUNK_BYTES."""
    chunk = list(shape)
    size = itemsize * int(np.prod(shape))
    for ax in range(len(shape)):
        if size <= CHUNK_BYTES:
            break
        rest = size // max(shape[ax], 1)
        keep = max(1, CHUNK_BYTES // max(rest, 1))
        chunk[ax] = min(shape[ax], keep)
        size = rest * chunk[ax]
    return tuple(max(1, c) for c in chunk)


def _create(group: h5py.Group, name: str, data: np.ndarray, compression: dict | None = COMPRESSION) -> h5py.Dataset:
    data = np.asarray(data)
    if data.dtype.kind in "USO":
        return group.create_dataset(name, data=strings(data.ravel()).reshape(data.shape))
    if data.dtype == bool:
        data = data.astype(np.int8)
    if compression and data.nbytes > COMPRESS_ABOVE_BYTES and data.ndim >= 1:
        chunks = chunks_for(data.shape, data.dtype.itemsize)
        if compression.get("compression") != "gzip" or set(compression) - {"compression", "compression_opts", "shuffle"}:
            return group.create_dataset(name, data=data, chunks=chunks, **compression)
        ds = group.create_dataset(name, shape=data.shape, dtype=data.dtype, chunks=chunks, **compression)
        _write_gzip_chunks(ds, data, int(compression.get("compression_opts", 4)), bool(compression.get("shuffle")))
        return ds
    return group.create_dataset(name, data=data)


def deflate(level: int):
    """``compress(bytes) -> bytes``: a zlib stream (what HDF5's gzip filter stores) at ``level``.

    Level 1 (`COMPRESSION`) is deflated by ISA-L (``isal``, when installed): its level 1 is 5-8x faster
    than zlib's on the plate file's FRF arrays for files within 1 % of the size (``bench/plate.py
    --deflate``); the stream is standard zlib, so every reader decodes it unchanged. Other levels, and a
    missing ``isal``, use zlib.
    """
    import zlib

    if level == 1:
        try:
            from isal import isal_zlib
        except ImportError:  # pragma: no cover - isal is a dependency; zlib gives the same data, slower
            pass
        else:
            return lambda raw: isal_zlib.compress(raw, 1)
    return lambda raw: zlib.compress(raw, level)


def _write_gzip_chunks(ds: h5py.Dataset, data: np.ndarray, level: int, shuffle: bool) -> None:
    """Fill the chunked ``ds`` with ``data``: every chunk shuffled and deflated in a thread pool, then written
    as it is stored (``write_direct_chunk``), so the chunks compress on both cores (HDF5's own filter pipeline
    runs in one). The stored bytes are those of the filters ``ds`` declares (byte shuffle by element size, a
    zlib stream at ``level``, by `deflate`; edge chunks padded with the fill value 0), so every HDF5 reader
    decodes them as usual."""
    import itertools
    import os
    from concurrent.futures import ThreadPoolExecutor

    compress = deflate(level)

    chunk, size = ds.chunks, data.dtype.itemsize
    starts = list(itertools.product(*(range(0, n, c) for n, c in zip(data.shape, chunk))))

    def encode(start: tuple[int, ...]) -> bytes:
        block = data[tuple(slice(s, s + c) for s, c in zip(start, chunk))]
        if block.shape != chunk:
            full = np.zeros(chunk, dtype=data.dtype)
            full[tuple(slice(0, n) for n in block.shape)] = block
            block = full
        raw = np.ascontiguousarray(block).view(np.uint8).reshape(-1, size)
        return compress((raw.T if shuffle else raw).tobytes())

    workers = min(2, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1)
    with ThreadPoolExecutor(max(1, workers)) as pool:
        for start, stored in zip(starts, pool.map(encode, starts)):
            ds.id.write_direct_chunk(start, stored)


class LayoutWriter:
    """Writes coordinates and variables into an open ``h5py.File`` following ``Coord``/``Var`` specs.

    ``coords`` maps a dimension name to its spec and values; a coordinate is
    written into each group the first time a variable of that group uses it.
    ``compression``: h5py filter keywords for the large datasets (default
    `COMPRESSION`; None writes every dataset contiguous and unfiltered).
    """

    def __init__(self, f: h5py.File, coords: dict[str, tuple[Coord, np.ndarray]] | None = None,
                 compression: dict | None = COMPRESSION):
        self.f = f
        self.compression = compression
        self.coords: dict[str, tuple[Coord, np.ndarray]] = dict(coords or {})
        self.written: dict[str, np.ndarray] = {}
        """The numeric arrays written, by dataset path (no leading ``/``), as stored (bool as int8): what
        reading them back returns, so a content hash needs no read-back (`fem.plate_file_checks.content_digest`)."""

    def _record(self, ds: h5py.Dataset, data: np.ndarray) -> None:
        if data.dtype.kind in "biufc":
            self.written[ds.name.lstrip("/")] = data.astype(np.int8) if data.dtype == bool else data

    def add_coord(self, spec: Coord, values) -> None:
        """Register (or replace) the values of dimension ``spec.name``."""
        self.coords[spec.name] = (spec, np.asarray(values))

    def _scale(self, group: h5py.Group, dim: str) -> h5py.Dataset:
        if dim in group:
            return group[dim]
        if dim not in self.coords:
            raise KeyError(f"dimension '{dim}' has no registered coordinate (group '{group.name}')")
        spec, values = self.coords[dim]
        ds = _create(group, dim, values, self.compression)
        self._record(ds, values)
        ds.make_scale(dim)
        ds.attrs["units"] = spec.units
        ds.attrs["description"] = spec.description
        if spec.component_units is not None:
            ds.attrs["component_units"] = strings(spec.component_units)
        return ds

    def coord_in(self, group_path: str, dim: str) -> h5py.Dataset:
        """Write coordinate ``dim`` into ``group_path`` (for groups that hold only coordinates)."""
        return self._scale(self.f.require_group(group_path or "/"), dim)

    def var(self, spec: Var, data) -> h5py.Dataset:
        """Write ``data`` as ``spec``; its shape must match the registered coordinates."""
        data = np.asarray(data)
        if data.ndim != len(spec.dims):
            raise ValueError(f"{spec.path}: {data.ndim}-D data for dimensions {spec.dims}")
        parent, _, name = spec.path.rpartition("/")
        group = self.f.require_group(parent or "/")
        scales = [self._scale(group, d) for d in spec.dims]
        for d, n, sc in zip(spec.dims, data.shape, scales):
            if sc.shape != (n,):
                raise ValueError(f"{spec.path}: dimension '{d}' has {sc.shape[0]} coordinates, data has {n}")
        ds = _create(group, name, data, self.compression)
        self._record(ds, data)
        for k, sc in enumerate(scales):
            ds.dims[k].attach_scale(sc)
        ds.attrs["units"] = spec.units
        ds.attrs["description"] = spec.description
        for k, v in spec.attrs.items():
            ds.attrs[k] = v
        return ds


def index_coord(name: str, description: str) -> Coord:
    """A coordinate that numbers the entries of a dimension (values 0..n-1 unless given)."""
    return Coord(name, "", description)


def text(value) -> str:
    """An HDF5 string attribute or scalar as ``str``."""
    return value.decode() if isinstance(value, bytes) else str(value)


def labels(ds: h5py.Dataset) -> list[str]:
    """A string dataset as a list of ``str``."""
    return [text(v) for v in ds[()]]

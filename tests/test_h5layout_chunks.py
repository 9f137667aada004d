"""The gzip chunks of `common.h5layout` are deflated in threads and written with ``write_direct_chunk``:
HDF5's own filter pipeline must read them back exactly, with the filters the dataset declares."""

import h5py
import numpy as np
import pytest

from common import h5layout


@pytest.mark.parametrize("shape, dtype", [((301, 6, 6), np.complex128), ((40001,), np.int64), ((3, 2500, 7), np.float32)])
def test_direct_gzip_chunks_read_back_by_hdf5(tmp_path, shape, dtype):
    rng = np.random.default_rng(1)
    data = rng.standard_normal(shape).astype(dtype)
    if np.iscomplexobj(data):
        data = data + 1j * rng.standard_normal(shape)
    assert data.nbytes > h5layout.COMPRESS_ABOVE_BYTES
    path = tmp_path / "c.h5"
    with h5py.File(path, "w") as f:
        h5layout._create(f, "direct", data)
        # the same array through HDF5's own shuffle + deflate pipeline, for the stored size
        f.create_dataset("pipeline", data=data, chunks=h5layout.chunks_for(shape, data.dtype.itemsize),
                         **h5layout.COMPRESSION)
    with h5py.File(path) as f:
        d, p = f["direct"], f["pipeline"]
        assert (d.compression, d.compression_opts, d.shuffle, d.chunks) == ("gzip", 1, True, p.chunks)
        assert d.dtype == data.dtype and d.shape == shape
        np.testing.assert_array_equal(d[()], data)  # decoded by HDF5's filters, edge chunks included
        # deflated by ISA-L's level 1 (h5layout.deflate), HDF5's pipeline by zlib's: 3 % larger to 5 % smaller here
        assert d.id.get_storage_size() <= 1.05 * p.id.get_storage_size()


def test_other_filters_use_the_hdf5_pipeline(tmp_path):
    data = np.arange(20000, dtype=float)
    with h5py.File(tmp_path / "l.h5", "w") as f:
        h5layout._create(f, "x", data, {"compression": "lzf"})
    with h5py.File(tmp_path / "l.h5") as f:
        assert f["x"].compression == "lzf"
        np.testing.assert_array_equal(f["x"][()], data)

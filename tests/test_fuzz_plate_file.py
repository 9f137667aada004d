"""Damaged and crafted plate files are refused on read, with a message naming the file and the item.

Each case edits a copy of the session's coarse plate file. Unless the case is
about the content hash itself, the edit also rewrites ``content_sha256`` (a
crafted file), so the consistency check behind it must catch the edit on its own.
"""

import shutil

import h5py
import numpy as np
import pytest

from fem import plate_file_checks as checks
from fem.plate_file import PlateFileError, read_plate


def _rehash(f: h5py.File) -> None:
    f.attrs["content_sha256"] = checks.content_digest(f)


def scale_grid(f):
    f["frf/frequency"][...] = 2.0 * f["frf/frequency"][()]


def reverse_grid(f):
    f["frf/frequency"][...] = f["frf/frequency"][()][::-1]


def nan_grid(f):
    v = f["frf/frequency"][()]
    v[3] = np.nan
    f["frf/frequency"][...] = v


def real_H(f):
    H = f["frf/H"][()]
    del f["frf/H"]
    f["frf"].create_dataset("H", data=H.real)


def scaled_H(f):
    f["frf/H"][...] = 1.3 * f["frf/H"][()]


def short_grid(f):
    v = f["frf/frequency"][()]
    del f["frf/frequency"]
    f["frf"].create_dataset("frequency", data=v[:-2])


def float_version(f):
    f.attrs["schema_version"] = 1.9


def string_version(f):
    f.attrs["schema_version"] = "1"


def external_link(f):
    del f["frf/static_receptance"]
    f["frf/static_receptance"] = h5py.ExternalLink("/etc/other.h5", "/frf/static_receptance")


def huge_declared(f):
    f.create_dataset("padding", shape=(1 << 20, 1 << 16), dtype="f8", compression="gzip", chunks=(1024, 1024))


def modes_mismatch(f):
    v = f["modes/natural_frequency"][()]
    del f["modes/natural_frequency"]
    f["modes"].create_dataset("natural_frequency", data=v[:-1])


def shuffled_modes(f):
    f["modes/natural_frequency"][...] = f["modes/natural_frequency"][()][::-1]


def doubled_H_one_frequency(f):
    H = f["frf/H"][()]
    H[len(H) // 3] *= 2.0
    f["frf/H"][...] = H


def doubled_cb_stiffness(f):
    f["craig_bampton/K_bb"][...] = 2.0 * f["craig_bampton/K_bb"][()]


def unchanged(f):
    """The file as written: the control case, which must be accepted."""


def no_hash(edit):
    """``edit`` and the content hash deleted (issue 21: a file without its hash skipped the identity check)."""
    def apply(f):
        edit(f)
        del f.attrs["content_sha256"]
    apply.__name__ = f"{edit.__name__}_hash_deleted"
    return apply


CASES = [  # (edit, rehash, words the message must contain)
    (scale_grid, True, "not the grid of its configuration"),
    (reverse_grid, True, "not strictly increasing"),
    (nan_grid, True, "NaN"),
    (real_H, True, "expected complex"),
    (scaled_H, True, "modal synthesis"),
    (short_grid, True, "frf H has shape"),
    (float_version, True, "not an integer"),
    (string_version, True, "not an integer"),
    (external_link, True, "external link"),
    (huge_declared, True, "declared array sizes"),
    (modes_mismatch, True, "modes mount_shapes has shape"),
    (shuffled_modes, True, "sorted"),
    (scaled_H, False, "content hash"),
    (doubled_cb_stiffness, True, "K_bb is not the inverse of the static receptance"),
    (no_hash(doubled_H_one_frequency), False, "no content hash"),
    (no_hash(doubled_cb_stiffness), False, "no content hash"),
    (no_hash(unchanged), False, "no content hash"),
]


@pytest.mark.parametrize("edit, rehash, words", CASES, ids=[f"{c[0].__name__}{'' if c[1] else '-nohash'}" for c in CASES])
def test_tampered_plate_file_is_refused(coarse_plate_file, tmp_path, edit, rehash, words):
    path = tmp_path / "plate.h5"
    shutil.copy(coarse_plate_file, path)
    with h5py.File(path, "r+") as f:
        edit(f)
        if rehash and "content_sha256" in f.attrs and edit not in (huge_declared, external_link):
            _rehash(f)
    with pytest.raises(PlateFileError) as err:
        read_plate(path)
    msg = str(err.value)
    assert str(path) in msg, msg
    assert words in msg, msg


def test_intact_file_passes_and_is_identified_by_content(coarse_plate_file, tmp_path):
    """The unchanged file passes every check; a byte copy has the same file and content hashes."""
    a = read_plate(coarse_plate_file)
    shutil.copy(coarse_plate_file, tmp_path / "copy.h5")
    b = read_plate(tmp_path / "copy.h5")
    assert a.file_sha256 == b.file_sha256 and a.content_sha256 == b.content_sha256
    # the spot check really compares: the stored H equals the modal synthesis to round-off
    idx = [0, len(a.frequency_hz) // 2, len(a.frequency_hz) - 1]
    err = np.abs(a.H[idx] - a.receptance(a.frequency_hz[idx])).max() / np.abs(a.H[idx]).max()
    assert err < 1e-12


def test_content_hash_written_from_memory_is_that_of_the_file_as_read(coarse_plate_file, tmp_path):
    """`write_plate` hashes the arrays it wrote from memory (`LayoutWriter.written`); the digest of the file
    read back (every dataset decompressed) is the same, and so is a mixed file's with and without them."""
    from common.h5layout import Coord, LayoutWriter, Var

    with h5py.File(coarse_plate_file) as f:
        assert f.attrs["content_sha256"] == checks.content_digest(f)
    rng = np.random.default_rng(3)
    arrays = {"g/c": rng.standard_normal((400, 6, 6)) + 1j, "g/i": np.arange(30000), "g/b": np.arange(9) > 4,
              "g/s": np.array(["a", "bc", "d"] * 3)}
    with h5py.File(tmp_path / "m.h5", "w") as f:
        w = LayoutWriter(f, {"n": (Coord("n", "", "n"), np.arange(400)), "k": (Coord("k", "", "k"), np.arange(6)),
                             "m": (Coord("m", "", "m"), np.arange(30000)), "j": (Coord("j", "", "j"), np.arange(9))})
        dims = {"g/c": ("n", "k", "k"), "g/i": ("m",), "g/b": ("j",), "g/s": ("j",)}
        for path, a in arrays.items():
            w.var(Var(path, dims[path], "", path), a)
        assert {"g/c", "g/i", "g/b", "g/n"} <= set(w.written) and "g/s" not in w.written
        from_memory = checks.content_digest(f, written=w.written)
        stale = dict(w.written, **{"g/c": w.written["g/c"].astype(np.complex64)})  # not the stored dtype: read back
        assert checks.content_digest(f, written=stale) == from_memory
    with h5py.File(tmp_path / "m.h5") as f:
        assert checks.content_digest(f) == from_memory

"""Sparse Cholesky of an SPD matrix with Intel MKL PARDISO, called through ctypes.

MKL comes from the ``mkl`` wheel (extra ``pardiso``: ``pip install -e
.[pardiso]``; ``pypardiso`` depends on the same wheel). The library
``mkl_rt`` is looked up by name in the environment's ``lib`` folders (or taken
from the environment variable ``CMGPLATE_MKL_RT``), not with a recursive
search of the installation: pypardiso's own import walks all of
``site-packages`` for it, which takes seconds, and its ``solve`` copies and
compares the whole matrix on every call.

PARDISO settings: real symmetric positive definite (``mtype = 2``), upper
triangle in zero-based CSR, nested-dissection ordering (METIS), no pivoting
(an SPD matrix needs none), MKL's threads for the factorization.
"""

from __future__ import annotations

import ctypes
import glob
import os
import site
import sys
from functools import cache

import numpy as np
import scipy.sparse as sp

MTYPE_SPD = 2
ERRORS = {-1: "input inconsistent", -2: "not enough memory", -3: "reordering problem",
          -4: "zero pivot (the matrix is not positive definite)", -9: "not enough memory for the out-of-core solver"}


def library_path() -> str | None:
    """Path of MKL's ``mkl_rt`` library, or None when MKL is not installed."""
    env = os.environ.get("CMGPLATE_MKL_RT")
    if env:
        return env
    roots = [sys.prefix, site.getuserbase()]
    patterns = ("lib/libmkl_rt.so*", "lib/libmkl_rt*.dylib", "Library/bin/mkl_rt*.dll")
    for root in roots:
        for pattern in patterns:
            hits = sorted(glob.glob(os.path.join(root, pattern)), key=len)
            if hits:
                return hits[0]
    return None


@cache
def _pardiso_function():
    """The ``pardiso`` entry point of ``mkl_rt`` with its argument types (loaded once)."""
    path = library_path()
    if path is None:
        raise ImportError("MKL (mkl_rt) not found: pip install cmgplate[pardiso], or set CMGPLATE_MKL_RT")
    fn = ctypes.CDLL(path).pardiso
    p_int, p_void = ctypes.POINTER(ctypes.c_int32), ctypes.c_void_p
    fn.argtypes = [ctypes.POINTER(ctypes.c_int64), p_int, p_int, p_int, p_int, p_int, p_void, p_int, p_int,
                   p_int, p_int, p_int, p_int, p_void, p_void, p_int]
    fn.restype = None
    return fn


def available() -> bool:
    """True when MKL's ``mkl_rt`` library is installed (not loaded by this check)."""
    return library_path() is not None


class PardisoCholesky:
    """Factorization of a sparse SPD matrix ``A [n, n]`` (any SciPy sparse format; only its upper triangle is read).

    ``solve(b)`` takes ``b [n]`` or ``[n, k]`` float64 and returns ``A^-1 b`` of the same shape.
    Raises ``numpy.linalg.LinAlgError`` when PARDISO fails (e.g. ``A`` not positive definite).
    """

    def __init__(self, A: sp.spmatrix) -> None:
        self._fn = _pardiso_function()
        U = sp.triu(A, format="csr")
        U.sum_duplicates()
        U.sort_indices()
        if U.nnz >= 2**31:
            raise ValueError(f"PARDISO (32-bit indices): the matrix has {U.nnz} entries in its upper triangle, "
                             "more than 2^31 - 1 (about 100 M DOFs: far beyond one machine, see docs/scale.md)")
        self.n = U.shape[0]
        self._data = np.ascontiguousarray(U.data, dtype=np.float64)
        self._ia = U.indptr.astype(np.int32)
        self._ja = U.indices.astype(np.int32)
        self._pt = np.zeros(64, dtype=np.int64)  # PARDISO's internal handle
        self._iparm = np.zeros(64, dtype=np.int32)
        self._iparm[0] = 1  # the settings below, MKL's defaults for the rest
        self._iparm[1] = 2  # nested-dissection ordering (METIS)
        self._iparm[17] = -1  # report the factor's nonzeros
        self._iparm[34] = 1  # zero-based indices
        self._factored = False
        self._call(12, np.zeros((self.n, 1), order="F"))  # analysis + numerical factorization
        self._factored = True

    @property
    def factor_nnz(self) -> int:
        """Nonzeros of the Cholesky factor (PARDISO's count)."""
        return int(self._iparm[17])

    def _call(self, phase: int, b: np.ndarray) -> np.ndarray:
        x = np.zeros_like(b)
        err = ctypes.c_int32(0)
        p_int = ctypes.POINTER(ctypes.c_int32)

        def i32(v: int):
            return ctypes.byref(ctypes.c_int32(v))

        self._fn(self._pt.ctypes.data_as(ctypes.POINTER(ctypes.c_int64)), i32(1), i32(1), i32(MTYPE_SPD),
                 i32(phase), i32(self.n), self._data.ctypes.data, self._ia.ctypes.data_as(p_int),
                 self._ja.ctypes.data_as(p_int), None, i32(b.shape[1]), self._iparm.ctypes.data_as(p_int), i32(0),
                 b.ctypes.data, x.ctypes.data, ctypes.byref(err))
        if err.value:
            raise np.linalg.LinAlgError(f"PARDISO error {err.value}: {ERRORS.get(err.value, 'see the MKL manual')}")
        return x

    def solve(self, b: np.ndarray) -> np.ndarray:
        """``A^-1 b`` for ``b [n]`` or ``[n, k]``."""
        x = self._call(33, np.asfortranarray(np.reshape(b, (self.n, -1)), dtype=np.float64))
        return x[:, 0] if np.ndim(b) == 1 else np.ascontiguousarray(x)

    def __del__(self) -> None:
        if getattr(self, "_factored", False):  # release PARDISO's memory (phase -1)
            try:
                self._call(-1, np.zeros((self.n, 1), order="F"))
            except Exception:  # pragma: no cover - interpreter shutdown
                pass

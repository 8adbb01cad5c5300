"""The filter's C kernel (``ekf.c``): the per-scan terms of point landmarks, and loading it.

With a few features and tens of candidate landmarks a scan, the NumPy code of the readings, the
individual distances and the joint terms spends its time in its calls (about a hundred small-array
operations a scan), not in its arithmetic. ``ekf.c`` is the one hand copy of three of its functions:

==========================  ====================================================================
``point_readings``          :func:`pgr.estimation.measurement.predict_measurement` (d = 2)
``point_d2``                ``pgr.estimation.association._point_d2``
``point_joint``             :meth:`pgr.estimation.ekf_slam.EKFSlam.joint_terms`, the joint block of
                            :func:`pgr.estimation.association.joint_d2`
==========================  ====================================================================

Each returns ``None`` when the library is not there (no C compiler, ``PGR_FILTER_KERNEL=0`` in the
environment, or :data:`ENABLED` set false), and the caller runs its NumPy twin. The readings and the
distances have the NumPy code's bits (the same expressions in the same order, built without
``-ffast-math`` and with ``-ffp-contract=off``); the joint terms agree with BLAS and LAPACK's to
rounding. ``tests/test_estimation.py`` pins both. :func:`pgr.native.load_library` builds and caches
the library as it does the batch engine's.
"""

from __future__ import annotations

import ctypes
import os

import numpy as np

from ..native import load_library

__all__ = ["ENABLED", "available", "point_readings", "point_d2", "point_joint"]

#: False: every function returns None (the NumPy code runs); tests switch it
ENABLED = os.environ.get("PGR_FILTER_KERNEL", "1") != "0"

_FLAGS = ["-O2", "-march=native", "-ffp-contract=off", "-fno-math-errno", "-fPIC"]
_LINK = ["-shared"]
_LIB = None
_ERROR = ""

_P = ctypes.c_void_p
_L = ctypes.c_long
_D = ctypes.c_double


def _declare(lib) -> None:
    lib.pgr_point_readings.argtypes = [_D, _D, _D, _P, _P, _L, _P, _P, _P]
    lib.pgr_point_readings.restype = None
    lib.pgr_point_d2.argtypes = [_P, _L, _P, _L, _P, _P, _P, _P, _L, _P]
    lib.pgr_point_d2.restype = None
    lib.pgr_point_joint.argtypes = [_P, _L, _L, _P, _P, _P, _P, _P, ctypes.c_int, _P, _P, _P, _P, _P]
    lib.pgr_point_joint.restype = ctypes.c_int


def _lib():
    global _LIB, _ERROR
    if _LIB is None and not _ERROR:
        lib, why, _warning = load_library(
            "pgr.estimation", "ekf.c", "pgr_ekf", "the filter's C kernel", _FLAGS, _LINK, _declare
        )
        _LIB, _ERROR = lib, why
    return _LIB if ENABLED else None


def available() -> tuple[bool, str]:
    """(True, "loaded") when the kernel runs here, else (False, the reason)."""
    if not ENABLED:
        return False, "switched off (PGR_FILTER_KERNEL=0)"
    return (_lib() is not None, _ERROR or "loaded")


_CHAR = ctypes.c_char


def _addr(a: np.ndarray) -> int:
    """The address of a C-ordered array's first element: ``a.ctypes.data`` costs about 1.5 us a call here,
    three times this (``from_buffer`` needs a writable buffer: a read-only array takes the slow way)."""
    try:
        return ctypes.addressof(_CHAR.from_buffer(a))
    except (TypeError, ValueError):
        return a.ctypes.data


def _f64(a: np.ndarray) -> np.ndarray:
    """``a`` as a C-ordered float64 array (itself when it is one)."""
    if a.dtype == np.float64 and a.flags.c_contiguous:
        return a
    return np.ascontiguousarray(a, dtype=np.float64)


def _i64(a) -> np.ndarray:
    a = np.asarray(a)
    if a.dtype == np.int64 and a.flags.c_contiguous:
        return a
    return np.ascontiguousarray(a, dtype=np.int64)


def point_readings(pose, lm: np.ndarray, idx) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """``predict_measurement(pose, lm[idx], False)`` (``lm`` (N, 2)): ``(zh, Hr, Hl)``."""
    lib = _lib()
    if lib is None:
        return None
    lm = _f64(lm)
    idx = _i64(idx)
    nc = idx.shape[0]
    zh = np.empty((nc, 2))
    Hr = np.empty((nc, 2, 3))
    Hl = np.empty((nc, 2, 2))
    px, py, ph = pose
    lib.pgr_point_readings(
        float(px),
        float(py),
        float(ph),
        _addr(lm),
        _addr(idx),
        nc,
        _addr(zh),
        _addr(Hr),
        _addr(Hl),
    )
    return zh, Hr, Hl


def point_d2(P: np.ndarray, cand, zh: np.ndarray, Hl: np.ndarray, z: np.ndarray, R: np.ndarray) -> np.ndarray | None:
    """The (k, Nc) individual distances of ``_point_d2`` from Sigma's lower triangle ``P`` (n, n)."""
    lib = _lib()
    if lib is None:
        return None
    cand = _i64(cand)
    zh, Hl, z, R = _f64(zh), _f64(Hl), _f64(z), _f64(R)
    k, nc = z.shape[0], cand.shape[0]
    out = np.empty((k, nc))
    lib.pgr_point_d2(
        _addr(P),
        P.shape[0],
        _addr(cand),
        nc,
        _addr(zh),
        _addr(Hl),
        _addr(z),
        _addr(R),
        k,
        _addr(out),
    )
    return out


def point_joint(P: np.ndarray, lj, Hr: np.ndarray, Hl: np.ndarray, Rf: np.ndarray, nu: np.ndarray, full: bool):
    """The joint terms of the pairs with landmarks ``lj`` (``ekf.c``, ``pgr_point_joint``): ``(B, S, L, w,
    nis)``, with ``L``, ``w`` None and ``nis`` inf when S is not positive definite; None without the
    kernel. ``full``: B over every row of Sigma (n, 2k), else over the joint block's rows (3 + 2k, 2k)."""
    lib = _lib()
    if lib is None:
        return None
    lj = _i64(lj)
    Hr, Hl, Rf, nu = _f64(Hr), _f64(Hl), _f64(Rf), _f64(nu)
    n = P.shape[0]
    k = lj.shape[0]
    km = 2 * k
    B = np.empty((n if full else 3 + km, km))
    S = np.empty((km, km))
    L = np.empty((km, km))
    w = np.empty(km)
    nis = ctypes.c_double(0.0)
    info = lib.pgr_point_joint(
        _addr(P),
        n,
        k,
        _addr(lj),
        _addr(Hr),
        _addr(Hl),
        _addr(Rf),
        _addr(nu),
        1 if full else 0,
        _addr(B),
        _addr(S),
        _addr(L),
        _addr(w),
        ctypes.byref(nis),
    )
    if info != 0:
        return B, S, None, None, float("inf")
    return B, S, L, w, nis.value

"""The filter's C kernel (``ekf.c``): the per-scan terms of point landmarks and the odometry between
scans, and loading it.

With a few features and tens of candidate landmarks a scan, the NumPy code of the readings, the
individual distances and the joint terms spends its time in its calls (about a hundred small-array
operations a scan), not in its arithmetic; the filter loop's odometry costs about 15 us a step in
Python floats (two model steps, a prediction, the records). ``ekf.c`` is the one hand copy of four
pieces of that code:

==========================  ====================================================================
``point_readings``          :func:`pgr.library.estimation.measurement.predict_measurement` (d = 2)
``point_d2``                ``pgr.library.estimation.association._point_d2``
``point_joint``             :meth:`pgr.library.estimation.ekf_slam.EKFSlam.joint_terms`, the joint block of
                            :func:`pgr.library.estimation.association.joint_d2`
``odometry_runs``           the filter loop (:func:`pgr.library.estimation.loop.filter_loop`) between two
                            scans: the motion model (:class:`pgr.library.estimation.motion.StepModel`),
                            :meth:`EKFSlam.predict`, the dead reckoning and the records
==========================  ====================================================================

Each returns ``None`` when the library is not there (no C compiler, ``PGR_FILTER_KERNEL=0`` in the
environment, or :data:`ENABLED` set false) or the inputs are not what it takes (a shape, an index out
of range), and the caller runs its NumPy twin. The readings, the distances and the odometry have the
Python code's bits (the same expressions in the same order, built without ``-ffast-math``, with
``-ffp-contract=off`` and without vectorisation), where the elementary functions are the same: always
for the odometry (Python's :mod:`math` is libm, as ``ekf.c``'s calls are), for the readings' bearing
except where NumPy runs its own SVML ``arctan2`` (AVX-512 machines; within an ulp there). The joint
terms agree with BLAS and LAPACK's to rounding. ``tests/library/estimation/test_filter_kernel.py`` pins them.
:func:`pgr.library.native.load_library` builds and caches the library as it does the batch engine's.
"""

from __future__ import annotations

import ctypes
import os
import sys

import numpy as np

from pgr.library.native import load_library

__all__ = ["ENABLED", "available", "point_readings", "point_d2", "point_joint", "odometry_runs", "OdometryRuns"]

#: False: every function returns None (the NumPy code runs); tests switch it
ENABLED = os.environ.get("PGR_FILTER_KERNEL", "1") != "0"

# without -ffast-math and with -ffp-contract=off: the Python code's expressions, each rounded as there; without
# vectorisation: gcc 12's SLP vectoriser fuses a multiply and an add into vfmaddsub even with -ffp-contract=off
# (seen in the model step), and these loops are short anyway; sin and cos not merged into one sincos call (the
# same bits in glibc, but Python calls the two)
_FLAGS = [
    "-O2",
    "-march=native",
    "-ffp-contract=off",
    "-fno-tree-vectorize",
    "-fno-builtin-sin",
    "-fno-builtin-cos",
    "-fno-math-errno",
    "-fPIC",
]
_LINK = ["-shared"]
_LIB = None
_ERROR = ""

_P = ctypes.c_void_p
_L = ctypes.c_long
_D = ctypes.c_double


def _declare(lib) -> None:
    lib.pgr_point_readings.argtypes = [_D, _D, _D, _P, _L, _P, _L, _P, _P, _P]
    lib.pgr_point_readings.restype = ctypes.c_int
    lib.pgr_point_d2.argtypes = [_P, _L, _P, _L, _P, _P, _P, _P, _L, _P]
    lib.pgr_point_d2.restype = ctypes.c_int
    lib.pgr_point_joint.argtypes = [_P, _L, _L, _P, _P, _P, _P, _P, ctypes.c_int, _P, _P, _P, _P, _P]
    lib.pgr_point_joint.restype = ctypes.c_int
    lib.pgr_odometry_run.argtypes = [
        ctypes.c_int,
        _P,
        _L,
        _L,
        ctypes.c_int,
        _D,
        _P,
        _P,
        _P,
        _P,
        _P,
        ctypes.c_int,
        _P,
        _P,
        _P,
        _L,
        _P,
        _P,
    ]
    lib.pgr_odometry_run.restype = None


def _lib():
    global _LIB, _ERROR
    if not ENABLED:
        return None
    if _LIB is None and not _ERROR:
        lib, why, warning = load_library(
            "pgr.library.estimation", "ekf.c", "pgr_ekf", "the filter's C kernel", _FLAGS, _LINK, _declare
        )
        _LIB, _ERROR = lib, why
        if warning:  # the machine could build it, something is wrong with the cache: say so, once
            sys.stderr.write(f"pgr: warning: {warning}; the filter runs in Python\n")
    return _LIB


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
    if isinstance(a, np.ndarray) and a.dtype == np.float64 and a.flags.c_contiguous:
        return a
    return np.ascontiguousarray(a, dtype=np.float64)


def _i64(a) -> np.ndarray:
    a = np.asarray(a)
    if a.dtype == np.int64 and a.flags.c_contiguous:
        return a
    return np.ascontiguousarray(a, dtype=np.int64)


def point_readings(pose, lm: np.ndarray, idx) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """``predict_measurement(pose, lm[idx], False)`` (``lm`` (N, 2)): ``(zh, Hr, Hl)``; None without the
    kernel or for other shapes or an index out of range."""
    lib = _lib()
    if lib is None:
        return None
    lm = _f64(lm)
    idx = _i64(idx)
    if lm.ndim != 2 or lm.shape[1] != 2 or idx.ndim != 1:
        return None
    nc = idx.shape[0]
    zh = np.empty((nc, 2))
    Hr = np.empty((nc, 2, 3))
    Hl = np.empty((nc, 2, 2))
    px, py, ph = pose
    if lib.pgr_point_readings(
        float(px), float(py), float(ph), _addr(lm), lm.shape[0], _addr(idx), nc, _addr(zh), _addr(Hr), _addr(Hl)
    ):
        return None
    return zh, Hr, Hl


def _sigma_call(P: np.ndarray, idx):
    """The library, Sigma ``P`` (n, n, C order) and the landmark indices ``idx`` (1-D int64) of a call that
    reads Sigma; None without the kernel or for other shapes (the checks of the landmarks' range are ekf.c's)."""
    lib = _lib()
    if lib is None:
        return None
    P, idx = _f64(P), _i64(idx)
    if P.ndim != 2 or not P.shape[0] == P.shape[1] >= 3 or idx.ndim != 1:
        return None
    return lib, P, idx


def point_d2(P: np.ndarray, cand, zh: np.ndarray, Hl: np.ndarray, z: np.ndarray, R: np.ndarray) -> np.ndarray | None:
    """The (k, Nc) individual distances of ``_point_d2`` from Sigma's lower triangle ``P`` (n, n); ``z`` (k,
    2), ``R`` (k, 2, 2), ``zh`` (Nc, 2), ``Hl`` (Nc, 2, 2). None without the kernel or for other shapes or a
    landmark out of range."""
    call = _sigma_call(P, cand)
    if call is None:
        return None
    lib, P, cand = call
    zh, Hl, z, R = _f64(zh), _f64(Hl), _f64(z), _f64(R)
    if z.ndim != 2:
        return None
    k, nc = z.shape[0], cand.shape[0]
    if z.shape != (k, 2) or R.shape != (k, 2, 2) or zh.shape != (nc, 2) or Hl.shape != (nc, 2, 2):
        return None
    out = np.empty((k, nc))
    if lib.pgr_point_d2(_addr(P), P.shape[0], _addr(cand), nc, _addr(zh), _addr(Hl), _addr(z), _addr(R), k, _addr(out)):
        return None
    return out


def point_joint(P: np.ndarray, lj, Hr: np.ndarray, Hl: np.ndarray, Rf: np.ndarray, nu: np.ndarray, full: bool):
    """The joint terms of the pairs with landmarks ``lj`` (``ekf.c``, ``pgr_point_joint``): ``(B, S, L, w,
    nis)``, with ``L``, ``w`` None and ``nis`` inf when S is not positive definite; None without the kernel or
    for other shapes (``Hr`` (k, 2, 3), ``Hl`` and ``Rf`` (k, 2, 2), ``nu`` (2k,)) or a landmark out of range.
    ``full``: B over every row of Sigma (n, 2k), else over the joint block's rows (3 + 2k, 2k)."""
    call = _sigma_call(P, lj)
    if call is None:
        return None
    lib, P, lj = call
    Hr, Hl, Rf, nu = _f64(Hr), _f64(Hl), _f64(Rf), _f64(nu)
    n = P.shape[0]
    k = lj.shape[0]
    km = 2 * k
    if Hr.shape != (k, 2, 3) or Hl.shape != (k, 2, 2) or Rf.shape != (k, 2, 2) or nu.shape != (km,):
        return None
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
    if info < 0:
        return None
    if info != 0:
        return B, S, None, None, float("inf")
    return B, S, L, w, nis.value


class OdometryRuns:
    """The filter loop's odometry in ``ekf.c`` (``pgr_odometry_run``), for one loop over a run: what the loop
    does step by step in floats between two scans, with the same bits. ``inputs`` is the run
    (:class:`pgr.library.estimation.inputs.SlamInputs`) whose ``motion`` is a
    :class:`pgr.library.estimation.motion.StepModel`, whose control noise ``M`` is a 2 x 2 matrix or a
    :class:`pgr.library.estimation.ekf_slam.StepNoise` and whose pose noise ``Q_rate`` is 3 x 3 (or zeros:
    none); ``records`` the loop's arrays (:class:`pgr.library.estimation.loop.FilterRecords`: ``poses`` and
    ``dead_reckoning`` (K, 3), interval k to row k + 1; ``cov_t`` and ``pose_covs``, every ``cov_every``-th
    interval), written in place. The addresses are taken once here: a run between two scans of Victoria Park is
    a few steps, where ctypes' conversions would cost more than the steps."""

    def __init__(self, lib, inputs, records) -> None:
        self._fn = lib.pgr_odometry_run
        self._kind, prm = inputs.motion.settings()
        M = inputs.M
        density = getattr(M, "density", None)  # a StepNoise: its step floor and densities
        step = M.step if density is not None else M
        Q = inputs.Q_rate if np.any(inputs.Q_rate) else None
        self._keep = [np.array(prm), np.ascontiguousarray(step, dtype=np.float64).reshape(2, 2)]
        self._keep.append(None if density is None else np.array(density, dtype=np.float64))
        self._keep.append(None if Q is None else np.ascontiguousarray(Q, dtype=np.float64).reshape(3, 3))
        self._st = np.zeros(25)
        odo = np.array(inputs.odo_t, dtype=np.float64)  # copies: C order, writable, kept while the loop runs
        ctl = np.array(inputs.controls[:, :2], dtype=np.float64)
        poses, dr, cov_t, covs = records.poses, records.dead_reckoning, records.cov_t, records.pose_covs
        cov_every = records.cov_every
        self._arrays = (odo, ctl, poses, dr, cov_t, covs)
        for a in self._arrays:
            if not (a.dtype == np.float64 and a.flags.c_contiguous and a.flags.writeable):
                raise ValueError("the odometry kernel's arrays are float64, C-ordered and writable")
        K = odo.shape[0]
        if not (
            odo.ndim == 1
            and ctl.ndim == 2
            and ctl.shape[1] == 2
            and ctl.shape[0] >= K - 1
            and poses.shape == dr.shape == (max(K, 1), 3)
            and covs.shape == (cov_t.shape[0], 3, 3)
            and cov_t.shape[0] >= (K - 1) // max(int(cov_every), 1) + 1
            and 1 <= int(cov_every)
        ):
            raise ValueError("the odometry kernel's arrays do not have the sizes of the loop")
        self._prm, self._M = _addr(self._keep[0]), _addr(self._keep[1])
        self._Q = None if self._keep[3] is None else _addr(self._keep[3])
        self._Md = None if self._keep[2] is None else _addr(self._keep[2])
        self._odo, self._ctl = _addr(odo), _addr(ctl)
        self._poses = _addr(poses) + 3 * 8  # interval k -> row k + 1
        self._dr = _addr(dr) + 3 * 8
        self._cov_t, self._covs = _addr(cov_t), _addr(covs)
        self._st_addr = _addr(self._st)
        self._cov_every = min(int(cov_every), max(K, 1))  # the same records (k + 1 < K), and a C long

    def run(self, ekf, k0: int, k1: int, t_stop: float | None, t_last: float, dr_pose, ncov: int):
        """Intervals ``k0 .. k1 - 1`` (none holds a scan), then, with ``t_stop``, the prediction of interval
        ``k1`` to ``t_stop`` (its first scan's time), on ``ekf``'s state, which it leaves as the predictions
        do (its pose, the pending pose block and product of the G's, its version and counts). ``ncov``: the
        records of the pose block so far. Returns ``(t_last, dr_pose, ncov)``."""
        st = self._st
        x = ekf._x
        st[0:3] = x[:3]
        prr = ekf._prr
        if prr is None:
            P = ekf._P
            st[3:9] = (P[0, 0], P[1, 0], P[1, 1], P[2, 0], P[2, 1], P[2, 2])
        else:
            st[3:9] = prr
        phi = ekf._phi
        if phi is not None:
            st[9:18] = phi[0] + phi[1] + phi[2]
            st[18] = 1.0
        else:
            st[18] = 0.0
        st[19] = t_last
        st[20:23] = dr_pose
        st[23] = 0.0
        st[24] = ncov
        landmarks = x.size > 3
        self._fn(
            self._kind,
            self._prm,
            k0,
            k1,
            0 if t_stop is None else 1,
            0.0 if t_stop is None else t_stop,
            self._odo,
            self._ctl,
            self._M,
            self._Md,
            self._Q,
            1 if landmarks else 0,
            self._st_addr,
            self._poses,
            self._dr,
            self._cov_every,
            self._cov_t,
            self._covs,
        )
        out = st.tolist()
        x[:3] = out[0:3]
        preds = int(out[23])
        if preds:
            ekf._prr = tuple(out[3:9])
            if landmarks:
                ekf._phi = (tuple(out[9:12]), tuple(out[12:15]), tuple(out[15:18]))
            ekf._version += preds
            ekf.counts["predictions"] += preds
        return out[19], tuple(out[20:23]), int(out[24])


def odometry_runs(inputs, records) -> OdometryRuns | None:
    """An :class:`OdometryRuns` for one filter loop over ``inputs`` into ``records``; None without the kernel."""
    lib = _lib()
    return None if lib is None else OdometryRuns(lib, inputs, records)

"""The C kernel of the batch engine: its parameter block, and building, caching and loading it.

``batch.c`` (beside this module) is compiled on first use (:func:`pgr.library.native.load_library`) with the
machine's C compiler (``cc``, or ``$CC``) with ``-O3 -march=native -ffast-math -fno-associative-math
-fno-reciprocal-math -fopenmp`` (and ``-mprefer-vector-width=512`` on x86-64; ``-DPGR_NO_EXPLICIT``
with ``PGR_KERNEL_PORTABLE=1``, the portable build of ``batch.c`` on any machine) and cached in a
per-user folder, ``$PGR_CACHE_DIR/kernels-UID`` (default ``~/.cache/pgr``), created 0700 and checked
to be the user's, keyed by the source, the flags, the compiler and the CPU. The library is written
atomically (built beside its name, renamed in) with its SHA-256 recorded, and the hash is checked on
the very bytes loaded before every load: a truncated, replaced or planted file is rebuilt, never
loaded; a library that still cannot be loaded leaves the NumPy engine, with a warning.

It is linked without ``-ffast-math``: with it gcc adds ``crtfastmath.o``, which would switch the
whole Python process to flush-to-zero when the library is loaded. The kernel is the one hand copy of
the hybrid rules (:mod:`pgr.library.hybrid.rules`) and the law; tests pin it to the NumPy engine.
"""

from __future__ import annotations

import ctypes
import os
import platform
import sys

import numpy as np

from pgr.library.native import load_library

__all__ = [
    "Params",
    "declare_prototypes",
    "load_kernel",
    "kernel_available",
    "kernel_error",
    "state_stride",
    "state_names",
]

_FLAGS = [
    "-O3",
    "-march=native",
    "-ffast-math",
    "-fno-associative-math",
    "-fno-reciprocal-math",
    "-fopenmp",
    "-fPIC",
]
# x86: gcc prefers 256-bit vectors even where the CPU has AVX-512; the kernel's loop is faster in 512-bit
# vectors (libmvec's AVX-512 sin and atan; docs/performance.md, "512-bit vectors"). The option is x86-only
# (ignored by the CPUs without AVX-512).
if platform.machine().lower() in ("x86_64", "amd64"):
    _FLAGS.insert(2, "-mprefer-vector-width=512")
#: linked WITHOUT -ffast-math (see the module docstring)
_LINK = ["-shared", "-fopenmp"]


def _flags() -> list[str]:
    """The compile flags: ``_FLAGS``, and ``-DPGR_NO_EXPLICIT`` with ``PGR_KERNEL_PORTABLE=1`` in the
    environment: the build that runs the per-robot lines in gcc-vectorised loops (the 0.2 kernel's bits)
    even where an explicit (AVX-512 or AVX2) build would be chosen."""
    return _FLAGS + (["-DPGR_NO_EXPLICIT"] if os.environ.get("PGR_KERNEL_PORTABLE") == "1" else [])


class Params(ctypes.Structure):
    """The parameter block of ``batch.c`` (``pgr_params``)."""

    _fields_ = [
        ("n", ctypes.c_double),
        ("lambda_", ctypes.c_double),
        ("wheelbase", ctypes.c_double),
        ("tan_max", ctypes.c_double),
        ("is_car", ctypes.c_int32),
        ("h", ctypes.c_double),
        ("n_steps", ctypes.c_double),
        ("pos_tol2", ctypes.c_double),
        ("head_tol", ctypes.c_double),
        ("stop_speed", ctypes.c_double),
        ("stop_turn", ctypes.c_double),
        ("stop_ratio2", ctypes.c_double),
        ("capture2", ctypes.c_double),
        ("stall_at_goal", ctypes.c_double),
        ("max_crossings", ctypes.c_double),
    ]


_LIB = None
_LIB_ERROR = ""
_WARNED = False


def _warn(message: str) -> None:
    """One line on stderr, once a process: the C kernel is there but unusable, NumPy runs instead."""
    global _WARNED
    if not _WARNED:
        _WARNED = True
        sys.stderr.write(f"pgr: warning: {message}; using the NumPy engine\n")


def declare_prototypes(lib) -> None:
    """The C signatures of ``batch.c``'s functions on a loaded ``lib`` (the one declaration: the
    diagnostics that load other builds of the source call it too)."""
    dp = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
    lib.pgr_batch_chunk.argtypes = [
        ctypes.c_long,
        ctypes.POINTER(Params),
        ctypes.c_int32,
        ctypes.c_int32,
        *([dp] * 14),
        ctypes.c_void_p,  # busy: NULL, or 3 doubles a thread (wall s, CPU s, blocks)
    ]
    lib.pgr_batch_chunk.restype = None
    # the engine's driver calls pgr_batch_chunk_refill with the parameter block and the arrays as addresses
    # (ints): it keeps its arrays' addresses, and the checks of 14 ndpointer arguments cost about 0.1 ms a call
    # (measured), a tenth of the driver's work between chunks. After busy: the worker's reserve (batch.c,
    # pgr_reserve): the state's address, its row stride (doubles) and rows, the ready columns (int64) and their
    # number (one int64, updated)
    refill = lib["pgr_batch_chunk_refill"]
    refill.argtypes = [
        ctypes.c_long,
        ctypes.c_void_p,
        ctypes.c_int32,
        ctypes.c_int32,
        *([ctypes.c_void_p] * 15),
        ctypes.c_void_p,
        ctypes.c_long,
        ctypes.c_int32,
        ctypes.c_void_p,
        ctypes.c_void_p,
    ]
    refill.restype = None
    lib.pgr_batch_chunk_refill_at = refill
    lib.pgr_manoeuvre_chunk.argtypes = [
        ctypes.c_long,
        ctypes.POINTER(Params),
        ctypes.c_int32,
        ctypes.c_int32,
        ctypes.c_double,
        *([dp] * 16),
        ctypes.c_int32,
    ]
    lib.pgr_manoeuvre_chunk.restype = None
    lib.pgr_bare_steps.argtypes = [
        ctypes.c_long,
        ctypes.POINTER(Params),
        ctypes.c_int32,
        ctypes.c_int32,
        dp,
        dp,
        dp,
        ctypes.c_double,
        ctypes.c_double,
    ]
    lib.pgr_bare_steps.restype = None
    lib.pgr_kernel_lanes.argtypes = []
    lib.pgr_kernel_lanes.restype = ctypes.c_int32  # 8 / 4: explicit AVX-512 / AVX2; 1: per-robot lines
    # the engine's state as the kernel addresses it best: its rows this many doubles apart, the kernel's arrays in
    # the rows pgr_state_rows gives, named as pgr_state_names says (pgr.library.hybrid.state.KERNEL_ARGS)
    lib.pgr_state_stride.argtypes = []
    lib.pgr_state_stride.restype = ctypes.c_long
    lib.pgr_state_rows.argtypes = [np.ctypeslib.ndpointer(dtype=np.int32, flags="C_CONTIGUOUS")]
    lib.pgr_state_rows.restype = None
    lib.pgr_state_names.argtypes = []
    lib.pgr_state_names.restype = ctypes.c_char_p
    lib.pgr_state_layout.argtypes = [ctypes.POINTER(ctypes.c_void_p)]  # the 14 arrays' addresses
    lib.pgr_state_layout.restype = ctypes.c_int32


def state_stride(lib) -> int | None:
    """The row stride (doubles) at which ``lib`` addresses the engine's state from one register; None without a
    library."""
    return int(lib.pgr_state_stride()) if lib is not None else None


def state_names(lib) -> tuple[str, ...]:
    """The names of the kernel's state arrays, in the order of its arguments (``pgr_state_names``)."""
    return tuple(n for n in lib.pgr_state_names().decode().split(",") if n)


def load_kernel():
    """Compile (once per machine) and load the C kernel; None and a reason if that is impossible.

    :func:`pgr.library.native.load_library` builds, caches and checks it: the library lives in a per-user folder
    (0700, owner checked); its SHA-256 is recorded when it is built and checked, on the bytes that are
    then loaded, before every load: a truncated, replaced or planted library is rebuilt, never loaded. A
    library that still cannot be loaded leaves the NumPy engine, with a warning."""
    global _LIB, _LIB_ERROR
    if _LIB is not None or _LIB_ERROR:
        return _LIB
    lib, why, warning = load_library(
        "pgr.library.simulation", "batch.c", "pgr_batch", "the C kernel", _flags(), _LINK, declare_prototypes
    )
    if lib is None:
        _LIB_ERROR = why
        if warning:
            _warn(warning)
        return None
    _LIB = lib
    return lib


def kernel_available() -> tuple[bool, str]:
    """(True, path) when the C kernel is built and loaded here, else (False, the reason)."""
    lib = load_kernel()
    return (lib is not None, _LIB_ERROR or "loaded")


def kernel_error() -> str:
    """Why the kernel is not available (empty when it is)."""
    return _LIB_ERROR

"""The C kernel of the batch engine: its parameter block, and building, caching and loading it.

``batch.c`` (beside this module) is compiled on first use with the machine's C compiler (``cc``, or
``$CC``) with ``-O3 -march=native -ffast-math -fno-associative-math -fno-reciprocal-math -fopenmp``
and cached in ``$PGR_CACHE_DIR`` (default ``~/.cache/pgr``), keyed by the source, the flags, the
compiler and the CPU. It is linked without ``-ffast-math``: with it gcc adds ``crtfastmath.o``, which
would switch the whole Python process to flush-to-zero when the library is loaded. The kernel is the
one hand copy of the hybrid rules (:mod:`pgr.hybrid.rules`) and the law; tests pin it to the NumPy
engine.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import platform
import shutil
import subprocess
import tempfile
from importlib import resources
from pathlib import Path

import numpy as np

__all__ = ["Params", "load_kernel", "kernel_available", "kernel_error"]

_FLAGS = [
    "-O3",
    "-march=native",
    "-ffast-math",
    "-fno-associative-math",
    "-fno-reciprocal-math",
    "-fopenmp",
    "-fPIC",
]
#: linked WITHOUT -ffast-math (see the module docstring)
_LINK = ["-shared", "-fopenmp"]


class Params(ctypes.Structure):
    """The parameter block of ``batch.c`` (``pgr_params``)."""

    _fields_ = [
        ("n", ctypes.c_double),
        ("lam", ctypes.c_double),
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


def _cache_dir() -> Path:
    d = os.environ.get("PGR_CACHE_DIR")
    return Path(d) if d else Path.home() / ".cache" / "pgr"


def load_kernel():
    """Compile (once per machine) and load the C kernel; None and a reason if that is impossible."""
    global _LIB, _LIB_ERROR
    if _LIB is not None or _LIB_ERROR:
        return _LIB
    try:
        src = (resources.files("pgr.batch") / "batch.c").read_bytes()
    except OSError as exc:
        _LIB_ERROR = f"the kernel source is missing from the installed package ({exc})"
        return None
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if not cc:
        _LIB_ERROR = "no C compiler (cc) found"
        return None
    try:
        ver = subprocess.run([cc, "--version"], capture_output=True, text=True, timeout=30).stdout.splitlines()[:1]
    except (OSError, subprocess.SubprocessError) as exc:
        _LIB_ERROR = f"cannot run the C compiler {cc}: {exc}"
        return None
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            flags = next((ln for ln in fh if ln.startswith("flags")), "")
        cpu += hashlib.sha1(flags.encode()).hexdigest()[:8]
    except OSError:
        pass
    key = hashlib.sha256(src + " ".join(_FLAGS + _LINK).encode() + "".join(ver).encode() + cpu.encode()).hexdigest()[
        :16
    ]
    so = _cache_dir() / f"pgr_batch_{key}.so"
    if not so.exists():
        try:
            so.parent.mkdir(parents=True, exist_ok=True)
            with tempfile.TemporaryDirectory() as td:
                c_file = Path(td) / "batch.c"
                c_file.write_bytes(src)
                tmp_so = Path(td) / "batch.so"
                obj = Path(td) / "batch.o"
                r = subprocess.run(
                    [cc, *_FLAGS, "-c", str(c_file), "-o", str(obj)], capture_output=True, text=True, timeout=120
                )
                if r.returncode == 0:
                    for libs in (["-lmvec", "-lm"], ["-lm"]):  # libmvec is glibc's; elsewhere plain libm
                        r = subprocess.run(
                            [cc, *_LINK, str(obj), "-o", str(tmp_so), *libs],
                            capture_output=True,
                            text=True,
                            timeout=120,
                        )
                        if r.returncode == 0:
                            break
                if r.returncode != 0:
                    _LIB_ERROR = f"the C kernel did not compile: {r.stderr.strip().splitlines()[-1:]}"
                    return None
                shutil.move(str(tmp_so), so)
        except (OSError, subprocess.SubprocessError) as exc:
            _LIB_ERROR = f"cannot build the C kernel: {exc}"
            return None
    try:
        lib = ctypes.CDLL(str(so))
    except OSError as exc:
        _LIB_ERROR = f"cannot load the C kernel: {exc}"
        return None
    dp = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
    lib.pgr_batch_chunk.argtypes = [
        ctypes.c_long,
        ctypes.POINTER(Params),
        ctypes.c_int32,
        ctypes.c_int32,
        *([dp] * 14),
    ]
    lib.pgr_batch_chunk.restype = None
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
    _LIB = lib
    return lib


def kernel_available() -> tuple[bool, str]:
    """(True, path) when the C kernel is built and loaded here, else (False, the reason)."""
    lib = load_kernel()
    return (lib is not None, _LIB_ERROR or "loaded")


def kernel_error() -> str:
    """Why the kernel is not available (empty when it is)."""
    return _LIB_ERROR

"""The C kernel of the batch engine: its parameter block, and building, caching and loading it.

``batch.c`` (beside this module) is compiled on first use with the machine's C compiler (``cc``, or
``$CC``) with ``-O3 -march=native -ffast-math -fno-associative-math -fno-reciprocal-math -fopenmp``
(and ``-mprefer-vector-width=512`` on x86-64; ``-DPGR_NO_EXPLICIT`` with ``PGR_KERNEL_PORTABLE=1``, the
portable build of ``batch.c`` on any machine) and cached in a per-user folder,
``$PGR_CACHE_DIR/kernels-UID`` (default ``~/.cache/pgr``), created 0700 and checked to be the
user's, keyed by the source, the flags, the compiler and the CPU. The library is written atomically
(built beside its name, renamed in) with its SHA-256 recorded, and the hash is checked on the very
bytes loaded before every load: a truncated, replaced or planted file is rebuilt, never loaded; a
library that still cannot be loaded leaves the NumPy engine, with a warning.

It is linked without ``-ffast-math``: with it gcc adds ``crtfastmath.o``, which would switch the
whole Python process to flush-to-zero when the library is loaded. The kernel is the one hand copy of
the hybrid rules (:mod:`pgr.hybrid.rules`) and the law; tests pin it to the NumPy engine.
"""

from __future__ import annotations

import contextlib
import ctypes
import hashlib
import hmac
import os
import platform
import shutil
import stat
import subprocess
import sys
import tempfile
from importlib import resources
from pathlib import Path

import numpy as np

__all__ = ["Params", "declare_prototypes", "load_kernel", "kernel_available", "kernel_error"]

_FLAGS = [
    "-O3",
    "-march=native",
    "-ffast-math",
    "-fno-associative-math",
    "-fno-reciprocal-math",
    "-fopenmp",
    "-fPIC",
]
# x86: gcc prefers 256-bit vectors even where the CPU has AVX-512; the kernel's loop runs about 1.5 times
# faster in 512-bit vectors (libmvec's AVX-512 sin and atan), measured in BENCHMARKS.md. The option is
# x86-only (ignored by the CPUs without AVX-512).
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
_WARNED = False


def _cache_dir() -> Path:
    """The per-user kernel folder: ``$PGR_CACHE_DIR`` (default ``$XDG_CACHE_HOME/pgr`` or
    ``~/.cache/pgr``) / ``kernels-UID``."""
    d = os.environ.get("PGR_CACHE_DIR")
    if d:
        base = Path(d)
    else:
        xdg = os.environ.get("XDG_CACHE_HOME")
        base = (Path(xdg) if xdg else Path.home() / ".cache") / "pgr"
    uid = os.getuid() if hasattr(os, "getuid") else None
    return base / (f"kernels-{uid}" if uid is not None else "kernels")


def _private_dir() -> Path:
    """The kernel folder, created 0700, checked to be a real folder of this user that nobody else can
    write (a folder of ours with a looser mode is tightened); :class:`OSError` otherwise."""
    d = _cache_dir()
    d.parent.mkdir(parents=True, exist_ok=True)
    try:
        os.mkdir(d, 0o700)
    except FileExistsError:
        pass
    st = os.lstat(d)
    if not stat.S_ISDIR(st.st_mode):
        raise OSError(f"{d} is not a folder (a link or a file)")
    if hasattr(os, "getuid"):
        if st.st_uid != os.getuid():
            raise OSError(f"{d} belongs to another user (uid {st.st_uid})")
        if st.st_mode & 0o077:
            os.chmod(d, 0o700)
    return d


def _sha256_of_fd(fd: int) -> str:
    h = hashlib.sha256()
    while chunk := os.read(fd, 1 << 20):
        h.update(chunk)
    return h.hexdigest()


def _write_atomically(path: Path, data: bytes) -> None:
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def _open_verified(so: Path) -> int | None:
    """A file descriptor of ``so`` when it is a regular file of this user whose bytes have the SHA-256
    recorded beside it when it was built (``NAME.sha256``); ``None`` otherwise (missing, truncated,
    replaced). The descriptor is what is loaded, so the bytes checked are the bytes mapped."""
    try:
        expected = so.with_name(so.name + ".sha256").read_text(encoding="ascii").split()[0]
        fd = os.open(so, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0))
    except (OSError, IndexError, UnicodeError):
        return None
    try:
        st = os.fstat(fd)
        ok = stat.S_ISREG(st.st_mode) and (not hasattr(os, "getuid") or st.st_uid == os.getuid())
        if ok and hmac.compare_digest(_sha256_of_fd(fd), expected):
            os.lseek(fd, 0, os.SEEK_SET)
            return fd
    except OSError:
        pass
    os.close(fd)
    return None


def _build(cc: str, src: bytes, so: Path) -> str:
    """Compile ``src`` into ``so`` (in a staging folder beside it, moved in by a rename) and record its
    SHA-256; the reason on failure, empty on success."""
    with tempfile.TemporaryDirectory(dir=so.parent, prefix=".build-") as td:
        c_file = Path(td) / "batch.c"
        c_file.write_bytes(src)
        tmp_so = Path(td) / "batch.so"
        obj = Path(td) / "batch.o"
        r = subprocess.run(
            [cc, *_flags(), "-c", str(c_file), "-o", str(obj)], capture_output=True, text=True, timeout=120
        )
        if r.returncode == 0:
            for libs in (["-lmvec", "-lm"], ["-lm"]):  # libmvec is glibc's; elsewhere plain libm
                r = subprocess.run(
                    [cc, *_LINK, str(obj), "-o", str(tmp_so), *libs], capture_output=True, text=True, timeout=120
                )
                if r.returncode == 0:
                    break
        if r.returncode != 0:
            return f"the C kernel did not compile: {r.stderr.strip().splitlines()[-1:]}"
        digest = hashlib.sha256(tmp_so.read_bytes()).hexdigest()
        os.chmod(tmp_so, 0o700)
        _write_atomically(so.with_name(so.name + ".sha256"), f"{digest}  {so.name}\n".encode())
        os.replace(tmp_so, so)
    return ""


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


def load_kernel():
    """Compile (once per machine) and load the C kernel; None and a reason if that is impossible.

    The library lives in a per-user folder (0700, owner checked); its SHA-256 is recorded when it is
    built and checked, on the bytes that are then loaded, before every load: a truncated, replaced or
    planted library is rebuilt, never loaded. A library that still cannot be loaded leaves the NumPy
    engine, with a warning."""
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
    key = hashlib.sha256(src + " ".join(_flags() + _LINK).encode() + "".join(ver).encode() + cpu.encode()).hexdigest()
    try:
        so = _private_dir() / f"pgr_batch_{key[:32]}.so"
    except OSError as exc:
        _LIB_ERROR = f"the kernel cache cannot be trusted: {exc}"
        _warn(_LIB_ERROR)
        return None
    fd = _open_verified(so)
    if fd is None:  # not built yet, or not the library that was built: (re)build it
        try:
            why = _build(cc, src, so)
        except (OSError, subprocess.SubprocessError) as exc:
            why = f"cannot build the C kernel: {exc}"
        if why:
            _LIB_ERROR = why
            return None
        fd = _open_verified(so)
        if fd is None:
            _LIB_ERROR = f"the C kernel {so} changed after it was built"
            _warn(_LIB_ERROR)
            return None
    try:
        proc_fd = f"/proc/self/fd/{fd}"
        lib = ctypes.CDLL(proc_fd if os.path.exists(proc_fd) else str(so))
        declare_prototypes(lib)
    except (OSError, AttributeError) as exc:
        # OSError: not loadable; AttributeError: a library without one of batch.c's functions is not a build of it
        what = "cannot load the C kernel" if isinstance(exc, OSError) else "the C kernel lacks a function of batch.c"
        _LIB_ERROR = f"{what}: {exc}"
        _warn(_LIB_ERROR + " (it will be rebuilt next time)")
        for f in (so, so.with_name(so.name + ".sha256")):
            with contextlib.suppress(OSError):
                f.unlink()
        return None
    finally:
        os.close(fd)
    _LIB = lib
    return lib


def kernel_available() -> tuple[bool, str]:
    """(True, path) when the C kernel is built and loaded here, else (False, the reason)."""
    lib = load_kernel()
    return (lib is not None, _LIB_ERROR or "loaded")


def kernel_error() -> str:
    """Why the kernel is not available (empty when it is)."""
    return _LIB_ERROR

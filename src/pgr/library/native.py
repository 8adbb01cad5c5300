"""Building, caching and loading a C source of the package: the one place that does it.

A C source shipped beside a module (the batch engine's ``batch.c``, the filter's ``ekf.c``) is compiled
on first use with the machine's C compiler (``cc``, or ``$CC``) and cached in a per-user folder,
``$PGR_CACHE_DIR/kernels-UID`` (default ``~/.cache/pgr``), created 0700 and checked to be the user's,
under a name keyed by the source, the flags, the compiler and the CPU. The library is written
atomically (built in a staging folder beside its name, renamed in) with its SHA-256 recorded, and the
hash is checked on the very bytes loaded before every load: a truncated, replaced or planted file is
rebuilt, never loaded. :func:`load_library` returns the library, or ``None`` and the reason; the
caller decides what runs instead (each C source has a NumPy twin that tests pin it to).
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
import tempfile
from collections.abc import Callable, Sequence
from importlib import resources
from pathlib import Path

__all__ = ["cache_dir", "load_library"]


def cache_dir() -> Path:
    """The per-user library folder: ``$PGR_CACHE_DIR`` (default ``$XDG_CACHE_HOME/pgr`` or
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
    """The library folder, created 0700, checked to be a real folder of this user that nobody else can
    write (a folder of ours with a looser mode is tightened); :class:`OSError` otherwise."""
    d = cache_dir()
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


def _build(cc: str, name: str, label: str, src: bytes, flags: Sequence[str], link: Sequence[str], so: Path) -> str:
    """Compile ``src`` into ``so`` (in a staging folder beside it, moved in by a rename) and record its
    SHA-256; the reason on failure, empty on success."""
    with tempfile.TemporaryDirectory(dir=so.parent, prefix=".build-") as td:
        c_file = Path(td) / name
        c_file.write_bytes(src)
        tmp_so = Path(td) / "lib.so"
        obj = Path(td) / "lib.o"
        r = subprocess.run([cc, *flags, "-c", str(c_file), "-o", str(obj)], capture_output=True, text=True, timeout=120)
        if r.returncode == 0:
            for libs in (["-lmvec", "-lm"], ["-lm"]):  # libmvec is glibc's; elsewhere plain libm
                r = subprocess.run(
                    [cc, *link, str(obj), "-o", str(tmp_so), *libs], capture_output=True, text=True, timeout=120
                )
                if r.returncode == 0:
                    break
        if r.returncode != 0:
            return f"{label} did not compile: {r.stderr.strip().splitlines()[-1:]}"
        digest = hashlib.sha256(tmp_so.read_bytes()).hexdigest()
        os.chmod(tmp_so, 0o700)
        _write_atomically(so.with_name(so.name + ".sha256"), f"{digest}  {so.name}\n".encode())
        os.replace(tmp_so, so)
    return ""


def load_library(
    package: str,
    name: str,
    stem: str,
    label: str,
    flags: Sequence[str],
    link: Sequence[str],
    declare: Callable[[ctypes.CDLL], None],
) -> tuple[ctypes.CDLL | None, str, str]:
    """Compile (once per machine) and load the C source ``name`` of ``package`` as ``STEM_KEY.so``;
    ``label`` names it in the reasons (``"the C kernel"``).

    Returns ``(library, "", "")``, or ``(None, reason, warning)``: the warning is the line the user should
    read where something was wrong (an untrustworthy cache, a library that changed after it was built or
    cannot be loaded), empty where the machine simply cannot build it (no compiler, the source missing,
    a compile error). ``declare(lib)`` sets the functions' signatures; an
    ``AttributeError`` from it (a function missing) counts as a library that cannot be loaded, which is
    then removed so that the next process rebuilds it."""
    try:
        src = (resources.files(package) / name).read_bytes()
    except OSError as exc:
        return None, f"the source of {label} is missing from the installed package ({exc})", ""
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if not cc:
        return None, "no C compiler (cc) found", ""
    try:
        ver = subprocess.run([cc, "--version"], capture_output=True, text=True, timeout=30).stdout.splitlines()[:1]
    except (OSError, subprocess.SubprocessError) as exc:
        return None, f"cannot run the C compiler {cc}: {exc}", ""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            cpu_flags = next((ln for ln in fh if ln.startswith("flags")), "")
        cpu += hashlib.sha1(cpu_flags.encode()).hexdigest()[:8]
    except OSError:
        pass
    key = hashlib.sha256(src + " ".join([*flags, *link]).encode() + "".join(ver).encode() + cpu.encode()).hexdigest()
    try:
        so = _private_dir() / f"{stem}_{key[:32]}.so"
    except OSError as exc:
        why = f"the kernel cache cannot be trusted: {exc}"
        return None, why, why
    fd = _open_verified(so)
    if fd is None:  # not built yet, or not the library that was built: (re)build it
        try:
            why = _build(cc, name, label, src, flags, link, so)
        except (OSError, subprocess.SubprocessError) as exc:
            why = f"cannot build {label}: {exc}"
        if why:
            return None, why, ""
        fd = _open_verified(so)
        if fd is None:
            why = f"{label} {so} changed after it was built"
            return None, why, why
    try:
        proc_fd = f"/proc/self/fd/{fd}"
        lib = ctypes.CDLL(proc_fd if os.path.exists(proc_fd) else str(so))
        declare(lib)
    except (OSError, AttributeError) as exc:
        os.close(fd)
        # OSError: not loadable; AttributeError: a library without one of the source's functions is not a build of it
        what = f"cannot load {label}" if isinstance(exc, OSError) else f"{label} lacks a function of {name}"
        for f in (so, so.with_name(so.name + ".sha256")):
            with contextlib.suppress(OSError):
                f.unlink()
        why = f"{what}: {exc}"
        return None, why, why + " (it will be rebuilt next time)"
    # The descriptor stays open while the process lives: the dynamic loader knows a library by the name it was
    # opened under, and a later dlopen of the same name returns the library already loaded. Closed, the number
    # would be reused by the next library's descriptor, whose "/proc/self/fd/N" would then load this one (the
    # batch kernel and the filter's each fell back to Python when loaded second).
    _LOADED_FDS.append(fd)
    return lib, "", ""


#: the descriptors of the libraries loaded (see load_library)
_LOADED_FDS: list[int] = []

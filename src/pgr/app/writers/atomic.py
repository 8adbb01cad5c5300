"""Atomic output folders: a command's results appear complete and alone, or not at all.

Every command that writes a folder does it through :func:`output_folder`::

    with output_folder(args.out) as out:   # checks --out and takes its lock before any work
        ...write into out...               # a new folder, beside --out, that nobody else sees
    # here --out is the new folder, complete; the previous one is gone

* ``--out`` is checked before any work: a file, a folder pgr did not write (not empty and without
  the :data:`MARKER` file), a folder that cannot be written, are refused with one line.
* A lock file beside ``--out`` (``.NAME.pgr-lock``, :func:`fcntl.flock`, released by the kernel if the
  process dies) makes a second concurrent writer to the same ``--out`` fail at once with a clear error.
* The command writes into a fresh folder inside a private staging folder beside ``--out``
  (``.NAME.pgr-tmp-XXXX/NAME``, same file system, so the moves are renames). On success the old
  ``--out`` is renamed aside, the new one renamed in, and the old one deleted; SIGINT and SIGTERM are
  held back during the two renames. On any failure (an error, an exception, a signal) the staging
  folder is removed and ``--out`` is left as it was.
* Leftovers of a process that was killed (SIGKILL, power loss) are tidied by the next writer under the
  lock: a staging folder is deleted; an old folder renamed aside whose replacement never arrived is
  put back.

:func:`output_file` does the same for a single file (temporary sibling, ``os.replace``).

This module imports nothing of pgr but the errors: the CLI can check ``--out`` before loading NumPy.
"""

from __future__ import annotations

import errno
import os
import secrets
import shutil
import signal
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from pgr.library.errors import OutputError

__all__ = ["MARKER", "LOCK_SUFFIX", "output_folder", "output_file", "signals_deferred"]

#: the file that marks a folder as written by pgr (a folder pgr may replace)
MARKER = ".pgr-output"
#: the lock file beside an output: ``.NAME`` + this
LOCK_SUFFIX = ".pgr-lock"
_TMP = ".pgr-tmp-"
_OLD = ".pgr-old-"


@contextmanager
def signals_deferred() -> Iterator[None]:
    """Hold SIGINT and SIGTERM back (they are delivered when the block ends): for the few system
    calls that must not be cut in two."""
    sigs = {signal.SIGINT, getattr(signal, "SIGTERM", signal.SIGINT)}
    if not hasattr(signal, "pthread_sigmask"):  # pragma: no cover (not POSIX)
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, sigs)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _why(exc: OSError) -> str:
    return exc.strerror or str(exc)


class _Lock:
    """An exclusive, non-blocking lock on ``path`` (created if needed, removed on release)."""

    def __init__(self, path: Path, target: Path) -> None:
        self.path = path
        self.fd: int | None = None
        busy = OutputError(
            f"{target}: another pgr command is writing this folder (lock {path}); "
            "wait for it to finish or choose another --out"
        )
        try:
            import fcntl
        except ImportError:  # pragma: no cover (not POSIX): an exclusive create
            try:
                self.fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_EXCL, 0o644)
            except FileExistsError:
                raise busy from None
            except OSError as exc:
                raise OutputError(f"{target}: cannot write beside it ({_why(exc)})") from None
            self._flock = None
            return
        self._flock = fcntl
        for _ in range(100):
            try:
                fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as exc:
                raise OutputError(f"{target}: cannot write beside it ({_why(exc)})") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                os.close(fd)
                raise busy from None
            try:  # the holder before us may have removed the file after we opened it: lock the file in place
                same = os.stat(path).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if same:
                self.fd = fd
                os.write(fd, f"{os.getpid()}\n".encode())
                return
            os.close(fd)
        raise busy  # pragma: no cover (the lock file kept changing under us)

    def release(self) -> None:
        if self.fd is None:
            return
        try:
            os.unlink(self.path)
        except OSError:
            pass
        if self._flock is not None:
            self._flock.flock(self.fd, self._flock.LOCK_UN)  # also for a forked child holding the fd
        os.close(self.fd)
        self.fd = None


def _target_of(out: str | Path) -> Path:
    p = Path(os.path.abspath(os.fspath(out)))
    if p.is_symlink() and p.is_dir():
        p = p.resolve()  # replace the folder the link points to, keep the link
    if p.name in ("", ".", ".."):
        raise OutputError(f"{out}: not a folder name pgr can replace")
    return p


def _check_target(target: Path, replace: bool) -> None:
    """Refuse, before any work, an output that cannot or must not be replaced."""
    if not (target.exists() or target.is_symlink()):
        return
    if not target.is_dir():
        raise OutputError(f"{target}: exists and is not a folder")
    if not replace:
        raise OutputError(f"{target}: exists; pgr writes a new folder here (remove it or choose another)")
    try:
        entries = os.listdir(target)
    except OSError as exc:
        raise OutputError(f"{target}: cannot read the folder ({_why(exc)})") from None
    if entries and MARKER not in entries:
        raise OutputError(
            f"{target}: exists, is not empty and was not written by pgr (no {MARKER} file); pgr replaces the "
            "whole folder, so choose a new or empty one"
        )
    if not os.access(target, os.W_OK | os.X_OK):
        raise OutputError(f"{target}: the folder is not writable")


def _tidy(parent: Path, name: str, target: Path) -> None:
    """Under the lock: remove staging folders of dead writers, put back an old result whose
    replacement never arrived."""
    try:
        entries = sorted(os.listdir(parent))
    except OSError:
        return
    for e in entries:
        p = parent / e
        if e.startswith(f".{name}{_OLD}"):
            if (p / name).is_dir() and not (target.exists() or target.is_symlink()):
                os.rename(p / name, target)
            shutil.rmtree(p, ignore_errors=True)
        elif e.startswith(f".{name}{_TMP}"):
            shutil.rmtree(p, ignore_errors=True)


def _write_error(exc: OSError, staging: Path, target: Path) -> OutputError | None:
    """An :class:`OutputError` for an error of writing the output, ``None`` for any other OSError."""
    fn = os.fspath(exc.filename) if exc.filename is not None else ""
    inside = bool(fn) and os.path.abspath(fn).startswith(os.fspath(staging) + os.sep)
    if inside or exc.errno in (errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EFBIG):
        return OutputError(f"{target}: cannot write the output ({_why(exc)}); the previous result is kept")
    return None


@contextmanager
def output_folder(out: str | Path, *, replace: bool = True, create: bool = True) -> Iterator[Path]:
    """A new folder to write into, moved to ``out`` when the block ends without an exception.

    ``replace``: an existing ``out`` written by pgr (or empty) is replaced; ``False`` refuses any
    existing ``out``. ``create``: the yielded folder exists; ``False`` yields a path that does not
    exist yet, for a writer that creates its own folder (a ROS 2 bag). Raises :class:`OutputError`
    (one line) when ``out`` cannot be written, before the block runs."""
    target = _target_of(out)
    _check_target(target, replace)
    parent, name = target.parent, target.name
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"{target}: cannot create the folder ({_why(exc)})") from None
    lock = _Lock(parent / f".{name}{LOCK_SUFFIX}", target)
    staging: Path | None = None
    try:
        _tidy(parent, name, target)
        _check_target(target, replace)  # again, under the lock
        try:
            with signals_deferred():
                staging = Path(tempfile.mkdtemp(prefix=f".{name}{_TMP}", dir=parent))
            work = staging / name
            if create:
                work.mkdir()
                if replace:
                    (work / MARKER).write_text("written by pgr; pgr may replace this folder\n", encoding="utf-8")
        except OSError as exc:
            raise OutputError(f"{target}: cannot write beside it in {parent} ({_why(exc)})") from None
        try:
            yield work
        except OSError as exc:
            err = _write_error(exc, staging, target)
            if err is None:
                raise
            raise err from None
        if not (work.is_dir() or work.is_file()):
            raise OutputError(f"{target}: the command wrote nothing; the previous result is kept")
        aside = None
        try:
            with signals_deferred():
                if target.exists() or target.is_symlink():
                    if not replace:
                        raise OutputError(f"{target}: appeared while the command ran; the new result is discarded")
                    aside = Path(tempfile.mkdtemp(prefix=f".{name}{_OLD}", dir=parent))
                    os.rename(target, aside / name)  # old out aside ...
                os.rename(work, target)  # ... new out in
        except OSError as exc:
            if aside is not None and not target.exists() and (aside / name).exists():
                os.rename(aside / name, target)
            raise OutputError(f"{target}: cannot move the new result into place ({_why(exc)})") from None
        if aside is not None:
            with signals_deferred():  # a signal inside rmtree could leave its file descriptors broken
                shutil.rmtree(aside, ignore_errors=True)
    finally:
        if staging is not None:
            with signals_deferred():
                shutil.rmtree(staging, ignore_errors=True)
        lock.release()


@contextmanager
def output_file(out: str | Path) -> Iterator[Path]:
    """A temporary path beside ``out``, renamed to ``out`` when the block ends without an exception
    (removed otherwise): a reader never sees a partial file."""
    target = Path(os.path.abspath(os.fspath(out)))
    if target.is_dir():
        raise OutputError(f"{target}: is a folder")
    tmp_path = target.with_name(f".{target.name}{_TMP}{secrets.token_hex(6)}")
    try:
        os.close(os.open(tmp_path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))  # the umask's mode, as a plain open
    except OSError as exc:
        raise OutputError(f"{target}: cannot write beside it ({_why(exc)})") from None
    try:
        yield tmp_path
        with signals_deferred():
            os.replace(tmp_path, target)
    except OSError as exc:
        raise OutputError(f"{target}: cannot write the file ({_why(exc)})") from None
    finally:
        if tmp_path.exists():
            tmp_path.unlink()

"""The ``pgr`` command line: :func:`main` and :func:`build_parser`.

Each command lives in its own module (``run``, ``scenarios``, ``analyze``, ``atlas``, ``bench``,
``slam``, ``mission``, ``export``, ``reproduce``), which adds its subparser with ``register`` and
imports what it needs (matplotlib, scipy, dask) only when the command runs. ``_common`` holds the
parser class and the helpers the commands share.

Every error caused by bad input ends the command with exit code 2 and one line on stderr
(``pgr: error: ...``); no traceback. SIGINT ends it with exit code 130 (``pgr: interrupted``), SIGTERM
with 143 (``pgr: terminated``); an output folder being written is then discarded and the previous
result kept (:func:`pgr.app.writers.atomic.output_folder`). A signal that arrives once the new folder is being
moved into place (the renames hold it back) or after that ends the command the same way, with the new
result complete in place: either way ``--out`` holds the old result or the new one, never a part.
"""

from __future__ import annotations

import argparse
import contextlib
import signal
import sys
import threading

from pgr.app.cli import analyze, atlas, bench, compare, export, mission, reproduce, run, scenarios, slam
from pgr.app.cli._common import _Parser
from pgr.library.errors import PgrError

__all__ = ["main", "Terminated", "version"]


class Terminated(BaseException):
    """SIGTERM, raised in the main thread as SIGINT raises :class:`KeyboardInterrupt`: the ``finally``
    blocks run (an output folder being written is discarded) and :func:`main` returns 143."""


def _on_sigterm(signum: int, frame: object) -> None:
    raise Terminated()


# in the order of ``pgr --help``
_COMMANDS = (run, scenarios, analyze, atlas, compare, bench, slam, mission, export, reproduce)


def version() -> str:
    """The installed distribution's version (``importlib.metadata``), else ``pgr.__version__`` (a
    source tree on ``PYTHONPATH``)."""
    from importlib.metadata import PackageNotFoundError
    from importlib.metadata import version as dist_version

    from pgr.library.errors import DISTRIBUTION

    try:
        return dist_version(DISTRIBUTION)
    except PackageNotFoundError:
        from pgr.library import __version__

        return __version__


def build_parser() -> argparse.ArgumentParser:
    """The ``pgr`` parser with every command; each parsed command carries its handler as ``func``."""
    p = _Parser(
        prog="pgr",
        description=(
            "Path-generating Regulator (PGR) controllers for nonholonomic mobile robots: "
            "run scenarios, analyse them and reproduce the studies of Dai (2015)."
        ),
    )
    p.add_argument("--version", action="version", version=f"pgr {version()}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for command in _COMMANDS:
        command.register(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    """Run ``pgr`` with ``argv`` (default: the process's arguments); returns the exit code."""
    handlers = None
    if threading.current_thread() is threading.main_thread():
        handlers = (
            signal.signal(signal.SIGTERM, _on_sigterm),
            signal.signal(signal.SIGINT, signal.default_int_handler),
        )
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        if not getattr(args, "func", None):
            parser.error("a command is required")
        return int(args.func(args) or 0)
    except PgrError as exc:
        msg = str(exc).replace("\n", " ")
        sys.stderr.write(f"pgr: error: {msg}\n")
        return 2
    except BrokenPipeError:  # the reader of stdout left (pgr scenarios schema | head): no traceback
        import os

        with contextlib.suppress(OSError, ValueError):
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # the final flush goes nowhere
        return 141
    except KeyboardInterrupt:
        sys.stderr.write("pgr: interrupted\n")
        return 130
    except Terminated:
        sys.stderr.write("pgr: terminated\n")
        return 143
    finally:
        if handlers is not None:
            signal.signal(signal.SIGTERM, handlers[0])
            signal.signal(signal.SIGINT, handlers[1])


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

"""Exceptions raised by pgr for bad input.

Every error that a user can cause (a bad parameter, a bad scenario file, a bad CLI argument) is a
:class:`PgrError`; the CLI turns it into one line on stderr and exit code 2.
"""

from __future__ import annotations

__all__ = [
    "PgrError",
    "ParameterError",
    "ScenarioError",
    "OutputError",
    "MissingExtra",
    "require_extra",
    "DISTRIBUTION",
]

#: the name of pgr's distribution on the package index (the import name and the command are ``pgr``)
DISTRIBUTION = "pgr-regulator"


class PgrError(Exception):
    """Base class of every error caused by bad input."""


class ParameterError(PgrError, ValueError):
    """A parameter value is out of its allowed range or of the wrong type.

    The message names the parameter, the value and the allowed range.
    """

    def __init__(self, name: str, value: object, allowed: str, reason: str | None = None) -> None:
        self.name = name
        self.value = value
        self.allowed = allowed
        self.reason = reason
        if reason is None:
            super().__init__(f"{name} = {value!r} is not allowed (allowed: {allowed})")
        else:
            super().__init__(f"{name} = {value!r}: {reason}")


class ScenarioError(PgrError):
    """A scenario file cannot be read or does not describe a valid run."""

    def __init__(self, path: str, message: str) -> None:
        self.path = path
        super().__init__(f"{path}: {message}")


class OutputError(PgrError):
    """An output (``--out``) cannot be written: it is a file, a folder pgr did not write, not
    writable, locked by another pgr command, or the disk is full. The previous result is kept."""


class MissingExtra(PgrError):
    """A command needs an optional dependency (an extra of :data:`DISTRIBUTION`) that is not installed."""

    def __init__(self, what: str, extra: str, module: str) -> None:
        self.what, self.extra, self.module = what, extra, module
        super().__init__(f"{what} needs the '{extra}' extra: pip install '{DISTRIBUTION}[{extra}]'")


def require_extra(module: str, extra: str, what: str):
    """Import ``module`` (of the extra ``extra``) for ``what`` (a command, e.g. ``"pgr export"``), or
    raise :class:`MissingExtra`, which says in one line which extra to install."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        raise MissingExtra(what, extra, module) from None

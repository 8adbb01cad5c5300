"""What a study of the report returns: its Markdown text and its rows of the dissertation-versus-pgr table.

A chapter's :class:`Section` joins its studies (:func:`section`); :func:`table` is the comparison table.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field

__all__ = ["Row", "Section", "Study", "section", "table"]


@dataclass
class Row:
    """One line of the comparison table: a number of the dissertation beside ours."""

    quantity: str
    paper: str
    ours: str
    deviation: str
    verdict: str = ""


@dataclass
class Section:
    title: str
    body: str
    rows: list[Row] = field(default_factory=list)
    seconds: float = 0.0


@dataclass
class Study:
    """One study of a chapter: its Markdown text and its rows of the comparison table (a study
    function has written its figures before it returns one)."""

    text: str
    rows: list[Row] = field(default_factory=list)

    @classmethod
    def of(cls, lines: list[str], rows: list[Row] | None = None) -> Study:
        """A study from its Markdown lines."""
        return cls("\n".join(lines), list(rows or []))


def section(title: str, studies: Iterable[Study | None]) -> Section:
    """A chapter's section: the studies' texts one after another and their rows in the same order;
    ``None`` stands for a study that does not apply (e.g. a dataset that is not there)."""
    done = [s for s in studies if s is not None]
    return Section(title, "\n".join(s.text for s in done), [r for s in done for r in s.rows])


def table(rows: list[Row]) -> str:
    out = ["| quantity | dissertation | pgr | deviation | verdict |", "|---|---|---|---|---|"]
    for r in rows:
        out.append(f"| {r.quantity} | {r.paper} | {r.ours} | {r.deviation} | {r.verdict} |")
    return "\n".join(out)

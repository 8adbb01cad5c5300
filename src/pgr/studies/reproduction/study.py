"""What a study of the reproduction returns, and what it asks of the app that runs it.

A study is one function of a chapter module; it computes its numbers and returns a :class:`Study`: its
Markdown text, its rows of the dissertation-versus-pgr table (:class:`Row`), the figures it shows
(:class:`Figure`: the file, the name of a plotting function, its arguments) and the run outputs it keeps
(:class:`Output`). A study draws and writes nothing itself: the app draws the figures through its registry
of named figure functions (:mod:`pgr.app.plotting.registry`) and writes the outputs, so the data of every
figure stays reachable (an interactive report can draw the same specs its own way).

What a study needs from the app tier (a shipped scenario parsed, a scenario run, the example mission and its
summary) comes in through a :class:`Context` the app passes down: the study calls its methods and imports
nothing of the app. A chapter's :class:`Section` joins its studies (:func:`section`); :func:`table` is the
comparison table.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

if TYPE_CHECKING:
    from pgr.library.simulation.result import ClosedLoopResult, SimulationResult
    from pgr.studies.mission import Mission

__all__ = ["Context", "Figure", "Output", "Row", "Section", "Study", "section", "table"]


@dataclass
class Row:
    """One line of the comparison table: a number of the dissertation beside ours."""

    quantity: str
    paper: str
    ours: str
    deviation: str
    verdict: str = ""


@dataclass(frozen=True)
class Figure:
    """A figure a study shows: ``file`` (relative to the report's folder, as the Markdown links it), the
    name ``plot`` of the figure function that draws it (a key of the app's registry) and that function's
    positional ``args`` and keyword ``options``."""

    file: str
    plot: str
    args: tuple = ()
    options: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Output:
    """Run outputs a study keeps beside the report: the ``folder`` (relative to the report's folder), the
    name ``write`` of the app's writer and its positional ``args``."""

    folder: str
    write: str
    args: tuple = ()


@dataclass
class Study:
    """One study of a chapter: its Markdown text, its rows of the comparison table, its figures and outputs."""

    text: str
    rows: list[Row] = field(default_factory=list)
    figures: list[Figure] = field(default_factory=list)
    outputs: list[Output] = field(default_factory=list)

    @classmethod
    def of(
        cls,
        lines: list[str],
        rows: Iterable[Row] = (),
        figures: Iterable[Figure] = (),
        outputs: Iterable[Output] = (),
    ) -> Study:
        """A study from its Markdown lines."""
        return cls("\n".join(lines), list(rows), list(figures), list(outputs))


@dataclass
class Section:
    """A chapter of the report: its title and its studies in order; ``seconds`` is set by whoever runs it."""

    title: str
    studies: list[Study] = field(default_factory=list)
    seconds: float = 0.0

    @property
    def body(self) -> str:
        """The studies' texts one after another."""
        return "\n".join(s.text for s in self.studies)

    @property
    def rows(self) -> list[Row]:
        return [r for s in self.studies for r in s.rows]

    @property
    def figures(self) -> list[Figure]:
        return [f for s in self.studies for f in s.figures]

    @property
    def outputs(self) -> list[Output]:
        return [o for s in self.studies for o in s.outputs]


def section(title: str, studies: Iterable[Study | None]) -> Section:
    """A chapter's section from its studies in order; ``None`` stands for a study that does not apply (e.g.
    a dataset that is not there)."""
    return Section(title, [s for s in studies if s is not None])


def table(rows: list[Row]) -> str:
    """The comparison table as Markdown."""
    out = ["| quantity | dissertation | pgr | deviation | verdict |", "|---|---|---|---|---|"]
    for r in rows:
        out.append(f"| {r.quantity} | {r.paper} | {r.ours} | {r.deviation} | {r.verdict} |")
    return "\n".join(out)


class Context(Protocol):
    """What a study asks of the app that runs it (the app's files and engines choice); the app passes an
    object with these methods (:class:`pgr.app.report.context.ReportContext`). ``data_dir`` is the folder
    of the real datasets the user named (``None``: the default places)."""

    data_dir: Path | str | None

    def scenario(self, name: str) -> Any:
        """The shipped scenario ``name`` (``pgr scenarios list``), parsed: its ``model``, ``gains``, ``start``,
        ``goal``, ``control_period``, ``termination``, ``estimation`` and ``controller()``."""
        ...

    def run_scenario(self, scenario: Any) -> SimulationResult:
        """The run of a parsed scenario by the engine it names."""
        ...

    def example_mission(self) -> str:
        """The TOML text of the example survey mission (``examples/landfill_survey.toml``)."""
        ...

    def mission(self, table: dict, source: str) -> Mission:
        """A mission parsed and checked from its TOML ``table`` (``source`` names it in messages)."""
        ...

    def mission_summary(self, mission: Mission, result: ClosedLoopResult, wall_seconds: float | None = None) -> dict:
        """The summary of a mission run (what ``pgr mission`` writes to ``summary.json``)."""
        ...

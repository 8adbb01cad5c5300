"""``pgr reproduce``: every study pgr implements, regenerated into one folder with one report.

The studies are data (:mod:`pgr.studies.reproduction`): each chapter's ``run(ctx, quick)`` returns a
:class:`~pgr.studies.reproduction.study.Section` whose studies carry their Markdown text, their rows of the
dissertation-versus-pgr table and specs of their figures and outputs. :func:`reproduce` runs the chapters in
the order of :data:`pgr.studies.reproduction.CHAPTERS` with the app's :class:`~.context.ReportContext`, draws
each figure through the registry of named figure functions (:func:`pgr.app.plotting.registry.draw`), writes
each output (:data:`OUTPUTS`) and assembles ``report.md`` (:func:`report_text`).
"""

from __future__ import annotations

import platform
import time
from collections.abc import Callable
from pathlib import Path

from pgr.app.report.context import ReportContext
from pgr.app.writers.outputs import ensure_out_dir
from pgr.app.writers.slam_outputs import write_slam_outputs
from pgr.library.errors import PgrError
from pgr.studies.reproduction.study import Section, Study, table

__all__ = ["OUTPUTS", "keep", "report_text", "reproduce"]

#: the writers a study's :class:`~pgr.studies.reproduction.study.Output` names: ``f(*args, folder)``
OUTPUTS: dict[str, Callable[..., object]] = {"slam_outputs": write_slam_outputs}


def keep(section: Section, out: Path) -> None:
    """Draw the figures of ``section`` and write its outputs into the report's folder ``out``."""
    from pgr.app.plotting.registry import draw

    for fig in section.figures:
        draw(fig.plot, out / fig.file, fig.args, fig.options)
    for o in section.outputs:
        if o.write not in OUTPUTS:
            raise PgrError(f"output {o.write!r}: no writer of that name (known: {', '.join(sorted(OUTPUTS))})")
        folder = out / o.folder
        folder.mkdir(parents=True, exist_ok=True)
        OUTPUTS[o.write](*o.args, folder)


def reproduce(
    out: str | Path, quick: bool = False, data_dir: str | Path | None = None, shown_as: str | Path | None = None
) -> Path:
    """Run every study into ``out``; return the path of ``report.md``. ``data_dir`` holds the real
    datasets (default: :func:`pgr.library.datasets.loaders.find_data_dir`); ``shown_as`` is the folder the
    report names (``out`` by default; the CLI writes into a staging folder that becomes ``shown_as``).
    A section's time is that of its studies and of drawing their figures."""
    from pgr.studies.reproduction import CHAPTERS

    outp = ensure_out_dir(out)
    (outp / "figures").mkdir(exist_ok=True)
    ctx = ReportContext(data_dir)
    sections: list[Section] = []
    for chapter in CHAPTERS:
        t0 = time.perf_counter()
        sec = chapter(ctx, quick)
        keep(sec, outp)
        # the text and rows stay for report.md; the figures' data go once drawn
        sections.append(Section(sec.title, [Study(sec.body, sec.rows)], time.perf_counter() - t0))
    path = outp / "report.md"
    path.write_text(report_text(sections, quick, shown_as or outp), encoding="utf-8")
    return path


def report_text(sections: list[Section], quick: bool, shown_as: str | Path) -> str:
    """``report.md``: the title, the machine, the table of every section's rows, then the sections with
    their times; ``shown_as`` is the folder the regenerate command names."""
    from pgr.library import __version__

    rows = [r for s in sections for r in s.rows]
    lines = [
        "# pgr reproduction report",
        "",
        "J. Dai, *The Extended Path-generating Regulator for Control of Nonholonomic Mobile "
        "Robots*, doctoral dissertation, Muroran Institute of Technology, 2015, reproduced by "
        f"pgr {__version__}" + (" (quick mode: smaller grids)" if quick else "") + ".",
        "",
        f"Machine: {platform.machine()}, Python {platform.python_version()}, "
        f"{platform.system()} {platform.release()}. Regenerate with `pgr reproduce {shown_as}`.",
        "",
        "## The dissertation's numbers beside ours",
        "",
        table(rows),
        "",
    ]
    for s in sections:
        lines += [f"## {s.title}", "", s.body.strip(), "", f"*({s.seconds:.1f} s)*", ""]
    return "\n".join(lines)

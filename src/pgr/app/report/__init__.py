"""``pgr reproduce``: every study pgr implements, regenerated into one folder with one report.

Each chapter module has ``run(out: Path, quick: bool) -> Section``; a section carries Markdown text,
its figures (already written into ``out``) and rows of the dissertation-versus-pgr table. ``run`` is
a table of contents: it calls one function per study of the dissertation, each of which writes its
figures and returns a :class:`Study` (its Markdown text and its rows), and joins them with
:func:`section`. This package sits at the edge with the CLI: it imports plotting, the numerics never
import it.

Sections, in the order of the report, and their modules:

* Chapter 2: ``ch2_origin``;
* Chapter 3: ``ch3_passages``;
* Chapters 4-5, the singular stop: ``ch5_car``;
* Chapters 5-6, gain switching and steering saturation: ``ch6_saturation`` (the entry point), with
  the studies of Chapter 5 in ``ch5_switching`` and conditions 1-4 in ``ch6_conditions``, on the car
  of ``saturated_car``;
* Section 6.3, EKF-SLAM: ``ch6_slam``;
* Section 1.1, the survey mission: ``ch1_mission``;
* Fig. 5.2 and Chapter 6 at scale: ``ch_atlas``;
* beyond the dissertation, reaching every goal (the complete strategy, the classical laws):
  ``beyond_every_goal``.
"""

from __future__ import annotations

import platform
import time
from pathlib import Path

from pgr.app.report.study import Row, Section, Study, section, table
from pgr.app.writers.outputs import ensure_out_dir

__all__ = ["Row", "Section", "Study", "reproduce", "section"]


def reproduce(
    out: str | Path, quick: bool = False, data_dir: str | Path | None = None, shown_as: str | Path | None = None
) -> Path:
    """Run every study into ``out``; return the path of ``report.md``. ``data_dir`` holds the real
    datasets (default: :func:`pgr.library.datasets.loaders.find_data_dir`); ``shown_as`` is the folder the
    report names (``out`` by default; the CLI writes into a staging folder that becomes ``shown_as``)."""
    from functools import partial

    from pgr.app.report import (
        beyond_every_goal,
        ch1_mission,
        ch2_origin,
        ch3_passages,
        ch5_car,
        ch6_saturation,
        ch6_slam,
        ch_atlas,
    )

    outp = ensure_out_dir(out)
    (outp / "figures").mkdir(exist_ok=True)
    sections: list[Section] = []
    studies = [m.run for m in (ch2_origin, ch3_passages, ch5_car, ch6_saturation)]
    studies += [partial(ch6_slam.run, data_dir=data_dir), ch1_mission.run, ch_atlas.run, beyond_every_goal.run]
    for study in studies:
        t0 = time.perf_counter()
        sec = study(outp, quick)
        sec.seconds = time.perf_counter() - t0
        sections.append(sec)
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
        f"{platform.system()} {platform.release()}. Regenerate with `pgr reproduce {shown_as or outp}`.",
        "",
        "## The dissertation's numbers beside ours",
        "",
        table(rows),
        "",
    ]
    for s in sections:
        lines += [f"## {s.title}", "", s.body.strip(), "", f"*({s.seconds:.1f} s)*", ""]
    path = outp / "report.md"
    path.write_text("\n".join(lines), encoding="utf-8")
    return path

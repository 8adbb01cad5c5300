"""The reproduction: every study of the dissertation pgr implements, one function per study, as data.

Each chapter module has ``run(ctx, quick) -> Section`` (:mod:`.study`): a table of contents that calls one
function per study of the dissertation, each of which computes its numbers and returns a
:class:`~.study.Study` (its Markdown text, its rows of the dissertation-versus-pgr table, its figures and
outputs as specs), and joins them into the chapter's section. ``quick`` asks for smaller grids. What a study
needs from the app (a shipped scenario or the example mission parsed, a scenario run, a mission's summary)
comes through ``ctx`` (:class:`~.study.Context`); the app (:mod:`pgr.app.report`) runs the chapters of
:data:`CHAPTERS`, draws the figures, writes the outputs and assembles ``report.md``.

Sections, in the order of the report, and their modules:

* Chapter 2: :mod:`.ch2_origin`;
* Chapter 3: :mod:`.ch3_passages`;
* Chapters 4-5, the singular stop: :mod:`.ch5_car`;
* Chapters 5-6, gain switching and steering saturation: :mod:`.ch6_saturation` (the entry point), with the
  studies of Chapter 5 in :mod:`.ch5_switching` and conditions 1-4 in :mod:`.ch6_conditions` (the lost
  initial poses recovered by :mod:`.initial_poses`), on the car of :mod:`.saturated_car`;
* Section 6.3, EKF-SLAM: :mod:`.ch6_slam`;
* Section 1.1, the survey mission: :mod:`.ch1_mission`;
* Fig. 5.2 and Chapter 6 at scale: :mod:`.ch_atlas`;
* beyond the dissertation, reaching every goal (the complete strategy, the classical laws):
  :mod:`.beyond_every_goal`.
"""

from __future__ import annotations

from collections.abc import Callable

from pgr.studies.reproduction import (
    beyond_every_goal,
    ch1_mission,
    ch2_origin,
    ch3_passages,
    ch5_car,
    ch6_saturation,
    ch6_slam,
    ch_atlas,
)
from pgr.studies.reproduction.study import Context, Section

__all__ = ["CHAPTERS"]

#: the chapters' ``run`` in the order of the report
CHAPTERS: tuple[Callable[[Context, bool], Section], ...] = (
    ch2_origin.run,
    ch3_passages.run,
    ch5_car.run,
    ch6_saturation.run,
    ch6_slam.run,
    ch1_mission.run,
    ch_atlas.run,
    beyond_every_goal.run,
)

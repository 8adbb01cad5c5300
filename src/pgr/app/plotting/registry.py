"""The figure functions by name: what a study's figure spec (:class:`pgr.studies.reproduction.study.Figure`)
names, and :func:`draw`, which draws one into its file.

:data:`FIGURES` maps a name to a function that returns a ``matplotlib.figure.Figure`` (saved as a PNG by
:func:`pgr.app.plotting.trajectory.save`); :data:`FILE_FIGURES` maps a name to a function that writes its own
file, given as the keyword ``path`` (an animation). The names say what the figure shows;
each function's docstring gives its arguments.
"""

from __future__ import annotations

import difflib
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from pgr.app.plotting.analysis import ftheta_figure, regions_figure, restart_figure, surfaces_figure
from pgr.app.plotting.atlas import comparison_figure, fraction_vs_heading, outcome_maps
from pgr.app.plotting.compare import compare_distributions_figure, compare_success_figure
from pgr.app.plotting.estimation import circle_features_figure, closed_loop_starts_figure, nees_figure
from pgr.app.plotting.mission import mission_animation, mission_approaches, mission_figure
from pgr.app.plotting.passage import passage_figure
from pgr.app.plotting.slam import closed_loop_figure, slam_run_figure
from pgr.app.plotting.switching import (
    condition_restarts_figure,
    extended_switching_figure,
    restart_agreement_figure,
    starts_figure,
)
from pgr.app.plotting.trajectory import multi_trajectory_figure, save, trajectory_figure
from pgr.library.errors import PgrError

__all__ = ["FIGURES", "FILE_FIGURES", "draw"]


def _mission_animation(mission, result, *, path: Path, **options) -> None:
    """A GIF of the mission (:func:`pgr.app.plotting.mission.mission_animation`)."""
    mission_animation(mission, result, path, **options)


#: name -> a function returning a figure
FIGURES: dict[str, Callable[..., Any]] = {
    # runs of one robot (Chapters 2-5)
    "trajectory": trajectory_figure,
    "trajectories": multi_trajectory_figure,
    "passage": passage_figure,
    # the singular-point analysis (Chapters 5-6)
    "singular_surfaces": surfaces_figure,
    "f_theta": ftheta_figure,
    "regions": regions_figure,
    "restart": restart_figure,
    # gain switching (Chapters 5-6)
    "starts_outside_d1_d2": starts_figure,
    "condition_restarts": condition_restarts_figure,
    "restart_agreement": restart_agreement_figure,
    "extended_switching": extended_switching_figure,
    # estimation (Section 6.3)
    "closed_loop": closed_loop_figure,
    "closed_loop_starts": closed_loop_starts_figure,
    "circle_features": circle_features_figure,
    "nees": nees_figure,
    "slam": slam_run_figure,
    # the survey mission (Section 1.1)
    "mission": mission_figure,
    "mission_approaches": mission_approaches,
    # many starts: the atlas and the controllers side by side
    "atlas_strategies": comparison_figure,
    "outcome_maps": outcome_maps,
    "fraction_vs_heading": fraction_vs_heading,
    "compare_success": compare_success_figure,
    "compare_distributions": compare_distributions_figure,
}

#: name -> a function that writes its own file (keyword ``path``)
FILE_FIGURES: dict[str, Callable[..., None]] = {"mission_animation": _mission_animation}


def draw(name: str, path: str | Path, args: tuple = (), options: Mapping[str, Any] | None = None) -> Path:
    """Draw the figure ``name`` of :data:`FIGURES` or :data:`FILE_FIGURES` with ``args`` and ``options`` into
    ``path``; returns the path."""
    path = Path(path)
    options = dict(options or {})
    if name in FIGURES:
        save(FIGURES[name](*args, **options), path)
    elif name in FILE_FIGURES:
        FILE_FIGURES[name](*args, path=path, **options)
    else:
        known = sorted([*FIGURES, *FILE_FIGURES])
        near = difflib.get_close_matches(name, known, n=1)
        hint = f"did you mean {near[0]!r}? " if near else ""
        raise PgrError(f"figure {name!r}: no figure function of that name ({hint}known: {', '.join(known)})")
    return path

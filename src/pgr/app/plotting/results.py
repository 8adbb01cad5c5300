"""The plotters of the result family: what ``result.plot()`` draws (:mod:`pgr.library.results`), and what
``pgr run`` draws into ``trajectory.png`` and ``closed_loop.png``.

Each function takes a result and keyword options and returns a ``matplotlib.figure.Figure``; each is an
entry point of the group ``pgr.plotters`` (``pyproject.toml``) named after the result class it draws.
"""

from __future__ import annotations

from collections.abc import Sequence

from pgr.app.plotting.passage import passage_figure
from pgr.app.plotting.slam import closed_loop_figure
from pgr.app.plotting.trajectory import trajectory_figure

__all__ = ["plot_simulation", "plot_closed_loop"]


def _kind(result) -> str:
    return getattr(result.model, "kind", "unicycle")


def plot_simulation(
    result,
    title: str = "",
    *,
    label: str | None = None,
    widths: Sequence[tuple[float, float]] | None = None,
    **options,
):
    """A run of one robot (:class:`pgr.library.simulation.result.SimulationResult`): the x-y path with its
    events and the goal pose beside u1(t) and u2(t) (:func:`pgr.app.plotting.trajectory.trajectory_figure`),
    or, for a passage-tracking run, the passage figure (:func:`pgr.app.plotting.passage.passage_figure`) with
    the run's legend ``label`` (default: its outcome) and the walls at the half-``widths`` (left, right) of
    each piece of the route (default: none). ``options`` go to the figure function."""
    limit = getattr(result.model, "max_steer", None)
    options.setdefault("kind", _kind(result))
    if result.route is not None:
        runs = [(result, str(result.outcome) if label is None else label)]
        return passage_figure(runs, result.route, widths, title, steer_limit=limit, **options)
    return trajectory_figure(result, title, goal=result.goal, steer_limit=limit, **options)


def plot_closed_loop(result, title: str = "", **options):
    """A closed-loop run with EKF-SLAM (:class:`pgr.library.simulation.result.ClosedLoopResult`): Fig. 6.11's
    picture (:func:`pgr.app.plotting.slam.closed_loop_figure`): the site, the true and estimated paths, the
    map with 3-sigma ellipses, the errors."""
    options.setdefault("kind", _kind(result))
    return closed_loop_figure(result, title, goal=result.goal, **options)

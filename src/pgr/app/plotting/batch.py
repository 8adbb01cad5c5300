"""The plotters of the results of many starts: what ``result.plot()`` draws for a batch, a law's batch, one
controller of a comparison and an atlas (:mod:`pgr.library.results`; entry points ``pgr.plotters``).

A batch is drawn as its starts, each at its position with an arrow along its heading, coloured by its outcome
(green: converged, red: stopped, grey: time-out), beside the distribution of the time to the goal of the starts
that arrive. An atlas is drawn as its outcome maps at a few start headings (:func:`pgr.app.plotting.atlas.
outcome_maps`).
"""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np

from pgr.app.plotting import labels
from pgr.app.plotting.atlas import outcome_maps
from pgr.app.plotting.trajectory import goal_pose

__all__ = ["plot_batch", "plot_atlas"]

_COLOUR = {1: "#4daf4a", 2: "#e41a1c", 3: "#999999"}  # converged, stopped, time-out
_NAME = {1: "converged", 2: "stopped", 3: "time-out"}
#: starts drawn at most (an even sample of a larger batch)
_MAX_DRAWN = 4000


def plot_batch(result, title: str = "", goal=None):
    """Many starts' outcomes (:class:`pgr.library.simulation.batch.BatchResult`,
    :class:`pgr.library.simulation.law_batch.LawBatchResult`, :class:`pgr.studies.compare.ControllerRuns`):
    the starts by outcome, and the time to the goal of those that arrive. ``goal`` (map frame) defaults to
    the run's (a batch's spec), else the origin of the frame the starts are in."""
    starts = result.starts
    if starts is None:
        from pgr.library.errors import PgrError

        raise PgrError(f"this {type(result).__name__} keeps no starts to draw")
    if goal is None:
        spec = getattr(result, "spec", None)
        goal = spec.goal if spec is not None else (0.0, 0.0, 0.0)
    codes = _codes(result)
    fig, (ax, ah) = plt.subplots(1, 2, figsize=(12, 5.4), gridspec_kw={"width_ratios": [1.3, 1]})
    drawn = np.arange(len(starts))
    if len(drawn) > _MAX_DRAWN:
        drawn = np.linspace(0, len(starts) - 1, _MAX_DRAWN).round().astype(int)
    span = float(np.ptp(starts[:, :2], axis=0).max()) if len(starts) > 1 else 1.0
    arrow = 0.03 * (span or 1.0)
    for code, colour in _COLOUR.items():
        k = drawn[codes[drawn] == code]
        if len(k) == 0:
            continue
        x, y, th = starts[k, 0], starts[k, 1], starts[k, 2]
        ax.quiver(x, y, arrow * np.cos(th), arrow * np.sin(th), color=colour, angles="xy", scale_units="xy",
                  scale=1.0, width=0.003, label=f"{_NAME[code]}: {int(np.sum(codes == code)):,}")  # fmt: skip
    goal_pose(ax, goal, 0.06 * (span or 1.0))
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(labels.start_position("x"))
    ax.set_ylabel(labels.start_position("y"))
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    ax.set_title(f"{len(starts):,} starts" + (f" ({len(drawn):,} drawn)" if len(drawn) < len(starts) else ""))
    t = np.asarray(result.time)[codes == 1]
    if len(t):
        ah.hist(t, bins=min(50, max(5, int(math.sqrt(len(t))))), color=_COLOUR[1])
        ah.axvline(float(np.median(t)), color="k", ls="--", lw=1, label=f"median {np.median(t):.1f} s")
        ah.legend(fontsize=8)
    ah.set_xlabel(labels.TIME)
    ah.set_ylabel("starts")
    ah.set_title("the time to the goal of the starts that arrive")
    ah.grid(True, alpha=0.3)
    fig.suptitle(title or result.message, fontsize=10)
    fig.tight_layout()
    return fig


def _codes(result) -> np.ndarray:
    """The outcome codes (1 converged, 2 stopped, 3 time-out) of a result of many starts."""
    out = np.asarray(result.outcome)
    if out.dtype.kind in "US":  # names (ControllerRuns)
        return np.select([out == "converged", out == "stopped"], [1, 2], 3)
    return out.astype(int)


def plot_atlas(atlas, title: str = "", headings: int = 4):
    """An atlas (:class:`pgr.studies.atlas.Atlas`): its outcome maps at ``headings`` start headings, with the
    singular surfaces S1/S2 at each (:func:`pgr.app.plotting.atlas.outcome_maps`)."""
    xs, ys, ts = atlas.grid.axes()
    spec = atlas.spec
    lambda1, lambda2 = (spec.gains.lambda1, spec.gains.lambda2) if spec is not None else (1.0, 1.0)
    goal = spec.goal if spec is not None else (0.0, 0.0, 0.0)
    return outcome_maps(atlas.outcome, xs, ys, ts, lambda1, lambda2, headings, title or atlas.message, goal)

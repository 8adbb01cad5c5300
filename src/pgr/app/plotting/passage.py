"""Passage-tracking figures in the layout of Figs. 3.6-3.19: the x-y trajectory with the target
path dashed (red), its centre(s) marked, the walls, and u1, u2 over time."""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np

from pgr.app.plotting import labels
from pgr.app.plotting.trajectory import decimate, pose_arrow, steering_limit, thin
from pgr.library.geometry.routes import Arc, Route
from pgr.library.simulation.result import SimulationResult

__all__ = ["passage_figure", "draw_route"]


def _piece_points(p, offset: float = 0.0, n: int = 400):
    s = np.linspace(0.0, p.length, n)
    pts = np.array([p.point(v) for v in s])
    if offset:
        th = np.array([p.tangent(v) for v in s])
        pts = pts + offset * np.column_stack([-np.sin(th), np.cos(th)])
    return pts[:, 0], pts[:, 1]


def draw_route(ax, route: Route, widths: Sequence[tuple[float, float]] | None = None, label="target path"):
    for i, p in enumerate(route.pieces):
        x, y = _piece_points(p)
        ax.plot(x, y, "--", color="tab:red", lw=1.4, label=label if i == 0 else None)
        if isinstance(p, Arc):
            ax.plot(*p.center, "x", color="tab:red", ms=9, mew=2)
        if widths is not None:
            left, right = widths[i]
            for off in (left, -right):
                if isinstance(p, Arc) and p.sigma * off >= p.radius:
                    continue
                wx, wy = _piece_points(p, off)
                ax.plot(wx, wy, "-", color="0.55", lw=0.8, label="walls" if (i == 0 and off == left) else None)


def passage_figure(
    runs: Sequence[tuple[SimulationResult, str]],
    route: Route,
    widths=None,
    title: str = "",
    u2_label: str | None = None,
    steer_limit: float | None = None,
    kind: str = "unicycle",
):
    """Several runs ``(run, legend)`` on one passage (as the dissertation overlays lambda or d_t values) with its
    walls at the half-``widths`` (left, right) of each piece (``None``: no walls); ``kind`` (``"car"`` or
    ``"unicycle"``) names the second input unless ``u2_label`` does; ``steer_limit`` (a car's u2max, rad)
    draws the steering limit in the u2 plot."""
    u2_label = labels.steering(kind) if u2_label is None else u2_label
    fig = plt.figure(figsize=(12, 5.6))
    fig.subplots_adjust(left=0.06, right=0.98, bottom=0.1, top=0.9, wspace=0.22, hspace=0.1)
    gs = fig.add_gridspec(2, 2, width_ratios=[1.15, 1])
    ax = fig.add_subplot(gs[:, 0])
    a1 = fig.add_subplot(gs[0, 1])
    a2 = fig.add_subplot(gs[1, 1], sharex=a1)
    draw_route(ax, route, widths)
    colors = ["tab:green", "tab:purple", "tab:blue", "tab:orange", "tab:brown"]
    for i, (r, lab) in enumerate(runs):
        c = colors[i % len(colors)]
        ax.plot(*thin(r.x, r.y), color=c, lw=1.3, label=lab)
        a1.plot(*decimate(r.t, r.u1), color=c, lw=1)
        a2.plot(*decimate(r.t, r.u2), color=c, lw=1)
    r0 = runs[0][0]
    span = max(float(np.ptp(r0.x)), float(np.ptp(r0.y)), 1.0)
    ax.plot(r0.x[0], r0.y[0], "s", color="black", ms=6)
    pose_arrow(ax, r0.x[0], r0.y[0], r0.theta[0], 0.08 * span, "black", lw=2)
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.set_xlabel(labels.position("x"))
    ax.set_ylabel(labels.position("y"))
    ax.legend(fontsize=8, loc="best")
    ax.set_title(title, fontsize=10)
    a1.set_ylabel(labels.speed())
    # spikes (the frame re-set puts the robot where d phi_r/dy is singular) would flatten the plot:
    # show the 0.5-99.5 % range and say when values are cut off
    allu2 = np.concatenate([r.u2 for r, _ in runs])
    lo, hi = np.percentile(allu2, [0.5, 99.5])
    pad = 0.15 * max(hi - lo, 1e-3)
    if allu2.min() < lo - pad or allu2.max() > hi + pad:
        a2.set_ylim(lo - pad, hi + pad)
        u2_label += f"\n(peaks to {allu2.min():.1f} / {allu2.max():.1f} cut off)"
    if steer_limit is not None:
        steering_limit(a2, steer_limit)
        a2.legend(fontsize=8, loc="best")
    a2.set_ylabel(u2_label)
    a2.set_xlabel(labels.TIME)
    for a in (a1, a2):
        a.grid(True, alpha=0.3)
        a.axvline(5.0, color="grey", lw=0.6, ls=":")
    plt.setp(a1.get_xticklabels(), visible=False)
    return fig

"""Trajectory figures in the dissertation's layout.

``trajectory_figure``: the x-y path with the start pose and heading arrows along it, event markers,
and u1 and u2 over time, as in Figs. 2.4, 5.5, 6.12-6.19.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np

from pgr.app.plotting import labels as lbl
from pgr.library.simulation.result import SimulationResult

__all__ = ["trajectory_figure", "multi_trajectory_figure", "save"]

_EVENT_STYLE = {
    "reversal": dict(marker="o", color="tab:orange", label="reversal (u1 changes sign)"),
    "singular_stop": dict(marker="X", color="tab:red", label="singular stop"),
    "y_axis_crossing": dict(marker="|", color="tab:purple", label="crosses the y-axis"),
    "gain_switch": dict(marker="*", color="tab:green", label="gain switch"),
    "manoeuvre": dict(marker="D", color="tab:cyan", label="manoeuvre (Reeds-Shepp path to the staging pose)"),
}


def pose_arrow(ax, x, y, th, length, color, lw=1.5, zorder=5):
    # an invisible point at the tip makes autoscaling keep the whole arrow in view
    ax.plot([x + length * math.cos(th)], [y + length * math.sin(th)], alpha=0.0)
    ax.annotate(
        "",
        xy=(x + length * math.cos(th), y + length * math.sin(th)),
        xytext=(x, y),
        arrowprops=dict(arrowstyle="-|>", color=color, lw=lw, mutation_scale=12),
        zorder=zorder,
    )


def decimate(t: np.ndarray, v: np.ndarray, buckets: int = 1500):
    """Keep a long series drawable: per bucket of samples keep the first, min, max and last.

    The envelope of a chattering signal survives, and a figure of 30 000 samples renders in a
    fraction of the time. Series shorter than 4 buckets' worth are returned unchanged.
    """
    n = len(t)
    if n <= 4 * buckets:
        return t, v
    edges = np.linspace(0, n, buckets + 1).astype(int)
    idx = []
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        seg = v[a:b]
        idx.extend(sorted({a, a + int(np.argmin(seg)), a + int(np.argmax(seg)), b - 1}))
    idx = np.asarray(idx)
    return t[idx], v[idx]


def thin(*arrays, limit: int = 6000):
    """Uniform stride so that at most ``limit`` points are drawn (the last point is kept)."""
    n = len(arrays[0])
    if n <= limit:
        return arrays
    idx = np.unique(np.concatenate([np.arange(0, n, int(np.ceil(n / limit))), [n - 1]]))
    return tuple(a[idx] for a in arrays)


def _scale(results: Sequence[SimulationResult]) -> float:
    xs = np.concatenate([r.x for r in results] + [[0.0]])
    ys = np.concatenate([r.y for r in results] + [[0.0]])
    return max(float(np.ptp(xs)), float(np.ptp(ys)), 1e-3)


def _draw_path(ax, r: SimulationResult, color, label=None, arrows=8, span=None):
    span = span or _scale([r])
    ax.plot(*thin(r.x, r.y), "-", color=color, lw=1.6, label=label)
    L = 0.06 * span
    pose_arrow(ax, r.x[0], r.y[0], r.theta[0], L, "black", lw=2.2, zorder=6)
    ax.plot(r.x[0], r.y[0], "s", color="black", ms=6, zorder=6)
    # heading arrows spaced by arc length
    seg = np.hypot(np.diff(r.x), np.diff(r.y))
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] > 0 and arrows > 0:
        for target in np.linspace(0, s[-1], arrows + 2)[1:-1]:
            i = int(np.searchsorted(s, target))
            i = min(i, len(r.x) - 1)
            pose_arrow(ax, r.x[i], r.y[i], r.theta[i], 0.6 * L, color, lw=1.0)
    pose_arrow(ax, r.x[-1], r.y[-1], r.theta[-1], 0.6 * L, color, lw=1.0)


def goal_pose(ax, goal, size: float, label: str | None = "goal pose", color: str = "black") -> None:
    """The goal pose: a dashed outline of the robot (a body ``size`` long, its rear axle on the goal
    position) and an arrow along the goal heading, so the heading to arrive with is visible."""
    gx, gy, gth = goal
    c, s = math.cos(gth), math.sin(gth)
    length, width = size, 0.55 * size
    back = 0.2 * length
    corners = [(-back, -width / 2), (length - back, -width / 2), (length - back, width / 2), (-back, width / 2)]
    xs = [gx + c * u - s * v for u, v in corners + corners[:1]]
    ys = [gy + s * u + c * v for u, v in corners + corners[:1]]
    ax.plot(xs, ys, "--", color=color, lw=1.1, zorder=8, label=label)
    pose_arrow(ax, gx, gy, gth, 1.2 * length, color, lw=2.0, zorder=8)
    ax.plot(gx, gy, "+", color=color, ms=12, mew=2, zorder=9)


def steering_limit(ax, limit: float, scale: float = 1.0) -> None:
    """Dashed lines at +-``limit`` (the car's u2max), labelled "steering limit"."""
    for sign in (1.0, -1.0):
        ax.axhline(
            sign * limit * scale,
            color="tab:red",
            ls="--",
            lw=1.0,
            label=f"{lbl.STEERING_LIMIT} = {limit:.3f} rad ({math.degrees(limit):.0f} deg)" if sign > 0 else None,
        )


def _events(ax, r: SimulationResult, seen: set):
    for kind, style in _EVENT_STYLE.items():
        evs = r.events_of(kind)
        if not evs or len(evs) > 20:  # dense events (chatter) would hide the path
            continue
        lab = style["label"] if kind not in seen else None
        seen.add(kind)
        ax.plot(
            [e.pose[0] for e in evs],
            [e.pose[1] for e in evs],
            linestyle="none",
            marker=style["marker"],
            color=style["color"],
            ms=8,
            label=lab,
            zorder=7,
        )


def trajectory_figure(
    r: SimulationResult,
    title: str = "",
    *,
    u2_label: str | None = None,
    length_unit: str = "m",
    annotate: Sequence[tuple[float, float, str]] = (),
    goal=(0.0, 0.0, 0.0),
    steer_limit: float | None = None,
    kind: str = "unicycle",
):
    """x-y path (start pose, heading arrows, events, the goal pose) beside u1(t) and u2(t), in the map
    frame. ``kind`` (``"car"`` or ``"unicycle"``) names the second input; ``steer_limit`` (a car's
    u2max, rad) draws the steering limit in the u2 plot; ``goal`` is drawn as the robot's outline at the
    goal heading."""
    u2_label = lbl.steering(kind) if u2_label is None else u2_label
    k = 1000.0 if length_unit == "mm" else 1.0
    fig = plt.figure(figsize=(11, 5.2))
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.1, top=0.9, wspace=0.22, hspace=0.08)
    gs = fig.add_gridspec(2, 2, width_ratios=[1.25, 1])
    ax = fig.add_subplot(gs[:, 0])
    a1 = fig.add_subplot(gs[0, 1])
    a2 = fig.add_subplot(gs[1, 1], sharex=a1)
    rs = _scaled(r, k)
    _draw_path(ax, rs, "tab:blue", label="path")
    seen: set = set()
    _events(ax, rs, seen)
    gx, gy, gth = goal
    origin = (gx, gy, gth) == (0.0, 0.0, 0.0)
    goal_pose(ax, (gx * k, gy * k, gth), 0.08 * _scale([rs]), "goal pose (origin)" if origin else "goal pose")
    for xa, ya, text in annotate:
        ax.plot(xa * k, ya * k, "D", color="tab:red", mfc="none", ms=9, zorder=8)
        ax.annotate(text, (xa * k, ya * k), textcoords="offset points", xytext=(8, -14), fontsize=9, color="tab:red")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(lbl.position("x", length_unit))
    ax.set_ylabel(lbl.position("y", length_unit))
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(title or "trajectory")
    a1.plot(*decimate(r.t, r.u1 * k), color="tab:blue")
    a1.axhline(0, color="grey", lw=0.8)
    a1.set_ylabel(lbl.speed(length_unit))
    a1.grid(True, alpha=0.3)
    a2.plot(*decimate(r.t, r.u2), color="tab:green", label="applied")
    if not np.allclose(r.u2, r.u2_command):
        commanded = "commanded (before the limit)" if steer_limit is not None else "commanded"
        a2.plot(*decimate(r.t, r.u2_command), color="tab:green", ls=":", lw=1, label=commanded)
    if steer_limit is not None:
        steering_limit(a2, steer_limit)
    if steer_limit is not None or not np.allclose(r.u2, r.u2_command):
        a2.legend(fontsize=8, loc="best")
    a2.axhline(0, color="grey", lw=0.8)
    a2.set_ylabel(u2_label)
    a2.set_xlabel(lbl.TIME)
    a2.grid(True, alpha=0.3)
    plt.setp(a1.get_xticklabels(), visible=False)
    fig.suptitle(f"outcome: {r.outcome} at t = {r.time:.2f} s", fontsize=10)
    return fig


def _scaled(r: SimulationResult, k: float) -> SimulationResult:
    if k == 1.0:
        return r
    from dataclasses import replace

    from pgr.library.hybrid.events import Event

    evs = [Event(e.t, e.type, (e.pose[0] * k, e.pose[1] * k, e.pose[2]), e.data) for e in r.events]
    return replace(r, x=r.x * k, y=r.y * k, events=evs)


def multi_trajectory_figure(results: Sequence[SimulationResult], labels: Sequence[str], title: str = ""):
    """Several runs on one x-y plot (Fig. 2.2) beside their u1(t) and u2(t)."""
    fig = plt.figure(figsize=(12, 6.2))
    fig.subplots_adjust(left=0.06, right=0.98, bottom=0.24, top=0.94, wspace=0.2, hspace=0.08)
    gs = fig.add_gridspec(2, 2, width_ratios=[1.25, 1])
    ax = fig.add_subplot(gs[:, 0])
    a1 = fig.add_subplot(gs[0, 1])
    a2 = fig.add_subplot(gs[1, 1], sharex=a1)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    span = _scale(results)
    seen: set = set()
    for i, (r, lab) in enumerate(zip(results, labels, strict=True)):
        c = colors[i % len(colors)]
        _draw_path(ax, r, c, label=lab, arrows=5, span=span)
        _events(ax, r, seen)
        a1.plot(*decimate(r.t, r.u1), color=c)
        a2.plot(*decimate(r.t, r.u2), color=c)
    goal_pose(ax, (0.0, 0.0, 0.0), 0.07 * span, "goal pose (origin)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(lbl.position("x"))
    ax.set_ylabel(lbl.position("y"))
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(0.0, -0.1), ncol=2, frameon=False)
    ax.set_title(title)
    for a, lab in ((a1, lbl.speed()), (a2, lbl.steering("unicycle"))):
        a.axhline(0, color="grey", lw=0.8)
        a.set_ylabel(lab)
        a.grid(True, alpha=0.3)
    a2.set_xlabel(lbl.TIME)
    plt.setp(a1.get_xticklabels(), visible=False)
    return fig


def save(fig, path) -> None:
    fig.savefig(path, dpi=130)
    plt.close(fig)

"""Mission pictures: the site with true and estimated paths, the map and the goals; an animation of
the robot with its laser beams."""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Polygon

from pgr.app.plotting import labels
from pgr.app.plotting.slam import covariance_ellipse
from pgr.library.resources import FRAMES

__all__ = ["mission_figure", "mission_animation", "mission_approaches"]


def _body(ax, pose, body, **kw):
    x, y, th = pose
    c, s = math.cos(th), math.sin(th)
    xs = [-body.rear_overhang, body.length - body.rear_overhang]
    ys = [-0.5 * body.width, 0.5 * body.width]
    pts = [(xs[0], ys[0]), (xs[1], ys[0]), (xs[1], ys[1]), (xs[0], ys[1])]
    poly = Polygon([(x + c * px - s * py, y + s * px + c * py) for px, py in pts], closed=True, **kw)
    ax.add_patch(poly)
    return poly


def _site(ax, mission, result):
    est = result.estimate
    targets = {tuple(np.round(t.position, 9)) for t in mission.targets}
    for px, py, pr in est.pipes:
        is_t = tuple(np.round((px, py), 9)) in targets
        ax.add_patch(plt.Circle((px, py), max(pr, 0.05), color="#d95f02" if is_t else "#555555", zorder=3))
    for w in est.walls:
        ax.plot([w[0], w[2]], [w[1], w[3]], "k-", lw=2.5)
    if mission.bounds is not None:
        x0, x1, y0, y1 = mission.bounds
        ax.plot([x0, x1, x1, x0, x0], [y0, y0, y1, y1, y0], ":", color="#999999", lw=1)
    for tg in mission.targets:
        gx, gy, gp = tg.goal(mission.arm_offset)
        ax.annotate(
            "",
            xy=(gx + 0.45 * math.cos(gp), gy + 0.45 * math.sin(gp)),
            xytext=(gx, gy),
            arrowprops=dict(arrowstyle="-|>", color="#1b9e77", lw=1.5),
        )
        ax.text(tg.position[0] + 0.12, tg.position[1] + 0.12, tg.name, fontsize=9, color="#d95f02", weight="bold")


def mission_figure(mission, result, summary: dict, title: str = ""):
    """The site with the true and estimated paths, the map with 3-sigma ellipses, the goals and the events."""
    est = result.estimate
    ex = result.extra
    fig, ax = plt.subplots(figsize=(12, 8.4))
    _site(ax, mission, result)
    ax.plot(result.x, result.y, "-", color="#222222", lw=1.1, label="true path")
    ax.plot(ex["est_x"], ex["est_y"], "--", color="#377eb8", lw=1.0, label="EKF-SLAM estimate")
    for m_, c in zip(est.landmarks, est.landmark_covs, strict=False):
        ax.plot(m_[0], m_[1], "+", color="#4daf4a", ms=8, mew=1.4)
        covariance_ellipse(ax, m_[:2], c[:2, :2], 3.0, color="#4daf4a", lw=0.8)
    marks = {"gain_switch": ("x", "gain switch"), "manoeuvre": ("^", "manoeuvre (complete strategy)")}
    for kind, (mk, label) in marks.items():
        pts = [e.pose for e in result.events if e.type == kind]
        if pts:
            ax.plot([p[0] for p in pts], [p[1] for p in pts], mk, color="#e41a1c", ms=9, mew=2, mfc="none", label=label)
    off = [tg for tg in mission.targets if math.dist(tg.position, tg.surveyed) > 1e-9]
    if off:
        ax.plot(
            [tg.surveyed[0] for tg in off],
            [tg.surveyed[1] for tg in off],
            "s",
            mfc="none",
            mec="#7570b3",
            ms=7,
            mew=1.3,
            label="surveyed pipe positions",
        )
    ax.plot([], [], "+", color="#4daf4a", ms=8, label=f"map: {len(est.landmarks)} landmarks (3-sigma ellipses)")
    ax.plot([], [], "o", color="#d95f02", label="monitoring pipes")
    ax.plot([], [], "o", color="#555555", label="other posts")
    ax.plot([], [], "-", color="#1b9e77", label="goal poses")
    _body(ax, mission.start, mission.body, fill=False, ec="#984ea3", lw=1.5)
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    ax.set_xlabel(labels.position("x"))
    ax.set_ylabel(labels.position("y"))
    ok = "success" if summary["success"] else f"FAILED at {summary['failed_goal']['name']}"
    ax.set_title(
        title
        or f"{mission.name}: {ok}; {summary['total_time_s']:.0f} s, {summary['distance_m']:.1f} m, worst goal error "
        f"{summary['max_position_error_m'] * 1e3:.0f} mm / {math.degrees(summary['max_heading_error_rad']):.1f} deg",
        fontsize=10,
    )
    ax.legend(fontsize=8, loc="lower left", ncol=2)
    fig.tight_layout()
    return fig


def mission_animation(mission, result, path, frames: int = 120, fps: int = 12, beam_step: int = 8) -> None:
    """A GIF of the robot driving the mission with the laser beams of the nearest recorded scan."""
    frames = FRAMES.check(frames)
    from matplotlib.animation import FuncAnimation, PillowWriter

    from pgr.library.estimation.laser import beam_angles, sensor_pose

    est = result.estimate
    lp = mission.spec.laser
    ang = beam_angles(lp)[::beam_step]
    fig, ax = plt.subplots(figsize=(8, 6))
    _site(ax, mission, result)
    ax.set_aspect("equal")
    pad = 0.5
    allx = np.concatenate([result.x, est.pipes[:, 0], est.walls[:, 0], est.walls[:, 2]])
    ally = np.concatenate([result.y, est.pipes[:, 1], est.walls[:, 1], est.walls[:, 3]])
    ax.set_xlim(allx.min() - pad, allx.max() + pad)
    ax.set_ylim(ally.min() - pad, ally.max() + pad)
    ax.grid(alpha=0.3)
    (true_line,) = ax.plot([], [], "-", color="#222222", lw=1)
    (est_line,) = ax.plot([], [], "--", color="#377eb8", lw=1)
    beams = ax.plot([], [], "-", color="#e41a1c", lw=0.4, alpha=0.6)[0]
    state = {"body": None}
    title = ax.set_title("", fontsize=9)
    idx = np.unique(np.linspace(0, len(result.t) - 1, frames).astype(int))

    def draw(i):
        k = idx[i]
        true_line.set_data(result.x[: k + 1], result.y[: k + 1])
        est_line.set_data(result.extra["est_x"][: k + 1], result.extra["est_y"][: k + 1])
        if state["body"] is not None:
            state["body"].remove()
        pose = (result.x[k], result.y[k], result.theta[k])
        state["body"] = _body(ax, pose, mission.body, fill=True, fc="#984ea3", ec="k", alpha=0.8, zorder=5)
        if est.scans.shape[0]:
            j = int(np.clip(np.searchsorted(est.scan_t, result.t[k]), 0, est.scans.shape[0] - 1))
            r = est.scans[j][::beam_step].astype(float)
            sp = sensor_pose(pose, lp)
            hit = np.isfinite(r)
            xs, ys = [], []
            for a_, rr in zip(ang[hit], r[hit], strict=True):
                xs += [sp[0], sp[0] + rr * math.cos(sp[2] + a_), np.nan]
                ys += [sp[1], sp[1] + rr * math.sin(sp[2] + a_), np.nan]
            beams.set_data(xs, ys)
        g = int(result.extra["goal"][k])
        name = mission.targets[mission.order[min(g, len(mission.order) - 1)]].name
        title.set_text(f"t = {result.t[k]:.0f} s, heading for {name}; red: laser returns")
        return true_line, est_line, beams

    anim = FuncAnimation(fig, draw, frames=len(idx), blit=False)
    anim.save(str(path), writer=PillowWriter(fps=fps), dpi=72)
    plt.close(fig)


def _arm(pose, arm_offset: float) -> tuple[float, float]:
    x, y, th = pose
    return x + arm_offset * math.cos(th), y + arm_offset * math.sin(th)


def mission_approaches(mission, result, summary: dict, title: str = ""):
    """A zoom on each pipe at the end of its approach: for each goal, a panel of the pipe's
    surroundings (the true pipe, its surveyed position, the landmark estimate the goal followed, the
    last metres of the true and estimated paths, the body at the end) and, below it, a panel at the
    millimetre scale around the arm point (the true arm point, the goal's arm point built from the
    true pipe, the estimate's, the acceptance circle)."""
    targets = {t.name: t for t in mission.targets}
    goals = [g for g in result.goals if g.outcome != "not_attempted"]
    n = max(len(goals), 1)
    cols = min(n, 3)
    blocks = math.ceil(n / cols)
    fig, axes = plt.subplots(2 * blocks, cols, figsize=(4.2 * cols, 8.2 * blocks), squeeze=False)
    ex = result.extra
    a = mission.arm_offset
    acc = mission.accept_position
    for ax in axes.flat:
        ax.set_visible(False)
    for k, g in enumerate(goals):
        tg = targets.get(g.name)
        top, low = axes[2 * (k // cols), k % cols], axes[2 * (k // cols) + 1, k % cols]
        top.set_visible(True)
        low.set_visible(True)
        i = min(int(np.searchsorted(result.t, g.t_end, side="right")) - 1, result.t.size - 1)
        i0 = int(np.searchsorted(result.t, g.t_start))
        true_end = (float(result.x[i]), float(result.y[i]), float(result.theta[i]))
        est_end = (float(ex["est_x"][i]), float(ex["est_y"][i]), float(ex["est_theta"][i]))
        goal = g.goal
        driven = g.driven_goal if g.driven_goal is not None else goal
        # -- the pipe's surroundings ------------------------------------------------------------
        cx, cy = tg.position if tg is not None else goal[:2]
        half = 0.65
        sl = slice(i0, i + 1)
        top.plot(result.x[sl], result.y[sl], "-", color="#222222", lw=1.0, label="true path")
        top.plot(ex["est_x"][sl], ex["est_y"][sl], "--", color="#377eb8", lw=0.9, label="estimate")
        if tg is not None:
            top.add_patch(
                plt.Circle(tg.position, 0.5 * tg.diameter, color="#d95f02" if tg.present else "#f4c7a1", zorder=3)
            )
            top.plot(*tg.surveyed, "s", mfc="none", mec="#7570b3", ms=8, mew=1.5, label="surveyed position", zorder=4)
            if g.landmark >= 0:
                lm = (driven[0] - tg.offset(a)[0], driven[1] - tg.offset(a)[1])
                top.plot(*lm, "+", color="#4daf4a", ms=12, mew=2, label="pipe estimate (the goal's anchor)", zorder=5)
        _body(top, true_end, mission.body, fill=False, ec="#222222", lw=1.2)
        top.annotate(
            "",
            xy=(goal[0] + 0.3 * math.cos(goal[2]), goal[1] + 0.3 * math.sin(goal[2])),
            xytext=goal[:2],
            arrowprops=dict(arrowstyle="-|>", color="#1b9e77", lw=1.4),
        )
        top.set_xlim(cx - half, cx + half)
        top.set_ylim(cy - half, cy + half)
        top.set_aspect("equal")
        top.grid(alpha=0.3)
        top.set_title(f"{g.name}: {g.outcome}", fontsize=10)
        top.tick_params(labelsize=7)
        if k == 0:
            top.legend(fontsize=6.5, loc="upper left")
        # -- the arm point at the millimetre scale ----------------------------------------------
        ga = _arm(goal, a)
        ta = np.subtract(_arm(true_end, a), ga) * 1e3
        ea = np.subtract(_arm(est_end, a), ga) * 1e3
        da = np.subtract(_arm(driven, a), ga) * 1e3
        low.add_patch(plt.Circle((0, 0), acc * 1e3, fill=False, ls=":", color="#1b9e77", lw=1.2))
        low.plot(0, 0, "o", color="#1b9e77", ms=7, label="goal (true pipe)")
        low.plot(*da, "o", mfc="none", mec="#377eb8", ms=8, mew=1.4, label="goal driven to (pipe estimate)")
        low.plot(*ea, "x", color="#377eb8", ms=8, mew=1.8, label="estimate's arm point")
        low.plot(*ta, "o", color="#222222", ms=5, label="true arm point")
        lim = max(acc * 1e3 * 1.3, 1.15 * float(np.max(np.abs(np.concatenate([ta, ea, da])))))
        low.set_xlim(-lim, lim)
        low.set_ylim(-lim, lim)
        low.set_aspect("equal")
        low.grid(alpha=0.3)
        low.set_xlabel("x - goal (mm)", fontsize=8)
        low.set_ylabel("y - goal (mm)", fontsize=8)
        low.tick_params(labelsize=7)
        pe = "-" if math.isnan(g.position_error_m) else f"{g.position_error_m * 1e3:.1f} mm"
        he = "-" if math.isnan(g.heading_error_rad) else f"{math.degrees(g.heading_error_rad):.2f} deg"
        low.set_title(f"arm point: error {pe}, heading {he}", fontsize=9)
        if k == 0:
            low.legend(fontsize=6.5, loc="upper left")
    ok = "success" if summary["success"] else f"FAILED at {summary['failed_goal']['name']}"
    fig.suptitle(
        title or f"{mission.name}: the end of each approach ({ok}; dotted circle: accept_position {acc * 1e3:.0f} mm)",
        fontsize=11,
    )
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 0.975))  # room for the title above the top row
    return fig

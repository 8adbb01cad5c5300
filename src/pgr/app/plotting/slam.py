"""SLAM figures: the estimated path over the reference (GPS or ground truth), dead reckoning, the map with its
covariance ellipses, and the error along the run; Fig. 6.11's closed loop.

The plotters of the estimation results (the entry points ``pgr.plotters``, what ``result.plot()`` draws):
:func:`plot_slam_run` (:class:`pgr.studies.dataset_runs.SlamRun`), :func:`plot_team_run`
(:class:`pgr.studies.dataset_runs.TeamRun`) and :func:`plot_estimate` (a back end's
:class:`pgr.library.estimation.result.Estimate`, and the smoother's ``SmootherResult``). No backend is chosen
here (the CLI chooses Agg).
"""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Ellipse

from pgr.app.plotting import labels

__all__ = [
    "slam_figure",
    "slam_run_figure",
    "covariance_ellipse",
    "closed_loop_figure",
    "plot_slam_run",
    "plot_team_run",
    "plot_estimate",
]

_NAMES = {"isam2": "iSAM2 (smoothed)", "ekf": "EKF-SLAM"}


def covariance_ellipse(ax, mean, cov, k: float = 3.0, **kw) -> None:
    """Draw the ``k``-sigma ellipse of a 2-D Gaussian."""
    vals, vecs = np.linalg.eigh(0.5 * (cov + cov.T))
    vals = np.maximum(vals, 0.0)
    ang = math.degrees(math.atan2(vecs[1, 1], vecs[0, 1]))
    ax.add_patch(Ellipse(mean, 2 * k * math.sqrt(vals[1]), 2 * k * math.sqrt(vals[0]), angle=ang, fill=False, **kw))


def _aligned(run, aligned: bool):
    """The run's path, map and landmark covariances, moved by its alignment (Victoria Park's rigid fit)."""
    al = run.alignment
    poses = run.poses[:, :2]
    lms = run.landmarks[:, :2] if run.landmarks.size else np.empty((0, 2))
    covs = run.landmark_covs
    if aligned and "rotation" in al:
        Rm = np.asarray(al["rotation"])
        tv = np.asarray(al["translation"])
        poses = poses @ Rm.T + tv
        lms = lms @ Rm.T + tv
        covs = np.array([Rm @ c[:2, :2] @ Rm.T for c in covs]) if len(covs) else covs
    return poses, lms, covs


def _map_panel(ax, run, poses, lms, covs, reference_label: str) -> None:
    """The reference, dead reckoning, the estimate and the map with 3-sigma ellipses, on the view of the
    reference, the estimate and the landmarks near them."""
    ref = run.reference
    dr = run.dead_reckoning[:, :2]
    ax.plot(ref[:, 0], ref[:, 1], ".", color="#999999", ms=2, label=reference_label)
    ax.plot(dr[:, 0], dr[:, 1], "-", color="#e41a1c", lw=0.8, alpha=0.7, label="dead reckoning")
    ax.plot(poses[:, 0], poses[:, 1], "-", color="#377eb8", lw=1.0, label=_NAMES.get(run.backend, "EKF-SLAM"))
    if len(lms):
        ax.plot(lms[:, 0], lms[:, 1], "+", color="#4daf4a", ms=5, label=f"map ({len(lms)} landmarks)")
        for m, c in zip(lms, covs, strict=False):
            covariance_ellipse(ax, m, c[:2, :2], 3.0, color="#4daf4a", lw=0.6)
    if run.reference_landmarks:
        pts = np.array(list(run.reference_landmarks.values()))
        ax.plot(pts[:, 0], pts[:, 1], "ks", ms=4, mfc="none", label="surveyed landmarks")
    # pose covariance ellipses along the path, every few records
    step = max(1, len(run.cov_t) // 25)
    for tc, C in zip(run.cov_t[::step], run.pose_covs[::step], strict=False):
        i = min(np.searchsorted(run.t, tc), len(run.t) - 1)
        covariance_ellipse(ax, poses[i], C[:2, :2], 3.0, color="#377eb8", lw=0.6)
    # keep the view on the reference, the estimate and the landmarks near them (surveyed, mapped), not on a
    # dead reckoning that wandered off or a spurious landmark far away
    both = np.vstack([ref[:, :2], poses[:, :2]])
    lo, hi = both.min(axis=0), both.max(axis=0)
    near = 0.3 * (hi - lo).max()
    marks = [np.asarray(lms, dtype=float).reshape(-1, 2)[:, :2]] if len(lms) else []
    if run.reference_landmarks:
        marks.append(np.array(list(run.reference_landmarks.values()), dtype=float)[:, :2])
    if marks:
        pts = np.vstack(marks)
        pts = pts[np.all((pts >= lo - near) & (pts <= hi + near), axis=1)]
        if len(pts):
            lo, hi = np.minimum(lo, pts.min(axis=0)), np.maximum(hi, pts.max(axis=0))
    pad = 0.08 * (hi - lo).max()
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal")
    ax.set_xlabel(labels.position("x"))
    ax.set_ylabel(labels.position("y"))


def slam_run_figure(run, reference_label: str | None = None, aligned: bool = True):
    """A SLAM run on a dataset (:class:`pgr.studies.dataset_runs.SlamRun`), two panels: paths and map (left),
    position error against time (right). ``reference_label``: the reference's name (default the run's own,
    ``GPS``, ``Vicon ground truth``, a bag's topic); ``aligned``: the path and map moved by the run's
    alignment (Victoria Park's rigid fit onto GPS)."""
    label = run.reference_label if reference_label is None else reference_label
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(14, 6.2), gridspec_kw={"width_ratios": [1.6, 1]})
    poses, lms, covs = _aligned(run, aligned)
    _map_panel(ax, run, poses, lms, covs, label)
    m = run.metrics
    ax.set_title(
        f"{run.dataset}: RMS error {m['position_rmse_m']:.2f} m (dead reckoning {m['dead_reckoning_rmse_m']:.2f} m)"
        + ("; ellipses 3 sigma" if len(lms) else ""),
        fontsize=10,
    )
    # below the map, where it hides no landmark
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.09), ncol=3, fontsize=8, frameon=False)
    est = np.column_stack(
        [np.interp(run.reference_t, run.t, poses[:, 0]), np.interp(run.reference_t, run.t, poses[:, 1])]
    )
    err = np.linalg.norm(est - run.reference, axis=1)
    ax2.plot(run.reference_t - run.t[0], err, "-", color="#377eb8", lw=0.8)
    ax2.set_xlabel(labels.TIME)
    ax2.set_ylabel(f"position error against {label} (m)")
    ax2.set_title(f"median {np.median(err):.2f} m, 95th percentile {np.percentile(err, 95):.2f} m", fontsize=10)
    ax2.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def slam_figure(run, path, reference_label: str | None = None, aligned: bool = True) -> None:
    """:func:`slam_run_figure` saved as ``path`` (``slam.png``)."""
    fig = slam_run_figure(run, reference_label, aligned)
    fig.savefig(path, dpi=130)
    plt.close(fig)


def plot_slam_run(run, **options):
    """The plotter of :class:`pgr.studies.dataset_runs.SlamRun` (``run.plot()``): :func:`slam_run_figure`;
    ``options``: ``reference_label``, ``aligned``."""
    return slam_run_figure(run, **options)


def plot_team_run(team, title: str = ""):
    """The plotter of :class:`pgr.studies.dataset_runs.TeamRun` (``team.plot()``): every robot's path over its
    ground truth, the shared map with 3-sigma ellipses and the surveyed landmarks."""
    fig, ax = plt.subplots(figsize=(9, 7.5))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, (k, run) in enumerate(zip(team.robots, team.runs, strict=True)):
        c = colours[i % len(colours)]
        ax.plot(run.reference[:, 0], run.reference[:, 1], ".", color="#bbbbbb", ms=1.5)
        ax.plot(
            run.poses[:, 0],
            run.poses[:, 1],
            "-",
            color=c,
            lw=0.9,
            label=f"robot {k}: {run.metrics['position_rmse_m']:.3f} m",
        )
    first = team.runs[0] if team.runs else None
    if first is not None and len(first.landmarks):
        lms = first.landmarks
        ax.plot(lms[:, 0], lms[:, 1], "+", color="#4daf4a", ms=7, label=f"shared map ({len(lms)} landmarks)")
        for m, C in zip(lms, first.landmark_covs, strict=False):
            covariance_ellipse(ax, m[:2], C[:2, :2], 3.0, color="#4daf4a", lw=0.6)
    if first is not None and first.reference_landmarks:
        pts = np.array(list(first.reference_landmarks.values()))
        ax.plot(pts[:, 0], pts[:, 1], "ks", ms=4, mfc="none", label="surveyed landmarks")
    ax.plot([], [], ".", color="#bbbbbb", label="Vicon ground truth")
    ax.set_aspect("equal")
    ax.set_xlabel(labels.position("x"))
    ax.set_ylabel(labels.position("y"))
    mean = team.metrics.get("position_rmse_mean_m", math.nan)
    ax.set_title(
        title or f"{len(team.robots)} robots in one smoother: mean position RMS error {mean:.3f} m", fontsize=10
    )
    ax.legend(fontsize=8, loc="best")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def plot_estimate(est, title: str = ""):
    """The plotter of a back end's :class:`pgr.library.estimation.result.Estimate` (``est.plot()``; the
    smoother's ``SmootherResult`` too): the estimated path (and the smoother's online estimate), dead reckoning
    and the map with 3-sigma ellipses, in the estimate's own frame (no reference)."""
    fig, ax = plt.subplots(figsize=(8.5, 7))
    dr = est.dead_reckoning
    ax.plot(dr[:, 0], dr[:, 1], "-", color="#e41a1c", lw=0.8, alpha=0.7, label="dead reckoning")
    if est.online is not None:
        ax.plot(est.online[:, 0], est.online[:, 1], "-", color="#ff7f00", lw=0.7, alpha=0.8, label="online estimate")
    ax.plot(est.poses[:, 0], est.poses[:, 1], "-", color="#377eb8", lw=1.0, label=_NAMES.get(est.backend, est.backend))
    lms = est.landmarks
    if len(lms):
        ax.plot(lms[:, 0], lms[:, 1], "+", color="#4daf4a", ms=6, label=f"map ({len(lms)} landmarks)")
        for m, C in zip(lms, est.landmark_covs, strict=False):
            covariance_ellipse(ax, m[:2], C[:2, :2], 3.0, color="#4daf4a", lw=0.6)
    ax.set_aspect("equal")
    ax.set_xlabel(labels.position("x"))
    ax.set_ylabel(labels.position("y"))
    ax.set_title(title or f"{est.message}; ellipses 3 sigma", fontsize=10)
    ax.legend(fontsize=8, loc="best")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def closed_loop_figure(result, title: str = "", *, goal=(0.0, 0.0, 0.0), kind: str = "car"):
    """Fig. 6.11's loop: the site, true and estimated paths, the map with 3-sigma ellipses, the errors;
    ``goal`` is drawn as the robot's outline at the goal heading, ``kind`` names the second input."""
    from pgr.app.plotting.trajectory import goal_pose

    est = result.estimate
    ex = result.extra
    fig = plt.figure(figsize=(13, 6.2))
    gs = fig.add_gridspec(2, 2, width_ratios=[1.5, 1])
    ax = fig.add_subplot(gs[:, 0])
    for i, (px, py, pr) in enumerate(est.pipes):
        ax.add_patch(plt.Circle((px, py), pr, color="#555555", zorder=2, label="pipes (truth)" if i == 0 else None))
    for w in est.walls:
        ax.plot([w[0], w[2]], [w[1], w[3]], "k-", lw=2)
    ax.plot(result.x, result.y, "-", color="#222222", lw=1.2, label="true path")
    ax.plot(ex["est_x"], ex["est_y"], "--", color="#377eb8", lw=1.2, label="EKF estimate (rear axle)")
    if len(est.landmarks):
        ax.plot(
            est.landmarks[:, 0],
            est.landmarks[:, 1],
            "+",
            color="#4daf4a",
            ms=9,
            mew=1.5,
            label=f"map: {len(est.landmarks)} pipes",
        )
        for m, c in zip(est.landmarks, est.landmark_covs, strict=False):
            covariance_ellipse(ax, m[:2], c[:2, :2], 3.0, color="#4daf4a", lw=0.8)
    sw = [e for e in result.events if e.type in ("gain_switch", "singular_stop")]
    for e in sw:
        ax.plot(e.pose[0], e.pose[1], "o" if e.type == "singular_stop" else "x", color="#e41a1c", ms=8, mfc="none")
    if sw:
        ax.plot([], [], "o", color="#e41a1c", mfc="none", label="singular stop / gain switch")
    ax.plot(result.x[0], result.y[0], "s", color="#984ea3", ms=7, label="start")
    span = max(float(np.ptp(result.x)), float(np.ptp(result.y)), 1e-3)
    goal_pose(ax, goal, 0.06 * span, "goal pose (origin)" if tuple(goal) == (0.0, 0.0, 0.0) else "goal pose", "#ff7f00")
    ax.set_aspect("equal")
    ax.set_xlabel(labels.position("x"))
    ax.set_ylabel(labels.position("y"))
    m = est.metrics
    ax.set_title(title or f"closed loop: {result.outcome}; map RMS error {m['map_rmse_m'] * 1000:.1f} mm", fontsize=10)
    ax.legend(fontsize=8, loc="best")
    ax.grid(alpha=0.3)
    a1 = fig.add_subplot(gs[0, 1])
    err = np.hypot(ex["est_x"] - result.x, ex["est_y"] - result.y)
    a1.plot(result.t, err * 1000, color="#377eb8", lw=1, label="position error of the estimate")
    a1.plot(result.t, 3000 * np.hypot(ex["std_x"], ex["std_y"]), color="#999999", lw=1, ls="--", label="3 sigma")
    a1.set_ylabel("position error (mm)")
    a1.legend(fontsize=8)
    a1.grid(alpha=0.3)
    a1.set_title(
        f"final: true error {m['final_true_position_error_m'] * 1000:.1f} mm, "
        f"{math.degrees(m['final_true_heading_error_rad']):.2f} deg",
        fontsize=10,
    )
    a2 = fig.add_subplot(gs[1, 1], sharex=a1)
    a2.plot(result.t, result.u1, color="#222222", lw=1, label=labels.speed())
    a2.plot(result.t, result.u2, color="#e41a1c", lw=1, label=labels.steering(kind))
    a2.set_xlabel(labels.TIME)
    a2.legend(fontsize=8)
    a2.grid(alpha=0.3)
    fig.tight_layout()
    return fig

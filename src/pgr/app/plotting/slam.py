"""EKF-SLAM figures: the estimated path over the reference (GPS or ground truth), dead reckoning,
the map with its covariance ellipses, and the error along the run."""

from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Ellipse  # noqa: E402

from pgr.app.plotting import labels  # noqa: E402

__all__ = ["slam_figure", "covariance_ellipse"]


def covariance_ellipse(ax, mean, cov, k: float = 3.0, **kw) -> None:
    """Draw the ``k``-sigma ellipse of a 2-D Gaussian."""
    vals, vecs = np.linalg.eigh(0.5 * (cov + cov.T))
    vals = np.maximum(vals, 0.0)
    ang = math.degrees(math.atan2(vecs[1, 1], vecs[0, 1]))
    ax.add_patch(Ellipse(mean, 2 * k * math.sqrt(vals[1]), 2 * k * math.sqrt(vals[0]), angle=ang, fill=False, **kw))


def slam_figure(run, path, reference_label: str = "GPS", aligned: bool = True) -> None:
    """Two panels: paths and map (left), position error against time (right)."""
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(14, 6.2), gridspec_kw={"width_ratios": [1.6, 1]})
    al = run.alignment
    poses = run.poses[:, :2]
    dr = run.dead_reckoning[:, :2]
    lms = run.landmarks[:, :2] if run.landmarks.size else np.empty((0, 2))
    covs = run.landmark_covs
    if aligned and "rotation" in al:
        Rm = np.asarray(al["rotation"])
        tv = np.asarray(al["translation"])
        poses = poses @ Rm.T + tv
        lms = lms @ Rm.T + tv
        covs = np.array([Rm @ c[:2, :2] @ Rm.T for c in covs]) if len(covs) else covs
    ref = run.reference
    ax.plot(ref[:, 0], ref[:, 1], ".", color="#999999", ms=2, label=reference_label)
    ax.plot(dr[:, 0], dr[:, 1], "-", color="#e41a1c", lw=0.8, alpha=0.7, label="dead reckoning")
    name = {"isam2": "iSAM2 (smoothed)"}.get(getattr(run, "backend", "ekf"), "EKF-SLAM")
    ax.plot(poses[:, 0], poses[:, 1], "-", color="#377eb8", lw=1.0, label=name)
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
    err = np.linalg.norm(est - ref, axis=1)
    ax2.plot(run.reference_t - run.t[0], err, "-", color="#377eb8", lw=0.8)
    ax2.set_xlabel(labels.TIME)
    ax2.set_ylabel(f"position error against {reference_label} (m)")
    ax2.set_title(f"median {np.median(err):.2f} m, 95th percentile {np.percentile(err, 95):.2f} m", fontsize=10)
    ax2.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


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

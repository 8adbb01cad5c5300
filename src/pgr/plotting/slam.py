"""EKF-SLAM figures: the estimated path over the reference (GPS or ground truth), dead reckoning,
the map with its covariance ellipses, and the error along the run."""

from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Ellipse  # noqa: E402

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
    ax.plot(poses[:, 0], poses[:, 1], "-", color="#377eb8", lw=1.0, label="EKF-SLAM")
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
    # keep the view on the reference and the estimate, not on a dead reckoning that wandered off
    both = np.vstack([ref, poses])
    lo, hi = both.min(axis=0), both.max(axis=0)
    pad = 0.08 * (hi - lo).max()
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    m = run.metrics
    ax.set_title(
        f"{run.dataset}: RMS error {m['position_rmse_m']:.2f} m (dead reckoning {m['dead_reckoning_rmse_m']:.2f} m)"
        + ("; ellipses 3 sigma" if len(lms) else ""),
        fontsize=10,
    )
    ax.legend(loc="best", fontsize=8)
    est = np.column_stack(
        [np.interp(run.reference_t, run.t, poses[:, 0]), np.interp(run.reference_t, run.t, poses[:, 1])]
    )
    err = np.linalg.norm(est - ref, axis=1)
    ax2.plot(run.reference_t - run.t[0], err, "-", color="#377eb8", lw=0.8)
    ax2.set_xlabel("time (s)")
    ax2.set_ylabel(f"position error against {reference_label} (m)")
    ax2.set_title(f"median {np.median(err):.2f} m, 95th percentile {np.percentile(err, 95):.2f} m", fontsize=10)
    ax2.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)

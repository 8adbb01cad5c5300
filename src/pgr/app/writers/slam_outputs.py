"""The outputs of a SLAM run (EKF or iSAM2) on a dataset or a bag: ``summary.json``, ``path.csv``,
``pose_cov.csv``, ``map.csv``."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pgr.app.writers.outputs import write_csv, write_summary

__all__ = ["write_slam_outputs"]


def _filter_kernel(run) -> dict:
    """``filter_kernel``: where the EKF's parts ran, ``{"scans": "C" | "NumPy: why", "odometry": "C" | "Python:
    why"}`` (:mod:`pgr.library.estimation.kernel`; the run's seconds depend on it, so the summary says which ran);
    empty for a smoother, whose summary has every key of the EKF's."""
    return {"filter_kernel": dict(run.kernel)}


def write_slam_outputs(run, out: Path) -> dict:
    """summary.json, path.csv, pose_cov.csv and map.csv of a dataset run
    (:class:`pgr.studies.dataset_runs.SlamRun`, :class:`pgr.library.results.Result`); returns the summary.

    ``path.csv`` times are the dataset's seconds less ``summary["time_origin_s"]`` (MRCLAM: the Unix
    time of the first odometry record; Victoria Park and bags: 0, their times are kept as they are).
    ``pose_cov.csv`` holds the filter's 3x3 pose covariance where the run kept it (``t`` and the six
    entries ``xx, xy, xphi, yy, yphi, phiphi``). The figure (``slam.png``) is
    :func:`pgr.app.plotting.slam.slam_figure`."""

    m = run.metrics
    summary = {
        "dataset": run.dataset,
        "backend": run.backend,
        "mode": run.mode,
        "position_rmse_m": m["position_rmse_m"],
        "dead_reckoning_rmse_m": m["dead_reckoning_rmse_m"],
        "landmarks": int(run.landmarks.shape[0]),
        "steps": int(run.counts.get("predictions", 0)),
        "odometry_records": int(run.t.size),
        "scans": int(run.counts.get("scans", 0)),
        "seconds": run.seconds,
        **_filter_kernel(run),
        "time_origin_s": float(run.time_origin),
        **{k: v for k, v in m.items() if k not in ("position_rmse_m", "dead_reckoning_rmse_m")},
        "alignment": run.alignment.get("method", ""),
        "counts": run.counts,
    }
    write_summary(out / "summary.json", summary)
    cols = [run.t, run.poses, run.dead_reckoning]
    header = "t,x,y,phi,dr_x,dr_y,dr_phi"
    online = run.online
    if online is not None:  # the smoother's estimate as the data arrived, beside the smoothed path
        cols.append(online)
        header += ",online_x,online_y,online_phi"
    np.savetxt(out / "path.csv", np.column_stack(cols), delimiter=",", header=header, comments="", fmt="%.6f")
    covs = np.asarray(run.pose_covs, dtype=float).reshape(-1, 3, 3)
    iu = np.triu_indices(3)
    np.savetxt(
        out / "pose_cov.csv",
        np.column_stack([np.asarray(run.cov_t, dtype=float).reshape(-1), covs[:, iu[0], iu[1]]]),
        delimiter=",",
        header="t,xx,xy,xphi,yy,yphi,phiphi",
        comments="",
        fmt="%.9g",
    )
    lm = run.landmarks
    rows = [
        [str(lab), *(f"{v:.6f}" for v in lm[j]), *(f"{v:.6g}" for v in np.sqrt(np.diag(run.landmark_covs[j])))]
        for j, lab in enumerate(run.labels)
    ]
    names = ["label", "x", "y"] + (["s"] if lm.shape[1] == 3 else [])
    write_csv(out / "map.csv", names + [f"std_{n}" for n in names[1:]], rows)
    return summary

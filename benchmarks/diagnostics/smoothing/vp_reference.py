"""Victoria Park: how much of the path error against GPS is the estimate's shape and how much the GPS.

    python benchmarks/diagnostics/smoothing/vp_reference.py [ekf,isam2]

For each back end (the whole run, default settings) and each of its paths (the smoothed path; iSAM2's
online estimate too): the path RMS after today's rigid fit, after an affine fit (with its singular
values and the residual of a rigid fit between the path and its own affine image: what a stretch alone
costs a rigid fit), and the GPS steps: consecutive fixes whose displacement exceeds the odometry's
distance over the same interval by more than 2 m (the car cannot jump; the receiver changes solution),
with the share of the squared error carried by fixes more than 5 m off.
"""

from __future__ import annotations

import math
import os
import sys

import numpy as np

from pgr.estimation.datasets import load_victoria_park
from pgr.estimation.runs import interp_xy, rigid_align, rmse, run_victoria_park

DATA = os.environ.get("PGR_DATA", "../shared/data")


def shape(t, path, gt_t, gps) -> dict:
    P = interp_xy(t, path, gt_t)
    Rm, tv = rigid_align(P, gps)
    err = np.linalg.norm(P @ Rm.T + tv - gps, axis=1)
    X = np.column_stack([P, np.ones(len(P))])
    coef, *_ = np.linalg.lstsq(X, gps, rcond=None)
    U, sv, _ = np.linalg.svd(coef[:2].T)
    Q = X @ coef
    R2, t2 = rigid_align(P, Q)
    big = err > 5.0
    return {
        "rigid_m": rmse(P @ Rm.T + tv, gps),
        "affine_m": rmse(Q, gps),
        "singular_values": [round(float(v), 4) for v in sv],
        "stretch_axis_deg": round(math.degrees(math.atan2(U[1, 0], U[0, 0])) % 180.0, 1),
        "rigid_fit_of_its_affine_image_m": rmse(P @ R2.T + t2, Q),
        "fixes_over_5_m": int(big.sum()),
        "their_share_of_the_squared_error": float((err[big] ** 2).sum() / (err**2).sum()),
        "rigid_without_them_m": float(np.sqrt(np.mean(err[~big] ** 2))),
    }


def main() -> None:
    backends = (sys.argv[1] if len(sys.argv) > 1 else "ekf,isam2").split(",")
    d = load_victoria_park(os.path.join(DATA, "victoria_park"))
    for b in backends:
        r = run_victoria_park(d, backend=b)
        t, G = r.reference_t, r.reference
        paths = [("smoothed" if b == "isam2" else "filtered", r.poses)]
        if r.online is not None:
            paths.append(("online", r.online))
        for name, path in paths:
            print(b, name, shape(r.t, path, t, G))
    # GPS steps against the odometry (the same fixes as the metric: jumps already rejected)
    r_t, G = r.reference_t, r.reference
    dist = np.interp(
        r_t, d.odometry_time, np.concatenate([[0.0], np.cumsum(np.abs(d.speed[:-1]) * np.diff(d.odometry_time))])
    )
    step = np.linalg.norm(np.diff(G, axis=0), axis=1) - np.diff(dist)
    s = np.flatnonzero(step > 2.0)
    print(
        f"GPS steps (> 2 m beyond the odometry's distance between consecutive fixes): {len(s)}; sizes (m):",
        [round(float(v), 1) for v in np.sort(step[s])[::-1][:20]],
    )


if __name__ == "__main__":
    main()

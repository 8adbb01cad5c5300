import os

import numpy as np

from pgr.estimation.datasets import load_mrclam

DATA = os.environ.get("PGR_DATA", "../shared/data")  # the folder of mrclam/ and victoria_park/

for k in [4, 5]:
    d = load_mrclam(DATA + "/mrclam/MRCLAM_Dataset6", k)
    o = d.odometry
    gt = d.groundtruth
    th = np.unwrap(gt[:, 3])
    t = o[:, 0]
    dt = np.diff(t)
    cum = np.concatenate([[0], np.cumsum(o[:-1, 2] * dt)])
    cumv = np.concatenate([[0], np.cumsum(o[:-1, 1] * dt)])
    gx = np.interp(np.arange(0, 12, 0.5), gt[:, 0], gt[:, 1])
    gy = np.interp(np.arange(0, 12, 0.5), gt[:, 0], gt[:, 2])
    dist = np.concatenate([[0], np.cumsum(np.hypot(np.diff(gx), np.diff(gy)))])
    print("robot", k)
    for i, T in enumerate(np.arange(0, 12, 0.5)):
        print(
            f"  t {T:4.1f} cmd_turn {np.interp(T, t, cum):+.3f} vic_turn {np.interp(T, gt[:, 0], th) - np.interp(0, gt[:, 0], th):+.3f}  cmd_dist {np.interp(T, t, cumv):.3f} vic_dist {dist[i]:.3f}  w {np.interp(T, t, o[:, 2]):+.3f} v {np.interp(T, t, o[:, 1]):.3f}"
        )

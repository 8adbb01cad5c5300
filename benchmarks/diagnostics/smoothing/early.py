import os

import numpy as np

from pgr.estimation.datasets import load_mrclam

DATA = os.environ.get("PGR_DATA", "../shared/data")  # the folder of mrclam/ and victoria_park/

for k in [1, 2, 3, 4, 5]:
    d = load_mrclam(DATA + "/mrclam/MRCLAM_Dataset6", k)
    o = d.odometry
    gt = d.groundtruth
    th = np.unwrap(gt[:, 3])
    tf = d.measurements[0, 0]
    res = []
    for lag in [0.0, 0.1, 0.2, 0.3, 0.5, 0.8, 1.0]:
        for ts in [0.9, 0.97, 1.0]:
            t = o[:, 0] + lag
            dt = np.diff(t)
            w = o[:-1, 2] * ts
            cum = np.concatenate([[0], np.cumsum(w * dt)])
            T = tf
            odo = np.interp(T, t, cum) - np.interp(o[0, 0] + 0.2, t, cum)  # from the estimator's t0 (lag 0.2)
            vic = np.interp(T, gt[:, 0], th) - np.interp(o[0, 0] + 0.2, gt[:, 0], th)
            res.append((lag, ts, round(odo - vic, 3)))
    print(k, tf, res)
    # print first seconds of commands
    sel = o[:, 0] < tf
    print(
        "  cmd times w!=0 first:",
        o[np.flatnonzero(np.abs(o[:, 2]) > 1e-6)[:1], 0],
        "v!=0 first:",
        o[np.flatnonzero(np.abs(o[:, 1]) > 1e-6)[:1], 0],
    )
    tg = gt[:, 0]
    dth = np.abs(th - th[0])
    i = np.flatnonzero(dth > 0.01)[:1]
    print("  vicon turn starts", tg[i])

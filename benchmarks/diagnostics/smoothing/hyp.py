import os

import numpy as np

from pgr.estimation.datasets import load_mrclam
from pgr.estimation.runs import MRCLAMConfig

DATA = os.environ.get("PGR_DATA", "../shared/data")  # the folder of mrclam/ and victoria_park/

cfg = MRCLAMConfig()
for k in [1, 2, 3, 4, 5]:
    d = load_mrclam(DATA + "/mrclam/MRCLAM_Dataset6", k)
    o = d.odometry.copy()
    o[:, 0] += cfg.odometry_lag
    o[:, 1] *= cfg.speed_scale
    o[:, 2] *= cfg.turn_scale
    gt = d.groundtruth
    m = d.measurements
    tf = m[0, 0]
    t0 = o[0, 0]
    th = np.unwrap(gt[:, 3])

    def vic(t):
        return np.interp(t, gt[:, 0], th)

    dt = np.diff(o[:, 0])
    # integrated heading up to tf
    for T in [tf, 30, 120, 600]:
        sel = o[:-1, 0] < T
        w = o[:-1, 2][sel]
        ddt = np.minimum(dt[sel], np.maximum(T - o[:-1, 0][sel], 0))
        odo_turn = float(np.sum(w * ddt))
        abs_turn = float(np.sum(np.abs(w) * ddt))
        vic_turn = vic(T) - vic(t0)
        dur = T - t0
        print(
            f"r{k} T={T:6.1f} odo {odo_turn:+.3f} vicon {vic_turn:+.3f} err {odo_turn - vic_turn:+.3f} |turn| {abs_turn:.2f} "
            f"scale needed {vic_turn / odo_turn if abs(odo_turn) > 1e-3 else float('nan'):.3f} bias needed {(vic_turn - odo_turn) / dur:+.4f} rad/s"
        )

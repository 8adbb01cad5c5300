import os

import numpy as np

from pgr.estimation.datasets import load_mrclam
from pgr.estimation.runs import MRCLAMConfig

DATA = os.environ.get("PGR_DATA", "../shared/data")  # the folder of mrclam/ and victoria_park/

cfg = MRCLAMConfig()
W = 5.0
for k in [1, 2, 3, 4, 5]:
    d = load_mrclam(DATA + "/mrclam/MRCLAM_Dataset6", k)
    o = d.odometry.copy()
    o[:, 0] += cfg.odometry_lag
    o[:, 1] *= cfg.speed_scale
    o[:, 2] *= cfg.turn_scale
    gt = d.groundtruth
    th = np.unwrap(gt[:, 3])
    t = o[:, 0]
    dt = np.diff(t)
    w = o[:-1, 2]
    v = o[:-1, 1]
    cumw = np.concatenate([[0], np.cumsum(w * dt)])
    cumd = np.concatenate([[0], np.cumsum(v * dt)])
    edges = np.arange(t[0], t[-1], W)
    ow = np.diff(np.interp(edges, t, cumw))
    vw = np.diff(np.interp(edges, gt[:, 0], th))
    gx = np.interp(edges, gt[:, 0], gt[:, 1])
    gy = np.interp(edges, gt[:, 0], gt[:, 2])
    vd = np.hypot(np.diff(gx), np.diff(gy))
    od = np.diff(np.interp(edges, t, cumd))
    ok = np.abs(vw - ow) < 1.0
    A = np.column_stack([ow[ok], np.full(ok.sum(), W)])
    (s, b), *_ = np.linalg.lstsq(A, vw[ok], rcond=None)
    s_only = float(ow[ok] @ vw[ok] / (ow[ok] @ ow[ok]))
    sv = float(od @ vd / (od @ od))
    # first 20 s only
    f = edges[:-1] < t[0] + 20
    print(
        f"r{k}: turn scale (rel. to 0.97) {s_only:.3f}; with bias: scale {s:.3f} bias {b:+.4f} rad/s; speed scale rel. {sv:.3f}; first-20s windows turn err {np.round(vw[f] - ow[f], 3)}"
    )

import os

import numpy as np

from pgr.estimation.datasets import load_mrclam

DATA = os.environ.get("PGR_DATA", "../shared/data")  # the folder of mrclam/ and victoria_park/

D = {k: load_mrclam(DATA + "/mrclam/MRCLAM_Dataset6", k) for k in [1, 2, 3, 4, 5]}


def resp(t, w, lag, scale, a_up, a_dn, sub=0.01):
    # rate-limited follower of the command w (held from t_k to t_k+1), on a fine grid; returns cum turn at grid
    tg = np.arange(t[0], t[-1], sub)
    idx = np.searchsorted(t, tg - lag, side="right") - 1
    cmd = np.where(idx >= 0, w[np.clip(idx, 0, len(w) - 1)], 0.0) * scale
    out = np.empty_like(cmd)
    cur = 0.0
    for i, c in enumerate(cmd):
        d = c - cur
        lim = a_up * sub if abs(c) > abs(cur) and np.sign(c) * np.sign(cur) >= 0 else a_dn * sub
        cur += max(-lim, min(lim, d))
        out[i] = cur
    return tg, np.concatenate([[0], np.cumsum(out[:-1] * sub)])


def score(lag, scale, a_up, a_dn, W=1.0):
    errs = []
    first = []
    for k, d in D.items():
        o = d.odometry
        gt = d.groundtruth
        th = np.unwrap(gt[:, 3])
        tg, cum = resp(o[:, 0], o[:, 2], lag, scale, a_up, a_dn)
        e = np.arange(0.5, tg[-1] - 1, W)
        ow = np.diff(np.interp(e, tg, cum))
        vw = np.diff(np.interp(e, gt[:, 0], th))
        ok = np.abs(ow - vw) < 1
        errs.append(np.sqrt(np.mean((ow - vw)[ok] ** 2)))
        tf = d.measurements[0, 0]
        t0 = 0.2
        first.append(
            (np.interp(tf, tg, cum) - np.interp(t0, tg, cum))
            - (np.interp(tf, gt[:, 0], th) - np.interp(t0, gt[:, 0], th))
        )
    return np.round(errs, 4), np.round(first, 3)


print("today", score(0.2, 0.97, 1e9, 1e9))
for lag in [0.0, 0.1, 0.2]:
    for a in [1.0, 2.0, 4.0]:
        print("sym", lag, a, score(lag, 1.0, a, a))
for a_up, a_dn in [(1.0, 4.0), (1.0, 1e9), (2.0, 1e9), (0.5, 1e9)]:
    print("asym", 0.1, a_up, a_dn, score(0.1, 1.0, a_up, a_dn))

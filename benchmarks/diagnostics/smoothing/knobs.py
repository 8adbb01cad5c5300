import os
import sys
import time

import numpy as np

from pgr.estimation import smoothing as S
from pgr.estimation.datasets import load_mrclam
from pgr.estimation.runs import run_mrclam

DATA = os.environ.get("PGR_DATA", "../shared/data")  # the folder of mrclam/ and victoria_park/

BATCH = False
_orig = S.ISAM2Slam.estimate


def batch_estimate(self):
    if not BATCH:
        return _orig(self)
    g = self.gtsam
    graph = self.isam.getFactorsUnsafe()
    init = self.isam.calculateEstimate()
    p = g.LevenbergMarquardtParams()
    p.setRelativeErrorTol(1e-6)
    p.setMaxIterations(50)
    est = g.LevenbergMarquardtOptimizer(graph, init, p).optimize()
    nodes = np.array([[q.x(), q.y(), q.theta()] for q in (est.atPose2(self._X(i)) for i in range(self.n_nodes))])
    lms = np.array([est.atPoint2(self._L(j)) for j in range(self.n_landmarks)]).reshape(-1, 2)
    return nodes, lms


S.ISAM2Slam.estimate = batch_estimate
robots = [int(x) for x in sys.argv[1].split(",")]
D = {k: load_mrclam(DATA + "/mrclam/MRCLAM_Dataset6", k) for k in robots}
for spec in sys.argv[2:]:
    kw = {}
    BATCH = False
    for item in spec.split(","):
        if not item or item == "default":
            continue
        if item == "batch":
            BATCH = True
            continue
        k_, v_ = item.split("=")
        f = S.SmootherConfig.__dataclass_fields__[k_]
        kw[k_] = type(f.default)(v_) if not isinstance(f.default, bool) else v_ == "1"
    cfg = S.SmootherConfig(**kw)
    res = []
    cpu = 0
    for k, d in D.items():
        c = time.process_time()
        r = run_mrclam(d, "known", backend="isam2", smoother=cfg)
        cpu += time.process_time() - c
        res.append(r.metrics["position_rmse_m"])
    print(f"{spec:45s} " + " ".join(f"{x:.3f}" for x in res) + f"  mean {np.mean(res):.3f} cpu {cpu:.1f}", flush=True)

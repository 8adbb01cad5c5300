"""Victoria Park, iSAM2: its final graph solved once more to convergence (the ``final_batch`` choice).

    python benchmarks/diagnostics/smoothing/vpbatch.py

Runs ``run_victoria_park(backend="isam2")`` (``VICTORIA_PARK_SMOOTHER``), keeps the smoother, and on its
final graph compares iSAM2's own estimate with Levenberg-Marquardt after 1-10 iterations and to
convergence, Gauss-Newton and Dogleg: the graph's cost, the path RMS against GPS from the nodes (rigid fit,
the fixes the metric keeps) and the CPU time; then the time of the solution's marginals.
"""

from __future__ import annotations

import os
import time

import numpy as np

from pgr.estimation import smoothing as S
from pgr.estimation.datasets import load_victoria_park
from pgr.estimation.runs import interp_xy, rigid_align, rmse, run_victoria_park

DATA = os.environ.get("PGR_DATA", "../shared/data")
CAPTURED: list = []
_finish = S.ISAM2Slam.finish


def _capture(self, t, iterate=True):
    _finish(self, t, iterate)
    CAPTURED.append(self)


def main() -> None:
    S.ISAM2Slam.finish = _capture
    r = run_victoria_park(load_victoria_park(os.path.join(DATA, "victoria_park")), backend="isam2")
    print(f"run: position_rmse_m {r.metrics['position_rmse_m']:.4f}")
    sm = CAPTURED[-1]
    g = sm.gtsam
    graph = sm.isam.getFactorsUnsafe()
    est = sm.isam.calculateEstimate()  # iSAM2's own, whatever the final pass did
    node_t = np.asarray(sm.node_t)

    def path_rms(values) -> float:
        P = np.array([[values.atPose2(sm._X(i)).x(), values.atPose2(sm._X(i)).y(), 0.0] for i in range(sm.n_nodes)])
        E = interp_xy(node_t, P, r.reference_t)
        Rm, tv = rigid_align(E, r.reference)
        return rmse(E @ Rm.T + tv, r.reference)

    print(f"iSAM2: cost {graph.error(est):.1f} path {path_rms(est):.4f} m")
    runs = []
    for it in (1, 2, 3, 5, 10, 100):
        p = g.LevenbergMarquardtParams()
        p.setMaxIterations(it)
        runs.append((f"LM {it}", lambda p=p: g.LevenbergMarquardtOptimizer(graph, est, p)))
    runs.append(("Gauss-Newton", lambda: g.GaussNewtonOptimizer(graph, est, g.GaussNewtonParams())))
    runs.append(("Dogleg", lambda: g.DoglegOptimizer(graph, est, g.DoglegParams())))
    for name, make in runs:
        c0 = time.process_time()
        opt = make()
        v = opt.optimize()
        cpu = time.process_time() - c0
        print(
            f"{name}: cost {graph.error(v):.1f} path {path_rms(v):.4f} m iterations {opt.iterations()} cpu {cpu:.2f} s"
        )
    c0 = time.process_time()
    M = g.Marginals(graph, v)
    built = time.process_time() - c0
    for j in range(sm.n_landmarks):
        M.marginalCovariance(sm._L(j))
    for i in range(0, sm.n_nodes, max(1, sm.n_nodes // 100)):
        M.marginalCovariance(sm._X(i))
    print(f"marginals: build {built:.2f} s, queries {time.process_time() - c0 - built:.2f} s")


if __name__ == "__main__":
    main()

"""One iSAM2 and one landmark table that one robot, or several (a team), feed: :class:`SharedGraph`."""

from __future__ import annotations

import numpy as np

from pgr.library.estimation.smoothing.config import SmootherConfig, require_gtsam

__all__ = ["SharedGraph", "ROBOT_KEY_STRIDE"]


class SharedGraph:
    """One iSAM2 and one landmark table that several robots
    (:class:`pgr.library.estimation.smoothing.ISAM2Slam`) feed (a team).

    Each robot keeps its own pose chain (keys indexed by robot), preintegrator and start prior; the
    landmarks (by label), the factors waiting to be sent and iSAM2 itself are held here, so that a
    landmark one robot mapped is the same variable for every robot that reads it. An update sent by
    any robot sends everyone's waiting factors, and every robot then reads back its newest node.
    """

    def __init__(self, cfg: SmootherConfig | None = None) -> None:
        gtsam = require_gtsam()
        self.gtsam = gtsam
        self.cfg = cfg or SmootherConfig()
        params = gtsam.ISAM2Params()
        params.setRelinearizeThreshold(self.cfg.relinearize_threshold)
        params.relinearizeSkip = self.cfg.relinearize_skip
        params.setOptimizationParams(gtsam.ISAM2GaussNewtonParams(self.cfg.wildfire_threshold))
        self.isam = gtsam.ISAM2(params)
        self.graph = gtsam.NonlinearFactorGraph()
        self.values = gtsam.Values()
        self.labels: list = []
        self.index: dict = {}
        self.lm_cache: list[np.ndarray] = []  # latest landmark estimates (refreshed when in reach)
        self.lm_sent = 0  # landmarks 0 .. lm_sent - 1 are in iSAM2
        self.robots: list = []  # the ISAM2Slam robots that feed it
        self.updates = 0
        self.final = None  # SmootherConfig.final_batch: the batch solution (gtsam.Values) and its marginals
        self.marginals = None
        self.batch_iterations = 0

    def send(self) -> int:
        """One incremental update with everything waiting; returns the number of factors sent."""
        n = self.graph.size()
        self.isam.update(self.graph, self.values)
        self.updates += 1
        self.graph = self.gtsam.NonlinearFactorGraph()
        self.values = self.gtsam.Values()
        self.lm_sent = len(self.labels)
        self.final = self.marginals = None  # a batch solution stands only for the graph it solved
        return n

    def solve_batch(self, max_iterations: int = 100) -> None:
        """The whole graph by Levenberg-Marquardt from iSAM2's estimate (``SmootherConfig.final_batch``):
        ``final`` and ``marginals`` then stand for iSAM2's estimate and marginals in every result."""
        g = self.gtsam
        graph = self.isam.getFactorsUnsafe()
        p = g.LevenbergMarquardtParams()
        p.setMaxIterations(max_iterations)
        opt = g.LevenbergMarquardtOptimizer(graph, self.isam.calculateEstimate(), p)
        self.final = opt.optimize()
        self.batch_iterations = int(opt.iterations())
        self.marginals = g.Marginals(graph, self.final)

    def estimate(self):
        """The estimate of every variable: the batch solution after :meth:`solve_batch`, else iSAM2's."""
        return self.final if self.final is not None else self.isam.calculateEstimate()

    def marginal_covariance(self, key: int) -> np.ndarray:
        """The marginal covariance of one variable: of the batch solution after :meth:`solve_batch`, else
        iSAM2's."""
        src = self.marginals if self.marginals is not None else self.isam
        return np.asarray(src.marginalCovariance(key))


#: robot r's pose keys are symbol("x", i + r * ROBOT_KEY_STRIDE) (robot 0: symbol("x", i), as for one robot)
ROBOT_KEY_STRIDE = 1 << 40

"""Simulation engines around the Regulator: one run (:mod:`.single`), passage tracking
(:mod:`.passage`), the closed loop with an estimator and a sequence of goals (:mod:`.closed_loop`,
:mod:`.estimators`, :mod:`.goals`), their result type (:mod:`.result`) and a slow solve_ivp twin
(:mod:`.reference`). The batch engine for many robots is :mod:`pgr.library.simulation`."""

from pgr.library.simulation.result import ClosedLoopResult, SimulationResult
from pgr.library.simulation.single import simulate

__all__ = ["simulate", "SimulationResult", "ClosedLoopResult"]

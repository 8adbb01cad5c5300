"""A team in one iSAM2: :func:`team_smoother_loop`, several robots with known association, the landmarks
shared by label (see :mod:`pgr.library.estimation.smoothing`)."""

from __future__ import annotations

import heapq

from pgr.library.errors import ParameterError
from pgr.library.estimation.association import AssociationConfig
from pgr.library.estimation.blas import one_blas_thread
from pgr.library.estimation.inputs import SlamInputs
from pgr.library.estimation.smoothing.config import SmootherConfig
from pgr.library.estimation.smoothing.graph import SharedGraph
from pgr.library.estimation.smoothing.isam2 import ISAM2Slam
from pgr.library.estimation.smoothing.loop import N_COVS, RobotRun
from pgr.library.estimation.smoothing.result import SmootherResult

__all__ = ["team_smoother_loop", "RobotStream"]

#: one robot's inputs to :func:`team_smoother_loop`: its :class:`SlamInputs` (the settings and the landmarks
#: are the team's)
RobotStream = SlamInputs


def team_smoother_loop(
    streams: list[SlamInputs],
    cfg: SmootherConfig | None = None,
    association: AssociationConfig | None = None,
    n_covs: int = N_COVS,
) -> list[SmootherResult]:
    """:func:`pgr.library.estimation.smoothing.smoother_loop` for a team: several robots (one
    :class:`SlamInputs` each, on one time axis), known association, in one iSAM2.

    Each robot has its own pose chain, start prior and odometry; the landmarks (by label) are shared,
    so a robot's readings of a landmark another robot mapped constrain both. The robots' records are
    fed in time order (merged), online, as one robot's are. Returns one result per stream; each holds
    the shared map (the same landmarks in every result) and its own robot's counts.
    """
    if not streams:
        raise ParameterError("streams", 0, "at least one robot")
    for r, st in enumerate(streams):
        if not isinstance(st, SlamInputs):
            raise ParameterError(f"streams[{r}]", type(st).__name__, "a SlamInputs (pgr.library.estimation.inputs)")
        if st.labels is None:
            raise ParameterError(f"streams[{r}].labels", "missing", "one list of labels per scan (known association)")
    with one_blas_thread():
        cfg = cfg or SmootherConfig()
        shared = SharedGraph(cfg)
        runs = [
            RobotRun(ISAM2Slam(st, cfg, association, shared=shared, robot=r), st, cfg) for r, st in enumerate(streams)
        ]
        gens = [run.events() for run in runs]
        heap = []
        for r, g in enumerate(gens):
            t = next(g, None)
            if t is not None:
                heap.append((t, r))
        heapq.heapify(heap)
        while heap:  # the earliest pending event of any robot next (ties: the lower robot index)
            _, r = heapq.heappop(heap)
            t = next(gens[r], None)
            if t is not None:
                heapq.heappush(heap, (t, r))
        for run in runs:
            run.sm.finish(float(run.odo_t[-1]), iterate=False)
        for _ in range(cfg.final_iterations):
            shared.isam.update()
        if cfg.final_batch:
            shared.solve_batch()
            for run in runs:
                run.sm.counts["final_batch_iterations"] = shared.batch_iterations
        return [run.result(n_covs) for run in runs]

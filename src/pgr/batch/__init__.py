"""Many robots at once: the batch engine (:mod:`.engine`) with its C kernel (:mod:`.kernel`,
``batch.c``), the convergence atlas over a grid of starts (:mod:`.atlas`), Dask clusters
(:mod:`.cluster`) and ``pgr bench`` (:mod:`.bench`)."""

from .engine import ENGINES, OUTCOME_CODES, BatchResult, kernel_available, simulate_batch

__all__ = ["simulate_batch", "BatchResult", "kernel_available", "OUTCOME_CODES", "ENGINES"]

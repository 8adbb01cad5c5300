"""The classical laws beside PGR-O, and the physical yardstick (issue 12, items 3 and 4).

=======================  =========================================================================
``reeds_shepp``          Reeds-Shepp shortest paths: the length (OMPL, or our own solver) and the
                         pieces and samples of the path
``classical``            the polar-coordinate law (Aicardi et al. 1995), the Park-Kuipers graceful
                         law, pure pursuit on a Reeds-Shepp path; their parameter dataclasses
``batch``                :func:`simulate_baseline_batch`: many starts at once on pgr's models and rules
=======================  =========================================================================

This package sits beside :mod:`pgr.engines` (it uses the models, the rules and the run checks); it
never imports the configuration, I/O, plotting or the CLI.
"""

from ..geometry.reeds_shepp import (
    ReedsSheppPath,
    ompl_available,
    reeds_shepp_length,
    reeds_shepp_path,
    reeds_shepp_words,
)
from .batch import CONTROLLERS, OUTCOME_CODES, PARAMS, simulate_baseline_batch, summary
from .classical import GracefulGains, PolarGains, PursuitParams, graceful_law, polar_law, pursuit_law

__all__ = [
    "CONTROLLERS",
    "PARAMS",
    "OUTCOME_CODES",
    "simulate_baseline_batch",
    "summary",
    "PolarGains",
    "GracefulGains",
    "PursuitParams",
    "polar_law",
    "graceful_law",
    "pursuit_law",
    "ReedsSheppPath",
    "reeds_shepp_length",
    "reeds_shepp_path",
    "reeds_shepp_words",
    "ompl_available",
]

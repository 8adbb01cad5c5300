"""pgr: the Path-generating Regulator (PGR) family of controllers for nonholonomic mobile robots.

The reference implementation of J. Dai, *The Extended Path-generating Regulator for Control of
Nonholonomic Mobile Robots* (doctoral dissertation, Muroran Institute of Technology, 2015), with a
controller for real robot loops (:class:`Regulator`), simulators, scenario files, analysis tools
and a CLI (``pgr --help``).

The package has three tiers, each importing only the tiers below it (``docs/architecture.md``):
``pgr.library`` (the numerics: geometry, models, laws, analysis, the hybrid core, estimation,
datasets, simulation), ``pgr.studies`` (atlas, compare, bench, mission, dataset runs) and
``pgr.app`` (scenario files, writers, plotting, the report, the CLI). This module is the public
face: the names below, and :func:`load_scenario`, which reads a scenario file (imported on first use).

Importing :mod:`pgr` loads only the numerical core (NumPy).
"""

from pgr.library import __version__
from pgr.library.errors import ParameterError, PgrError, ScenarioError
from pgr.library.geometry.pose import wrap
from pgr.library.hybrid.events import Event, EventKind, Outcome, Status
from pgr.library.hybrid.regulator import Command, Regulator, RegulatorConfig, regulator_step
from pgr.library.hybrid.rules import Termination
from pgr.library.hybrid.state import RegulatorState
from pgr.library.hybrid.switching import SwitchingConfig
from pgr.library.laws.pgr_origin import PGROrigin, PGROriginGains
from pgr.library.laws.registry import LAWS
from pgr.library.models import Car, Unicycle
from pgr.library.simulation.batch import BatchResult, simulate_batch
from pgr.library.simulation.result import SimulationResult
from pgr.library.simulation.settings import RunSpec
from pgr.library.simulation.single import simulate


def load_scenario(source):
    """The scenario file ``source`` (a path, or the name of a shipped scenario: ``"fig5-5"``), parsed and
    checked (:class:`pgr.app.config.scenario.Scenario`); ``load_scenario(...).regulator(goal=...)`` is its
    controller for a robot loop. A bad file is a :class:`ScenarioError` naming the key."""
    from pgr.app.config.scenario import load_scenario_or_builtin

    return load_scenario_or_builtin(source)


__all__ = [
    "Regulator",
    "RegulatorConfig",
    "RegulatorState",
    "regulator_step",
    "RunSpec",
    "simulate_batch",
    "BatchResult",
    "Command",
    "Status",
    "Car",
    "Unicycle",
    "PGROrigin",
    "PGROriginGains",
    "SwitchingConfig",
    "Termination",
    "simulate",
    "load_scenario",
    "SimulationResult",
    "Event",
    "EventKind",
    "Outcome",
    "ParameterError",
    "PgrError",
    "ScenarioError",
    "LAWS",
    "wrap",
    "__version__",
]

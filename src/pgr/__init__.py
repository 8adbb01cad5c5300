"""pgr: the Path-generating Regulator (PGR) family of controllers for nonholonomic mobile robots.

The reference implementation of J. Dai, *The Extended Path-generating Regulator for Control of
Nonholonomic Mobile Robots* (doctoral dissertation, Muroran Institute of Technology, 2015), with a
controller for real robot loops (:class:`Regulator`), simulators, scenario files, analysis tools
and a CLI (``pgr --help``).

The package, bottom to top (a layer imports only the layers below it; a test reads the imports):

=====================  ===========================================================================
``errors``, ``params`` bad-input errors; one declaration per parameter
``native``             building, caching and loading the C sources (the kernels of ``batch``, ``estimation``)
``geometry``, ``models`` poses, the angle wrap, frames, passages, Reeds-Shepp paths; the models, exact arc
``laws``               PGR-O, PGR-S, the PGR-A frames
``analysis``           Chapters 5-6: singular surfaces, turning circles, F(theta), regions, restarts
``hybrid``             the rules, events, gain switching, the complete strategy, the :class:`Regulator`
``estimation``         EKF-SLAM, the laser, circle features, data association, datasets
``engines``            the single run, passage tracking, the closed loop and its goals
``baselines``          the classical posture laws (polar, graceful, Reeds-Shepp + pure pursuit)
``batch``              the batch engine, its C kernel, the atlas, Dask, ``pgr bench``, ``pgr compare``
``mission``            the survey mission of Section 1.1
``config``             scenario and mission files (TOML)
``io``                 summaries, CSV, scans, ROS 2 bags
``plotting``           figures (matplotlib, imported on demand)
``reproduction``       ``pgr reproduce``: every study into one report
``cli``                the ``pgr`` command, a module per command
=====================  ===========================================================================

Importing :mod:`pgr` loads only the numerical core (NumPy).
"""

from .engines.result import SimulationResult
from .engines.single import simulate
from .errors import ParameterError, PgrError, ScenarioError
from .geometry.pose import wrap
from .hybrid.events import Event, EventKind, Outcome, Status
from .hybrid.regulator import Command, Regulator
from .hybrid.rules import Termination
from .hybrid.switching import SwitchingConfig
from .laws.pgr_origin import PGROrigin, PGROriginGains, lyapunov, pgr_origin_car, pgr_origin_unicycle
from .models import Car, Unicycle

__version__ = "0.2.0"

__all__ = [
    "Regulator",
    "Command",
    "Status",
    "Car",
    "Unicycle",
    "PGROrigin",
    "PGROriginGains",
    "SwitchingConfig",
    "Termination",
    "simulate",
    "SimulationResult",
    "Event",
    "EventKind",
    "Outcome",
    "ParameterError",
    "PgrError",
    "ScenarioError",
    "lyapunov",
    "pgr_origin_car",
    "pgr_origin_unicycle",
    "wrap",
    "__version__",
]

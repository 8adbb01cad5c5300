"""pgr: the Path-generating Regulator (PGR) family of controllers for nonholonomic mobile robots.

The reference implementation of J. Dai, *The Extended Path-generating Regulator for Control of
Nonholonomic Mobile Robots* (doctoral dissertation, Muroran Institute of Technology, 2015), with a
simulator, scenario files, analysis tools and a CLI (``pgr --help``).

Importing :mod:`pgr` loads only the numerical core (NumPy); plotting lives in :mod:`pgr.plotting`
and is imported only by the CLI or on request.
"""

from .controllers import PGROriginGains, lyapunov, pgr_origin_car, pgr_origin_unicycle
from .errors import ParameterError, PgrError, ScenarioError
from .models import Car, Unicycle
from .simulation import Event, PGROrigin, SimulationResult, Termination, simulate

__version__ = "0.1.0"

__all__ = [
    "Car",
    "Event",
    "PGROrigin",
    "PGROriginGains",
    "ParameterError",
    "PgrError",
    "ScenarioError",
    "SimulationResult",
    "Termination",
    "Unicycle",
    "lyapunov",
    "pgr_origin_car",
    "pgr_origin_unicycle",
    "simulate",
    "__version__",
]

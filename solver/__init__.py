"""gallop's solver: the thesis's reduced model of a multi-span sagging cable on suspension strings.

Imports no viewer or recording library. Entry points: `load_scenario`, `Simulation`, `solve_statics`.
"""

from . import nb_cache  # noqa: F401  first: numba's cache locators for the compiled modules
from .errors import GallopError, InputError, SimulationError, StabilityError
from .frames import Frame, LineGeometry, RunInfo
from .line import LineParams, Statics, solve_statics
from .scenario import Scenario, load_scenario, shipped_names
from .simulation import RunStats, Simulation

__version__ = "0.1.0"

__all__ = [
    "Frame",
    "GallopError",
    "InputError",
    "LineGeometry",
    "LineParams",
    "RunInfo",
    "RunStats",
    "Scenario",
    "Simulation",
    "SimulationError",
    "StabilityError",
    "Statics",
    "load_scenario",
    "shipped_names",
    "solve_statics",
]

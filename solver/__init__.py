"""gallop's solver: the thesis's reduced model of a multi-span sagging cable on suspension strings.

Imports no viewer or recording library. Entry points: `load_scenario`, `Simulation`, `solve_statics`.
"""

import importlib

from solver import nb_cache  # noqa: F401  first: numba's cache folder, keyed on the kernels' sources
from solver.errors import GallopError, InputError, SimulationError, StabilityError

#: Loaded on first use (PEP 562): `import solver` (which `solver.errors` implies, and so every command's
#: error handling) imports neither numpy nor scipy nor the kernels.
_LAZY = {
    "Frame": "run.frames",
    "LineGeometry": "run.frames",
    "RunInfo": "run.frames",
    "RunStats": "run.stats",
    "LineParams": "model.statics",
    "Statics": "model.statics",
    "solve_statics": "model.statics",
    "Scenario": "scenario.parse",
    "load_scenario": "scenario.parse",
    "shipped_names": "scenario.parse",
    "Simulation": "run.simulation",
    "LineSimulation": "run.sections",
    "simulate": "run.sections",
}


def __getattr__(name: str):
    if name not in _LAZY:
        raise AttributeError(f"module 'solver' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"solver.{_LAZY[name]}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_LAZY})


__version__ = "0.1.0"

__all__ = [
    "Frame",
    "GallopError",
    "InputError",
    "LineSimulation",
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
    "simulate",
    "shipped_names",
    "solve_statics",
]

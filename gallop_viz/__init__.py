"""gallop's consumers of solver frames: sinks (CSV, viewers, recordings) and the command line."""

import solver.nb_cache  # noqa: F401  numba's cache locators, before the compiled modules here load

__version__ = "0.1.0"

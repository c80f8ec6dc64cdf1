"""gallop's consumers of solver frames: sinks (CSV, viewers, recordings) and the command line.

Light to import (the command line's start depends on it): every heavy library loads in the module
that needs it."""

__version__ = "0.1.0"

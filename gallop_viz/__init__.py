"""gallop's consumers of solver frames: sinks (CSV, viewers, recordings) and the command line."""

__version__ = "0.1.0"

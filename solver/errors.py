"""Errors that the command line turns into one-line messages (no traceback)."""


class GallopError(Exception):
    """Base class: a problem the user can fix, described in one line."""


class InputError(GallopError, ValueError):
    """A parameter, scenario or option is invalid; the message names it and the allowed range."""


class StabilityError(GallopError):
    """The time step breaks the scheme's stability limit."""


class SimulationError(GallopError):
    """The run produced non-finite values or left the model's range; frames before it are valid."""

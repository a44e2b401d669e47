"""The exceptions every layer shares: one class for each kind of stop."""
from __future__ import annotations


class ParameterError(ValueError):
    """A parameter is missing, of the wrong type or outside its accepted range.  Its message names
    the parameter, its unit and the accepted range; it is raised before any work starts."""


class Interrupted(Exception):
    """A run or a study stopped before its end (Ctrl-C, SIGTERM or a stop request) at a
    consistent point.  ``state``: what can be resumed (a scenario run's state), or None when
    everything finished is already stored (a calibration study)."""

    def __init__(self, message: str, state=None):
        super().__init__(message)
        self.state = state

"""Exception types shared by every layer.

The CLI maps :class:`InputError` (and subclasses) to exit code 2 with a one-line message and no
traceback; :class:`RunFailure` to exit code 1. Messages must name the file, key path or line and
say what is expected, so a user can act on them.
"""

from __future__ import annotations


class RailquakeError(Exception):
    """Base class of all errors raised on purpose by railquake."""


class InputError(RailquakeError):
    """Bad user input: a config, record, results file or option. CLI exit code 2."""


class RecordError(InputError):
    """A ground-motion record could not be read or is malformed (names the file and line)."""


class ConfigError(InputError):
    """A study configuration is invalid (``FILE:LINE: key.path: what is wrong, expected``)."""


class ResultsError(InputError):
    """A results file is missing, unreadable or not a railquake results file."""


class ParameterError(InputError):
    """A physical or numerical parameter is impossible (names the parameter)."""


class RunFailure(RailquakeError):
    """A computation failed (diverged, did not converge). CLI exit code 1."""


class RunDiverged(RunFailure):
    """A run diverged: a train displacement passed ``solver.divergence_m`` from its static state,
    or became NaN (``time_s``: the record time [s] it happened at; ``pga_g``: the run's amplitude
    [g]). A limit search counts it as unsafe or fails the case (``search.on_diverged``)."""

    def __init__(self, message: str, time_s: float = float("nan"), pga_g: float = float("nan")):
        super().__init__(message)
        self.time_s = time_s
        self.pga_g = pga_g


class LockHeld(RailquakeError):
    """Another ``rq run`` holds the lock on the output file. CLI exit code 75."""

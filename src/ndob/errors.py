"""Exceptions raised by ndob.

Every error that reaches a user names the problem and what to do about it. The CLI prints
`NdobError` messages on one line and exits non-zero, without a traceback.
"""

from __future__ import annotations

from typing import Any


class NdobError(Exception):
    """Base class of every error ndob raises on purpose."""


class ConfigError(NdobError, ValueError):
    """A scenario file, design or argument is invalid (unknown key, wrong type, bad value)."""


class UnstableSampledLoop(ConfigError):
    """A sampled-data loop whose continuous-time form is stable is predicted unstable by its
    discretisation (`ndob.analysis.sampled`). Studies and sweeps run such a case anyway, so
    that it is reported as diverged with this prediction beside it."""


class ShapeError(NdobError, ValueError):
    """An array has the wrong shape or contains non-finite values."""


class ModelError(NdobError, ValueError):
    """A robot model cannot be built (missing file, unknown frame, malformed table)."""


class IdentificationError(NdobError, ValueError):
    """A log cannot identify what was asked: a joint that never moves, too few samples, a
    rank-deficient regressor, a solver that failed. The message names the parameters the
    data cannot see, or the solver's status; nothing is fitted silently."""


class ArgumentTypeError(NdobError, TypeError):
    """An argument of the wrong kind (a plant that is None, a bare law where a controller is
    expected); the message says what was expected and how to get it."""


class OutputError(NdobError, OSError):
    """A result cannot be written (the output folder is a file, the disk is full, ...)."""


class SimulationDiverged(NdobError, RuntimeError):
    """The closed loop produced a non-finite or out-of-bound state.

    `partial` holds the result up to the last good sample, so nothing computed is lost.
    """

    def __init__(self, message: str, time: float, variable: str, partial: Any = None) -> None:
        super().__init__(message)
        self.time = time
        self.variable = variable
        self.partial = partial

"""The exception taxonomy of jostle.

Every error raised on bad input is a :class:`JostleError`; those that are bad input are also
``ValueError`` so that generic callers can catch them.  Messages name the thing, what was expected
and what was found.
"""

from __future__ import annotations

__all__ = [
    "ConvergenceError",
    "InfeasibleError",
    "JostleError",
    "MissingDependencyError",
    "ModelValidationError",
    "ParameterError",
    "StateLimitError",
    "TaskFileError",
]


class JostleError(Exception):
    """Base class of every error jostle raises on purpose."""


class ModelValidationError(JostleError, ValueError):
    """A task, model, sensor or strategy violates an invariant (bad input)."""


class TaskFileError(ModelValidationError):
    """A task file could not be read: the message names the file, the entry and the value."""


class ParameterError(JostleError, ValueError):
    """A numerical parameter or option is outside its admissible range (bad input)."""


class InfeasibleError(JostleError, ValueError):
    """A plan was asked for that does not exist (e.g. no guaranteed strategy from K0)."""


class ConvergenceError(JostleError, RuntimeError):
    """A solver stopped before its stopping rule certified the answer.

    Attributes
    ----------
    n_iter : int
        Iterations performed.
    gap : float
        The remaining certified gap (upper - lower, or a residual bound).
    tol : float
        The tolerance that was asked for.
    """

    def __init__(self, message: str, *, n_iter: int = 0, gap: float = float("nan"),
                 tol: float = float("nan")) -> None:
        super().__init__(message)
        self.n_iter = n_iter
        self.gap = gap
        self.tol = tol


class StateLimitError(JostleError, RuntimeError):
    """A product construction exceeded ``max_states``; carries the count reached."""

    def __init__(self, message: str, *, n_states: int = 0) -> None:
        super().__init__(message)
        self.n_states = n_states


class MissingDependencyError(JostleError, ImportError):
    """An optional dependency is needed; the message names the extra to install."""

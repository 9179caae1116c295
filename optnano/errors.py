"""The exceptions optnano raises.

Every exception is rooted in :class:`OptnanoError` and is also a built-in, so callers may catch
either.  The command line maps :class:`InputError` to exit status 2 and :class:`SolveError` to
exit status 3 (see ``CONTRACT.md``).
"""

from __future__ import annotations

__all__ = [
    "OptnanoError",
    "InputError",
    "DataError",
    "ModelError",
    "SolveError",
    "NotConvergedError",
    "PoorFitError",
    "InfeasibleError",
    "UnboundedError",
]


class OptnanoError(Exception):
    """Root of every error optnano raises on purpose."""


class InputError(OptnanoError, ValueError):
    """The input is invalid: unreadable file, bad column, NaN, unknown name, bad option.

    Exit status 2 on the command line.
    """


class DataError(InputError):
    """Frequency-response or other data that fails validation (file, row and problem named)."""


class ModelError(InputError):
    """A model document, problem file or model specification that is invalid."""


class SolveError(OptnanoError, RuntimeError):
    """The input is valid but the problem cannot be solved as asked.

    Exit status 3 on the command line.
    """


class NotConvergedError(SolveError):
    """An iterative solver (IPOPT, least squares) did not converge."""


class PoorFitError(SolveError):
    """A fit converged but does not describe the data (no better than noise, or than the
    simplest estimate), or has unstable poles that were not asked for.

    Attributes
    ----------
    figures : dict
        The goodness-of-fit figures (residual, noise level, ...).
    """

    def __init__(self, message: str, figures: dict | None = None) -> None:
        super().__init__(message)
        self.figures = dict(figures or {})


class InfeasibleError(SolveError):
    """The constraints cannot all be met.

    Attributes
    ----------
    best : dict
        What the best attempt reached (for a tuner: its margins), for the error message.
    """

    def __init__(self, message: str, best: dict | None = None) -> None:
        super().__init__(message)
        self.best = dict(best or {})


class UnboundedError(SolveError):
    """The objective has no finite optimum: nothing in the problem limits it (for a tuner: a
    continuous loop without delay, where any crossover meets the margins)."""

"""What every controller structure provides: the family's enum, context and interface.

Each structure writes its response once, as log-magnitude and phase of C(j w), with arithmetic
that works alike on NumPy arrays and CasADi expressions (``optnano.plants.symbolic``).  The
tuner's decision variables are the logarithms of the (positive) parameters, so a parameter that
spans decades is as well scaled as one near 1, and positivity holds by construction.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from enum import Enum
from typing import Any, Sequence, Union

import numpy as np

from optnano.enums import parse_enum
from optnano.errors import InputError
from optnano.linsys.controller import Controller

__all__ = ["Structure", "StructureContext", "ControllerStructure", "ParamVector", "RATIOS",
           "freq_bounds"]

#: a structure's parameter vector: a NumPy array, a sequence of floats, or (symbolic
#: evaluation) a sequence of CasADi expressions
ParamVector = Union[Sequence[Any], np.ndarray]

#: corner frequencies of the starting points, relative to the candidate crossover
RATIOS = (0.1, 0.3, 1.0, 3.0, 10.0)


class Structure(str, Enum):
    """The controller structures of the contract's ``--structure``."""

    LAG_LEAD = "lag-lead"
    PID = "pid"
    LAG_LEAD_NOTCH = "lag-lead+notch"
    SMC = "smc"

    @classmethod
    def parse(cls, value: "str | Structure") -> "Structure":
        """From a command-line string; InputError lists the known names."""
        return parse_enum(cls, value, "--structure")


@dataclass(frozen=True)
class StructureContext:
    """What a structure needs to know to place its starting points and bounds.

    Attributes
    ----------
    w_min_rad_s, w_max_rad_s : float
        The design grid's range, rad/s (w_max is the Nyquist frequency for a digital loop).
    resonances_rad_s : tuple of float
        Lightly damped plant resonances (candidate notch frequencies), rad/s.
    ts_s : float or None
        Sample time, s (None: continuous).
    """

    w_min_rad_s: float
    w_max_rad_s: float
    resonances_rad_s: tuple[float, ...] = ()
    ts_s: float | None = None
    extra: dict[str, Any] = field(default_factory=dict)


class ControllerStructure(ABC):
    """A parametrised controller family.

    The decision variables are ``log(params)``.  Subclasses define the names, the response, the
    zeros/poles/gain, starting points, bounds and any linear constraints on the log-parameters.
    """

    structure: Structure

    @property
    @abstractmethod
    def names(self) -> tuple[str, ...]:
        """Parameter names, in order (all parameters are > 0)."""

    @abstractmethod
    def logpolar(self, w: Any, x: ParamVector, lx: ParamVector) -> tuple[Any, Any]:
        """(log |C(j w)|, arg C(j w)) for parameters ``x`` (and their logs ``lx``).

        ``w`` is in rad/s (array or CasADi vector); the phase is any continuous branch (only its
        cosine and sine are used).
        """

    @abstractmethod
    def controller(self, x: ParamVector) -> Controller:
        """Zeros/poles/gain for numeric parameters ``x``."""

    @abstractmethod
    def starts(self, wc_rad_s: float, ctx: StructureContext) -> list[np.ndarray]:
        """Starting parameter vectors shaped for a crossover near ``wc_rad_s`` (gain unscaled)."""

    @abstractmethod
    def scale_gain(self, x: np.ndarray, factor: float) -> np.ndarray:
        """Parameters whose response is ``factor`` times that of ``x``."""

    def log_integral_gain(self, lx: ParamVector) -> Any:
        """log of the integral gain lim s C(s) (s -> 0) as a function of the log-parameters."""
        raise InputError(f"structure {self.structure.value} has no integral gain; "
                         "choose another --objective.")

    def log_bounds(self, ctx: StructureContext, ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds on log(params), given a reference parameter vector."""
        lo = np.log(ref) - 40.0
        hi = np.log(ref) + 40.0
        return lo, hi

    def linear_constraints(self) -> list[tuple[np.ndarray, float, float]]:
        """Rows ``(a, lb, ub)`` meaning ``lb <= a . log(params) <= ub``."""
        return []

    @property
    def cache_key(self) -> tuple[Any, ...]:
        """What identifies this structure's NLP (the tuner caches one solver per key)."""
        return (type(self).__name__,)

    def params_dict(self, x: ParamVector) -> dict[str, float]:
        """Named parameters."""
        return {n: float(v) for n, v in zip(self.names, x)}

    def response(self, w: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Complex C(j w) from :meth:`logpolar` (NumPy)."""
        lm, ph = self.logpolar(w, x, np.log(x))
        return np.exp(lm) * (np.cos(ph) + 1j * np.sin(ph))


def freq_bounds(ctx: StructureContext) -> tuple[float, float]:
    """Log-bounds (rad/s) of a corner frequency: inside the design grid."""
    # corners stay inside the design grid (below it the loop gain would go unchecked)
    return np.log(ctx.w_min_rad_s * 2.0), np.log(ctx.w_max_rad_s * 3.0)

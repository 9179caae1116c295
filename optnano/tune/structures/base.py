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
           "freq_bounds", "corner_values", "sorted_pairs", "COARSE_CORNERS_PER_DECADE"]

#: a structure's parameter vector: a NumPy array, a sequence of floats, or (symbolic
#: evaluation) a sequence of CasADi expressions
ParamVector = Union[Sequence[Any], np.ndarray]

#: corner frequencies per decade of the global stage's first coarse grid, and at most how many
#: (the lag-lead's grid has (n (n + 1) / 2)^2 shapes)
COARSE_CORNERS_PER_DECADE, MAX_CORNER_VALUES = 2.0, 13
#: corner frequencies of the starting points, relative to the candidate crossover
RATIOS = (0.1, 0.3, 1.0, 3.0, 10.0)


class Structure(str, Enum):
    """The controller structures of the contract's ``--structure``."""

    LAG_LEAD = "lag-lead"
    PID = "pid"
    LAG_LEAD_NOTCH = "lag-lead+notch"
    SMC = "smc"
    #: a composition of loop-shaping blocks (``lead-lag+notch:2+peak@3.46``): the gains
    #: document's ``structure`` then holds the composition's own text
    COMPOSITION = "composition"

    @classmethod
    def parse(cls, value: "str | Structure") -> "Structure":
        """From a command-line string; InputError lists the known names."""
        return parse_enum(cls, value, "`structure`")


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
    poles : tuple of (float, float)
        (natural frequency rad/s, damping ratio) of the plants' lightly damped poles (where a
        lightly damped zero pair of the controller can sit).
    """

    w_min_rad_s: float
    w_max_rad_s: float
    resonances_rad_s: tuple[float, ...] = ()
    ts_s: float | None = None
    poles: tuple[tuple[float, float], ...] = ()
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

    def logmag(self, w: Any, x: ParamVector, lx: ParamVector) -> Any:
        """log |C(j w)| alone, the magnitude of :meth:`logpolar` (a structure that can skip
        the phase overrides it: the composition)."""
        return self.logpolar(w, x, lx)[0]

    @abstractmethod
    def controller(self, x: ParamVector) -> Controller:
        """Zeros/poles/gain for numeric parameters ``x``."""

    @abstractmethod
    def starts(self, wc_rad_s: float, ctx: StructureContext) -> list[np.ndarray]:
        """Starting parameter vectors shaped for a crossover near ``wc_rad_s`` (gain unscaled)."""

    @abstractmethod
    def scale_gain(self, x: np.ndarray, factor: float) -> np.ndarray:
        """Parameters whose response is ``factor`` times that of ``x``."""

    def shape_grid(self, ctx: StructureContext) -> np.ndarray:
        """Shapes of the global stage's exhaustive coarse grid, one per row (unit gain).

        The default stacks the starts at corner frequencies spread over the design range;
        structures override it with every placement of their corners on
        :func:`corner_values` (the gain is then found per shape, exactly).
        """
        rows = [x for wc in corner_values(ctx, 2.0) for x in self.starts(float(wc), ctx)]
        return np.array(rows, dtype=float)

    #: parameters that only scale the response (re-found per shape by the global stage)
    gain_params: tuple[int, ...] = (0,)
    #: the global stage ends with the ridge-following sampling search
    #: (:mod:`optnano.tune.sharpen`): for families whose best designs put a lightly damped pair
    #: of their own on a plant mode, where the crossover peaks on ridges narrower than the
    #: design grid and beyond the local NLP's smooth margin region
    sharpen: bool = False

    def neighbours(self, x: np.ndarray, factor: float) -> np.ndarray:
        """Shapes around ``x`` for the global stage's refinement, one per row: every
        parameter that is not a pure gain times {1/factor, 1, factor} (all combinations for up
        to five such parameters, else one at a time)."""
        x = np.asarray(x, float)
        free = [i for i in range(x.size) if i not in self.gain_params]
        steps = np.array([1.0 / factor, 1.0, factor])
        if len(free) <= 5:
            grids = np.meshgrid(*([steps] * len(free)), indexing="ij")
            mult = np.stack([g.ravel() for g in grids], axis=1)
        else:
            mult = np.ones((2 * len(free) + 1, len(free)))
            for j in range(len(free)):
                mult[1 + 2 * j, j], mult[2 + 2 * j, j] = 1.0 / factor, factor
        out = np.repeat(x[None], len(mult), axis=0)
        out[:, free] *= mult
        return out

    def shape_coordinates(self, x: np.ndarray) -> np.ndarray:
        """Coordinates of unit-gain shapes (rows) for the global stage's sampling search
        (:mod:`optnano.tune.sharpen`): by default the log of every parameter but the first
        gain parameter."""
        x = np.atleast_2d(np.asarray(x, float))
        return np.log(np.delete(x, self.gain_params[0], axis=1))

    def from_shape_coordinates(self, y: np.ndarray) -> np.ndarray:
        """Unit-gain shapes (rows) of :meth:`shape_coordinates` ``y`` (rows); NaN rows where
        ``y`` lies outside the family."""
        y = np.atleast_2d(np.asarray(y, float))
        return np.insert(np.exp(y), self.gain_params[0], 1.0, axis=1)

    def complex_pairs(self, shapes: np.ndarray) -> np.ndarray:
        """(natural frequency rad/s, damping ratio) rows of the complex zero and pole pairs of
        the controllers of ``shapes`` (rows), from :meth:`controller` (structures with a
        closed form override it: the sampling search asks for thousands)."""
        out = []
        for x in np.atleast_2d(shapes):
            c = self.controller(x)
            r = np.concatenate([c.zeros, c.poles])
            r = r[(r.imag > 0) & (np.abs(r) > 0)]
            out += [(float(abs(v)), float(-v.real / abs(v))) for v in r]
        return np.array(out, dtype=float).reshape(-1, 2)

    def scale_frequency(self, x: np.ndarray, c: float) -> np.ndarray | None:
        """Parameters of C(s / c) (every corner times ``c``), or None if the family has no
        such map.  The global stage evaluates shapes by the plain Tustin map; prewarping the
        verified controller at its crossover scales its corners by c = (w T / 2) / tan(w T / 2),
        which this undoes (a zero pair cancelling a mode must stay on it)."""
        return None

    def expand(self, shapes: np.ndarray, ctx: StructureContext) -> np.ndarray:
        """More shapes built on the best of the first coarse grid (rows), for the global
        stage's second pass (none by default; the notch structure places its notches here)."""
        return np.zeros((0, len(self.names)))

    def with_gain(self, x: np.ndarray, factor: float) -> np.ndarray:
        """Parameters whose response is exactly ``factor`` times that of ``x`` (unlike
        :meth:`scale_gain`, which may also move other parameters to keep a constraint)."""
        return self.scale_gain(x, factor)

    def grid_points(self) -> np.ndarray:
        """Frequencies (rad/s) every grid of the search must hold: clusters around the
        structure's own fixed lightly damped features (none by default; a composition's
        ``peak@HZ`` is as narrow as its damping)."""
        return np.zeros(0)

    def valid(self, x: np.ndarray) -> bool:
        """Whether numeric parameters ``x`` form a controller of the family (e.g. smc: the
        sliding-mode gains exist); checked by the global stage before a shape is kept."""
        return True

    def min_gain_factor(self, x: np.ndarray) -> float:
        """The least factor of :meth:`scale_gain` that meets the structure's own linear
        constraints on ``x`` (0 when the gain is free).  A structure that overrides it
        overrides :meth:`min_gain_factors` too."""
        return 0.0

    def min_gain_factors(self, shapes: np.ndarray) -> np.ndarray:
        """:meth:`min_gain_factor` of every row of ``shapes`` (zeros: the gain is free)."""
        return np.zeros(len(shapes))

    def given_bound(self, index: int) -> bool:
        """Whether parameter ``index``'s bounds are the user's own (a composition block's
        ``[NAME=LO..HI]`` or ``bounds``), not the tuner's default range."""
        return False

    def log_integral_gain(self, lx: ParamVector) -> Any:
        """log of the integral gain lim s C(s) (s -> 0) as a function of the log-parameters."""
        raise InputError(f"structure {self.structure.value} has no integral gain; "
                         "choose another `objective`.")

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


def corner_values(ctx: StructureContext, per_decade: float = 4.0,
                  max_values: int = MAX_CORNER_VALUES) -> np.ndarray:
    """Candidate corner frequencies (rad/s) of the global stage's coarse grid.

    Log-spaced at ``per_decade`` over the corner bounds (:func:`freq_bounds`: from twice the
    grid's lowest frequency to the top corner), with every lightly damped plant mode and the
    frequencies a factor 2 either side of it (a lag below a resonance, a lead or roll-off above
    it).  Values closer than 15 % merge; if more than ``max_values`` remain (a plant with many
    modes), the modes' neighbours go first, then the closest values merge until they fit.
    """
    lo, hi = np.exp(freq_bounds(ctx))
    n = max(int(np.ceil(np.log10(hi / lo) * per_decade)) + 1, 3)
    base = list(np.geomspace(lo, hi * 0.999, n))
    modes = list(ctx.resonances_rad_s)

    def merged(vals: list[float], gap: float) -> np.ndarray:
        v = np.unique(np.clip(np.array(vals), lo, hi * 0.999))
        out = [v[0]]
        for x in v[1:]:
            if np.log(x / out[-1]) > gap:
                out.append(x)
        return np.array(out)

    v = merged(base + [f * r for r in modes for f in (0.5, 1.0, 2.0)], 0.15)
    if v.size > max_values:
        v = merged(base + modes, 0.15)
    gap = 0.15
    while v.size > max_values:
        gap *= 1.3
        v = merged(base + modes, gap)
    return v


#: the highest corner, relative to the top of the design grid: a continuous loop's grid already
#: runs a hundred times above the plant's features; a digital loop's stops at the Nyquist
#: frequency, and a Tustin corner 12 times above it still maps inside the unit circle
#: (z = -0.90 with the usual prewarp)
TOP_CORNER_CONTINUOUS, TOP_CORNER_DIGITAL = 3.0, 12.0


def freq_bounds(ctx: StructureContext) -> tuple[float, float]:
    """Log-bounds (rad/s) of a corner frequency.

    From twice the design grid's lowest frequency (below it the loop gain would go unchecked)
    to :data:`TOP_CORNER_DIGITAL` (digital) or :data:`TOP_CORNER_CONTINUOUS` times its top.
    """
    top = TOP_CORNER_DIGITAL if ctx.ts_s else TOP_CORNER_CONTINUOUS
    return np.log(ctx.w_min_rad_s * 2.0), np.log(ctx.w_max_rad_s * top)


def sorted_pairs(values: np.ndarray) -> np.ndarray:
    """Every pair (a, b) of ``values`` with a <= b, as rows (the swap symmetry removed)."""
    i, j = np.triu_indices(len(values))
    return np.stack([values[i], values[j]], axis=1)

"""Time-optimal jerk-limited point-to-point moves by Ruckig, in one or two synchronised axes.

An adapter in the manner of cvxpy's solver interfaces: the inputs are checked here (so the user
reads optnano's message, not Ruckig's), scaled, passed to ``ruckig.Ruckig.calculate``, and its
:class:`ruckig.Result` is compared by name against the codes listed in :data:`_OK`; every other
code, and every ``RuckigError``, becomes an optnano error.

Scaling (ruckig#27, ruckig#71: Ruckig is best conditioned near unit values, and its profile
checks use absolute precisions: 1e-8 in position and velocity, 1e-10 in acceleration, in
whatever units it is given).  Positions are taken relative to the start and each axis is
divided by its own distance ``L_i`` (at least 1e-4 of the longest; the time unit is shared, as
synchronisation needs), so each axis ends within 1e-8 of its own move; the time unit ``tau`` balances the scaled limits ``vmax tau / L``, ``amax tau^2 / L``,
``jmax tau^3 / L`` around 1 in the least-squares sense of their logarithms,
``log tau = -(log(v/L) + 2 log(a/L) + 3 log(j/L)) / 14`` (with the smallest limit of each kind
over the axes), but at least 1/100 of the duration estimate ``max(L/v, 2 sqrt(L/a),
(32 L/j)^(1/3))`` (the duration with each limit alone binding; the optimum lies between it and
three times it), so that the scaled duration stays well inside Ruckig's range (it returns ``ErrorTrajectoryDuration`` beyond
about 7.6e3 units: a 7.8 mm, 2-axis move at vmax 1e-6 m/s fails in SI units for that reason).  Measured: a 1 nm move with vmax 1e-3, amax 1e3, jmax 1e8 given to Ruckig in SI
comes back with duration 0 (the distance is below its position tolerance); scaled, it is the
closed-form optimum 6.84 us.  And a 7.8 mm move with vmax 1e-6, amax 1e-3, jmax 1 fails
outright if ``tau`` is chosen to make the binding limit 1 (the others become 1e7 and 6e13),
while the balanced unit solves it.  A 1 nm move at vmax 1 m/s, amax 0.0078 m/s^2, jmax 47 m/s^3
failed while the estimate was ``L/v + v/a + a/j`` (128 s from v/a, for a move of 0.9 ms): the
unit was 1.3 s and the scaled limits 1e9 apart; the estimate from the distance plans it.  Results are scaled back exactly (``p L``, ``v L / tau``, ...).

The Ruckig profile is kept as it is returned and converted to exact piecewise cubics (one
constant-jerk phase per segment) only when sampled: :meth:`RuckigMove.path`, which also checks
that the final state is the target and that no limit is exceeded.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import ruckig

from optnano.errors import InputError, SolveError
from optnano.trajectory.piecewise import PiecewisePolynomial, PolynomialPath

__all__ = ["FINAL_STATE_RTOL", "LIMIT_RTOL", "RuckigMove", "RuckigPlanner", "plan_ruckig"]

#: Ruckig results accepted as success of an offline calculation (the enum's members, by name)
_OK = frozenset({"Working", "Finished"})
_OK_RESULTS = frozenset(getattr(ruckig.Result, name) for name in _OK)
#: Ruckig result codes not exposed by the Python enum of every version, by value
_CODES = {-100: "ErrorInvalidInput", -101: "ErrorTrajectoryDuration",
          -102: "ErrorPositionalLimits", -104: "ErrorZeroLimits",
          -110: "ErrorExecutionTimeCalculation", -111: "ErrorSynchronizationCalculation"}
_INPUT_CODES = frozenset({"ErrorInvalidInput", "ErrorTrajectoryDuration",
                          "ErrorPositionalLimits", "ErrorZeroLimits"})
#: tolerance on the final position, relative to the axis's own distance: twice Ruckig's p_precision
FINAL_STATE_RTOL = 2e-8
#: relative slack on the limits when verifying
LIMIT_RTOL = 1e-7

_ENGINES: dict[int, Any] = {}
_isfinite = math.isfinite


@dataclass(slots=True, eq=False)
class RuckigMove:
    """A planned Ruckig move (SI units).

    Attributes
    ----------
    start_m, target_m : tuple of float
        Start and end positions per axis, m (at rest at both).
    vmax, amax, jmax : tuple of float
        Limits per axis, m/s, m/s^2, m/s^3.
    duration_s : float
        Duration of the time-optimal synchronised move, s.
    length_unit_m : tuple of float
        The length unit of each axis for the Ruckig call (its distance, but at least 1e-4 of
        the longest), m.
    time_unit_s : float
        The time unit tau of the Ruckig call, s.
    result : ruckig.Result
        Ruckig's result (``result.name``: ``Working`` for a computed move, ``Finished`` for a
        zero-length one).
    """

    start_m: tuple[float, ...]
    target_m: tuple[float, ...]
    vmax: tuple[float, ...]
    amax: tuple[float, ...]
    jmax: tuple[float, ...]
    duration_s: float
    length_unit_m: tuple[float, ...]
    time_unit_s: float
    result: Any
    _trajectory: Any = field(default=None, repr=False)

    @property
    def n_axes(self) -> int:
        return len(self.target_m)

    def path(self) -> PolynomialPath:
        """Exact piecewise-cubic profile of the move (constant jerk per phase), verified.

        Raises
        ------
        SolveError
            If the profile does not end at the target at rest or exceeds a limit.
        """
        L, tau = self.length_unit_m, self.time_unit_s
        axes = []
        for a in range(self.n_axes):
            if self._trajectory is None:  # a zero-length move: hold
                axes.append(PiecewisePolynomial(np.array([0.0, max(self.duration_s, 1.0)]),
                                                np.array([[self.start_m[a]]])))
                continue
            prof = self._trajectory.profiles[0][a]
            axes.append(_phases_to_poly(prof.t, prof.j, prof.a, prof.v, prof.p, L[a], tau,
                                        self.start_m[a]))
        path = PolynomialPath(tuple(axes))
        self._verify(path)
        return path

    def _verify(self, path: PolynomialPath) -> None:
        tau = self.time_unit_s
        t_round = 1e-12 * self.duration_s  # rounding of the phase times
        for a, axis in enumerate(path.axes):
            unit = self.length_unit_m[a]
            end = axis.at_segment_ends(0)[-1, 1]
            if abs(end - self.target_m[a]) > FINAL_STATE_RTOL * unit + 1e-15 * abs(end):
                raise SolveError(f"Ruckig's move ends at {end!r} m on axis {a}, not at the target "
                                 f"{self.target_m[a]!r} m.")
            # at rest within Ruckig's precisions (1e-8 velocity, 1e-10 acceleration, scaled)
            # and the rounding of the phase times turned by the next derivative into an offset
            rest = [abs(axis.at_segment_ends(d)[-1, 1]) for d in (1, 2)]
            if rest[0] > 2e-8 * unit / tau + t_round * self.amax[a] or \
                    rest[1] > 2e-10 * unit / tau**2 + t_round * self.jmax[a]:
                raise SolveError(f"Ruckig's move does not end at rest on axis {a} "
                                 f"(velocity {rest[0]:.3g} m/s, acceleration {rest[1]:.3g} m/s^2).")
            for d, lim, name in ((1, self.vmax[a], "vmax"), (2, self.amax[a], "amax"),
                                 (3, self.jmax[a], "jmax")):
                peak = axis.peak(d)
                if peak > lim * (1.0 + LIMIT_RTOL):
                    raise SolveError(f"Ruckig's move reaches {peak:.6g} on axis {a}, above "
                                     f"{name} = {lim:.6g}.")


def _phases_to_poly(t, j, a, v, p, L: float, tau: float, start: float) -> PiecewisePolynomial:
    """Ruckig's 7 constant-jerk phases (scaled units, relative to the start) -> cubics in
    normalised time (SI, absolute)."""
    breaks, rows, lengths = [0.0], [], []
    negligible = 1e-12 * sum(t) * tau  # phases this short carry nothing a sample could see
    for k in range(7):
        h = t[k] * tau
        if h <= negligible:
            continue
        # p(u) = p_k + v_k h u + a_k h^2 u^2 / 2 + j_k h^3 u^3 / 6, all in SI
        vk, ak, jk = v[k] * L / tau, a[k] * L / tau**2, j[k] * L / tau**3
        rows.append([start + p[k] * L, vk * h, 0.5 * ak * h * h, jk * h**3 / 6.0])
        breaks.append(breaks[-1] + h)
        lengths.append(h)
    if not rows:
        return PiecewisePolynomial(np.array([0.0, 1.0]), np.array([[start]]))
    return PiecewisePolynomial(np.array(breaks), np.array(rows), np.array(lengths))


def _engine(dofs: int) -> Any:
    eng = _ENGINES.get(dofs)
    if eng is None:
        eng = _ENGINES[dofs] = ruckig.Ruckig(dofs)
    return eng


def _per_axis(value: Any, name: str, n: int) -> list[float]:
    vals = list(value) if isinstance(value, (list, tuple, np.ndarray)) else [value] * n
    if len(vals) != n:
        raise InputError(f"{name} must have one value or one per axis ({n}); got {len(vals)}.")
    out = []
    for v in vals:
        try:
            x = float(v)
        except (TypeError, ValueError):
            raise InputError(f"{name} must be a positive number; got {v!r}.") from None
        if not (_isfinite(x) and x > 0.0):
            raise InputError(f"{name} must be a finite number > 0 (Ruckig cannot plan with a "
                             f"zero, negative or infinite limit); got {v!r}.")
        out.append(x)
    return out


def _positions(value: Any, name: str) -> tuple[float, ...]:
    try:
        vals = tuple(map(float, value)) if isinstance(value, (list, tuple, np.ndarray)) \
            else (float(value),)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be numbers (m); got {value!r}.") from None
    if not all(map(_isfinite, vals)):
        raise InputError(f"{name} must be finite numbers (m); got {value!r}.")
    if len(vals) not in (1, 2):
        raise InputError(f"{name} must have 1 or 2 values (x or x,y), m; got {len(vals)}.")
    return vals


class RuckigPlanner:
    """Plans moves for fixed limits: the limits are checked once, each :meth:`plan` call checks
    only its positions (the form to use in a loop).

    Parameters
    ----------
    vmax, amax, jmax : float or sequence of float
        Limits, m/s, m/s^2, m/s^3, > 0 and finite: one value for every axis or one per axis.
    n_axes : int
        1 or 2.

    Raises
    ------
    InputError
        A limit that is not a finite number > 0, or the wrong number of values.
    """

    __slots__ = (
        "_engine",
        "_input",
        "_inv_v",
        "_origin",
        "_inv_a",
        "_inv_j",
        "_tau_c",
        "amax",
        "jmax",
        "n_axes",
        "vmax",
    )

    def __init__(self, vmax: Any, amax: Any, jmax: Any, n_axes: int = 1) -> None:
        if n_axes not in (1, 2):
            raise InputError(f"a Ruckig move has 1 or 2 axes; got {n_axes!r}.")
        self.n_axes = n_axes
        self.vmax = tuple(_per_axis(vmax, "vmax", n_axes))
        self.amax = tuple(_per_axis(amax, "amax", n_axes))
        self.jmax = tuple(_per_axis(jmax, "jmax", n_axes))
        # tau = L^(3/7) * exp(-(log v + 2 log a + 3 log j) / 14): the constant part, once
        vmin, amin, jmin = min(self.vmax), min(self.amax), min(self.jmax)
        self._tau_c = math.exp(-(math.log(vmin) + 2.0 * math.log(amin) + 3.0 * math.log(jmin))
                               / 14.0)
        # the duration estimate max(L/v, 2 sqrt(L/a), (32 L/j)^(1/3)) (each limit alone binding;
        # the optimum lies between it and three times it), over 100: the smallest time unit
        self._inv_v, self._inv_a, self._inv_j = 1.0 / vmin, 4.0 / amin, 32.0 / jmin
        self._engine = _engine(n_axes)
        self._input = ruckig.InputParameter(n_axes)  # reused: Ruckig copies what it needs
        self._origin = (0.0,) * n_axes

    def plan(self, target_m: Sequence[float] | float,
             start_m: Sequence[float] | float | None = None) -> RuckigMove:
        """The time-optimal move from rest at ``start_m`` (default the origin) to rest at
        ``target_m``, m, one value per axis.  Raises as :func:`plan_ruckig`."""
        n = self.n_axes
        target = _positions(target_m, "target_m")
        start = self._origin if start_m is None else _positions(start_m, "start_m")
        if len(target) != n or len(start) != n:
            raise InputError(f"target_m and start_m need {n} value(s) each (one per axis); got "
                             f"{len(target)} and {len(start)}.")
        # explicit per-axis code (1 or 2 axes): this is the hot path of a planning loop, where
        # comprehensions would cost as much as Ruckig's own calculation
        d0 = target[0] - start[0]
        d1 = target[1] - start[1] if n == 2 else 0.0
        L = max(abs(d0), abs(d1)) if n == 2 else abs(d0)
        if L == 0.0:
            return RuckigMove(start, target, self.vmax, self.amax, self.jmax, 0.0, (1.0,) * n,
                              1.0, ruckig.Result.Finished)
        tau = self._time_unit(L)
        # an axis that hardly moves keeps a unit >= 1e-4 L: its scaled limits stay within 1e4
        # of the other axis's (1e19 apart, Ruckig fails), its error within 1e-12 L
        units: tuple[float, ...] = (max(abs(d0), 1e-4 * L), max(abs(d1), 1e-4 * L)) \
            if n == 2 else (L,)
        traj = ruckig.Trajectory(n)
        result, units = self._calculate(traj, d0, d1, L, tau, units)
        return RuckigMove(start, target, self.vmax, self.amax, self.jmax, traj.duration * tau,
                          units, tau, result, traj)

    def _time_unit(self, L: float) -> float:
        """The time unit tau (s) of the Ruckig call for a move of longest distance ``L`` (m):
        the balanced unit ``L^(3/7) exp(-(log v + 2 log a + 3 log j) / 14)``, but at least 1/100
        of the duration estimate ``max(L/v, 2 sqrt(L/a), (32 L/j)^(1/3))`` (s)."""
        estimate = max(L * self._inv_v, math.sqrt(L * self._inv_a), (L * self._inv_j) ** (1 / 3))
        return max(self._tau_c * L ** (3.0 / 7.0), 0.01 * estimate)

    def _load_input(self, d0: float, d1: float, units: tuple[float, ...], tau: float) -> None:
        """Write the scaled move into the reused ``InputParameter``: distances ``d0``, ``d1``
        (m; ``d1`` unused for one axis) in each axis's length unit ``units`` (m), the limits in
        those units and the time unit ``tau`` (s)."""
        v, a, j = self.vmax, self.amax, self.jmax
        inp = self._input
        t2 = tau * tau
        t3 = t2 * tau
        if len(units) == 2:
            i0, i1 = 1.0 / units[0], 1.0 / units[1]
            inp.current_position = [0.0, 0.0]
            inp.target_position = [d0 * i0, d1 * i1]
            inp.max_velocity = [v[0] * tau * i0, v[1] * tau * i1]
            inp.max_acceleration = [a[0] * t2 * i0, a[1] * t2 * i1]
            inp.max_jerk = [j[0] * t3 * i0, j[1] * t3 * i1]
        else:
            i0 = 1.0 / units[0]
            inp.current_position = [0.0]
            inp.target_position = [d0 * i0]
            inp.max_velocity = [v[0] * tau * i0]
            inp.max_acceleration = [a[0] * t2 * i0]
            inp.max_jerk = [j[0] * t3 * i0]

    def _calculate(self, traj: Any, d0: float, d1: float, L: float, tau: float,
                   units: tuple[float, ...]) -> tuple[Any, tuple[float, ...]]:
        """Ruckig's calculation of the scaled move into ``traj``, its result checked by name.

        Parameters
        ----------
        traj : ruckig.Trajectory
            Receives the profile.
        d0, d1 : float
            The distances per axis, m (``d1`` unused for one axis).
        L : float
            The longest distance, m.
        tau : float
            The time unit, s.
        units : tuple of float
            The length unit of each axis, m.

        Returns
        -------
        result : ruckig.Result
            ``Working`` (an accepted result).
        units : tuple of float
            The length units used (m): ``(L, L)`` when a two-axis move needed the fallback.

        Raises
        ------
        InputError, SolveError
            As :func:`plan_ruckig`.
        """
        self._load_input(d0, d1, units, tau)
        try:
            try:
                result = self._engine.calculate(self._input, traj)
            except ruckig.RuckigError:
                if len(units) != 2 or units == (L, L):
                    raise
                # Ruckig could not synchronise the shorter axis in its own unit (its scaled
                # limits far above the other's, stretched to the longer move's duration): both
                # axes in the unit of the longer move instead, which costs that axis only
                # Ruckig's precision of 1e-8 L
                units = (L, L)
                self._load_input(d0, d1, units, tau)
                result = self._engine.calculate(self._input, traj)
        except ruckig.RuckigError as exc:  # the inputs were checked: a calculation failure
            first = str(exc).strip().splitlines()[0].replace("[ruckig] ", "")
            raise SolveError(f"Ruckig could not compute the move ({first}); distance {L:g} m. "
                             f"Moves whose duration exceeds their shortest jerk phase by ~1e7 "
                             f"are beyond double precision.") from exc
        except ValueError as exc:  # a result code the Python enum does not list
            code = _code_from(exc)
            _raise_for(_CODES.get(code, f"code {code}"), L, tau)
        if result not in _OK_RESULTS:
            _raise_for(result.name, L, tau)
        return result, units


def plan_ruckig(target_m: Sequence[float] | float, vmax: Any, amax: Any, jmax: Any,
                start_m: Sequence[float] | float | None = None) -> RuckigMove:
    """Plan the time-optimal jerk-limited move from rest to rest.

    Parameters
    ----------
    target_m : float or sequence of float
        End position per axis, m (1 or 2 axes).
    vmax, amax, jmax : float or sequence of float
        Limits, m/s, m/s^2, m/s^3, > 0: one value for every axis or one per axis.
    start_m : float or sequence of float, optional
        Start position per axis, m (default the origin).

    Returns
    -------
    RuckigMove
        Duration and the profile (see :meth:`RuckigMove.path`).

    Raises
    ------
    InputError
        Non-finite or non-positive limits, bad positions, or Ruckig reporting invalid input.
    SolveError
        Ruckig failing to compute the move.
    """
    n = len(target_m) if isinstance(target_m, (list, tuple, np.ndarray)) else 1
    if n not in (1, 2):
        raise InputError(f"target_m must have 1 or 2 values (x or x,y), m; got {n}.")
    return RuckigPlanner(vmax, amax, jmax, n).plan(target_m, start_m)


def _code_from(exc: ValueError) -> int:
    try:
        return int(str(exc).split()[0])
    except (ValueError, IndexError):
        raise SolveError(f"Ruckig failed with an unexpected error: {exc}") from exc


def _raise_for(name: str, L: float, tau: float) -> None:
    if name == "ErrorTrajectoryDuration":
        raise InputError("the move would last longer than Ruckig can represent; raise the limits "
                         "or shorten the move.")
    if name in _INPUT_CODES:
        raise InputError(f"Ruckig reports {name} for this move (distance {L:g} m); check that "
                         f"every limit is a positive, finite number.")
    raise SolveError(f"Ruckig could not compute the move ({name}); distance {L:g} m, time unit "
                     f"{tau:g} s.")

"""The tuner: named search stages over one :class:`~optnano.tune.setup.TuneProblem`.

1. scan (:mod:`optnano.tune.scan`): every shape of the structure placed at candidate
   crossovers, its gain set for |L| = 1 there, scored on the grid, stability checked;
2. local NLP (:mod:`optnano.tune.local`): IPOPT from the best starts (constraint generation,
   repair of near misses, trust-region climbs from verified points), re-solved once with the
   Tustin warp at the crossover found;
3. recovery (:mod:`optnano.tune.recover`): back-off by the verified shortfall, then a low-gain
   version of the best start scaled down until it verifies;
4. verification (:mod:`optnano.tune.evaluate`) of every candidate on the exact loop: only
   verified figures are compared, and only verified candidates are returned.

Only if nothing verifies does :class:`InfeasibleError` carry the best margins reached.
"""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Any, Callable, Sequence, TypeVar

import numpy as np

from optnano.errors import InputError
from optnano.linsys.discretise import DiscreteMethod
from optnano.linsys.loop import LoopSpec
from optnano.plants.base import Plant
from optnano.threads import one_blas_thread
from optnano.tune.bounds import at_bounds, check_bounded
from optnano.tune.candidate import Candidate
from optnano.tune.design import DesignBounds
from optnano.tune.pattern import verified_pattern
from optnano.tune.coarse import CoarseResult, global_starts, uses_grid_search
from optnano.tune.evaluate import as_given, eased_gain, evaluate
from optnano.tune.info import TuneInfo
from optnano.tune.local import UNSTABLE_VIOLATION, LocalSearch
from optnano.tune.recover import back_off, infeasible_error, low_gain_fallback
from optnano.tune.result import TuneResult
from optnano.tune.scan import starting_points
from optnano.tune.setup import DESIGN_PER_DECADE, TuneProblem, build_problem
from optnano.tune.design_plants import design_plants
from optnano.tune.sign import negate_controller, negate_discrete
from optnano.tune.spec import Constraints, Objective
from optnano.tune.structures.compose_spec import is_composition
from optnano.tune.structures import (ControllerStructure, LagLead, LagLeadNotch, SmcSpec,
                                     Structure, make_structure)

__all__ = ["tune", "Tuner"]

#: starts of a structure whose global stage ends with the design-grid search (a
#: composition), each verified as it stands: the two refined at their misses and the next best
_CLIMB_STARTS = 3
#: global-stage starts below which the scan's starts are added
_MIN_GLOBAL = 3
#: starts verified as they stand (gain eased) until one verifies
_EASED_STARTS = 3
#: starts solved from before a verified candidate ends the multi-start
_LOCAL_STARTS = 2
#: the local NLP runs on up to this many plants (beyond, its rows make each solve cost
#: seconds, and the global stage's pattern search is refined enough)
_NLP_MAX_PLANTS = 3
#: free solves in a row that improve on nothing verified end the multi-start
_LOCAL_MISSES = 2
#: two verified optima within this relative distance end the multi-start
_AGREE_REL = 5e-3
#: stable starts climbed by trust regions when no free solve verified
_TRUST_STARTS = 3
#: a Tustin warp this far (log) from the crossover found is re-solved with
_REWARP_LOG = 0.01

Start = tuple[np.ndarray, float]
_T = TypeVar("_T")


class _StageClock:
    """Wall and CPU time per named stage of one solve (``info.stages_s``,
    ``info.stages_cpu_s``: on a shared machine the CPU time is the stage's own cost)."""

    def __init__(self) -> None:
        self.times: dict[str, float] = {}
        self.cpu: dict[str, float] = {}

    def run(self, name: str, fn: Callable[[], _T]) -> _T:
        t, c = time.perf_counter(), time.process_time()
        out = fn()
        self.times[name] = self.times.get(name, 0.0) + time.perf_counter() - t
        self.cpu[name] = self.cpu.get(name, 0.0) + time.process_time() - c
        return out


class Tuner:
    """One tuning problem (plants, structure, loop, grid), reusable across objectives.

    Build it once and call :meth:`solve` for several objectives or bandwidths (the Pareto
    sweep); the grid refined by one solve serves the next, and the IPOPT solvers are cached
    by problem shape (:func:`optnano.tune.climb.nlp_bundle`).
    """

    def __init__(self, plants: Sequence[Plant], structure: ControllerStructure,
                 loop: LoopSpec, names: Sequence[str], method: DiscreteMethod = DiscreteMethod.TUSTIN,
                 per_decade: int = DESIGN_PER_DECADE, n_starts: int = 6, max_backoff: int = 5,
                 bands: Sequence[tuple[float, float] | None] | None = None,
                 trust_beyond_band: bool = False, design: DesignBounds | None = None) -> None:
        self.problem: TuneProblem = build_problem(plants, structure, loop, names, method, per_decade,
                                                  bands, trust_beyond_band, design)
        self.structure, self.loop, self.method = structure, loop, method
        self.per_decade, self.n_starts, self.max_backoff = int(per_decade), int(n_starts), int(max_backoff)
        self.last_coarse: CoarseResult | None = None

    def starts(self, cons: Constraints, objective: Objective) -> list[Start]:
        """Up to ``n_starts`` (parameters, prewarp rad/s) pairs: the global stage's best
        distinct stable shapes (:func:`global_starts`), completed by the scan's
        (:func:`starting_points`: shapes placed at candidate crossovers) when it has fewer
        than :data:`_MIN_GLOBAL`."""
        n_keep = self.n_starts
        if uses_grid_search(self.problem, objective):  # verified as they stand, no NLP
            n_keep = min(n_keep, _CLIMB_STARTS)
        coarse = global_starts(self.problem, cons, objective, n_keep)
        self.last_coarse = coarse
        out = list(coarse.starts)
        if len(out) >= _MIN_GLOBAL:
            return out
        for x, wc in starting_points(self.problem, cons, objective, self.n_starts):
            if len(out) >= self.n_starts:
                break
            if all(np.max(np.abs(np.log(x) - np.log(y))) > 1e-3 for y, _ in out):
                out.append((x, wc))
        return out

    def seeds(self, cons: Constraints, objective: Objective) -> list[Start]:
        """Seeds of :meth:`solve` for this structure: (parameters, prewarp rad/s) pairs.

        For ``lag-lead+notch``: the plain lag-lead tuned for the same constraints and objective,
        its notches "off" (so the answer is never worse than it) and placed at the lightly
        damped modes where that loop's gain is highest.  Other structures have none.
        """
        st, pb = self.structure, self.problem
        if not isinstance(st, LagLeadNotch):
            return []
        plain = Tuner(pb.plants, LagLead(), self.loop, pb.names, self.method, self.per_decade,
                      self.n_starts, bands=pb.bands, trust_beyond_band=pb.trust_beyond_band)
        base, _ = plain.solve(cons, objective)
        modes = np.array(pb.ctx.resonances_rad_s)
        wc = 2 * np.pi * min(m.crossover_hz for m in base.margins)
        modes = modes[modes > 1.2 * wc]
        peak = [max(abs(base.ctrl.freqresp_w(w) * p.freqresp(w / (2 * np.pi))) for p in pb.plants)
                for w in modes]
        order = [float(v) for v in modes[np.argsort(peak)[::-1]]]
        return [(x, base.prewarp or wc) for x in st.from_lag_lead(base.x, order)]

    def solve(self, cons: Constraints, objective: Objective,
              seeds: Sequence[Start] = ()) -> tuple[Candidate, TuneInfo]:
        """Best verified candidate for ``objective`` under ``cons`` (InfeasibleError if none).

        ``seeds`` are (parameters, prewarp rad/s) pairs tried first: each is verified as it
        stands (so the answer is never worse than a verified seed) and climbed from.  BLAS runs
        on one thread meanwhile (:func:`optnano.threads.one_blas_thread`).
        """
        with one_blas_thread():
            return self._solve(cons, objective, seeds)

    def _solve(self, cons: Constraints, objective: Objective,
               seeds: Sequence[Start]) -> tuple[Candidate, TuneInfo]:
        t0 = time.perf_counter()
        if objective is Objective.MIN_NOISE and not cons.bandwidth_hz:
            raise InputError("`objective` min-noise needs a required bandwidth (`bandwidth_hz`, Hz).")
        if objective is Objective.MAX_INTEGRAL_GAIN:  # a structure without exactly one
            # integrator has no integral gain: say so here (the search's scores took the
            # error as "no shape is feasible" and the tune said "no start converged")
            self.structure.log_integral_gain(np.zeros(len(self.structure.names)))
        seeds = [(np.asarray(x, float), float(w)) for x, w in seeds]
        clock = _StageClock()
        starts = clock.run("global", lambda: self.starts(cons, objective))
        local = LocalSearch(self.problem, cons, objective, (seeds + starts)[0][0])
        cands = clock.run("seeds", lambda: self._seeded(local, seeds))
        seed = local.best(cands)
        tried = starts + ([(seed.x, seed.prewarp)] if seed else [])
        if self._global_only(objective):
            # the NLP knows the margins only: the design bounds and the rejection objective
            # are met by the global stage's exact levels, and every start is verified
            cands += clock.run("verify", lambda: self._all_eased(local, tried))
            rounds = 0
            if not any(c.feasible for c in cands):  # e.g. a model's fitted band the global
                # stage's levels do not know: the loop above it must be gain-stabilised
                cands += clock.run("fallback", lambda: self._low_gain(local, cands, tried))
        else:
            cands += self._nlp_stages(clock, local, tried, starts, cands)
            more, rounds = clock.run("back-off", lambda: back_off(local, cands, self.max_backoff))
            cands += more
            if not any(c.feasible for c in cands):
                cands += clock.run("fallback", lambda: self._fallback(local, cands, starts))
        info = TuneInfo(time.perf_counter() - t0, local.iterations, local.solves,
                        len(seeds) + len(starts), rounds, dict(clock.times), dict(clock.cpu))
        chosen = local.best(cands)
        if chosen is None:
            raise infeasible_error(self.structure, cons, cands, self.problem.design)
        check_bounded(local, chosen)
        info.at_bounds = at_bounds(local, chosen)
        return chosen, info

    # -- the stages of solve ------------------------------------------------------------------
    def _global_only(self, objective: Objective) -> bool:
        """Whether the local NLP is left out: it knows the margins and the crossover, integral
        gain and noise objectives, not the design bounds nor the rejection objective; and a
        structure whose global stage ends with the design-grid search
        (:attr:`ControllerStructure.grid_climb`, a composition) needs it not."""
        return (objective is Objective.MAX_REJECTION or self.problem.design.bounded
                or uses_grid_search(self.problem, objective))

    def _nlp_stages(self, clock: _StageClock, local: LocalSearch, tried: list[Start],
                    starts: list[Start], cands: list[Candidate]) -> list[Candidate]:
        """The local NLP's stages: multi-start (or the eased starts with many plants), trust
        regions when nothing verified, the re-warp and the polish."""
        out: list[Candidate] = []
        if len(self.problem.plants) <= _NLP_MAX_PLANTS:
            out += clock.run("local", lambda: self._multistart(local, tried))
        else:  # the NLP's rows grow with the plants: the global stage's verified best only
            out += clock.run("local", lambda: self._eased(local, tried))
        if not any(c.feasible for c in cands + out):
            out += clock.run("climb", lambda: self._climb_starts(local, starts))
        out += clock.run("rewarp", lambda: self._rewarp(local, cands + out))
        out += clock.run("polish", lambda: self._polish(local, cands + out))
        if getattr(self.structure, "verified_polish", False):
            out += clock.run("pattern", lambda: verified_pattern(self.problem, local,
                                                                 local.best(cands + out)))
        return out

    def _all_eased(self, local: LocalSearch, starts: list[Start]) -> list[Candidate]:
        """Every start verified as it stands, its gain eased until it verifies."""
        out = []
        for x, wc in starts:
            near = eased_gain(self.problem, x, wc, local.cons, local.objective)
            out += [near] if near is not None else []
        return out

    def _seeded(self, local: LocalSearch, seeds: list[Start]) -> list[Candidate]:
        """Each seed verified as given (the answer is never worse than a verified seed); the
        best verified one joins the starts of the local stage."""
        out = []
        for x, wc in seeds:
            cand = evaluate(self.problem, x, as_given("seed (verified as given)"), local.cons,
                            local.objective, wc)
            out += [cand] if cand is not None else []
        return out

    def _eased(self, local: LocalSearch, starts: list[Start]) -> list[Candidate]:
        """The starts verified as they stand (their gains eased until they verify), until one
        does."""
        out: list[Candidate] = []
        for x, wc in starts:
            near = eased_gain(self.problem, x, wc, local.cons, local.objective)
            if near is not None:
                return [near]
        return out

    def _multistart(self, local: LocalSearch, starts: list[Start]) -> list[Candidate]:
        """The best start that verifies as it stands (its gain eased until it does; the first
        of :data:`_EASED_STARTS`: a coarse optimum can cross a margin between grid points by
        more than easing its gain recovers), then free
        solves from the starts until two agree on a verified optimum, or :data:`_LOCAL_STARTS`
        were solved from and one verified.  If the free solve from the best start improves on
        nothing verified (IPOPT jumped to an encircling loop, or fell back), the verified best
        start is climbed from by trust regions instead."""
        out: list[Candidate] = []
        near = None
        for x, wc in starts[:_EASED_STARTS]:
            near = eased_gain(self.problem, x, wc, local.cons, local.objective)
            if near is not None:
                out.append(near)
                break
        misses = 0
        for i, (x, wc) in enumerate(starts):
            if (i >= _LOCAL_STARTS or misses >= _LOCAL_MISSES) and any(c.feasible for c in out):
                break
            best = local.best(out)
            got = local.solve_from(x, wc, incumbent=best)
            out += got
            better = [c for c in got if c.feasible and (best is None or local.sign * c.value
                                                         < local.sign * best.value)]
            misses = 0 if better else misses + 1
            if i == 0 and near is not None and self._climbable(near) and not any(
                    c.feasible and local.sign * c.value < local.sign * near.value for c in got):
                out += local.climb(near.x, near.prewarp, near)
            vals = sorted(local.sign * c.value for c in out if c.feasible)
            if len(vals) >= 2 and abs(vals[1] - vals[0]) <= _AGREE_REL * max(abs(vals[0]), 1e-300):
                break
        return out

    def _polish(self, local: LocalSearch, cands: list[Candidate]) -> list[Candidate]:
        """A trust-region climb from the best verified candidate when it is a verified start
        (a seed or the global stage's best, not an NLP optimum): its neighbourhood is then
        unexplored by the local NLP."""
        best = local.best(cands)
        if (best is None or best.outcome.iterations > 0 or not self._climbable(best)
                or len(self.problem.plants) > _NLP_MAX_PLANTS):
            return []
        return local.climb(best.x, best.prewarp, best)

    def _climbable(self, cand: Candidate) -> bool:
        """Whether a trust-region climb from ``cand`` can improve on it.  Not from a verified
        start of a structure whose global stage ends with the ridge search
        (:attr:`ControllerStructure.sharpen`): its loop threads between the margin's arms,
        outside the NLP's smooth margin region, so the NLP's first move is down (on the 16 PID
        reference cases no such climb ever improved its start)."""
        return not (self.structure.sharpen and cand.outcome.iterations == 0)

    def _climb_starts(self, local: LocalSearch, starts: list[Start]) -> list[Candidate]:
        """IPOPT's iterates need not be feasible, so from a stable start it may end on a loop
        that meets every grid constraint yet encircles -1: climb from the stable starts by
        trust regions instead, until one verifies."""
        out: list[Candidate] = []
        for x, wc in starts[:_TRUST_STARTS]:
            out += local.climb(x, wc)
            if any(c.feasible for c in out):
                break
        return out

    def _rewarp(self, local: LocalSearch, cands: list[Candidate]) -> list[Candidate]:
        """The Tustin warp the NLP used should be the one at the crossover found: re-solve once."""
        best = local.best(cands)
        if not (self.problem.warped and best is not None):
            return []
        wc = self.problem.grid_crossover(best.x)
        if abs(np.log(wc / best.prewarp)) <= _REWARP_LOG:
            return []
        return local.solve_from(best.x, wc)

    def _low_gain_from(self, local: LocalSearch, cands: list[Candidate], starts: list[Start],
                       n_near: int, n_starts: int) -> Candidate | None:
        """A low-gain version of the best ``n_near`` near misses or the first ``n_starts``
        starts, verified as given with every design bound."""
        def verified(x: np.ndarray, prewarp: float) -> Candidate | None:
            return evaluate(self.problem, x, as_given("low-gain fallback (verified as given)"),
                            local.cons, local.objective, prewarp)

        near = sorted((c for c in cands if c.violation < UNSTABLE_VIOLATION), key=lambda c: c.violation)
        bases = [(c.x, c.prewarp or starts[0][1]) for c in near[:n_near]] + starts[:n_starts]
        return low_gain_fallback(self.problem, bases, verified)

    def _low_gain(self, local: LocalSearch, cands: list[Candidate],
                  starts: list[Start]) -> list[Candidate]:
        """The global-only path's recovery: a low-gain version of the best near miss (or
        start), verified with every design bound (no NLP climb: it knows the margins only)."""
        found = self._low_gain_from(local, cands, starts, 2, 3)
        return [] if found is None else [found]

    def _fallback(self, local: LocalSearch, cands: list[Candidate],
                  starts: list[Start]) -> list[Candidate]:
        """A low-gain version of the best near miss (or start), then climbed from."""
        found = self._low_gain_from(local, cands, starts, 1, 2)
        if found is None:
            return []
        return [found] + local.climb(found.x, found.prewarp, found)


def tune(plants: Sequence[Plant],
         structure: Structure | str | ControllerStructure = Structure.LAG_LEAD,
         constraints: Constraints | None = None, ts_s: float | None = None,
         objective: Objective | str = Objective.MAX_CROSSOVER,
         plant_names: Sequence[str] | None = None, *, compute_delay_samples: float = 1.0,
         method: DiscreteMethod | str = DiscreteMethod.TUSTIN, n_notches: int = 1,
         smc: SmcSpec | None = None, n_starts: int = 6, per_decade: int = 40,
         bands: Sequence[tuple[float, float] | None] | None = None,
         trust_beyond_band: bool = False, design: DesignBounds | None = None,
         start: np.ndarray | None = None) -> TuneResult:
    """Tune a controller so that every plant meets the margins, best worst-case objective.

    Parameters
    ----------
    plants : sequence of Plant
        Plant models (any kind); every constraint holds on every one.
    structure : Structure, str or ControllerStructure
        ``lag-lead``, ``pid``, ``lag-lead+notch``, ``smc``, or a composition of blocks
        (``integrator+lead+notch+lowpass``, ``lead-lag+peak@3.46``, docs/compositions.md).
    constraints : Constraints
        GM (dB), PM (deg), optional Ms (dB) and required bandwidth (Hz, for min-noise).
    ts_s : float, optional
        Sample time, s: the loop includes the ZOH and ``compute_delay_samples`` of delay and the
        result carries the discrete controller.
    objective : Objective or str
        ``max-crossover`` (Hz), ``max-integral-gain``, ``min-noise`` (RMS of T_dx),
        ``max-rejection@HZ`` (the lowest worst-case |S| at HZ).
    plant_names : sequence of str, optional
        Names for the report (default ``plant1``, ...).
    method : DiscreteMethod or str
        Discretisation: ``tustin`` (prewarped at the crossover), ``zoh``, ``matched``.
    n_notches : int
        Number of notches for ``lag-lead+notch``.
    smc : SmcSpec, optional
        For ``smc``: estimated m, b, k, bounds and targets (default: from the first plant, an
        ``mbk`` model); the plants are then the nominal and the 8 corners of the bound box.
    bands : sequence of (tuple of float or None), optional
        Per plant: the model's fitted band, Hz (``fit.band_hz``).  Above it the loop must be
        gain-stabilised (|L| <= -GM dB, :mod:`optnano.tune.beyond`) unless
        ``trust_beyond_band``; None for a plant trusts it everywhere.
    trust_beyond_band : bool
        Trust every model above its fitted band.
    design : DesignBounds, optional
        Bounds beside the margins (command noise from the sensor noise, |C| at a low
        frequency, peak |C| above a frequency); ``objective`` ``max-rejection@HZ`` sets its
        ``rejection_hz``.
    start : numpy.ndarray, optional
        A parameter vector of the structure to start from (e.g. an imported block list):
        verified as it stands (its gain eased) and refined.

    Returns
    -------
    TuneResult
        Verified margins (``.margins``), the controller, the discrete sections, ``.to_dict()``.

    Raises
    ------
    InfeasibleError
        No start gives a controller whose verified margins meet the bounds (``best`` holds the
        margins reached).
    """
    t0 = time.perf_counter()
    st_given, s = _structure_of(structure)
    obj, design = _objective_and_design(objective, design)
    cons = constraints or Constraints()
    plants = list(plants)
    # the controller maps the plants' output (the error) to their input (the command)
    first = plants[0].units if plants else {}
    units = {"error": first.get("output", "m"), "command": first.get("input", "V")}
    sign, plants, names, bands, smc = design_plants(s, plants, plant_names, bands, smc)
    st = st_given or make_structure(s, n_notches=n_notches, smc=smc)
    loop = LoopSpec(ts_s, compute_delay_samples)
    with one_blas_thread():
        tuner = Tuner(plants, st, loop, names, DiscreteMethod.parse(method), per_decade, n_starts,
                      bands=bands, trust_beyond_band=trust_beyond_band, design=design)
        seeds = tuner.seeds(cons, obj)
        if start is not None:
            x0 = np.asarray(start, float)
            seeds = [(x0, tuner.problem.grid_crossover(x0))] + seeds
        chosen, info = tuner.solve(cons, obj, seeds)
    result = TuneResult.from_candidate(st, chosen, cons, obj, loop, info, time.perf_counter() - t0,
                                       design)
    result.units = units
    if sign < 0:
        result.controller = negate_controller(result.controller)
        if result.discrete is not None:
            result.discrete = negate_discrete(result.discrete)
        result.info.plant_sign = -1
    return result


def _structure_of(structure: Structure | str | ControllerStructure
                  ) -> tuple[ControllerStructure | None, Structure]:
    """The structure given as an object (or a composition string), and its family."""
    if isinstance(structure, ControllerStructure):
        return structure, structure.structure
    if not isinstance(structure, Structure) and is_composition(str(structure)):
        st = make_structure(str(structure))
        return st, st.structure
    return None, Structure.parse(structure)


def _objective_and_design(objective: Objective | str,
                          design: DesignBounds | None) -> tuple[Objective, DesignBounds]:
    """The objective, and the design bounds with the rejection frequency it names."""
    obj, rej_hz = Objective.parse_with_frequency(objective)
    design = design or DesignBounds()
    if rej_hz is not None:
        design = replace(design, rejection_hz=rej_hz)
    if obj is Objective.MAX_REJECTION and design.rejection_hz is None:
        raise InputError("objective max-rejection needs its frequency: max-rejection@HZ.")
    return obj, design

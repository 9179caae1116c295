"""The verification stage: a parameter vector becomes a verified :class:`Candidate`.

The controller is discretised as it will be written, checked on the exact loop of every plant
(:func:`optnano.linsys.verify.verify_controller`: dense grid, refined crossings, closed-loop
poles), and scored by the objective on those verified figures only.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from optnano.errors import InputError
from optnano.linsys.controller import Controller
from optnano.linsys.discretise import DiscreteController
from optnano.linsys.margins import LoopMargins
from optnano.linsys.verify import noise_figures, verify_controller
from optnano.tune.beyond import BeyondResult, beyond_band
from optnano.tune.candidate import Candidate
from optnano.tune.measured import MeasuredPlant, is_measured
from optnano.tune.design import design_figures
from optnano.tune.level_bounds import lf_judged
from optnano.tune.setup import TuneProblem
from optnano.tune.solver import SolveOutcome, SolverStatus
from optnano.tune.spec import Constraints, Objective

__all__ = ["evaluate", "noise", "as_given", "eased_gain", "EASE_FACTORS"]

#: gain factors tried by :func:`eased_gain` (a grid optimum verified on the dense grid)
EASE_FACTORS = (1.0, 0.995, 0.98, 0.95, 0.9)
#: bisections between the last factor refused and the first that verifies
EASE_BISECTIONS = 4


def as_given(note: str) -> SolveOutcome:
    """The outcome recorded for a point verified as it stands (a seed, a fallback)."""
    return SolveOutcome(np.zeros(0), float("nan"), SolverStatus.SOLVED, note, 0, 0.0)


def noise(problem: TuneProblem, ctrl: Controller, dc: DiscreteController | None) -> dict[str, Any]:
    """Worst-case amplifier-noise figures of T_dx on the design grid."""
    cr = dc.freqresp_w(problem.w) if dc is not None else ctrl.freqresp_w(problem.w)
    rms, area = [], []
    for pl, pn in zip(problem.p_loop, problem.p_noise):
        r, a = noise_figures(cr * pl, pn, problem.w / (2 * np.pi))
        rms.append(r)
        area.append(a)
    return {"rms_worst": float(max(rms)), "area_ratio_worst": float(max(area)),
            "rms": rms, "area_ratio": area}


def figures_of(problem: TuneProblem, ctrl: Controller, dc: DiscreteController | None,
               crossover_hz: float | None = None) -> dict[str, Any]:
    """The design figures of a controller as it runs (:func:`optnano.tune.design.design_figures`:
    command noise, |C| at low and high frequencies, |S| at the rejection frequency, the
    integral corner against the verified worst-case crossover ``crossover_hz``)."""
    def c_of_w(w: np.ndarray) -> np.ndarray:
        return dc.freqresp_w(w) if dc is not None else ctrl.freqresp_w(w)

    return design_figures(problem.design, c_of_w, problem.loop_responses_cached,
                          problem.loop.ts_s, float(problem.w[-1]), crossover_hz,
                          problem.n_int_ctrl, float(problem.w[0]), lf_judged(problem.plants))


def evaluate(problem: TuneProblem, x: np.ndarray, outcome: SolveOutcome, cons: Constraints,
             objective: Objective, prewarp: float = 0.0) -> Candidate | None:
    """The verified candidate of parameters ``x`` (None if they form no valid controller).

    The controller is discretised at ``prewarp`` (rad/s), the Tustin prewarp the search
    designed ``x`` for (at its grid crossover when 0): another prewarp would move a zero pair
    placed on a mode by up to a few percent, off the ridge it was placed on.
    """
    key = (np.asarray(x, float).tobytes(), float(prewarp), cons, objective)
    if key in problem.verified:  # verified before: the same figures, this call's outcome
        seen = problem.verified[key]
        return None if seen is None else dataclasses.replace(seen, x=seen.x.copy(),
                                                               outcome=outcome)
    cand = _verified(problem, x, outcome, cons, objective, prewarp)
    problem.verified[key] = None if cand is None else dataclasses.replace(cand, x=cand.x.copy())
    return cand


def _verified(problem: TuneProblem, x: np.ndarray, outcome: SolveOutcome, cons: Constraints,
              objective: Objective, prewarp: float) -> Candidate | None:
    """:func:`evaluate` without its memory."""
    st = problem.structure
    try:
        ctrl = st.controller(x)
        named = getattr(st, "named_gains", None)
        if callable(named):  # e.g. smc: the named gains must exist for this C(s)
            named(x)
        dc = problem.discrete(ctrl, prewarp if prewarp > 0 else problem.grid_crossover(x))
    except InputError:
        return None
    margins = verified_margins(problem, ctrl, dc)
    feasible = all(m.meets(cons.gm_db, cons.pm_deg, cons.ms_db) for m in margins)
    viol = sum(m.violation(cons.gm_db, cons.pm_deg, cons.ms_db) for m in margins)
    beyond = beyond_bands(problem, ctrl, dc, cons.gm_db)
    feasible = feasible and all(r.ok for r in beyond)
    viol += sum(r.shortfall_db for r in beyond if not r.ok)
    cross = [m.crossover_hz for m in margins]
    nz = noise(problem, ctrl, dc)
    figures = figures_of(problem, ctrl, dc, float(min(cross)) if cross else None)
    if figures["misses"]:
        feasible = False
        viol += 1.0 + float(figures["shortfall"])
    nz["design"] = figures
    if objective is Objective.MAX_REJECTION:
        value = float(figures["rejection_db"])
        if cons.bandwidth_hz and not all(c >= cons.bandwidth_hz * (1 - 1e-6) for c in cross):
            feasible = False
            viol += 1.0
    elif objective is Objective.MAX_CROSSOVER:
        value = float(min(cross)) if all(np.isfinite(cross)) else 0.0
    elif objective is Objective.MAX_INTEGRAL_GAIN:
        value = ctrl.integral_gain()
    else:
        value = nz["rms_worst"]
        if cons.bandwidth_hz and not all(c >= cons.bandwidth_hz * (1 - 1e-6) for c in cross):
            feasible = False
            viol += 1.0
    return Candidate(np.asarray(x, float), ctrl, dc, margins, value, feasible, viol, outcome,
                     nz, prewarp, beyond=beyond)


def verified_margins(problem: TuneProblem, ctrl: Controller,
                     dc: DiscreteController | None) -> list[LoopMargins]:
    """Every plant's verified figures, in the problem's order: the exact loop of each model
    (:func:`~optnano.linsys.verify.verify_controller`), the loop on the data of each measured
    plant (:meth:`~optnano.tune.measured.MeasuredPlant.margins`)."""
    idx = [i for i, p in enumerate(problem.plants) if not is_measured(p)]
    by_index: dict[int, LoopMargins] = {}
    if idx:
        sampled = ([sp for sp in (problem.sampled[i] for i in idx) if sp is not None]
                   if problem.sampled else None)
        got = verify_controller(ctrl, [problem.plants[i] for i in idx],
                                [problem.names[i] for i in idx], problem.loop, dc,
                                sampled=sampled or None, grid=problem.w_verify)
        by_index.update(zip(idx, got))
    for i, p in enumerate(problem.plants):
        if isinstance(p, MeasuredPlant):
            by_index[i] = p.margins(problem.loop, ctrl, dc, problem.names[i])
    return [by_index[i] for i in range(len(problem.plants))]


def beyond_bands(problem: TuneProblem, ctrl: Controller, dc: DiscreteController | None,
                 gm_db: float) -> list[BeyondResult]:
    """The rule that holds above each model's fitted band (:mod:`optnano.tune.beyond`); the
    problem's measured plants may cover it."""
    out = []
    data = [p.data for p in problem.plants if isinstance(p, MeasuredPlant) and p.model_band is None]
    for i, band in enumerate(problem.bands):
        p = problem.plants[i]
        if isinstance(p, MeasuredPlant) and p.model_band is not None and band is not None:
            model = p.signed_stand_in()
            assert model is not None
            out.append(beyond_band(model, problem.names[i], band, problem.loop, gm_db, ctrl, dc,
                                   data=data, trust_model=problem.trust_beyond_band, held=True))
            continue
        if band is None or is_measured(p):
            continue
        sp = problem.sampled[i] if problem.sampled else None
        out.append(beyond_band(problem.plants[i], problem.names[i], band, problem.loop, gm_db,
                               ctrl, dc, data=data, trust_model=problem.trust_beyond_band,
                               sampled=sp))
    return out


def eased_gain(problem: TuneProblem, x: np.ndarray, prewarp: float, cons: Constraints,
               objective: Objective) -> Candidate | None:
    """``x`` verified as it stands, its gain eased by :data:`EASE_FACTORS` until it verifies.

    A shape whose gain was set exactly at a margin on a coarse grid may miss it by a little
    between the grid's points; a slightly lower gain then verifies.  Returns the first
    feasible candidate (None if none is); the gain is never eased below the structure's own
    floor (:meth:`ControllerStructure.min_gain_factor`).
    """
    st = problem.structure
    floor = st.min_gain_factor(x)  # below it the structure's own constraints fail (smc: eq. 7)

    def at(f: float) -> Candidate | None:
        cand = evaluate(problem, st.with_gain(x, f), as_given("global stage (verified as given)"),
                        cons, objective, prewarp)
        return cand if cand is not None and cand.feasible else None

    bad: float | None = None
    for f in EASE_FACTORS:
        if f < floor:
            break
        cand = at(f)
        if cand is None:
            bad = f
            continue
        # between the last factor refused and this one: bisect (log) for the highest that verifies
        good = f
        for _ in range(EASE_BISECTIONS if bad is not None else 0):
            assert bad is not None
            mid = float(np.sqrt(good * bad))
            got = at(mid)
            if got is None:
                bad = mid
            else:
                good, cand = mid, got
        return cand
    return None

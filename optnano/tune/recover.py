"""Recovery stages: back-off when verification falls short, and the low-gain fallback.

The NLP's grid is coarser than the verifier's, so a solved NLP can still miss a margin between
grid points.  :func:`back_off` tightens the NLP's bounds by the verified shortfall and re-solves;
:func:`low_gain_fallback` scales a start's gain down until it verifies, and is what the tuner
tries last before it reports a problem infeasible.
"""

from __future__ import annotations

from typing import Callable, Sequence

import numpy as np

from optnano.errors import InfeasibleError
from optnano.tune.candidate import Candidate
from optnano.tune.design import DesignBounds
from optnano.tune.local import UNSTABLE_VIOLATION, LocalSearch
from optnano.tune.setup import TuneProblem
from optnano.tune.spec import Constraints
from optnano.tune.structures.base import ControllerStructure

__all__ = ["back_off", "low_gain_fallback", "infeasible_error"]

#: rounds after which the back-off over-tightens by 1.5x (a 1:1 step can creep up on a bound)
_CREEP_ROUNDS, _CREEP_FACTOR = 3, 1.5


def back_off(local: LocalSearch, cands: list[Candidate], max_rounds: int) -> tuple[list[Candidate], int]:
    """Re-solves from the least-violating candidate with bounds tightened by its shortfall.

    Returns the new candidates and the number of rounds run (it stops at the first feasible
    one, an unstable best, a failed solve, or ``max_rounds``).
    """
    cons = local.cons
    out: list[Candidate] = []
    c_eff = local.c_nlp
    rounds = 0
    while not any(c.feasible for c in cands + out) and (cands or out) and rounds < max_rounds:
        rounds += 1
        best = min(cands + out, key=lambda c: c.violation)
        if best.violation >= UNSTABLE_VIOLATION:  # the grid formulation cannot be trusted here
            break
        gms = [abs(g) for m in best.margins for g in m.gain_margins_db] or [np.inf]
        pms = [abs(v) for m in best.margins for v in m.phase_margins_deg] or [np.inf]
        mss = [m.ms_db for m in best.margins]
        f = 1.0 if rounds <= _CREEP_ROUNDS else _CREEP_FACTOR
        above = max([r.shortfall_db for r in best.beyond if not r.ok], default=0.0)
        c_eff = c_eff.tightened(
            f * max(0.0, cons.gm_db - min(gms), above) + 0.05, f * max(0.0, cons.pm_deg - min(pms)) + 0.1,
            0.0 if cons.ms_db is None else f * max(0.0, max(mss) - cons.ms_db) + 0.02)
        wc = max(local.problem.grid_crossover(best.x), local.problem.w[0])
        cand = local.finish(local.run(best.x, wc, c_eff), wc)
        if cand is None:
            break
        out.append(cand)
    return out, rounds


#: halvings of the gain the low-gain fallback tries, and bisection steps back up after
_FALLBACK_HALVINGS, _FALLBACK_BISECTIONS = 24, 6


def low_gain_fallback(problem: TuneProblem, bases: Sequence[tuple[np.ndarray, float]],
                      evaluate: Callable[[np.ndarray, float], Candidate | None]) -> Candidate | None:
    """A verified low-gain version of one of ``bases``: its gain scaled down until it verifies.

    A loop with an integrator and a stable plant meets modest margins once its gain is low
    enough (its crossover far below every resonance and delay); this is what the tuner tries
    before it reports a problem infeasible.  For each base in turn the gain is halved (at most
    24 times) until ``evaluate`` verifies the margins with every crossover still inside the
    verified range; the factor found is then raised by bisection against the last factor
    that failed (6 steps), so the fallback keeps as much gain as verifies.

    Parameters
    ----------
    problem : TuneProblem
        The problem (its structure scales the gain).
    bases : sequence of (numpy.ndarray, float)
        Parameters and prewarp (rad/s) to scale, best first.
    evaluate : callable
        ``evaluate(x, prewarp)``: the verified candidate of parameters ``x`` (None if invalid).

    Returns
    -------
    Candidate or None
        The feasible candidate with the largest verified factor, or None if none verifies.
    """
    def ok(c: Candidate | None) -> bool:
        return (c is not None and c.feasible
                and all(np.isfinite(m.crossover_hz) for m in c.margins))

    for x, prewarp in bases:
        f_bad, found = 1.0, None
        f = 0.5
        for _ in range(_FALLBACK_HALVINGS):
            cand = evaluate(problem.structure.scale_gain(x, f), prewarp)
            if cand is None:
                break
            if ok(cand):
                found = (f, cand)
                break
            if not all(np.isfinite(m.crossover_hz) for m in cand.margins):
                break  # the crossover left the verified range: lower gains cannot help
            f_bad, f = f, 0.5 * f
        if found is None:
            continue
        f_ok, best = found
        for _ in range(_FALLBACK_BISECTIONS):
            mid = float(np.sqrt(f_ok * f_bad))
            cand = evaluate(problem.structure.scale_gain(x, mid), prewarp)
            if ok(cand):
                assert cand is not None
                f_ok, best = mid, cand
            else:
                f_bad = mid
        return best
    return None


def infeasible_error(structure: ControllerStructure, cons: Constraints,
                     cands: list[Candidate],
                     design: DesignBounds | None = None) -> InfeasibleError:
    """The error for no verified candidate, with the best margins reached; every bound
    asked for is named (the margins and the design bounds: a design bound that no start met
    is not the margins' fault)."""
    best_m = min(cands, key=lambda c: c.violation).margins if cands else []
    reached_by_plant = {m.plant: {"gm_db": m.gm_db, "pm_deg": m.pm_deg, "ms_db": m.ms_db,
                                  "stable": m.stable} for m in best_m}
    best_c = min(cands, key=lambda c: c.violation) if cands else None
    beyond = [r for r in (best_c.beyond if best_c is not None else []) if not r.ok]
    if best_m:
        reached = "; ".join(f"{m.plant}: GM {m.gm_db:.2f} dB, PM {m.pm_deg:.2f} deg, "
                            f"{m.ms_text()}, {'stable' if m.stable else 'UNSTABLE'}" for m in best_m)
    else:
        reached = "no start converged"
    return InfeasibleError(
        f"no {structure.structure.value} controller meets GM >= {cons.gm_db} dB, "
        f"PM >= {cons.pm_deg} deg" + (f", Ms <= {cons.ms_db} dB" if cons.ms_db else "")
        + "".join(", " + t for t in (design.text() if design is not None else []))
        + f" on every plant; best reached: {reached}."
        + "".join(f" Above its fitted band: {r.message()}." for r in beyond), best=reached_by_plant)

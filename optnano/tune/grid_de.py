"""Differential evolution on the design grid's exact levels: a composition's global search.

A composition's best shapes often lie on narrow ridges (a lead's pole and a low-pass merged
into a double pole at one frequency, an integral corner traded against a lead zero) that the
coarse grid's corner spacing steps over and that no local move reaches from the basins it
finds (between them the crossover drops).  scipy's differential evolution searches the free
shape parameters' logs inside the structure's bounds, its population scored a generation at a
time by :func:`optnano.tune.levels.levels` (each shape's exact best gain on the design grid,
the margins and design bounds, stability); its first population holds the coarse grid's best
distinct shapes and a Latin-hypercube sample.  With a fixed seed it is deterministic.  Its best shapes
join the global stage's pool, and the design-grid climb (:mod:`optnano.tune.grid_climb`)
refines them.
"""

from __future__ import annotations

import numpy as np

from optnano.tune.grid_climb import in_family
from optnano.tune.levels import LevelGrid, levels, scores
from optnano.tune.setup import TuneProblem
from optnano.tune.shape_stability import StableBest
from optnano.tune.spec import Constraints, Objective

__all__ = ["grid_de", "POP_PER_PARAMETER", "GENERATIONS", "SEED"]

#: population per free parameter, generations, seed (the search is deterministic)
POP_PER_PARAMETER, GENERATIONS, SEED = 15, 60, 20201
#: the score given to a shape no gain makes feasible (the objective is a log, far below it)
_INFEASIBLE = 1e3
#: best distinct shapes returned
N_BEST = 4
#: shapes of one generation above the best stable one checked by the closed-loop poles
#: (:mod:`optnano.tune.shape_stability`), best first; the rest above it count as infeasible
_STABILITY_CHECKS = 6


def grid_de(problem: TuneProblem, grid: LevelGrid, cons: Constraints, objective: Objective,
            seeds: np.ndarray) -> tuple[np.ndarray, int]:
    """The best shapes (unit gain, rows, best first) of a differential evolution over the
    free shape parameters on ``grid``, its population started from ``seeds`` (unit-gain rows,
    best first) and a Latin-hypercube sample; and how many shapes it scored."""
    from scipy.optimize import differential_evolution  # here: scipy.optimize costs 0.3 s

    st = problem.structure
    seeds = np.atleast_2d(np.asarray(seeds, float))
    n_par = seeds.shape[1]
    free = np.array([i for i in range(n_par) if i not in st.gain_params], int)
    if not free.size or not len(seeds):
        return np.zeros((0, n_par)), 0
    lo, hi = st.log_bounds(problem.ctx, seeds[0])
    lo, hi = lo[free], hi[free]
    keep = hi > lo
    if not np.all(keep):  # a parameter fixed by its bounds: no dimension of the search
        return np.zeros((0, n_par)), 0
    seen = {"n": 0}
    gate = StableBest(problem)  # the population's best is always a stable closed loop

    def shapes_of(v: np.ndarray) -> np.ndarray:
        out = np.ones((v.shape[0], n_par))
        out[:, free] = np.exp(v)
        return in_family(problem, out, free, lo, hi)

    def cost(v: np.ndarray) -> np.ndarray:
        sh = shapes_of(np.atleast_2d(v.T))
        t, wc = levels(problem, sh, grid, cons)
        sc = gate.admit(sh, t, wc, scores(problem, sh, t, wc, cons, objective),
                        _STABILITY_CHECKS)
        seen["n"] += len(sh)
        return np.where(np.isfinite(sc), -sc, _INFEASIBLE)

    n_pop = POP_PER_PARAMETER * free.size
    rng = np.random.default_rng(SEED)
    init = lo + (hi - lo) * _sample(n_pop, free.size, rng)
    start = np.clip(np.log(seeds[:, free]), lo, hi)[: n_pop // 3]
    init[: len(start)] = start
    res = differential_evolution(cost, list(zip(lo, hi)), init=init, maxiter=GENERATIONS,
                                 vectorized=True, updating="deferred", polish=False,
                                 seed=SEED, tol=1e-10, mutation=(0.5, 1.0),
                                 recombination=0.7)
    pop = res.population if hasattr(res, "population") else np.atleast_2d(res.x)
    energies = getattr(res, "population_energies", None)
    order = np.argsort(energies) if energies is not None else np.arange(len(pop))
    best = shapes_of(pop[order][:N_BEST])
    return best, int(seen["n"])


def _sample(n: int, d: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` points of a Latin hypercube in [0, 1)^d (a seeded sample: each coordinate's n
    strata once; numpy alone, as scipy.stats costs a second to import)."""
    strata = np.stack([rng.permutation(n) for _ in range(d)], axis=1)
    return (strata + rng.random((n, d))) / n

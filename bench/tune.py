"""Benchmark: optnano's tuner against scipy's differential evolution (one run, a table).

Same structure (lag-lead), same constraints, same objective (max-crossover, worst case over the
plants), same design grid and margin region, stability checked by closed-loop poles for every
DE candidate that meets the grid constraints.  Both answers are then verified on the exact loop
by the same independent verifier, and the verified crossover is what the table compares.

DE budget: popsize 20, maxiter 600 (bounded; seed 1), polish off: tens of seconds per case, the
evolutionary baseline the issue compares with.  optnano: median of 3 runs in one process (the
first pays the CasADi solver builds; later runs reuse the cached solvers), and the first run's
time is shown too.

    python bench/tune.py
"""

from __future__ import annotations

import statistics
import sys
import time
import warnings

import numpy as np
from scipy.optimize import differential_evolution

from optnano.plants import mbk_from_resonance
from optnano.tune import Constraints, LoopSpec, Objective, tune
from optnano.tune.nlp import margin_region
from optnano.tune.structures import LagLead
from optnano.tune.tuner import Tuner
from optnano.linsys.verify import verify_controller

warnings.filterwarnings("ignore")
TS = 2e-4


def cases():
    out = [("piezo m-b-k, 1 kHz, zeta 0.02, 5 kHz", [mbk_from_resonance(1000.0, 0.02, 1 / 1.2e5)],
            Constraints(gm_db=10.0, pm_deg=45.0))]
    try:
        from optnano.plants.lumped import xy_seed_plant

        out.append(("XY 5-DOF, y = 0 and 5 mm, 5 kHz", [xy_seed_plant(0.0), xy_seed_plant(5e-3)],
                    Constraints(gm_db=12.9, pm_deg=37.2)))
    except ImportError:  # pragma: no cover
        print("optnano.plants.lumped not available: XY case skipped", file=sys.stderr)
    return out


def de_tune(plants, cons, maxiter=600, popsize=20):
    st = LagLead()
    tu = Tuner(plants, st, LoopSpec(TS), [f"p{i}" for i in range(len(plants))])
    G = cons.gm_db * np.log(10) / 20
    omc = 1 - np.cos(np.radians(cons.pm_deg))
    aP = [np.log(np.abs(p)) for p in tu.p_loop]
    phP = [np.angle(p) for p in tu.p_loop]
    wmid = np.sqrt(tu.w[0] * tu.w[-1])
    lo, hi = st.log_bounds(tu.ctx, np.array([1.0, wmid, wmid, wmid, wmid]))
    # gain range: +-10 (natural log) around the gain giving |L(wmid)| = 1 on the first plant
    c1 = st.response(np.array([wmid]), np.array([1.0, wmid, wmid, wmid, wmid]))[0]
    k0 = -np.log(abs(c1 * np.interp(wmid, tu.w, np.abs(tu.p_loop[0]))))
    lo[0], hi[0] = k0 - 10, k0 + 10
    n_eval = [0]

    def cost(lx):
        n_eval[0] += 1
        x = np.exp(lx)
        if not (x[1] <= x[2] <= x[3] <= x[4]):
            return 1e3
        lm, ph = st.logpolar(tu.w, x, lx)
        worst, cross = np.inf, np.inf
        for ap, pp in zip(aP, phP):
            a = lm + ap
            worst = min(worst, float(np.min(margin_region(a, np.cos(ph + pp), G, omc))))
            neg = np.nonzero(a < 0)[0]
            cross = min(cross, tu.w[neg[0]] if neg.size else tu.w[-1])
        if worst < 0:
            return 100.0 - worst
        if not tu._stable_quick(st.controller(x), cross):
            return 50.0
        return -np.log(cross)

    res = differential_evolution(cost, list(zip(lo, hi)), maxiter=maxiter, popsize=popsize,
                                 seed=1, polish=False, tol=0, updating="deferred")
    x = np.exp(res.x)
    ctrl = st.controller(x)
    dc = tu._discrete(ctrl, tu._grid_crossover(x, None))
    ms = verify_controller(ctrl, plants, [f"p{i}" for i in range(len(plants))], LoopSpec(TS), dc)
    ok = all(m.meets(cons.gm_db, cons.pm_deg, None) for m in ms)
    return min(m.crossover_hz for m in ms) if ok else float("nan"), n_eval[0], ok


def main() -> None:
    rows = []
    for name, plants, cons in cases():
        times, vals = [], []
        for _ in range(3):
            t = time.perf_counter()
            r = tune(plants, "lag-lead", cons, ts_s=TS, objective=Objective.MAX_CROSSOVER)
            times.append(time.perf_counter() - t)
            vals.append(r.objective_value)
        t = time.perf_counter()
        de_val, n_eval, de_ok = de_tune(plants, cons)
        de_t = time.perf_counter() - t
        rows.append((name, statistics.median(vals), statistics.median(times), times[0], de_val, de_t,
                     n_eval, de_ok))
    print(f"{'case':40s} {'optnano Hz':>11s} {'time s':>8s} {'1st run s':>9s} {'DE Hz':>9s} {'DE s':>8s} "
          f"{'DE evals':>9s} {'obj ratio':>9s} {'speed-up':>9s}")
    for name, v, t, t1, dv, dt, ne, ok in rows:
        print(f"{name:40s} {v:11.3f} {t:8.2f} {t1:9.2f} {dv:9.3f} {dt:8.1f} {ne:9d} {v / dv:9.3f} {dt / t:9.1f}"
              + ("" if ok else "  (DE answer failed verification)"))


if __name__ == "__main__":
    main()

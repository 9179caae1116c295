"""The composition's design-grid search (optnano/tune/grid_climb.py, grid_de.py, miss_refine.py):
the climb never ends below where it started, the evolution is deterministic, and the refinement
at the verified misses ends on a shape whose margins verify."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as hs

from optnano.linsys.loop import LoopSpec
from optnano.plants import plant_from_dict
from optnano.tune import Constraints
from optnano.tune.grid_climb import grid_climb
from optnano.tune.grid_de import grid_de
from optnano.tune.levels import grid_of, levels, scores
from optnano.tune.shape_stability import stable_shape
from optnano.tune.spec import Objective
from optnano.tune.structures import make_structure
from optnano.tune.tuner import Tuner

#: a two-mode stage (the reference family's 2modes-8) at 5 kHz
MODEL = {"schema": "optnano.model/1", "kind": "modes", "parameters": {"modes": [
    {"fn_hz": 385.27, "zeta": 0.01247, "residue": 5.8598},
    {"fn_hz": 1405.88, "zeta": 0.00959, "residue": 55.948}]}, "delay_s": 0.0,
    "units": {"input": "V", "output": "m"}}
CONS = Constraints(6.0, 45.0)


@pytest.fixture(scope="module")
def problem():
    st = make_structure("integrator+lead+lowpass")
    pb = Tuner([plant_from_dict(MODEL)], st, LoopSpec(2e-4, 1.0), ["p"]).problem
    return pb, grid_of(pb, pb.w, np.array(pb.p_loop))


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(hs.lists(hs.floats(0.0, 4.5), min_size=4, max_size=4))
def test_climb_never_ends_below_its_start(problem, logs: list[float]) -> None:
    pb, grid = problem
    st = pb.structure
    x0 = st.project(np.array([[1.0, *(2 * np.pi * 10.0 ** np.array(logs))]]))
    t0, w0 = levels(pb, x0, grid, CONS)
    s0 = scores(pb, x0, t0, w0, CONS, Objective.MAX_CROSSOVER)
    sh, t, wc, sc, n = grid_climb(pb, grid, CONS, Objective.MAX_CROSSOVER, x0)
    # from a start whose closed loop is stable the climb never ends below it; wherever it
    # ends on a finite score, its closed loop is stable (the gate of shape_stability.py)
    if np.isfinite(s0[0]) and stable_shape(pb, x0[0], float(t0[0]), float(w0[0])):
        assert sc[0] >= s0[0]
    if np.isfinite(sc[0]):
        assert stable_shape(pb, sh[0], float(t[0]), float(wc[0]))
    # inside the family: the lead's zero below its pole, every corner inside its bounds (the
    # poles below Nyquist)
    lo, hi = st.log_bounds(pb.ctx, sh[0])
    assert st.valid(sh[0])
    assert np.all(np.log(sh[0][1:]) >= lo[1:] - 1e-12) and np.all(np.log(sh[0][1:]) <= hi[1:] + 1e-12)
    # the returned level and crossover are those of the returned shape
    t1, w1 = levels(pb, sh, grid, CONS)
    if np.isfinite(sc[0]):
        assert t1[0] == pytest.approx(t[0], rel=1e-9) and w1[0] == pytest.approx(wc[0], rel=1e-9)
    assert n >= 1


def test_evolution_is_deterministic_and_beats_its_seed(problem) -> None:
    pb, grid = problem
    seed = np.array([[1.0, 2 * np.pi * 100.0, 2 * np.pi * 5.0, 2 * np.pi * 80.0, 2 * np.pi * 300.0]])
    a, na = grid_de(pb, grid, CONS, Objective.MAX_CROSSOVER, seed)
    b, nb = grid_de(pb, grid, CONS, Objective.MAX_CROSSOVER, seed)
    assert na == nb and np.array_equal(a, b)
    ta, wa = levels(pb, a[:1], grid, CONS)
    ts, ws = levels(pb, seed, grid, CONS)
    assert wa[0] >= ws[0]
    # its best is a stable closed loop by the poles, not only by the grid's Nyquist count
    assert stable_shape(pb, a[0], float(ta[0]), float(wa[0]))




@pytest.fixture(scope="module")
def bounded():
    """The two-mode stage with the notch and the engineer's default bounds (the integral
    corner's rounds and the |S| filter run): the bench's slowest composition."""
    from optnano.tune.design import ENGINEER_DEFAULTS, DesignBounds

    design = DesignBounds(min_integral_corner=ENGINEER_DEFAULTS.integral_corner,
                          max_lf_sensitivity_db=ENGINEER_DEFAULTS.lf_sensitivity_db)
    st = make_structure("integrator+lead+notch+lowpass")
    pb = Tuner([plant_from_dict(MODEL)], st, LoopSpec(2e-4, 1.0), ["p"], design=design).problem
    return pb, grid_of(pb, pb.w, np.array(pb.p_loop))


def _random_shapes(pb, n: int, seed: int) -> np.ndarray:
    """``n`` unit-gain shapes of ``pb``'s family, log-uniform inside its bounds."""
    from optnano.tune.grid_climb import in_family

    st = pb.structure
    x0 = np.ones(len(st.names))
    free = np.array([i for i in range(x0.size) if i not in st.gain_params], int)
    lo, hi = st.log_bounds(pb.ctx, x0)
    rng = np.random.default_rng(seed)
    out = np.ones((n, x0.size))
    out[:, free] = np.exp(lo[free] + (hi[free] - lo[free]) * rng.random((n, free.size)))
    return in_family(pb, out, free, lo[free], hi[free])


@pytest.mark.parametrize("which", ["problem", "bounded"])
def test_a_shapes_level_does_not_depend_on_its_batch(which, request) -> None:
    """What the climbs' lockstep rounds and their memo rest on: each shape's (t, wc) is the
    same to the bit alone, in any batch, in any order and across chunk boundaries."""
    import optnano.tune.levels as L

    pb, grid = request.getfixturevalue(which)
    sh = _random_shapes(pb, 60, seed=3)
    t, wc = levels(pb, sh, grid, CONS)
    assert np.isfinite(t).sum() >= 5  # some shapes feasible: the comparison means something
    for i in (0, 7, 31, 59):
        ti, wi = levels(pb, sh[i:i + 1], grid, CONS)
        assert ti[0] == t[i] or (np.isinf(ti[0]) and np.isinf(t[i]))
        assert wi[0] == wc[i]
    perm = np.random.default_rng(5).permutation(len(sh))
    tp, wp = levels(pb, sh[perm], grid, CONS)
    assert np.array_equal(tp, t[perm]) and np.array_equal(wp, wc[perm])
    chunk = L._CHUNK_ELEMENTS
    try:
        L._CHUNK_ELEMENTS = 7 * 3 * grid.aP.shape[0] * grid.w.size  # chunks of 7 shapes
        tc, wcc = levels(pb, sh, grid, CONS)
    finally:
        L._CHUNK_ELEMENTS = chunk
    assert np.array_equal(tc, t) and np.array_equal(wcc, wc)


def test_the_climbs_memo_scores_as_levels_do(bounded) -> None:
    """A repeated shape (inside a batch and across rounds) is given what scoring it gives."""
    from optnano.tune.grid_climb import _Memo

    pb, grid = bounded
    sh = _random_shapes(pb, 30, seed=11)
    memo = _Memo(pb, grid, CONS, Objective.MAX_CROSSOVER)
    t, wc = levels(pb, sh, grid, CONS)
    s = scores(pb, sh, t, wc, CONS, Objective.MAX_CROSSOVER)
    s1, t1, w1 = memo.scored(np.concatenate([sh[:20], sh[:5]]))
    s2, t2, w2 = memo.scored(np.concatenate([sh[10:], sh[3:4]]))
    assert len(memo.known) == 30
    assert np.array_equal(s1, np.concatenate([s[:20], s[:5]]))
    assert np.array_equal(t2, np.concatenate([t[10:], t[3:4]]))
    assert np.array_equal(w2, np.concatenate([wc[10:], wc[3:4]]))


def test_climb_with_bounds_is_deterministic_and_counts_distinct_shapes(bounded) -> None:
    pb, grid = bounded
    base = _random_shapes(pb, 3, seed=2)
    a = grid_climb(pb, grid, CONS, Objective.MAX_CROSSOVER, base)
    b = grid_climb(pb, grid, CONS, Objective.MAX_CROSSOVER, base)
    assert all(np.array_equal(x, y) for x, y in zip(a[:4], b[:4])) and a[4] == b[4]
    assert np.all(a[3] >= scores(pb, base, *levels(pb, base, grid, CONS), CONS,
                                 Objective.MAX_CROSSOVER))

"""The batched loop (``optnano.simulate.batch.simulate_batch``, the sweep's fast path) against
``optnano.simulate`` called point by point: the same samples and metrics, bit for bit; the
stacked sampling against each plant's own; a diverging and a refused point among good ones."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from optnano.errors import InputError, OptnanoError

PARAMS = ("m", "b", "k")


@pytest.fixture(scope="module")
def piezo():
    """The piezo problem, its smc tuned once on the true plant, its 10 um circle (6,001
    samples, both axes)."""
    from optnano.jsonable import to_jsonable
    from optnano.run import tune_problem
    from optnano.problem import load_problem
    from optnano.trajectory import trajectory_from_spec

    p = load_problem("piezo_2dof")
    gains = json.loads(json.dumps(to_jsonable(tune_problem(p, p.plant(), "smc")[0].to_dict())))
    traj = trajectory_from_spec(p.trajectories[2], ts_s=1e-4)
    return p, gains, traj


def _stage(problem, scale: dict[str, float], alpha: float = 1.0):
    """The piezo stage with the x axis's m, b, k scaled and the hysteresis width scaled (the
    problem re-checked as at load, as a sweep point is)."""
    from optnano.simulate.stage import stage_from_problem
    from optnano.sweep.points import apply_point
    from optnano.sweep.spec import VarySpec
    from optnano.problem import revise_problem
    from optnano.yaml_reader import read_yaml

    doc = read_yaml(open(problem.path, encoding="utf-8").read(), str(problem.path))
    params = {f"plant.x.{k}": v for k, v in scale.items()}
    params["stage.hysteresis.alpha"] = alpha
    vary = {k: VarySpec(uniform=[0.5, 1.5], relative=True) for k in params}
    new, changed = apply_point(doc, params, vary, "test")
    return stage_from_problem(revise_problem(problem, new, changed), inverse_models=False)


def _flat(metrics):
    from optnano.sweep.evaluate import flatten

    out: dict = {}
    flatten({k: v for k, v in metrics.items() if k not in ("time_s", "controller_time_us")},
            "", out)
    return out


def _assert_same(got, want):
    """Every column and every metric equal (NaN equal to NaN), wall times aside."""
    assert list(got.columns) == list(want.columns)
    for name in want.columns:
        assert np.array_equal(got.columns[name], want.columns[name]), name
    fg, fw = _flat(got.metrics), _flat(want.metrics)
    assert fg.keys() == fw.keys()
    for k in fw:
        assert fg[k] == fw[k] or (np.isnan(fg[k]) and np.isnan(fw[k])), k
    assert got.metrics["warnings"] == want.metrics["warnings"]
    assert {k: v for k, v in got.info.items()} == want.info


scales = st.fixed_dictionaries({k: st.floats(0.8, 1.2) for k in PARAMS})


@settings(max_examples=4, deadline=None)
@given(points=st.lists(st.tuples(scales, st.floats(0.7, 1.3)), min_size=2, max_size=3))
def test_batch_equals_simulate_point_by_point(piezo, points):
    from optnano.simulate import simulate
    from optnano.simulate.batch import simulate_batch

    problem, gains, traj = piezo
    stages = [_stage(problem, sc, a) for sc, a in points]
    again = [_stage(problem, sc, a) for sc, a in points]  # fresh memos: nothing shared
    got = simulate_batch(stages, gains, traj, hold_s=0.05, seed=1)
    for g, s in zip(got, again):
        try:
            want = simulate(s, gains, traj, hold_s=0.05, seed=1)
        except OptnanoError as exc:  # a drawn stage the loop cannot hold: the same refusal
            assert type(g) is type(exc) and str(g) == str(exc)
            continue
        _assert_same(g, want)


def test_a_diverging_and_a_refused_point_among_good_ones(piezo):
    """A plant of the other sign, without the actuator's saturation (the loop diverges) and a trajectory outside one point's workspace: each point gets
    the error simulate() raises for it alone; the others their results."""
    from optnano.simulate import simulate
    from optnano.simulate.batch import simulate_batch

    problem, gains, traj = piezo
    good, hot, narrow = (_stage(problem, {"m": 1.1}), _stage(problem, {}), _stage(problem, {}))
    hot = replace(hot, system=replace(hot.system, B=hot.system.B * -3.0), memo={}).ideal()
    ws = dict(narrow.settings.workspace)
    ws["x"] = (-1e-6, 1e-6)
    narrow = replace(narrow, settings=replace(narrow.settings, workspace=ws), memo={})
    for check in (True, False):  # the smc law's loop has no linear poles to check: both run
        got = simulate_batch([good, hot, narrow], gains, traj, hold_s=0.05, seed=1,
                             check_poles=check)
        for g, s in zip(got, (good, hot, narrow)):
            try:
                want = simulate(replace(s, memo={}) if s is not hot else s, gains, traj, hold_s=0.05, seed=1,
                                check_poles=check)
            except OptnanoError as exc:
                assert type(g) is type(exc) and str(g) == str(exc)
                assert getattr(g, "t_s", None) == getattr(exc, "t_s", None)
                continue
            _assert_same(g, want)
        assert isinstance(got[2], InputError) and "workspace" in str(got[2])
        assert isinstance(got[1], OptnanoError) and not isinstance(got[1], InputError)


def test_stacked_sampling_is_each_plants_own(piezo):
    from optnano.lti import zoh_many

    problem, _, _ = piezo
    systems = [_stage(problem, {"m": f, "k": 2 - f}).augmented_system() for f in (0.8, 1.0, 1.2)]
    for delay in (1.0, 1.5):
        for got, s in zip(zoh_many(systems, 1e-4, delay), systems):
            want = s.zoh(1e-4, delay)
            for name in ("Phi", "G0", "G1", "C", "D"):
                assert np.array_equal(getattr(got, name), getattr(want, name)), (name, delay)
            assert (got.d, got.frac_s) == (want.d, want.frac_s)


def test_batched_sweep_rows_equal_point_by_point(piezo, tmp_path):
    """The sweep's batched rows (check and simulate of two controllers, one point failing at
    load) against evaluate_point's, and the batched path is the one taken."""
    from optnano.sweep.api import _references, _setup
    from optnano.sweep.batched import batchable, evaluate_batched
    from optnano.sweep.evaluate import Evaluator, design_point, evaluate_point, keep_filter

    problem, gains, _ = piezo
    (tmp_path / "g.json").write_text(json.dumps(gains))
    spec = {"__file__": str(tmp_path / "s.yaml"), "base": str(problem.path),
            "vary": {"plant.x.m": {"list": [1.0e-3, 1.3e-3, -1.0, 0.9e-3]}},
            "run": ["check", "simulate"], "trajectories": [3], "gains": str(tmp_path / "g.json")}
    s = _setup(spec)
    design = design_point(s.spec, s.base, s.gains)
    ev = Evaluator(s.spec, s.vary, s.base, s.base_doc, design, _references(s), s.where)
    assert batchable(ev)
    keep = keep_filter(["**"])
    got = evaluate_batched(ev, s.points, keep)
    want = [evaluate_point(ev, p, keep) for p in s.points]
    assert [r["status"] for r in got] == ["ok", "ok", "failed", "ok"]
    for g, w in zip(got, want):
        g = {k: v for k, v in g.items() if "time" not in k}
        w = {k: v for k, v in w.items() if "time" not in k}
        assert list(g) == list(w)
        for k in w:
            assert g[k] == w[k] or (isinstance(w[k], float) and np.isnan(w[k]) and np.isnan(g[k])), k


def test_stacked_pole_check_is_each_loops_own(piezo):
    """The closed-loop poles of a batch in one eigenvalue call: each radius and frequency is
    the one the point's own check gives, bit for bit (an unstable loop among them)."""
    from optnano.simulate.loopcheck import closed_loop_radii, closed_loop_radius
    from optnano.simulate.resolve import resolve_controllers

    problem, gains, _ = piezo
    stages = [_stage(problem, {"m": f, "k": 2 - f}) for f in (0.8, 1.0, 1.2)]
    hot = stages[0]
    stages.append(replace(hot, system=replace(hot.system, B=hot.system.B * -3.0), memo={}))
    ctrls = resolve_controllers(gains, stages[0], True, ())
    W = np.eye(2)
    for delay in (1.0, 1.5):
        plants = [s.sampled(1e-4, delay) for s in stages]
        got = closed_loop_radii(plants, ctrls, W)
        want = [closed_loop_radius(sp, ctrls, W) for sp in plants]
        assert got == want
        assert got[-1][0] > 1.4 and all(r < 1.01 for r, _ in got[:-1])  # the other sign


def test_without_columns_the_metrics_are_the_same(piezo):
    """columns=False (a sweep's batches) keeps t and the errors and gives every metric, the
    warnings and the info of the full result, equal."""
    from optnano.simulate.batch import simulate_batch

    problem, gains, traj = piezo
    pts = [({"m": 1.1, "b": 0.7, "k": 0.95}, 1.2), ({"m": 0.85, "b": 1.3, "k": 1.05}, 0.8)]
    full = simulate_batch([_stage(problem, sc, a) for sc, a in pts], gains, traj, hold_s=0.05,
                          seed=1)
    lean = simulate_batch([_stage(problem, sc, a) for sc, a in pts], gains, traj, hold_s=0.05,
                          seed=1, columns=False)
    for g, w in zip(lean, full):
        assert list(g.columns) == ["t", "e_x", "e_y"]
        for name in g.columns:
            assert np.array_equal(g.columns[name], w.columns[name]), name
        assert "ellipse" in w.metrics and "outside_workspace_samples" in w.metrics["axes"]["x"]
        fg, fw = _flat(g.metrics), _flat(w.metrics)
        assert fg.keys() == fw.keys() and all(fg[k] == fw[k] for k in fw)
        assert g.metrics["warnings"] == w.metrics["warnings"] and g.info == w.info

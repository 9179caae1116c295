"""The crossover-noise front of a composition (issue 20, item 2): ``optnano tune --pareto`` of a
composition, each point checked by ``tests/independent_model_loop.py`` (python-control's exact
ZOH of the model, scipy's ``sosfreqz`` of the written sections: no optnano code)."""

from __future__ import annotations

import json

import numpy as np

import independent_model_loop as iml
from optnano.problem import load_problem
from optnano.tune import Constraints, tune
from optnano.tune.design import DesignBounds
from optnano.tune.front import noise_front

TS = 1e-4


def test_front_points_meet_their_noise_bounds_and_margins_independently() -> None:
    model = load_problem("piezo_2dof").plants()[0]
    loop = iml.ModelLoop(model.to_dict(), TS, n=20000)

    def solve(d: DesignBounds):  # type: ignore[no-untyped-def]
        return tune([model], "integrator+lead+lowpass", Constraints(6.0, 45.0), ts_s=TS, design=d)

    points = noise_front(solve, DesignBounds(sensor_noise=1.0), n_points=2, span=3.0)
    assert [p.max_command_noise is None for p in points] == [True, False, False]
    assert all(p.feasible for p in points)
    prev = np.inf
    for p in points:
        got = loop.figures(np.array(p.result.discrete.sos), 50.0)
        assert got["stable"] and got["gm_db"] >= 6 - 0.05 and got["pm_deg"] >= 45 - 0.1
        # the command noise read independently (8192 uniform points against the tuner's 4096)
        assert abs(got["noise"] / p.command_noise_rms - 1) < 0.01
        if p.max_command_noise is not None:
            assert got["noise"] <= p.max_command_noise * 1.01
        # a tighter noise bound cannot raise the crossover (the feasible sets are nested)
        assert p.crossover_hz <= prev * (1 + 1e-3)
        prev = p.crossover_hz
    assert points[-1].command_noise_rms < points[0].command_noise_rms / 2.5


def test_pareto_of_a_composition_writes_the_front_csv(cli, tmp_path) -> None:
    (tmp_path / "m.json").write_text(json.dumps(load_problem("piezo_2dof").plants()[0].to_dict()))
    out = tmp_path / "front.csv"
    r = cli("tune", "--plant", tmp_path / "m.json", "--ts", "1e-4", "--structure",
            "integrator+lead+lowpass", "--pareto", out, "--pareto-points", "2", "--json")
    assert r.code == 0, r
    rows = [line.split(",") for line in out.read_text().splitlines()]
    assert rows[0] == ["max_command_noise", "feasible", "crossover_hz", "command_noise_rms",
                       "gm_db", "pm_deg", "ms_db"]
    assert len(rows) == 4 and rows[1][0] == "" and all(row[1] == "1" for row in rows[1:])
    assert len(json.loads(r.out)["points"]) == 3


def test_front_gaps_found_and_said() -> None:
    """The XY stage's front (docs/default-objective.md): the crossover falls from 117 Hz to
    4.19 Hz between two neighbouring bounds; that is its one gap, and it is said in words.
    Infeasible points are skipped, and a continuous front has none."""
    from optnano.tune.front import FrontPoint, front_gaps, gaps_text

    def pt(cap, fc, noise):  # type: ignore[no-untyped-def]
        return FrontPoint(cap, True, fc, noise)

    xy = [pt(None, 219.70, 1.21e-3), pt(1.21e-3, 219.50, 1.209e-3), pt(6.12e-4, 181.42, 6.11e-4),
          pt(3.10e-4, 147.08, 3.10e-4), pt(1.57e-4, 117.34, 1.57e-4), FrontPoint(1.1e-4, False),
          pt(7.96e-5, 4.19, 1.25e-7), pt(4.03e-5, 4.19, 1.25e-7)]
    gaps = front_gaps(xy)
    assert [(a.crossover_hz, b.crossover_hz) for a, b in gaps] == [(117.34, 4.19)]
    text = gaps_text(xy)
    assert "117 Hz to 4.19 Hz" in text and "0.000157 and 7.96e-05" in text
    assert front_gaps(xy[:5]) == [] and gaps_text(xy[:5]) == ""


def test_a_tighter_bounds_better_design_answers_the_looser_ones() -> None:
    """A search under a looser bound can end lower than one under a tighter bound (found by a
    new user: 173.26 Hz at 0.0098 and 173.98 Hz at 0.0050); the tighter design meets the
    looser bound, so the front gives it there. A stub solver with those ends."""
    from types import SimpleNamespace

    from optnano.errors import InfeasibleError

    def result(hz: float, noise: float):  # what the front reads of a TuneResult
        m = SimpleNamespace(crossover_hz=hz, gm_db=6.0, pm_deg=45.0, ms_db=5.0)
        return SimpleNamespace(margins=[m], info=SimpleNamespace(
            noise={"design": {"command_noise_per_unit": noise}}))

    ends = {None: (180.0, 0.02)}

    def solve(d: DesignBounds):  # type: ignore[no-untyped-def]
        cap = d.max_command_noise
        if cap is None:
            return result(*ends[None])
        if cap > 0.015:
            return result(170.0, 0.0149)   # the search ended low under the loosest bound
        if cap > 0.008:
            raise InfeasibleError("nothing verified")  # and nothing under the next
        return result(175.0, 0.0049)       # while the tighter bound found more

    points = noise_front(solve, DesignBounds(sensor_noise=1.0), n_points=3, span=4.0)
    caps = [p.max_command_noise for p in points]
    assert caps[0] is None and caps[1] > 0.015 and 0.008 < caps[2] <= 0.015 and caps[3] <= 0.008
    hz = [p.crossover_hz for p in points]
    assert hz == [180.0, 175.0, 175.0, 175.0] and all(p.feasible for p in points)
    assert all(p.command_noise_rms <= (c or np.inf) for p, c in zip(points, caps))

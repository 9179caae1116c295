"""optnano sweep: the sweep file's checks, the points, the rows against the plain Python API,
resume, failures, the summary's numbers, the command line."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml

from optnano.errors import ModelError

ROOT = Path(__file__).resolve().parents[1]
PIEZO = ROOT / "problems" / "piezo_2dof.yaml"


@pytest.fixture(scope="module")
def smc_gains(tmp_path_factory):
    """The smc tuned once on the piezo problem's true plant (as a sweep designs it)."""
    from optnano.jsonable import to_jsonable
    from optnano.run import tune_problem
    from optnano.problem import load_problem

    p = load_problem(PIEZO)
    doc = to_jsonable(tune_problem(p, p.plant(), "smc")[0].to_dict())
    path = tmp_path_factory.mktemp("gains") / "gains.json"
    path.write_text(json.dumps(doc))
    return path


def _spec(tmp_path: Path, gains: Path, **over) -> Path:
    doc = {"base": str(PIEZO), "gains": str(gains),
           "vary": {"plant.x.m": {"uniform": [0.8, 1.2], "relative": True},
                    "stage.hysteresis.alpha": {"normal": [0.36, 0.03]}},
           "count": 4, "seed": 3, "run": ["simulate"], "trajectories": [3]}
    doc.update(over)
    path = tmp_path / "sweep.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


# -- the sweep file ---------------------------------------------------------------------------

@pytest.mark.parametrize("change, words", [
    ({"vary": {"plant.x.m": {"uniform": [0.8, 1.2], "grid": [1, 2]}}}, "exactly one of"),
    ({"vary": {"plant.x.m": {"grid": [1, 2]}}, "count": None}, "points must be"),
    ({"vary": {"plant.x.m": {"uniform": [1.2, 0.8]}}}, "lo <= hi"),
    ({"vary": {"plant.x.m": {"normal": [1.0, 0.0]}}}, "std > 0"),
    ({"run": ["simulate", "fly"]}, "field run[1]"),
    ({"colour": "red"}, "unknown key(s) colour"),
    ({"count": None}, "field count is missing"),
    ({"count": "ten"}, "field count must be a whole number"),
])
def test_spec_refused_with_file_and_field(tmp_path, smc_gains, change, words):
    from optnano.sweep.spec import load_sweep_spec

    doc = yaml.safe_load(_spec(tmp_path, smc_gains).read_text())
    doc.update(change)
    doc = {k: v for k, v in doc.items() if v is not None}
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(ModelError) as exc:
        load_sweep_spec(path)
    assert str(exc.value).startswith(str(path)) and words in str(exc.value), exc.value


def test_cli_bad_spec_exit_2_no_output(tmp_path, smc_gains, cli):
    doc = yaml.safe_load(_spec(tmp_path, smc_gains).read_text())
    doc["vary"]["plant.x.mass"] = {"uniform": [1, 2]}
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(doc))
    out = tmp_path / "out"
    r = cli("sweep", str(bad), "--out", str(out), "--workers", "0")
    assert r.code == 2, r
    assert "plant.x.mass" in r.err and "has no 'mass'" in r.err and "Traceback" not in r.err
    assert not (out / "results.parquet").exists()


def test_cli_scheduler_unreachable_exit_2(tmp_path, smc_gains, cli):
    r = cli("sweep", str(_spec(tmp_path, smc_gains)), "--out", str(tmp_path / "o"),
            "--scheduler", "tcp://127.0.0.1:9")
    assert r.code == 2 and "cannot connect" in r.err and "Traceback" not in r.err, r


# -- the points -------------------------------------------------------------------------------

def test_more_draws_keep_the_earlier_points():
    from optnano.sweep.points import make_points
    from optnano.sweep.spec import VarySpec

    vary = {"a": VarySpec(uniform=[0.0, 1.0]), "b": VarySpec(normal=[2.0, 0.5]),
            "c": VarySpec(grid=[1.0, 3.0], points=3)}
    few = make_points(vary, 5, 7, "base", "f")
    many = make_points(vary, 9, 7, "base", "f")
    assert len(few) == 15 and len(many) == 27
    # the grid value of the first combination, first 5 draws: the same points, the same ids
    assert [p.params["c"] for p in few[:5]] == [1.0] * 5
    a_few = [p.params["a"] for p in few[:5]]
    assert a_few == [p.params["a"] for p in many[:5]]
    assert len({p.id for p in many}) == 27
    assert make_points(vary, 5, 8, "base", "f")[0].id != few[0].id  # another seed, other points


def test_problem_at_a_point_is_the_file_with_those_values(tmp_path):
    """The point's problem (only its sections re-checked) against the whole file written with
    the point's values and loaded afresh; and m, b, k derived from the resonance (eq. 8) give
    back the same plant at factor 1."""
    from optnano.problem import load_problem
    from optnano.sweep.evaluate import Evaluator
    from optnano.sweep.points import Point, apply_point
    from optnano.sweep.spec import SweepSpec, VarySpec
    from optnano.yaml_reader import read_yaml

    base = load_problem(PIEZO)
    doc = read_yaml(PIEZO.read_text(), str(PIEZO))
    vary = {"plant.x.m": VarySpec(uniform=[0.8, 1.2], relative=True),
            "stage.hysteresis.alpha": VarySpec(uniform=[0.2, 0.4]),
            "tune.gm_db": VarySpec(list=[5.0, 7.0])}
    params = {"plant.x.m": 1.1, "stage.hysteresis.alpha": 0.3, "tune.gm_db": 7.0}
    ev = Evaluator(SweepSpec(base="x", vary={}, run=["simulate"]), vary, base, doc, None, [],
                   str(PIEZO))
    got = ev.problem_at(Point(0, params, "id"))
    changed, _ = apply_point(doc, params, vary, str(PIEZO))
    path = tmp_path / "piezo_point.yaml"
    path.write_text(yaml.safe_dump(changed))
    ref = load_problem(path)
    assert got.plant_spec == ref.plant_spec
    assert got.section("stage") == ref.section("stage")
    assert got.tune == ref.tune and got.tune["gm_db"] == 7.0
    assert got.section("stage").hysteresis.alpha == 0.3
    x0, x1 = base.plant(), got.plant()
    assert x1.m == pytest.approx(1.1 * x0.m, rel=1e-12)
    assert (x1.b, x1.k) == pytest.approx((x0.b, x0.k), rel=1e-12)
    same = ev.problem_at(Point(0, {"plant.x.m": 1.0}, "id"))
    assert same.plant().m == pytest.approx(x0.m, rel=1e-12)


# -- rows against the plain API ------------------------------------------------------------------

def _plain_rows(spec_path: Path, gains: Path) -> list[dict]:
    """The rows by hand: each point's problem, then ``optnano.simulate`` as optnano run calls it."""
    import optnano
    from optnano.jsonable import read_json
    from optnano.problem import load_problem
    from optnano.simulate.experiments import HOLD_S
    from optnano.sweep.api import _setup
    from optnano.sweep.evaluate import Evaluator, flatten
    from optnano.sweep.points import base_hash, point_id
    from optnano.trajectory import trajectory_from_spec

    s = _setup(str(spec_path))
    base = load_problem(PIEZO)
    traj = trajectory_from_spec(base.trajectories[2], ts_s=1e-4)
    ev = Evaluator(s.spec, s.vary, s.base, s.base_doc, None, [], s.where)
    doc = read_json(gains, "gains")
    rows = []
    for p in s.points:
        assert p.id == point_id(base_hash(s.base_doc), p.params)
        res = optnano.simulate(ev.problem_at(p), doc, traj, hold_s=HOLD_S, seed=1)
        m: dict = {}
        flatten(res.metrics, "simulate.trajectory_03_circle.smc", m)
        rows.append({"point_id": p.id, **p.params, **m})
    return rows


def _assert_rows_equal(table, plain):
    rows = table.to_pylist()
    assert [r["point_id"] for r in rows] == [r["point_id"] for r in plain]
    for got, want in zip(rows, plain):
        assert got["status"] == "ok", got["message"]
        keys = [k for k in got if k.startswith("simulate.") and not k.endswith("diverged")]
        assert len(keys) >= 10
        for k in keys:
            assert got[k] == want[k], k  # the same loop, the same numbers: equal, not close


def test_rows_equal_the_plain_api_in_process(tmp_path, smc_gains):
    import optnano

    spec = _spec(tmp_path, smc_gains)
    table = optnano.sweep(spec, out=tmp_path / "o", workers=0)
    _assert_rows_equal(table, _plain_rows(spec, smc_gains))
    on_disk = pq.read_table(tmp_path / "o" / "results.parquet")
    assert on_disk.equals(table)
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["schema"] == "optnano.sweep/1" and summary["points"] == 4


@pytest.mark.slow  # starts a Dask LocalCluster (the in-process equality runs by default)
def test_rows_equal_the_plain_api_on_a_local_cluster(tmp_path, smc_gains):
    """Two worker processes on 127.0.0.1; the same rows as the plain loop (and as in-process)."""
    from optnano.sweep.api import run_sweep

    spec = _spec(tmp_path, smc_gains, count=6, batch=2)
    run = run_sweep(spec, tmp_path / "o", workers=2, report=False)
    assert run.summary["engine"]["backend"] == "local"
    assert run.summary["engine"]["workers"] == 2 and run.summary["engine"]["tasks"] == 2
    _assert_rows_equal(run.table, _plain_rows(spec, smc_gains))


def test_resume_computes_only_the_missing_points(tmp_path, smc_gains):
    from optnano.sweep.api import run_sweep

    spec = _spec(tmp_path, smc_gains, batch=1)
    first = run_sweep(spec, tmp_path / "o", workers=0, report=False)
    chunks = sorted((tmp_path / "o" / "chunks").glob("part-*.parquet"))
    assert len(chunks) == 4
    chunks[2].unlink()  # as if the sweep had been killed before that batch finished
    again = run_sweep(spec, tmp_path / "o", workers=0, report=False)
    assert again.summary["engine"]["computed"] == 1 and again.summary["engine"]["skipped"] == 3
    assert again.table.equals(first.table)
    more = run_sweep(_spec(tmp_path, smc_gains, batch=1, count=6), tmp_path / "o", workers=0,
                     report=False)  # more draws: the first four points kept, two computed
    assert more.summary["engine"]["computed"] == 2
    assert more.table.slice(0, 4).equals(first.table)


def test_another_sweep_in_the_same_folder_is_refused(tmp_path, smc_gains, cli):
    first = cli("sweep", str(_spec(tmp_path, smc_gains, count=1)), "--out", str(tmp_path / "o"),
                "--workers", "0", "--json", "--no-report")
    assert first.code == 0, first
    doc = json.loads(first.out)
    assert doc["schema"] == "optnano.sweep/1" and doc["points"] == 1 and doc["ok"] == 1
    other = _spec(tmp_path, smc_gains, count=1, seed=99)
    r = cli("sweep", str(other), "--out", str(tmp_path / "o"), "--workers", "0")
    assert r.code == 2 and "holds the results of another sweep" in r.err, r



def test_a_rerun_with_nothing_left_says_so(tmp_path, smc_gains, cli):
    """A rerun into a folder that holds every point starts no engine; its line says that
    (found by a new user: 'local backend, None workers, 0 tasks of 1 points')."""
    spec = str(_spec(tmp_path, smc_gains, count=1))
    assert cli("sweep", spec, "--out", str(tmp_path / "o"), "--workers", "0",
               "--no-report").code == 0
    r = cli("sweep", spec, "--out", str(tmp_path / "o"), "--workers", "0", "--no-report")
    assert r.code == 0, r
    first = r.out.splitlines()[0]
    assert "(0 computed, 1 already in" in first and "nothing to compute" in first
    assert "None" not in first

def test_a_failed_point_does_not_stop_the_others(tmp_path, smc_gains):
    from optnano.sweep.api import run_sweep

    spec = _spec(tmp_path, smc_gains, count=None,
                 vary={"plant.x.damping_ratio": {"list": [0.05, -0.2, 0.06]}})
    run = run_sweep(spec, tmp_path / "o", workers=0, report=False)
    rows = run.table.to_pylist()
    assert [r["status"] for r in rows] == ["ok", "failed", "ok"]
    assert "plant.x" in rows[1]["message"] and "damping" in rows[1]["message"]
    assert rows[1]["simulate.trajectory_03_circle.smc.contour.rms_error_m"] is None
    assert run.summary["failed"] == 1 and run.summary["failures"][0]["point_id"] == rows[1]["point_id"]


# -- the summary's numbers -----------------------------------------------------------------------

def test_summary_percentiles_and_worst_point(tmp_path, smc_gains):
    from optnano.sweep.api import run_sweep

    run = run_sweep(_spec(tmp_path, smc_gains, count=5), None, workers=0, report=False)
    key = "simulate.trajectory_03_circle.smc.contour.max_error_m"
    v = np.array(run.table.column(key).to_pylist())
    m = run.summary["metrics"][key]
    assert m["percentiles"]["p50"] == pytest.approx(np.median(v), rel=1e-12)
    assert m["max"] == v.max() and m["worst"]["value"] == v.max()
    i = int(np.argmax(v))
    assert m["worst"]["parameters"]["plant.x.m"] == run.table.column("plant.x.m")[i].as_py()


def test_signed_margins_over_plants_are_the_nearest_zero():
    """The gains document's margins are signed (negative PM: the phase beyond -180 deg at that
    crossing, a phase-stabilised mode's); over the plants the worst is the nearest zero, as
    among one loop's crossings, and its size is kept beside it."""
    from optnano.sweep.evaluate import _worst_margins

    m = _worst_margins([
        {"gm_db": 6.6, "pm_deg": -56.4, "ms_db": 7.0, "crossover_hz": 105.0, "stable": True},
        {"gm_db": -3.0, "pm_deg": 45.1, "ms_db": 9.0, "crossover_hz": 98.0, "stable": True},
        {"gm_db": None, "pm_deg": None, "ms_db": None, "crossover_hz": None, "stable": False}])
    assert m["pm_deg"] == 45.1 and m["pm_abs_deg"] == 45.1  # not -56.4, the most negative
    assert m["gm_db"] == -3.0 and m["gm_abs_db"] == 3.0
    assert m["ms_db"] == 9.0 and m["crossover_hz"] == 98.0 and m["stable"] == 0.0


def test_worst_signed_margin_is_the_smallest_in_size():
    """The summary's worst point and the robust re-tune's ranking read a signed margin by its
    size; an error or a plain margin as before."""
    import pyarrow as pa

    from optnano.sweep.robust import worst_points
    from optnano.sweep.summary import distributions

    t = pa.table({"point_id": ["a", "b", "c", "d"], "status": ["ok"] * 4,
                  "plant.x.m": [1.0, 2.0, 3.0, 4.0],
                  "check.c.pm_deg": [-50.0, 45.0, -21.9, 30.0],
                  "check.c.pm_abs_deg": [50.0, 45.0, 21.9, 30.0],
                  "check.c.crossover_hz": [100.0, 90.0, 95.0, 120.0],
                  "simulate.t.c.contour.max_error_m": [1e-8, 3e-8, 2e-8, 0.5e-8]})
    d = distributions(t, ["plant.x.m"])
    assert d["check.c.pm_deg"]["worst"]["value"] == -21.9
    assert d["check.c.pm_deg"]["worst"]["parameters"]["plant.x.m"] == 3.0
    assert d["check.c.pm_abs_deg"]["worst"]["value"] == 21.9
    assert d["check.c.crossover_hz"]["worst"]["value"] == 90.0
    assert d["simulate.t.c.contour.max_error_m"]["worst"]["value"] == 3e-8
    # the signed margin names its size: the summary text and the report show the size only
    assert d["check.c.pm_deg"]["size_metric"] == "check.c.pm_abs_deg"
    assert "size_metric" not in d["check.c.pm_abs_deg"]
    assert "size_metric" not in d["check.c.crossover_hz"]
    from optnano.report.sections_sweep import _percentile_rows, _worst_rows
    shown = [r[0].replace("\u200b", "") for r in _percentile_rows({"metrics": d})]
    assert "check.c.pm_abs_deg" in shown and "check.c.pm_deg" not in shown
    assert len(_worst_rows({"metrics": d})) == len(shown)
    assert worst_points(t, "check.c.pm_deg", 2, False) == ["c", "d"]
    assert worst_points(t, "check.c.crossover_hz", 2, False) == ["b", "c"]
    assert worst_points(t, "simulate.t.c.contour.max_error_m", 2, True) == ["b", "c"]


def test_pareto_front_is_the_brute_force_one():
    """Against the definition, point by point (hypothesis: random tables with ties)."""
    import pyarrow as pa
    from hypothesis import given, settings
    from hypothesis import strategies as st

    from optnano.sweep.summary import pareto_front

    @settings(max_examples=60, deadline=None)
    @given(st.lists(st.tuples(st.integers(0, 5), st.integers(0, 5), st.integers(0, 5)),
                    min_size=1, max_size=25))
    def check(pts):
        t = pa.table({"a": [float(p[0]) for p in pts], "b": [float(p[1]) for p in pts],
                      "c": [float(p[2]) for p in pts]})
        got = pareto_front(t, ["a"], ["b", "c"])
        want = []
        for i, p in enumerate(pts):
            dominated = any(q[0] >= p[0] and q[1] <= p[1] and q[2] <= p[2] and q != p for q in pts)
            if not dominated:
                want.append(i)
        assert got == want

    check()


@pytest.mark.slow
def test_robust_retune_holds_the_margins_on_the_worst_points(tmp_path, smc_gains):
    """The lag-lead re-tuned with the worst points (of its gain margin) as extra plants meets
    the problem's 6 dB on them: the second sweep's check at those points, which recomputes the
    margins from the new gains on the point's plants."""
    from optnano.sweep.api import run_sweep

    spec = _spec(tmp_path, smc_gains, count=None, controllers=["lag-lead"],
                 run=["check"], vary={"plant.x.b": {"list": [0.5, 1.5], "relative": True},
                                      "plant.x.m": {"list": [0.8, 1.2], "relative": True}},
                 robust={"metric": "check.lag-lead.gm_db", "larger_is_worse": False, "worst": 2})
    doc = yaml.safe_load(spec.read_text())
    doc.pop("gains")
    spec.write_text(yaml.safe_dump(doc))
    run = run_sweep(spec, tmp_path / "o", workers=0, report=False)
    chosen = [c["point_id"] for c in run.summary["robust"]["tuned_on"]]
    assert len(chosen) == 2
    nominal = dict(zip(run.table.column("point_id").to_pylist(),
                       run.table.column("check.lag-lead.gm_db").to_pylist()))
    robust = dict(zip(run.robust.table.column("point_id").to_pylist(),
                      run.robust.table.column("check.lag-lead.gm_db").to_pylist()))
    assert sorted(nominal, key=nominal.get)[:2] == chosen  # the two smallest margins
    assert nominal[chosen[0]] < 6.0  # the nominal design misses 6 dB there: the test can fail
    for pid in chosen:
        assert robust[pid] >= 6.0 - 1e-6, (nominal[pid], robust[pid])
    assert (tmp_path / "o" / "robust" / "results.parquet").is_file()


def test_a_sweep_that_tunes_every_point_has_no_pilot(tmp_path, smc_gains):
    """``run: [tune]``: every point goes to the engine, one a task (a tune is about a second
    of work), none to the client's timing pilot; each row has its tuned margins."""
    from optnano.sweep.api import run_sweep

    spec = _spec(tmp_path, smc_gains, count=2, run=["tune"], controllers=["smc"])
    spec_doc = yaml.safe_load(spec.read_text())
    del spec_doc["gains"]
    spec.write_text(yaml.safe_dump(spec_doc))
    run = run_sweep(spec, None, workers=0, report=False)
    eng = run.summary["engine"]
    assert eng["batch"] == 1 and eng["tasks"] == 2 and "point_s" not in eng
    assert run.summary["ok"] == 2
    gm = run.table.column("tune.smc.gm_db").to_pylist()
    assert all(g >= 6.0 - 1e-6 for g in gm)  # the seed's 6 dB, verified at each point

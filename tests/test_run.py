"""``optnano run``: the whole pipeline on the bundled problems, and its failure behaviour."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from optnano.problem import load_problem


@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    from optnano_cli.main import main
    import contextlib
    import io

    out = tmp_path_factory.mktemp("run") / "result"
    # an earlier run of another problem in the same folder, and a file of the user's
    out.mkdir()
    earlier = ["xy_x.h", "trajectory_09_circle.csv", "model.json", "summary.json"]
    for name in earlier + ["notes.txt"]:
        (out / name).write_text("earlier\n")
    (out / "summary.json").write_text(json.dumps({"schema": "optnano.run/1", "files": earlier}))
    buf, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(err):
        code = main(["run", "--out", str(out)])
    default_run_stderr.append(err.getvalue())
    return code, out, buf.getvalue()


default_run_stderr: list[str] = []


def test_default_run_clears_the_earlier_runs_files_and_says_so(default_run):
    code, out, text = default_run
    assert code == 0
    names = {p.name for p in out.iterdir()}
    assert "xy_x.h" not in names and "trajectory_09_circle.csv" not in names
    assert (out / "notes.txt").read_text() == "earlier\n"  # not the run's: left alone
    assert (out / "model.json").read_text() != "earlier\n"  # replaced by the new run
    err = default_run_stderr[0]
    assert "removed 2 file(s) of the earlier run" in err and "xy_x.h" in err
    assert json.loads((out / "summary.json").read_text())["removed"] == [
        "trajectory_09_circle.csv", "xy_x.h"]
    # progress on stderr, each step as it starts, in order; results on stdout
    steps = [ln for ln in err.splitlines() if ln.startswith("[")]
    assert [s.split(":")[0] for s in steps] == [
        "[1/8] measure", "[2/8] identify", "[3/8] tune", "[4/8] export",
        "[5/8] trajectories at 0.0001 s", "[6/8] simulate", "[7/8] mpc", "[8/8] report"]
    assert "[1/8]" not in text and "optnano run: piezo-2dof" in text


def test_default_run_writes_every_output(default_run):
    code, out, text = default_run
    assert code == 0, text
    names = {p.name for p in out.iterdir()}
    for f in ("frf.csv", "model.json", "gains.json", "piezo_x.h", "summary.txt", "summary.json",
              "trajectory_01_poly7.csv"):
        assert f in names
    assert not [n for n in names if n.startswith(".")]  # no temporary files left
    assert "notes.txt" in names
    assert "optnano run: piezo-2dof" in text and "identify" in text and "tune" in text


def test_default_run_results_are_right(default_run):
    _, out, _ = default_run
    problem = load_problem("piezo_2dof")
    true = problem.plant()
    model = json.loads((out / "model.json").read_text())
    assert model["schema"] == "optnano.model/1" and model["kind"] == "mbk"
    for n in "mbk":
        assert model["parameters"][n] == pytest.approx(getattr(true, n), rel=5e-3)
    gains = json.loads((out / "gains.json").read_text())
    assert gains["schema"] == "optnano.gains/1" and gains["structure"] == "smc"
    cons = gains["constraints"]
    for m in gains["margins"]:
        assert m["gm_db"] >= cons["gm_db"] - 1e-6 and m["pm_deg"] >= cons["pm_deg"] - 1e-6
    assert gains["discrete"]["ts"] == pytest.approx(problem.tune["ts_s"])
    summary = json.loads((out / "summary.json").read_text())
    assert summary["schema"] == "optnano.run/1"
    assert summary["steps"]["simulate"]["warnings"] == []  # nothing saturates, nothing diverges
    assert set(summary["steps"]) >= {"measure", "identify", "tune", "export", "trajectory"}
    # a trajectory file: the contract's columns, exact rest at both ends
    header = (out / "trajectory_01_poly7.csv").read_text().splitlines()
    cols = [h for h in header if not h.startswith("#")][0].split(",")
    assert cols[:5] == ["t", "x", "vx", "ax", "jx"]
    data = np.loadtxt([h for h in header if not h.startswith("#")][1:], delimiter=",")
    assert abs(data[0, 1]) < 1e-15 and abs(data[-1, 2]) < 1e-12
    assert np.max(np.abs(data[:, 1])) == pytest.approx(20e-6, rel=1e-9)


def _write_problem(tmp_path: Path, name: str, edit) -> Path:
    src = Path(load_problem(name).path)
    doc = yaml.safe_load(src.read_text())
    edit(doc)
    dst = tmp_path / f"{name}_edited.yaml"
    dst.write_text(yaml.safe_dump(doc, sort_keys=False))
    return dst


@pytest.mark.slow  # the tuner searches to exhaustion before it can say infeasible
def test_infeasible_problem_exits_3_and_leaves_the_folder_alone(tmp_path, cli):
    def edit(doc):
        # a 3 kHz bandwidth through 1.5 samples of delay at 10 kHz (162 deg of lag) with PM 45
        doc["tune"]["objective"] = "min-noise"
        doc["tune"]["bandwidth_hz"] = 3000.0

    prob = _write_problem(tmp_path, "piezo_2dof", edit)
    out = tmp_path / "out"
    out.mkdir()
    (out / "model.json").write_text("keep me")
    r = cli("run", prob, "--out", out)
    assert r.code == 3, r
    assert "Traceback" not in r.err
    assert sorted(p.name for p in out.iterdir()) == ["model.json"]
    assert (out / "model.json").read_text() == "keep me"


def test_bad_problems_exit_2(tmp_path, cli):
    r = cli("run", tmp_path / "missing.yaml", "--out", tmp_path / "o")
    assert r.code == 2 and "missing.yaml" in r.err
    bad = tmp_path / "bad.yaml"
    bad.write_text("schema: optnano.problem/1\nname: x\nbogus: 1\n")
    r = cli("run", bad, "--out", tmp_path / "o")
    assert r.code == 2 and "bad.yaml" in r.err
    assert not (tmp_path / "o").exists()
    f = tmp_path / "afile"
    f.write_text("")
    r = cli("run", "--out", f)
    assert r.code == 2 and "not a folder" in r.err
    r = cli("run")
    assert r.code == 2 and "--out" in r.err


def test_list_bundled_problems(cli):
    r = cli("run", "--list")
    assert r.code == 0 and "piezo_2dof" in r.out and "xy_stage" in r.out


@pytest.mark.slow  # a whole xy_stage run (test_report.py runs one in the default set)
def test_xy_stage_run_meets_the_seed_margins_on_both_operating_points(tmp_path, cli):
    out = tmp_path / "xy"
    r = cli("run", "xy_stage", "--out", out, "--json")
    assert r.code == 0, r
    summary = json.loads(r.out)
    modes = summary["steps"]["identify"]["parameters"]["modes"]
    truth = load_problem("xy_stage").plants()[0].natural_frequencies_hz()
    assert modes[0]["fn_hz"] == pytest.approx(truth[0], rel=5e-3)
    assert modes[1]["fn_hz"] == pytest.approx(truth[1], rel=5e-3)
    gains = json.loads((out / "gains.json").read_text())
    assert len(gains["margins"]) == 3  # identified, 5-DOF at y = 0 and at y = 5 mm
    assert gains["units"] == {"error": "m", "command": "A"}  # voice-coil current
    for m in gains["margins"]:
        assert m["stable"] and m["gm_db"] >= 12.9 - 1e-6 and abs(m["pm_deg"]) >= 37.2 - 1e-6
    assert (out / "xy_x.h").read_text().count("xy_x_step") >= 1
    # the seed's 5 mm circle: the loop alone, and with the model feedforward (own list)
    sim = summary["steps"]["simulate"]
    circle = [r for r in sim["runs"] if "circle" in r["trajectory"] and r["controller"] == "lag-lead"]
    ff = [r for r in sim["feedforward"] if "circle" in r["trajectory"]]
    assert len(circle) == 1 and len(ff) == 1 and ff[0]["controller"] == "lag-lead"
    alone, fed = circle[0]["metrics"]["ellipse"], ff[0]["metrics"]["ellipse"]
    assert 10e-6 < alone["max_deviation_m"] < 50e-6  # |T(1 Hz)| = 0.99 of 2.5 mm
    assert fed["max_deviation_m"] < 1e-7 and fed["residual_rms_m"] < 12e-9  # seed: < 12 nm


def test_run_draws_the_fit_and_the_loops(default_run):
    _, out, _ = default_run
    for name in ("fit.png", "loop.png"):
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000


def test_default_run_simulates_the_seed_experiments(default_run):
    """steps.simulate.runs (contract): open loop, open loop + eq. (10), the tuned smc, per
    trajectory; the seed's figures beside them; the closed loop beats the open loop."""
    _, out, _ = default_run
    sim = json.loads((out / "summary.json").read_text())["steps"]["simulate"]
    runs = sim["runs"]
    assert {r["controller"] for r in runs} >= {"open-loop", "open-loop+compensation", "smc"}
    for r in runs:
        assert r["metrics"]["schema"] == "optnano.sim/1" and (out / r["file"]).is_file()
    by = {(r["trajectory"], r["controller"]): r["metrics"]["axes"] for r in runs}
    assert len(by) == len(runs)  # one run per trajectory and controller (variants: own lists)
    poly = "trajectory_01_poly7.csv"
    ol, olc, cl = (by[(poly, c)] for c in ("open-loop", "open-loop+compensation", "smc"))
    assert cl["x"]["max_error_m"] < ol["x"]["max_error_m"] / 20   # feedback against hysteresis
    assert olc["y"]["max_error_m"] < ol["y"]["max_error_m"] / 3   # eq. (10) against coupling
    # the open-loop coupling is the plant's 1.125 % (sec. V-B's 225 nm on 20 um), within 5 %
    assert ol["y"]["max_error_m"] == pytest.approx(0.01125 * 20e-6, rel=0.05)
    free = sim["other_axis_free"]
    assert free and all(r["free_axis"] == "y" and r not in runs for r in free)
    assert free and free[0]["metrics"]["axes"]["y"]["max_error_m"] > 10 * cl["y"]["max_error_m"]
    rows = sim["seed_comparison"]
    assert len(rows) >= 8 and {r["verdict"] for r in rows} <= {
        "reproduced", "not reproduced", "depends on an assumption", "constraint"}
    assert "the seeds' figures beside the simulated ones" in (out / "summary.txt").read_text()


def test_run_export_rechecks_the_margins_on_the_tuned_plants(default_run):
    """The header's margins are re-verified on the plants the gains were tuned on (not merely
    copied from gains.json), one line per plant the gains document records."""
    _, out, _ = default_run
    header = (out / "piezo_x.h").read_text()
    assert "Margins re-verified at export on the plant models" in header
    assert "NOT re-checked" not in header
    for m in json.loads((out / "gains.json").read_text())["margins"]:
        assert f" *   {m['plant']}: GM" in header


def test_default_report_seed_table_quotes_the_seed_comparison(default_run):
    """Section 7 of the report gives the simulate step's numbers (summary.json
    steps.simulate.seed_comparison), the ones summary.txt prints: one number per experiment."""
    import re

    _, out, _ = default_run
    rows = json.loads((out / "summary.json").read_text())["steps"]["simulate"]["seed_comparison"]
    sim = {r["experiment"]: r["simulated"] for r in rows}
    page = (out / "report.html").read_text()
    start = page.index('id="tab-seedtable"')
    cells = {}
    for tr in re.findall(r"<tr>(.*?)</tr>", page[start:page.index("</table>", start)], re.S):
        td = [re.sub(r"<[^>]+>", "", c) for c in re.findall(r"<td>(.*?)</td>", tr, re.S)]
        if td:
            cells[td[0]] = td[-1]

    def nm(text: str, what: str) -> float:
        return float(re.search(re.escape(what) + r" ([0-9.]+) nm", text).group(1)) * 1e-9

    def want(prefix: str) -> float:
        return next(v for e, v in sim.items() if e.startswith(prefix))

    pairs = [("seed 000 Fig. 8", "X max error (Y free)", "closed loop, Y free: X tracking error"),
             ("seed 000 Fig. 9", "Y coupling", "closed loop on both axes: Y cross-coupling"),
             ("seed 000 Fig. 7", "Y coupling", "open loop with eq. (10) compensation: Y cross"),
             ("seed 000 Fig. 5(b)", "open-loop Y coupling", "open loop: Y cross-coupling"),
             ("seed 000 Fig. 10", "r = 10 µm dynamic", "closed loop: circle r = 10 um, dynamic")]
    for row, what, experiment in pairs:
        assert nm(cells[row], what) == pytest.approx(want(experiment), rel=1e-3), row
    # and summary.txt prints the same figure (to its 4 digits)
    fig8 = want("closed loop, Y free: X tracking error")
    assert f"{fig8 * 1e9:.4g} nm" in (out / "summary.txt").read_text()


def test_the_run_says_what_tune_says_of_its_design(default_run):
    """The tuner's notes (a parameter on a bound, binding design bounds) are in the run's
    summary too; the run was silent on them (found by a last look as a new user)."""
    code, out, text = default_run
    notes = json.loads((out / "summary.json").read_text())["steps"]["tune"]["notes"]
    wf = [n for n in notes if n.startswith("wf = ")]
    assert wf and "fixed range" in wf[0] and "peak@" not in wf[0]
    assert f"note: {wf[0]}" in text


def test_the_report_shows_the_tuners_notes(default_run):
    """The notes are in the report too: counted under Results, listed under The controller."""
    code, out, _ = default_run
    html = (out / "report.html").read_text(encoding="utf-8")
    assert "note(s) on this design" in html  # under Results
    assert "notes on this design</th>" in html and "fixed range" in html  # The controller

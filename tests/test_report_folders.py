"""``optnano report`` of any folder of optnano documents, the results first, and nothing
dropped in silence (issue 21, items 5 and 6).

A user's folder of identify / tune / trajectory / simulate results used to be refused ("has no
summary.json"); a deleted simulation CSV vanished from the figures without a word; an MPC
document that could not run was rendered as if it could; the report opened with three pages of
the problem's inputs; negative phase margins read as instability.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest


@pytest.fixture(scope="module")
def own_folder(tmp_path_factory) -> Path:
    """A folder made with the commands a user runs by hand, files named as they like."""
    from optnano_cli.main import main

    d = tmp_path_factory.mktemp("own")
    for args in (["frf", "synth", "--problem", "piezo_2dof", "-o", d / "measured.csv"],
                 ["identify", d / "measured.csv", "--model", "mbk", "-o", d / "stage_x.json"],
                 ["tune", "--plant", d / "stage_x.json", "--structure", "lag-lead", "--gm", "6",
                  "--pm", "45", "--ts", "1e-4", "-o", d / "ctrl.json"],
                 ["trajectory", "circle", "--radius", "5e-6", "--frequency", "20",
                  "--revolutions", "1", "--ts", "1e-4", "-o", d / "circ.csv"],
                 ["simulate", "--plant", d / "stage_x.json", "--controller", d / "ctrl.json",
                  "--trajectory", d / "circ.csv", "-o", d / "run1.csv"]):
        assert main([str(a) for a in args]) == 0, args
    (d / "notes.json").write_text(json.dumps({"schema": "lab.notebook/3", "who": "me"}))
    (d / "scope.csv").write_text("time,volts\n0,1\n")
    return d


def _sections(report: Any) -> list[str]:
    return [s.key for s in report.sections]


def _blocks(report: Any, key: str) -> list[Any]:
    (sec,) = [s for s in report.sections if s.key == key]
    return sec.blocks


def test_a_folder_of_the_users_own_documents_gets_every_section_it_has_inputs_for(own_folder):
    from optnano.report.build import build_report

    report = build_report(own_folder)
    keys = _sections(report)
    assert keys[0] == "results"
    assert {"fit", "loop", "controller", "trajectories", "simulations"} <= set(keys)
    assert "problem" not in keys  # no problem file: no empty inputs section
    figures = {f.key for f in report.figures()}
    assert {"fit", "bode", "nyquist", "controller", "tracking", "commands",
            "trajectories"} <= figures
    text = " ".join(b.text for b in _blocks(report, "results") if hasattr(b, "text"))
    # what could not be shown is named, with why
    assert "notes.json: schema 'lab.notebook/3' has no report section" in text
    assert "scope.csv: not an FRF, trajectory or simulation CSV" in text


def test_the_results_table_quotes_the_simulation_csv_computed_independently(own_folder):
    from optnano.report.build import build_report

    data = np.genfromtxt(own_folder / "run1.csv", delimiter=",", names=True, comments="#")
    worst_max = max(np.max(np.abs(data["e_x"])), np.max(np.abs(data["e_y"])))
    contour_rms = np.sqrt(np.mean(data["e_x"] ** 2 + data["e_y"] ** 2))
    report = build_report(own_folder)
    (table,) = [b for b in _blocks(report, "results") if getattr(b, "key", "") == "results-tracking"]
    (row,) = table.rows
    assert row[0] == "run1.csv"
    assert float(row[2]) == pytest.approx(worst_max * 1e9, rel=1e-3)  # 4 digits printed
    assert float(row[5]) == pytest.approx(contour_rms * 1e9, rel=1e-3)


def test_the_cli_writes_both_reports_of_such_a_folder(cli, own_folder, tmp_path):
    import shutil

    folder = tmp_path / "copy"
    shutil.copytree(own_folder, folder)
    res = cli("report", folder)
    assert res.code == 0, res.err
    assert (folder / "report.html").stat().st_size > 0 and (folder / "report.pdf").stat().st_size > 0


def test_a_folder_without_optnano_documents_is_exit_2_and_left_as_it_was(cli, tmp_path):
    (tmp_path / "scope.csv").write_text("time,volts\n0,1\n")
    res = cli("report", tmp_path)
    assert res.code == 2
    assert "holds no optnano document" in res.err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scope.csv"]


def _run_folder(tmp_path: Path, runs: list[dict[str, Any]], mpc: dict[str, Any] | None = None) -> Path:
    summary = {"schema": "optnano.run/1", "problem": "p", "steps": {"simulate": {"runs": runs}}}
    (tmp_path / "summary.json").write_text(json.dumps(summary))
    if mpc is not None:
        (tmp_path / "mpc.json").write_text(json.dumps(mpc))
    return tmp_path


def test_a_deleted_simulation_csv_is_named_not_dropped(tmp_path):
    from optnano.report.rundir import load_run

    t = np.arange(5) * 1e-4
    cols = "t,r_x,y_x,u_x,e_x\n" + "\n".join(f"{v},0,0,0,0" for v in t)
    (tmp_path / "sim_a.csv").write_text(cols + "\n")
    metrics = {"axes": {"x": {"max_error_m": 1e-9}}}
    run = load_run(_run_folder(tmp_path, [
        {"trajectory": "traj_a.csv", "controller": "smc", "metrics": metrics, "file": "sim_a.csv"},
        {"trajectory": "traj_b.csv", "controller": "mpc", "metrics": metrics, "file": "sim_b.csv"}]))
    assert len(run.notes) == 1
    assert run.notes[0].startswith("sim_b.csv (traj_b.csv, mpc): listed in summary.json but not "
                                   "in the folder")


def test_an_mpc_document_that_cannot_run_is_named(tmp_path):
    from optnano.report.rundir import load_run

    bad = {"schema": "optnano.mpc/1", "ts": 1e-4, "horizon": 10, "axes": ["x"],
           "model": {"A": [[1.0, 0.0], [0.0, 1.0]], "B": [[1.0], [0.0], [0.0]],
                     "C": [[1.0, 0.0]], "D": [[0.0]], "n_plant": 2, "n_buffer": 0},
           "observer": {}, "weights": {}, "bounds": {}, "solver": {}}  # B: 3 rows for 2 states
    run = load_run(_run_folder(tmp_path, [], mpc=bad))
    (note,) = run.notes
    assert "mpc.json" in note and "model.B" in note
    assert note.endswith("shown as written, not as a usable controller.")


def test_a_failed_bound_is_said_with_by_how_much():
    from optnano.report.sections_results import bound_failures

    cons = {"gm_db": 6.0, "pm_deg": 45.0, "ms_db": 6.0}
    ok = {"gm_db": 7.0, "pm_deg": -50.0, "ms_db": 5.9, "stable": True}  # PM 50 past -180: met
    assert bound_failures(ok, cons) == []
    bad = {"gm_db": 2.6, "pm_deg": 10.0, "ms_db": 16.5, "stable": True}
    assert bound_failures(bad, cons) == ["GM 2.6 dB < 6 dB (short by 3.4 dB)",
                                         "PM 10° < 45° (short by 35°)",
                                         "Ms 16.5 dB > 6 dB (over by 10 dB)"]


def test_negative_margins_are_labelled_as_a_distance_and_a_side():
    """A loop crossing 0 dB a second time beyond -180 deg has a signed PM of -132.7 deg; the
    label read as instability.  It now gives the distance and the side."""
    from matplotlib.text import Annotation

    from optnano.report.fig_loop import plot_bode
    from optnano.report.loopdata import LoopCurve

    f = np.logspace(0, 4, 800)
    L = 2 * np.pi * 200 / (2j * np.pi * f)
    m = {"gm_db": 8.0, "pm_deg": -132.7, "ms_db": 4.0, "gain_crossings_hz": [200.0],
         "phase_margins_deg": [-132.7], "phase_crossings_hz": [2000.0], "gain_margins_db": [-8.0]}
    fig = plot_bode([LoopCurve("p", f, L, L, m)])
    texts = [t.get_text().split("\n")[0] for a in fig.axes for t in a.texts
             if isinstance(t, Annotation)]
    assert sorted(texts) == ["GM 8.0 dB (|L| > 1)", "PM 132.7° past −180°"]


def test_margin_labels_keep_off_the_curves_where_there_is_room():
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.text import Annotation

    from optnano.report.fig_loop import plot_bode
    from optnano.report.loopdata import LoopCurve

    f = np.logspace(0, 4, 1500)
    s = 2j * np.pi * f
    curves = []
    for name, k in (("a", 1.0), ("b", 1.4), ("c", 0.7)):
        L = k * 2 * np.pi * 200 / s * np.exp(-s * 1e-4)
        fc = 200 * k
        pm, gm = 90 - 360 * fc * 1e-4, -20 * np.log10(200 * k / 2500.0)
        curves.append(LoopCurve(name, f, L, L, {"gm_db": gm, "pm_deg": pm, "ms_db": 3.0,
                                               "gain_crossings_hz": [fc], "phase_margins_deg": [pm],
                                               "phase_crossings_hz": [2500.0],
                                               "gain_margins_db": [gm]}))
    fig = plot_bode(curves)
    renderer = FigureCanvasAgg(fig).get_renderer()
    for ax in fig.axes:
        for ann in (t for t in ax.texts if isinstance(t, Annotation)):
            box = ann.get_window_extent(renderer)
            for ln in ax.get_lines():
                if len(ln.get_xdata()) <= 2:
                    continue
                pts = ln.get_transform().transform(np.column_stack(ln.get_data()))
                inside = ((pts[:, 0] > box.x0) & (pts[:, 0] < box.x1)
                          & (pts[:, 1] > box.y0) & (pts[:, 1] < box.y1))
                assert not inside.any(), ann.get_text()


def test_the_seeds_circle_bounds_are_drawn_on_their_circles_panels(tmp_path):
    """The error plots had no seed bound lines.  A reproduction row of a circle (the paper's
    "dynamic error < 20 nm") goes on the panel of the run's circle of that radius; design
    targets and other rows do not."""
    from optnano.report.fig_motion import plot_error_envelopes
    from optnano.report.rundir import RunFolder, SimRun
    from optnano.report.sections_motion import seed_bounds

    t = np.linspace(0.0, 0.1, 201)
    trajs, sims = {}, []
    for name, rad in (("trajectory_03_circle.csv", 1e-5), ("trajectory_04_circle.csv", 1e-6)):
        x, y = rad * np.cos(2 * np.pi * 10 * t), rad * np.sin(2 * np.pi * 10 * t)
        trajs[name] = {"t": t, "x": x, "y": y}
        e = np.full(t.size, 3e-9)
        sims.append(SimRun(name, "smc", {"axes": {}}, "s.csv",
                           {"t": t, "r_x": x, "y_x": x - e, "e_x": e, "r_y": y, "y_y": y, "e_y": 0 * e}))
    rows = [{"kind": "reproduction", "experiment": "closed loop: circle r = 1 um, dynamic error",
             "seed": 20e-9, "unit": "m", "seed_says": "below"},
            {"kind": "design target", "experiment": "closed loop: circle r = 1 um, steady error",
             "seed": 8e-9, "unit": "m", "seed_says": "below"},
            {"kind": "reproduction", "experiment": "open loop, eq. (9): X tracking error",
             "seed": 2e-6, "unit": "m", "seed_says": "below"}]
    run = RunFolder(tmp_path, {"steps": {"simulate": {"seed_comparison": rows}}},
                    trajectories=trajs, sims=sims)
    bounds = seed_bounds(run)
    assert bounds == [("trajectory_04_circle.csv", 20e-9, "seed < 20 nm")]
    fig = plot_error_envelopes(sims, bounds)
    drawn = [[ln.get_ydata()[0] for ln in ax.get_lines() if len(ln.get_xdata()) == 2]
             for ax in fig.axes]
    assert drawn == [[], [20e-9]]
    # the envelope is the larger axis error: 3 nm here, computed without optnano
    (curve,) = [ln for ln in fig.axes[0].get_lines() if len(ln.get_xdata()) > 2]
    assert np.allclose(curve.get_ydata(), 3e-9)


def test_a_measured_problems_run_says_why_it_has_no_motion_as_a_note():
    """A measured problem's run has no trajectories and simulations by design (no model of
    the stage): the two sections say why, as notes, not as warnings of something missing (they
    read "No trajectory files in the folder." in red)."""
    from optnano.report.content import Para
    from optnano.report.rundir import RunFolder
    from optnano.report.sections_motion import simulation_section, trajectory_section

    run = RunFolder(Path("."), {"steps": {
        "trajectory": {"trajectories": [], "files": []},
        "simulate": {"runs": [], "skipped": "the plant is measured data: no stage model to "
                                            "simulate"}}})
    for sec in (trajectory_section(run), simulation_section(run, True)):
        (para,) = sec.blocks
        assert isinstance(para, Para) and para.kind == "note"
        assert "the plant is measured data" in para.text
    plain = RunFolder(Path("."), {"steps": {}})  # a run that should have had them
    assert trajectory_section(plain).blocks[0].kind == "warn"
    assert simulation_section(plain, True).blocks[0].kind == "warn"


def test_the_check_on_data_and_its_warnings_open_the_report():
    """A run with measured data: the results say whether the loop meets its bounds on the
    data, and each warning of the check (the declared poles at s = 0 against the model and
    the data) is in the report, not only on the terminal."""
    from optnano.report.rundir import RunFolder
    from optnano.report.sections_results import results_section

    w = ("measured: the data's lowest lines (0.2-0.6 Hz) fall at -3 dB/decade, as 0 pole(s) "
         "at s = 0 would, but the model falls at -29 dB/decade there")
    run = RunFolder(Path("."), {"steps": {"tune": {"check_on_data": {
        "meets": True, "misses": [], "bounds": ["GM >= 6 dB", "PM >= 45 deg"],
        "stability": "stable (Nyquist count on the data)", "warnings": [w]}}}})
    texts = [(b.kind, b.text) for b in results_section(run).blocks]
    assert ("", "Checked on the measured data (stable (Nyquist count on the data)): meets "
            "GM >= 6 dB, PM >= 45 deg.") in texts
    assert ("warn", f"Warning: {w}.") in texts

"""The smaller defects a new user met (issue 21): each message names the real cause, each
refusal is exit 2 with no output left behind, each default is the field's."""

from __future__ import annotations

import argparse
import json
import re
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

from optnano.errors import DataError, InputError, ModelError
from optnano_cli.main import build_parser

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def docs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """An MPC document of the piezo stage (horizon 10), its coupled plant, a one-axis model
    and gains, a circle at 1e-4 s."""
    from optnano_cli.main import main

    d = tmp_path_factory.mktemp("defects")
    f = {k: d / v for k, v in (("mpc", "mpc.json"), ("plant", "plant.json"),
                                ("circle", "circle.csv"), ("model", "model.json"))}
    assert main(["plant", "piezo_2dof", "--coupled", "-o", str(f["plant"])]) == 0
    assert main(["plant", "piezo_2dof", "-o", str(f["model"])]) == 0
    assert main(["mpc", "--plant", str(f["plant"]), "--horizon", "10", "-o", str(f["mpc"])]) == 0
    assert main(["trajectory", "circle", "--radius", "1e-6", "--frequency", "20",
                 "--revolutions", "1", "--ts", "1e-4", "-o", str(f["circle"])]) == 0
    return f


# -- messages that named the wrong cause -------------------------------------------------------

def test_a_gap_in_an_mpc_trajectory_is_named_not_blamed_on_ts(cli, docs, tmp_path):
    lines = docs["circle"].read_text().splitlines()
    gap = tmp_path / "gap.csv"
    gap.write_text("\n".join(lines[:300] + lines[301:]) + "\n")  # data row 300 removed
    out = tmp_path / "m.json"
    r = cli("mpc", "--plant", docs["plant"], "--ts", "1e-4", "--horizon", "10",
            "--trajectory", gap, "-o", out)
    assert r.code == 2 and not out.exists()
    assert "row 301" in r.err and "missing or repeated row" in r.err, r.err
    assert "--ts" not in r.err and "sampled every" not in r.err  # was: "give --ts 0.000100017"


def test_a_missing_row_of_model_a_is_blamed_on_a(docs, tmp_path):
    from optnano.mpc import load_design

    doc = json.loads(docs["mpc"].read_text())
    doc["model"]["A"] = doc["model"]["A"][:-1]
    bad = tmp_path / "a.json"
    bad.write_text(json.dumps(doc))
    with pytest.raises(ModelError) as exc:
        load_design(bad)
    msg = str(exc.value)
    assert "model.A" in msg and "square" in msg and "model.B" not in msg


def test_weights_too_far_apart_are_said_so(cli, docs, tmp_path):
    r = cli("mpc", "--plant", docs["plant"], "--horizon", "10", "--q", "1e40",
            "-o", tmp_path / "m.json")
    assert r.code == 2 and "too far apart" in r.err and "give rd > 0" not in r.err, r.err
    assert "1e+40" in r.err and "0.01" in r.err  # both weights named
    r = cli("mpc", "--plant", docs["plant"], "--horizon", "10", "--rd", "0",
            "-o", tmp_path / "m.json")
    assert r.code == 2 and "r = rd = 0" in r.err, r.err


def test_a_header_only_trajectory_is_said_without_a_numpy_warning(tmp_path):
    from optnano.simulate.reference import read_reference

    p = tmp_path / "h.csv"
    p.write_text("t,x,vx,ax,jx,y,vy,ay,jy\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # numpy's "input contained no data" fails the test
        with pytest.raises(DataError, match="followed by no samples"):
            read_reference(p)


def test_a_bad_margin_in_a_problem_file_is_refused_at_load(tmp_path):
    from optnano.problem import load_problem

    text = (ROOT / "problems" / "piezo_2dof.yaml").read_text()
    bad = re.sub(r"gm_db: \{value: 6\.0", "gm_db: {value: -6", text)
    assert bad != text
    path = tmp_path / "neg.yaml"
    path.write_text(bad)
    t0 = time.perf_counter()
    with pytest.raises(InputError) as exc:
        load_problem(path)
    assert time.perf_counter() - t0 < 30.0  # at load: no step has run (was after 2 s of steps)
    msg = str(exc.value)
    assert "tune.gm_db" in msg and "> 0 dB" in msg and "-6" in msg and "--gm" not in msg


def test_observer_bandwidth_above_nyquist_is_refused(cli, docs, tmp_path):
    out = tmp_path / "m.json"
    r = cli("mpc", "--plant", docs["plant"], "--ts", "1e-4", "--horizon", "10",
            "--observer-bandwidth", "1e6", "-o", out)
    assert r.code == 2 and not out.exists()
    assert "--observer-bandwidth 1e+06 Hz" in r.err and "Nyquist frequency 5000 Hz" in r.err
    assert "--ts 0.0001" in r.err


# -- help and defaults ------------------------------------------------------------------------

def _parsers(parser):
    yield parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                yield from _parsers(sub)


def test_help_says_each_default_once():
    for p in _parsers(build_parser()):
        text = " ".join(p.format_help().split())
        assert "(default: None)" not in text and "(default: False)" not in text, p.prog
        for action in p._actions:
            if not action.help:
                continue
            shown = p.formatter_class(p.prog)._expand_help(action)
            assert shown.lower().count("default") <= 1, (p.prog, action.dest, shown)


def test_tune_defaults_to_gm_6_pm_45_and_says_so(cli, docs, tmp_path):
    from optnano.tune import Constraints

    assert (Constraints().gm_db, Constraints().pm_deg) == (6.0, 45.0)
    help_text = " ".join(cli("tune", "--help").out.split())
    assert "default 6.0 when tuning" in help_text and "default 45.0 when tuning" in help_text
    out = tmp_path / "g.json"
    r = cli("tune", "--plant", docs["model"], "--ts", "1e-4", "-o", out)
    assert r.code == 0, r
    doc = json.loads(out.read_text())
    # and the engineer's default bounds (issue 20: the integral action effective)
    assert doc["constraints"] == {"gm_db": 6.0, "pm_deg": 45.0, "min_integral_corner": 0.05,
                                  "max_lf_sensitivity_db": -20.0}
    # the phase margin at every crossing as a distance (signed: a crossing whose phase lies
    # beyond -180 deg has a negative pm_deg)
    assert min(abs(m["pm_deg"]) for m in doc["margins"]) >= 45.0 - 1e-6
    r = cli("tune", "--plant", docs["model"], "--gm", "-3", "-o", tmp_path / "h.json")
    assert r.code == 2 and "--gm must be a gain margin > 0 dB (received -3.0)" in r.err


# -- trajectory poly: one rest-to-rest move ------------------------------------------------------

@pytest.mark.parametrize("order", [5, 7])
@pytest.mark.parametrize("target", [20e-6, -7e-6])
def test_poly_to_is_one_rest_to_rest_move(cli, tmp_path, order, target):
    out = tmp_path / "m.csv"
    r = cli("trajectory", "poly", "--order", order, f"--to={target}", "--move-time", "0.01",
            "--dwell", "0.005", "--ts", "1e-4", "-o", out)
    assert r.code == 0, r
    rows = np.loadtxt(out, delimiter=",", skiprows=1)
    t, x, v, a, j = rows.T
    assert t[-1] == pytest.approx(0.015) and len(t) == 151
    assert x[0] == 0.0 and x[-1] == pytest.approx(target, rel=1e-12)
    assert np.all(np.diff(x) * np.sign(target) >= -1e-18)  # one way, never back
    for d in (v, a):
        assert d[0] == 0.0 and abs(d[100]) <= 1e-9 * abs(target) / 0.01 and np.all(d[100:] == 0)
    # the rest-to-rest polynomial's peak velocity: 15/8 (order 5) or 35/16 (order 7) of A/T
    peak = {5: 15 / 8, 7: 35 / 16}[order] * abs(target) / 0.01
    assert np.max(np.abs(v)) == pytest.approx(peak, rel=1e-9)


def test_poly_to_refuses_what_does_not_apply(cli):
    base = ["trajectory", "poly", "--order", "7", "--move-time", "0.01"]
    r = cli(*base, "--to", "1e-6", "--amplitude", "1e-6")
    assert r.code == 2
    r = cli(*base, "--to", "1e-6", "--cycles", "2")
    assert r.code == 2 and "made once" in r.err
    r = cli(*base, "--to", "0")
    assert r.code == 2 and "no move" in r.err
    r = cli(*base, "--amplitude", "1e-6", "--cycles", "2")  # the oscillation is unchanged
    assert r.code == 0 and "2 cycle(s)" in r.out


# -- identify: a delay is >= 0 ------------------------------------------------------------------

def test_identify_writes_no_negative_delay(cli, tmp_path):
    frf, model = tmp_path / "f.csv", tmp_path / "m.json"
    assert cli("frf", "synth", "--problem", "piezo_2dof", "--noise", "0.01", "--coherence",
               "0.98", "--outliers", "3", "--seed", "1", "-o", frf).code == 0
    r = cli("identify", frf, "--model", "mbk+delay", "-o", model)
    assert r.code == 0, r
    # the data have no delay: the bound's IPOPT relaxation gave -7.9e-13 s; now exactly 0
    assert json.loads(model.read_text())["delay_s"] == 0.0


def _lead_csv(path: Path, lead_s: float, noise: float) -> None:
    from optnano.plants import MBK

    f = np.geomspace(10, 2000, 400)
    rng = np.random.default_rng(1)
    H = MBK(m=0.0242, b=5.36, k=117888.0).freqresp(f) * np.exp(2j * np.pi * f * lead_s)
    H = H * (1 + noise * (rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size)))
    path.write_text("freq_hz,re,im\n" + "".join(f"{a:.17g},{h.real:.17g},{h.imag:.17g}\n"
                                                for a, h in zip(f, H)))


def test_identify_says_when_the_fit_wants_a_negative_delay(cli, tmp_path):
    frf, model = tmp_path / "lead.csv", tmp_path / "m.json"
    _lead_csv(frf, 20e-6, 0.005)  # the data lead by 20 us: no transport delay gives that
    r = cli("identify", frf, "--model", "mbk+delay", "--accept-poor-fit", "-o", model)
    assert r.code == 0, r
    assert json.loads(model.read_text())["delay_s"] == 0.0
    m = re.search(r"wants a negative delay \(about (-[0-9.]+) us", r.err)
    assert m, r.err
    assert float(m.group(1)) == pytest.approx(-20.0, rel=0.1)
    r = cli("identify", frf, "--model", "mbk+delay", "-o", tmp_path / "n.json")
    assert r.code == 3 and "negative delay" in r.err  # the gate's refusal says the likely cause


# -- outputs ------------------------------------------------------------------------------------

def test_a_failing_mpc_export_creates_no_folder(cli, docs, tmp_path):
    out = tmp_path / "new" / "c_sources"
    r = cli("export", docs["mpc"], "--format", "c", "--name", "1bad", "-o", out)
    assert r.code == 2 and not (tmp_path / "new").exists()


def test_export_refuses_a_suffix_of_another_format(cli, tmp_path):
    from optnano_cli.main import main

    model, gains = tmp_path / "m.json", tmp_path / "g.json"
    assert main(["plant", "piezo_2dof", "-o", str(model)]) == 0
    assert main(["tune", "--plant", str(model), "--ts", "1e-4", "-o", str(gains)]) == 0
    r = cli("export", gains, "--format", "c", "-o", tmp_path / "x.toml")
    assert r.code == 2 and not (tmp_path / "x.toml").exists()
    assert "x.toml" in r.err and "toml" in r.err and "x.h" in r.err
    assert cli("export", gains, "--format", "c", "-o", tmp_path / "x.hpp").code == 0
    assert cli("export", gains, "-o", tmp_path / "y.toml").code == 0  # from the suffix
    assert "[" in (tmp_path / "y.toml").read_text()


def test_the_readme_output_folder_is_ignored_by_git():
    lines = (ROOT / ".gitignore").read_text().split()
    assert "/result/" in lines or "result/" in lines


# -- the gi backend's compile is not a step ------------------------------------------------------

class _Slow:
    """A controller whose first use would compile (warm_up sleeps as a compile would)."""

    horizon = 1

    def __init__(self) -> None:
        self.needs_warm_up, self.steps_before_warm = True, 0
        self.warmed = False

    def warm_up(self) -> None:
        time.sleep(0.3)
        self.warmed, self.needs_warm_up = True, False

    def reset(self) -> None:
        pass

    def step(self, y, r):
        if not self.warmed:
            self.steps_before_warm += 1
        return np.zeros(2)


def test_the_warm_up_runs_before_the_timed_steps_and_is_said(docs):
    from optnano.simulate import simulate

    ctrl, said = _Slow(), []
    res = simulate(docs["plant"], ctrl, docs["circle"], progress=said.append)
    assert ctrl.warmed and ctrl.steps_before_warm == 0
    assert res.metrics["controller_time_us"]["max"] < 0.3e6  # the 0.3 s is in no step
    assert len(said) == 1 and "gi MPC step" in said[0]


def test_the_gi_controller_warms_up_without_changing_its_steps(docs):
    from optnano.mpc import MpcController, load_design

    design = load_design(docs["mpc"])
    from dataclasses import replace

    from optnano.mpc.settings import SolverName

    design = replace(design, solver=SolverName.GI)
    warm, cold = MpcController(design), MpcController(design)
    warm.warm_up()
    assert not warm.needs_warm_up
    R = np.full((design.horizon, 2), 1e-7)
    for k in range(5):
        y = np.array([1e-9 * k, -2e-9 * k])
        np.testing.assert_array_equal(warm.step(y, R), cold.step(y, R))


def test_a_closed_stdout_is_quiet_not_a_traceback(tmp_path):
    import subprocess
    import sys

    # the reader is gone before the command writes (`optnano trajectory ... | head -1`)
    proc = subprocess.Popen([sys.executable, "-m", "optnano_cli.main", "trajectory", "poly",
                             "--order", "5", "--amplitude", "2e-5", "--move-time", "0.01"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=tmp_path)
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == 141 and "Traceback" not in err, err


# -- found by the new-user pass of 2026-12-23 evening (issue 21 item 6 / 17 item 6) ----------

def test_a_time_series_given_as_an_frf_is_pointed_to_frf_estimate(cli, docs):
    """A trajectory (or any record with a time column) where an FRF is expected: exit 2 naming
    the column, and saying what the file is and which command makes an FRF of it."""
    r = cli("frf", "info", docs["circle"])
    assert r.code == 2
    assert "unknown column 't'" in r.err and "time series" in r.err
    assert "optnano frf estimate" in r.err and "Traceback" not in r.err


def test_report_of_a_missing_folder_says_any_folder_of_documents(cli, tmp_path):
    r = cli("report", tmp_path / "none")
    assert r.code == 2 and "no such folder" in r.err and "folder of optnano documents" in r.err


def test_tune_help_says_plant_takes_measured_data_too():
    """``tune --plant`` takes an FRF file or a MIMO channel as well as a model document (the
    help said "a model document" only, and --check "on the --plant models")."""
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    text = " ".join(sub.choices["tune"].format_help().split())
    assert "measured FRF data (CSV, .mat, or FOLDER:y/u" in text
    assert "on the --plant models and data" in text


def test_trajectory_summary_says_axis_or_axes(cli, tmp_path):
    one = cli("trajectory", "poly", "--order", 7, "--amplitude", 1e-6, "--move-time", 0.01,
              "--ts", 1e-4, "-o", tmp_path / "p.csv")
    two = cli("trajectory", "circle", "--radius", 1e-6, "--frequency", 5, "--revolutions", 1,
              "--ts", 1e-4, "-o", tmp_path / "c.csv")
    assert one.code == two.code == 0
    assert "poly trajectory: 1 axis," in one.out and "circle trajectory: 2 axes," in two.out

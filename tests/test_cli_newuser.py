"""What a new user ran into: each command refuses bad input with exit 2 (3: unsolved) and one
sentence, never a traceback, and says what it did."""

from __future__ import annotations

import json
import shutil
import subprocess

import pytest

from optnano.export import ExportFormat, export_gains
from optnano.plants.document import load_model
from optnano_cli.main import main


def _run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    """(exit status, stdout, stderr) of the command line, argparse's own exits included."""
    try:
        rc = main(argv)
    except SystemExit as exc:
        rc = int(exc.code or 0)
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    return rc, out, err


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, str]:
    """model.json, gains.json (lag-lead on it), mpc.json and circles at 1e-4 s and 2e-4 s."""
    d = tmp_path_factory.mktemp("newuser")
    f = {k: str(d / v) for k, v in (("model", "model.json"), ("gains", "gains.json"),
                                     ("mpc", "mpc.json"), ("c1", "c1.csv"), ("c2", "c2e4.csv"))}
    assert main(["plant", "piezo_2dof", "-o", f["model"]]) == 0
    assert main(["tune", "--plant", f["model"], "--ts", "1e-4", "-o", f["gains"]]) == 0
    assert main(["mpc", "--plant", "piezo_2dof", "--horizon", "10", "-o", f["mpc"]]) == 0
    for key, ts in (("c1", "1e-4"), ("c2", "2e-4")):
        assert main(["trajectory", "circle", "--radius", "1e-6", "--frequency", "20",
                     "--revolutions", "1", "--ts", ts, "-o", f[key]]) == 0
    return f


def test_run_out_folder_that_cannot_be_created(capsys):
    rc, _, err = _run(["run", "--out", "/proc/optnano_out"], capsys)
    assert rc == 2 and "--out /proc/optnano_out: cannot create or write the folder" in err


@pytest.mark.parametrize("argv", [
    ["simulate", "--plant", "piezo_2dof", "--controller", "open-loop", "--trajectory", "t.csv",
     "--seed", "-5", "-o", "s.csv"],
    ["frf", "synth", "--problem", "piezo_2dof", "--seed", "-1", "-o", "sx.csv"]])
def test_negative_seed_is_refused(argv, capsys):
    rc, _, err = _run(argv, capsys)
    assert rc == 2 and "a seed must be a whole number >= 0" in err


def test_free_axis_under_an_mpc_is_refused(files, tmp_path, capsys):
    rc, _, err = _run(["simulate", "--plant", "piezo_2dof", "--controller", files["mpc"],
                       "--trajectory", files["c1"], "--free-axis", "y",
                       "-o", str(tmp_path / "s.csv")], capsys)
    assert rc == 2 and "is an MPC, which controls every axis together" in err
    assert not (tmp_path / "s.csv").exists()


def test_mpc_refuses_a_trajectory_on_another_grid(files, tmp_path, capsys):
    rc, _, err = _run(["mpc", "--plant", "piezo_2dof", "--trajectory", files["c2"],
                       "-o", str(tmp_path / "m.json")], capsys)
    assert rc == 2 and "sampled every 0.0002 s but the MPC (--ts) runs every 0.0001 s" in err
    assert not (tmp_path / "m.json").exists()


def test_poly_move_shorter_than_a_few_samples(tmp_path, capsys):
    rc, _, err = _run(["trajectory", "poly", "--order", "7", "--amplitude", "1e-6", "--move-time",
                       "1e-5", "--ts", "1e-4", "-o", str(tmp_path / "p.csv")], capsys)
    assert rc == 2 and "--move-time 1e-05 s is shorter than 4 sample periods" in err
    assert main(["trajectory", "poly", "--order", "7", "--amplitude", "1e-6", "--move-time",
                 "4e-4", "--ts", "1e-4", "-o", str(tmp_path / "p.csv")]) == 0


def test_an_axis_without_controller_needs_free_axis(files, tmp_path, capsys):
    base = ["simulate", "--plant", "piezo_2dof", "--controller", f"x={files['gains']}",
            "--trajectory", files["c1"], "-o", str(tmp_path / "s.csv")]
    rc, _, err = _run(base, capsys)
    assert rc == 2 and "axis y has no --controller" in err and "--free-axis y" in err
    rc, out, _ = _run(base + ["--free-axis", "y"], capsys)
    assert rc == 0 and "wrote" in out and (tmp_path / "s.csv").is_file()


def test_tune_that_finds_no_loop_exits_3_without_a_file(files, tmp_path, capsys):
    # 400 Hz of bandwidth with a 1 ms sample and a sample of computation delay costs 216 deg of
    # phase at 400 Hz: no controller has a PM there.  (GM 40 dB, PM 89.9 deg, Ms 0.01 dB without
    # a bandwidth is feasible: a loop of tiny gain meets them, and the full-family search finds it.)
    out = tmp_path / "g.json"
    rc, _, err = _run(["tune", "--plant", files["model"], "--structure", "lag-lead", "--gm", "40",
                       "--pm", "89.9", "--ts", "1e-3", "--objective", "min-noise",
                       "--bandwidth", "400", "--starts", "1", "-o", str(out)], capsys)
    assert rc == 3 and "no lag-lead controller meets GM >= 40.0 dB, PM >= 89.9 deg" in err
    assert "best reached" in err
    assert not out.exists()


def test_mpc_ts_above_the_plants_nyquist(tmp_path, capsys):
    rc, _, err = _run(["mpc", "--plant", "piezo_2dof", "--ts", "1", "-o", str(tmp_path / "m.json")],
                      capsys)
    assert rc == 2 and "above the Nyquist frequency 0.5 Hz" in err and "RuntimeWarning" not in err


@pytest.mark.parametrize("argv, message", [
    (["mpc", "--plant", "piezo_2dof", "--ts", "-1e-4", "-o", "m.json"],
     "--ts must be a positive sample time in s (received -0.0001)"),  # the option, by name
    (["trajectory", "circle", "--radius", "-1e-6", "--frequency", "5", "--revolutions", "1",
      "--ts", "1e-4", "-o", "c.csv"], "radius")])
def test_negative_numbers_reach_the_value_check(argv, message, capsys):
    rc, _, err = _run(argv, capsys)
    assert rc == 2 and message in err and "expected one argument" not in err


@pytest.mark.parametrize("extra, conflict", [(["--coupled", "--which", "1"], "--coupled and --which"),
                                             (["--coupled", "--printed"], "--coupled and --printed")])
def test_plant_conflicting_options(extra, conflict, tmp_path, capsys):
    rc, _, err = _run(["plant", "piezo_2dof", *extra, "-o", str(tmp_path / "p.json")], capsys)
    assert rc == 2 and f"{conflict} conflict" in err


def test_report_names_the_bad_file_and_a_file_is_not_a_folder(files, tmp_path, capsys):
    rc, _, err = _run(["report", files["c1"]], capsys)
    assert rc == 2 and "is a file, not a folder" in err
    (tmp_path / "summary.json").write_text(json.dumps({"schema": "optnano.run/1", "steps": {}}))
    gains = json.loads(open(files["gains"]).read())
    gains["discrete"]["sos"][0][0] = "x"
    (tmp_path / "gains.json").write_text(json.dumps(gains))
    rc, _, err = _run(["report", str(tmp_path)], capsys)
    assert rc == 2 and f"{tmp_path / 'gains.json'}: field discrete.sos[0][0] must be a number" in err


def test_mpc_export_says_what_it_wrote(files, tmp_path, capsys):
    rc, out, _ = _run(["export", files["mpc"], "--format", "c", "--name", "piezo_mpc",
                       "-o", str(tmp_path / "c")], capsys)
    assert rc == 0 and out.startswith(f"wrote {tmp_path / 'c' / 'piezo_mpc.h'}")


def test_help_lists_every_step_of_run(capsys):
    rc, out, _ = _run(["--help"], capsys)
    assert rc == 0
    text = " ".join(out.split())
    assert "(identify, tune, export, trajectories, simulate, mpc, report)" in text


@pytest.mark.skipif(shutil.which("gcc") is None, reason="no gcc")
def test_mpc_header_defines_the_contract_macro_names(files, tmp_path):
    assert main(["export", files["mpc"], "--format", "c", "--name", "piezo_mpc",
                 "-o", str(tmp_path)]) == 0
    (tmp_path / "use.c").write_text(
        '#include "piezo_mpc.h"\n'
        "_Static_assert(piezo_mpc_NY == 2 && PIEZO_MPC_NY == 2, \"NY\");\n"
        "_Static_assert(piezo_mpc_NU == 2 && PIEZO_MPC_NU == 2, \"NU\");\n"
        "_Static_assert(piezo_mpc_NH == 10 && PIEZO_MPC_NH == 10, \"NH\");\n"
        "double ts(void) { return piezo_mpc_TS + 0 * PIEZO_MPC_TS; }\n"
        "int step(piezo_mpc_state *s, const double y[piezo_mpc_NY],\n"
        "         const double r[piezo_mpc_NH * piezo_mpc_NY], double u[piezo_mpc_NU])\n"
        "{ return piezo_mpc_step(s, y, r, u); }\n")
    res = subprocess.run(["gcc", "-std=c11", "-Wall", "-Werror", "-c", "use.c"], cwd=tmp_path,
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr


def test_export_rechecks_margins_on_the_plants_given(files, tmp_path):
    doc = json.loads(open(files["gains"]).read())
    name = doc["margins"][0]["plant"] = "stage.json"  # no such file: export cannot find it itself
    moved = tmp_path / "gains.json"
    moved.write_text(json.dumps(doc))
    alone = export_gains(moved, tmp_path / "a.h", fmt=ExportFormat.C)
    assert alone.check is not None and alone.check.missing == (name,)
    given = export_gains(moved, tmp_path / "b.h", fmt=ExportFormat.C,
                         plants={name: load_model(files["model"])})
    assert given.check is not None and not given.check.missing and len(given.check.margins) == 1
    assert "Margins re-verified at export" in (tmp_path / "b.h").read_text()
    assert "NOT re-checked" in (tmp_path / "a.h").read_text()


@pytest.mark.parametrize("name", ["missing.csv", "folder"])
def test_identify_reports_unreadable_data_alone(cli, tmp_path, name):
    """A file that cannot be read is reported with no "fitting ..." line before it (the progress
    line said the fit had started when the data had not even been read)."""
    (tmp_path / "folder").mkdir()
    r = cli("identify", tmp_path / name, "--model", "mbk", "-o", tmp_path / "m.json")
    assert r.code == 2
    assert r.err.splitlines() == [line for line in r.err.splitlines() if "fitting" not in line]
    assert "expected a CSV or .mat file" in r.err
    assert not (tmp_path / "m.json").exists()

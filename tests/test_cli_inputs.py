"""Options that make no sense are refused (exit 2, a message naming the option), and inputs that
would make the work explode are refused within seconds with the limit."""

from __future__ import annotations

import time
from importlib import resources

import pytest
import yaml

from optnano.errors import ModelError
from optnano.problem import load_problem


@pytest.mark.parametrize("args, expect", [
    (["identify", "x.csv", "--starts", "0"], "--starts: expected a whole number >= 1"),
    (["identify", "x.csv", "--starts", "2.5"], "--starts: expected a whole number >= 1"),
    (["identify", "x.csv", "--fmin", "-5"], "--fmin: expected a finite number > 0"),
    (["identify", "x.csv", "--fmax", "0"], "--fmax: expected a finite number > 0"),
    (["identify", "x.csv", "--fmin", "nan"], "--fmin: expected a finite number > 0"),
    (["identify", "x.csv", "--zeta", "-0.1"], "--zeta: expected a finite number > 0"),
    (["frf", "synth", "--problem", "piezo_2dof", "--points", "0", "-o", "a.csv"], "--points"),
    (["tune", "--plant", "p.json", "--starts", "0", "-o", "a.csv"], "--starts: expected a whole"),
    (["tune", "--plant", "p.json", "--discretise", "zoh", "-o", "a.csv"],
     "--discretise zoh needs --ts"),
    (["tune", "--plant", "p.json", "--ts=-1e-4", "-o", "a.csv"], "--ts: expected a finite"),
    (["tune", "--plant", "p.json", "--pareto", "a.csv", "--pareto-points", "0"], "--pareto-points"),
    (["frf", "synth", "--problem", "piezo_2dof", "--fmin", "-5", "-o", "a.csv"], "--fmin"),
])
def test_senseless_options_are_exit_2(cli, tmp_path, args, expect):
    from optnano.plants import MBK
    from optnano.plants.document import save_model

    save_model(MBK(m=0.0243, b=5.36, k=1.18e5), tmp_path / "p.json")
    r = cli(*args, cwd=tmp_path)
    assert r.code == 2 and expect in r.err, r
    assert not (tmp_path / "a.csv").exists()


def test_a_huge_frequency_grid_is_refused_quickly(cli, tmp_path):
    t0 = time.perf_counter()
    r = cli("frf", "synth", "--problem", "piezo_2dof", "--points", "1e8", "-o", tmp_path / "a.csv")
    assert r.code == 2 and "1,000,000" in r.err and "10 GB" in r.err
    assert time.perf_counter() - t0 < 10  # refused, not attempted (23.7 GB before)
    assert not (tmp_path / "a.csv").exists()


@pytest.mark.parametrize("args, expect", [
    (["trajectory", "circle", "--radius", "1e-6", "--frequency", "6000", "--revolutions", "2",
      "--ts", "1e-4"], "(6000 Hz) is not below the Nyquist frequency 5000 Hz"),
    (["trajectory", "circle", "--radius", "1e-6", "--frequency", "5000", "--revolutions", "2",
      "--ts", "1e-4"], "Nyquist"),
    (["trajectory", "lissajous", "--amplitudes", "1e-6,1e-6", "--frequency", "2000",
      "--ratios", "3,2", "--revolutions", "2", "--ts", "1e-4"], "(6000 Hz)"),
])
def test_a_periodic_path_above_the_nyquist_frequency_is_refused(cli, tmp_path, args, expect):
    out = tmp_path / "t.csv"
    r = cli(*args, "-o", out)
    assert r.code == 2 and expect in r.err, r
    assert not out.exists()


def test_a_circle_just_below_the_nyquist_frequency_is_accepted(cli, tmp_path):
    out = tmp_path / "t.csv"
    r = cli("trajectory", "circle", "--radius", "1e-6", "--frequency", "4000", "--revolutions", "2",
            "--ts", "1e-4", "-o", out)
    assert r.code == 0 and out.exists(), r


def test_a_problem_circle_above_the_pipelines_nyquist_frequency_is_refused_at_load(tmp_path):
    text = resources.files("optnano_problems").joinpath("piezo_2dof.yaml").read_text(encoding="utf-8")
    doc = yaml.safe_load(text)
    doc["trajectories"][2]["frequency_hz"]["value"] = 6.0
    doc["trajectories"][2]["frequency_hz"]["unit"] = "kHz"
    path = tmp_path / "p.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
    with pytest.raises(ModelError, match=r"trajectories\[2\].*6000 Hz.*Nyquist frequency 5000 Hz"):
        load_problem(path)

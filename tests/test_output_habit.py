"""One habit for every command: results on stdout, progress and warnings on stderr."""

from __future__ import annotations

import json

import numpy as np
import pytest

from optnano.gains import controller_dict, discrete_dict
from optnano.linsys.controller import Controller
from optnano.linsys.discretise import discretise
from optnano.plants import MBK
from optnano.plants.document import save_model

PLANT = MBK(m=0.0243, b=5.36, k=1.18e5)


@pytest.fixture
def files(tmp_path):
    save_model(PLANT, tmp_path / "p.json")
    ctrl = Controller(zeros=np.zeros(0), poles=np.zeros(0), gain=2.0e4)
    doc = {"schema": "optnano.gains/1", "continuous": controller_dict(ctrl),
           "discrete": discrete_dict(discretise(ctrl, 1e-4))}
    (tmp_path / "g.json").write_text(json.dumps(doc))
    return tmp_path


@pytest.mark.parametrize("args, result", [
    (["frf", "synth", "--problem", "piezo_2dof", "--points", "200", "-o", "{d}/f.csv"], "wrote"),
    (["export", "{d}/g.json", "--format", "c", "-o", "{d}/c.h"], "wrote"),
    (["trajectory", "circle", "--radius", "1e-6", "--frequency", "5", "--revolutions", "1",
      "--ts", "1e-3", "-o", "{d}/t.csv"], "wrote"),
    (["plant", "piezo_2dof", "-o", "{d}/pl.json"], "wrote"),
])
def test_results_go_to_stdout(cli, files, args, result):
    r = cli(*[a.format(d=files) for a in args])
    assert r.code == 0, r
    assert result in r.out and "wrote" not in r.err


def test_simulate_results_on_stdout_progress_on_stderr(cli, files):
    cli("trajectory", "poly", "--order", "7", "--amplitude", "1e-6", "--move-time", "0.01",
        "--ts", "1e-4", "-o", files / "tr.csv")
    r = cli("simulate", "--plant", files / "p.json", "--controller", files / "g.json",
            "--trajectory", files / "tr.csv", "-o", files / "s.csv")
    assert r.code == 0, r
    assert "max error" in r.out and "max error" not in r.err and "running the loop" in r.err


def test_tune_check_report_on_stdout_in_words(cli, files):
    r = cli("tune", "--check", files / "g.json", "--plant", files / "p.json")
    assert r.code == 0 and r.err == "", r
    assert r.out.startswith(f"optnano tune --check {files / 'g.json'}:")
    assert "(|L| below 1)" in r.out or "GM inf" in r.out
    assert "deg at" in r.out and "(phase above -180 deg)" in r.out and "stable" in r.out

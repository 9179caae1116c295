"""An MPC's input bounds are absolute, in simulate as in ``optnano mpc`` and the exported C
(optnano/simulate/operating_point.py).

The simulator runs in deviations from the start's equilibrium; it applied the MPC's box to the
deviations.  Found by a new user: a 1 mm circle of a two-axis voice-coil stage (m 0.5 kg,
b 20 N s/m, k 2000 N/m, 2 N/m per unit of input) starts at x = R and needs 2.0 N held there;
under bounds of +-3 N the simulated commands ran from -1.0 to 5.0 N and the error was 1.4 mm.
The check reads the written commands themselves (the sim.csv columns), and the steady input
k R / gain from the plant's numbers."""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

PLANT = {"schema": "optnano.model/1", "kind": "ss", "parameters": {
    "A": [[0.0, 1.0, 0.0, 0.0], [-4000.0, -40.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0],
          [0.0, 0.0, -4000.0, -40.0]],
    "B": [[0.0, 0.0], [2.0, 0.0], [0.0, 0.0], [0.0, 2.0]],
    "C": [[1.0, 0.0, 0.02, 0.0], [0.03, 0.0, 1.0, 0.0]], "D": [[0.0, 0.0], [0.0, 0.0]]},
    "delay_s": 0.0, "axes": ["x", "y"], "units": {"input": "N", "output": "m"}}
R = 1e-3


@pytest.fixture(scope="module")
def setup(tmp_path_factory: Any) -> Path:
    from optnano_cli.main import main

    d = tmp_path_factory.mktemp("mpcop")
    (d / "plant.json").write_text(json.dumps(PLANT))
    assert main(["trajectory", "circle", "--radius", str(R), "--frequency", "5", "--revolutions",
                 "1", "--ts", "1e-4", "-o", str(d / "circle.csv")]) == 0
    return d


def _u(path: Path) -> dict[str, np.ndarray]:
    rows = list(csv.DictReader(path.open()))
    return {a: np.array([float(r[f"u_{a}"]) for r in rows]) for a in "xy"}


def test_the_box_holds_in_absolute_commands(cli: Any, setup: Path) -> None:
    d = setup
    assert cli("mpc", "--plant", d / "plant.json", "--ts", "1e-4", "--horizon", "20", "--umin",
               "-3", "--umax", "3", "--dumax", "0.05", "-o", d / "mpc.json").code == 0
    r = cli("simulate", "--plant", d / "plant.json", "--controller", d / "mpc.json",
            "--trajectory", d / "circle.csv", "-o", d / "sim.csv", "--json")
    assert r.code == 0, r
    u = _u(d / "sim.csv")
    # the start holds x = R against the spring: 4000 R / 2 (the A and B rows), 2.0 N, and a
    # tenth of a per cent more through the output coupling
    assert u["x"][0] == pytest.approx(4000.0 * R / 2.0, rel=0.01)
    for a in "xy":
        assert u[a].min() >= -3.0 - 1e-9 and u[a].max() <= 3.0 + 1e-9
    # the circle's own commands need at most about 2.1 N: inside the box, it is tracked
    doc = json.loads(r.out)
    m = doc.get("metrics", doc)
    assert m["contour"]["max_error_m"] < 1e-6


def test_a_start_outside_the_box_is_refused(cli: Any, setup: Path) -> None:
    d = setup
    assert cli("mpc", "--plant", d / "plant.json", "--ts", "1e-4", "--horizon", "20", "--umin",
               "-1.5", "--umax", "1.5", "-o", d / "tight.json").code == 0
    r = cli("simulate", "--plant", d / "plant.json", "--controller", d / "tight.json",
            "--trajectory", d / "circle.csv", "-o", d / "tight.csv")
    assert r.code == 2 and "exclude the start" in r.err and " N held" in r.err, r
    assert not (d / "tight.csv").exists()


def test_a_loop_that_does_not_settle_is_said(cli: Any, setup: Path) -> None:
    """Found by a new user: an MPC with a 2 ms horizon and a slew bound of 0.05 N a sample on
    this 10 Hz stage grows a +-7 mm oscillation after a 1 mm step, far below the divergence
    stop (1000 times the reference's range), and nothing said so."""
    d = setup
    assert cli("mpc", "--plant", d / "plant.json", "--ts", "1e-4", "--horizon", "20", "--dumax",
               "0.05", "-o", d / "slew.json").code == 0
    assert cli("trajectory", "poly", "--order", "7", "--to", "1e-3,1e-3", "--move-time", "0.02",
               "--dwell", "0.3", "--ts", "1e-4", "-o", d / "step.csv").code == 0
    r = cli("simulate", "--plant", d / "plant.json", "--controller", d / "slew.json",
            "--trajectory", d / "step.csv", "-o", d / "slew.csv", "--json")
    assert r.code == 0, r
    doc = json.loads(r.out)
    m = doc.get("metrics", doc)
    steady = m["axes"]["x"]["steady_error_m"]
    assert steady > 1e-3  # the error at rest exceeds the whole 1 mm move
    assert any("does not settle" in w and "axis x" in w for w in m["warnings"])
    # a tracked circle says nothing of the kind
    assert cli("mpc", "--plant", d / "plant.json", "--ts", "1e-4", "--horizon", "20", "--umin",
               "-3", "--umax", "3", "--dumax", "0.05", "-o", d / "mpc3.json").code == 0
    r = cli("simulate", "--plant", d / "plant.json", "--controller", d / "mpc3.json",
            "--trajectory", d / "circle.csv", "-o", d / "sim2.csv", "--json")
    doc = json.loads(r.out)
    assert not any("does not settle" in w for w in doc.get("metrics", doc)["warnings"])

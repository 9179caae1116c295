"""``optnano plant``: a problem's plants and the seed's printed equations as documents."""

from __future__ import annotations

import json

import numpy as np
import pytest

from optnano.plants import load_model


def test_list_shows_the_5dof_modes(cli):
    r = cli("plant", "xy_stage", "--list", "--json")
    assert r.code == 0, r
    rows = json.loads(r.out)["plants"]
    assert len(rows) == 2
    f0, f5 = rows[0]["natural_frequencies_hz"], rows[1]["natural_frequencies_hz"]
    assert f0[0] == pytest.approx(18.0, rel=0.03) and f0[1] == pytest.approx(1315, rel=0.03)
    assert f5[1] < 0.25 * f0[1]  # the second mode falls with the Y offset


def test_write_plant_and_printed_equations(tmp_path, cli):
    out = tmp_path / "xy5.json"
    assert cli("plant", "xy_stage", "--which", "1", "-o", out).code == 0
    p = load_model(out)
    assert p.to_dict()["kind"] == "ss" and p.units["input"] == "A"
    eq5 = tmp_path / "eq5.json"
    assert cli("plant", "xy_stage", "--printed", "-o", eq5).code == 0
    tf = load_model(eq5)
    # eq. (5): the 17.6 Hz lightly damped pole pair
    wn = np.sort(np.abs(tf.poles()))
    assert wn[0] / (2 * np.pi) == pytest.approx(np.sqrt(7.12e3) / (2 * np.pi), rel=1e-6)
    eq6 = tmp_path / "eq6.json"
    assert cli("plant", "xy_stage", "--printed-controller", "-o", eq6).code == 0
    doc = json.loads(eq6.read_text())
    assert doc["parameters"] == {"k": 170.0, "z1": 30.0, "z2": 71.0, "p1": 1150.0, "p2": 2515.0}
    r = cli("tune", "--check", eq6, "--plant", eq5, "--json")
    assert r.code == 3 and "unstable" in r.err, r  # the printed loop is unstable: a failed check
    assert "-58.4" in r.out or "-58.3" in r.out


def test_plant_errors(tmp_path, cli):
    r = cli("plant", "xy_stage", "--which", "7", "-o", tmp_path / "x.json")
    assert r.code == 2 and "--which" in r.err
    r = cli("plant", "piezo_2dof", "--printed", "-o", tmp_path / "x.json")
    assert r.code == 2 and "printed plant" in r.err
    r = cli("plant", "nosuch", "--list")
    assert r.code == 2
    assert not (tmp_path / "x.json").exists()

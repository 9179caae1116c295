"""``optnano tune --check``: a pure gain has no state, and a failed check is exit 3."""

from __future__ import annotations

import json

import control
import numpy as np
import pytest

from optnano.plants import mbk_from_resonance, save_model
from optnano.tune import Controller, check

PIEZO = mbk_from_resonance(1000.0, 0.02, 1 / 1.2e5)


@pytest.mark.parametrize("continuous", [{"zeros": [], "poles": [], "gain": 2.0},
                                        {"num": [2.0], "den": [1.0]}])
def test_pure_gain_has_no_spurious_pole_at_zero(cli, tmp_path, continuous):
    plant = save_model(PIEZO, tmp_path / "piezo.json")
    gains = tmp_path / "k.json"
    gains.write_text(json.dumps({"schema": "optnano.gains/1", "continuous": continuous}))
    r = cli("tune", "--check", gains, "--plant", plant, "--json")
    assert r.code == 0, r
    m = json.loads(r.out)["margins"][0]
    # 2 / (m s^2 + b s + k) in unity feedback: poles of m s^2 + b s + (k + 2), all stable
    poles = control.feedback(2 * PIEZO.to_control(), 1).poles()
    assert np.max(poles.real) < 0 and m["stable"] is True
    assert "s = 0" not in r.err
    # and digitally (the Tustin sections of a gain: one section, no pole on the circle)
    r = cli("tune", "--check", gains, "--plant", plant, "--ts", "1e-4", "--json")
    assert r.code == 0 and json.loads(r.out)["margins"][0]["stable"] is True
    assert check(Controller(np.zeros(0), np.zeros(0), 2.0), [PIEZO])[0].stable


def test_check_exit_3_when_a_margin_given_is_missed(cli, tmp_path):
    plant = save_model(PIEZO, tmp_path / "piezo.json")
    out = tmp_path / "g.json"
    assert cli("tune", "--plant", plant, "--gm", "10", "--pm", "45", "--ts", "2e-4", "-o", out).code == 0
    m = json.loads(out.read_text())["margins"][0]
    ok = cli("tune", "--check", out, "--plant", plant, "--gm", "10", "--pm", "45", "--json")
    assert ok.code == 0 and json.loads(ok.out)["meets"] is True
    # asking for more than the design has: exit 3, the margins still printed, the reason named
    bad = cli("tune", "--check", out, "--plant", plant, "--pm", str(m["pm_deg"] + 5.0), "--json")
    assert bad.code == 3 and "misses PM >=" in bad.err and str(out) in bad.err
    assert json.loads(bad.out)["meets"] is False
    bad = cli("tune", "--check", out, "--plant", plant, "--ms", "1.0")
    assert bad.code == 3 and "Ms <= 1 dB" in bad.err
    # no bound given: only stability is asked for
    assert cli("tune", "--check", out, "--plant", plant).code == 0


def test_check_and_export_read_the_gains_document_alike(cli, tmp_path):
    # one reader (optnano.gains): a section row of five numbers is refused cleanly by both
    plant = save_model(PIEZO, tmp_path / "piezo.json")
    out = tmp_path / "g.json"
    assert cli("tune", "--plant", plant, "--gm", "10", "--pm", "45", "--ts", "2e-4", "-o", out).code == 0
    doc = json.loads(out.read_text())
    doc["discrete"]["sos"][0] = doc["discrete"]["sos"][0][:5]
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(doc))
    for args in (("tune", "--check", bad, "--plant", plant), ("export", bad, "-o", tmp_path / "c.h")):
        r = cli(*args)
        assert r.code == 2 and "discrete.sos[0] must be a row of six numbers" in r.err
        assert "Traceback" not in r.err
    assert not (tmp_path / "c.h").exists()

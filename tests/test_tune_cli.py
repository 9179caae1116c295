"""``optnano tune``: exit codes, messages, atomic output, --check on the seed."""

from __future__ import annotations

import json

import numpy as np

from optnano.plants import mbk_from_resonance, save_model

SEED_NUM = list(2.45e11 * np.array([1.0, 7672.0, 1.507e7]))
SEED_DEN = list(np.polymul(np.polymul([1, 6.82, 1.22e4], [1, 24.05, 7.12e3]), [1, 5491, 7.73e6]))


def _piezo(tmp_path):
    return save_model(mbk_from_resonance(1000.0, 0.02, 1 / 1.2e5), tmp_path / "piezo.json")


def test_help_has_example(cli):
    r = cli("tune", "--help")
    assert r.code == 0 and "example" in r.out and "--check" in r.out


def test_check_seed_eq6_on_eq5(cli, tmp_path):
    (tmp_path / "eq5.json").write_text(json.dumps({
        "schema": "optnano.model/1", "kind": "tf", "parameters": {"num": SEED_NUM, "den": SEED_DEN}}))
    (tmp_path / "eq6.json").write_text(json.dumps({
        "schema": "optnano.gains/1", "structure": "lag-lead",
        "continuous": {"zeros": [[-30, 0], [-71, 0]], "poles": [[0, 0], [-1150, 0], [-2515, 0]],
                       "gain": 170.0}}))
    r = cli("tune", "--check", tmp_path / "eq6.json", "--plant", tmp_path / "eq5.json", "--json")
    assert r.code == 3 and "unstable" in r.err, r  # a check that fails is exit 3
    m = json.loads(r.out)["margins"][0]
    assert abs(m["gm_db"] + 58.4) < 0.1 and m["stable"] is False


def test_tune_writes_gains_and_infeasible_writes_nothing(cli, tmp_path):
    plant = _piezo(tmp_path)
    out = tmp_path / "gains.json"
    r = cli("tune", "--plant", plant, "--gm", "10", "--pm", "45", "--ts", "2e-4", "-o", out)
    assert r.code == 0, r
    doc = json.loads(out.read_text())
    assert doc["schema"] == "optnano.gains/1" and doc["margins"][0]["stable"] is True
    before = out.read_bytes()
    r = cli("tune", "--plant", plant, "--objective", "min-noise", "--bandwidth", "2000", "--ts", "2e-4", "-o", out)
    assert r.code == 3 and "best reached" in r.err
    assert out.read_bytes() == before  # untouched
    r = cli("tune", "--plant", plant, "--objective", "min-noise", "--bandwidth", "2000", "--ts", "2e-4",
                "-o", tmp_path / "new.json")
    assert r.code == 3 and not (tmp_path / "new.json").exists()


def test_bad_input_exit_2(cli, tmp_path):
    r = cli("tune", "--plant", tmp_path / "missing.json", "-o", tmp_path / "g.json")
    assert r.code == 2 and "missing.json" in r.err
    plant = _piezo(tmp_path)
    r = cli("tune", "--plant", plant, "--pm", "120", "-o", tmp_path / "g.json")
    assert r.code == 2 and "--pm" in r.err
    r = cli("tune", "--plant", plant, "--objective", "min-noise", "-o", tmp_path / "g.json")
    assert r.code == 2 and "--bandwidth" in r.err
    (tmp_path / "bad.json").write_text('{"schema": "optnano.gains/1", "continuous": {"gain": 1}}')
    r = cli("tune", "--check", tmp_path / "bad.json", "--plant", plant)
    assert r.code == 2 and "bad.json" in r.err and "continuous" in r.err
    r = cli("tune", "--plant", plant, "--structure", "smc", "--smc-bounds", "x", "-o", tmp_path / "g.json")
    assert r.code == 2 and "--smc-bounds" in r.err


def test_check_unstable_loop_reports_no_ms(cli, tmp_path):
    # the seed's printed eq. (6) on eq. (5) is unstable: no peak sensitivity, said plainly
    (tmp_path / "eq5.json").write_text(json.dumps({
        "schema": "optnano.model/1", "kind": "tf", "parameters": {"num": SEED_NUM, "den": SEED_DEN}}))
    (tmp_path / "eq6.json").write_text(json.dumps({
        "schema": "optnano.gains/1", "structure": "lag-lead",
        "continuous": {"zeros": [[-30, 0], [-71, 0]], "poles": [[0, 0], [-1150, 0], [-2515, 0]],
                       "gain": 170.0}}))
    r = cli("tune", "--check", tmp_path / "eq6.json", "--plant", tmp_path / "eq5.json")
    assert r.code == 3, r
    # the report on stdout, the reason for exit 3 on stderr
    assert "Ms n/a (closed loop unstable)" in r.out and "Ms 0.00" not in r.out and "UNSTABLE" in r.out
    assert "unstable" in r.err
    r = cli("tune", "--check", tmp_path / "eq6.json", "--plant", tmp_path / "eq5.json", "--json")
    assert json.loads(r.out)["margins"][0]["ms_db"] is None

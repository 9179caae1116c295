"""A model identified from data measured through the loop's D/A and A/D (``# sampled: true``)
carries that fact (``fit.sampled`` in model.json), and ``tune`` and ``tune --check`` add no second
hold or delay on it (issue 16 item 3).  The reference is the as-measured response itself
(written here: the plant, the hold and one sample of delay), the loop with the controller's
sections by ``scipy.signal.sosfreqz``, its margins read by linear interpolation."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy import signal

from tests.independent_loop import margins

TS = 1e-4
FN, ZETA, GAIN, TAU = 300.0, 0.02, 2e-6, 5e-5


def as_measured(f: np.ndarray) -> np.ndarray:
    """What a loop at 10 kHz measures from its D/A value to its A/D value: the plant (one mode,
    50 us of delay), the zero-order hold and the one sample the loop's computation takes."""
    w = 2 * np.pi * f
    s = 1j * w
    wn = 2 * np.pi * FN
    p = GAIN * wn ** 2 / (s ** 2 + 2 * ZETA * wn * s + wn ** 2) * np.exp(-s * TAU)
    zoh = (1 - np.exp(-1j * w * TS)) / (1j * w * TS)
    return p * zoh * np.exp(-1j * w * TS)


@pytest.fixture(scope="module")
def identified(tmp_path_factory: Any) -> Path:
    from optnano_cli.main import main

    d = tmp_path_factory.mktemp("sampled")
    f = np.geomspace(5.0, 4000.0, 600)
    rng = np.random.default_rng(3)  # a measured response: 0.3 % noise on each line
    h = as_measured(f) * (1 + 0.003 * (rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size)))
    rows = "\n".join(f"{a:.17g},{b.real:.17g},{b.imag:.17g}" for a, b in zip(f, h))
    (d / "frf.csv").write_text(f"# sampled: true\nfreq_hz,re,im\n{rows}\n")
    assert main(["identify", str(d / "frf.csv"), "--model", "modes:1+delay",
                 "-o", str(d / "model.json")]) == 0
    return d


def test_the_model_document_says_it_was_identified_through_the_loop(identified: Path) -> None:
    doc = json.loads((identified / "model.json").read_text())
    assert doc["fit"]["sampled"] is True


def test_tune_and_check_add_no_second_hold_or_delay(cli: Any, identified: Path) -> None:
    model, gains = identified / "model.json", identified / "pid.json"
    r = cli("tune", "--plant", model, "--structure", "pid", "--gm", "6", "--pm", "45",
            "--ts", TS, "-o", gains)
    assert r.code == 0, r
    doc = json.loads(gains.read_text())
    m = doc["margins"][0]
    assert m.get("held_model") is True
    # the loop on the as-measured response itself: nothing added to it
    f = np.geomspace(5.0, 4999.0, 40000)
    _, C = signal.sosfreqz(np.array(doc["discrete"]["sos"]), worN=2 * np.pi * f * TS)
    ref = margins(C * as_measured(f))
    # the model fits the response (0.3 % noise) to well under 0.1 dB / 0.5 deg: the margins
    # agree to that
    assert abs(m["pm_deg"]) == pytest.approx(ref["pm_deg"], abs=0.5)
    assert abs(m["gm_db"]) == pytest.approx(ref["gm_db"], abs=0.1)
    assert ref["pm_deg"] >= 45.0 - 0.5 and ref["gm_db"] >= 6.0 - 0.1
    # a second hold and one more sample of delay would lag the phase at the crossover by
    # 360 fc ts * 1.5 deg: the check on the model is the same loop as the tuner's
    lag = 360.0 * m["crossover_hz"] * TS * 1.5
    assert lag > 3.0
    r = cli("tune", "--check", gains, "--plant", model, "--json")
    assert r.code == 0, r
    chk = json.loads(r.out)["margins"][0]
    assert chk["pm_deg"] == pytest.approx(m["pm_deg"], abs=0.05)


def test_export_reverifies_a_held_model_as_tune_did(cli: Any, identified: Path) -> None:
    """``export`` re-verifies the recorded margins on the model as ``tune --check`` does (no
    second hold or delay): found by a new user, it re-verified PM 8.4 deg where tune had
    recorded 45 deg and printed a WARNING that the margins do not hold."""
    model, gains = identified / "model.json", identified / "pid_export.json"
    assert cli("tune", "--plant", model, "--structure", "pid", "--gm", "6", "--pm", "45",
               "--ts", TS, "-o", gains).code == 0
    rec = json.loads(gains.read_text())["margins"][0]
    r = cli("export", gains, "--format", "c", "-o", identified / "pid.h", "--json")
    assert r.code == 0, r
    assert "WARNING" not in r.err
    checked = json.loads(r.out)["checked"]
    assert checked["warnings"] == [] and checked["margins_reverified"] == [str(model)]
    # the re-verified numbers themselves, by the library's check
    from optnano.export.recheck import check_gains
    from optnano.gains import load_gains

    again = check_gains(load_gains(gains)).margins[0]
    assert again.held_model is True
    assert again.pm_deg == pytest.approx(rec["pm_deg"], abs=0.05)
    assert again.gm_db == pytest.approx(rec["gm_db"], abs=0.05)
    # and against the as-measured response itself (no optnano code: scipy's sosfreqz)
    doc = json.loads(gains.read_text())
    f = np.geomspace(5.0, 4999.0, 40000)
    _, C = signal.sosfreqz(np.array(doc["discrete"]["sos"]), worN=2 * np.pi * f * TS)
    ref = margins(C * as_measured(f))
    assert abs(again.pm_deg) == pytest.approx(ref["pm_deg"], abs=0.5)
    assert abs(again.gm_db) == pytest.approx(ref["gm_db"], abs=0.1)


def test_simulate_refuses_a_held_model(cli: Any, identified: Path) -> None:
    """The simulator samples a continuous plant with its own hold and delay: on a model that
    already holds them it would run another loop than the one tune checked (the new user's
    simulation said 'unstable' where tune had said PM 45 deg), so it says why it cannot."""
    model, gains = identified / "model.json", identified / "pid_sim.json"
    assert cli("tune", "--plant", model, "--structure", "pid", "--ts", TS, "-o", gains).code == 0
    traj = identified / "traj.csv"
    assert cli("trajectory", "poly", "--order", "7", "--amplitude", "1e-6", "--move-time",
               "0.01", "--ts", TS, "-o", traj).code == 0
    r = cli("simulate", "--plant", model, "--controller", gains, "--trajectory", traj,
            "-o", identified / "sim.csv")
    assert r.code == 2
    assert "fit.sampled: true" in r.err and "twice" in r.err
    assert not (identified / "sim.csv").exists()

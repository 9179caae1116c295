"""``tune --check`` on data compares the declared poles at s = 0 with the model's and with the
data's low-frequency slope, and says a disagreement in words with both numbers (stderr and
``--json``; issue 16 follow-up).  References: plants whose slope is known in closed form, and
the two measured systems with a pole at s = 0 (the motor bench: a rotor with friction measured
above its friction pole; the LSB250 stage: a mass on guides whose lowest lines are in its
stick-slip band), their slopes recomputed here from the FRF files with numpy alone."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from optnano.frf.data import FRF
from optnano.linsys.dataloop import DataPlant
from optnano.linsys.polecount import poles_at_zero_check
from optnano.plants import Modal, Mode, Rigid

ROOT = Path(__file__).resolve().parent.parent
MEASURED = ROOT / "tests" / "data" / "measured"
TWO_PI = 2 * np.pi


def _rotor(f: np.ndarray, pole_hz: float = 2.4) -> np.ndarray:
    """r / (s (s + a)) + a mode at 76 Hz: one pole at s = 0 and a friction pole."""
    s = 1j * TWO_PI * f
    wn = TWO_PI * 76.0
    return 100.0 / (s * (s + TWO_PI * pole_hz)) + 100.0 / (s ** 2 + 0.04 * wn * s + wn ** 2)


def test_a_friction_pole_below_the_data_is_said_without_a_model_and_explained_with_one():
    """Measured from 11 Hz, far above the 2.4 Hz friction pole, the data fall at -40 dB/decade
    (1/s^2 asymptote: slope -2 to within (2.4/11)^2): declared 1 is warned about without a
    model, with both numbers; with the true model (1 pole at s = 0, the same slope) nothing is
    said; declared 2 with that model is."""
    f = np.arange(11.0, 251.0)
    model = Modal(modes=[Mode(76.0, 0.02, 100.0)], rigid=Rigid(100.0, 2.4))
    np.testing.assert_allclose(model.freqresp(f), _rotor(f), rtol=1e-9)
    alone = poles_at_zero_check(DataPlant(FRF(f, _rotor(f)), "rotor", poles_at_zero=1))
    assert alone.data_poles == 2 and abs(alone.data_slope + 2) < 0.1
    assert len(alone.warnings) == 1
    assert "1 pole(s) at s = 0 declared" in alone.warnings[0]
    assert "as 2 pole(s) at s = 0 would" in alone.warnings[0]
    right = poles_at_zero_check(DataPlant(FRF(f, _rotor(f)), "rotor", poles_at_zero=1), model)
    assert right.agrees and right.model == 1
    assert right.model_slope == pytest.approx(right.data_slope, abs=1e-9)
    wrong = poles_at_zero_check(DataPlant(FRF(f, _rotor(f)), "rotor", poles_at_zero=2), model)
    assert len(wrong.warnings) == 1
    assert "2 pole(s) at s = 0 declared" in wrong.warnings[0] and "has 1" in wrong.warnings[0]


def test_data_below_the_friction_pole_count_it_by_their_slope():
    """Measured from 0.01 Hz, far below the pole: -20 dB/decade, one pole at s = 0, as declared:
    nothing said; declared 0 is said."""
    f = np.geomspace(0.01, 100.0, 400)
    ok = poles_at_zero_check(DataPlant(FRF(f, _rotor(f)), "rotor", poles_at_zero=1))
    assert ok.agrees and ok.data_poles == 1 and abs(ok.data_slope + 1) < 0.05
    off = poles_at_zero_check(DataPlant(FRF(f, _rotor(f)), "rotor", poles_at_zero=0))
    assert not off.agrees and "0 pole(s) at s = 0 declared" in off.warnings[0]


def _slope(csv: Path, n: int) -> float:
    """log10 |H| against log10 f over the lowest ``n`` lines of an FRF file, numpy only."""
    lines = [ln for ln in csv.read_text().splitlines() if ln and not ln.startswith("#")]
    head = lines[0].split(",")
    rows = np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]])
    assert head[:3] == ["freq_hz", "re", "im"]
    f, h = rows[:n, 0], np.abs(rows[:n, 1] + 1j * rows[:n, 2])
    return float(np.polyfit(np.log10(f), np.log10(h), 1)[0])


def _pid(path: Path, kp: float, fi: float, fd: float, ff: float) -> Path:
    """An analogue PID kp (1 + wi/s) (1 + s/wd) / (1 + s/wf)."""
    wi, wd, wf = TWO_PI * fi, TWO_PI * fd, TWO_PI * ff
    num = kp * wf / wd * np.polymul([1, wi], [1, wd])
    path.write_text(json.dumps({"schema": "optnano.gains/1", "structure": "pid", "continuous": {
        "num": num.tolist(), "den": np.polymul([1, 0], [1, wf]).tolist()}, "discrete": None}))
    return path


def _check(cli, *args: object) -> tuple[dict, str]:
    r = cli("tune", "--check", *args, "--json")
    assert r.code in (0, 3), r.err
    return json.loads(r.out), r.err


@pytest.fixture(scope="module")
def motor(tmp_path_factory) -> tuple[Path, Path]:
    from optnano_cli.main import main

    d = tmp_path_factory.mktemp("motor")
    data, model = d / "motor.csv", d / "model.json"
    assert main(["frf", "estimate", str(MEASURED / "motor_bench" / "MultisineTypeA.mat"),
                 "--input", "iq_adx", "--output", "theta_mx", "--fs", "2500", "--period", "2500",
                 "--units", "rad per A", "-o", str(data)]) == 0
    assert main(["identify", str(data), "--model", "modes:1+rigid+delay", "-o", str(model)]) == 0
    return data, model


def test_motor_bench_declared_one_against_its_model_and_its_data(cli, motor, tmp_path):
    """The bench's data start at 11 Hz, above the rotor's friction pole (~2.4 Hz): they fall
    at about -40 dB/decade.  With the identified model (1 pole at s = 0 and that pole) the
    declared 1 agrees; alone, the data's slope is said beside the declared 1; declaring 2
    beside the model is said with both numbers."""
    data, model = motor
    gains = _pid(tmp_path / "pid.json", -200.0, 2.0, 20.0, 500.0)
    ref = _slope(data, 7)  # 11..17 Hz: the lowest fifth of a decade
    assert -2.4 < ref < -1.8
    doc, err = _check(cli, gains, "--plant", data, "--model", model)
    (entry,) = doc["poles_at_zero"]
    assert entry["declared"] == 1 and entry["model"] == 1 and entry["agrees"]
    assert entry["data_slope_db_per_decade"] == pytest.approx(20 * ref, abs=1e-6)
    assert doc["warnings"] == [] and "warning" not in err
    doc, err = _check(cli, gains, "--plant", data, "--plant-poles-at-zero", 1)
    assert doc["poles_at_zero"][0]["data_poles"] == 2 and len(doc["warnings"]) == 1
    assert "1 pole(s) at s = 0 declared" in err and "as 2 pole(s) at s = 0 would" in err
    doc, err = _check(cli, gains, "--plant", data, "--model", model, "--plant-poles-at-zero", 2)
    assert any("2 pole(s) at s = 0 declared" in w and "has 1" in w for w in doc["warnings"])
    assert "warning: " in err and "has 1" in err


@pytest.fixture(scope="module")
def lsb250(tmp_path_factory) -> tuple[Path, Path]:
    from optnano_cli.main import main

    d = tmp_path_factory.mktemp("lsb250")
    data, model = d / "lsb.csv", d / "model.json"
    assert main(["frf", "estimate", str(MEASURED / "lsb250" / "exp1.mat"), "--input",
                 "input (V)", "--output", "enc1 (mm)", "--period", "4999", "--fs", "1000",
                 "--leftover", "start", "--units", "mm per V", "--sampled", "-o",
                 str(data)]) == 0
    assert main(["identify", str(data), "--model", "modes:1+rigid+delay", "--fmin", "1.9",
                 "-o", str(model)]) == 0
    return data, model


def test_lsb250_lowest_lines_are_flat_where_the_model_has_its_integrator(cli, lsb250, tmp_path):
    """LSB250's lowest lines (0.2-0.6 Hz) are in its stick-slip band: the data there are flat
    (stiction acts as a spring), while the model fitted from 1.9 Hz falls at -20..-40
    dB/decade with its one pole at s = 0.  The check says so (the count below the data rests
    on a model that does not follow them); declaring 2, the mistake of the first lsb250.yaml,
    is said against the model's 1."""
    data, model = lsb250
    gains = _pid(tmp_path / "pid.json", -0.1, 0.5, 3.0, 40.0)
    ref = _slope(data, 3)
    assert ref > -0.5
    doc, err = _check(cli, gains, "--plant", data, "--model", model)
    (entry,) = doc["poles_at_zero"]
    assert entry["declared"] == entry["model"] == 1 and entry["data_poles"] == 0
    assert entry["data_slope_db_per_decade"] == pytest.approx(20 * ref, abs=1e-6)
    assert -40 < entry["model_slope_db_per_decade"] < -20
    assert len(doc["warnings"]) == 1 and "does not follow the data" in doc["warnings"][0]
    assert "0.2-0.6 Hz" in err
    doc, _ = _check(cli, gains, "--plant", data, "--model", model, "--plant-poles-at-zero", 2)
    assert any("2 pole(s) at s = 0 declared" in w and "has 1" in w for w in doc["warnings"])

"""Design bounds in the engineer's terms, checked independently of optnano's verifier.

Every figure is recomputed from the gains document's second-order sections with scipy on
python-control's ZOH-sampled plant (one sample of computation delay): |C| at a frequency, the
RMS command from white sensor noise, |S| at a disturbance line."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import control
import numpy as np
import pytest
from scipy import signal

MBK = {"schema": "optnano.model/1", "kind": "mbk",
       "parameters": {"m": 0.1115, "b": 36.4, "k": 1.19e6}, "delay_s": 0.0,
       "units": {"input": "V", "output": "m"}}
TS = 2e-4


def _optnano(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "optnano_cli.main", *args],
                          capture_output=True, text=True)


def _sampled_plant(w: np.ndarray) -> np.ndarray:
    p = MBK["parameters"]
    pd = control.sample_system(control.tf([1.0], [p["m"], p["b"], p["k"]]), TS, method="zoh")
    num, den = np.ravel(pd.num[0][0]), np.ravel(pd.den[0][0])
    z = np.exp(1j * w * TS)
    return np.polyval(num, z) / np.polyval(den, z) / z  # one sample of computation delay


def _sos(doc: dict) -> np.ndarray:
    return np.array(doc["discrete"]["sos"], float)


def _c_at(doc: dict, f_hz: np.ndarray) -> np.ndarray:
    _, h = signal.sosfreqz(_sos(doc), worN=2 * np.pi * np.asarray(f_hz) * TS)
    return h


def _command_noise(doc: dict, sigma: float) -> float:
    n = 8192
    w = (np.arange(n) + 0.5) * (np.pi / TS / n)
    C = _c_at(doc, w / (2 * np.pi))
    return float(sigma * np.sqrt(np.mean(np.abs(C / (1 + C * _sampled_plant(w))) ** 2)))


def _tune(tmp: Path, name: str, *extra: str) -> tuple[dict, str]:
    model = tmp / "mbk.json"
    model.write_text(json.dumps(MBK))
    out = tmp / f"{name}.json"
    r = _optnano("tune", "--plant", str(model), "--gm", "12.9", "--pm", "37.2", "--ts", str(TS),
                 "-o", str(out), *extra)
    assert r.returncode == 0, r.stderr
    return json.loads(out.read_text()), r.stderr


@pytest.fixture(scope="module")
def free(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict, str]:
    tmp = tmp_path_factory.mktemp("design")
    doc, err = _tune(tmp, "free", "--structure", "integrator+lead+lowpass")
    return tmp, doc, err


def test_pole_on_nyquist_is_said_with_its_cost(free: tuple[Path, dict, str]) -> None:
    tmp, _, _ = free
    # the low-pass fixed at 1.5 kHz: the lead's pole then goes to Nyquist (with the low-pass
    # free, the design-grid search finds a higher crossover with both poles below it, 162 Hz;
    # fixed at 2 kHz, 139.6 Hz with the lead's pole at 2.44 kHz, just below Nyquist)
    doc, err = _tune(tmp, "nyq", "--structure", "integrator+lead+notch+lowpass[fp_hz=1500]")
    assert any(b["parameter"] == "lead1.fp_hz" for b in doc["solver"]["at_bounds"])
    assert "lead1.fp_hz" in err and "Nyquist" in err and "--poles-beyond-nyquist" in err
    assert "command noise" in err and "--max-command-noise" in err
    # a lead pole never beyond Nyquist: the written corner, and the lead a lead (fz <= fp)
    lead = next(b for b in doc["blocks"] if b["type"] == "lead")
    assert lead["fz_hz"] <= lead["fp_hz"] <= 0.5 / TS * (1 + 1e-9)


def test_min_lf_gain_is_met_on_the_sections(free: tuple[Path, dict, str]) -> None:
    tmp, base, _ = free
    before = 20 * np.log10(abs(_c_at(base, [1.0])[0]))
    want = before + 20.0
    doc, _ = _tune(tmp, "lf", "--structure", "integrator+lead+lowpass", "--min-lf-gain",
                   f"{want}@1")
    got = 20 * np.log10(abs(_c_at(doc, [1.0])[0]))
    assert got >= want - 1e-6
    assert doc["margins"][0]["gm_db"] >= 12.9 - 1e-6 and doc["margins"][0]["pm_deg"] >= 37.2 - 1e-6
    assert doc["constraints"]["min_lf_gain_db"] == pytest.approx(want)


def test_max_command_noise_is_met_independently(free: tuple[Path, dict, str]) -> None:
    tmp, base, _ = free
    sigma = 1e-9
    limit = 0.5 * _command_noise(base, sigma)
    doc, _ = _tune(tmp, "noise", "--structure", "integrator+lead+lowpass", "--sensor-noise",
                   str(sigma), "--max-command-noise", str(limit))
    got = _command_noise(doc, sigma)
    # the verifier integrates on 4096 points, this check on 8192: the same integral to 1e-3
    assert got <= limit * (1 + 1e-3)
    assert doc["objective"]["design"]["command_noise_rms"] == pytest.approx(got, rel=1e-3)
    # the quieter loop costs crossover (the bound binds)
    assert doc["objective"]["value"] < base["objective"]["value"]


def test_peak_filter_rejects_a_line_at_equal_crossover(free: tuple[Path, dict, str]) -> None:
    tmp, base, _ = free
    f0 = 20.0
    fc = base["margins"][0]["crossover_hz"]
    doc, err = _tune(tmp, "peak", "--structure", "integrator+lead+lowpass+peak@20",
                     "--objective", f"max-rejection@{f0}", "--bandwidth", str(0.8 * fc))
    w0 = np.array([2 * np.pi * f0])
    s_base = abs(1 / (1 + _c_at(base, [f0])[0] * _sampled_plant(w0)[0]))
    s_peak = abs(1 / (1 + _c_at(doc, [f0])[0] * _sampled_plant(w0)[0]))
    assert 20 * np.log10(s_peak) <= 20 * np.log10(s_base) - 10.0
    assert doc["objective"]["value"] == pytest.approx(20 * np.log10(s_peak), abs=1e-3)
    assert doc["margins"][0]["crossover_hz"] >= 0.8 * fc * (1 - 1e-6)
    peak = next(b for b in doc["blocks"] if b["type"] == "peak")
    assert peak["fz_hz"] == pytest.approx(f0) and peak["fp_hz"] == pytest.approx(f0)

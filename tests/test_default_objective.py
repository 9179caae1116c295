"""The default ``optnano tune`` leaves a design an engineer accepts (issue 20, item 3).

On each stage (the seeds' plants, the motor bench's model), the command line as a new user
runs it: ``optnano tune --plant model.json --ts TS`` with the stage's sensor
(``--sensor-noise``, ``--actuator-range``) and nothing else.  The written controller is then
judged by an evaluation that shares no code with the tuner (``tests/independent_model_loop.py``:
python-control's exact ZOH of the model, scipy's ``sosfreqz`` of the written sections):

* the integral action effective: the integral corner f_i = K_i / min |C| at least f_c / 20
  (K_i = w |C| read at 1e-5 f_c; min |C| the controller's lowest gain from f_c / 1000 to f_c, its
  proportional level), and |S| at f_c / 20 at most -20 dB (a loop gain of 10 there);
* the command noise from the stage's sensor within 1 % of the actuator's range;
* every parameter on a bound is printed with its reason.

Before the engineer's bounds (main at 0096dcd) the piezo stage's lag-lead had f_i = 0.043 f_c
and |S| -12.5 dB at f_c / 20 (docs/default-objective.md has every stage's table).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy import signal

import independent_loop as il
import independent_model_loop as iml
from optnano.problem import load_problem
from optnano.problem_sections import TuneSection
from optnano.run.sensor import stage_sensor
from optnano.tune.design import ENGINEER_DEFAULTS

#: stage: its sample time, s
STAGES = {"xy_stage": 2e-4, "piezo_2dof": 1e-4}


def integral_ratio(sos: np.ndarray, ts: float, fc: float) -> float:
    """f_i / f_c of the written sections: K_i = w |C| at 1e-5 f_c over the lowest |C| on
    f_c / 1000 .. f_c (2000 log-spaced points)."""
    f = np.concatenate([[1e-5 * fc], np.geomspace(1e-3 * fc, fc, 2000)])
    C = np.abs(signal.sosfreqz(sos, worN=2 * np.pi * f * ts)[1])
    return float(f[0] * C[0] / np.min(C[1:]) / fc)


def _judge(sos: np.ndarray, loop: iml.ModelLoop, fc: float) -> dict[str, float]:
    """f_i / f_c and |S| (dB) at f_c / 20 of the written sections, read independently."""
    f20 = fc / 20
    C = signal.sosfreqz(sos, worN=np.array([2 * np.pi * f20 * loop.ts]))[1][0]
    P = loop._plant(np.array([2 * np.pi * f20]))[0]
    return {"fi_ratio": integral_ratio(sos, loop.ts, fc),
            "s_db": float(20 * np.log10(abs(1 / (1 + C * P))))}


@pytest.mark.parametrize("name", sorted(STAGES))
def test_default_tune_is_a_design_an_engineer_accepts(cli, tmp_path, name) -> None:
    ts = STAGES[name]
    problem = load_problem(name)
    model = problem.plants()[0].to_dict()
    (tmp_path / "m.json").write_text(json.dumps(model))
    sensor = stage_sensor(problem)
    r = cli("tune", "--plant", tmp_path / "m.json", "--ts", repr(ts), "--sensor-noise",
            repr(sensor.noise_rms), "--actuator-range", repr(sensor.command_range),
            "-o", tmp_path / "g.json")
    assert r.code == 0, r
    doc = json.loads((tmp_path / "g.json").read_text())
    loop = iml.ModelLoop(model, ts, n=20000)
    sos = np.array(doc["discrete"]["sos"])
    got = loop.figures(sos, 50.0)
    assert got["stable"] and got["gm_db"] >= 6 - 0.05 and got["pm_deg"] >= 45 - 0.1
    fc = min(m["crossover_hz"] for m in doc["margins"])
    judged = _judge(sos, loop, fc)
    # the grid of the tuner's verifier and this one's differ by a fraction of a percent
    assert judged["fi_ratio"] >= 0.05 * 0.99, judged
    assert judged["s_db"] <= -20 + 0.05, judged
    assert got["noise"] * sensor.noise_rms <= 0.01 * sensor.command_range
    for b in doc["solver"]["at_bounds"]:
        assert f"{b['parameter']} " in r.err and "sits on its" in r.err, r.err


def test_default_tune_on_the_motor_bench_model(cli, tmp_path) -> None:
    """The motor bench (FdiTools, measured): the model fitted to its FRF by numpy/scipy alone
    (``independent_loop.fit_motor``), its encoder's step and the record's peak current from
    the problem file; judged on the measured FRF."""
    f, H = il.motor_frf()
    fit = il.fit_motor(f, H)
    (tmp_path / "m.json").write_text(json.dumps(il.model_document(fit)))
    problem = load_problem("problems/measured/motor_bench.yaml")
    sensor = stage_sensor(problem)
    ts = 4e-4
    r = cli("tune", "--plant", tmp_path / "m.json", "--ts", repr(ts), "--sensor-noise",
            repr(sensor.noise_rms), "--actuator-range", repr(sensor.command_range),
            "--trust-model-beyond-band", "-o", tmp_path / "g.json")
    assert r.code == 0, r
    doc = json.loads((tmp_path / "g.json").read_text())
    sos = np.array(doc["discrete"]["sos"])
    L = il.loop_on_data(sos, ts, f, H)
    m = il.margins(L)
    assert m["gm_db"] >= 6 - 0.3 and m["pm_deg"] >= 45 - 1.0  # the model's margins, on the data
    a = np.log(np.abs(L))
    i = int(np.argmax(a < 0))  # the first gain crossing on the data, read between the lines
    fc = float(np.exp(np.interp(0.0, [a[i], a[i - 1]], np.log(f[[i, i - 1]]))))
    assert integral_ratio(sos, ts, fc) >= 0.05 * 0.99
    noise = il.command_noise(sos, ts, fit) * sensor.noise_rms
    assert noise <= 0.01 * sensor.command_range
    for b in doc["solver"]["at_bounds"]:
        assert f"{b['parameter']} " in r.err and "sits on its" in r.err, r.err


def test_the_problem_files_defaults_are_the_tuners() -> None:
    """The tune section's defaults are the command line's (one set of levels)."""
    sec = TuneSection()
    assert sec.integral_corner == ENGINEER_DEFAULTS.integral_corner
    assert sec.lf_sensitivity_db == ENGINEER_DEFAULTS.lf_sensitivity_db


def test_off_lifts_the_bounds_and_a_bad_value_names_its_option(cli, tmp_path) -> None:
    model = load_problem("piezo_2dof").plants()[0].to_dict()
    (tmp_path / "m.json").write_text(json.dumps(model))
    r = cli("tune", "--plant", tmp_path / "m.json", "--ts", "1e-4", "--integral-corner", "2",
            "-o", tmp_path / "g.json")
    assert r.code == 2 and "--integral-corner" in r.err and not (tmp_path / "g.json").exists()
    r = cli("tune", "--plant", tmp_path / "m.json", "--ts", "1e-4", "--lf-sensitivity", "x",
            "-o", tmp_path / "g.json")
    assert r.code == 2 and "--lf-sensitivity" in r.err


def test_the_default_bounds_on_many_plants() -> None:
    """With four plants or more the coarse search screens its shapes on the first plant alone;
    the default bounds read that one-plant grid (it raised an IndexError: the robust re-tune of
    a sweep, any tune on a model with its uncertainty corners). Every corner is judged by
    python-control / scipy: margins, and |S| at f_c / 20."""
    from optnano.plants import MBK
    from optnano.tune.design import DesignBounds, with_engineer_defaults
    from optnano.tune.tuner import tune

    base = {"m": 0.0242, "b": 5.35, "k": 117858.0}
    plants = [MBK(**base)] + [MBK(**{**base, "m": base["m"] * fm, "b": base["b"] * fb})
                              for fm in (0.8, 1.2) for fb in (0.5, 1.5)]
    ts = 1e-4
    r = tune(plants, structure="lag-lead", ts_s=ts, design=with_engineer_defaults(DesignBounds()))
    doc = r.to_dict()
    sos = np.array(doc["discrete"]["sos"])
    fc = min(m["crossover_hz"] for m in doc["margins"])
    for p in plants:
        loop = iml.ModelLoop(p.to_dict(), ts, n=20000)
        got = loop.figures(sos, 50.0)
        assert got["stable"] and got["gm_db"] >= 6 - 0.05 and got["pm_deg"] >= 45 - 0.1, got
        judged = _judge(sos, loop, fc)
        assert judged["fi_ratio"] >= 0.05 * 0.99, judged
        assert judged["s_db"] <= -20 + 0.05, judged

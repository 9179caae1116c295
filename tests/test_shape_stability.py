"""The design-grid searches' stability gate (optnano/tune/shape_stability.py).

On mbk-5 (tests/data/tune_reference_compose.json) integrator+lead+notch+lowpass can cancel
the stage's mode with the notch's zeros; the grid's Nyquist count then passed a shape whose
closed loop has a pole pair just outside the unit circle (757 Hz on the grid), the searches
ended on it and the verifier refused it, and the tune returned 0.66 of the reference on a
machine with AVX-512 (numpy's vector maths decided which side of the hair the search
landed).  The gate's verdict is checked against an independent route (the characteristic
polynomial's roots, bench/tune_reference.py: no optnano code), and the tune must reach its
reference for several seeds of the evolution, not only for the one that happens to pass."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import signal

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
import tune_reference as ref  # noqa: E402

import optnano.tune.grid_de as grid_de_module  # noqa: E402
from optnano.linsys.loop import LoopSpec  # noqa: E402
from optnano.plants import plant_from_dict  # noqa: E402
from optnano.tune import Constraints, tune  # noqa: E402
from optnano.tune.shape_stability import StableBest, stable_shape  # noqa: E402
from optnano.tune.structures import make_structure  # noqa: E402
from optnano.tune.tuner import Tuner  # noqa: E402

DATA = Path(__file__).resolve().parent / "data" / "tune_reference_compose.json"
CASE = next(c for c in json.loads(DATA.read_text())["cases"] if c["name"] == "mbk-5")
COMP = "integrator+lead+notch+lowpass"
TWO_PI = 2 * np.pi
#: the shape the searches ended on (gain, integrator, lead zero and pole, notch fz zeta_z
#: zeta_p, low-pass; rad/s) and its coarse crossover, and a stable shape of the next basin
CANCELLING = (np.array([4514662.9221, 8.5285, 10.225, 31415.8951, 5906.7526, 0.0498, 0.9786,
                        24.8819]), TWO_PI * 757.0)
STABLE = (np.array([86391298.4116, 9.8116, 92.1873, 3412.7858, 5581.7723, 0.0483, 1.0,
                    14.8074]), TWO_PI * 496.2)


@pytest.fixture(scope="module")
def problem():
    st = make_structure(COMP)
    return Tuner([plant_from_dict(CASE["model"])], st, LoopSpec(CASE["ts_s"], 1.0), ["p"]).problem


def _independent_stable(pb, x: np.ndarray, wc: float) -> bool:
    dc = pb.discrete(pb.structure.controller(x), wc)
    z, p, k = signal.sos2zpk(np.array(dc.sos))
    return ref.Evaluator(CASE["model"], CASE["ts_s"], 0.0, 0.0, n=2000).stable(z, p, k)


def _unit(pb, x: np.ndarray) -> tuple[np.ndarray, float]:
    g = x[pb.structure.gain_params[0]]
    return pb.structure.with_gain(x, 1.0 / g), -float(np.log(g))


@pytest.mark.parametrize("shape, want", [(CANCELLING, False), (STABLE, True)],
                         ids=["notch-cancels-the-mode", "next-basin"])
def test_gate_agrees_with_the_characteristic_roots(problem, shape, want: bool) -> None:
    x, wc = shape
    unit, t = _unit(problem, x)
    assert _independent_stable(problem, x, wc) is want
    assert stable_shape(problem, unit, t, wc) is want


def test_admit_drops_unstable_shapes_above_the_best(problem) -> None:
    (u1, t1), (u2, t2) = _unit(problem, CANCELLING[0]), _unit(problem, STABLE[0])
    shapes, t = np.array([u1, u2]), np.array([t1, t2])
    wc = np.array([CANCELLING[1], STABLE[1]])
    gate = StableBest(problem)
    out = gate.admit(shapes, t, wc, np.array([2.0, 1.0]), cap=4)
    assert out[0] == -np.inf and out[1] == 1.0 and gate.best == 1.0 and gate.checks == 2
    # below the best: not checked, left as scored; beyond the cap: infeasible
    assert list(gate.admit(shapes, t, wc, np.array([0.5, 0.4]), cap=4)) == [0.5, 0.4]
    assert gate.admit(shapes, t, wc, np.array([3.0, 2.5]), cap=1)[1] == -np.inf


@pytest.mark.parametrize("seed", [20201, 1, 3, 5])
def test_the_cancelling_case_reaches_its_reference_for_several_seeds(monkeypatch, seed) -> None:
    monkeypatch.setattr(grid_de_module, "SEED", seed)
    res = tune([plant_from_dict(CASE["model"])], COMP, Constraints(CASE["gm_db"], CASE["pm_deg"]),
               ts_s=CASE["ts_s"])
    assert res.objective_value >= 0.97 * CASE["reference"][COMP]["crossover_hz"]
    z, p, k = signal.sos2zpk(np.array(res.discrete.sos))
    assert ref.Evaluator(CASE["model"], CASE["ts_s"], 0.0, 0.0, n=2000).stable(z, p, k)

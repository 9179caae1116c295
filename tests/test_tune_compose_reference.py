"""Compositions against their independent global reference (bench/tune_reference_compose.py).

The reference is scipy's differential evolution over the whole composition (the ranges optnano
allows it), evaluated without optnano code, run once and stored; optnano's crossover must be at
least 0.97 of it, and its written sections are re-checked independently (scipy's sosfreqz on
python-control's ZOH plant, every crossing on a dense grid, characteristic roots)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
import tune_reference as ref  # noqa: E402

from optnano.plants import plant_from_dict  # noqa: E402
from optnano.tune import Constraints, tune  # noqa: E402

DATA = Path(__file__).resolve().parent / "data" / "tune_reference_compose.json"
CASES = [(c, comp) for c in json.loads(DATA.read_text())["cases"] for comp in c["reference"]]


@pytest.mark.slow
@pytest.mark.parametrize("case, composition", CASES,
                         ids=[f"{c['name']}:{comp}" for c, comp in CASES])
def test_composition_reaches_its_reference(case: dict, composition: str) -> None:
    res = tune([plant_from_dict(case["model"])], composition,
               Constraints(case["gm_db"], case["pm_deg"]), ts_s=case["ts_s"])
    want = case["reference"][composition]["crossover_hz"]
    assert res.objective_value >= 0.97 * want
    # the written sections, re-checked without optnano (python-control ZOH plant, scipy)
    ev = ref.Evaluator(case["model"], case["ts_s"], 0.0, 0.0, n=200000)
    from scipy import signal

    _, C = signal.sosfreqz(np.array(res.discrete.sos), worN=ev.w * case["ts_s"])
    L = C * ev.P
    a = np.log(np.abs(L))
    gc = np.nonzero(np.sign(a[:-1]) != np.sign(a[1:]))[0]
    pm = min(float(np.degrees(abs(np.angle(-L[i])))) for i in gc)
    im = L.imag
    pc = np.nonzero((np.sign(im[:-1]) != np.sign(im[1:])) & (L.real[:-1] < 0))[0]
    gm = min(abs(float(-20 * np.log10(abs(L[i])))) for i in pc) if pc.size else np.inf
    assert pm >= case["pm_deg"] - 0.05 and gm >= case["gm_db"] - 0.02
    z, p, k = signal.sos2zpk(np.array(res.discrete.sos))
    assert ev.stable(z, p, k)
    _poles_below_nyquist(res, case["ts_s"])


def _poles_below_nyquist(res, ts: float) -> None:
    """The family's bound: every pole of the continuous controller at most the Nyquist
    frequency (a lead pole never beyond Nyquist unless asked)."""
    poles = np.asarray(res.controller.poles)
    assert np.all(np.abs(poles) <= np.pi / ts * (1 + 1e-9))


FAST = [(c, comp) for c, comp in CASES if c["name"] == "2modes-8"]


@pytest.mark.parametrize("case, composition", FAST,
                         ids=[f"{c['name']}:{comp}" for c, comp in FAST])
def test_composition_reaches_its_reference_without_the_nlp(case: dict, composition: str) -> None:
    """The default suite's check of the composition search (the slow test above runs all six
    cases): the two-mode stage, where the coarse grid alone reaches 0.74 of the 8-parameter
    reference, reaches 0.97 of it by the design-grid evolution and climb, with no IPOPT solve."""
    res = tune([plant_from_dict(case["model"])], composition,
               Constraints(case["gm_db"], case["pm_deg"]), ts_s=case["ts_s"])
    assert res.info.solves == 0
    _poles_below_nyquist(res, case["ts_s"])
    assert res.objective_value >= 0.97 * case["reference"][composition]["crossover_hz"]
    assert all(m.meets(case["gm_db"], case["pm_deg"], None) for m in res.margins)

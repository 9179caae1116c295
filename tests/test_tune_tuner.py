"""The tuner: known answers, verification, multi-plant, infeasibility, the gains document."""

from __future__ import annotations

import json

import numpy as np
import pytest

from optnano.errors import InfeasibleError, InputError
from optnano.plants import mbk_from_resonance
from optnano.tune import (Constraints, Controller, Objective, Structure, check, load_gains,
                          save_gains, tune)

TS = 2e-4
PIEZO = mbk_from_resonance(1000.0, 0.02, 1 / 1.2e5)  # 1 kHz, zeta 0.02, k = 1.2e5 V/m


@pytest.fixture(scope="module")
def piezo_result():
    return tune([PIEZO], Structure.LAG_LEAD, Constraints(gm_db=10, pm_deg=45), ts_s=TS,
                objective=Objective.MAX_CROSSOVER, plant_names=["piezo"])


def _best_integrator_crossover() -> float:
    """Exhaustive 1-D search over the integrators K/s (a subset of the lag-lead) on the
    verified digital loop: the largest crossover meeting GM >= 10 dB and PM >= 45 deg."""
    def ok(f_hz: float) -> bool:
        c = Controller(np.zeros(0), np.array([0.0]), 2 * np.pi * f_hz * 1.2e5)
        return check(c, [PIEZO], ts_s=TS)[0].meets(10.0, 45.0, None)

    grid = np.geomspace(5, 500, 40)
    good = [f for f in grid if ok(f)]
    lo = max(good)
    hi = grid[list(grid).index(lo) + 1]
    for _ in range(20):  # bisection on the feasibility boundary
        mid = np.sqrt(lo * hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    c = Controller(np.zeros(0), np.array([0.0]), 2 * np.pi * lo * 1.2e5)
    return check(c, [PIEZO], ts_s=TS)[0].crossover_hz


def test_piezo_lag_lead_verified_and_at_least_the_exhaustive_answer(piezo_result):
    r = piezo_result
    m = r.margins[0]
    assert m.stable and m.meets(10.0, 45.0, None)
    assert all(abs(g) >= 10.0 for g in m.gain_margins_db)
    assert all(abs(p) >= 45.0 for p in m.phase_margins_deg)
    assert len(m.gain_crossings_hz) >= 1
    assert r.objective_value == pytest.approx(min(mm.crossover_hz for mm in r.margins))
    # the smoothed margin region is slightly conservative: within 6 % of the exhaustive answer
    assert r.objective_value >= 0.94 * _best_integrator_crossover()
    # the gains file re-checked from its written sections gives the same margins
    again = check(r.to_dict(), [PIEZO])[0]
    assert again.gm_db == pytest.approx(m.gm_db, abs=1e-6)
    assert again.crossover_hz == pytest.approx(m.crossover_hz, rel=1e-9)


def test_gains_document_contract(piezo_result, tmp_path):
    path = save_gains(piezo_result, tmp_path / "gains.json")
    doc = json.loads(path.read_text())
    assert doc["schema"] == "optnano.gains/1" and doc["structure"] == "lag-lead"
    assert set(doc["parameters"]) == {"k", "z1", "z2", "p1", "p2"}
    assert doc["discrete"]["ts"] == TS and doc["discrete"]["method"] == "tustin"
    sos = np.array(doc["discrete"]["sos"])
    assert sos.shape[1] == 6 and np.allclose(sos[:, 3], 1.0)
    assert doc["margins"][0]["plant"] == "piezo"
    assert doc["constraints"] == {"gm_db": 10.0, "pm_deg": 45.0}
    assert doc["solver"]["status"] in ("solved", "acceptable", "max-iterations")
    # continuous num/den equal the zeros/poles/gain
    num, den = doc["continuous"]["num"], doc["continuous"]["den"]
    z = np.array([complex(*v) for v in doc["continuous"]["zeros"]])
    np.testing.assert_allclose(np.sort(np.roots(num).real), np.sort(z.real), rtol=1e-6)
    assert den[-1] == 0.0  # the integrator
    assert load_gains(path).structure == "lag-lead"


def test_multi_plant_every_constraint_on_every_plant():
    soft = mbk_from_resonance(600.0, 0.01, 1 / 0.9e5)
    r = tune([PIEZO, soft], "lag-lead", Constraints(gm_db=8, pm_deg=40), ts_s=TS)
    assert len(r.margins) == 2
    assert all(m.stable and m.meets(8.0, 40.0, None) for m in r.margins)
    assert r.objective_value == pytest.approx(min(m.crossover_hz for m in r.margins))


def test_integral_gain_objective():
    r = tune([PIEZO], "lag-lead", Constraints(gm_db=10, pm_deg=45), ts_s=TS,
             objective="max-integral-gain")
    assert r.objective_value == pytest.approx(r.controller.integral_gain(), rel=1e-12)
    assert r.margins[0].meets(10.0, 45.0, None)
    assert r.controller.n_integrators == 1


@pytest.mark.parametrize("structure", ["lead+lowpass", "lead-lag+notch+lowpass+peak@50"])
def test_integral_gain_objective_needs_an_integrator(structure: str) -> None:
    """A composition without an integrator block has no integral gain: said up front (found
    by a new user: 'no start converged' on one, the static gain reported as the integral gain
    on another)."""
    with pytest.raises(InputError, match="integrator"):
        tune([PIEZO], structure, Constraints(gm_db=10, pm_deg=45), ts_s=TS,
             objective="max-integral-gain")



def test_an_infeasible_design_bound_is_named() -> None:
    """The error names every bound asked for, not the margins alone (found by a new user:
    '--min-lf-gain 130@1' failed with 'no controller meets GM >= 6 dB, PM >= 40 deg')."""
    from optnano.tune.design import DesignBounds

    with pytest.raises(InfeasibleError) as exc:
        tune([PIEZO], "lag-lead", Constraints(gm_db=10, pm_deg=45), ts_s=TS,
             design=DesignBounds(min_lf_gain_db=400.0, min_lf_gain_hz=1.0))
    assert "|C| >= 400 dB at 1 Hz" in str(exc.value)

def test_infeasible_constraints_raise_with_best_margins():
    # loop gain >= 1 up to 2 kHz is impossible with 1.5 Ts = 300 us of delay (216 deg at 2 kHz)
    # and PM >= 45 deg.  (Ms <= 0.05 dB alone is not: a 0.5 Hz crossover meets it.)
    with pytest.raises(InfeasibleError) as exc:
        tune([PIEZO], "lag-lead", Constraints(gm_db=10, pm_deg=45, bandwidth_hz=2000.0), ts_s=TS,
             objective="min-noise")
    assert "best reached" in str(exc.value)
    assert exc.value.best and all("gm_db" in v and "stable" in v for v in exc.value.best.values())

"""A model is trusted only where it was fitted (issue 16 item 5): tune on a model with a fitted
band gain-stabilises the loop above it unless told to trust the model, and says which held.
The loop above the band is re-evaluated independently (python-control's ZOH discretisation,
scipy's section response), sharing no optnano code."""

from __future__ import annotations

import control
import numpy as np
import pytest
from scipy.signal import sosfreqz

from optnano.plants import Modal, Mode
from optnano.tune import Constraints, tune

TS = 1e-4
FN, ZETA, RES = 150.0, 0.03, 890.0
BAND = (1.0, 1200.0)


def loop_above_band_db(doc: dict) -> float:
    """max 20 log10 |L| from the band's top to Nyquist: the exact ZOH-sampled plant with one
    sample of computation delay, times the document's sections."""
    wn = 2 * np.pi * FN
    pd = control.c2d(control.tf([RES], [1.0, 2 * ZETA * wn, wn ** 2]), TS, "zoh")
    f = np.linspace(BAND[1], 0.5 / TS, 20000)
    z = np.exp(2j * np.pi * f * TS)
    num, den = (np.asarray(v).ravel() for v in control.tfdata(pd))
    p = np.polyval(num, z) / np.polyval(den, z) / z
    _, c = sosfreqz(np.asarray(doc["discrete"]["sos"]), worN=2 * np.pi * f * TS)
    return float(20 * np.log10(np.max(np.abs(c * p))))


@pytest.mark.slow
def test_tune_gain_stabilises_above_the_fitted_band_unless_trusted() -> None:
    plant = Modal(modes=[Mode(FN, ZETA, RES)])
    cons = Constraints(6.0, 45.0)
    banded = tune([plant], "pid", cons, ts_s=TS, plant_names=["m"], bands=[BAND]).to_dict()
    trusted = tune([plant], "pid", cons, ts_s=TS, plant_names=["m"], bands=[BAND],
                   trust_beyond_band=True).to_dict()
    assert banded["beyond_band"] == "gain-stabilised"
    assert banded["margins"][0]["beyond_band"] == "gain-stabilised"
    # |L| <= -GM above the band, on the independent loop (0.05 dB: the verifier's grid)
    assert loop_above_band_db(banded) <= -6.0 + 0.05
    # trusting the model lets the loop rise above -GM there, for a higher crossover
    assert trusted["beyond_band"] == "trusted" and loop_above_band_db(trusted) > -6.0
    assert trusted["margins"][0]["crossover_hz"] > banded["margins"][0]["crossover_hz"]
    # a model without a fitted band writes no beyond_band
    bare = tune([plant], "pid", cons, ts_s=TS, plant_names=["m"]).to_dict()
    assert "beyond_band" not in bare


def test_the_band_top_itself_is_not_above_the_band() -> None:
    """A loop at |L| = -GM + 0.001 dB exactly at the fitted band's top and falling above it is
    gain-stabilised above the band: the top is inside the band, where the search's own bound
    stops (before, the top alone made a zero-width region '250 to 250 Hz' that `tune --check`
    without data refused by 0.0005 dB)."""
    from optnano.linsys.controller import Controller
    from optnano.linsys.loop import LoopSpec, loop_response
    from optnano.tune.beyond import BeyondBand, beyond_band

    plant = Modal(modes=[Mode(FN, ZETA, RES)])
    top = 250.0
    loop = LoopSpec(None)
    unit = Controller(np.zeros(0, complex), np.array([-2 * np.pi * 20.0 + 0j]), 1.0)
    at_top = abs(loop_response(plant, np.array([2 * np.pi * top]), loop, controller=unit)[0])
    k = 10 ** ((-6.0 + 0.001) / 20) / at_top  # -5.999 dB at the top, falling above (mass line)
    ctrl = Controller(unit.zeros, unit.poles, k)
    r = beyond_band(plant, "m", (1.0, top), loop, 6.0, controller=ctrl)
    assert r.status is BeyondBand.GAIN_STABILISED, r
    assert r.peak_hz > top and r.peak_db < -6.0
    # the same loop 1 dB higher (above -GM past the top) is refused, its region above the top
    high = Controller(unit.zeros, unit.poles, k * 10 ** (1.0 / 20))
    r2 = beyond_band(plant, "m", (1.0, top), loop, 6.0, controller=high)
    assert r2.status is BeyondBand.NOT_MET
    assert r2.region_hz is not None and top < r2.region_hz[0] < r2.region_hz[1]

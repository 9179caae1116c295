"""The tuner's notes in words (optnano/tune/bound_text.py: result_notes), as ``optnano tune``
and ``optnano run`` print them."""

from __future__ import annotations

from optnano.plants import MBK
from optnano.tune import Constraints, tune
from optnano.tune.bound_text import result_notes


def test_weak_integral_action_is_said_when_no_bound_asks_for_it() -> None:
    """A max-rejection design on a voice-coil stage (m 0.5 kg, b 20 N s/m, k 2000 N/m, 10 kHz)
    put its integral corner at a few 1e-4 of the crossover. No default bound applies with
    that objective, and it left a 98 um steady error after a 100 um move with no word."""
    plant = MBK(m=0.5, b=20.0, k=2000.0)
    res = tune([plant], "integrator+lead+lowpass+peak@50[zeta_p=0.01..1]", Constraints(6.0, 40.0),
               ts_s=1e-4, objective="max-rejection@50")
    ratio = res.info.noise["design"]["integral_corner_ratio"]
    notes = result_notes(res)
    weak = [n for n in notes if n.startswith("the integral action is weak")]
    assert ratio < 0.05 and weak and "--integral-corner" in weak[0]

"""Margins are printed as distances from the critical point with the crossing and the side."""

from __future__ import annotations

import math

from optnano.linsys.margin_text import gm_text, margins_text, pm_text


def test_a_negative_phase_margin_reads_as_a_distance_beyond_minus_180():
    """The issue's case: 45.6 deg on the far side of -180 deg at a higher crossing."""
    m = {"plant": "y5", "gm_db": 13.09, "pm_deg": -45.63, "ms_db": 5.5, "crossover_hz": 54.3,
         "stable": True, "gain_crossings_hz": [54.3, 1210.0], "phase_margins_deg": [61.0, -45.63],
         "phase_crossings_hz": [150.0, 1400.0], "gain_margins_db": [13.09, -20.0]}
    text = margins_text(m)
    assert "PM 45.6 deg at 1.21 kHz (phase beyond -180 deg)" in text
    assert "GM 13.1 dB at 150 Hz (|L| below 1)" in text and text.endswith("stable")
    assert "-45" not in text  # no signed value a reader takes for a violated bound


def test_gain_above_one_at_a_phase_crossover_and_missing_crossings():
    m = {"gm_db": -6.0, "phase_crossings_hz": [10.0], "gain_margins_db": [-6.0]}
    assert gm_text(m) == "GM 6 dB at 10 Hz (|L| above 1: the gain may fall that much)"
    assert gm_text({"gm_db": math.inf}) == "GM inf (no phase crossover)"
    assert pm_text({"pm_deg": None}) == "PM inf (no gain crossover)"
    assert margins_text({"gm_db": None, "pm_deg": 30.0, "stable": False}).endswith("UNSTABLE")

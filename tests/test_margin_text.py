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


def test_on_measured_data_a_missing_crossing_is_none_inside_the_data():
    """On the data (11-250 Hz) no phase crossover is not an infinite gain margin: the loop
    above the data is untested there (a model's phase crossover at 284 Hz)."""
    m = {"gm_db": None, "pm_deg": 48.0, "on_data": True, "band_hz": [11.0, 250.0],
         "gain_crossings_hz": [140.7], "phase_margins_deg": [48.0]}
    assert gm_text(m) == "GM: no phase crossover on the data (11-250 Hz)"
    assert "inf" not in margins_text(m)
    assert pm_text({"pm_deg": None, "on_data": True, "band_hz": [10.0, 2500.0]}) == \
        "PM: no gain crossover on the data (10-2500 Hz)"


def test_a_margin_beyond_90_deg_says_its_phase_not_a_side():
    """A gain crossing whose phase leads (+14.5 deg) is 165.5 deg from -1 either way round:
    no 'beyond -180 deg' for it."""
    m = {"pm_deg": -165.5, "gain_crossings_hz": [325.7], "phase_margins_deg": [-165.5]}
    assert pm_text(m) == "PM 166 deg at 325.7 Hz (phase +14.5 deg)"
    assert pm_text({"pm_deg": 120.0}) == "PM 120 deg (phase -60 deg)"
    assert pm_text({"pm_deg": -90.0}).endswith("(phase beyond -180 deg)")

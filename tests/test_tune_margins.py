"""Margins at every crossing and stability, against python-control and closed forms."""

from __future__ import annotations

import control
import numpy as np
import pytest

from optnano.plants import TransferFunction, mbk_from_resonance
from optnano.tune import Controller, check
from optnano.linsys.margins import loop_margins, nyquist_stable

SEED_NUM = list(2.45e11 * np.array([1.0, 7672.0, 1.507e7]))
SEED_DEN = list(np.polymul(np.polymul([1, 6.82, 1.22e4], [1, 24.05, 7.12e3]), [1, 5491, 7.73e6]))


def _tf_loop(num, den):
    sys = control.tf(num, den)
    return sys, (lambda w: np.asarray(sys(1j * w)).ravel())


@pytest.mark.parametrize("k", [0.5, 2.0, 4.0])
def test_simple_loop_matches_python_control(k):
    # L = k / (s (s + 1)(s + 2)): one gain and one phase crossover; GM = 20 log10(6/k) exactly
    sys, L = _tf_loop([k], [1, 3, 2, 0])
    m = loop_margins(L, 1e-3, 1e3)
    gm, pm, _, wpc, wgc, _ = control.stability_margins(sys)
    assert m.gm_db == pytest.approx(20 * np.log10(6.0 / k), abs=1e-6)
    assert m.gm_db == pytest.approx(20 * np.log10(gm), abs=1e-6)
    assert m.pm_deg == pytest.approx(pm, abs=1e-6)
    assert m.phase_crossings_hz[0] * 2 * np.pi == pytest.approx(np.sqrt(2.0), rel=1e-9)
    assert m.crossover_hz * 2 * np.pi == pytest.approx(wgc, rel=1e-6)


def test_lightly_damped_loop_has_every_crossing():
    # integrator times a 1 kHz, zeta 0.02 axis: the resonance peak crosses 0 dB twice more
    pz = mbk_from_resonance(1000, 0.02, 1 / 1.2e5)
    c = Controller(np.zeros(0), np.array([0.0]), 2 * np.pi * 60 * 1.2e5)
    m = check(c, [pz])[0]
    assert len(m.gain_crossings_hz) == 3
    # brute force: sign changes of log|L| on a very dense grid agree with the refined crossings
    w = np.geomspace(1, 1e6, 400001)
    a = np.log(np.abs(c.freqresp_w(w) * pz.freqresp(w / (2 * np.pi))))
    brute = w[np.nonzero(np.diff(np.sign(a)))[0]] / (2 * np.pi)
    np.testing.assert_allclose(m.gain_crossings_hz, brute, rtol=1e-4)
    assert m.crossover_hz == pytest.approx(60.0 / (1 - (60.0 / 1000.0) ** 2), rel=1e-3)  # |P| rise below fn
    # worst phase margin is at a resonance crossing, not the first one
    assert abs(m.pm_deg) < abs(m.phase_margins_deg[0])


def test_seed_printed_loop_is_unstable():
    # the XY seed's printed C(s) eq. (6) on its printed P(s) eq. (5): GM about -58 dB, unstable
    plant = TransferFunction(num=SEED_NUM, den=SEED_DEN)
    c = Controller(np.array([-30.0, -71.0]), np.array([0.0, -1150.0, -2515.0]), 170.0)
    m = check(c, [plant])[0]
    sys = c.to_control() * control.tf(SEED_NUM, SEED_DEN)
    gm, pm, *_ = control.stability_margins(sys)
    assert m.gm_db == pytest.approx(20 * np.log10(gm), abs=1e-3)
    assert m.gm_db == pytest.approx(-58.4, abs=0.1)
    assert m.pm_deg == pytest.approx(pm, abs=1e-3)
    assert not m.stable
    assert np.max(control.feedback(sys, 1).poles().real) > 0


@pytest.mark.parametrize("k,stable", [(0.5, True), (5.9, True), (6.1, False), (30.0, False)])
def test_nyquist_count_agrees_with_poles(k, stable):
    w = np.geomspace(1e-4, 1e4, 40000)
    s = 1j * w
    assert nyquist_stable(k / (s * (s + 1) * (s + 2)), 1, 0) is stable
    assert bool(np.max(control.feedback(control.tf([k], [1, 3, 2, 0])).poles().real) < 0) is stable


def test_nyquist_count_open_loop_unstable():
    w = np.geomspace(1e-4, 1e4, 40000)
    s = 1j * w
    assert nyquist_stable(2.0 / (s - 1), 0, 1) is True
    assert nyquist_stable(0.5 / (s - 1), 0, 1) is False


def test_digital_check_counts_nyquist_crossing():
    # a digital loop is real at the Nyquist frequency; a phase crossover there is counted
    pz = mbk_from_resonance(1000, 0.02, 1 / 1.2e5)
    c = Controller(np.zeros(0), np.array([0.0]), 2 * np.pi * 20 * 1.2e5)
    m = check(c, [pz], ts_s=2e-4)[0]
    assert m.stable and m.stability_method == "closed-loop poles (z)"
    assert m.crossover_hz == pytest.approx(20.0, rel=0.02)
    assert all(f <= 2500.0 + 1e-9 for f in m.phase_crossings_hz)

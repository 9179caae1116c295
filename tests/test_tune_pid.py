"""PID with a derivative filter on a resonant piezo axis: verified, and at least as good as an
exhaustive search over its integrator-only sub-family (kp = kd = 0)."""

from __future__ import annotations

import control
import numpy as np
import pytest

from optnano.plants import mbk_from_resonance
from optnano.tune import Constraints, Controller, check, tune

TS = 1e-4
# the piezo seed's axis: 350 Hz, zeta 0.05, static gain 8.48e-6 m/V (k = 1.18e5 V/m)
AXIS = mbk_from_resonance(350.0, 0.05, 1 / 1.18e5)


@pytest.fixture(scope="module")
def pid_result():
    return tune([AXIS], "pid", Constraints(gm_db=6.0, pm_deg=45.0), ts_s=TS, plant_names=["axis"])


def _integrator_only_best() -> float:
    """Largest verified crossover (Hz) of C = ki / s meeting GM 6 dB, PM 45 deg (bisection)."""
    def margins(f_hz: float):
        c = Controller(np.zeros(0), np.array([0.0]), 2 * np.pi * f_hz * AXIS.k)
        return check(c, [AXIS], ts_s=TS)[0]

    lo, hi = 5.0, 40.0
    assert margins(lo).meets(6.0, 45.0, None) and not margins(hi).meets(6.0, 45.0, None)
    for _ in range(14):
        mid = np.sqrt(lo * hi)
        lo, hi = (mid, hi) if margins(mid).meets(6.0, 45.0, None) else (lo, mid)
    return margins(lo).crossover_hz


@pytest.mark.filterwarnings("ignore:stability_margins:UserWarning")
def test_pid_on_resonant_axis_verified(pid_result):
    r = pid_result
    m = r.margins[0]
    assert m.stable and m.meets(6.0, 45.0, None)
    assert set(r.parameters) == {"kp", "ki", "kd", "wd"} and min(r.parameters.values()) > 0
    # the written controller is the PID: kp + ki/s + kd s/(1 + s/wd) at a few frequencies
    g = r.parameters
    w = 2 * np.pi * np.array([1.0, 30.0, 350.0, 3000.0])
    s = 1j * w
    np.testing.assert_allclose(r.controller.freqresp_w(w),
                               g["kp"] + g["ki"] / s + g["kd"] * s / (1 + s / g["wd"]), rtol=1e-9)
    # independent route: python-control's c2d of the plant (ZOH) with one sample of delay, the
    # written sections as the controller; closed-loop poles from control.feedback
    plant = control.tf([1.0], [AXIS.m, AXIS.b, AXIS.k])
    pd = control.c2d(plant, TS, "zoh") * control.tf([1], [1, 0], TS)
    cd = control.tf(*_sos_tf(r.discrete.sos), TS)
    loop = cd * pd
    assert np.max(np.abs(control.feedback(loop, 1).poles())) < 1.0
    gms, pms, _, w180, wgcs, _ = control.stability_margins(loop, returnall=True)
    # python-control finds the crossings as roots of polynomials in z; with a zero pair that
    # almost cancels the mode it can return roots where the loop is nowhere near the negative
    # real axis or the unit circle, so each crossing it returns is checked on its own loop
    def at(w: float) -> complex:
        return complex(loop(np.exp(1j * w * TS)))

    on_axis = [abs(np.angle(at(w))) > np.pi - 1e-3 for w in w180]
    on_circle = [abs(abs(at(w)) - 1.0) < 1e-6 for w in wgcs]
    assert any(on_axis) and any(on_circle)
    gm = min(np.asarray(gms)[on_axis], key=lambda g: abs(np.log(g)))
    assert abs(20 * np.log10(gm)) >= 6.0 - 1e-3
    assert min(np.asarray(pms)[on_circle]) >= 45.0 - 1e-3
    assert min(np.asarray(wgcs)[on_circle]) / (2 * np.pi) == pytest.approx(m.crossover_hz, rel=1e-3)


def test_pid_at_least_the_exhaustive_integrator(pid_result):
    best = _integrator_only_best()
    assert best == pytest.approx(18.1, abs=0.5)  # the resonance peak (GM) limits it
    assert pid_result.objective_value >= 0.995 * best


def _sos_tf(sos: np.ndarray) -> tuple[list[float], list[float]]:
    num, den = np.array([1.0]), np.array([1.0])
    for row in np.asarray(sos):
        num, den = np.polymul(num, row[:3]), np.polymul(den, row[3:])
    return list(num), list(den)

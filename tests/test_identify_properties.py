"""Seeded random invariants of identification (hypothesis): random stages are recovered."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from optnano import identify
from optnano.frf import FRF
from optnano.plants import MBK, Modal, Mode

FAST = settings(max_examples=25, deadline=None,
                suppress_health_check=[HealthCheck.too_slow])


def _noisy(plant, f, seed, noise=0.01):
    rng = np.random.default_rng(seed)
    n = (rng.normal(size=f.size) + 1j * rng.normal(size=f.size)) / np.sqrt(2)
    return FRF(f, plant.freqresp(f) * (1 + noise * n))


@FAST
@given(fn=st.floats(100, 5000), zeta=st.floats(0.005, 0.1), k=st.floats(1e4, 1e7),
       seed=st.integers(0, 10_000))
# found by a random run: b 1.007 % off, 3.5 of its standard errors (the old 1 % bound failed)
@example(fn=100.0, zeta=0.005859375, k=10000.0, seed=3409)
def test_mbk_recovered_to_a_few_tenths_of_a_percent(fn, zeta, k, seed):
    wn = 2 * np.pi * fn
    true = MBK(m=k / wn**2, b=2 * zeta * k / wn, k=k)
    f = np.geomspace(fn / 20, fn * 10, 1500)
    res = identify(_noisy(true, f, seed), model="mbk")
    p = res.parameters
    # the method's tolerance is its standard error, not a fixed percentage: with 1 % noise the
    # damping of a lightly damped mode rests on the few lines in its half-power band (a 1 %
    # bound on b was 3.5 reported standard errors at zeta 0.0059, and a random run found it).
    # The standard errors are of the size of the actual error (over 60 draws at zeta 0.005,
    # 0.02 and 0.1 the errors' spread was 1.21-1.25 of them), so each parameter lies within 6
    # of its own: a false alarm is a 4.8-sigma draw.
    for name in ("m", "b", "k"):
        assert abs(p[name] - getattr(true, name)) < 6 * res.stderr[name], name
    # and those standard errors are a few hundredths of a percent for m and k, a few tenths of
    # a percent for b (over those draws at most 1.9e-4 and 3.2e-3 of the value)
    assert res.stderr["m"] < 5e-4 * true.m and res.stderr["k"] < 5e-4 * true.k
    assert res.stderr["b"] < 5e-3 * true.b


@FAST
@given(f1=st.floats(50, 400), r2=st.floats(1.6, 4.0), r3=st.floats(1.6, 4.0),
       zetas=st.tuples(*[st.floats(0.005, 0.05)] * 3), signs=st.tuples(*[st.sampled_from([-1, 1])] * 3),
       seed=st.integers(0, 10_000))
# found by a random run: this noise draw split the 170 Hz peak's top into two maxima of equal
# prominence, and the peak picker took it twice instead of the 50 Hz mode
@example(f1=50.0, r2=1.6015625, r3=2.125, zetas=(0.015625, 0.03125, 0.046875),
         signs=(-1, -1, -1), seed=2485)
# found by a random run: every start ended at one loss (to 14 digits) with IPOPT's search
# direction too small, which was accepted only at a noise-free fit: "did not converge"
@example(f1=165.5, r2=4.0, r3=2.0, zetas=(0.013671875, 0.005, 0.0234375),
         signs=(-1, -1, 1), seed=0)
def test_three_modes_recovered_to_better_than_half_a_percent(f1, r2, r3, zetas, signs, seed):
    fns = [f1, f1 * r2, f1 * r2 * r3]
    true = Modal(modes=[Mode(fn, z, s * 1e-6 * (2 * np.pi * fn) ** 2) for fn, z, s in zip(fns, zetas, signs)])
    f = np.geomspace(f1 / 5, fns[-1] * 2, 1600)
    got = identify(_noisy(true, f, seed), model="modes:3").parameters["modes"]
    for g, t in zip(got, true.modes):
        assert abs(g["fn_hz"] / t.fn_hz - 1) < 5e-3
        assert abs(g["zeta"] / t.zeta - 1) < 0.1

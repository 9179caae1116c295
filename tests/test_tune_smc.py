"""The sliding-mode controller: exact map between its linear equivalent and its named gains,
and a tune on the piezo seed's axis (nominal + 8 corners of the bound box) that verifies."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from optnano.errors import ModelError
from optnano.plants import mbk_from_resonance
from optnano.tune import Constraints, SmcSpec, check, tune
from optnano.tune.structures.smc import SMC

AXIS = mbk_from_resonance(350.0, 0.05, 1 / 1.18e5)
SPEC = SmcSpec(m_hat=AXIS.m, b_hat=AXIS.b, k_hat=AXIS.k, dm=0.2, db=0.5, dk=0.1, x_max_m=20e-6,
               e_ss_target_m=8e-9)


@settings(max_examples=60, deadline=None)
@given(lam=st.floats(1.0, 1e3), kp=st.floats(1e3, 1e8), kv=st.floats(1.0, 1e4),
       kphi=st.floats(1e-2, 1e3), wf=st.floats(1e3, 3e4))
def test_named_gains_round_trip(lam, kp, kv, kphi, wf):
    """C(s) from (lambda, kp, kv, k_phi, wf) by eqs. 4-6, then back: the same C(s)."""
    s = SMC(SPEC)
    n2, n1, n0, d1, d0 = s._coeffs([lam, kp, kv, kphi, wf])
    if not (n2 > 0 and n1 > 0 and n0 > 0):
        return  # not of the tuned form (its zeros would not be a positive pair)
    wz = np.sqrt(n0 / n2)
    x = [n2, wz, n1 / (2 * n2 * wz), lam, wf]
    gains = s.smc_gains(x)
    again = s._coeffs(gains)
    np.testing.assert_allclose(again[:3], [n2, n1, n0], rtol=1e-6)
    assert gains[0] == lam and gains[4] == wf and min(gains) > 0


def test_unmappable_controller_is_rejected():
    s = SMC(SPEC)
    # a gain far below what cancels the -k^ and b^ terms leaves no positive kv
    with pytest.raises(ModelError, match="sliding-mode gains"):
        s.smc_gains([1e-6, 10.0, 0.5, 1.0, 1e4])


def test_smc_tune_verifies_on_every_corner():
    # two starts (not six): what is asserted holds for the answer of either
    r = tune([AXIS], "smc", Constraints(gm_db=6.0, pm_deg=45.0, ms_db=6.0), ts_s=1e-4, smc=SPEC,
             plant_names=["axis"], n_starts=2)
    assert len(r.margins) == 9
    assert all(m.stable and m.meets(6.0, 45.0, 6.0) for m in r.margins)
    g = r.parameters
    # eq. 7: the boundary-layer error bound meets the target
    assert g["e_ss_bound_m"] <= 8e-9 * (1 + 1e-9)
    assert g["e_ss_bound_m"] == pytest.approx(g["lambda"] * g["phi"] / g["kp"], rel=1e-12)
    # the named gains give back the controller that was verified
    n2, n1, n0, d1, d0 = SMC(SPEC)._coeffs([g["lambda"], g["kp"], g["kv"], g["k_phi"], g["wf"]])
    num, den = r.controller.num_den()
    np.testing.assert_allclose(num, [n2, n1, n0], rtol=1e-6)
    np.testing.assert_allclose(den, [1.0, d1, d0], rtol=1e-9)
    # re-checked from the written gains document (its discrete sections) on the corners
    again = check(r.to_dict(), [p for p in _corners()], ts_s=1e-4)
    assert all(m.stable and m.meets(6.0, 45.0, 6.0) for m in again)
    assert r.objective_value > 150.0  # Hz: well above the integrator-only design


def _corners():
    from optnano.tune.structures.smc import smc_plants

    return [p for _, p in smc_plants(SPEC)]

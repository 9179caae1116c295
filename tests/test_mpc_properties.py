"""Property: whatever the weights, bounds and references, no MPC command leaves its bounds."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from optnano.mpc import MpcController, MpcSettings, design_mpc, load_coupled_plant
from optnano.mpc.closed_loop import run_python

PLANT = load_coupled_plant("piezo_2dof")


@settings(max_examples=8, deadline=None)
@given(horizon=st.integers(3, 15), umax=st.floats(0.2, 5.0), dumax=st.floats(0.005, 1.0),
       rd=st.floats(1e-4, 1.0), amp=st.floats(1e-7, 6e-5), freq=st.floats(1.0, 200.0),
       d=st.floats(-0.3, 0.3), disturbance=st.sampled_from(["input", "output"]))
def test_no_command_leaves_its_bounds(horizon, umax, dumax, rd, amp, freq, d, disturbance):
    design = design_mpc(PLANT, MpcSettings(horizon=horizon, umin=-umax, umax=umax, dumax=dumax,
                                           rd=rd, disturbance=disturbance))
    T = 300
    t = np.arange(T + horizon + 1) * 1e-4
    R = np.stack([amp * np.sign(np.sin(2 * np.pi * freq * t)), amp * np.cos(2 * np.pi * freq * t)], 1)
    ctrl = MpcController(design)
    run = run_python(ctrl, design.model, R, np.array([d, -d]), T)
    assert np.all(np.isfinite(run.u))
    assert np.all(run.u >= -umax) and np.all(run.u <= umax)
    du = np.abs(np.diff(np.vstack([np.zeros((1, 2)), run.u]), axis=0))
    assert np.all(du <= dumax * (1 + 1e-14))
    assert ctrl.stats.held == 0 and ctrl.stats.inexact == 0

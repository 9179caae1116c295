"""The Python slot's compiled shortcut stretches (:mod:`optnano.simulate.kernel_slot`) give the
loop of the controller's own Python step: the same positions, commands and QP counts.

The reference is the same controller with ``compiled_stretches=False`` (so the slot calls its
Python ``step`` on every sample, the shortcut's product there by NumPy).  The stage
is the piezo seed's with every effect on (hysteresis, creep, converters, noise), on a move that
stays inside every bound and on one whose slew and box bounds bind (so the loop goes back and
forth between the compiled stretches and the solver's Python path).
"""

from __future__ import annotations

import numpy as np
import pytest

from optnano.mpc import MpcController, MpcSettings, design_mpc
from optnano.problem import default_problem
from optnano.simulate import simulate
from optnano.trajectory.reference import Reference

TS = 1e-4


def _reference(kind: str, n: int = 3000) -> Reference:
    t = np.arange(n) * TS
    pos = np.zeros((n, 2))
    if kind == "inside":  # a 2 um circle at 20 Hz, entered smoothly: no bound comes near
        s = np.minimum(t / 0.02, 1.0) ** 2
        pos[:, 0] = 2e-6 * s * np.sin(2 * np.pi * 20 * t)
        pos[:, 1] = 2e-6 * s * (1 - np.cos(2 * np.pi * 20 * t))
    else:  # steps of 12 um and back: the slew bound binds on every edge
        pos[(t >= 0.02) & (t < 0.12), 0] = 12e-6
        pos[t >= 0.05, 1] = -5e-6
        pos[t >= 0.2, 1] = 0.0
    vel = np.gradient(pos, TS, axis=0)
    return Reference(t=t, pos=pos, vel=vel, acc=np.gradient(vel, TS, axis=0), ts_s=TS, axes=("x", "y"),
                     source=kind)


@pytest.fixture(scope="module")
def setup():
    problem = default_problem()
    design = design_mpc(problem.system().system(), MpcSettings(horizon=12, umin=-10.0,
                                                                umax=10.0, dumax=0.5, ts_s=TS))
    return problem, design


@pytest.mark.parametrize("kind", ["inside", "binding"])
def test_compiled_stretches_equal_the_python_step(setup, kind):
    problem, design = setup
    ref = _reference(kind)
    fast, plain = MpcController(design), MpcController(design, compiled_stretches=False)
    assert plain.shortcut_view() is None and fast.shortcut_view() is not None
    a = simulate(problem, fast, ref)
    b = simulate(problem, plain, ref)
    for name in ("y_x", "y_y", "ym_x", "ym_y"):  # m: to rounding of the stage's own numbers
        scale = np.max(np.abs(b.columns[name]))
        assert np.max(np.abs(a.columns[name] - b.columns[name])) <= 1e-9 * scale, name
    for name in ("u_x", "u_y"):  # V, as the shortcut's own tests compare its commands
        assert np.max(np.abs(a.columns[name] - b.columns[name])) < 1e-9, name
    sa, sb = fast.stats.to_dict(), plain.stats.to_dict()
    assert sa == sb
    n = ref.t.size
    assert sa["steps"] == n and sa["held"] == 0
    if kind == "inside":
        assert sa["unconstrained"] == n  # every sample in compiled stretches
    else:  # both paths, switching between them several times
        assert 100 < sa["unconstrained"] < n - 20
        assert sa["max_iterations"] >= 1
    assert a.metrics["controller_time_us"]["median"] > 0

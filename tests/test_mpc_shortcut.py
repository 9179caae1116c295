"""The MPC's shortcut (the unconstrained optimum applied when it meets every bound) gives the
QP's solution, and it is taken exactly when no bound would bind.

Two references: the plain solver path (the same design, ``shortcut=False``: DAQP on every step),
step by step in one closed loop, and the QP of a step solved independently by cvxpy/Clarabel.
The decision is checked against the unconstrained optimum computed here with numpy.
"""

from __future__ import annotations

import cvxpy as cp
import numpy as np
import pytest

from optnano.mpc import MpcController, MpcSettings, QpStatus, design_mpc, load_coupled_plant

PLANT = load_coupled_plant("piezo_2dof")
N = 12


class Recording:
    """A backend that records every QP it is given (then solves it with the real one)."""

    def __init__(self, backend):
        self.backend, self.name, self.qps = backend, backend.name, []

    def solve(self, q, lo, hi):
        self.qps.append((q.copy(), lo.copy(), hi.copy()))
        return self.backend.solve(q, lo, hi)

    def settings_dict(self):
        return self.backend.settings_dict()

    def clear_warm_start(self):
        self.backend.clear_warm_start()


def _refs(T, kind):
    t = np.arange(T + N + 1) * 1e-4
    if kind == "inside":  # a slow 1 um circle from rest at 0: no bound comes near
        w = 2 * np.pi * 5 * t
        return np.stack([1e-6 * np.sin(w), 1e-6 * (1 - np.cos(w))], 1)
    R = np.zeros((t.size, 2))  # steps of 15 um and back: the slew and the box bounds bind
    R[(t >= 0.002) & (t < 0.012), 0] = 15e-6
    R[t >= 0.005, 1] = -6e-6
    return R


def _lockstep(design, R, T, d):
    """Both controllers fed the same measurements (from the plain one's exact loop); per step
    the two commands, whether the shortcut was taken, and the plain controller's QP."""
    fast, plain = MpcController(design), MpcController(design, shortcut=False)
    plain.backend = rec = Recording(plain.backend)
    plant = design.model
    xi = np.zeros(plant.A.shape[0])
    fast.reset()
    plain.reset()
    out = []
    for k in range(T):
        y = plant.C @ xi
        before = fast.stats.unconstrained
        u_fast, u_plain = fast.step(y, R[k + 1:k + 1 + N]), plain.step(y, R[k + 1:k + 1 + N])
        out.append((u_fast.copy(), u_plain.copy(), fast.stats.unconstrained > before))
        xi = plant.A @ xi + plant.B @ (u_plain + d)
    return fast, plain, rec.qps, out


def _unconstrained_slack(form, q, lo, hi):
    """How far inside its bounds the QP's unconstrained optimum lies (< 0: outside), as a
    fraction of each row's half-width, computed independently of the controller."""
    v = np.linalg.solve(form.P, -q)
    a = form.A @ v
    half = 0.5 * (hi - lo)
    return float(np.min(np.minimum(hi - a, a - lo) / half))


def _clarabel_first_move(form, q, lo, hi):
    v = cp.Variable(q.size)
    P = 0.5 * (form.P + form.P.T)
    cp.Problem(cp.Minimize(0.5 * cp.quad_form(v, cp.psd_wrap(P)) + q @ v),
               [form.A @ v >= lo, form.A @ v <= hi]).solve(
        solver=cp.CLARABEL, tol_gap_abs=1e-12, tol_gap_rel=1e-12, tol_feas=1e-12)
    return form.u_scale * v.value[form.first]


VARIANTS = {"default": {}, "delay 2, r, output disturbance": {
    "compute_delay": 2.0, "r": 1e-3, "disturbance": "output"}, "no delay": {"compute_delay": 0.0}}


@pytest.mark.parametrize("variant", list(VARIANTS))
@pytest.mark.parametrize("kind", ["inside", "binding"])
def test_shortcut_gives_the_qp_solution_and_switches_when_a_bound_binds(kind, variant):
    design = design_mpc(PLANT, MpcSettings(horizon=N, umin=-3.0, umax=3.0, dumax=0.2,
                                           **VARIANTS[variant]))
    T = 200
    d = np.zeros(2) if kind == "inside" else np.array([0.1, -0.1])  # V, at the input
    fast, plain, qps, out = _lockstep(design, _refs(T, kind), T, d)
    taken = np.array([o[2] for o in out])
    du = np.array([np.max(np.abs(o[0] - o[1])) for o in out])
    # DAQP solves an inactive QP by a Cholesky solve, the shortcut by a composed product: the
    # same numbers to rounding (1e-12 V on commands of ~1 V); where the solver ran, the same
    # solver on the same vectors
    assert np.max(du) < 1e-9, kind
    assert np.max(np.abs(fast.estimate()["x"] - plain.estimate()["x"])) <= 1e-9 * np.max(
        np.abs(plain.estimate()["x"]))
    slack = np.array([_unconstrained_slack(plain.form, *qp) for qp in qps])
    feasible = slack > 0
    clear = np.abs(slack) > 1e-7  # the decision is exact except within the margin (1e-9)
    assert not np.any(taken & ~feasible & clear)  # never when a bound would bind
    # taken whenever feasible, except right after a step whose QP had an active bound (that
    # step goes to the solver first)
    after_free = np.concatenate([[True], feasible[:-1]]) & np.concatenate([[True], clear[:-1]])
    assert np.array_equal(taken[clear & after_free], feasible[clear & after_free])
    s = fast.stats
    assert s.steps == T and s.unconstrained == int(taken.sum())
    assert s.statuses[QpStatus.SOLVED] == T and s.held == 0 and s.inexact == 0
    if kind == "inside":
        assert s.unconstrained == T and s.max_iterations == 0  # the solver never ran
    else:
        assert 20 < s.unconstrained < T - 20  # both paths, and switching between them
        assert np.sum(taken[1:] != taken[:-1]) >= 4
        assert plain.stats.max_iterations > 1
    # the QP of sample steps on either side, solved by Clarabel: the applied command
    for k in list(np.flatnonzero(taken)[::40]) + list(np.flatnonzero(~taken)[::15]):
        ref = _clarabel_first_move(plain.form, *qps[k])
        assert np.max(np.abs(out[k][0] - ref)) < 1e-6, (kind, k, bool(taken[k]))


def test_shortcut_commands_stay_inside_the_bounds():
    design = design_mpc(PLANT, MpcSettings(horizon=N, umin=-3.0, umax=3.0, dumax=0.2))
    T = 200
    _, _, _, out = _lockstep(design, _refs(T, "binding"), T, np.zeros(2))
    u = np.array([o[0] for o in out])
    assert np.all(np.abs(u) <= 3.0)
    assert np.all(np.abs(np.diff(np.vstack([np.zeros((1, 2)), u]), axis=0)) <= 0.2 * (1 + 1e-14))


def test_only_exact_solvers_take_the_shortcut():
    for solver, expected in (("daqp", True), ("osqp", False), ("osqp-condensed", False)):
        design = design_mpc(PLANT, MpcSettings(horizon=N, solver=solver))
        ctrl = MpcController(design)
        ctrl.step(np.zeros(2), np.full((N, 2), 1e-9))
        assert (ctrl.stats.unconstrained == 1) is expected, solver


def test_without_bounds_every_step_takes_it_and_a_nan_measurement_is_held():
    design = design_mpc(PLANT, MpcSettings(horizon=N, umin=-np.inf, umax=np.inf))
    T = 100
    fast, plain, _, out = _lockstep(design, _refs(T, "binding"), T, np.zeros(2))
    assert fast.stats.unconstrained == T
    assert max(np.max(np.abs(a - b)) for a, b, _ in out) < 1e-9 * max(np.max(np.abs(b)) for _, b, _ in out)
    bounded = MpcController(design_mpc(PLANT, MpcSettings(horizon=N, dumax=0.2)))
    for ctrl in (fast, bounded):  # a NaN reaches the solver's path, which holds the command
        u1 = ctrl.step(np.zeros(2), np.zeros((N, 2))).copy()
        u2 = ctrl.step(np.array([np.nan, 0.0]), np.zeros((N, 2)))
        assert np.array_equal(u1, u2) and ctrl.stats.held == 1

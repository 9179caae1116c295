"""Benchmark: optnano's MPC step against a plain sparse OSQP MPC and cvxpy; tracking against
per-axis lag-lead loops tuned by optnano; the exported C step.  One run, tables.

The stage is the piezo seed's coupled 2-DOF stage (problems/piezo_2dof.yaml) at 10 kHz with one
sample of computation delay; 2 axes, horizon 20.  Every controller runs in the same exact
discrete closed loop (the sampled plant is exact at the sample instants), on the same
references; the times are per step, measured in that loop.

* plain OSQP: the OSQP documentation's MPC example for this plant (states and inputs as
  variables, the measured state as the initial condition, the reference in q), OSQP's defaults
  plus warm starting: update(q, l, u) and solve() each step, nothing else.
* cvxpy: the same QP written with cvxpy Parameters, re-solved each step (OSQP through cvxpy).
* optnano mpc: ``MpcController.step`` (observer update, QP, clipping, bookkeeping) with each
  backend; daqp is the default (with the shortcut: the QP's unconstrained optimum applied when
  it meets every bound, DAQP otherwise; and without it, DAQP on every step), gi the whole step
  compiled by numba (the exported C's algorithm).
* C: the exported sources compiled with ``cc -O2``, the same loop closed in C
  (``clock_gettime`` around each step).
* tracking: ``optnano.simulate`` on the problem's stage (hysteresis, creep, amplifier range,
  D/A and A/D quantisation, sensor noise, the eq. (10) coupling) and on the ideal linear plant,
  the MPC in the simulator's controller slot against per-axis lag-lead loops from
  ``optnano.tune`` (structure lag-lead, GM >= 6 dB, PM >= 45 deg, Ms <= 6 dB, the problem's tune
  constraints) on each axis's own SISO model at the same Ts.

    python bench/mpc.py
"""

from __future__ import annotations

import time
import warnings

import numpy as np

from optnano.mpc import MpcController, MpcSettings, design_mpc, load_coupled_plant
from optnano.mpc.closed_loop import preview, run_c, run_python
from optnano.mpc.export_c import render_c
from optnano.problem import load_problem
from optnano.trajectory import TrajectoryKind, circle, oscillation, sample

warnings.filterwarnings("ignore")
TS, N = 1e-4, 20
BOUNDS = {"umin": -9.9, "umax": 9.9, "dumax": 0.5}


def plain_osqp(model, q_w=1e12, r_w=1e-2):
    """The OSQP docs' MPC example for this plant: returns step(x0, R) -> u."""
    import osqp
    import scipy.sparse as sp

    A, B, C = model.A, model.B, model.C
    nx, nu = B.shape
    Q = sp.csc_matrix(C.T @ (q_w * np.eye(2)) @ C)
    P = sp.block_diag([sp.kron(sp.eye(N + 1), Q), sp.kron(sp.eye(N), r_w * sp.eye(nu))], format="csc")
    Ax = sp.kron(sp.eye(N + 1), -sp.eye(nx)) + sp.kron(sp.eye(N + 1, k=-1), sp.csc_matrix(A))
    Bu = sp.kron(sp.vstack([sp.csc_matrix((1, N)), sp.eye(N)]), sp.csc_matrix(B))
    Aeq = sp.hstack([Ax, Bu])
    Aineq = sp.hstack([sp.csc_matrix((N * nu, (N + 1) * nx)), sp.eye(N * nu)])
    Acon = sp.vstack([Aeq, Aineq], format="csc")
    l = np.concatenate([np.zeros((N + 1) * nx), np.full(N * nu, BOUNDS["umin"])])
    u = np.concatenate([np.zeros((N + 1) * nx), np.full(N * nu, BOUNDS["umax"])])
    CQ = C.T @ (q_w * np.eye(2))
    q = np.zeros(P.shape[0])
    prob = osqp.OSQP()
    prob.setup(P, q, Acon, l, u, warm_starting=True, verbose=False)

    def step(x0, R):
        l[:nx], u[:nx] = -x0, -x0
        q[nx:(N + 1) * nx] = -(R @ CQ.T).ravel()
        prob.update(q=q, l=l, u=u)
        res = prob.solve()
        return res.x[(N + 1) * nx:(N + 1) * nx + nu]
    return step


def cvxpy_mpc(model, q_w=1e12, r_w=1e-2):
    import cvxpy as cp

    A, B, C = model.A, model.B, model.C
    nx, nu = B.shape
    x0, R = cp.Parameter(nx), cp.Parameter((N, 2))
    X, U = cp.Variable((N + 1, nx)), cp.Variable((N, nu))
    cost, cons = 0, [X[0] == x0]
    for i in range(N):
        cons += [X[i + 1] == A @ X[i] + B @ U[i], U[i] >= BOUNDS["umin"], U[i] <= BOUNDS["umax"]]
        cost += q_w * cp.sum_squares(C @ X[i + 1] - R[i]) + r_w * cp.sum_squares(U[i])
    prob = cp.Problem(cp.Minimize(cost), cons)

    def step(x0v, Rv):
        x0.value, R.value = x0v, Rv
        prob.solve(solver=cp.OSQP, warm_start=True)
        return U.value[0]
    return step


def run_state_feedback(step, model, refs, samples):
    """Close the loop of a full-state MPC (no observer) on the exact model; per-step times."""
    xi, times = np.zeros(model.A.shape[0]), np.zeros(samples)
    for k in range(samples):
        r = preview(refs, k, N)
        t0 = time.perf_counter()
        u = step(xi, r)
        times[k] = time.perf_counter() - t0
        xi = model.A @ xi + model.B @ u
    return times


def lag_lead_sections():
    from optnano.tune import Constraints, tune

    problem = load_problem("piezo_2dof")
    out = []
    for plant in problem.plants():  # x axis, then y axis (SISO, uncoupled models)
        res = tune([plant], structure="lag-lead", ts_s=TS,
                   constraints=Constraints(gm_db=6.0, pm_deg=45.0, ms_db=6.0))
        doc = res.to_dict()
        out.append((doc, doc["margins"][0]))
    return out


def timing_reference():
    """A 50 Hz circle of 5 um from rest at the origin (centre (-5 um, 0)), at TS."""
    c = sample(circle(5e-6, 50.0, 6, centre_m=(-5e-6, 0.0)), TS, TrajectoryKind.CIRCLE)
    return c.pos[:, :2]


def pct(a, p):
    return float(np.percentile(a, p)) * 1e6


def main():
    plant = load_coupled_plant("piezo_2dof")
    designs = {s: design_mpc(plant, MpcSettings(ts_s=TS, horizon=N, solver=s, **BOUNDS))
               for s in ("daqp", "gi", "osqp", "osqp-condensed")}
    d0 = designs["daqp"]
    model = d0.model
    R = timing_reference()
    T = min(2000, R.shape[0])
    rows = []
    t_plain = run_state_feedback(plain_osqp(model), model, R, T)
    rows.append(("plain sparse OSQP MPC (docs example, state known)", t_plain))
    t_cvx = run_state_feedback(cvxpy_mpc(model), model, R, 300)
    rows.append(("cvxpy equivalent (OSQP via cvxpy, 300 steps)", t_cvx))
    for s, dz in designs.items():
        run = run_python(MpcController(dz), model, R, None, T)
        rows.append((f"optnano mpc step, {s}" + (" (default)" if s == "daqp" else ""), run.step_s))
        if s == "daqp":  # the path before the shortcut: the solver on every step
            run = run_python(MpcController(dz, shortcut=False), model, R, None, T)
            rows.append(("optnano mpc step, daqp on every step (no shortcut)", run.step_s))
    crun = run_c(render_c(d0, "bench_mpc"), "bench_mpc", model, R, None, T)
    rows.append(("optnano mpc exported C step (cc -O2)", crun.step_s))
    base = np.median(t_plain)
    print(f"MPC step, 2 axes x horizon {N}, Ts {TS:g} s, {T} steps of a 50 Hz circle (one run)\n")
    print(f"{'controller':58s} {'median us':>10s} {'p99 us':>9s} {'vs plain OSQP':>14s}")
    for name, t in rows:
        print(f"{name:58s} {pct(t, 50):10.2f} {pct(t, 99):9.2f} {np.median(t) / base:13.3f}x")
    steps = dict(rows)
    for s in ("daqp", "gi"):
        py = steps[f"optnano mpc step, {s}" + (" (default)" if s == "daqp" else "")]
        print(f"\nC step / Python step ({s}): {np.median(crun.step_s) / np.median(py):.3f}", end="")
    print()
    print(f"C commands vs Python commands, max |du|: "
          f"{np.max(np.abs(crun.u - run_python(MpcController(d0), model, R, None, T).u)):.3g} V")

    saturated(designs, model)
    print("\nTracking in optnano.simulate (the same loop for both): MPC (daqp) vs per-axis "
          "lag-lead tuned by optnano")
    sections = lag_lead_sections()
    for a, (doc, mg) in zip("xy", sections):
        print(f"  lag-lead {a}: {len(doc['discrete']['sos'])} sections, GM {mg['gm_db']:.2f} dB, "
              f"PM {mg['pm_deg']:.1f} deg, Ms {mg['ms_db']:.2f} dB, crossover "
              f"{mg['crossover_hz']:.1f} Hz")
    tracking(d0, sections)


def saturated(designs, model, T=3000):
    """Step times when the bounds bind: 90 um steps (the box: 90 um needs 10.6 V > 9.9 V) and
    the slew bound during every transition."""
    t = np.arange(T + N + 1) * TS
    R = np.zeros((T + N + 1, 2))
    R[t > 0.01, 0], R[t > 0.1, 1], R[t > 0.2, 0] = 90e-6, -90e-6, -30e-6
    print(f"\nSaturated: 90 um steps, box and slew bounds active ({T} steps)\n")
    print(f"{'controller':58s} {'median us':>10s} {'p99 us':>9s} {'max iters':>10s}")
    for s, shortcut in (("daqp", True), ("daqp", False), ("gi", True), ("osqp-condensed", True)):
        ctrl = MpcController(designs[s], shortcut=shortcut)
        run = run_python(ctrl, model, R, None, T)
        name = f"optnano mpc step, {s}" + ("" if shortcut else " on every step (no shortcut)")
        print(f"{name:58s} {pct(run.step_s, 50):10.2f} {pct(run.step_s, 99):9.2f} "
              f"{ctrl.stats.max_iterations:10d}")
    crun = run_c(render_c(designs["daqp"], "bench_sat"), "bench_sat", model, R, None, T)
    print(f"{'optnano mpc exported C step (cc -O2)':58s} {pct(crun.step_s, 50):10.2f} "
          f"{pct(crun.step_s, 99):9.2f}")


class Recorder:
    """The MPC in the simulator's controller slot, keeping every command it returns."""

    def __init__(self, ctrl):
        self.ctrl, self.design, self.horizon, self.ts_s = ctrl, ctrl.design, ctrl.horizon, ctrl.ts_s
        self.u = []

    def reset(self):
        self.ctrl.reset()
        self.u = []

    def step(self, y, r_preview):
        u = self.ctrl.step(y, r_preview)
        self.u.append(u.copy())
        return u


def violations(U, b):
    du = np.abs(np.diff(np.vstack([np.zeros((1, U.shape[1])), U]), axis=0))
    return int(np.sum((U < b.umin) | (U > b.umax)) + np.sum(du > b.dumax * (1 + 1e-14)))


def tracking(design, sections):
    from optnano.simulate import simulate

    problem = load_problem("piezo_2dof")
    gains = {"x": sections[0][0], "y": sections[1][0]}
    c = sample(circle(5e-6, 50.0, 6), TS, TrajectoryKind.CIRCLE)
    mv = sample(oscillation(20e-6, 0.02, order=7, dwell_s=0.02, cycles=1), TS, TrajectoryKind.POLY)
    print(f"\n{'stage':22s} {'reference':22s} {'controller':10s} {'RMS contour nm':>15s} "
          f"{'max contour nm':>15s} {'max |e_y| nm':>13s} {'MPC bound viol.':>15s}")
    for stage, ideal in (("ideal linear plant", True), ("problem's stage (all)", False)):
        for name, traj, key in (("circle 5 um 50 Hz", c, "rms_error_m"),
                                ("x move 20 um (poly7)", mv, "max_y")):
            rec = Recorder(MpcController(design))
            out = {}
            for label, ctrl in (("mpc", rec), ("lag-lead", gains)):
                m = simulate(problem, ctrl, traj, ideal=ideal).metrics
                cont = m.get("contour") or {}
                out[label] = {"rms_error_m": cont.get("rms_error_m", np.nan),
                              "max_contour": cont.get("max_error_m", np.nan),
                              "max_y": m["axes"]["y"]["max_error_m"]}
                viol = str(violations(np.array(rec.u), design.bounds)) if label == "mpc" else "-"
                o = out[label]
                print(f"{stage:22s} {name:22s} {label:10s} {1e9 * o['rms_error_m']:15.3f} "
                      f"{1e9 * o['max_contour']:15.3f} {1e9 * o['max_y']:13.3f} {viol:>15s}")
            what = "RMS contour" if key == "rms_error_m" else "max coupling error (y)"
            print(f"{'':22s} {'':22s} {'ratio':10s} lag-lead / mpc = "
                  f"{out['lag-lead'][key] / out['mpc'][key]:.1f}x on {what}")


if __name__ == "__main__":
    main()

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
  backend; daqp is the default, gi the whole step compiled by numba (the exported C's algorithm).
* C: the exported sources compiled with ``cc -O2``, the same loop closed in C
  (``clock_gettime`` around each step).
* lag-lead: ``optnano.tune`` (structure lag-lead, GM >= 6 dB, PM >= 45 deg, Ms <= 6 dB, the
  problem's tune constraints) on each axis's own SISO model at the same Ts, the discrete SOS run
  per axis, the command clipped to the same input bounds.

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
SETTLE = 500  # samples at rest before each reference; metrics start after them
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
        out.append((np.array(doc["discrete"]["sos"], dtype=float), doc["margins"][0]))
    return out


class LagLead:
    """Per-axis SOS controllers (transposed direct form II), e = r_k - y_k -> u_k."""

    def __init__(self, sections):
        self.sections = [s for s, _ in sections]
        self.reset()

    def reset(self):
        self.z = [np.zeros((len(s), 2)) for s in self.sections]

    def step(self, y, r_preview, r_now):
        u = np.zeros(2)
        for a, sos in enumerate(self.sections):
            v = r_now[a] - y[a]
            for i, (b0, b1, b2, _a0, a1, a2) in enumerate(sos):
                z = self.z[a][i]
                out = b0 * v + z[0]
                z[0] = b1 * v - a1 * out + z[1]
                z[1] = b2 * v - a2 * out
                v = out
            u[a] = v
        return u


class Stage:
    """The loop's non-ideal effects: a constant input disturbance (V), sensor noise (m RMS),
    D/A quantisation (V per LSB) and the amplifier range (the input bounds)."""

    def __init__(self, name, d=(0.0, 0.0), noise_m=0.0, lsb_v=0.0, seed=1):
        self.name, self.d, self.noise, self.lsb = name, np.array(d), noise_m, lsb_v
        self.seed = seed


def run_loop(step, model, refs, stage, samples=None):
    """Close the loop of step(y_measured, r_preview, r_now) -> u on the exact model."""
    T = refs.shape[0] if samples is None else samples
    rng = np.random.default_rng(stage.seed)
    xi = np.zeros(model.A.shape[0])
    Y, U = np.zeros((T, 2)), np.zeros((T, 2))
    for k in range(T):
        y = model.C @ xi
        ym = y + stage.noise * rng.standard_normal(2) if stage.noise else y
        u = np.clip(step(ym, preview(refs, k, N), refs[k]), BOUNDS["umin"], BOUNDS["umax"])
        if stage.lsb:
            u = stage.lsb * np.round(u / stage.lsb)
        xi = model.A @ xi + model.B @ (u + stage.d)
        Y[k], U[k] = y, u
    return Y, U


def references():
    """(name, refs) at TS: a 50 Hz circle of 5 um (from rest at the origin: centre (-5 um, 0))
    and a 20 um move of the x axis alone."""
    c = sample(circle(5e-6, 50.0, 6, centre_m=(-5e-6, 0.0)), TS, TrajectoryKind.CIRCLE)
    mv = sample(oscillation(20e-6, 0.02, order=7, dwell_s=0.02, cycles=1), TS, TrajectoryKind.POLY)
    move = np.zeros((mv.pos.shape[0], 2))
    move[:, 0] = mv.pos[:, 0]
    rest = np.zeros((SETTLE, 2))  # the loops settle on the constant disturbance first
    return [("circle 5 um 50 Hz", np.vstack([rest, c.pos[:, :2]])),
            ("x move 20 um (poly7)", np.vstack([rest, move]))]


def metrics(Y, U, R, u_prev0=np.zeros(2)):
    """Errors after the settling samples; bound violations over the whole run."""
    e = (R[:Y.shape[0]] - Y)[SETTLE:]
    contour = np.hypot(e[:, 0], e[:, 1])
    du = np.abs(np.diff(np.vstack([u_prev0, U]), axis=0))
    viol = int(np.sum((U < BOUNDS["umin"]) | (U > BOUNDS["umax"])) +
               np.sum(du > BOUNDS["dumax"] * (1 + 1e-14)))
    return {"rms_contour_nm": 1e9 * float(np.sqrt(np.mean(contour ** 2))),
            "max_contour_nm": 1e9 * float(np.max(contour)),
            "max_y_nm": 1e9 * float(np.max(np.abs(e[:, 1]))),
            "violations": viol, "du_viol": int(np.sum(du > BOUNDS["dumax"] * (1 + 1e-14)))}


def pct(a, p):
    return float(np.percentile(a, p)) * 1e6


def main():
    plant = load_coupled_plant("piezo_2dof")
    designs = {s: design_mpc(plant, MpcSettings(ts_s=TS, horizon=N, solver=s, **BOUNDS))
               for s in ("daqp", "gi", "osqp", "osqp-condensed")}
    d0 = designs["daqp"]
    model = d0.model
    refs = references()
    R = refs[0][1][SETTLE:]
    T = min(2000, R.shape[0])
    rows = []
    t_plain = run_state_feedback(plain_osqp(model), model, R, T)
    rows.append(("plain sparse OSQP MPC (docs example, state known)", t_plain))
    t_cvx = run_state_feedback(cvxpy_mpc(model), model, R, 300)
    rows.append(("cvxpy equivalent (OSQP via cvxpy, 300 steps)", t_cvx))
    for s, dz in designs.items():
        run = run_python(MpcController(dz), model, R, None, T)
        rows.append((f"optnano mpc step, {s}" + (" (default)" if s == "daqp" else ""), run.step_s))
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

    print("\nTracking in the same closed loop: MPC (daqp) vs per-axis lag-lead tuned by optnano")
    sections = lag_lead_sections()
    for a, (sos, mg) in zip("xy", sections):
        print(f"  lag-lead {a}: {len(sos)} sections, GM {mg['gm_db']:.2f} dB, PM {mg['pm_deg']:.1f} deg, "
              f"Ms {mg['ms_db']:.2f} dB, crossover {mg['crossover_hz']:.1f} Hz")
    true = perturbed_model(plant, d0)
    stages = [(Stage("ideal (the model)"), model),
              (Stage("real: 0.2/-0.15 V offset, 1 nm noise, 16-bit D/A, +10 % k, +5 % m",
                     d=(0.2, -0.15), noise_m=1e-9, lsb_v=20.0 / 2 ** 16), true)]
    print(f"\n{'stage':9s} {'reference':22s} {'controller':10s} {'RMS contour nm':>15s} "
          f"{'max contour nm':>15s} {'max |e_y| nm':>13s} {'bound viol.':>11s}")
    for stage, pm in stages:
        print(f"-- {stage.name}")
        for name, Rr in refs:
            mpc = MpcController(d0)
            mpc_step = lambda y, rp, rn: mpc.step(y, rp)  # noqa: E731
            ll = LagLead(sections)
            Ym, Um = run_loop(mpc_step, pm, Rr, stage)
            Yl, Ul = run_loop(ll.step, pm, Rr, stage)
            m_mpc, m_ll = metrics(Ym, Um, Rr), metrics(Yl, Ul, Rr)
            m_ll["violations"] -= m_ll["du_viol"]  # lag-lead has no slew bound to keep
            for label, m in (("mpc", m_mpc), ("lag-lead", m_ll)):
                print(f"{'':9s} {name:22s} {label:10s} {m['rms_contour_nm']:15.3f} "
                      f"{m['max_contour_nm']:15.3f} {m['max_y_nm']:13.3f} {m['violations']:11d}")
            key = "rms_contour_nm" if "circle" in name else "max_y_nm"
            print(f"{'':9s} {'':22s} {'ratio':10s} lag-lead / mpc = {m_ll[key] / m_mpc[key]:.1f}x "
                  f"on {key.replace('_nm', '').replace('_', ' ')}; MPC QP held {mpc.stats.held}, "
                  f"inexact {mpc.stats.inexact}")


def perturbed_model(plant, design):
    """The stage the controllers were not designed for: +10 % stiffness, +5 % mass per axis."""
    from optnano.linsys.mimo import MimoSystem
    from optnano.mpc import discretise

    A = plant.A.copy()
    for i in (0, 2):  # rows of the velocity states: x'' = (-k x - b x' + u) / m
        A[i + 1] *= 1.0 / 1.05
        A[i + 1, i] *= 1.10
    B = plant.B / 1.05
    return discretise(MimoSystem(A, B, plant.C, plant.D, plant.delay_s, plant.axes), TS,
                      design.compute_delay)


if __name__ == "__main__":
    main()

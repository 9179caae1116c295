"""Benchmark: the closed loop in time (not a test; run ``python bench/simulate.py``).

The case of issue 8: 1.1 s of the piezo seed's two-axis stage at 10 kHz (11,000 samples) with
every non-ideal effect on (eq. (10) coupling, Bouc-Wen hysteresis, logarithmic creep, 16-bit
D/A and A/D, amplifier gain, range and noise, sensor noise), the sliding-mode law on both axes,
tracking the seed's 20 um jerk-free oscillation.

1. optnano: ``optnano.simulate`` with the stage, controllers and references already loaded
   (warm: the numba kernel compiled and cached), two axes.
2. The baseline the issue names: python-control's ``nlsys`` with ``dt = ts`` (a sampled loop,
   as python-control's documentation advises for digital controllers) and
   ``input_output_response``, ONE axis: the same exact ZOH plant matrices, D/A, amplifier,
   exact Bouc-Wen step, A/D and sliding-mode law written as its update function.  Both are run
   once without noise and their positions compared (they compute the same loop).
3. The first call in a fresh process: with an empty numba cache (compilation) and with the
   cache the first process left (what every later process sees).

Targets: optnano < 3 ms warm, >= 100x (aim 1000x) faster than the baseline's one axis; first call
< 5 s.  Prints one table of medians and ratios.
"""

from __future__ import annotations

import dataclasses
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable

import numpy as np

from optnano.simulate import kernel as K
from optnano.simulate.api import simulate
from optnano.simulate.controllers import smc_parameters
from optnano.simulate.hysteresis import bouc_wen_step

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from bench_simulate_case import N, PREWARP_HZ, SMC, TS, case  # noqa: E402

def median_time(fn: Callable[[], object], repeats: int) -> tuple[float, float]:
    """(median, min) wall time of ``fn`` over ``repeats`` runs after one warm-up, s."""
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), min(times)


def baseline(stage, ref, noise: bool):
    """One axis (x) of the stage as a python-control nlsys with dt = ts."""
    import control

    s = dataclasses.replace(stage, system=stage.system.channel("x", "x"), memo={})
    sp = s.sampled(TS, 1.0)
    eff = s.effects(np.array([[ref.pos[:, 0].min() * SMC["k_hat"], ref.pos[:, 0].max() * SMC["k_hat"]]]))[0]
    sens = s.sensing()[0][:3]  # A/D low, high, step (the run starts at 0: no offset)
    p = smc_parameters(SMC, TS, PREWARP_HZ, "bench")
    Phi, G0, C = sp.Phi, sp.G0[:, 0], sp.C[0]
    nx = Phi.shape[0]
    st = s.settings

    def quant(v, lo, hi, lsb):
        v = min(max(v, lo), hi)
        if lsb > 0:
            v = lo + lsb * np.floor((v - lo) / lsb + 0.5)
            v = v - lsb if v > hi else v
        return v

    # states: plant (nx), w_(k-1), h, v_prev, z, y_prev, alpha, drive_prev
    def update(t, xs, u, params):
        x = xs[:nx]
        w_prev, h, v_prev, z, y_prev, al, dr_prev = xs[nx:]
        r, rv, ra, n_amp, n_sen = u
        y = C @ x
        ym = quant(y + n_sen, *sens)
        c, wf, lam = p[K.M_C], p[K.M_WF], p[K.M_LAM]
        z_n = ((c - wf) * z + wf * (ym + y_prev)) / (c + wf)
        vel = wf * (ym - z_n)
        e, edot = r - ym, rv - vel
        drive = p[K.M_KP] * e + p[K.M_KV] * edot
        al_n = ((c - lam) * al + (drive + dr_prev)) / (c + lam)
        sat = min(max((edot + al_n) / p[K.M_PHI], -1.0), 1.0)
        cmd = p[K.M_M] * (ra - lam * al_n + drive) + p[K.M_B] * vel + p[K.M_K] * ym + p[K.M_KS] * sat
        q = quant(cmd + eff[K.E_OP], eff[K.E_DAC_LO], eff[K.E_DAC_HI], eff[K.E_DAC_LSB])
        g = eff[K.E_GAIN]
        a_clean = min(max(g * q, eff[K.E_AMP_LO]), eff[K.E_AMP_HI])
        a = min(max(g * q + n_amp, eff[K.E_AMP_LO]), eff[K.E_AMP_HI])
        v = a_clean / g
        h_n = bouc_wen_step(h, v - v_prev, eff[K.E_ALPHA], eff[K.E_BETA], eff[K.E_GAMMA])
        w = ((v - h_n) - (eff[K.E_V_OP] - eff[K.E_H_OP])) * eff[K.E_SCALE] + (a - a_clean) / g
        x_n = Phi @ x + G0 * w_prev
        return np.concatenate([x_n, [w, h_n, v, z_n, ym, al_n, drive]])

    def output(t, xs, u, params):
        return C @ xs[:nx]

    sysd = control.nlsys(update, output, inputs=5, outputs=1, states=nx + 7, dt=TS, name="axis")
    rng = np.random.default_rng(0)
    U = np.vstack([ref.pos[:, 0], ref.vel[:, 0], ref.acc[:, 0],
                   rng.standard_normal(N) * st.amplifier.noise_rms * noise,
                   rng.standard_normal(N) * st.sensor_noise_rms * noise])
    X0 = np.zeros(nx + 7)
    X0[nx + 1], X0[nx + 2] = eff[K.E_H_OP], eff[K.E_V_OP]
    return lambda: control.input_output_response(sysd, ref.t, U, X0)


def kernel_only(stage, ctrl, ref):
    """The numba loop alone, on the arrays simulate() would pass it."""
    from optnano.simulate.controllers import pack_controllers

    r = np.zeros((N, 2))
    rv, ra = np.zeros((N, 2)), np.zeros((N, 2))
    r[:, 0], rv[:, 0], ra[:, 0] = ref.pos[:, 0], ref.vel[:, 0], ref.acc[:, 0]
    sp = stage.sampled(TS, 1.0)
    noise_u, noise_y = stage.noise(N, 0)
    kind, sos, nsec, smc, inv = pack_controllers([ctrl["x"], ctrl["y"]])
    out = [np.zeros((N, 2)), np.zeros((N, 2)), np.zeros((N, 2)), np.zeros(2, np.int64),
           np.zeros(N // K.TICK_EVERY + 1, np.int64)]
    args = (*K.pack_plant(sp.Phi, sp.G0, sp.G1, sp.C), sp.D, sp.d, sp.feedthrough_lag)
    rest = (stage.effects(), stage.sensing(), noise_u, noise_y, kind, sos, nsec, smc, inv,
            np.eye(2), r, rv, ra, 1.0, *out)
    return lambda: K.run_loop(*args, *rest)


def first_call(cache_dir: str) -> float:
    code = ("import time, optnano; from bench_simulate_case import case; st, c, ref = case(); "
            "t = time.perf_counter(); optnano.simulate(st, c, ref); print(time.perf_counter() - t)")
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir, PYTHONPATH=os.path.dirname(__file__))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def main() -> None:
    stage, ctrl, ref = case()
    fn = lambda: simulate(stage, ctrl, ref)  # noqa: E731
    t_opt, t_opt_min = median_time(fn, 30)
    res = fn()
    t_kernel, t_kernel_min = median_time(kernel_only(stage, ctrl, ref), 30)
    # equivalence: one axis, noise off, both ways
    quiet = dataclasses.replace(stage, settings=dataclasses.replace(
        stage.settings, sensor_noise_rms=0.0, amplifier=dataclasses.replace(
            stage.settings.amplifier, noise_rms=0.0)), memo={})
    one = dataclasses.replace(quiet, system=quiet.system.channel("x", "x"),
                              compensation=np.eye(1), memo={})
    ours = simulate(one, ctrl["x"], dataclasses.replace(ref, axes=("x",))).columns["y_x"]
    theirs = baseline(one, ref, noise=False)()
    diff = float(np.max(np.abs(ours - theirs.outputs.ravel())))
    run_base = baseline(stage, ref, noise=True)
    t_base, t_base_min = median_time(run_base, 5)
    with tempfile.TemporaryDirectory() as cache:
        cold = first_call(cache)
        warm_cache = first_call(cache)
    rows = [
        ("optnano.simulate, 2 axes, every effect (warm)", t_opt, t_opt_min),
        ("  of which the compiled loop alone (numba kernel)", t_kernel, t_kernel_min),
        ("python-control nlsys dt=Ts + input_output_response, 1 axis", t_base, t_base_min),
        ("first call, fresh process, empty numba cache", cold, cold),
        ("first call, fresh process, numba cache kept", warm_cache, warm_cache),
    ]
    print(f"1.1 s of the piezo stage at 10 kHz ({N} samples); max |y_optnano - y_python-control| "
          f"on one noiseless axis: {diff:.3g} m; x error max {res.metrics['axes']['x']['max_error_m']:.3g} m")
    print(f"{'case':60s} {'median':>11s} {'min':>11s} {'ratio(med)':>10s} {'ratio(min)':>10s}")
    for name, med, mn in rows:
        print(f"{name:60s} {med * 1e3:8.3f} ms {mn * 1e3:8.3f} ms {med / t_opt:10.1f} "
              f"{mn / t_opt_min:10.1f}")
    print("ratios: the row's time over optnano's warm time, medians and minima (the machine is "
          "shared: the minima are the least disturbed runs).")


if __name__ == "__main__":
    main()

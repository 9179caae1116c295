"""``optnano.simulate(plant, controller, trajectory, **options)``: the loop in time.

The loop is the one tuning assumes: the controller runs at its document's ``ts``; at t_k it reads
the sensor and its output u_k is held from t_k + d ts to t_(k+1) + d ts (d the computation delay
in samples, 1 by default, plus the plant's own delay).  On a linear plant the result is exact at
the sample instants (:mod:`optnano.lti.sampling`).
"""

from __future__ import annotations

import os
import time
from dataclasses import replace
from typing import Any, Callable, Sequence

import numpy as np

from optnano.errors import InputError, SolveError
from optnano.simulate import SCHEMA
from optnano.simulate import kernel as K
from optnano.simulate.controllers import AxisController, ControllerKind, StepController, pack_controllers
from optnano.simulate.feedforward import loop_lag_s, low_frequency_inverse
from optnano.simulate.filecache import by_file
from optnano.simulate.loopcheck import closed_loop_radius
from optnano.simulate.operating_point import carry_counts, mpc_at_operating_point
from optnano.simulate.plausible import check_references, dc_inverse, loop_warnings
from optnano.trajectory.reference import Reference, read_reference, reference_from_trajectory
from optnano.simulate.resolve import resolve_controllers, resolve_stage
from optnano.simulate.result import DivergedError, SimResult, sim_result
from optnano.simulate.stage import Stage

__all__ = ["SCHEMA", "SimResult", "DivergedError", "simulate"]


# -- inputs ----------------------------------------------------------------------------------
def _reference(trajectory: Any, max_samples: int | None = None) -> Reference:
    if isinstance(trajectory, Reference):
        return trajectory
    if isinstance(trajectory, (str, os.PathLike)):
        return by_file("trajectory", trajectory, lambda: read_reference(trajectory, max_samples))
    if hasattr(trajectory, "pos") and hasattr(trajectory, "ts_s"):
        return reference_from_trajectory(trajectory)
    raise InputError("the trajectory must be a trajectory CSV path or a Trajectory "
                     f"(received {type(trajectory).__name__}).")


def _timing(ctrls: list[AxisController] | StepController, ref: Reference,
            compute_delay: float | None) -> tuple[float, float]:
    if isinstance(ctrls, list):
        ts_list = {(c.source or c.name): c.ts_s for c in ctrls if c.ts_s is not None}
        delays = {c.compute_delay_samples for c in ctrls if c.compute_delay_samples is not None}
    else:
        ts = getattr(ctrls, "ts", getattr(ctrls, "ts_s", None))
        ts_list = {"the MPC controller": float(ts)} if ts is not None else {}
        d = getattr(ctrls, "compute_delay_samples", getattr(getattr(ctrls, "design", None),
                                                            "compute_delay", None))
        delays = {float(d)} if d is not None else set()
    values = sorted(set(ts_list.values()))
    if len(values) > 1 and values[-1] - values[0] > 1e-9 * values[0]:
        pairs = ", ".join(f"{k} ({v:.6g} s)" for k, v in ts_list.items())
        raise InputError(f"the controllers run at different sample times: {pairs}; tune them "
                         "for one ts.")
    ts = values[0] if values else ref.ts_s
    who = next(iter(ts_list)) if ts_list else "the controller"
    ref.check_grid(ts, who)
    if compute_delay is None:
        if len(delays) > 1:
            raise InputError(f"the controllers assume different computation delays {sorted(delays)} "
                             "samples; tune them for one.")
        compute_delay = delays.pop() if delays else 1.0
    return ts, float(compute_delay)


def _references(ref: Reference, axes: tuple[str, ...]) -> tuple[np.ndarray, ...]:
    """(positions less the first point, velocities, accelerations), one column per plant axis,
    and the first point (axes the trajectory does not name stay at 0)."""
    unknown = [a for a in ref.axes if a not in axes]
    if unknown:
        raise InputError(f"{ref.source or 'the trajectory'} has axis {unknown[0]} but the plant's "
                         f"axes are {', '.join(axes)}.")
    out = [np.zeros((ref.n, len(axes))) for _ in range(3)]
    r0 = np.zeros(len(axes))
    for i, a in enumerate(ref.axes):
        j = axes.index(a)
        r0[j] = ref.pos[0, i]
        out[0][:, j], out[1][:, j], out[2][:, j] = ref.pos[:, i] - r0[j], ref.vel[:, i], ref.acc[:, i]
    return out[0], out[1], out[2], r0


# -- the loop ----------------------------------------------------------------------------------
def simulate(plant: Any, controller: Any, trajectory: Any, *, ideal: bool = False,
             seed: int | None = 0, compensate_coupling: bool = False,
             compute_delay_samples: float | None = None, free_axes: Sequence[str] = (),
             hold_s: float = 0.0, smc_law: bool = True, settle_s: float = 0.02,
             check_poles: bool = True, feedforward: bool = False,
             max_samples: int | None = None,
             progress: Callable[[str], None] | None = None) -> SimResult:
    """Simulate the loop in time.

    Parameters
    ----------
    plant : path, Problem, Stage, System or Plant
        A model document (ideal linear plant, SISO or coupled) or a problem file (the stage it
        describes, every non-ideal effect on unless ``ideal``).
    controller : TuneResult, MpcDesign, path, dict, str or object
        What ``tune`` returns (a :class:`~optnano.tune.TuneResult`) or a gains document (its
        path or dict), the same on every axis; ``{"x": gx, "y": gy}`` (one per axis; an axis
        not named is left free); ``"open-loop"`` (eq. 9); what ``design_mpc`` returns (an
        :class:`~optnano.mpc.MpcDesign`) or an MPC document; or any object with ``reset()``
        and ``step(y, r_preview)``.
    trajectory : path or Trajectory
        References, on the controller's sample grid.
    ideal : bool
        Every non-ideal effect off.
    seed : int or None
        Seed of the amplifier and sensor noise.
    compensate_coupling : bool
        The eq. (10) decoupling in front of the plant.
    compute_delay_samples : float, optional
        Override of the controllers' computation delay, samples.
    free_axes : sequence of str
        Axes given a zero command (no controller).
    hold_s : float
        Seconds at rest appended to the references (to see the steady error).
    smc_law : bool
        Run an smc document's sliding-mode law (True) or its linear equivalent's sections.
    settle_s : float
        Rest time after which the error counts as steady, s.
    check_poles : bool
        Refuse a loop whose linear part has a closed-loop pole outside the unit circle.
    feedforward : bool
        Add the plant's low-frequency inverse (m a_r + b v_r + k r, see
        :mod:`optnano.simulate.feedforward`) to every gains controller's sections.
    max_samples : int, optional
        Refuse a trajectory file of more samples, before reading it (default
        :data:`optnano.trajectory.sampling.DEFAULT_MAX_SAMPLES`; references given as objects
        are already in memory and are not limited).
    progress : callable, optional
        Called with a line of text before long preparations (the gi MPC step's compile).

    Raises
    ------
    InputError
        Bad files, trajectory off the controller's grid, mismatched axes, gains for other sample
        times.
    DivergedError
        The loop is unstable.
    """
    t_start = time.perf_counter()
    ref = _reference(trajectory, max_samples)
    stage = _stage_for(plant, ideal, ref.axes)
    ctrls = resolve_controllers(controller, stage, smc_law, free_axes)
    ts, delay = _timing(ctrls, ref, compute_delay_samples)
    _warm_up(ctrls, progress)
    if feedforward:
        ctrls = _with_feedforward(ctrls, stage, ts, delay)
    ref = ref.extended(hold_s)
    # the run starts at rest at its first point r0: the loop runs in deviations from that
    # equilibrium, whose static command joins the operating point (exact for the linear parts)
    r, rv, ra, r0 = _references(ref, stage.axes)
    check_references(stage, r + r0, ref.source or "the trajectory")  # before any work
    u0 = _static_command(stage, r0)
    given, ctrls = ctrls, mpc_at_operating_point(ctrls, u0, ref.source or "the trajectory")
    sampled = stage.sampled(ts, delay)
    W = _coupling_matrix(stage, compensate_coupling)
    _refuse_unrunnable(stage, sampled, ctrls, W, ts, delay, check_poles)
    noise_u, noise_y = stage.noise(ref.n, seed)
    eff = stage.effects(_command_range(stage, r, r0, W), u0)
    sens = stage.sensing(r0)
    y, ym, u, sat, secs = _run_until_done(sampled, eff, sens, ctrls, W, noise_u, noise_y, r,
                                          rv, ra, ref.t)
    res = sim_result(stage, ref, (r, rv, ra, r0), (y, ym, u, u0), sat, secs, settle_s)
    carry_counts(given, ctrls)
    described(res, stage, ctrls, r, (ts, delay), compensate_coupling, feedforward)
    res.metrics["time_s"] = time.perf_counter() - t_start
    return res


def described(res: SimResult, stage: Stage, ctrls: Any, r: np.ndarray,
              timing: tuple[float, float], compensated: bool, feedforward: bool) -> None:
    """What a run's result says beside its samples: an MPC's QP counts, the warnings in
    words (:func:`~optnano.simulate.plausible.loop_warnings`, with each axis's reference
    span ``r``, m) and the run's settings (``timing``: sample time, s, and computation delay,
    samples); :func:`simulate` and the batched runs alike."""
    stats = getattr(ctrls, "stats", None)
    if stats is not None and not isinstance(ctrls, list) and callable(getattr(stats, "to_dict", None)):
        res.metrics["qp"] = stats.to_dict()  # an MPC's QP: held (infeasible/failed), inexact
    spans = {a: float(np.ptp(r[:, j])) for j, a in enumerate(stage.axes)} if r.size else {}
    res.metrics["warnings"] = loop_warnings(res.metrics, stage.settings.workspace, spans)
    res.info = {"ts_s": timing[0], "compute_delay_samples": timing[1], "stage": stage.name,
                "compensated": bool(compensated), "feedforward": bool(feedforward),
                "feedforward_axes": _fed_axes(ctrls, stage.axes), "controllers": _names(ctrls)}


def _warm_up(ctrls: Any, progress: Callable[[str], None] | None) -> None:
    """Compile a controller object's code before the loop (``warm_up()``, e.g. the gi MPC
    step), so that the timed steps exclude the compile; said through ``progress`` first."""
    warm_up = None if isinstance(ctrls, list) else getattr(ctrls, "warm_up", None)
    if not callable(warm_up):
        return
    if progress is not None and getattr(ctrls, "needs_warm_up", False):
        progress("preparing the gi MPC step (numba compiles it on first use, about 10-20 s, "
                 "and loads it from its disk cache after that; not counted in the step times) ...")
    warm_up()


def _stage_for(plant: Any, ideal: bool, axes: Sequence[str]) -> Stage:
    """The stage of ``plant`` (every non-ideal effect off if ``ideal``); a one-axis plant on a
    trajectory of several axes as identical copies, one per axis."""
    stage = resolve_stage(plant)
    if ideal:
        stage = stage.ideal()
    if stage.system.n_inputs == 1 and len(axes) > 1:
        stage = stage.replicated(tuple(axes))
    return stage


def _names(ctrls: list[AxisController] | StepController) -> list[str]:
    return [c.name for c in ctrls] if isinstance(ctrls, list) else ["python"]


def _fed_axes(ctrls: list[AxisController] | StepController, axes: tuple[str, ...]) -> list[str]:
    """The axes whose gains controller has the model feedforward added."""
    if not isinstance(ctrls, list):
        return []
    return [a for c, a in zip(ctrls, axes) if c.kind is ControllerKind.SOS and c.inverse is not None]


def _with_feedforward(ctrls: list[AxisController] | StepController, stage: Stage, ts: float,
                      delay: float) -> list[AxisController]:
    """Every gains controller (sections) with the plant's low-frequency inverse added.

    Raises
    ------
    InputError
        No controller runs sections (the sliding-mode law and the open-loop inverse carry model
        terms of their own; an MPC previews the reference itself).
    """
    if not isinstance(ctrls, list) or not any(c.kind == ControllerKind.SOS for c in ctrls):
        raise InputError("feedforward adds the plant's inverse to a gains controller's sections; "
                         "none of these controllers is one (the sliding-mode law, the open-loop "
                         "inverse and the MPC have model terms of their own).")
    lag = loop_lag_s(stage.system, ts, delay)
    out = []
    for c, a in zip(ctrls, stage.axes):
        if c.kind == ControllerKind.SOS:
            key = ("feedforward", a, lag)  # kept with the stage: a Monte-Carlo computes it once
            if key not in stage.memo:
                stage.memo[key] = low_frequency_inverse(stage.system, a, lag)
            c = replace(c, inverse=stage.memo[key])
        out.append(c)
    return out


def _run_until_done(sampled: Any, eff: Any, sens: Any, ctrls: Any, W: np.ndarray,
                    noise_u: np.ndarray, noise_y: np.ndarray, r: np.ndarray, rv: np.ndarray,
                    ra: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, ...]:
    """The loop, compiled (gains, smc, open loop) or in Python (a controller object), stopped
    when the position leaves 1000x the references' span.

    Raises
    ------
    DivergedError
        The loop left that bound before the last sample (it is unstable).
    """
    bound = 1e3 * max(float(np.max(np.abs(r))), 1e-9) + 1e-3
    if isinstance(ctrls, list):
        out = _run_compiled(sampled, eff, sens, ctrls, W, noise_u, noise_y, r, rv, ra, bound)
    else:
        out = _run_python(sampled, eff, sens, ctrls, W, noise_u, noise_y, r, rv, ra, bound)
    y, ym, u, sat, secs, done = out
    if done < len(t):
        raise DivergedError(f"the loop diverged: |y| passed {bound:.3g} m at t = {t[done]:.6g} s "
                            f"(sample {done}); it is unstable.", t_s=float(t[done]))
    return y, ym, u, sat, secs


def _coupling_matrix(stage: Stage, compensate: bool) -> np.ndarray:
    """The matrix in front of the plant: eq. (10)'s decoupling when asked (and known), else I."""
    if compensate and stage.compensation is not None:
        return np.asarray(stage.compensation, dtype=float)
    return np.eye(stage.system.n_inputs)


def _refuse_unrunnable(stage: Stage, sampled: Any, ctrls: Any, W: np.ndarray, ts: float,
                       delay: float, check_poles: bool) -> None:
    """Refuse a loop that cannot run: an algebraic loop, or (when ``check_poles``) a linear part
    with a closed-loop pole outside the unit circle (cached per stage, timing and controllers).

    Raises
    ------
    InputError
        A direct feedthrough with no computation delay.
    DivergedError
        The linear part of the closed loop is unstable.
    """
    if sampled.feedthrough_lag == 0 and np.any(sampled.D != 0):
        raise InputError("the plant has a direct feedthrough and the loop no delay; give a "
                         "computation delay > 0 samples.")
    if not (check_poles and isinstance(ctrls, list)):
        return
    key = poles_key(ts, delay, W, ctrls)
    if key not in stage.memo:
        stage.memo[key] = closed_loop_radius(sampled, ctrls, W)
    rho, f_hz = stage.memo[key]
    if rho > 1.0 + 1e-9:
        raise DivergedError(f"the closed loop is unstable: its linear part has a pole at "
                            f"|z| = {rho:.6g} ({f_hz:.4g} Hz); the simulation would diverge.")


def poles_key(ts: float, delay: float, W: np.ndarray, ctrls: list[AxisController]) -> tuple[Any, ...]:
    """Where a stage's memo keeps the closed-loop pole check of these timing, decoupling and
    controllers (:func:`~optnano.simulate.loopcheck.closed_loop_radius`)."""
    return ("poles", ts, delay, W.tobytes(), tuple(
        (c.kind.value, None if c.sos is None else c.sos.tobytes()) for c in ctrls))


def _static_command(stage: Stage, position: np.ndarray) -> np.ndarray:
    """The plant input that holds ``position`` at rest: the static inverse's; zero for a plant
    that integrates, when an equilibrium at zero input puts its outputs there (its integrating
    states carry the position)."""
    if not np.any(position):
        return np.zeros(stage.system.n_inputs)
    inv = dc_inverse(stage)
    if inv is not None:
        return inv @ position
    from scipy.linalg import null_space

    s = stage.system
    N = null_space(s.A)  # equilibria at zero input
    if N.size:
        alpha = np.linalg.lstsq(s.C @ N, position, rcond=None)[0]
        if np.allclose(s.C @ N @ alpha, position, rtol=1e-9, atol=1e-12 * np.max(np.abs(position))):
            return np.zeros(s.n_inputs)
    raise InputError("the trajectory starts away from 0 but the plant can rest there neither "
                     "with a static inverse nor at zero input; start the trajectory at 0.")


def _command_range(stage: Stage, r: np.ndarray, r0: np.ndarray, W: np.ndarray) -> np.ndarray:
    """The static commands of the run about the operating point, per input (nu x 2), for the
    references ``r0 + r``."""
    inv = dc_inverse(stage)
    if inv is None:
        return np.zeros((stage.system.n_inputs, 2))
    M = W @ inv
    u = M @ r.T  # one row per input: contiguous reductions
    u0 = M @ r0
    return np.column_stack([u.min(axis=1) + u0, u.max(axis=1) + u0])


def _run_compiled(sp: Any, eff: np.ndarray, sens: np.ndarray, ctrls: list[AxisController], W: np.ndarray,
                  noise_u: np.ndarray, noise_y: np.ndarray, r: np.ndarray, rv: np.ndarray,
                  ra: np.ndarray, bound: float) -> tuple[Any, ...]:
    n, nu, ny = r.shape[0], sp.G0.shape[1], sp.C.shape[0]
    y, ym, u = np.zeros((n, ny)), np.zeros((n, ny)), np.zeros((n, nu))
    sat = np.zeros(nu, dtype=np.int64)
    ticks = np.zeros(-(-n // K.TICK_EVERY), dtype=np.int64)
    kind, sos, nsec, smc, inv = pack_controllers(ctrls)
    step_m, out_c = _packed(sp)
    done = K.run_loop(step_m, out_c, np.ascontiguousarray(sp.D), sp.d, sp.feedthrough_lag, eff,
                      sens, noise_u, noise_y, kind, sos, nsec, smc, inv,
                      np.ascontiguousarray(W, dtype=float), r, rv, ra, bound, y, ym, u, sat, ticks)
    return y, ym, u, sat, ticks[:-(-done // K.TICK_EVERY)] / K.ticks_per_second(), done


def _run_python(sp: Any, eff: np.ndarray, sens: np.ndarray, ctrl: StepController, W: np.ndarray, noise_u: np.ndarray,
                noise_y: np.ndarray, r: np.ndarray, rv: np.ndarray, ra: np.ndarray,
                bound: float) -> tuple[Any, ...]:
    """The loop with a Python controller: the controller's step in Python, the stage one
    compiled call per sample (:func:`~optnano.simulate.kernel.stage_step`); an MPC's shortcut
    steps, with the stage, in compiled stretches (:mod:`optnano.simulate.kernel_slot`)."""
    n, nu, ny, nx = r.shape[0], sp.G0.shape[1], sp.C.shape[0], sp.Phi.shape[0]
    horizon = int(getattr(ctrl, "horizon", 1) or 1)
    y, ym, u = np.zeros((n, ny)), np.zeros((n, ny)), np.zeros((n, nu))
    sat = np.zeros(nu, dtype=np.int64)
    secs = np.zeros(n)
    z, zn, ring = np.zeros(nx + 2 * nu), np.zeros(nx + 2 * nu), np.zeros((sp.d + 2, nu))
    hyst = np.column_stack([eff[:, K.E_H_OP], eff[:, K.E_V_OP]])
    w, cmd = np.zeros(nu), np.zeros(nu)
    padded = np.vstack([r, np.repeat(r[-1:], horizon, axis=0)])
    W = np.ascontiguousarray(W, dtype=float)
    step_m, out_c = _packed(sp)
    D, d, lag = np.ascontiguousarray(sp.D), sp.d, sp.feedthrough_lag
    step, clock, stage_step = ctrl.step, time.perf_counter, K.stage_step
    ctrl.reset()
    stage = (W, noise_u, eff, hyst, w, cmd, u, sat, z, zn, step_m, out_c, d, lag, ring, D,
             noise_y, sens, y, ym, bound)
    stretch = _stretch(ctrl, padded, horizon, secs, nu, stage)
    if not K.stage_observe(0, z, out_c, D, ring, lag, noise_y, sens, y, ym, bound):
        return y, ym, u, sat, secs[:0], 0
    k = 0
    while k < n:
        if stretch is not None and ctrl.takes_shortcut:  # type: ignore[attr-defined]
            k, code = stretch(k)
            if code == 2:
                return y, ym, u, sat, secs[:k], k
            if k >= n:
                break
        t0 = clock()
        out = step(ym[k].copy(), padded[k + 1:k + 1 + horizon].copy())
        secs[k] = clock() - t0
        raw = out if type(out) is np.ndarray and out.dtype == np.float64 else np.asarray(out, dtype=float)
        code = stage_step(k, raw, *stage) if raw.shape == (nu,) else 1
        if code == 1:
            raise SolveError(f"the controller returned {out!r} at sample {k}; expected {nu} finite "
                             "commands.")
        if code == 2:
            return y, ym, u, sat, secs[:k + 1], k + 1
        k += 1
    return y, ym, u, sat, secs, n


def _stretch(ctrl: Any, padded: np.ndarray, horizon: int, secs: np.ndarray, nu: int,
             stage: tuple[Any, ...]) -> Callable[[int], tuple[int, int]] | None:
    """``stretch(k) -> (k_next, code)``: the controller's shortcut steps from sample k with the
    stage (:func:`~optnano.simulate.kernel_slot.shortcut_stretch`), counted in its stats; None
    when the controller has no shortcut (``shortcut_view``).  ``code`` as ``stage_step``'s
    (1, a command not finite, is raised here)."""
    view_of = getattr(ctrl, "shortcut_view", None)
    view = view_of() if callable(view_of) else None
    if view is None:
        return None
    from optnano.simulate.kernel_slot import shortcut_stretch

    raw, tick_s = np.zeros(nu), 1.0 / K.ticks_per_second()
    head = (view.G, view.z, view.y_at, view.r_at, view.u_at, view.n_state, view.check_start,
            view.check_stop, view.margin, padded, horizon, tick_s, secs, raw)

    def stretch(k: int) -> tuple[int, int]:
        k_next, steps, code = shortcut_stretch(k, *head, *stage)
        ctrl.record_shortcut(steps)
        if code == 1:
            raise SolveError(f"the controller returned {raw!r} at sample {k_next - 1}; expected "
                             f"{nu} finite commands.")
        return k_next, code

    return stretch


_PACKED: dict[int, tuple[Any, Any, Any]] = {}


def _packed(sp: Any) -> tuple[Any, Any]:
    """The sampled plant in the kernel's packed form, kept per sampled plant."""
    hit = _PACKED.get(id(sp))
    if hit is None or hit[0] is not sp:
        if len(_PACKED) > 64:
            _PACKED.clear()
        hit = (sp, *K.pack_plant(sp.Phi, sp.G0, sp.G1, sp.C))
        _PACKED[id(sp)] = hit
    return hit[1], hit[2]

"""``simulate_batch(stages, controller, trajectory)``: many stages of one structure, one loop call.

A sweep's points change a stage's numbers (m, b, k, the hysteresis ...) and keep its shape, its
controllers and its references.  Here what the points share is prepared once (the references and
their masks, the controllers and their packing, the sample time, each noise draw), what differs
is built per point with the same functions :func:`optnano.simulate` calls (the sampled plants in
one stacked matrix exponential), and every loop runs in one compiled call
(:func:`~optnano.simulate.kernel_batch.run_loops`).  Each result is the one
``simulate(stage, controller, trajectory, hold_s=..., seed=...)`` gives for that stage alone:
the same samples and metrics, bit for bit (``tests/test_simulate_batch.py``).

A controller object run in Python (an MPC) has no batched form: :func:`simulate_batch` then
calls :func:`optnano.simulate` per stage.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from optnano.errors import OptnanoError
from optnano.simulate import api as A
from optnano.simulate import kernel as K
from optnano.simulate import kernel_batch as KB
from optnano.simulate.controllers import pack_controllers
from optnano.simulate.loopcheck import closed_loop_radii
from optnano.simulate.plausible import check_references
from optnano.simulate.resolve import resolve_controllers
from optnano.simulate.result import sim_result
from optnano.simulate.stage import Stage, sample_stages

__all__ = ["simulate_batch"]

@dataclass
class _Point:
    """What one stage runs with (everything :func:`optnano.simulate` builds before its loop)."""

    stage: Stage
    ctrls: list[Any]
    ts: float
    delay: float
    sampled: Any = None
    eff: Any = None
    sens: Any = None
    u0: Any = None
    noise: int = 0
    prep_s: float = 0.0


@dataclass
class _Shared:
    """What every point of the batch shares: the references (extended), by the stage's axes."""

    ref: Any
    hold_s: float
    seed: int | None
    settle_s: float
    check_poles: bool
    by_axes: dict[tuple[str, ...], tuple[np.ndarray, ...]]
    noises: list[tuple[np.ndarray, np.ndarray]]
    noise_keys: dict[tuple[Any, ...], int]
    ref_memo: dict[str, Any]
    columns: bool = True

    def refs(self, axes: tuple[str, ...]) -> tuple[np.ndarray, ...]:
        """(r, rv, ra, r0, r + r0) for a stage of these axes."""
        if axes not in self.by_axes:
            r, rv, ra, r0 = A._references(self.ref, axes)
            self.by_axes[axes] = (r, rv, ra, r0, r + r0)
        return self.by_axes[axes]

    def noise_of(self, stage: Stage) -> int:
        """The index of the stage's noise draw (one draw per distinct noise level)."""
        st = stage.settings
        key = (self.ref.n, stage.system.n_inputs, stage.system.n_outputs,
               float(st.amplifier.noise_rms), float(st.sensor_noise_rms))
        if key not in self.noise_keys:
            self.noise_keys[key] = len(self.noises)
            self.noises.append(stage.noise(self.ref.n, self.seed))
        return self.noise_keys[key]


def simulate_batch(stages: Sequence[Any], controller: Any, trajectory: Any, *,
                   hold_s: float = 0.0, seed: int | None = 0, settle_s: float = 0.02,
                   check_poles: bool = True, columns: bool = True) -> list[Any]:
    """Simulate ``controller`` on every stage along one trajectory.

    Parameters
    ----------
    stages : sequence of Stage (or anything :func:`optnano.simulate` takes as ``plant``)
        The points' stages (the same axes; their numbers differ).
    controller, trajectory
        As :func:`optnano.simulate` (the same for every stage).
    hold_s, seed, settle_s, check_poles
        As :func:`optnano.simulate`.
    columns : bool
        False: each result's ``columns`` hold ``t`` and the errors ``e_*`` only (its metrics
        are the same; a sweep reads nothing else).

    Returns
    -------
    list
        Per stage, in order, the :class:`~optnano.simulate.api.SimResult` that
        ``simulate(stage, controller, trajectory, hold_s=hold_s, seed=seed, ...)`` returns, or
        the :class:`~optnano.errors.OptnanoError` it raises (a diverging loop is a
        :class:`~optnano.simulate.api.DivergedError`).
    """
    ref = A._reference(trajectory)
    stage_list = [A._stage_for(s, False, ref.axes) for s in stages]
    sh = _Shared(ref.extended(hold_s), hold_s, seed, settle_s, check_poles, {}, [], {}, {},
                 columns)
    out: list[Any] = [None] * len(stage_list)
    pts: dict[int, _Point] = {}
    for i, stage in enumerate(stage_list):
        try:
            ctrls = resolve_controllers(controller, stage, True, ())
            if not isinstance(ctrls, list):  # a controller object: its Python loop
                out[i] = _one(stage, controller, trajectory, hold_s, seed, settle_s, check_poles)
                continue
            ts, delay = A._timing(ctrls, ref, None)
            pts[i] = _Point(stage, ctrls, ts, delay)
        except OptnanoError as exc:
            out[i] = exc
    for (ts, delay), members in _by_timing(pts).items():
        try:
            sample_stages([pts[i].stage for i in members], ts, delay)
        except OptnanoError:
            pass  # each point's own sampling below says it, as simulate() would
    if check_poles:
        _stacked_poles(list(pts.values()))
    for i in list(pts):
        try:
            _prepare(sh, pts[i])
        except OptnanoError as exc:
            out[i] = exc
            del pts[i]
    for members in _by_structure(sh, pts).values():
        _run_group(sh, [(i, pts[i]) for i in members], out)
    return out


def _one(stage: Stage, controller: Any, trajectory: Any, hold_s: float, seed: int | None,
         settle_s: float, check_poles: bool) -> Any:
    try:
        return A.simulate(stage, controller, trajectory, hold_s=hold_s, seed=seed,
                          settle_s=settle_s, check_poles=check_poles)
    except OptnanoError as exc:
        return exc


def _by_timing(pts: dict[int, _Point]) -> dict[tuple[float, float], list[int]]:
    groups: dict[tuple[float, float], list[int]] = {}
    for i, p in pts.items():
        groups.setdefault((p.ts, p.delay), []).append(i)
    return groups


def _stacked_poles(points: list[_Point]) -> None:
    """The closed-loop pole check of every point, one eigenvalue call per group of the same
    controllers, timing and plant shape, kept in each stage's memo where
    :func:`optnano.simulate.api._refuse_unrunnable` finds it (a group that cannot be stacked
    is left to each point's own check, which then says why)."""
    groups: dict[tuple[Any, ...], list[tuple[Any, _Point]]] = {}
    for p in points:
        key = A.poles_key(p.ts, p.delay, A._coupling_matrix(p.stage, False), p.ctrls)
        sp = p.stage.memo.get(("sampled", float(p.ts), float(p.delay)))
        if sp is not None and key not in p.stage.memo:
            groups.setdefault((key, sp.Phi.shape, sp.G0.shape, sp.C.shape, sp.d),
                              []).append((key, p))
    for members in groups.values():
        first = members[0][1]
        plants = [p.stage.memo[("sampled", float(p.ts), float(p.delay))] for _, p in members]
        try:
            radii = closed_loop_radii(plants, first.ctrls, A._coupling_matrix(first.stage, False))
        except (OptnanoError, np.linalg.LinAlgError, ValueError):
            continue
        for (key, p), rho in zip(members, radii):
            p.stage.memo[key] = rho


def _prepare(sh: _Shared, p: _Point) -> None:
    """Everything :func:`optnano.simulate` builds for one stage before its loop, in its order
    (so that a point it refuses is refused here with the same error)."""
    t0 = time.perf_counter()
    stage = p.stage
    r, rv, ra, r0, pos = sh.refs(stage.axes)
    check_references(stage, pos, sh.ref.source or "the trajectory")
    p.u0 = A._static_command(stage, r0)
    p.sampled = stage.sampled(p.ts, p.delay)
    W = A._coupling_matrix(stage, False)
    A._refuse_unrunnable(stage, p.sampled, p.ctrls, W, p.ts, p.delay, sh.check_poles)
    p.noise = sh.noise_of(stage)
    p.eff = stage.effects(A._command_range(stage, r, r0, W), p.u0)
    p.sens = stage.sensing(r0)
    p.prep_s = time.perf_counter() - t0


def _structure_key(p: _Point) -> tuple[Any, ...]:
    sp = p.sampled
    packed = pack_controllers(p.ctrls)
    return (p.stage.axes, sp.Phi.shape, sp.G0.shape, sp.C.shape, p.ts, p.delay,
            tuple(a.tobytes() for a in packed))


def _by_structure(sh: _Shared, pts: dict[int, _Point]) -> dict[tuple[Any, ...], list[int]]:
    groups: dict[tuple[Any, ...], list[int]] = {}
    for i, p in pts.items():
        groups.setdefault(_structure_key(p), []).append(i)
    return groups


def _run_group(sh: _Shared, members: list[tuple[int, _Point]], out: list[Any]) -> None:
    """One compiled call for the points of one structure; then each point's result."""
    t0 = time.perf_counter()
    first = members[0][1]
    r, rv, ra, r0, _ = sh.refs(first.stage.axes)
    n, P = r.shape[0], len(members)
    nu, ny = first.sampled.G0.shape[1], first.sampled.C.shape[0]
    packed = [A._packed(p.sampled) for _, p in members]
    step = KB.stack_plants([pk[0] for pk in packed])
    outc = KB.stack_plants([pk[1] for pk in packed])
    D = np.stack([np.ascontiguousarray(p.sampled.D) for _, p in members])
    d = np.array([p.sampled.d for _, p in members], dtype=np.int64)
    lag = np.array([p.sampled.feedthrough_lag for _, p in members], dtype=np.int64)
    eff = np.stack([p.eff for _, p in members])
    sens = np.stack([p.sens for _, p in members])
    draws = sorted({p.noise for _, p in members})  # this group's noise draws
    noise_u = np.stack([sh.noises[q][0] for q in draws])
    noise_y = np.stack([sh.noises[q][1] for q in draws])
    noise_of = np.array([draws.index(p.noise) for _, p in members], dtype=np.int64)
    kind, sos, nsec, smc, inv = pack_controllers(first.ctrls)
    W = np.ascontiguousarray(A._coupling_matrix(first.stage, False), dtype=float)
    bound = 1e3 * max(float(np.max(np.abs(r))), 1e-9) + 1e-3
    y, ym, u = np.zeros((P, n, ny)), np.zeros((P, n, ny)), np.zeros((P, n, nu))
    sat = np.zeros((P, nu), dtype=np.int64)
    ticks = KB.ticks_rows(n, P)
    done = np.zeros(P, dtype=np.int64)
    KB.run_loops(*step, *outc, D, d, lag, eff, sens, noise_u, noise_y, noise_of, kind, sos,
                 nsec, smc, inv, W, r, rv, ra, bound, y, ym, u, sat, ticks, done)
    loop_s = (time.perf_counter() - t0) / P
    tps = K.ticks_per_second()
    for j, (i, p) in enumerate(members):
        out[i] = _finish(sh, p, (y[j], ym[j], u[j], sat[j]), ticks[j], int(done[j]), bound, tps,
                         loop_s)


def _finish(sh: _Shared, p: _Point, outs: tuple[np.ndarray, ...], ticks: np.ndarray, done: int,
            bound: float, tps: float, loop_s: float) -> Any:
    """A point's result (as :func:`optnano.simulate` builds it after its loop), or its
    :class:`~optnano.simulate.api.DivergedError`."""
    t0 = time.perf_counter()
    ref, stage = sh.ref, p.stage
    r, rv, ra, r0, _ = sh.refs(stage.axes)
    y, ym, u, sat = outs
    if done < ref.n:
        t = ref.t
        return A.DivergedError(f"the loop diverged: |y| passed {bound:.3g} m at t = "
                               f"{t[done]:.6g} s (sample {done}); it is unstable.",
                               t_s=float(t[done]))
    secs = ticks[:-(-done // K.TICK_EVERY)] / tps
    res = sim_result(stage, ref, (r, rv, ra, r0), (y, ym, u, p.u0), sat, secs, sh.settle_s,
                     sh.ref_memo, sh.columns)
    A.described(res, stage, p.ctrls, r, (p.ts, p.delay), False, False)
    res.metrics["time_s"] = p.prep_s + loop_s + time.perf_counter() - t0
    return res

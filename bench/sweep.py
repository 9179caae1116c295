"""Benchmark: ``optnano sweep`` against the plain Python loop (not a test; run
``python bench/sweep.py``).

The case of issue 19: the piezo seed's 10 um circle (trajectory 3: 2 axes, 6,001 samples at
10 kHz, every non-ideal effect on) with its sliding-mode controller (tuned once on the nominal
problem), simulated at points drawn over the eq. (3) parameter box of both axes (m +-20 %,
b +-50 %, k +-10 %) and the hysteresis spread (Bouc-Wen alpha +-30 %).

Rows (one table of medians and ratios):

1. ``compiled loop``: the numba kernel's own time for one point (``kernel.run_loop`` with the
   point's packed stage; nothing else): the floor.
2. ``plain Python loop``: what a user writes without the sweep: for each point, the problem
   with the point's values (:meth:`Evaluator.problem_at`) and ``optnano.simulate(problem,
   "gains.json", "traj.csv")``, one core; timed over ``--plain`` points (a sample) and
   extrapolated to ``--points`` (said in the row's name).
3. ``sweep, in process``: ``optnano.sweep(..., workers=0)`` over ``--plain`` points (the
   batched path: one compiled call per batch).
4. ``sweep, LocalCluster 1 / 2 workers``: the same ``--scaling`` points, wall time including
   the cluster's start; their ratio is the scaling from 1 to 2 workers.
5. ``sweep, 10,000 points, 2 workers``: the issue's target, < 15 s including the start.
6. ``engine overhead per task``: 200 empty tasks on a started 2-worker LocalCluster; and the
   sweep's own overhead, (wall x workers - work) / tasks, of row 5.
7. ``tune points``: ``run: [tune]`` (the smc tuned at every point): ``--tune-points`` points
   on 2 workers, extrapolated to ``--tune-total`` (1,000) unless that many were run (a tune
   point is 1 to 3 s of CPU, so ``--tune-only --tune-points 1000`` runs about 25 minutes on 2
   idle cores: the issue's 1,000, run rather than extrapolated).
8. ``scaling``: per worker count, the CPU a point where it ran (the workers' own
   ``time.process_time``), the wall a point there (the rest is waiting for a core), and this
   process's CPU (the scheduler, the results, the chunks).

Every row has its wall time and its CPU time (this process and its finished children: the
LocalCluster's workers, user + system).  The machine's load (``os.getloadavg``) is printed
before and after: on a shared machine the wall times are contention, the CPU times are not.
On an idle 2-core machine the whole bench takes about a minute and a half.
"""

from __future__ import annotations

import argparse
import resource
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
PIEZO = ROOT / "problems" / "piezo_2dof.yaml"
VARY = {f"plant.{a}.{n}": {"uniform": list(r), "relative": True}
        for a in ("x", "y") for n, r in (("m", (0.8, 1.2)), ("b", (0.5, 1.5)), ("k", (0.9, 1.1)))}
VARY["stage.hysteresis.alpha"] = {"uniform": [0.7, 1.3], "relative": True}


def _spec(folder: Path, count: int, gains: Path | None, run: list[str]) -> dict[str, Any]:
    doc: dict[str, Any] = {"__file__": str(folder / "sweep.yaml"), "base": str(PIEZO),
                           "vary": VARY, "count": count, "seed": 1, "run": run,
                           "trajectories": [3], "controllers": ["smc"]}
    if gains is not None:
        doc["gains"] = str(gains)
    return doc


def _gains(folder: Path) -> Path:
    from optnano.jsonable import to_jsonable
    from optnano.run import tune_problem
    from optnano.problem import load_problem

    p = load_problem(PIEZO)
    path = folder / "gains.json"
    path.write_text(json.dumps(to_jsonable(tune_problem(p, p.plant(), "smc")[0].to_dict())))
    return path


def _loop_time(spec: dict[str, Any], repeats: int = 30) -> float:
    """The kernel's own time for one point (median), s."""
    import numpy as np

    from optnano.jsonable import read_json
    from optnano.simulate import api as A
    from optnano.simulate import kernel as K
    from optnano.simulate.controllers import pack_controllers
    from optnano.simulate.resolve import resolve_controllers
    from optnano.simulate.stage import stage_from_problem
    from optnano.sweep.api import _references, _setup
    from optnano.sweep.evaluate import Evaluator

    s = _setup(spec)
    ev = Evaluator(s.spec, s.vary, s.base, s.base_doc, None, [], s.where)
    stage = stage_from_problem(ev.problem_at(s.points[0]))
    ref = _references(s)[0][1].extended(0.0)
    ctrls = resolve_controllers(read_json(spec["gains"], "gains"), stage, True, ())
    r, rv, ra, r0 = A._references(ref, stage.axes)
    sp = stage.sampled(ref.ts_s, 1.0)
    W = np.eye(2)
    nu_, ny_ = stage.noise(ref.n, 1)
    eff = stage.effects(A._command_range(stage, r, r0, W), A._static_command(stage, r0))
    sens = stage.sensing(r0)
    kind, sos, nsec, smc, inv = pack_controllers(ctrls)
    step_m, out_c = A._packed(sp)
    times = []
    for _ in range(repeats):
        y, ym, u = np.zeros((ref.n, 2)), np.zeros((ref.n, 2)), np.zeros((ref.n, 2))
        sat, ticks = np.zeros(2, dtype=np.int64), np.zeros(-(-ref.n // K.TICK_EVERY), dtype=np.int64)
        t0 = time.perf_counter()
        K.run_loop(step_m, out_c, np.ascontiguousarray(sp.D), sp.d, sp.feedthrough_lag, eff, sens,
                   nu_, ny_, kind, sos, nsec, smc, inv, W, r, rv, ra, 1.0, y, ym, u, sat, ticks)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def _plain(spec: dict[str, Any], n: int, folder: Path) -> tuple[float, float]:
    """The user's loop: per point, the problem, then optnano.simulate of files (wall and CPU
    s per point, the first call, which loads what loads once, not counted)."""
    import optnano
    from optnano.simulate.experiments import HOLD_S
    from optnano.sweep.api import _setup
    from optnano.sweep.evaluate import Evaluator
    from optnano.trajectory import trajectory_from_spec

    s = _setup(spec)
    ev = Evaluator(s.spec, s.vary, s.base, s.base_doc, None, [], s.where)
    traj = folder / "traj.csv"
    trajectory_from_spec(s.base.trajectories[2], ts_s=1e-4).to_csv(traj)
    optnano.simulate(ev.problem_at(s.points[0]), spec["gains"], traj, hold_s=HOLD_S, seed=1)
    t0, c0 = time.perf_counter(), time.process_time()
    for p in s.points[1:n + 1]:
        optnano.simulate(ev.problem_at(p), spec["gains"], traj, hold_s=HOLD_S, seed=1)
    return (time.perf_counter() - t0) / n, (time.process_time() - c0) / n


def _cpu(who: int = -1) -> float:
    """CPU seconds (user + system) of this process and its waited-for children (``who``:
    ``resource.RUSAGE_SELF`` for this process alone)."""
    if who == resource.RUSAGE_SELF:
        me = resource.getrusage(who)
        return me.ru_utime + me.ru_stime
    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def _sweep(spec: dict[str, Any], folder: Path, workers: int,
           require_ok: bool = True) -> dict[str, Any]:
    from optnano.sweep.api import run_sweep

    out = Path(tempfile.mkdtemp(dir=folder))
    c0, s0, t0 = _cpu(), _cpu(resource.RUSAGE_SELF), time.perf_counter()
    run = run_sweep(spec, out, workers=workers, report=False)
    wall, cpu = time.perf_counter() - t0, _cpu() - c0
    client = _cpu(resource.RUSAGE_SELF) - s0
    eng = run.summary["engine"]
    if require_ok:
        assert run.summary["ok"] == run.summary["points"], run.summary.get("failures")
    return {"wall": wall, "cpu": cpu, "client_cpu": client, "ok": run.summary["ok"],
            "points": run.summary["points"], **eng}


def _empty_task_overhead(n: int = 200) -> float:
    from distributed import Client

    from optnano.sweep.engine import _local_cluster

    with _local_cluster(2) as cluster, Client(cluster) as client:
        client.gather(client.map(abs, range(20)))
        t0 = time.perf_counter()
        client.gather(client.map(abs, range(1000, 1000 + n)))
        return (time.perf_counter() - t0) / n * 2  # per task and worker


def _rate(r: dict[str, Any]) -> float:
    """Points a second after the cluster's start."""
    return float(r["points"]) / max(r["wall"] - r.get("start_s", 0.0), 1e-9)


def _row(name: str, n: int, wall: float, cpu: float, loop: float) -> str:
    return (f"{name:58s} {n:7d} {wall:9.3f} {cpu:9.3f} {wall / n * 1e3:10.3f} "
            f"{cpu / n * 1e3:10.3f} {cpu / n / loop:7.2f}")


def _tune_rows(folder: Path, points: int, total: int) -> None:
    """The tune rows: ``points`` smc tunes on 2 workers (run, not extrapolated, when
    ``points >= total``)."""
    tune = _sweep(_spec(folder, points, None, ["tune"]), folder, 2, require_ok=False)
    print(f"{'case':58s} {'points':>7s} {'wall s':>9s} {'cpu s':>9s} {'wall s/pt':>10s} "
          f"{'cpu s/pt':>10s}")
    print(f"{f'sweep tune (smc) points, 2 workers, {points} points run':58s} {points:7d} "
          f"{tune['wall']:9.1f} {tune['cpu']:9.1f} {tune['wall'] / points:10.3f} "
          f"{tune['cpu'] / points:10.3f}")
    if points < total:
        per = (tune["wall"] - tune.get("start_s", 0.0)) / points
        print(f"tune points extrapolated to {total}: {per * total:.0f} s wall on 2 workers "
              f"({per * 1e3:.0f} ms a point after the start, {tune['cpu'] / points:.2f} s CPU a "
              "point; measured on the sample above, not run)")
    else:
        print(f"{points} tune points run: {tune['wall']:.1f} s wall on 2 workers including the "
              f"cluster's start {tune.get('start_s', 0.0):.2f} s, {tune['cpu']:.1f} s CPU; "
              f"{tune['ok']} of {points} points ok, batch {tune['batch']}, "
              f"{tune['tasks']} tasks")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--points", type=int, default=10_000)
    ap.add_argument("--plain", type=int, default=100, help="points of the plain loop (a sample)")
    ap.add_argument("--scaling", type=int, default=2_000, help="points of the 1 / 2 worker runs")
    ap.add_argument("--tune-points", "--tune", type=int, default=24, dest="tune",
                    help="tune points run (0: skip; 1000: the issue's 1,000, ~25 min of CPU)")
    ap.add_argument("--tune-total", type=int, default=1_000, help="tune points extrapolated to")
    ap.add_argument("--tune-only", action="store_true", help="only the tune rows")
    args = ap.parse_args()
    print(f"load average before: {' '.join(f'{v:.2f}' for v in os.getloadavg())} "
          f"(1, 5, 15 min), {os.cpu_count()} cores")
    folder = Path(tempfile.mkdtemp(prefix="optnano-bench-sweep-"))
    if args.tune_only:
        _tune_rows(folder, args.tune, args.tune_total)
        print(f"load average after: {' '.join(f'{v:.2f}' for v in os.getloadavg())} (1, 5, 15 min)")
        return
    gains = _gains(folder)
    spec = lambda n, run=("simulate",): _spec(folder, n, gains, list(run))  # noqa: E731
    loop = _loop_time(spec(1))
    plain, plain_cpu = _plain(spec(args.plain + 1), args.plain, folder)
    inproc = _sweep(spec(args.plain), folder, 0)
    one = _sweep(spec(args.scaling), folder, 1)
    two = _sweep(spec(args.scaling), folder, 2)
    big = _sweep(spec(args.points), folder, 2)
    task = _empty_task_overhead()
    head = (f"{'case':58s} {'points':>7s} {'wall s':>9s} {'cpu s':>9s} {'wall ms/pt':>10s} "
            f"{'cpu ms/pt':>10s} {'x loop':>7s}")
    print(head)
    print(_row("compiled loop (kernel only), 1 point", 1, loop, loop, loop))
    print(_row(f"plain Python loop, {args.plain} points timed, x{args.points // args.plain} "
               "extrapolated", args.points, plain * args.points, plain_cpu * args.points, loop))
    print(_row(f"sweep in process (batched), {args.plain} points", args.plain, inproc["wall"],
               inproc["cpu"], loop))
    for name, n, r in ((f"sweep LocalCluster 1 worker, {args.scaling} points", args.scaling, one),
                       (f"sweep LocalCluster 2 workers, {args.scaling} points", args.scaling, two),
                       (f"sweep LocalCluster 2 workers, {args.points} points (incl. start)",
                        args.points, big)):
        print(_row(name, n, r["wall"], r["cpu"], loop))
    over = (big["wall"] * 2 - big["work_s"]) / max(big["tasks"], 1)
    print(f"{args.points}-point sweep (the target: 10000 points < 15 s): {big['wall']:.1f} s wall "
          f"on 2 workers including the cluster's "
          f"start {big.get('start_s', 0):.2f} s (on 2 idle cores); per point "
          f"{big['cpu'] / args.points * 1e3:.3f} ms CPU = {big['cpu'] / args.points / loop:.2f}x "
          "the compiled loop's own time (aim: 1.5x)")
    print(f"plain loop extrapolated to {args.points} points: {plain * args.points:.1f} s wall "
          f"(sweep on 2 workers: {big['wall']:.1f} s, {plain * args.points / big['wall']:.2f}x "
          "faster)")
    print(f"scaling 1 -> 2 workers ({args.scaling} points): {one['wall'] / two['wall']:.2f}x "
          f"wall (start included), {_rate(two) / _rate(one):.2f}x after the start; batch "
          f"{big['batch']} points, {big['tasks']} tasks")
    for name, r in (("1 worker", one), ("2 workers", two), (f"2 workers, {args.points} points", big)):
        print(f"  {name}: CPU a point where it ran {r['work_cpu_s'] / r['points'] * 1e3:.3f} ms "
              f"(wall {r['work_s'] / r['points'] * 1e3:.3f} ms: the rest is waiting for a core); "
              f"the client's CPU {r['client_cpu']:.2f} s (scheduler, results, chunks), start "
              f"{r.get('start_s', 0.0):.2f} s")
    print(f"engine overhead per task: {task * 1e3:.2f} ms (empty tasks), {over * 1e3:.1f} ms "
          f"(the {args.points}-point sweep: (wall x 2 - work) / tasks, start included); work "
          f"per task {big['work_s'] / max(big['tasks'], 1) * 1e3:.0f} ms")
    if args.tune:
        _tune_rows(folder, args.tune, args.tune_total)
    print(f"load average after: {' '.join(f'{v:.2f}' for v in os.getloadavg())} (1, 5, 15 min)")


if __name__ == "__main__":
    sys.exit(main())

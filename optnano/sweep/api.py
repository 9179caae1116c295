"""``optnano.sweep(spec, out=None, scheduler=None)``: a sweep end to end.

spec -> base problem -> points -> controllers designed on the base (unless every point tunes)
-> batches on the engine -> chunks -> ``results.parquet``, ``summary.json``, the report; then,
when the file asks, a robust re-tune on the worst points and the same sweep again
(``DIR/robust/``).
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import pyarrow as pa

from optnano.errors import InputError
from optnano.problem import Problem, bundled_problem_path, load_problem
from optnano.sweep.engine import Backend, Engine, EngineSettings, batch_size, run_batches
from optnano.sweep.evaluate import Design, Evaluator, design_base, evaluate_batch
from optnano.sweep.points import Point, base_hash, make_points
from optnano.sweep.spec import RunStep, SweepSpec, VarySpec, check_sweep_spec, load_sweep_spec, spec_fingerprint
from optnano.sweep.store import ResultStore, rows_table
from optnano.sweep.summary import summary_document

__all__ = ["sweep", "run_sweep", "SweepRun", "Progress"]

#: the most points of the client's timed pilot batch (a sweep of N points times N // 100)
PILOT_MAX = 8

#: the work of one tuned point assumed for its batch size, s (no pilot times it)
TUNE_POINT_S = 1.0

#: called with (points done, points in the sweep) as batches finish
Progress = Callable[[int, int], None]


@dataclass
class SweepRun:
    """A finished sweep: the results table, the summary document, the folder (or None)."""

    table: pa.Table
    summary: dict[str, Any]
    out: Path | None
    robust: "SweepRun | None" = None
    files: list[str] = field(default_factory=list)


@dataclass
class _Setup:
    spec: SweepSpec
    vary: dict[str, VarySpec]
    where: str
    base: Problem
    base_doc: dict[str, Any]
    points: list[Point]
    params: list[str]
    gains: dict[str, Any] | None


def _base(spec: SweepSpec, where: str) -> tuple[Problem, dict[str, Any]]:
    from optnano.yaml_reader import read_yaml

    path = Path(where).parent / spec.base
    if not path.is_file():
        bundled = bundled_problem_path(spec.base)
        if bundled is None:
            raise InputError(f"{where}: field base: {spec.base!r} is neither a problem file "
                             f"(looked for {path}) nor a bundled problem.")
        path = bundled
    problem = load_problem(path)
    return problem, read_yaml(path.read_text(encoding="utf-8"), str(path))


def _setup(spec_in: Any) -> _Setup:
    if isinstance(spec_in, (str, os.PathLike)):
        where = str(spec_in)
        spec, vary = load_sweep_spec(where)
    elif isinstance(spec_in, dict):
        where = str(spec_in.get("__file__", "<sweep>"))
        spec, vary = check_sweep_spec({k: v for k, v in spec_in.items() if k != "__file__"}, where)
    else:
        raise InputError("the sweep spec must be a sweep file's path or its mapping "
                         f"(received {type(spec_in).__name__}).")
    base, doc = _base(spec, where)
    points = make_points(vary, spec.count, spec.seed, base_hash(doc), where)
    gains = None
    if spec.gains is not None:
        from optnano.jsonable import read_json

        gains = read_json(Path(where).parent / spec.gains, "a gains document")
    params = list(points[0].params) if points else []
    if points:  # every path is there in the base (a misspelt path is the file's error)
        from optnano.sweep.points import apply_point

        apply_point(doc, points[0].params, vary, where)
    return _Setup(spec, vary, where, base, doc, points, params, gains)


def _references(s: _Setup) -> list[tuple[str, Any]]:
    from optnano.trajectory.reference import reference_from_trajectory
    from optnano.sweep.evaluate import _trajectory_label
    from optnano.trajectory import trajectory_from_spec

    ts = float(s.base.tune.get("ts_s") or 1e-4)
    chosen = s.spec.trajectories or list(range(1, len(s.base.trajectories) + 1))
    out = []
    for i in chosen:
        if i > len(s.base.trajectories):
            raise InputError(f"{s.where}: field trajectories: {i} is past the base problem's "
                             f"{len(s.base.trajectories)} trajectories.")
        spec = s.base.trajectories[i - 1]
        traj = trajectory_from_spec(spec, ts_s=ts, where=f"{s.base.path}: trajectories[{i - 1}]")
        out.append((_trajectory_label(i - 1, spec), reference_from_trajectory(traj)))
    if any(p.startswith("trajectories.") for p in s.params):
        raise InputError(f"{s.where}: field vary: the trajectories are the sweep's references; "
                         "vary the plant, the stage, tune or mpc instead.")
    return out


def _pilot(ev: Evaluator, todo: list[Point], finished: Callable[..., None],
           info: dict[str, Any]) -> list[Point]:
    """The points computed in this process first, to time a point (``info["point_s"]``); the
    rest.  A batch's points are simulated together (sweep/batched.py), so a point of a batch
    costs less than a point alone: a large sweep times a small batch, not one point.  A sweep
    that tunes every point has no pilot: a tune is about a second of work (its global stage
    alone half of that), so a task is one point either way, and the pilot's points would run
    here one after the other while the workers wait."""
    if RunStep.TUNE in ev.spec.run:
        return todo
    pilot = todo[:1 + min(PILOT_MAX, max(1, len(todo) // 100))]
    if pilot:
        first, _, _ = evaluate_batch(ev, pilot[:1])  # the first call loads what loads once
        finished(first, 0.0, 0.0)
        if len(pilot) > 1:
            second, secs, cpu = evaluate_batch(ev, pilot[1:])
            finished(second, secs, cpu)
            info["point_s"] = secs / (len(pilot) - 1)
    return todo[len(pilot):]


def _compute(ev: Evaluator, todo: list[Point], store: ResultStore | None,
             engine: Engine, total: int, done: int,
             progress: Progress | None) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """Every point of ``todo``: two in this process first (they time a point), the rest in
    batches on the engine; each batch a chunk as it finishes."""
    rows: list[dict[str, Any]] = []
    info: dict[str, Any] = {"backend": engine.settings.backend.value, "computed": len(todo),
                            "skipped": done, "work_s": 0.0, "work_cpu_s": 0.0, "tasks": 0}
    t0 = time.perf_counter()

    def finished(batch_rows: list[dict[str, Any]], secs: float, cpu: float) -> None:
        nonlocal done
        if store is not None:
            store.write_chunk(batch_rows)
        rows.extend(batch_rows)
        info["work_s"] += secs
        info["work_cpu_s"] += cpu
        done += len(batch_rows)
        if progress is not None:
            progress(done, total)

    rest = _pilot(ev, todo, finished, info)
    inproc = engine.settings.backend is Backend.INPROCESS
    workers = 1 if inproc else engine.settings.n_workers()
    point_s = info.get("point_s", TUNE_POINT_S if RunStep.TUNE in ev.spec.run else 0.05)
    size = ev.spec.batch or batch_size(point_s, len(rest), workers)
    info["batch"] = size

    def started(facts: dict[str, Any]) -> None:
        info.update(facts)

    for batch_rows, secs, cpu in run_batches(ev, rest, size, engine, started):
        finished(batch_rows, secs, cpu)
        info["tasks"] += 1
    info["wall_s"] = time.perf_counter() - t0
    return rows, info


def _one_sweep(s: _Setup, design: Design | None, out: Path | None, engine: Engine,
               progress: Progress | None, tag: str = "") -> SweepRun:
    t0 = time.perf_counter()
    ev = Evaluator(s.spec, s.vary, s.base, s.base_doc, design, _references(s), s.where)
    fp = spec_fingerprint(s.spec, s.vary, base_hash(s.base_doc)) + tag
    store = None
    done: set[str] = set()
    earlier: list[Path] = []
    if out is not None:
        store = ResultStore(out, fp, s.params)
        store.open()
        earlier = store.earlier_files()
        done = store.done_ids()
    todo = [p for p in s.points if p.id not in done]
    rows, info = _compute(ev, todo, store, engine, len(s.points), len(s.points) - len(todo),
                          progress)
    wanted = {p.id for p in s.points}
    table = store.assemble(wanted, rows, earlier) if store is not None else rows_table(
        sorted(rows, key=lambda r: r["point_index"]), s.params)
    if store is not None:
        store.write_results(table)
    pareto = (s.spec.pareto.maximize, s.spec.pareto.minimize) if s.spec.pareto else None
    info["time_s"] = time.perf_counter() - t0
    doc = summary_document(table, s.params, {"base": s.base.name, "base_file": s.base.path,
                                             "spec": s.where, "engine": info}, pareto)
    return SweepRun(table, doc, out)


def _sweeps(s: _Setup, folder: Path | None, engine: Engine,
            progress: Progress | None) -> SweepRun:
    """The sweep, and the robust re-tune's sweep when the file asks for it."""
    design = design_base(s.spec, s.base, s.gains)
    run = _one_sweep(s, design, folder, engine, progress)
    if s.spec.robust is not None and design is not None:
        from optnano.sweep.robust import robust_design

        rdesign, chosen = robust_design(s, design, run.table)
        rout = folder / "robust" if folder is not None else None
        run.robust = _one_sweep(s, rdesign, rout, engine, progress, tag="-robust")
        run.summary["robust"] = {"metric": s.spec.robust.metric, "tuned_on": chosen,
                                 "metrics": run.robust.summary["metrics"],
                                 "ok": run.robust.summary["ok"],
                                 "failed": run.robust.summary["failed"]}
    return run


def run_sweep(spec: Any, out: str | os.PathLike[str] | None = None,
              scheduler: str | None = None, workers: int | None = None,
              progress: Progress | None = None, report: bool = True) -> SweepRun:
    """Run a sweep (see :func:`sweep`); returns the table, the summary and the folder.

    Writes ``DIR/results.parquet``, ``DIR/summary.json`` and (``report``) ``DIR/report.html``
    and ``DIR/report.pdf``; with a ``robust`` section, the re-tuned sweep in ``DIR/robust/``.
    """
    import json

    from optnano.atomic import atomic_write
    from optnano.jsonable import to_jsonable

    s = _setup(spec)
    engine = EngineSettings(scheduler, workers)
    if engine.backend is Backend.SCHEDULER:  # before any work: a wrong address is said at once
        from optnano.sweep.engine import check_scheduler

        check_scheduler(str(scheduler))
    folder = Path(out) if out is not None else None
    if folder is not None and folder.exists() and not folder.is_dir():
        raise InputError(f"{folder}: exists and is not a folder; `out` names a folder.")
    with Engine(engine) as eng:  # the cluster starts now, beside the base's design
        run = _sweeps(s, folder, eng, progress)
    if folder is not None:
        atomic_write(folder / "summary.json",
                     json.dumps(to_jsonable(run.summary), indent=2, allow_nan=False) + "\n")
        run.files = ["results.parquet", "summary.json"]
        if report:
            from optnano.sweep.report import write_report

            run.files += write_report(run, folder)
    return run


def sweep(spec: Any, out: str | os.PathLike[str] | None = None, scheduler: str | None = None,
          workers: int | None = None, progress: Progress | None = None) -> pa.Table:
    """Run a sweep: the points of ``spec`` on a Dask cluster, one row per point.

    Parameters
    ----------
    spec : path or mapping
        A sweep file (YAML, :mod:`optnano.sweep.spec`) or its mapping (``base`` relative to the
        current folder, or to ``spec["__file__"]``'s).
    out : path, optional
        The results folder (``results.parquet``, ``summary.json``, the chunks; the report is
        :func:`run_sweep`'s and the command's); a rerun
        into the same folder computes only the points not yet in it.  None: nothing written.
    scheduler : str, optional
        ``tcp://HOST:PORT`` of a running Dask scheduler; default a LocalCluster on 127.0.0.1.
    workers : int, optional
        LocalCluster processes (default one per core); 0 runs every point in this process.
    progress : callable, optional
        Called with (points done, points in the sweep) as batches finish.

    Returns
    -------
    pyarrow.Table
        ``point_id``, ``point_index``, one column per parameter, one per kept metric,
        ``status``, ``message`` (``.to_pandas()`` where pandas is installed).

    Raises
    ------
    InputError
        A bad sweep file or base problem, an unreachable scheduler, an unusable folder.
    SolveError
        The controllers cannot be designed on the base problem.
    """
    return run_sweep(spec, out, scheduler, workers, progress, report=False).table

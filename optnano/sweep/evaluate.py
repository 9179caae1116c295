"""What runs at one point of a sweep, and the row it gives.

The controllers are designed once, on the base problem (:func:`design_base`), unless the sweep
runs ``tune``: then every point is tuned on its own plants (a co-design).  At a point, ``check``
gives the margins of each controller on the point's plants, ``simulate`` runs each controller on
the point's stage along each chosen trajectory (as ``optnano run`` does: the same hold and noise
seed), ``mpc`` the problem's MPC too.  A point that fails (infeasible tuning, a diverging loop,
an impossible parameter) is a row with ``status: failed`` and its message; it never stops the
others.
"""

from __future__ import annotations

import math
import re
import time
import traceback
from dataclasses import dataclass, field
from typing import Any

from optnano.errors import OptnanoError
from optnano.problem import Problem, revise_problem
from optnano.problem_revise import revise_fields
from optnano.sweep.points import Point, apply_point, converted_base
from optnano.sweep.spec import RunStep, SweepSpec, VarySpec

__all__ = ["Design", "Evaluator", "design_base", "evaluate_point", "evaluate_batch",
           "point_row", "failure_message", "check_metrics", "one_run",
           "flatten", "keep_filter", "DEFAULT_KEEP", "Status"]

#: what a sweep keeps when its file says nothing (never wall times: they differ run to run)
DEFAULT_KEEP = ["tune.*.*", "check.*.*", "simulate.*.*.contour.*",
                "simulate.*.*.axes.*.rms_error_m", "simulate.*.*.axes.*.max_error_m",
                "simulate.*.*.axes.*.steady_error_m", "simulate.*.*.axes.*.max_abs_command",
                "simulate.*.*.axes.*.saturated_samples", "simulate.*.*.ellipse.max_deviation_m",
                "simulate.*.*.diverged"]


class Status:
    """A row's ``status``."""

    OK = "ok"
    FAILED = "failed"


@dataclass
class Design:
    """The controllers a point runs: name -> gains document, and the MPC design (or None)."""

    gains: dict[str, dict[str, Any]] = field(default_factory=dict)
    mpc: Any = None


def _trajectory_label(i: int, spec: dict[str, Any]) -> str:
    label = str(spec.get("kind"))
    if label == "poly":
        label += str(spec.get("order"))
    return f"trajectory_{i + 1:02d}_{label}"


def _structures(spec: SweepSpec, problem: Problem) -> list[str]:
    return list(spec.controllers) or [str(problem.tune.get("structure", "lag-lead"))]


def _tune(problem: Problem, structure: str) -> dict[str, Any]:
    """One structure tuned on the problem's true plants (a sweep does not identify)."""
    from optnano.jsonable import to_jsonable
    from optnano.run import tune_problem

    result = tune_problem(problem, problem.plant(), structure)[0]
    return to_jsonable(result.to_dict())  # type: ignore[no-any-return]


def _mpc_design(problem: Problem) -> Any:
    from optnano.errors import ModelError
    from optnano.mpc import design_mpc
    from optnano.mpc.model import check_coupled

    section = problem.section("mpc")
    if section is None or not section.enabled:
        raise ModelError(f"{problem.path}: run: mpc needs an (enabled) mpc: section in the base "
                         "problem.")
    ts = float(problem.tune.get("ts_s") or 1e-4)
    plant = check_coupled(problem.system().system(), str(problem.path))
    return design_mpc(plant, section.settings(ts), source=str(problem.path))


def design_point(spec: SweepSpec, problem: Problem, gains: dict[str, Any] | None = None) -> Design:
    """The controllers tuned (and the MPC designed) on ``problem``; ``gains``: a given
    document instead of tuning."""
    d = Design()
    if gains is not None:
        d.gains[str(gains.get("structure") or "gains")] = gains
    else:
        for s in _structures(spec, problem):
            d.gains[s] = _tune(problem, s)
    if RunStep.MPC in spec.run:
        d.mpc = _mpc_design(problem)
    return d


def design_base(spec: SweepSpec, problem: Problem, gains: dict[str, Any] | None = None) -> Design | None:
    """The controllers designed on the base problem (None when every point tunes its own)."""
    if RunStep.TUNE in spec.run:
        return None
    return design_point(spec, problem, gains)


# -- metrics ------------------------------------------------------------------------------------

def flatten(doc: Any, prefix: str, out: dict[str, float]) -> None:
    """The numbers of a nested summary by dotted path (booleans as 0/1; lists by index)."""
    if isinstance(doc, bool):
        out[prefix] = float(doc)
    elif isinstance(doc, (int, float)):
        out[prefix] = float(doc)
    elif isinstance(doc, dict):
        for k, v in doc.items():
            flatten(v, f"{prefix}.{k}" if prefix else str(k), out)
    elif isinstance(doc, (list, tuple)) and len(doc) <= 8:
        for i, v in enumerate(doc):
            flatten(v, f"{prefix}.{i}", out)


def _pattern(glob: str) -> str:
    parts = []
    for part in glob.split("."):
        if part == "**":
            parts.append(r".+")
        else:
            parts.append("[^.]*".join(re.escape(p) for p in part.split("*")))
    return r"\.".join(parts)


def keep_filter(patterns: list[str]) -> "re.Pattern[str]":
    """One regular expression for the ``keep`` globs (``*``: one level or part, ``**``: any)."""
    return re.compile("^(?:" + "|".join(_pattern(g) for g in (patterns or DEFAULT_KEEP)) + ")$")


def _nearest_zero(vals: list[float]) -> float:
    return min(vals, key=abs)


def _worst_margins(margins: list[dict[str, Any]]) -> dict[str, float]:
    """The worst of each margin over the plants: GM and PM signed as in the gains document
    (negative: |L| above 1 at the phase crossing, the phase beyond -180 deg at the gain
    crossing), the one nearest zero, as each plant's own is chosen among its crossings
    (:class:`~optnano.linsys.margins.LoopMargins`), and their sizes ``gm_abs_db``,
    ``pm_abs_deg`` (what a distribution of margins is read in); the lowest crossover, the
    highest Ms; ``stable`` 1 when the loop is stable on every plant."""
    out: dict[str, float] = {}
    for key, pick in (("gm_db", _nearest_zero), ("pm_deg", _nearest_zero),
                      ("crossover_hz", min), ("ms_db", max)):
        vals = [float(m[key]) for m in margins if isinstance(m.get(key), (int, float))]
        if vals:
            out[key] = pick(vals)
    for key, size in (("gm_db", "gm_abs_db"), ("pm_deg", "pm_abs_deg")):
        if key in out:
            out[size] = abs(out[key])
    out["stable"] = float(all(bool(m.get("stable", True)) for m in margins))
    return out


def _check(problem: Problem, gains: dict[str, Any]) -> dict[str, float]:
    from optnano.tune import check

    loop = gains.get("loop") or {}
    margins = check(gains, problem.plants(), problem.plant_labels(),
                    compute_delay_samples=float(loop.get("compute_delay_samples", 1.0)))
    return _worst_margins([m.to_dict() for m in margins])


# -- one point ----------------------------------------------------------------------------------

@dataclass
class Evaluator:
    """Everything a worker needs for the points of one sweep (it pickles: sent once).

    ``references`` are the chosen trajectories of the base, sampled once (label, Reference).
    """

    spec: SweepSpec
    vary: dict[str, VarySpec]
    base: Problem
    base_doc: dict[str, Any]
    design: Design | None
    references: list[tuple[str, Any]]
    where: str
    resolved: dict[Any, Any] = field(default_factory=dict, repr=False)
    converted: dict[tuple[str, ...], dict[str, Any]] = field(default_factory=dict, repr=False)

    def problem_at(self, point: Point) -> Problem:
        """The base problem with the point's values, checked as at load: field by field
        (:func:`~optnano.problem_revise.revise_fields`), or by whole sections where that
        does not apply or refuses the point (then its message is the one loading gives)."""
        paths = tuple(point.params)
        if paths not in self.converted:  # resonance-written axes as m, b, k: once, not per point
            self.converted[paths] = converted_base(self.base_doc, list(paths), self.where)
        doc, changed = apply_point(self.converted[paths], point.params, self.vary, self.where)
        fast = revise_fields(self.base, doc, point.params)
        return fast if fast is not None else revise_problem(self.base, doc, changed)

    def controllers(self, name: str, gains: dict[str, Any], stage: Any) -> Any:
        """A gains document's per-axis controllers, resolved once per sweep (they depend on
        the document and the axes only)."""
        from optnano.simulate.resolve import resolve_controllers

        if self.design is None or self.design.gains.get(name) is not gains:
            return gains
        key = (name, stage.axes)
        if key not in self.resolved:
            ctrls = resolve_controllers(gains, stage, True, ())
            self.resolved[key] = dict(zip(stage.axes, ctrls)) if isinstance(ctrls, list) else gains
        return self.resolved[key]


def one_run(out: dict[str, float], notes: list[str], prefix: str, run: Any) -> None:
    """One simulation's metrics under ``prefix``; a diverging or unsolvable loop is a result
    (``diverged`` 1, the rest absent), said in the row's message."""
    from optnano.errors import SolveError

    try:
        res = run()
    except SolveError as exc:
        out[f"{prefix}.diverged"] = 1.0
        notes.append(f"{prefix}: {exc}")
        return
    flatten(res.metrics, prefix, out)
    out[f"{prefix}.diverged"] = 0.0


def _simulate(ev: Evaluator, problem: Problem, design: Design, out: dict[str, float],
              notes: list[str]) -> None:
    from optnano.mpc import MpcController
    from optnano.simulate import simulate
    from optnano.simulate.experiments import HOLD_S
    from optnano.simulate.stage import stage_from_problem

    stage = stage_from_problem(problem, inverse_models=False)  # gains and MPC need none
    seed = ev.spec.sim_seed
    for label, ref in ev.references:
        if RunStep.SIMULATE in ev.spec.run:
            for name, gains in design.gains.items():
                ctrl = ev.controllers(name, gains, stage)
                one_run(out, notes, f"simulate.{label}.{name}",
                         lambda: simulate(stage, ctrl, ref, hold_s=HOLD_S, seed=seed))
        if design.mpc is not None:
            one_run(out, notes, f"simulate.{label}.mpc",
                     lambda: simulate(stage, MpcController(design.mpc), ref, seed=seed))


def check_metrics(problem: Problem, design: Design, metrics: dict[str, float]) -> None:
    """``check``: each controller's worst margins over the point's plants, into ``metrics``."""
    for name, g in design.gains.items():
        for k, v in _check(problem, g).items():
            metrics[f"check.{name}.{k}"] = v


def _run_point(ev: Evaluator, point: Point, notes: list[str]) -> dict[str, float]:
    problem = ev.problem_at(point)
    metrics: dict[str, float] = {}
    design = ev.design
    if design is None:  # a co-design: this point's own controllers
        design = design_point(ev.spec, problem)
        for name, g in design.gains.items():
            metrics[f"tune.{name}.objective"] = float(g["objective"]["value"])
            for k, v in _worst_margins(g.get("margins") or []).items():
                metrics[f"tune.{name}.{k}"] = v
    if RunStep.CHECK in ev.spec.run:
        check_metrics(problem, design, metrics)
    if RunStep.SIMULATE in ev.spec.run or RunStep.MPC in ev.spec.run:
        _simulate(ev, problem, design, metrics, notes)
    return metrics


def failure_message(exc: BaseException) -> str:
    """A failed point's message: an optnano error's own words; a bug's type, words and where
    (a bug at one point must not stop the others)."""
    if isinstance(exc, OptnanoError):
        return str(exc)
    tb = traceback.extract_tb(exc.__traceback__)[-1]
    return f"{type(exc).__name__}: {exc} (at {tb.filename}:{tb.lineno})"


def point_row(point: Point, metrics: dict[str, float], status: str, message: str,
              keep: "re.Pattern[str]") -> dict[str, Any]:
    """The row of one point: id, parameters, the kept metrics, status and message."""
    row: dict[str, Any] = {"point_id": point.id, "point_index": point.index, **point.params}
    for k, v in metrics.items():
        if keep.match(k):
            row[k] = v if math.isfinite(v) else float("nan")
    row["status"], row["message"] = status, message
    return row


def evaluate_point(ev: Evaluator, point: Point, keep: "re.Pattern[str]") -> dict[str, Any]:
    """The row of one point: id, parameters, kept metrics, status and message."""
    notes: list[str] = []
    try:
        metrics = _run_point(ev, point, notes)
        status, message = Status.OK, "; ".join(notes)
    except Exception as exc:  # noqa: BLE001 - a failed point is a row
        metrics, status, message = {}, Status.FAILED, failure_message(exc)
    return point_row(point, metrics, status, message, keep)


def evaluate_batch(ev: Evaluator,
                   points: list[Point]) -> tuple[list[dict[str, Any]], float, float]:
    """Every point of a batch, in order; the batch's wall time and CPU time, s (where it ran:
    the CPU time of the process that ran it, so that a worker's share of a core is known).

    A sweep of fixed controllers simulates the batch's points in one compiled call
    (:mod:`optnano.sweep.batched`: the same rows); a co-design tunes point by point.
    """
    from optnano.sweep.batched import batchable, evaluate_batched
    from optnano.threads import one_blas_thread

    t0, c0 = time.perf_counter(), time.process_time()
    keep = keep_filter(ev.spec.keep)
    with one_blas_thread():
        if batchable(ev):
            rows = evaluate_batched(ev, points, keep)
        else:
            rows = [evaluate_point(ev, p, keep) for p in points]
    return rows, time.perf_counter() - t0, time.process_time() - c0

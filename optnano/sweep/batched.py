"""A batch of a sweep's points with fixed controllers, simulated in one compiled call.

When the controllers are designed once (no ``tune`` in ``run``), the points of a batch differ
only in their numbers: each point's problem, ``check`` and stage are built as
:func:`~optnano.sweep.evaluate.evaluate_point` builds them, then every gains controller runs
on all the batch's stages at once (:func:`optnano.simulate.batch.simulate_batch`, one numba
call per trajectory and controller); the MPC, a Python controller, keeps its per-point loop.
The rows are those of :func:`~optnano.sweep.evaluate.evaluate_point`, point by point (the same
metrics, the same messages, the same failures): ``tests/test_sweep.py`` compares them with the
plain API.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any

from optnano.errors import OptnanoError, SolveError
from optnano.sweep.evaluate import (Evaluator, Status, check_metrics, failure_message, flatten,
                                    one_run, point_row)
from optnano.sweep.points import Point
from optnano.sweep.spec import RunStep

__all__ = ["batchable", "evaluate_batched", "SUB_BATCH"]

#: stages per compiled call (bounds the memory of the samples held at once: about 0.3 MB a
#: point of the piezo circle)
SUB_BATCH = 64


@dataclass
class _State:
    """One point on its way to its row."""

    point: Point
    problem: Any = None
    stage: Any = None
    metrics: dict[str, float] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    error: BaseException | None = None


def batchable(ev: Evaluator) -> bool:
    """True when the sweep's points share their controllers and simulate them."""
    return ev.design is not None and RunStep.SIMULATE in ev.spec.run and bool(ev.design.gains)


def _start(ev: Evaluator, point: Point) -> _State:
    """The point's problem, its ``check`` metrics and its stage (or the error that fails it)."""
    from optnano.simulate.stage import stage_from_problem

    st = _State(point)
    try:
        st.problem = ev.problem_at(point)
        if RunStep.CHECK in ev.spec.run and ev.design is not None:
            check_metrics(st.problem, ev.design, st.metrics)
        st.stage = stage_from_problem(st.problem, inverse_models=False)
    except Exception as exc:  # noqa: BLE001 - a failed point is a row
        st.error = exc
    return st


def _record(st: _State, prefix: str, outcome: Any) -> None:
    """A simulation's outcome as :func:`~optnano.sweep.evaluate.one_run` records it: metrics,
    or ``diverged`` 1 and a note for an unsolvable loop; another error fails the point."""
    if isinstance(outcome, SolveError):
        st.metrics[f"{prefix}.diverged"] = 1.0
        st.notes.append(f"{prefix}: {outcome}")
    elif isinstance(outcome, OptnanoError):
        st.error = outcome
    else:
        flatten(outcome.metrics, prefix, st.metrics)
        st.metrics[f"{prefix}.diverged"] = 0.0


def _simulate_all(ev: Evaluator, states: list[_State], label: str, ref: Any) -> None:
    """Every gains controller on every live point along one trajectory, SUB_BATCH stages a
    compiled call."""
    from optnano.simulate.batch import simulate_batch
    from optnano.simulate.experiments import HOLD_S

    assert ev.design is not None
    for name, gains in ev.design.gains.items():
        live = [s for s in states if s.error is None]
        groups: dict[int, tuple[Any, list[_State]]] = {}
        for s in live:  # the controllers resolved per axes: points of the same axes share them
            ctrl = ev.controllers(name, gains, s.stage)
            groups.setdefault(id(ctrl), (ctrl, []))[1].append(s)
        for ctrl, members in groups.values():
            for i in range(0, len(members), SUB_BATCH):
                part = members[i:i + SUB_BATCH]
                outs = simulate_batch([s.stage for s in part], ctrl, ref, hold_s=HOLD_S,
                                      seed=ev.spec.sim_seed, columns=False)
                for s, o in zip(part, outs):
                    _record(s, f"simulate.{label}.{name}", o)


def _mpc(ev: Evaluator, st: _State, label: str, ref: Any) -> None:
    from optnano.mpc import MpcController
    from optnano.simulate import simulate

    assert ev.design is not None
    design = ev.design
    try:
        one_run(st.metrics, st.notes, f"simulate.{label}.mpc",
                lambda: simulate(st.stage, MpcController(design.mpc), ref, seed=ev.spec.sim_seed))
    except Exception as exc:  # noqa: BLE001 - a failed point is a row
        st.error = exc


def evaluate_batched(ev: Evaluator, points: list[Point],
                     keep: "re.Pattern[str]") -> list[dict[str, Any]]:
    """The rows of ``points`` (in order), their simulations batched; equal to
    ``[evaluate_point(ev, p, keep) for p in points]``."""
    from optnano.sweep.evaluate import evaluate_point

    states = [_start(ev, p) for p in points]
    try:
        for label, ref in ev.references:
            _simulate_all(ev, states, label, ref)
            if ev.design is not None and ev.design.mpc is not None:
                for s in states:
                    if s.error is None:
                        _mpc(ev, s, label, ref)
    except Exception:  # noqa: BLE001 - a bug in the batched path: each point on its own
        return [evaluate_point(ev, p, keep) for p in points]
    rows = []
    for s in states:
        if s.error is not None:
            rows.append(point_row(s.point, {}, Status.FAILED, failure_message(s.error), keep))
        else:
            rows.append(point_row(s.point, s.metrics, Status.OK, "; ".join(s.notes), keep))
    return rows

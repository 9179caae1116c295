"""A robust re-tune: the controllers tuned again with the sweep's worst points as extra plants
(every constraint on every plant, the objective the worst case), then the same sweep again.

The worst points are ranked by one kept metric (``robust.metric``); each adds its primary
point's true plants (every axis) to the base problem's tuning plants (multi-model).  The MPC, if any, is not
re-tuned (its model is the nominal one either way): the second sweep runs the re-tuned
controllers only.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pyarrow as pa

from optnano.errors import InputError
from optnano.sweep.evaluate import Design, Evaluator
from optnano.sweep.summary import badness

__all__ = ["worst_points", "robust_design"]


def worst_points(table: pa.Table, metric: str, k: int, larger_is_worse: bool) -> list[str]:
    """The ids of the ``k`` ok points worst in ``metric`` (worst first; a signed margin,
    ``gm_db`` or ``pm_deg``, by its size where smaller is worse:
    :func:`~optnano.sweep.summary.badness`)."""
    if metric not in table.column_names:
        raise InputError(f"robust.metric {metric!r} is not a kept metric; kept: "
                         f"{', '.join(c for c in table.column_names if '.' in c and not c.startswith(('plant.', 'stage.')))}.")
    v = np.array([np.nan if x is None else x for x in table.column(metric).to_pylist()], float)
    ok = np.array([s == "ok" for s in table.column("status").to_pylist()]) & np.isfinite(v)
    idx = np.flatnonzero(ok)
    if idx.size == 0:
        raise InputError(f"robust.metric {metric!r}: no point has a finite value to rank.")
    order = idx[np.argsort(-badness(metric, v[idx], larger_is_worse), kind="stable")][:k]
    ids = table.column("point_id").to_pylist()
    return [ids[i] for i in order]


def robust_design(setup: Any, design: Design, table: pa.Table) -> tuple[Design, list[dict[str, Any]]]:
    """The controllers of ``design`` re-tuned on the base plants plus the worst points'.

    Returns the new design and the chosen points (id, parameters, metric value).
    """
    from optnano.jsonable import to_jsonable
    from optnano.run import tune_problem

    spec = setup.spec.robust
    ids = worst_points(table, spec.metric, spec.worst, spec.larger_is_worse)
    by_id = {p.id: p for p in setup.points}
    ev = Evaluator(setup.spec, setup.vary, setup.base, setup.base_doc, design, [], setup.where)
    extra = []
    chosen = []
    col = table.column(spec.metric).to_pylist()
    row_of = {pid: i for i, pid in enumerate(table.column("point_id").to_pylist())}
    for n, pid in enumerate(ids):
        point = by_id[pid]
        problem = ev.problem_at(point)  # every plant of the point (both axes of a stage)
        extra += [(f"worst{n + 1}:{label}", plant)
                  for label, plant in zip(problem.plant_labels(), problem.plants())]
        chosen.append({"point_id": pid, "parameters": dict(point.params),
                       "value": col[row_of[pid]]})
    out = Design()  # the MPC is not re-tuned: its distribution is the nominal sweep's
    for name in design.gains:
        result = tune_problem(setup.base, setup.base.plant(), name, extra=extra)[0]
        out.gains[name] = to_jsonable(result.to_dict())
    return out, chosen

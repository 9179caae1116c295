"""What a user reads of a sweep: each metric's distribution (percentiles 1, 5, 50, 95, 99, min,
max, the worst point and its parameters), histograms, and the Pareto front of a co-design.

Which end of a metric is worse follows its name: margins (``gm_db``, ``pm_deg`` and their
sizes ``gm_abs_db``, ``pm_abs_deg``), bandwidth (``crossover_hz``), objectives and ``stable``
are worse when smaller; errors, commands, ``ms_db``, saturated samples and ``diverged`` when
larger.  ``gm_db`` and ``pm_deg`` are signed as in the gains document (a negative PM: the phase
beyond -180 deg at that crossing, e.g. a phase-stabilised mode's): the worse is the nearer
zero.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pyarrow as pa

__all__ = ["SCHEMA", "SIGNED_MARGINS", "larger_is_worse", "badness", "size_metric",
           "metric_columns", "distributions", "pareto_front",
           "histogram", "summary_document"]

SCHEMA = "optnano.sweep/1"
PERCENTILES = (1, 5, 50, 95, 99)
_SMALLER_WORSE = ("gm_db", "pm_deg", "gm_abs_db", "pm_abs_deg", "crossover_hz", "objective",
                  "stable")
#: margins kept with their sign: their size is what is worse when smaller
SIGNED_MARGINS = ("gm_db", "pm_deg")


def larger_is_worse(metric: str) -> bool:
    """True when the metric's largest value is its worst (errors), False for margins."""
    return metric.rsplit(".", 1)[-1] not in _SMALLER_WORSE


def badness(metric: str, values: np.ndarray, larger_worse: bool | None = None) -> np.ndarray:
    """How bad each value of ``metric`` is (larger: worse): the value where larger is worse
    (``larger_worse``, by default :func:`larger_is_worse` of the name), else its negative, and
    for a signed margin (:data:`SIGNED_MARGINS`) the negative of its size."""
    v = np.asarray(values, float)
    if larger_is_worse(metric) if larger_worse is None else larger_worse:
        return v
    return -np.abs(v) if metric.rsplit(".", 1)[-1] in SIGNED_MARGINS else -v


def metric_columns(table: pa.Table, params: list[str]) -> list[str]:
    """The metric columns of a results table."""
    fixed = {"point_id", "point_index", "status", "message", *params}
    return [c for c in table.column_names if c not in fixed]


def _values(table: pa.Table, col: str) -> np.ndarray:
    return np.array([np.nan if v is None else v for v in table.column(col).to_pylist()],
                    dtype=float)


def distributions(table: pa.Table, params: list[str]) -> dict[str, dict[str, Any]]:
    """Per metric: count, percentiles, min, max, mean, the worst point (id and parameters);
    a signed margin whose size is also kept names it (``size_metric``: what a reader is shown
    instead)."""
    out: dict[str, dict[str, Any]] = {}
    pvals = {p: _values(table, p) for p in params}
    ids = table.column("point_id").to_pylist()
    columns = metric_columns(table, params)
    for col in columns:
        v = _values(table, col)
        ok = np.isfinite(v)
        if not ok.any():
            out[col] = {"count": 0}
            continue
        w = v[ok]
        pct = np.percentile(w, PERCENTILES)
        idx = np.flatnonzero(ok)
        worst_i = int(idx[np.argmax(badness(col, w))])
        out[col] = {"count": int(ok.sum()),
                    "percentiles": {f"p{p}": float(x) for p, x in zip(PERCENTILES, pct)},
                    "min": float(w.min()), "max": float(w.max()), "mean": float(w.mean()),
                    "worst": {"value": float(v[worst_i]), "point_id": ids[worst_i],
                              "parameters": {p: float(pvals[p][worst_i]) for p in params},
                              "larger_is_worse": larger_is_worse(col)}}
        size = size_metric(col)
        if size in columns:  # read by its size: percentiles of a signed margin mix two sides
            out[col]["size_metric"] = size
    return out


def size_metric(metric: str) -> str | None:
    """The column that holds a signed margin's size (``check.c.pm_deg`` ->
    ``check.c.pm_abs_deg``), None for any other metric."""
    head, _, last = metric.rpartition(".")
    if last not in SIGNED_MARGINS:
        return None
    return f"{head}.{last.replace('_', '_abs_', 1)}" if head else last.replace("_", "_abs_", 1)


def histogram(values: np.ndarray, bins: int = 30) -> dict[str, list[float]]:
    """Counts and edges of the finite values."""
    v = values[np.isfinite(values)]
    if v.size == 0:
        return {"counts": [], "edges": []}
    counts, edges = np.histogram(v, bins=bins)
    return {"counts": [int(c) for c in counts], "edges": [float(e) for e in edges]}


def pareto_front(table: pa.Table, maximize: list[str], minimize: list[str]) -> list[int]:
    """Row numbers of the non-dominated ok points (every metric finite), in row order.

    A point dominates another when it is no worse in every metric and better in one.
    """
    cols = [*maximize, *minimize]
    missing = [c for c in cols if c not in table.column_names]
    if missing:
        return []
    M = np.column_stack([_values(table, c) * (-1.0 if c in maximize else 1.0) for c in cols])
    rows = np.flatnonzero(np.all(np.isfinite(M), axis=1))
    front = []
    for i in rows:
        le = np.all(M[rows] <= M[i], axis=1)
        lt = np.any(M[rows] < M[i], axis=1)
        if not np.any(le & lt):
            front.append(int(i))
    return front


def summary_document(table: pa.Table, params: list[str], info: dict[str, Any],
                     pareto: tuple[list[str], list[str]] | None = None) -> dict[str, Any]:
    """``summary.json`` (``optnano.sweep/1``)."""
    status = table.column("status").to_pylist()
    doc: dict[str, Any] = {"schema": SCHEMA, **info,
                           "points": len(status), "ok": status.count("ok"),
                           "failed": status.count("failed"), "parameters": params,
                           "metrics": distributions(table, params)}
    failed = [(i, m) for i, (s, m) in enumerate(zip(status, table.column("message").to_pylist()))
              if s == "failed"]
    if failed:
        ids = table.column("point_id").to_pylist()
        doc["failures"] = [{"point_id": ids[i], "message": m} for i, m in failed[:20]]
    if pareto is not None:
        maximize, minimize = pareto
        front = pareto_front(table, maximize, minimize)
        ids = table.column("point_id").to_pylist()
        doc["pareto"] = {"maximize": maximize, "minimize": minimize, "points": [
            {"point_id": ids[i],
             "parameters": {p: _finite(table.column(p)[i].as_py()) for p in params},
             "metrics": {c: _finite(table.column(c)[i].as_py()) for c in [*maximize, *minimize]}}
            for i in front]}
    return doc


def _finite(v: Any) -> Any:
    return None if v is None or (isinstance(v, float) and not math.isfinite(v)) else v

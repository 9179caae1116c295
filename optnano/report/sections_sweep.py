"""The sweep section of the report: a folder that holds a sweep's results.

A folder ``optnano sweep`` wrote has ``summary.json`` (schema ``optnano.sweep/1``) and
``results.parquet`` (one row per point; after a robust re-tune, ``robust/`` holds the same for
the re-tuned design).  :func:`sweep_report` turns it into the report's content (paragraphs,
tables, figures), which :func:`optnano.report.build.write_report` renders as HTML and PDF like
every other report: ``optnano report DIR`` and ``optnano sweep`` write it by that one path.

What it shows: the points (ok, failed, where they ran); the Pareto front of a co-design;
histograms of the tracking errors and margins, the controllers of one trajectory overlaid (and
after a robust re-tune the nominal and the re-tuned design, solid and dashed); each kept metric's
percentiles; the worst case of each metric with its point's parameters.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from optnano.errors import InputError
from optnano.report.content import FigureBlock, Para, Report, Section, TableBlock, fmt
from optnano.report.figbase import FIG_WIDTH_IN, new_figure

__all__ = ["SWEEP_SCHEMA", "sweep_summary", "sweep_report", "sweep_section", "figure_groups"]

SWEEP_SCHEMA = "optnano.sweep/1"
#: the metrics drawn first, by their last parts
_FIRST = ("contour.max_error_m", "contour.rms_error_m", "ellipse.max_deviation_m", "gm_abs_db",
          "pm_abs_deg", "gm_db", "pm_deg", "ms_db", "crossover_hz", "objective")
MAX_FIGURES = 8
_PCT = (1, 5, 50, 95, 99)


def sweep_summary(folder: Path) -> dict[str, Any] | None:
    """The sweep summary of ``folder`` (None when it holds none: no ``summary.json`` of schema
    ``optnano.sweep/1``).

    Raises
    ------
    InputError
        A sweep summary without its ``results.parquet`` beside it.
    """
    path = Path(folder) / "summary.json"
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        return None
    if not (isinstance(doc, dict) and doc.get("schema") == SWEEP_SCHEMA):
        return None
    if not (Path(folder) / "results.parquet").is_file():
        raise InputError(f"{path}: a sweep summary, but {Path(folder) / 'results.parquet'} is "
                         "missing (the sweep's rows); run the sweep again into this folder.")
    return doc


def _table(folder: Path) -> Any:
    import pyarrow.parquet as pq

    path = folder / "results.parquet"
    try:
        return pq.read_table(path)
    except (OSError, ValueError) as exc:
        raise InputError(f"{path}: not a readable Parquet file ({exc}).") from None


def _group_key(metric: str) -> tuple[str, str, str] | None:
    """(figure title, series name, what) for a metric: the controllers of one quantity share a
    figure."""
    parts = metric.split(".")
    if parts[0] == "simulate" and len(parts) >= 4:
        rest = ".".join(parts[3:])
        return f"{parts[1]}: {rest}", parts[2], rest
    if parts[0] in ("check", "tune") and len(parts) == 3:
        return f"{parts[0]}: {parts[2]}", parts[1], parts[2]
    return None


def _shown(summary: dict[str, Any]) -> list[str]:
    """The metrics a reader is shown: those with values, a signed margin whose size is kept
    (``size_metric``) left to its size (its percentiles mix both sides of -180 deg)."""
    return [n for n, m in summary["metrics"].items()
            if m.get("count") and not m.get("size_metric")]


def figure_groups(metrics: list[str]) -> list[tuple[str, dict[str, str], str]]:
    """The histogram figures: (title, series -> metric, quantity), the most telling first."""
    groups: dict[str, tuple[dict[str, str], str]] = {}
    for m in metrics:
        key = _group_key(m)
        if key is None or key[2].endswith(("diverged", "stable", "saturated_samples")):
            continue
        title, series, what = key
        groups.setdefault(title, ({}, what))[0][series] = m

    def rank(item: tuple[str, tuple[dict[str, str], str]]) -> int:
        what = item[1][1]
        return next((i for i, f in enumerate(_FIRST) if what.endswith(f)), len(_FIRST))

    ordered = sorted(groups.items(), key=rank)
    return [(t, s, w) for t, (s, w) in ordered][:MAX_FIGURES]


def _scale(what: str, values: np.ndarray | None = None) -> tuple[float, str]:
    """(factor, unit) to draw a metric in: lengths in nm, um or mm by their size."""
    if what.endswith("_m") or ("_m." in what and what.rsplit(".", 1)[-1].isdigit()):
        big = float(np.nanmax(np.abs(values))) if values is not None and np.isfinite(values).any() else 0.0
        if big >= 1e-4:
            return 1e3, "mm"
        if big >= 1e-7:
            return 1e6, "um"
        return 1e9, "nm"
    for end, unit in (("_db", "dB"), ("_deg", "deg"), ("_hz", "Hz")):
        if what.endswith(end):
            return 1.0, unit
    return 1.0, ""


def _label(name: str, unit: str) -> str:
    short = ".".join(name.split(".")[-2:]) if name.count(".") > 1 else name
    return f"{short} [{unit}]" if unit else short


def _col(table: Any, name: str) -> np.ndarray:
    return np.array([np.nan if v is None else v for v in table.column(name).to_pylist()], float)


def _hist(fig: Any, title: str, series: dict[str, str], what: str,
          tables: list[tuple[str, Any]]) -> Any:
    """One quantity's histogram: a colour per controller, a line style per design (solid: the
    nominal design, dashed: the robust re-tune); log-spaced when the values span decades."""
    fig = new_figure(fig, 2.5)
    raw = [(name, style, label, _col(t, m)) for (label, t), style in zip(tables, ("-", "--"))
           for name, m in series.items() if m in t.column_names]
    allv = np.concatenate([d for *_, d in raw]) if raw else np.array([np.nan])
    k, unit = _scale(what, allv)
    ax = fig.add_subplot(111)
    finite = allv[np.isfinite(allv)] * k
    colours = {name: f"C{i}" for i, name in enumerate(series)}
    if finite.size:
        lo, hi = float(finite.min()), float(finite.max())
        spread = lo > 0 and hi / lo > 30
        edges = np.geomspace(lo, hi, 31) if spread else np.histogram_bin_edges(finite, bins=30)
        for name, style, label, d in raw:
            v = d[np.isfinite(d)] * k
            ax.hist(v, bins=list(edges), histtype="step", linewidth=1.4, linestyle=style,
                    color=colours[name], label=f"{name}{label}")
        if spread:
            ax.set_xscale("log")
        ax.legend(fontsize=7, loc="best")
    ax.set_xlabel(_label(what, unit))
    ax.set_ylabel("points")
    ax.set_title(title)
    fig.subplots_adjust(left=0.09, right=0.98, bottom=0.2, top=0.88)
    return fig


def _pareto(fig: Any, table: Any, summary: dict[str, Any]) -> Any:
    """The first maximised metric across, the first minimised up (log), the rest as colour."""
    fig = new_figure(fig, 3.4)
    par = summary["pareto"]
    x, y = par["maximize"][0], par["minimize"][0]
    others = [c for c in [*par["maximize"], *par["minimize"]] if c not in (x, y)]
    X0, Y0 = _col(table, x), _col(table, y)
    kx, ux = _scale(x, X0)
    ky, uy = _scale(y, Y0)
    X, Y = X0 * kx, Y0 * ky
    ax = fig.add_subplot(111)
    if others:
        C0 = _col(table, others[0])
        kc, uc = _scale(others[0], C0)
        sc = ax.scatter(X, Y, c=C0 * kc, s=22, cmap="viridis", label="points")
        cb = fig.colorbar(sc, ax=ax)
        cb.set_label(_label(others[0], uc), fontsize=7)
        cb.ax.tick_params(labelsize=7)
    else:
        ax.scatter(X, Y, s=22, label="points")
    ids = table.column("point_id").to_pylist()
    front = {p["point_id"] for p in par["points"]}
    fi = sorted((i for i, pid in enumerate(ids) if pid in front), key=lambda i: X[i])
    ax.plot(X[fi], Y[fi], "o", mfc="none", ms=11, mew=1.5, color="C3", label="Pareto front")
    if np.all(Y[np.isfinite(Y)] > 0):
        ax.set_yscale("log")
    ax.set_xlabel(_label(x, ux))
    ax.set_ylabel(_label(y, uy))
    ax.legend(fontsize=7)
    ax.set_title("co-design: " + ", ".join(f"{_label(c, '')} up" for c in par["maximize"]) + "; "
                 + ", ".join(f"{_label(c, '')} down" for c in par["minimize"]))
    fig.subplots_adjust(left=0.1, right=0.97, bottom=0.15, top=0.9)
    return fig


def _short(k: str) -> str:
    return k.rsplit(".", 2)[-2] + "." + k.rsplit(".", 1)[-1] if k.count(".") > 1 else k


def _breakable(name: str) -> str:
    """A dotted metric name that may wrap after its dots (a zero-width space after each)."""
    return name.replace(".", ".\u200b")


def _percentile_rows(summary: dict[str, Any]) -> list[list[str]]:
    rows = []
    for name in _shown(summary):
        m = summary["metrics"][name]
        p = m["percentiles"]
        rows.append([_breakable(name), str(m["count"]), *(fmt(p[f"p{q}"]) for q in _PCT),
                     fmt(m["min"]), fmt(m["max"])])
    return rows


def _worst_rows(summary: dict[str, Any]) -> list[list[str]]:
    rows = []
    for name in _shown(summary):
        w = summary["metrics"][name]["worst"]
        params = ", ".join(f"{_short(k)} = {fmt(v)}" for k, v in w["parameters"].items())
        rows.append([_breakable(name), fmt(w["value"]), str(w["point_id"])[:12], params])
    return rows


def _intro(summary: dict[str, Any]) -> list[Para]:
    s, e = summary, summary.get("engine", {})
    out = [Para(f"Sweep of {s.get('base')} ({s.get('base_file')}), sweep file {s.get('spec')}: "
                f"{s['points']} points, {s['ok']} ok, {s['failed']} failed."),
           Para(f"Engine: {e.get('backend')} backend, {e.get('workers')} workers, "
                f"{e.get('tasks')} tasks of {e.get('batch')} points; {e.get('computed')} "
                f"computed, {e.get('skipped')} already in the folder; {fmt(e.get('time_s'))} s.",
                "note")]
    if "robust" in s:
        r = s["robust"]
        out.append(Para(f"Robust re-tune: the controllers tuned again with the "
                        f"{len(r['tuned_on'])} worst points of {r['metric']} as extra plants; "
                        f"the same points swept again ({r['ok']} ok, {r['failed']} failed). "
                        "Solid lines: the nominal design; dashed: the re-tuned one."))
    for f in s.get("failures", [])[:5]:
        out.append(Para(f"failed point {f['point_id']}: {f['message']}", "warn"))
    return out


def sweep_section(folder: Path, summary: dict[str, Any]) -> Section:
    """The sweep's section: intro, percentiles, worst cases, Pareto front, histograms."""
    table = _table(folder)
    sec = Section("sweep", "Sweep: distributions over the points", list(_intro(summary)))
    tables: list[tuple[str, Any]] = [("", table)]
    robust = summary.get("robust")
    if robust is not None and (folder / "robust" / "results.parquet").is_file():
        tables = [(" (nominal)", table), (" (robust re-tune)", _table(folder / "robust"))]
    head = ["metric", "n", *(f"p{q}" for q in _PCT), "min", "max"]
    sec.blocks.append(TableBlock(head, _percentile_rows(summary), "Percentiles of each kept "
                                 "metric over the points (lengths in m, frequencies in Hz, "
                                 "margins in dB and deg, commands in the actuator's unit; a "
                                 "signed margin by its size, *_abs_*)" +
                                 (", nominal design." if robust else "."), key="sweep-percentiles"))
    if robust is not None:
        sec.blocks.append(TableBlock(head, _percentile_rows(robust), "The same after the robust "
                                     "re-tune.", key="sweep-percentiles-robust"))
    sec.blocks.append(TableBlock(["metric", "worst", "point", "its parameters"],
                                 _worst_rows(summary), "The worst case of each metric (largest "
                                 "error, smallest margin or bandwidth) and its point's values.",
                                 key="sweep-worst"))
    if summary.get("pareto", {}).get("points"):
        sec.blocks.append(FigureBlock(
            "sweep-pareto", f"The Pareto front ({len(summary['pareto']['points'])} points "
            "circled) over every point of the sweep.",
            lambda fig=None: _pareto(fig, table, summary), FIG_WIDTH_IN, 3.4))
    for i, (title, series, what) in enumerate(figure_groups(_shown(summary))):
        sec.blocks.append(FigureBlock(
            f"sweep-hist-{i + 1}", f"Histogram over the points: {title}.",
            lambda fig=None, t=title, s=series, w=what: _hist(fig, t, s, w, tables),
            FIG_WIDTH_IN, 2.5))
    return sec


def sweep_report(folder: Path, summary: dict[str, Any], provenance: Section) -> Report:
    """The report of a sweep folder: its section, then ``provenance``."""
    report = Report(f"optnano report: sweep of {summary.get('base', folder.name)}",
                    f"{summary['points']} points, {summary['ok']} ok, {summary['failed']} failed "
                    f"— {folder}", [sweep_section(folder, summary), provenance])
    report.number_figures()
    return report

"""The human-readable summary of an ``optnano run`` (``summary.txt`` and what the command
prints): one line per step, the simulations, the seeds' figures beside them, the MPC runs."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from optnano.linsys.margin_text import margins_text
from optnano.units import value_text

if TYPE_CHECKING:
    from optnano.run.result import RunResult

__all__ = ["summary_text"]


def _f(v: float, unit: str = "") -> str:
    return f"{v:.4g}{(' ' + unit) if unit else ''}"


def _mpc_lines(m: dict[str, Any] | None) -> list[str]:
    """summary.txt lines of the mpc step (none without one)."""
    if not m:
        return []
    b = m.get("bounds", {})
    out = [f"  mpc       {m.get('name')}: axes {', '.join(m.get('axes', []))}, Ts {m.get('ts_s')} s, "
           f"horizon {m.get('horizon')}, {m.get('solver')}, u in [{b.get('umin')}, {b.get('umax')}] V, "
           f"|du| <= {b.get('dumax')} V/sample; simulated on the stage:"]
    for r in m.get("runs", []):
        errs = ", ".join(f"{a} {1e9 * v:.3g} nm" for a, v in (r.get("max_errors_m") or {}).items())
        contour = r.get("rms_contour_m")
        ctime = (r.get("controller_time_us") or {}).get("median")
        qp = r.get("qp") or {}
        out.append(f"            {r['trajectory']}: max error {errs}"
                   + (f", RMS contour {1e9 * contour:.3g} nm" if contour is not None else "")
                   + (f", step {ctime:.3g} us (median)" if ctime is not None else "")
                   + (f", QP held {qp.get('held', 0)}, inexact {qp.get('inexact', 0)}" if qp else "")
                   + (f", unconstrained {qp['unconstrained']}" if "unconstrained" in qp else ""))
    return out


def summary_text(result: RunResult) -> str:
    """The human-readable summary of a run."""
    d = {s.name: s.summary for s in result.steps}
    lines = [f"optnano run: {result.problem} ({result.title})"]
    m = d.get("measure", {})
    lines.append(f"  measure   {m.get('points')} points, {_f(m.get('fmin_hz', 0))} to "
                 f"{_f(m.get('fmax_hz', 0))} Hz, {m.get('quantity')}: {m.get('origin')}")
    i = d.get("identify", {})
    prm = i.get("parameters", {})
    if "modes" in prm:
        ptxt = ", ".join(f"{_f(md['fn_hz'], 'Hz')} (zeta {md['zeta']:.3g})" for md in prm["modes"])
    else:
        ptxt = ", ".join(f"{k} {_f(v)}" for k, v in prm.items() if not isinstance(v, (list, dict)))
    lines.append(f"  identify  {i.get('model')}: {ptxt}; nrmse {_f(i.get('nrmse', np.nan))} "
                 f"(robust {_f(i.get('robust_nrmse', np.nan))}), {i.get('status')}")
    if "error_rel" in i:
        lines.append("            vs the true plant: " + ", ".join(
            f"{k} {100 * v:+.3f} %" for k, v in i["error_rel"].items()))
    t = d.get("tune", {})
    items = [f"{k} {_f(v)}" for k, v in (t.get("parameters") or {}).items()
             if isinstance(v, (int, float))]
    row = f"  tune      {t.get('structure')} at Ts {t.get('ts_s')} s:"
    for it in items:  # wrapped to about 100 columns
        if len(row) + len(it) + 2 > 100:
            lines.append(row + ",")
            row = "           "
        row += (" " if row.endswith(":") or not row.strip() else ", ") + it
    lines.append(row)
    for mg in t.get("margins") or []:  # distances from the critical point, crossing, side
        lines.append(f"            {mg.get('plant')}: {margins_text(mg)}")
    lines += [f"            note: {n}" for n in t.get("notes") or []]
    chk = t.get("check_on_data")
    if chk:  # the gains document checked on the measured FRF, as tune --check does
        lines.append(f"  check     on the data {chk['band_hz'][0]:g}-{chk['band_hz'][1]:g} Hz: "
                     + ("meets " + ", ".join(chk["bounds"]) if chk["meets"] else
                        "MISSES: " + "; ".join(chk["misses"]))
                     + f"; {chk['stability']}")
        lines += [f"  WARNING   {w}" for w in chk.get("warnings", [])]
    e = d.get("export", {})
    lines.append(f"  export    {e.get('name')}: " + ", ".join(
        next(s.files for s in result.steps if s.name == "export")))
    tr = d.get("trajectory", {})
    for row in tr.get("trajectories", []):
        lines.append(f"  trajectory {row['file']}: {row.get('kind')}, "
                     f"{_f(row.get('duration_s', np.nan), 's')}, {row.get('samples')} samples")
    lines += _simulate_lines(d.get("simulate", {}))
    lines += _mpc_lines(d.get("mpc"))
    lines.append(f"  wrote {result.out_dir}/: " + ", ".join(
        f for s in result.steps for f in s.files))
    if result.removed:
        lines.append("  removed the earlier run's " + ", ".join(result.removed))
    return "\n".join(lines)


def _simulate_lines(sim: dict[str, Any]) -> list[str]:
    """summary.txt lines of the simulate step: one per run, then the seeds' figures beside ours."""
    lines = []
    listed = sim.get("runs", [])
    others = [*sim.get("other_axis_free", []), *sim.get("feedforward", [])]
    for r in [*listed, *(f for f in others if f not in listed)]:
        m = r.get("metrics", {})
        label = (r["controller"] + ("+feedforward" if r.get("feedforward") else "")
                 + (f" ({r['variant']})" if r.get("variant") else ""))
        if m.get("diverged"):
            lines.append(f"  simulate  {r['trajectory']}, {label}: DIVERGED ({m.get('message')})")
            continue
        errs = ", ".join(f"{a} max {_f(v['max_error_m'], 'm')} (steady {_f(v['steady_error_m'], 'm')})"
                         for a, v in m.get("axes", {}).items())
        lines.append(f"  simulate  {r['trajectory']}, {label}: {errs}")
    lines += [f"  WARNING   {w}" for w in sim.get("warnings", [])]
    rows = sim.get("seed_comparison") or []
    if rows:
        lines.append("  the seeds' figures beside the simulated ones:")
        lines += comparison_text(rows)
    return lines


def _value(v: float | None, unit: str) -> str:
    """A seed row's value in its unit: lengths in nm or um, ratios in %."""
    return value_text(v, unit, lambda x: f"{x:.4g}", ratio=lambda x: f"{x:.3g}")


def comparison_text(rows: list[dict[str, Any]]) -> list[str]:
    """The seed comparison (``steps.simulate.seed_comparison``) as text: per row the figure, what
    it measures, the paper's value, each reading's simulated value, and the verdict (with the
    assumption it depends on, or why it is a constraint)."""
    lines = []
    bound = {"below": "<", "about": "~", "above": ">"}
    for r in rows:
        unit = str(r.get("unit", "m"))
        seed = r.get("seed", r.get("seed_m"))
        verdict = str(r["verdict"])
        kind = str(r.get("kind", "reproduction"))
        tag = verdict if kind in ("reproduction", verdict) else f"{verdict} ({kind})"
        lines.append(f"    {r.get('figure', '')}: {r['experiment']}: paper "
                     f"{bound.get(str(r['seed_says']), '')}{_value(seed, unit)} -> {tag}")
        for rd in r.get("readings") or [{"reading": "simulated", "value": r.get("simulated_m")}]:
            mark = "ok" if rd.get("meets") else "--"
            if rd.get("cause_off"):
                mark = "[cause off]" if rd.get("meets") else "[cause off, still --]"
            note = f" ({rd['note']})" if rd.get("note") else ""
            lines.append(f"        {mark} {_value(rd.get('value'), unit):>10s}  "
                         f"{rd['reading']}{note}"[:160])
        if kind != "reproduction" and r.get("assumption"):
            lines.append(f"        {kind}: {r['assumption']}"[:220])
        elif verdict == "depends on an assumption" and r.get("assumption"):
            lines.append(f"        depends on: {r['assumption']}"[:220])
        if verdict == "not reproduced" and r.get("cause"):
            lines.append(f"        cause: {r['cause']}"[:220])
    return lines

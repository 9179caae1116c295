"""The report's first section: the results at a glance.

An engineer opening the report asks first whether the loop meets its margins, how well each
controller tracked, and how the run compares with the seed; the problem's inputs come last.
This section answers the three from the folder's documents, and says what the folder lacks.
"""

from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

from optnano.linsys.margin_text import margins_text
from optnano.report.content import Para, Section, TableBlock, fmt
from optnano.report.rundir import RunFolder, SimRun

__all__ = ["results_section", "bound_failures", "nm", "tracking_rows"]


def nm(v: Any) -> str:
    """A length in m as nanometres (4 significant digits), or a dash."""
    if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
        return "—"
    return fmt(float(v) * 1e9)


def bound_failures(m: Mapping[str, Any], cons: Mapping[str, Any]) -> list[str]:
    """The constraints one plant's loop misses, each with by how much (empty: it meets all)."""
    out = []
    gm, pm, ms = m.get("gm_db"), m.get("pm_deg"), m.get("ms_db")
    if m.get("stable") is False:
        out.append("closed loop unstable")
    if isinstance(cons.get("gm_db"), (int, float)) and isinstance(gm, (int, float)) \
            and abs(gm) < cons["gm_db"] - 1e-9:
        out.append(f"GM {abs(gm):.3g} dB < {cons['gm_db']:.3g} dB "
                   f"(short by {cons['gm_db'] - abs(gm):.2g} dB)")
    if isinstance(cons.get("pm_deg"), (int, float)) and isinstance(pm, (int, float)) \
            and abs(pm) < cons["pm_deg"] - 1e-9:
        out.append(f"PM {abs(pm):.3g}° < {cons['pm_deg']:.3g}° "
                   f"(short by {cons['pm_deg'] - abs(pm):.2g}°)")
    if isinstance(cons.get("ms_db"), (int, float)) and isinstance(ms, (int, float)) \
            and ms > cons["ms_db"] + 1e-9:
        out.append(f"Ms {ms:.3g} dB > {cons['ms_db']:.3g} dB (over by {ms - cons['ms_db']:.2g} dB)")
    return out


def _loop_rows(gains: Mapping[str, Any]) -> tuple[list[list[str]], list[bool]]:
    cons = gains.get("constraints") or {}
    rows, flags = [], []
    for m in gains.get("margins") or []:
        fails = bound_failures(m, cons)
        rows.append([str(m.get("plant")), margins_text(m), "meets every bound" if not fails
                     else "; ".join(fails)])
        flags.append(bool(fails))
    return rows, flags


def _worst_axis(r: SimRun, key: str) -> float | None:
    vals = [m.get(key) for m in (r.metrics.get("axes") or {}).values()
            if isinstance(m.get(key), (int, float))]
    return max(vals) if vals else None


def _saturated(r: SimRun) -> int | None:
    vals = [m.get("saturated_samples") for m in (r.metrics.get("axes") or {}).values()
            if isinstance(m.get("saturated_samples"), int)]
    return sum(vals) if vals else None


def tracking_rows(runs: Sequence[SimRun], command_unit: str) -> tuple[list[list[str]], list[bool]]:
    """One row per simulation: the worst axis's errors in nm, the contour RMS, the largest
    command and the saturated samples; flagged when any sample saturated."""
    rows, flags = [], []
    for r in runs:
        contour = r.metrics.get("contour") or {}
        sat = _saturated(r)
        cmd = _worst_axis(r, "max_abs_command")
        rows.append([r.trajectory, r.label, nm(_worst_axis(r, "max_error_m")),
                     nm(_worst_axis(r, "rms_error_m")), nm(_worst_axis(r, "steady_error_m")),
                     nm(contour.get("rms_error_m")),
                     f"{fmt(cmd)} {command_unit}" if cmd is not None else "—",
                     "—" if sat is None else str(sat)])
        flags.append(bool(sat))
    return rows, flags


def _seed_paragraph(run: RunFolder) -> Para | None:
    rows = run.step("simulate").get("seed_comparison") or []
    if not rows:
        return None
    counts: dict[str, int] = {}
    for row in rows:
        v = str(row.get("verdict", "—"))
        counts[v] = counts.get(v, 0) + 1
    parts = ", ".join(f"{n} {v}" for v, n in counts.items())
    missed = [str(row.get("experiment")) for row in rows
              if str(row.get("verdict", "")).startswith("not")]
    text = f"The seed's published figures beside this run's: {len(rows)} compared, {parts}."
    if missed:
        text += " Not reproduced: " + "; ".join(missed) + " (causes in the seed section)."
    return Para(text)


def results_section(run: RunFolder) -> Section:
    """The loop's margins against their bounds, every simulation's errors, the seed verdicts
    and what the folder lacks, before any input."""
    sec = Section("results", "Results")
    for note in run.notes:
        sec.blocks.append(Para(note, "warn"))
    if run.origin == "documents":
        sec.blocks.append(Para("This folder was not written by optnano run: the report shows the "
                               "documents it found by their content (models, gains and MPC "
                               "documents by schema, CSVs by their header).", "note"))
    if run.gains:
        rows, flags = _loop_rows(run.gains)
        if rows:
            sec.blocks.append(TableBlock(
                ["plant", "margins (worst crossing of each kind, in words)", "bounds"], rows,
                f"The {run.gains.get('structure')} loop on every plant against its bounds.",
                flags, "misses a bound", key="results-loop"))
    notes = run.step("tune").get("notes") or []
    if notes:  # the tuner's words on its design, listed in The controller
        sec.blocks.append(Para(f"The tuner has {len(notes)} note(s) on this design (listed under "
                               f"The controller); the first: {notes[0]}", "note"))
    chk = run.step("tune").get("check_on_data")
    if isinstance(chk, Mapping):  # the loop checked on the measured FRF, as tune --check does
        sec.blocks.append(Para(f"Checked on the measured data ({chk.get('stability', '')}): "
                               + ("meets " + ", ".join(chk.get("bounds") or []) if chk.get("meets")
                                  else "MISSES: " + "; ".join(chk.get("misses") or [])) + "."))
        for w in chk.get("warnings") or []:
            sec.blocks.append(Para(f"Warning: {w}.", "warn"))
    plain = [r for r in run.sims if not r.variant]
    order = list(dict.fromkeys(r.trajectory for r in plain))
    plain.sort(key=lambda r: order.index(r.trajectory))  # stable: controllers keep their order
    if plain:
        unit = ((run.gains or {}).get("units") or {}).get("command") or "V"
        rows, flags = tracking_rows(plain, unit)
        sec.blocks.append(TableBlock(
            ["trajectory", "controller", "max |e| [nm]", "RMS e [nm]", "steady [nm]",
             "contour RMS [nm]", "max |command|", "saturated samples"], rows,
            "Every simulation: the worst axis's errors (true position), the contour error of "
            "two-axis paths, the largest command and the samples at the actuator's limit.",
            flags, "saturated", key="results-tracking"))
    seed = _seed_paragraph(run)
    if seed is not None:
        sec.blocks.append(seed)
    if len(sec.blocks) == 0:
        sec.blocks.append(Para("The folder has no loop and no simulation to summarise.", "note"))
    return sec

"""The motion half of the report: the trajectories and the simulations."""

from __future__ import annotations

import re
from functools import partial
from typing import Any, Mapping

import numpy as np

from optnano.report.content import FigureBlock, Para, Section, TableBlock, fmt
from optnano.report.rundir import RunFolder, SimRun

__all__ = ["trajectory_section", "simulation_section", "sim_rows", "seed_bounds"]


def trajectory_section(run: RunFolder) -> Section:
    """Every trajectory file: position, velocity, acceleration and jerk, with their peaks."""
    from optnano.report.fig_time import TRAJECTORIES_HEIGHT_IN, plot_trajectories

    sec = Section("trajectories", "The trajectories")
    rows_by_file = {r.get("file"): r for r in run.step("trajectory").get("trajectories", [])}
    if not run.trajectories:
        why = _no_motion(run)
        sec.blocks.append(Para(f"No trajectories: {why}." if why else
                               "No trajectory files in the folder.", "note" if why else "warn"))
        return sec
    rows = []
    for name, cols in run.trajectories.items():
        info: Mapping[str, Any] = rows_by_file.get(name, {})
        t = cols.get("t", np.zeros(1))
        peaks = []
        for pre in ("", "v", "a", "j"):
            vals = [float(np.max(np.abs(cols[f"{pre}{a}"]))) for a in ("x", "y") if f"{pre}{a}" in cols]
            peaks.append(fmt(max(vals)) if vals else "—")
        ts = float(t[1] - t[0]) if t.size > 1 else float("nan")
        rows.append([name, str(info.get("kind", "")), fmt(float(t[-1]) if t.size else None),
                     str(t.size), fmt(ts), *peaks])
    sec.blocks.append(TableBlock(["file", "kind", "duration [s]", "samples", "Ts [s]",
                                  "max |pos| [m]", "max |vel| [m/s]", "max |acc| [m/s²]",
                                  "max |jerk| [m/s³]"], rows,
                                 "The trajectory files (derivatives analytic, as written).",
                                 key="trajectories"))
    sec.blocks.append(FigureBlock(
        "trajectories", "Every trajectory: position, velocity, acceleration and jerk, each curve "
        "divided by its own peak (the peaks are in the table); x solid, y dashed.",
        partial(plot_trajectories, dict(run.trajectories)), 7.0, TRAJECTORIES_HEIGHT_IN))
    return sec


def _no_motion(run: RunFolder) -> str:
    """Why a run has no trajectories and simulations by design (empty when it should have
    them): its simulate step says it was skipped (a measured plant: no model of the stage)."""
    skipped = run.step("simulate").get("skipped")
    return str(skipped) if run.origin == "run" and skipped else ""


def sim_rows(runs: list[SimRun]) -> list[list[str]]:
    """One row per simulation and axis: the errors of the simulation summary (m)."""
    rows = []
    for r in runs:
        axes = r.metrics.get("axes") or {}
        contour = r.metrics.get("contour") or {}
        for i, (axis, m) in enumerate(axes.items()):
            rows.append([r.trajectory if i == 0 else "", r.label if i == 0 else "", axis,
                         fmt(m.get("rms_error_m")), fmt(m.get("max_error_m")),
                         fmt(m.get("steady_error_m")), fmt(m.get("max_abs_command")),
                         str(m.get("saturated_samples", "—")),
                         fmt(contour.get("max_error_m")) if i == 0 and contour else ""])
    return rows


def _is_circle(runs: list[SimRun]) -> bool:
    c = next((r.columns for r in runs if r.columns is not None), None)
    return c is not None and "r_y" in c and float(np.ptp(c["r_y"])) > 0 and float(np.ptp(c["r_x"])) > 0


def simulation_section(run: RunFolder, sims_available: bool) -> Section:
    """The simulations: error table, open vs closed loop vs MPC, tracking errors per axis and
    circles with the contour error magnified."""
    from optnano.report import fig_time as ft

    sec = Section("simulations", "The simulations")
    runs = run.sims
    if not runs and _no_motion(run):
        sec.blocks.append(Para(f"No simulations: {_no_motion(run)}.", "note"))
        return sec
    if not runs:
        sec.blocks.append(Para("This run has no simulations (summary.json has no "
                               "steps.simulate.runs)" + ("." if sims_available else
                                                         ": this optnano has no simulate step yet."),
                               "warn"))
        return sec
    sec.blocks.append(TableBlock(["trajectory", "controller", "axis", "RMS error [m]",
                                  "max error [m]", "steady error [m]",
                                  f"max |command| [{((run.gains or {}).get('units') or {}).get('command') or 'V'}]",
                                  "saturated samples", "contour max [m]"], sim_rows(runs),
                                 "Every simulation of the run (summary.json steps.simulate.runs).",
                                 key="sims"))
    plain = [r for r in runs if not r.variant]
    if len(plain) > 1:
        sec.blocks.append(FigureBlock(
            "compare", "Every controller of the run side by side: RMS and maximum tracking "
            "error of the worst axis, per trajectory and controller (log scale).",
            partial(ft.plot_comparison, plain), 7.0, 3.0))
    # the figures: the plain runs (variants such as "other axis free" are in the table)
    with_csv = [r for r in runs if r.columns is not None and not r.variant]
    if with_csv:
        from optnano.report import fig_motion as fm

        n_traj = len({r.trajectory for r in with_csv})
        bounds = seed_bounds(run)
        sec.blocks.append(FigureBlock(
            "tracking", "Tracking error against time, one panel per trajectory: for each "
            "controller the largest error |r − y| of its axes in each of 150 time windows (log "
            "scale; the contour error of the circles is in the table and the next figures)"
            + ("; dotted: the seed's bound on that experiment's error" if bounds else "") + ".",
            partial(fm.plot_error_envelopes, with_csv, bounds), 7.0,
            fm.tracking_height_in(n_traj)))
        unit = ((run.gains or {}).get("units") or {}).get("command") or "V"
        sec.blocks.append(FigureBlock(
            "commands", f"The command u(t) of every controller ({unit}, the D/A value about the "
            "operating point), one row per trajectory, one column per axis; the saturated "
            "samples are counted in the table.",
            partial(fm.plot_commands, with_csv, None, unit), 7.0,
            fm.commands_height_in(n_traj)))
    circles = [r for r in with_csv if _is_circle([r])]
    if circles:
        sec.blocks.append(FigureBlock(
            "circles", "The circles, one row each, one panel per controller: the reference "
            "(dashed) and the controller's path with its deviation from the reference "
            "magnified by the factor in the panel's middle.",
            partial(ft.plot_circles, circles), 7.0, ft.circles_height_in(circles)))
    missing = [r for r in runs if r.columns is None]
    if missing:
        sec.blocks.append(Para("Not in the figures (no CSV in the folder; numbers in the table "
                               "only): " + ", ".join(f"{r.file or r.trajectory} ({r.label})"
                                                     for r in missing) + ".", "warn"))
    return sec


_CIRCLE_ROW = re.compile(r"circle r = ([0-9.eE+-]+) (nm|um)\b")


def _radius_m(cols: Mapping[str, np.ndarray]) -> float | None:
    if "x" not in cols or "y" not in cols or not cols["x"].size:
        return None
    r = 0.5 * float(np.ptp(cols["x"]))
    return r if r > 0 and 0.5 * float(np.ptp(cols["y"])) > 0 else None


def seed_bounds(run: RunFolder) -> list[tuple[str, float, str]]:
    """The seed's bounds on the error a trajectory's panel shows (the worst axis's |e|): each
    reproduction row of ``steps.simulate.seed_comparison`` whose experiment is one of the run's
    circles ("closed loop: circle r = 10 um, dynamic error"), matched by radius.  Returns
    (trajectory file, bound in m, label)."""
    radii = {name: _radius_m(cols) for name, cols in run.trajectories.items()}
    out = []
    for row in run.step("simulate").get("seed_comparison") or []:
        m = _CIRCLE_ROW.search(str(row.get("experiment", "")))
        seed = row.get("seed", row.get("seed_m"))
        if m is None or row.get("kind", "reproduction") != "reproduction" \
                or row.get("unit", "m") != "m" or not isinstance(seed, (int, float)):
            continue
        rad = float(m.group(1)) * (1e-9 if m.group(2) == "nm" else 1e-6)
        for name, r in radii.items():
            if r is not None and abs(r - rad) <= 1e-3 * rad:
                says = "<" if row.get("seed_says") == "below" else "≈"
                out.append((name, float(seed), f"seed {says} {seed * 1e9:.3g} nm"))
    return out

"""The design half of the report: the problem, the data and the fit, the tuned loop, the
controller.  Each function takes what it shows and returns a :class:`Section`."""

from __future__ import annotations

import hashlib
import re
from functools import partial
from typing import Any, Mapping, Sequence

import numpy as np

from optnano.frf import FRF
from optnano.plants import MBK, Plant
from optnano.problem import Problem
from optnano.report.content import Code, FigureBlock, Para, Section, TableBlock, fmt
from optnano.report.loopdata import LoopCurve
from optnano.report.rundir import RunFolder

__all__ = ["problem_section", "fit_section", "loop_section", "controller_section",
           "problem_values", "source_lines"]


def _lookup(problem: Problem, dotted: str) -> Any:
    roots: dict[str, Any] = {"facts": problem.facts, "plant": problem.plant_spec, "frf": problem.frf,
                             "identify": problem.identify, "tune": problem.tune,
                             "trajectories": problem.trajectories, "export": problem.export}
    roots.update(getattr(problem, "raw_sections", None) or {})  # every section, checked values
    roots.setdefault("trajectories", problem.trajectories)
    node: Any = roots
    for part, idx in re.findall(r"([^.\[\]]+)|\[(\d+)\]", dotted):
        try:
            node = node[int(idx)] if idx else node[part]
        except (KeyError, IndexError, TypeError):
            return None
    return node


def problem_values(problem: Problem) -> list[tuple[str, Any, str, str]]:
    """Every sourced value of a problem: (dotted field, value, unit, source)."""
    return [(k, _lookup(problem, k), problem.units.get(k, ""), src)
            for k, src in problem.provenance.items()]


def source_lines(text: str) -> list[str]:
    """The leading comment block of a problem file (its citation), without the ``#``."""
    out = []
    for line in text.splitlines():
        if not line.startswith("#"):
            break
        out.append(line.lstrip("#").strip())
    return out


def _value_text(v: Any) -> str:
    if isinstance(v, float):
        return fmt(v)
    if isinstance(v, list):
        return "[" + ", ".join(_value_text(x) for x in v) + "]"
    return str(v)


def problem_section(problem: Problem | None, problem_text: str | None,
                    error: str | None = None) -> Section:
    """The problem: title, description, its source, and every sourced value, assumed ones
    highlighted.  ``error``: why the folder's problem.yaml could not be loaded, if it could
    not."""
    sec = Section("problem", "The problem")
    if problem is None:
        why = (f"The run folder's problem.yaml could not be read as a problem file "
               f"({(error or '').rstrip('.')})"
               if problem_text is not None else "The run folder holds no problem.yaml")
        sec.blocks.append(Para(f"{why}: the problem's values and their sources cannot be "
                               "shown.", "warn"))
        return sec
    sec.blocks.append(Para(f"{problem.title} ({problem.name}). {problem.description}"))
    if problem_text:
        cite = " ".join(source_lines(problem_text))
        if cite:
            sec.blocks.append(Para("Source: " + cite, "note"))
    rows, flags = [], []
    for k, v, unit, src in problem_values(problem):
        assumed = src.strip().lower().startswith("assumed")
        rows.append([k, _value_text(v), unit, ("ASSUMED: " if assumed else "") +
                     (src[len("assumed:"):].strip() if assumed and ":" in src[:9] else src)])
        flags.append(assumed)
    n_assumed = sum(flags)
    sec.blocks.append(TableBlock(["field", "value", "unit", "source"], rows,
                                 f"Every physical value of the problem file and its source: "
                                 f"{len(rows)} values, {n_assumed} assumed (highlighted; the "
                                 "seeds do not give them).", flags, "assumed", key="values"))
    return sec


def _param_rows(model: Mapping[str, Any], ident: Mapping[str, Any]) -> tuple[list[str], list[list[str]]]:
    prm, err = model.get("parameters") or {}, model.get("stderr") or {}
    if "modes" in prm:
        header = ["mode", "fn [Hz]", "± se", "ζ", "± se", "residue", "± se"]
        rows = []
        for i, md in enumerate(prm["modes"]):
            se = (err.get("modes") or [{}] * (i + 1))[i] if err.get("modes") else {}
            rows.append([str(i + 1), fmt(md["fn_hz"]), fmt(se.get("fn_hz")), fmt(md["zeta"]),
                         fmt(se.get("zeta")), fmt(md["residue"]), fmt(se.get("residue"))])
        if "feedthrough" in prm:
            rows.append(["feedthrough", "", "", "", "", fmt(prm["feedthrough"]),
                         fmt(err.get("feedthrough"))])
        return header, rows
    eq8 = ident.get("resonance_method") or {}
    true = ident.get("true") or {}
    header = ["parameter", "identified", "± std. error", "eq. (8) estimate", "true (synthetic data)"]
    rows = [[k, fmt(v), fmt(err.get(k)), fmt(eq8.get(k)), fmt(true.get(k))]
            for k, v in prm.items() if isinstance(v, (int, float))]
    return header, rows


def fit_section(run: RunFolder, frf: FRF | None, plant: Plant | None) -> Section:
    """The data and the fit: Bode of data and model, coherence, residuals, parameter table."""
    sec = Section("fit", "The data and the fit")
    meas, ident = run.step("measure"), run.step("identify")
    if meas:
        sec.blocks.append(Para(f"Data: {meas.get('origin')}; {meas.get('points')} points, "
                               f"{fmt(meas.get('fmin_hz'))} to {fmt(meas.get('fmax_hz'))} Hz, "
                               f"{meas.get('quantity')} response."))
    model = run.model or {}
    fit = model.get("fit") or {}
    sec.blocks.append(Para(
        f"Model {ident.get('model', model.get('kind'))}: fit {fit.get('status', '—')}, "
        f"NRMSE {fmt(fit.get('nrmse'))} (robust NRMSE {fmt(fit.get('robust_nrmse'))}, the "
        f"{fit.get('loss', 'fit')} loss discounts outliers), {fit.get('points', '—')} points, "
        f"{fit.get('solver', '')} {fit.get('solver_status', '')}, "
        f"{fmt(fit.get('time_s'), 3, 's')}."))
    if frf is not None and plant is not None:
        ref = None
        eq8 = ident.get("resonance_method")
        if isinstance(eq8, Mapping) and {"m", "b", "k"} <= set(eq8):
            ref = MBK(m=float(eq8["m"]), b=float(eq8["b"]), k=float(eq8["k"]))
        from optnano.report.fig_fit import plot_fit_panels

        sec.blocks.append(FigureBlock(
            "fit", "Data (grey line) and the fitted model (blue), receptance"
            + (", with the seed's eq. (8) estimate from the first resonance (dashed)" if ref else "")
            + ". Phase: model and data on one branch. Residual: |model/data − 1| at every point "
            "(circled: the three largest).",
            partial(plot_fit_panels, frf, plant, ref), 7.0, 6.0))
    else:
        sec.blocks.append(Para("No frf.csv or model.json in the folder: no fit figure.", "warn"))
    if model:
        header, rows = _param_rows(model, ident)
        sec.blocks.append(TableBlock(header, rows, "Identified parameters (SI units) with their "
                                     "standard errors" + (", beside the seed's eq. (8) estimate"
                                                          if "modes" not in (model.get("parameters") or {})
                                                          else ""), key="parameters"))
    return sec


def _margin_rows(gains: Mapping[str, Any]) -> tuple[list[list[str]], list[bool]]:
    rows, flags = [], []
    for m in gains.get("margins") or []:
        gc = ", ".join(f"{fmt(f)} Hz (PM {fmt(p)}°)" for f, p in
                       zip(m.get("gain_crossings_hz") or [], m.get("phase_margins_deg") or []))
        pc = ", ".join(f"{fmt(f)} Hz (GM {fmt(g)} dB)" for f, g in
                       zip(m.get("phase_crossings_hz") or [], m.get("gain_margins_db") or []))
        rows.append([str(m.get("plant")), fmt(m.get("gm_db")), fmt(m.get("pm_deg")),
                     fmt(m.get("ms_db")), fmt(m.get("crossover_hz")), fmt(m.get("stable")),
                     gc or "—", pc or "—"])
        flags.append(not m.get("stable", True))
    return rows, flags


def loop_section(run: RunFolder, curves: Sequence[LoopCurve], steps: Sequence[tuple[str, np.ndarray, np.ndarray]],
                 missing: Sequence[str], noise_units: str) -> Section:
    """The tuned loop on every plant: margins table, Bode, Nyquist, S and T, T_dx, steps."""
    sec = Section("loop", "The tuned loop on every plant")
    gains = run.gains
    if not gains:
        sec.blocks.append(Para("No gains.json in the folder: no loop to show.", "warn"))
        return sec
    cons, loop, obj = gains.get("constraints") or {}, gains.get("loop") or {}, gains.get("objective") or {}
    ts = (gains.get("discrete") or {}).get("ts")
    sec.blocks.append(Para(
        f"Structure {gains.get('structure')}; constraints GM ≥ {fmt(cons.get('gm_db'))} dB, "
        f"PM ≥ {fmt(cons.get('pm_deg'))}°" + (f", Ms ≤ {fmt(cons.get('ms_db'))} dB" if cons.get("ms_db") else "")
        + f" on every plant at every crossing; objective {obj.get('name')} = "
        f"{fmt(obj.get('value'))} {obj.get('units', '')}. "
        + (f"The loop is digital: Ts = {fmt(ts)} s, zero-order hold and "
           f"{fmt(loop.get('compute_delay_samples', 1))} sample of computation delay; the "
           "curves are the discrete controller's sections times the exactly sampled plant, the "
           "response the tuner verified." if ts else "The loop is analogue.")))
    rows, flags = _margin_rows(gains)
    sec.blocks.append(TableBlock(["plant", "GM [dB]", "PM [deg]", "Ms [dB]", "crossover [Hz]",
                                  "stable", "gain crossings (PM)", "phase crossings (GM)"],
                                 rows, "Margins at every crossing, from gains.json (worst GM and "
                                 "PM per plant: the crossing nearest -1; signed: a negative PM "
                                 "is a gain crossing whose phase lies beyond -180 deg, one over "
                                 "90 deg in size a crossing on the far side of the unit circle "
                                 "from -1; a negative GM a phase crossing with |L| above 1).",
                                 flags, "unstable", key="margins"))
    if missing:
        sec.blocks.append(Para("Not drawn (plant not rebuilt from the folder's documents): "
                               + ", ".join(missing) + ".", "warn"))
    if not curves:
        return sec
    nyq = 0.5 / float(ts) if ts else None
    sec.blocks.extend(_loop_figures(curves, steps, nyq, cons.get("ms_db"), noise_units))
    sec.blocks.append(_noise_table(curves, noise_units))
    return sec


def _side_by_side(height_in: float, left: Any, right: Any) -> Any:
    """A drawing function: two half-width plot functions side by side."""
    def draw(fig: Any = None) -> Any:
        from optnano.report.figbase import new_figure

        fig = new_figure(fig, height_in)
        a, b = fig.subfigures(1, 2)
        left(fig=a)
        right(fig=b)
        return fig

    return draw


def _loop_figures(curves: Sequence[LoopCurve], steps: Sequence[tuple[str, np.ndarray, np.ndarray]],
                  nyq: float | None, ms_bound: float | None, noise_units: str) -> list[FigureBlock]:
    """Bode of L; Nyquist beside S and T; T_dx beside the step responses."""
    from optnano.report import fig_loop as fl

    who = ("every plant" if len(fl.annotated(curves)) == len(curves)
           else "the nominal plant and the worst-case ones")
    return [
        FigureBlock("bode", "Bode plot of the loop gain L on every plant. Circles: gain crossovers "
                    "with their phase margins; squares: phase crossovers with their gain margins "
                    f"(labelled for {who}; margins beyond 40 dB or 150° only in the table).",
                    partial(fl.plot_bode, curves, nyq), 7.0, 4.8),
        FigureBlock("nyquist", "Left: Nyquist plot of L near −1 with the circle of radius 1/Ms of "
                    "the worst plant (solid)" + (" and of the bound (dashed)" if ms_bound else "")
                    + ". Right: sensitivity S = 1/(1+L) (solid) and complementary sensitivity "
                    "T = L/(1+L) (dashed).",
                    _side_by_side(3.6, partial(fl.plot_nyquist, curves, ms_bound),
                                  partial(fl.plot_sensitivity, curves, ms_bound)), 7.0, 3.6),
        FigureBlock("noise", "Left: amplifier noise to position, open loop |P| (dashed) and closed "
                    "loop |T_dx| = |P/(1+L)| (solid), the XY seed's eq. (7). Right: closed-loop "
                    "step response (reference to position) on every plant, at the controller's "
                    "samples.",
                    _side_by_side(3.6, partial(fl.plot_noise, curves, noise_units),
                                  partial(fl.plot_steps, steps)), 7.0, 3.6),
    ]


def _noise_table(curves: Sequence[LoopCurve], noise_units: str) -> TableBlock:
    """RMS and area ratio of T_dx on every plant (the tuner's noise figures)."""
    from optnano.linsys.verify import noise_figures

    rows = []
    for c in curves:
        rms, area = noise_figures(c.L, c.P, c.f_hz)
        rows.append([c.name, fmt(rms), fmt(area), fmt(1.0 / area if area else None)])
    return TableBlock(["plant", f"∫|T_dx|² df, RMS [{noise_units}·√Hz]", "area |T_dx| / area |P|",
                       "improvement (1/ratio)"], rows,
                      "Noise figures of T_dx on the plotted grid (the XY seed reports an area "
                      "ratio of about 1/4 on hardware).", key="noise")


def _mpc_table(doc: Mapping[str, Any]) -> TableBlock:
    """The MPC document's settings: horizon, weights, bounds, solver, observer."""
    def vec(v: Any) -> str:
        return ", ".join(fmt(x) for x in v) if isinstance(v, list) else fmt(v)

    w, b = doc.get("weights") or {}, doc.get("bounds") or {}
    solver, obs = doc.get("solver") or {}, doc.get("observer") or {}
    units = doc.get("units") or {}
    rows = [["sample time [s]", fmt(doc.get("ts"))], ["horizon [samples]", fmt(doc.get("horizon"))],
            ["axes", ", ".join(doc.get("axes") or [])],
            ["weights q (error), r (input), rd (increment)",
             f"q {vec(w.get('q'))}; r {vec(w.get('r'))}; rd {vec(w.get('rd'))}"],
            [f"input bounds [{units.get('input', '')}]",
             f"{vec(b.get('umin'))} to {vec(b.get('umax'))}; slew {vec(b.get('dumax'))} per sample"],
            ["solver", f"{solver.get('name')} (tolerance {fmt(solver.get('tolerance'))}, "
                       f"at most {solver.get('max_iter')} iterations)"],
            ["observer", ", ".join(f"{k} {fmt(v) if not isinstance(v, (list, dict)) else '…'}"
                                   for k, v in obs.items() if not isinstance(v, (list, dict)))
             or "—"]]
    return TableBlock(["MPC (mpc.json)", "value"], rows, "The model-predictive controller the run "
                      "designed for the coupled stage.", key="mpc")


def _sha(path: Any) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()[:16]


def controller_section(run: RunFolder) -> Section:
    """The controller: parameters, continuous zeros/poles/gain, discrete sections, the files."""
    sec = Section("controller", "The controller")
    g = run.gains
    if not g:
        sec.blocks.append(Para("No gains.json in the folder.", "warn"))
        return sec
    prm = g.get("parameters") or {}
    sec.blocks.append(TableBlock(["parameter", "value"], [[k, fmt(v, 6)] for k, v in prm.items()],
                                 f"Tuned parameters of the {g.get('structure')} structure (SI units).",
                                 key="gains"))
    notes = run.step("tune").get("notes") or []
    if notes:  # what the tuner says of its design (a parameter on a bound, a binding bound)
        sec.blocks.append(TableBlock(["the tuner's notes on this design"], [[n] for n in notes],
                                     "As optnano tune prints them: what each costs and which "
                                     "option frees it.", key="notes"))
    cont = g.get("continuous") or {}

    def roots(v: Any) -> str:
        return ", ".join(fmt(r[0]) + (f" {'+' if r[1] >= 0 else '−'} {fmt(abs(r[1]))}j" if r[1] else "")
                         for r in v or []) or "none"

    units = g.get("units") or {}
    sec.blocks.append(Para(
        f"Continuous C(s) ({units.get('command', '?')} per {units.get('error', '?')}): gain "
        f"{fmt(cont.get('gain'), 6)}; zeros (rad/s) {roots(cont.get('zeros'))}; poles (rad/s) "
        f"{roots(cont.get('poles'))}. num = [{', '.join(fmt(x, 6) for x in cont.get('num') or [])}], "
        f"den = [{', '.join(fmt(x, 6) for x in cont.get('den') or [])}]."))
    from optnano.report.fig_controller import plot_controller

    sec.blocks.append(FigureBlock(
        "controller", "The controller's frequency response: |C| and its phase, the discrete "
        "sections as exported (solid) and the continuous design (dashed); dotted: the Nyquist "
        "frequency. Its gain at low frequency is the integral action; beyond the crossover, what "
        "sensor noise becomes as command.", partial(plot_controller, g), 7.0, 3.6))
    disc = g.get("discrete")
    if disc:
        rows = [[str(i + 1)] + [fmt(x, 10) for x in s] for i, s in enumerate(disc.get("sos") or [])]
        sec.blocks.append(TableBlock(["section", "b0", "b1", "b2", "a0", "a1", "a2"], rows,
                                     f"Discrete controller: {disc.get('method')} at Ts = "
                                     f"{fmt(disc.get('ts'))} s"
                                     + (f", prewarped at {fmt(disc.get('prewarp_hz'))} Hz"
                                        if disc.get("prewarp_hz") else "")
                                     + "; second-order sections, overall gain folded in.",
                                     key="sos"))
    if run.mpc:
        sec.blocks.append(_mpc_table(run.mpc))
    files = [run.path / f for f in run.exports]
    if files:
        sec.blocks.append(TableBlock(["file", "bytes", "sha256 (first 16)"],
                                     [[p.name, str(p.stat().st_size), _sha(p)] for p in files],
                                     "The exported files, in the run folder.", key="exports"))
        header = next((p for p in files if p.suffix == ".h"), None)
        if header is not None:
            sec.blocks.append(Code(header.read_text(encoding="utf-8", errors="replace"),
                                   f"{header.name}: the C99 header a real-time controller includes."))
    return sec

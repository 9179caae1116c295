"""``optnano tune``: tune a controller under margin constraints, or ``--check`` a given one.

A thin shell over :mod:`optnano.tune`: it loads the plants, calls ``tune`` (or ``check`` or the
Pareto sweep), writes the gains document (or the trade-off CSV) atomically and prints a summary.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

from optnano.atomic import check_writable
from optnano.errors import InputError, SolveError
from optnano.tune import (Constraints, DiscreteMethod, LoopSpec, Objective, SmcSpec, Structure,
                          SolverStatus, load_gains, save_gains, tune)
from optnano.linsys.margin_text import margins_text
from optnano.tune.blocks_io import block_list_controller, is_block_list, load_block_list
from optnano.tune.bound_text import result_notes
from optnano.tune.design import ENGINEER_DEFAULTS, DesignBounds, with_engineer_defaults
from optnano.tune.check import CheckSettings, check_loop
from optnano.tune.plant_args import load_plant_arg
from optnano.tune.spec import DEFAULT_GM_DB, DEFAULT_PM_DEG
from optnano.tune.structures import make_structure
from optnano.tune.structures.composition import Composition
from optnano_cli.tune_front import run_front, run_pareto
from optnano_cli.common import (
    Formatter,
    Once,
    add_common_options,
    emit_json,
    positive_float,
    positive_int,
    progress,
)

__all__ = ["register", "run"]


def _constraints(args: argparse.Namespace) -> Constraints:
    """The margin bounds of the options (defaults GM 6 dB, PM 45 deg); a bad value is named by
    its option (the library's `gm_db` shown as --gm by cli/flags.py), exit 2."""
    gm = DEFAULT_GM_DB if args.gm is None else args.gm
    pm = DEFAULT_PM_DEG if args.pm is None else args.pm
    return Constraints(gm_db=gm, pm_deg=pm, ms_db=args.ms, bandwidth_hz=args.bandwidth)


EPILOG = """examples:
  optnano tune --plant y0.json --plant y5.json --structure lag-lead --gm 12.9 --pm 37.2 \\
      --ts 2e-4 -o gains.json               # every margin on both plants, digital loop at 5 kHz
  optnano tune --plant axis.json --structure smc --gm 6 --pm 40 --ts 2e-4 --smc-bounds 0.2,0.5,0.2 \\
      --smc-ess 8e-9 -o smc.json            # sliding-mode controller, linear equivalent checked
  optnano tune --plant model.json --structure pid --objective min-noise --bandwidth 10 \\
      --gm 6 --pm 45 --ts 1e-4 -o pid.json   # quietest PID that keeps 10 Hz of bandwidth
  optnano tune --plant y0.json --gm 12.9 --pm 37.2 --ts 2e-4 --pareto tradeoff.csv
  optnano tune --check gains.json --plant model.json --json   # margins of a given controller
  optnano tune --check gains.json --plant frf.csv --plant-poles-at-zero 2   # on measured data
"""


def register(sub: Any) -> None:
    p = sub.add_parser(
        "tune", help="tune controller gains under gain/phase-margin constraints (or --check)",
        description="Tune a lag-lead, PID, lag-lead+notch or sliding-mode controller so that "
        "every plant meets the gain margin, phase margin (at every crossing) and peak "
        "sensitivity bounds with a stable closed loop, maximising the worst-case objective. "
        "The answer is verified on the exact loop (dense grid, refined crossings, closed-loop "
        "poles) and the verified figures are written. Exit status 3 when the constraints "
        "cannot be met (no gains file is written).",
        epilog=EPILOG, formatter_class=Formatter)
    _problem_options(p)
    _method_options(p)
    _design_options(p)
    _data_options(p)
    _smc_options(p)
    add_common_options(p, out_help="the gains document to write (gains.json)")
    p.set_defaults(func=run)


def _problem_options(p: Any) -> None:
    """The plants, the structure, the margins and the loop."""
    p.add_argument("--plant", action="append", metavar="PLANT", default=[],
                   help="a model document (model.json, any kind) or measured FRF data (CSV, "
                        ".mat, or FOLDER:y/u of a MIMO FRF folder); repeat for several plants "
                        "(every bound holds on every one)")
    p.add_argument("--axis", default=None, metavar="NAME", action=Once,
                   help="the axis to tune of a coupled (multi-axis ss) plant document, e.g. x")
    p.add_argument("--structure", default="lag-lead", metavar="S",
                   help="controller structure: lag-lead, pid, lag-lead+notch, smc, a composition "
                   "of blocks gain, integrator, lead, lag, lead-lag, notch, peak, lowpass, "
                   "lowpass2 joined by '+' (':N' repeats, '@HZ' fixes the frequency, "
                   "'[NAME=V]' fixes and '[NAME=LO..HI]' bounds a parameter), e.g. "
                   "'lead-lag+notch:2+lowpass+peak@3.46', or a block list (FILE.json: the "
                   "design of another loop-shaping tool, refined from its values)")
    p.add_argument("--gm", type=float, default=None, metavar="DB",
                   help=f"gain margin lower bound, dB (default {DEFAULT_GM_DB} when tuning; with "
                   "--check, exit 3 if the loop misses it)")
    p.add_argument("--pm", type=float, default=None, metavar="DEG",
                   help=f"phase margin lower bound, deg (default {DEFAULT_PM_DEG} when tuning; "
                   "with --check, exit 3 if the loop misses it)")
    p.add_argument("--ms", type=float, default=None, metavar="DB",
                   help="peak sensitivity upper bound, dB (none by default)")
    p.add_argument("--ts", type=positive_float, default=None, metavar="SECONDS",
                   help="sample time: the loop includes the ZOH and the computation delay, and "
                   "the gains file carries the discrete controller")
    p.add_argument("--compute-delay", type=float, default=None, metavar="SAMPLES",
                   help="computation delay in samples (with --ts; default 1 when tuning; with "
                   "--check, the gains document's loop.compute_delay_samples)")
    p.add_argument("--discretise", default=None, choices=[m.value for m in DiscreteMethod],
                   help="discretisation with --ts (default tustin, prewarped at the crossover); "
                   "refused without --ts")


def _method_options(p: Any) -> None:
    """The objective, the search and the check."""
    p.add_argument("--objective", default="max-crossover", metavar="NAME",
                   help="what to optimise (worst case over the plants): max-crossover, "
                   "max-integral-gain, min-noise, or max-rejection@HZ (the lowest |S| at HZ)")
    p.add_argument("--bandwidth", type=float, default=None, metavar="HZ",
                   help="required bandwidth for min-noise and max-rejection (loop gain >= 1 below "
                   "it), Hz")
    p.add_argument("--notches", type=int, default=1, metavar="N", help="notches of lag-lead+notch")
    p.add_argument("--starts", type=positive_int, default=6, metavar="N",
                   help="multi-start: starting points")
    p.add_argument("--pareto", metavar="CSV", default=None,
                   help="sweep bandwidth against amplifier noise (min-noise) and write the "
                   "trade-off curve to this CSV file instead of a gains file; for a composition, "
                   "the crossover against the command noise (max-crossover under a sweep of "
                   "--max-command-noise bounds; per unit sensor noise unless --sensor-noise or "
                   "--quantisation is given)")
    p.add_argument("--pareto-points", type=positive_int, default=8, metavar="N",
                   help="points of the sweep")
    p.add_argument("--check", metavar="GAINS", default=None,
                   help="evaluate the controller of this gains document on the --plant models "
                   "and data (margins at every crossing, crossover, Ms, stability) instead of "
                   "tuning")


def _design_options(p: Any) -> None:
    """Bounds beside the margins: command noise, low-frequency gain, |C|, pole frequencies."""
    d = p.add_argument_group("design bounds beside the margins (every structure)")
    d.add_argument("--max-command-noise", type=positive_float, default=None, metavar="V",
                   help="upper bound on the RMS command from the sensor noise (needs "
                   "--sensor-noise or --quantisation)")
    d.add_argument("--sensor-noise", type=positive_float, default=None, metavar="M",
                   help="RMS of white sensor noise, sensor units (digital: white up to Nyquist)")
    d.add_argument("--quantisation", type=positive_float, default=None, metavar="M",
                   help="the sensor's quantisation step, sensor units (noise RMS step/sqrt(12))")
    d.add_argument("--min-lf-gain", default=None, metavar="DB@HZ",
                   help="lower bound on |C| at a low frequency, dB@Hz (integral action: the "
                   "error left after a move shrinks with it), e.g. 60@0.1")
    d.add_argument("--max-c", default=None, metavar="DB@HZ",
                   help="upper bound on |C| at every frequency above HZ, dB@Hz, e.g. 40@500")
    d.add_argument("--integral-corner", default=None, metavar="R|off",
                   help="lowest integral corner f_i = K_i/min|C| (the controller's lowest gain "
                   "up to the crossover) as a fraction of the "
                   f"crossover (default {ENGINEER_DEFAULTS.integral_corner:g}, i.e. f_c/20, for "
                   "every structure with an integrator but smc; 'off' lifts it)")
    d.add_argument("--lf-sensitivity", default=None, metavar="DB|off",
                   help="highest |S| at f_c/20, dB (default "
                   f"{ENGINEER_DEFAULTS.lf_sensitivity_db:g}: loop gain >= 10 a factor 20 below "
                   "the crossover; 'off' lifts it)")
    d.add_argument("--actuator-range", type=positive_float, default=None, metavar="U",
                   help="the actuator's range, command units (largest |command|): with "
                   "--sensor-noise or --quantisation the command noise is bounded by "
                   f"{100 * ENGINEER_DEFAULTS.noise_share:g} %% of it unless "
                   "--max-command-noise is given")
    d.add_argument("--poles-beyond-nyquist", action="store_true",
                   help="let a composition's pole frequencies go above the Nyquist frequency "
                   "(by default Nyquist bounds them)")


def _data_options(p: Any) -> None:
    """The loop on measured data and the models' fitted bands."""
    d = p.add_argument_group("measured data and fitted bands (--plant data.csv, FOLDER:y/u)")
    d.add_argument("--plant-poles-at-zero", type=int, default=None, metavar="N",
                   help="poles of the measured plant at s = 0 (a free rotor: 1 or 2), for the "
                   "Nyquist count on data (default 0, or --model's)")
    d.add_argument("--model", default=None, metavar="MODEL",
                   help="a model document of the measured plant: its poles at s = 0 and right "
                   "of the imaginary axis, and its response below and above the data's band, "
                   "complete the Nyquist count on data")
    d.add_argument("--zoh", default=None, choices=["on", "off"],
                   help="with --check: whether the digital controller's output is held "
                   "(default the gains document's loop.zoh)")
    d.add_argument("--trust-model-beyond-band", action="store_true",
                   help="trust a model above its fitted band (fit.band_hz); otherwise the loop "
                   "there must be gain-stabilised (|L| <= -GM dB) or covered by measured data")


def _smc_options(p: Any) -> None:
    """The sliding-mode controller's design inputs."""
    g = p.add_argument_group("smc (the piezo seed's sliding-mode controller)")
    g.add_argument("--smc-bounds", default="0.2,0.5,0.2", metavar="DM,DB,DK",
                   help="relative bounds of m, b, k around the first plant's (mbk) estimates")
    g.add_argument("--smc-xmax", type=float, default=20e-6, metavar="M",
                   help="position bound in the switching gain, m")
    g.add_argument("--smc-disturbance", type=float, default=0.0, metavar="V",
                   help="bound on the lumped disturbance (hysteresis, coupling), V")
    g.add_argument("--smc-ess", type=float, default=8e-9, metavar="M",
                   help="target of the boundary-layer steady-state error bound, m")


def _smc_spec(args: argparse.Namespace, plant: Any) -> SmcSpec:
    parts = str(args.smc_bounds).split(",")
    try:
        dm, db, dk = (float(v) for v in parts)
    except ValueError:
        raise InputError(f"--smc-bounds {args.smc_bounds!r}: expected three fractions "
                         "DM,DB,DK such as 0.2,0.5,0.2.") from None
    return SmcSpec.from_plant(plant, dm=dm, db=db, dk=dk, x_max_m=args.smc_xmax,
                              d_max_v=args.smc_disturbance, e_ss_target_m=args.smc_ess)


def _summary_margins(margins: list[Any]) -> list[dict[str, Any]]:
    return [m.to_dict() for m in margins]


def _print_margins(margins: list[Any]) -> None:
    """Margins as distances from the critical point, at which crossing, on which side (the
    signed values are in --json and the gains document)."""
    for m in margins:
        band = None if getattr(m, "held_model", False) else getattr(m, "band_hz", None)
        where = f" on the data {band[0]:g}-{band[1]:g} Hz" if band is not None else ""
        how = f"; {m.stability_method}" if hasattr(m, "band_hz") else ""
        sys.stdout.write(
            f"  {m.plant}{where}: {margins_text(m)} ({len(m.gain_crossings_hz)} gain / "
            f"{len(m.phase_crossings_hz)} phase crossings{how})\n")


def _plant_args(args: argparse.Namespace) -> list[Any]:
    """Every --plant as a model (with its fitted band) or measured data."""
    if not args.plant:
        raise InputError("give at least one --plant (a model document, an FRF file or "
                         "FOLDER:y/u).")
    if args.plant_poles_at_zero is not None and args.plant_poles_at_zero < 0:
        raise InputError(f"--plant-poles-at-zero must be >= 0 (received {args.plant_poles_at_zero}).")
    pole_model = None
    if args.model:
        from optnano.linsys.mimo import load_axis_plant

        pole_model = load_axis_plant(args.model, args.axis)
    return [load_plant_arg(str(p), args.axis, args.plant_poles_at_zero, pole_model)
            for p in args.plant]


def _print_check(result: Any) -> None:
    """Each plant's margins (and its band, on data), and the rule above each fitted band."""
    for m in result.margins:
        band = None if getattr(m, "held_model", False) else getattr(m, "band_hz", None)
        where = f" on the data {band[0]:g}-{band[1]:g} Hz" if band is not None else ""
        sys.stdout.write(f"  {m.plant}{where}: {margins_text(m)} ({len(m.gain_crossings_hz)} "
                         f"gain / {len(m.phase_crossings_hz)} phase crossings; "
                         f"{m.stability_method})\n")
    for r in result.beyond:
        lo, hi = r.band_hz
        how = {"gain-stabilised": f"gain-stabilised (|L| peaks at {r.peak_db:.2f} dB <= "
                                  f"{r.limit_db:.2f} dB)",
               "data": f"not gain-stabilised ({r.peak_db:.2f} dB at {r.peak_hz:.4g} Hz), "
                       f"covered by the data {r.covered_by}",
               "trusted": f"not gain-stabilised ({r.peak_db:.2f} dB at {r.peak_hz:.4g} Hz); the "
                          "model is trusted there (--trust-model-beyond-band)",
               "not-met": "NOT established"}[r.status.value]
        sys.stdout.write(f"  above {r.plant}'s fitted band ({lo:g}-{hi:g} Hz): {how}\n")


def _print_beyond(results: list[Any]) -> None:
    """The rule that held above each model's fitted band, and what it does not cover."""
    for r in results:
        lo, hi = r.band_hz
        if r.status.value == "gain-stabilised":
            sys.stdout.write(f"  above {r.plant}'s fitted band ({lo:g}-{hi:g} Hz): gain-stabilised "
                             f"on the model (|L| <= {r.peak_db:.2f} dB, limit {r.limit_db:.2f} dB)\n")
            sys.stderr.write(f"  note: above {hi:g} Hz the margins rest on the model; a resonance "
                             "there that the model lacks is not seen: check on the measured data "
                             "(optnano tune --check GAINS --plant DATA)\n")
        elif r.status.value == "trusted":
            sys.stdout.write(f"  above {r.plant}'s fitted band ({lo:g}-{hi:g} Hz): the model is "
                             f"trusted (|L| reaches {r.peak_db:.2f} dB at {r.peak_hz:.4g} Hz)\n")


def _run_check(args: argparse.Namespace) -> int:
    """``tune --check``: the controller on models and data; exit 3 naming what it misses."""
    doc = _check_document(args.check)
    plants = _plant_args(args)
    settings = CheckSettings(ts_s=args.ts, compute_delay_samples=args.compute_delay,
                             zoh=None if args.zoh is None else args.zoh == "on",
                             method=DiscreteMethod.parse(args.discretise),
                             trust_model_beyond_band=args.trust_model_beyond_band)
    result = check_loop(doc, plants, settings, args.gm, args.pm, args.ms)
    misses = result.misses()
    if args.json:
        emit_json({"gains": args.check, **result.to_dict()})
    else:
        sys.stdout.write(f"optnano tune --check {args.check}:\n")
        _print_check(result)
    for w in result.warnings:
        sys.stderr.write(f"  warning: {w}\n")
    if misses:
        raise SolveError(f"{args.check}: " + "; ".join(x.text for x in misses) + ".")
    return 0


def _db_at(text: str | None, option: str) -> tuple[float | None, float | None]:
    """``DB@HZ`` of an option (None, None when not given)."""
    if text is None:
        return None, None
    db, sep, hz = str(text).partition("@")
    try:
        vdb, vhz = float(db), float(hz)
    except ValueError:
        vdb = vhz = float("nan")
    if not sep or not (math.isfinite(vdb) and math.isfinite(vhz) and vhz > 0):
        raise InputError(f"{option} {text!r}: expected DB@HZ, a level in dB and a frequency "
                         "in Hz > 0, e.g. 60@0.1.")
    return vdb, vhz


def _design(args: argparse.Namespace, rejection_hz: float | None,
            objective: Objective = Objective.MAX_CROSSOVER) -> DesignBounds:
    """The design bounds of the options (InputError naming the option); the engineer's bounds
    by default with the default objective, max-crossover (the other objectives are a choice
    the user made: only what is asked)."""
    lf_db, lf_hz = _db_at(args.min_lf_gain, "--min-lf-gain")
    c_db, c_hz = _db_at(args.max_c, "--max-c")
    if args.max_command_noise is not None and args.sensor_noise is None and args.quantisation is None:
        raise InputError("--max-command-noise needs the sensor noise: --sensor-noise M (RMS) or "
                         "--quantisation M (the sensor's step).")
    if args.sensor_noise is not None and args.quantisation is not None:
        raise InputError("give --sensor-noise or --quantisation, not both.")
    smc = args.structure == Structure.SMC.value or objective is not Objective.MAX_CROSSOVER
    corner = _off_or_float(args.integral_corner, "--integral-corner",
                           None if smc else ENGINEER_DEFAULTS.integral_corner)
    lf_s = _off_or_float(args.lf_sensitivity, "--lf-sensitivity",
                         None if smc else ENGINEER_DEFAULTS.lf_sensitivity_db)
    bounds = DesignBounds(max_command_noise=args.max_command_noise, sensor_noise=args.sensor_noise,
                          quantisation=args.quantisation, min_lf_gain_db=lf_db,
                          min_lf_gain_hz=lf_hz, max_c_db=c_db, max_c_above_hz=c_hz,
                          rejection_hz=rejection_hz, min_integral_corner=corner,
                          max_lf_sensitivity_db=lf_s)
    return with_engineer_defaults(bounds, None if smc else args.actuator_range, integral=False)


def _off_or_float(text: str | None, option: str, default: float | None) -> float | None:
    """An option that is a number or ``off`` (None); ``default`` when not given."""
    if text is None:
        return default
    if str(text).strip().lower() == "off":
        return None
    try:
        v = float(text)
    except ValueError:
        v = float("nan")
    if not math.isfinite(v):
        raise InputError(f"{option} {text!r}: expected a number or off.")
    return v


def _structure(args: argparse.Namespace) -> tuple[Any, Any]:
    """(structure, start vector or None) of --structure: a name, a composition, a block list."""
    text = str(args.structure)
    if text.endswith(".json"):
        comp, x = load_block_list(text, poles_beyond_nyquist=args.poles_beyond_nyquist)
        return comp, x
    if text in {s.value for s in Structure} - {Structure.COMPOSITION.value}:
        if args.poles_beyond_nyquist:
            raise InputError("--poles-beyond-nyquist is for compositions; the fixed structures "
                             "keep their own corner bounds.")
        return text, None
    return make_structure(text, poles_beyond_nyquist=args.poles_beyond_nyquist), None


def _check_document(path: str) -> Any:
    """The gains document, or the controller of a block list, to check."""
    from optnano.jsonable import read_json

    doc = read_json(path, "a gains document (gains.json) or a block list")
    if is_block_list(doc):
        return block_list_controller(path)
    return load_gains(path)


def _print_design(result: Any) -> None:
    """The verified design figures in words (command noise, |C| at the bounds' frequencies,
    the rejection)."""
    fig = result.info.noise.get("design") or {}
    parts = []
    if "command_noise_rms" in fig:
        parts.append(f"command noise {fig['command_noise_rms']:.4g} rms from the sensor noise")
    elif "command_noise_per_unit" in fig:
        parts.append(f"command noise {fig['command_noise_per_unit']:.4g} rms per unit rms of "
                     "white sensor noise")
    if "lf_gain_db" in fig:
        parts.append(f"|C| {fig['lf_gain_db']:.2f} dB at {result.design.min_lf_gain_hz:g} Hz")
    if "max_c_db" in fig:
        parts.append(f"peak |C| {fig['max_c_db']:.2f} dB above {result.design.max_c_above_hz:g} Hz")
    if "rejection_db" in fig:
        parts.append(f"|S| {fig['rejection_db']:.2f} dB at {result.design.rejection_hz:g} Hz")
    if fig.get("integral_corner_hz") is not None:
        parts.append(f"integral corner {fig['integral_corner_hz']:.4g} Hz "
                     f"({fig['integral_corner_ratio']:.3g} x the crossover)")
    if "lf_sensitivity_db" in fig:
        parts.append(f"|S| {fig['lf_sensitivity_db']:.2f} dB at the crossover / 20")
    if parts:
        sys.stdout.write("  " + "; ".join(parts) + "\n")


def _refuse_unsolved(result: Any) -> None:
    """SolveError (exit 3, no gains file) unless the tuner solved the problem: its status is
    solved or acceptable, or max-iterations with a loop that crosses 0 dB on every plant (a
    loop below 0 dB everywhere meets any margin and controls nothing)."""
    solved = result.status in (SolverStatus.SOLVED, SolverStatus.ACCEPTABLE)
    crossing = all(len(m.gain_crossings_hz) > 0 for m in result.margins)
    if (solved or result.status is SolverStatus.MAX_ITERATIONS) and crossing:
        return
    why = "" if crossing else "; the best loop has no gain crossover (|L| < 1 everywhere)"
    best = "; ".join(f"{m.plant}: {margins_text(m)}" for m in result.margins)
    raise SolveError(f"the tuner did not find a controller (status {result.status.value}{why}); "
                     f"no gains written. Best margins: {best}. Relax --gm/--pm/--ms.")


def _tuner_plant(p: Any, args: argparse.Namespace) -> Any:
    """A --plant as the tuner takes it: a model, measured data, or a model identified from
    data measured through the loop (held: no hold or delay added)."""
    from optnano.tune.measured import MeasuredPlant, held_model_plant

    if p.model is not None and p.held:
        loop = LoopSpec(args.ts, 1.0 if args.compute_delay is None else args.compute_delay)
        return held_model_plant(p.model, p.name, loop, p.band_hz)
    if p.model is not None:
        return p.model
    return MeasuredPlant(data=p.data, stand_in=p.stand_in)


def run(args: argparse.Namespace) -> int:
    if args.discretise is not None and args.ts is None:
        raise InputError(f"--discretise {args.discretise} needs --ts SECONDS (the sample time "
                         "of the digital controller); without --ts the loop is analogue.")
    args.discretise = args.discretise or DiscreteMethod.TUSTIN.value
    if args.check:
        return _run_check(args)
    pargs = _plant_args(args)
    plants = [_tuner_plant(p, args) for p in pargs]
    names = [p.name for p in pargs]
    bands = [p.band_hz for p in pargs]
    if args.compute_delay is None:
        args.compute_delay = 1.0
    cons = _constraints(args)
    objective, rejection_hz = Objective.parse_with_frequency(args.objective)
    design = _design(args, rejection_hz, objective)
    structure, start = _structure(args)
    smc = _smc_spec(args, plants[0]) if args.structure == Structure.SMC.value else None
    if args.pareto and isinstance(structure, Composition):  # a composition or a block list
        return run_front(args, plants, names, bands, structure, cons, design)
    if args.pareto:
        return run_pareto(args, plants, names, structure, cons, smc)
    if not args.out:
        raise InputError("give -o/--out PATH for the gains document (or --check / --pareto).")
    out = Path(args.out)
    check_writable(out)
    progress(f"optnano tune: {args.structure} on {len(plants)} plant(s) ...")
    result = tune(plants, structure, cons, ts_s=args.ts, objective=args.objective,
                  plant_names=names, compute_delay_samples=args.compute_delay,
                  method=args.discretise, n_notches=args.notches, smc=smc, n_starts=args.starts,
                  bands=bands, trust_beyond_band=args.trust_model_beyond_band,
                  design=design, start=start)
    _refuse_unsolved(result)
    save_gains(result, out)
    if args.json:
        emit_json({"gains": str(out), **result.to_dict()})
    else:
        _print_result(result, out)
    return 0


def _print_result(result: Any, out: Path) -> None:
    """The tuned result in words: objective and status on stdout, margins, design and notes."""
    sys.stdout.write(f"optnano tune: {result.objective.value} = {result.objective_value:.6g} "
                     f"({result.to_dict()['objective']['units']}), status {result.status.value}, "
                     f"{result.time_s:.2f} s; wrote {out}\n")
    _print_margins(result.margins)
    _print_design(result)
    _print_beyond(result.info.beyond_band)
    if result.info.plant_sign < 0:
        sys.stderr.write("  note: the plant's low-frequency gain is negative, so the loop was "
                         "designed on -P and the controller's gain is negative (C P is the "
                         "loop designed; the parameters are those of -C)\n")
    for text in result_notes(result):
        sys.stderr.write(f"  note: {text}\n")

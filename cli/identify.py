"""``optnano identify DATA --model MODEL [--quantity Q] [--fmin HZ] [--fmax HZ] -o model.json``."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from optnano.atomic import atomic_write, check_writable
from optnano.errors import PoorFitError
from optnano.identify import IdentifyResult, identify
from optnano.identify.fitreport import FitReport
from optnano_cli.common import (
    Formatter,
    add_common_options,
    emit_json,
    positive_float,
    positive_int,
    progress,
    seed_int,
)

__all__ = ["register", "run", "format_result"]

EXAMPLE = """examples:
  optnano identify piezo_x.csv --model mbk -o model.json
  optnano identify hammer.csv --model modes:auto --quantity acceleration -o modes.json
  optnano identify stage.csv --model tf:2/4+delay --fmin 10 --fmax 2000 -o tf.json
  optnano identify piezo_x.csv --model mbk --method resonance   # the seed's eq. (8)

MODEL: mbk | modes:N | modes:auto | tf:NZ/NP, each optionally followed by +delay;
modes:N+rigid (and modes:auto+rigid) add a rigid-body term r / (s (s + 2 pi a)) (a free rotor).
"""


def register(sub: Any) -> None:
    p = sub.add_parser(
        "identify", help="fit a plant model to frequency-response data",
        description="Fit m-b-k, modal or rational models (optionally with a transport delay) "
        "to measured frequency-response data: robust log-ratio least squares with IPOPT, "
        "automatic initial guesses, standard errors from the Jacobian at the optimum.",
        epilog=EXAMPLE, formatter_class=Formatter)
    p.add_argument("data", help="FRF data: CSV (freq_hz + re/im or mag_db/phase_deg or "
                   "mag/phase_deg|phase_rad, optional coherence) or .mat (freq_hz, H)")
    p.add_argument("--model", default="mbk", help="model to fit")
    p.add_argument("--quantity", default=None,
                   choices=["displacement", "velocity", "acceleration"],
                   help="what the response measures per unit input (default: the file's own "
                   "'# quantity:' comment, else displacement)")
    p.add_argument("--fmin", type=positive_float, default=None, metavar="HZ",
                   help="lowest frequency used")
    p.add_argument("--fmax", type=positive_float, default=None, metavar="HZ",
                   help="highest frequency used")
    p.add_argument("--method", default="fit", choices=["fit", "resonance"],
                   help="fit: least squares; resonance: the piezo seed's eq. (8) from the first "
                   "resonance (mbk only). Both are shown side by side.")
    p.add_argument("--zeta", type=positive_float, default=None,
                   help="damping ratio for --method resonance (default: half-power bandwidth)")
    p.add_argument("--starts", type=positive_int, default=4, help="starts of the multi-start search")
    p.add_argument("--no-coherence", action="store_true",
                   help="ignore the std/var and coherence columns (no weighting)")
    p.add_argument("--seed", type=seed_int, default=0, help="seed of the multi-start perturbations")
    p.add_argument("--allow-unstable", action="store_true",
                   help="tf models: fit the denominator freely, so that right-half-plane poles "
                   "may come out (default: the poles are kept in the left half-plane)")
    p.add_argument("--accept-poor-fit", action="store_true",
                   help="keep a fit that explains the data no better than their noise level, "
                   "than a constant or than the eq. (8) estimate (default: exit 3 with the "
                   "figures)")
    p.add_argument("--plot", metavar="PNG", default=None,
                   help="write a Bode plot of the data, the model and the relative error")
    add_common_options(p, out_help="write the model document (JSON) here")
    p.set_defaults(func=run)


def _fmt(v: float) -> str:
    return f"{v:.6g}"


def format_result(res: IdentifyResult, source: str) -> str:
    """The human-readable summary printed by the command."""
    fit = res.fit
    lo, hi = fit.band_hz
    lines = [f"{source}: {fit.points} points, {lo:g} to {hi:g} Hz, {fit.quantity}; "
             f"model {res.spec}, method {res.method.value}"]
    fitted = res.fitted if res.fitted is not None else res.plant
    se = res.stderr if res.method.value == "fit" else (fit.fitted_stderr or {})
    prm = fitted.parameters_dict()
    if res.spec.kind.value == "mbk":
        lines += _mbk_lines(res, fitted, prm, se)
    elif res.spec.kind.value == "modes":
        lines += _modes_lines(prm, se)
    else:
        lines.append("  num " + " ".join(_fmt(v) for v in prm["num"]))
        lines.append("  den " + " ".join(_fmt(v) for v in prm["den"]))
    if res.spec.delay:
        lines.append(f"  delay {fitted.delay_s * 1e6:.4g} us ± {se.get('delay_s', float('nan')) * 1e6:.2g} us")
    if res.candidates:
        lines.append("  orders tried: " + ", ".join(
            f"{c.model} (BIC {c.bic:.1f}{', on bounds' if c.at_bounds else ''})"
            if c.bic is not None else f"{c.model} ({c.status})"
            for c in res.candidates))
    return "\n".join(lines + _fit_lines(fit))


def _mbk_lines(res: IdentifyResult, fitted: Any, prm: dict[str, Any],
               se: dict[str, Any]) -> list[str]:
    """The m, b, k table (with the eq. (8) estimate beside the fit when there is one)."""
    units = {"m": "V s^2/m", "b": "V s/m", "k": "V/m"}
    head = f"  {'parameter':<16}{'fit':>14}{'stderr':>12}{'rel':>9}"
    if res.resonance is not None:
        head += f"{'resonance (eq. 8)':>20}{'differs':>9}"
    lines = [head]
    rp = res.resonance.plant.parameters_dict() if res.resonance is not None else {}
    for n in ("m", "b", "k"):
        row = f"  {n + ' [' + units[n] + ']':<16}{_fmt(prm[n]):>14}{_fmt(se.get(n, float('nan'))):>12}"
        row += f"{100 * se.get(n, float('nan')) / prm[n]:>8.3f}%"
        if rp:
            row += f"{_fmt(rp[n]):>20}{100 * (rp[n] / prm[n] - 1):>+8.2f}%"
        lines.append(row)
    lines.append(f"  fn {fitted.fn_hz:.6g} Hz, zeta {fitted.zeta:.4g}, static gain {1 / prm['k']:.6g} m/V"
                 + (f"; resonance method read fr {res.resonance.fr_hz:.6g} Hz, zeta "
                    f"{res.resonance.zeta:.4g}" if res.resonance is not None else ""))
    return lines


def _modes_lines(prm: dict[str, Any], se: dict[str, Any]) -> list[str]:
    """The modal table: each mode, the feedthrough and the rigid-body term."""
    lines = [f"  {'mode':<6}{'fn_hz':>13}{'stderr':>12}{'zeta':>13}{'stderr':>12}"
             f"{'residue':>14}{'stderr':>12}"]
    for i, m in enumerate(prm["modes"]):
        s = se.get("modes", [{}] * len(prm["modes"]))[i]
        lines.append(f"  {i + 1:<6}{_fmt(m['fn_hz']):>13}{_fmt(s.get('fn_hz', 0)):>12}"
                     f"{_fmt(m['zeta']):>13}{_fmt(s.get('zeta', 0)):>12}"
                     f"{_fmt(m['residue']):>14}{_fmt(s.get('residue', 0)):>12}")
    if "feedthrough" in prm:
        lines.append(f"  feedthrough {_fmt(prm['feedthrough'])}")
    if "rigid" in prm:
        rg, rs = prm["rigid"], se.get("rigid", {})
        lines.append(f"  rigid body   residue {_fmt(rg['residue'])} ± {_fmt(rs.get('residue', 0))}, "
                     f"pole {_fmt(rg['pole_hz'])} Hz ± {_fmt(rs.get('pole_hz', 0))} "
                     "(r / (s (s + 2 pi a)))")
    return lines


def _fit_lines(fit: FitReport) -> list[str]:
    """The solver's line, the quality gate's figures and the unstable poles."""
    lines = [f"  fit: {fit.status} ({fit.solver_status}, {fit.iterations} iterations), "
             f"nrmse {fit.nrmse:.4g} (robust {fit.robust_nrmse:.4g}), "
             f"{fit.time_s * 1e3:.1f} ms"]
    q = fit.quality.to_dict() if fit.quality is not None else None
    if q:
        lines.append(f"  quality: residual {q['residual']:.3g} against the data's noise level "
                     f"{q['noise']:.3g} and a constant's {q['constant_model']:.3g}"
                     + (f", eq. (8) estimate {q['resonance_estimate']:.3g}"
                        if "resonance_estimate" in q else "")
                     + ("" if q["passed"] else "; POOR FIT, accepted: " + "; ".join(q["reasons"])))
    if fit.unstable_poles:
        lines.append(f"  {fit.unstable_poles} right-half-plane pole(s): the model is unstable")
    return lines


def run(args: argparse.Namespace) -> int:
    if args.out:
        check_writable(args.out)
    if args.plot:
        check_writable(args.plot)
    from optnano.identify import load_data

    # read (and check) the data before saying that the fit starts: a missing or malformed
    # file is reported alone, with no progress line before it
    data = load_data(args.data, args.quantity)
    progress(f"identify: fitting {args.model} to {args.data} ...")
    try:
        res = identify(data, model=args.model, quantity=args.quantity, fmin_hz=args.fmin,
                       fmax_hz=args.fmax, method=args.method, zeta=args.zeta, seed=args.seed,
                       n_starts=args.starts, use_coherence=not args.no_coherence,
                       allow_unstable=args.allow_unstable, accept_poor_fit=args.accept_poor_fit)
    except PoorFitError as exc:
        hint = "--allow-unstable" if "right-half-plane" in str(exc) else "--accept-poor-fit"
        raise PoorFitError(f"{exc} {hint} keeps it.", exc.figures) from None
    for warning in res.fit.warnings:
        sys.stderr.write(f"optnano identify: WARNING: {warning}\n")
    doc = res.to_dict()
    if args.plot:
        from optnano.report import plot_fit

        plot_fit(data.band(args.fmin, args.fmax), res.plant,
                 args.plot, f"{args.data}: {res.spec}")
    if args.out:
        atomic_write(args.out, json.dumps(doc, indent=2) + "\n")
    if args.json:
        emit_json({"model": doc, "out": args.out})
    else:
        text = format_result(res, str(args.data))
        if args.out:
            text += f"\nwrote {args.out}"
        if args.plot:
            text += f"\nwrote {args.plot}"
        sys.stdout.write(text + "\n")
    return 0

"""``optnano trajectory poly|circle|lissajous|ruckig ...``: reference trajectories as CSV.

A thin shell over :mod:`optnano.trajectory.spec`: the options become a spec dictionary (the
same one a problem file holds), the library builds and samples it, and this module writes the
CSV atomically and prints a summary.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from optnano.atomic import check_writable
from optnano.errors import InputError
from optnano.trajectory import trajectory_from_spec
from optnano.trajectory.sampling import (CSV_MAX_SAMPLES, DEFAULT_MAX_SAMPLES, MAX_SAMPLES,
                                         size_text)
from optnano_cli.common import Formatter, add_common_options, emit_json, positive_int, progress

#: a step over more samples than this says so on stderr before it starts
PROGRESS_SAMPLES = 200_000

__all__ = ["register", "run"]

EXAMPLES = {
    "poly": """examples:
  optnano trajectory poly --order 7 --amplitude 20e-6 --move-time 0.01 --dwell 0.005 \\
      --cycles 2 --ts 1e-4 -o poly7.csv
  optnano trajectory poly --order 6 --amplitude 20e-6 --cruise-fraction 0.4 \\
      --vmax 2e-3 --amax 1 --jmax 1e4 --ts 1e-4 -o poly6.csv   # shortest move within limits
  optnano trajectory poly --order 5 --amplitude 20e-6,10e-6 --move-time 0.02 --json
  optnano trajectory poly --order 7 --amplitude 20e-6 --move-time 0.1 --pattern one-sided \\
      --ts 1e-4 -o swing.csv   # 0 -> +A -> 0 (the piezo seed's other reading)
  optnano trajectory poly --order 7 --to 20e-6 --move-time 0.01 --dwell 0.02 \\
      --ts 1e-4 -o step.csv                  # one rest-to-rest move 0 -> 20 um, then rest
""",
    "circle": """examples:
  optnano trajectory circle --radius 1e-6 --frequency 5 --revolutions 2 --ts 1e-4 -o c.csv
  optnano trajectory circle --radius 250e-9 --frequency 2 --revolutions 3 --phase 90 \\
      --centre 1e-6,0 --ramp-time 0.25 --ts 1e-4 -o c250nm.csv
""",
    "lissajous": """examples:
  optnano trajectory lissajous --amplitudes 2e-6,1e-6 --frequency 2 --revolutions 2 \\
      --ratios 3,2 --ts 1e-4 -o liss.csv
  optnano trajectory lissajous --amplitudes 5e-6,2e-6 --frequency 1 --revolutions 1 \\
      --ts 1e-4 -o ellipse.csv                                  # an ellipse
""",
    "ruckig": """examples:
  optnano trajectory ruckig --to 20e-6 --vmax 1e-3 --amax 1 --jmax 1e4 --ts 1e-5 -o r.csv
  optnano trajectory ruckig --to 20e-6,10e-6 --from 0,5e-6 --vmax 1e-3 --amax 1 --jmax 1e4 \\
      --ts 1e-5 -o r2.csv --json
""",
}

#: spec field -> the option that sets it (for error messages)
LABELS = {
    "order": "--order", "amplitude_m": "--amplitude", "move_time_s": "--move-time",
    "dwell_s": "--dwell", "cycles": "--cycles", "cruise_fraction": "--cruise-fraction",
    "vmax": "--vmax", "amax": "--amax", "jmax": "--jmax", "radius_m": "--radius",
    "frequency_hz": "--frequency", "revolutions": "--revolutions", "phase_deg": "--phase",
    "centre_m": "--centre", "ramp_time_s": "--ramp-time", "amplitudes_m": "--amplitudes",
    "ratios": "--ratios", "phases_deg": "--phases", "to_m": "--to", "from_m": "--from",
    "ts_s": "--ts", "pattern": "--pattern",
}


def register(sub: Any) -> None:
    p = sub.add_parser("trajectory", help="reference trajectories: polynomial moves, circles, "
                       "Lissajous figures, Ruckig moves",
                       description="Generate a reference trajectory sampled every --ts seconds, "
                       "with exact derivatives, as CSV: t, then x, vx, ax, jx (and y, vy, ay, jy "
                       "for two axes), in m, m/s, m/s^2, m/s^3.",
                       epilog="examples:\n  optnano trajectory poly --order 7 --amplitude 20e-6 "
                       "--move-time 0.01 --ts 1e-4 -o poly.csv\n  optnano trajectory KIND --help",
                       formatter_class=Formatter)
    kinds = p.add_subparsers(dest="kind", metavar="KIND")
    p.set_defaults(func=_missing_kind, _parser=p)
    for add in (_poly_kind, _circle_kind, _lissajous_kind, _ruckig_kind):
        add(kinds)


def _poly_kind(kinds: Any) -> None:
    """``trajectory poly``: the polynomial oscillation or one move."""
    k = _kind(kinds, "poly", "polynomial oscillation 0 -> +A -> 0 -> -A -> 0 (orders 4-7; "
              "--pattern one-sided: 0 -> +A -> 0), or one move 0 -> A (--to)",
              "The piezo seed's jerk-free oscillation (--amplitude A), or one rest-to-rest move "
              "from 0 to A (--to A), each move a polynomial of order N: 5 and 7 "
              "rest to rest (7 with zero jerk at the ends), 4 and 6 blends into and out of a "
              "constant-velocity cruise. With --vmax/--amax/--jmax and no --move-time, the "
              "shortest move within the limits; with both, the limits are checked. Given all "
              "three limits, the durations of every order and of Ruckig's move are compared.")
    k.add_argument("--order", required=True, help="polynomial order of each move: 4, 5, 6 or 7")
    shape = k.add_mutually_exclusive_group(required=True)
    shape.add_argument("--amplitude", metavar="A[,B]",
                       help="the oscillation's peak displacement, m (two values: two axes moving "
                       "together)")
    shape.add_argument("--to", dest="poly_to", metavar="A[,B]",
                       help="one move from rest at 0 to rest at A, m (either sign; two values: "
                       "two axes moving together), then --dwell at A")
    k.add_argument("--move-time", metavar="SECONDS", help="duration of each move")
    k.add_argument("--dwell", default="0", metavar="SECONDS", help="rest after each move")
    k.add_argument("--cycles", default=None,
                   help="number of oscillations (default 1; not with --to)")
    k.add_argument("--pattern", choices=("symmetric", "one-sided"), default=None,
                   help="one cycle: symmetric 0 -> +A -> 0 -> -A -> 0 (when not given), or "
                   "one-sided 0 -> +A -> 0 (not with --to)")
    k.add_argument("--cruise-fraction", metavar="F",
                   help="orders 4 and 6: fraction of each move at constant velocity, [0, 1) "
                   "(default 0.5)")
    _limit_options(k, required=False)


def _circle_kind(kinds: Any) -> None:
    """``trajectory circle``."""
    k = _kind(kinds, "circle", "circle from rest to rest",
              "A circle that starts and ends at rest at centre + R (cos phase, sin phase), stays "
              "on the circle exactly and reaches the steady speed 2 pi R F through a "
              "jerk-continuous ramp of the angular rate.")
    k.add_argument("--radius", required=True, metavar="METRES", help="radius R")
    k.add_argument("--frequency", required=True, metavar="HZ", help="steady revolutions per s")
    k.add_argument("--revolutions", required=True, help="whole turns, ramps included")
    k.add_argument("--phase", default="0", metavar="DEG", help="angle of the start point")
    k.add_argument("--centre", default="0,0", metavar="X,Y", help="centre, m")
    k.add_argument("--ramp-time", metavar="SECONDS",
                   help="duration of the ramp up (and down) of the rate (default 1/F)")


def _lissajous_kind(kinds: Any) -> None:
    """``trajectory lissajous``."""
    k = _kind(kinds, "lissajous", "ellipse or Lissajous figure from rest to rest",
              "x = cx + Ax cos(nx theta + phx), y = cy + Ay cos(ny theta + phy), with the base "
              "phase theta ramped like the circle's (rest to rest, jerk continuous).")
    k.add_argument("--amplitudes", required=True, metavar="AX,AY", help="amplitudes, m")
    k.add_argument("--frequency", required=True, metavar="HZ", help="steady rate of theta")
    k.add_argument("--revolutions", required=True, help="turns of theta, ramps included")
    k.add_argument("--ratios", default="1,1", metavar="NX,NY", help="multiples of theta")
    k.add_argument("--phases", default="0,-90", metavar="DEGX,DEGY", help="phases, deg")
    k.add_argument("--centre", default="0,0", metavar="X,Y", help="centre, m")
    k.add_argument("--ramp-time", metavar="SECONDS", help="ramp of the rate (default 1/F)")


def _ruckig_kind(kinds: Any) -> None:
    """``trajectory ruckig``: the time-optimal move."""
    k = _kind(kinds, "ruckig", "time-optimal jerk-limited move by Ruckig (1 or 2 axes)",
              "The time-optimal move from rest to rest within the limits, two axes synchronised "
              "to finish together, computed by Ruckig in scaled units (nanometre-scale SI values "
              "stay well conditioned). The polynomial moves for the same limits are compared.")
    k.add_argument("--to", required=True, metavar="X[,Y]", help="target position, m")
    k.add_argument("--from", dest="from_", metavar="X[,Y]", help="start position, m (default 0)")
    _limit_options(k, required=True)


def _kind(kinds: Any, name: str, help_: str, description: str) -> argparse.ArgumentParser:
    k = kinds.add_parser(name, help=help_, description=description, epilog=EXAMPLES[name],
                         formatter_class=Formatter)
    k.add_argument("--ts", default="1e-4", metavar="SECONDS", help="sample period")
    k.add_argument("--max-samples", type=positive_int, default=None, metavar="N",
                   help=f"the most samples the trajectory may have (default "
                   f"{DEFAULT_MAX_SAMPLES:,}, at most {MAX_SAMPLES:,}); refused before any work "
                   "past it")
    add_common_options(k, out_help="file to write: CSV, or a .npy table (the same columns); past "
                       f"{CSV_MAX_SAMPLES:,} samples a .csv name is written as .npy beside it "
                       "(nothing is written without -o)")
    k.set_defaults(func=run)
    return k


def _limit_options(k: argparse.ArgumentParser, required: bool) -> None:
    per = " (one value, or one per axis)" if required else ""
    k.add_argument("--vmax", required=required, metavar="M_PER_S", help=f"velocity limit{per}")
    k.add_argument("--amax", required=required, metavar="M_PER_S2",
                   help=f"acceleration limit{per}")
    k.add_argument("--jmax", required=required, metavar="M_PER_S3", help=f"jerk limit{per}")


def _missing_kind(args: argparse.Namespace) -> int:
    raise InputError("give a KIND: poly, circle, lissajous or ruckig (see optnano trajectory "
                     "--help).")


def _numbers(text: str | None, option: str) -> list[float] | float | None:
    """'1e-6' -> 1e-6, '1,2' -> [1.0, 2.0]; the library checks finiteness and signs."""
    if text is None:
        return None
    parts = [p.strip() for p in str(text).split(",")]
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise InputError(f"{option} must be a number or comma-separated numbers; got "
                         f"{text!r}.") from None
    return values[0] if len(values) == 1 else values


def _spec(args: argparse.Namespace) -> dict[str, Any]:
    if args.kind == "poly":
        return {"kind": "poly", "order": _numbers(args.order, "--order"),
                "amplitude_m": _numbers(args.amplitude, "--amplitude"),
                "to_m": _numbers(args.poly_to, "--to"),
                "move_time_s": _numbers(args.move_time, "--move-time"),
                "dwell_s": _numbers(args.dwell, "--dwell"),
                "cycles": _numbers(args.cycles, "--cycles"),
                "pattern": args.pattern,
                "cruise_fraction": _numbers(args.cruise_fraction, "--cruise-fraction"),
                "vmax": _numbers(args.vmax, "--vmax"), "amax": _numbers(args.amax, "--amax"),
                "jmax": _numbers(args.jmax, "--jmax")}
    if args.kind == "circle":
        return {"kind": "circle", "radius_m": _numbers(args.radius, "--radius"),
                "frequency_hz": _numbers(args.frequency, "--frequency"),
                "revolutions": _numbers(args.revolutions, "--revolutions"),
                "phase_deg": _numbers(args.phase, "--phase"),
                "centre_m": _numbers(args.centre, "--centre"),
                "ramp_time_s": _numbers(args.ramp_time, "--ramp-time")}
    if args.kind == "lissajous":
        return {"kind": "lissajous", "amplitudes_m": _numbers(args.amplitudes, "--amplitudes"),
                "frequency_hz": _numbers(args.frequency, "--frequency"),
                "revolutions": _numbers(args.revolutions, "--revolutions"),
                "ratios": _numbers(args.ratios, "--ratios"),
                "phases_deg": _numbers(args.phases, "--phases"),
                "centre_m": _numbers(args.centre, "--centre"),
                "ramp_time_s": _numbers(args.ramp_time, "--ramp-time")}
    return {"kind": "ruckig", "to_m": _numbers(args.to, "--to"),
            "from_m": _numbers(args.from_, "--from"), "vmax": _numbers(args.vmax, "--vmax"),
            "amax": _numbers(args.amax, "--amax"), "jmax": _numbers(args.jmax, "--jmax")}


def _announce(spec: dict[str, Any], ts: Any, max_samples: int | None) -> None:
    """A progress line before sampling a long trajectory (its size, from its duration); none
    past the limit (trajectory_from_spec refuses it)."""
    from optnano.trajectory.spec import check_spec

    try:
        built = check_spec(spec)
        n = int(float(built.path.duration_s) / float(ts)) + 1  # type: ignore[arg-type]
    except (InputError, TypeError, ValueError, ZeroDivisionError):
        return  # trajectory_from_spec names what is wrong
    if PROGRESS_SAMPLES < n <= (max_samples or DEFAULT_MAX_SAMPLES):
        progress(f"optnano trajectory: sampling {size_text(n, 1 + 4 * built.path.n_axes)} ...")


def run(args: argparse.Namespace) -> int:
    if args.out:
        check_writable(args.out)
    spec = {k: v for k, v in _spec(args).items() if v is not None}
    ts = _numbers(args.ts, "--ts")
    _announce(spec, ts, args.max_samples)
    traj = trajectory_from_spec(spec, ts, labels=LABELS, max_samples=args.max_samples)
    if args.out:
        if traj.t.size > PROGRESS_SAMPLES:
            progress(f"optnano trajectory: writing {traj.t.size:,} samples ...")
        written = traj.write(args.out)
        if str(written) != str(args.out):
            sys.stderr.write(f"optnano trajectory: wrote {written} instead of {args.out}: "
                             f"{traj.t.size:,} samples are past the CSV limit of "
                             f"{CSV_MAX_SAMPLES:,} (a .npy table of the same columns; optnano "
                             "simulate reads it)\n")
    summary = traj.summary()
    if args.out:
        summary["out"] = str(written)
    if args.json:
        emit_json(summary)
    else:
        print(describe(summary))
    return 0


def describe(s: dict[str, Any]) -> str:
    """The text summary printed without --json."""
    axes = f"{s['axes']} {'axis' if s['axes'] == 1 else 'axes'}"
    lines = [(f"{s['kind']} trajectory: {axes}, {s['duration_s']:.6g} s, "
              f"{s['samples']} samples every {s['ts_s']:g} s")]
    if "move_time_s" in s:
        what = (f"one move to {', '.join(f'{v:g}' for v in s['to_m'])} m" if "to_m" in s
                else f"{s['cycles']} cycle(s)")
        lines.append(f"  order {s['order']}, move time {s['move_time_s']:.6g} s, dwell "
                     f"{s['dwell_s']:g} s, {what}"
                     + (f" ({s['pattern']})" if "pattern" in s else "")
                     + (f", cruise fraction {s['cruise_fraction']:g}"
                        if "cruise_fraction" in s else ""))
    if "shortest_move_time_s" in s:
        lim = ", ".join(f"{k} {v:g}" for k, v in s["limits"].items())
        lines.append(f"  limits {lim}: shortest move time {s['shortest_move_time_s']:.6g} s")
    for name, reached in zip("xy", s.get("reached", [])):
        lines.append(f"  {name} reaches vmax {reached['vmax']:.6g} m/s, amax "
                     f"{reached['amax']:.6g} m/s^2, jmax {reached['jmax']:.6g} m/s^3")
    if "steady_speed_m_s" in s:
        lines.append(f"  steady speed {s['steady_speed_m_s']:.6g} m/s after a "
                     f"{s['ramp_time_s']:.6g} s ramp; radius error {s['radius_error_m']:.3g} m")
    if "ruckig_duration_s" in s:
        lines.append(f"  Ruckig: {s['ruckig_duration_s']:.6g} s ({s['ruckig_result']})")
    if "comparison" in s:
        lines.append("  same limits, one move:")
        lines.append(f"    {'profile':<14} {'duration s':>12} {'vs ruckig':>10}")
        for row in s["comparison"]:
            ratio = f"{row['ratio_to_ruckig']:.3f}" if "ratio_to_ruckig" in row else "-"
            lines.append(f"    {row['profile']:<14} {row['duration_s']:>12.6g} {ratio:>10}")
    for name, pk in s["sampled_peaks"].items():
        lines.append(f"  {name}: |pos| <= {pk['pos_m']:.4g} m, |vel| <= {pk['vel_m_s']:.4g} m/s, "
                     f"|acc| <= {pk['acc_m_s2']:.4g} m/s^2, |jerk| <= {pk['jerk_m_s3']:.4g} m/s^3")
    if "out" in s:
        lines.append(f"wrote {s['out']}")
    return "\n".join(lines)

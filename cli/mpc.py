"""``optnano mpc``: build a model-predictive controller for a coupled plant; writes ``mpc.json``."""

from __future__ import annotations

import argparse
import json
import re
import sys
from typing import Any

from optnano.atomic import atomic_write, check_writable
from optnano.errors import InputError
from optnano.jsonable import to_jsonable
from optnano_cli.common import Formatter, add_common_options, emit_json

__all__ = ["register", "run"]

EPILOG = """examples:
  optnano mpc --plant piezo_2dof --ts 1e-4 --horizon 20 -o mpc.json
  optnano plant piezo_2dof --coupled -o plant.json
  optnano mpc --plant plant.json --ts 1e-4 --horizon 20 --q 1e12 --rd 1e-2 \\
      --umin -9.9 --umax 9.9 --dumax 0.5 --solver daqp -o mpc.json
  optnano mpc --plant plant.json --ts 1e-4 --trajectory circle.csv -o mpc.json   # bounds checked
  optnano export mpc.json --format c --name piezo_mpc -o mpc_c/     # C99 sources
"""


def register(sub: Any) -> None:
    p = sub.add_parser(
        "mpc", help="build a model-predictive controller for a coupled plant (mpc.json)",
        description="Build an MPC for a coupled multi-axis plant: the exact discrete model with "
        "the computation delay, a Kalman observer with a constant-disturbance model (offset-free "
        "tracking), and a quadratic programme over the horizon with the reference preview, "
        "weights on tracking error, input and input increments, and input and slew bounds. "
        "Writes the MPC document (optnano.mpc/1), which optnano simulate, optnano.mpc.load and "
        "optnano export --format c read. Exit 2 for an ill-posed QP or a plant without coupling "
        "information, 3 when the bounds exclude the --trajectory.",
        epilog=EPILOG, formatter_class=Formatter)
    p.add_argument("--plant", required=True, metavar="PLANT",
                   help="a coupled model document (optnano plant PROBLEM --coupled) or a problem "
                   "file / bundled problem name with a coupled plant")
    p.add_argument("--ts", type=float, default=1e-4, metavar="SECONDS", help="sample time, s")
    p.add_argument("--horizon", type=int, default=20, metavar="N",
                   help="prediction horizon, samples (the preview r(k+1) .. r(k+N))")
    for flag, default, unit in (("q", 1e12, "1/m^2: weight on the tracking error"),
                                ("r", 0.0, "1/V^2: weight on the input's distance from its steady value"),
                                ("rd", 1e-2, "1/V^2: weight on the input increments"),
                                ("umin", -10.0, "V: lower input bound"),
                                ("umax", 10.0, "V: upper input bound"),
                                ("dumax", float("inf"), "V per sample: slew bound (inf: none)")):
        p.add_argument(f"--{flag}", type=float, nargs="+", default=None, metavar="VALUE",
                       help=f"{unit}; one value for every axis or one per axis (default {default:g})")
    p.add_argument("--solver", default="daqp", choices=["daqp", "gi", "osqp", "osqp-condensed"],
                   help="QP backend: daqp (DAQP's dual active set on the condensed QP), gi "
                   "(optnano's dual active set, the whole step compiled by numba: the algorithm "
                   "of the exported C, fastest), osqp (ADMM on the sparse QP), osqp-condensed (OSQP "
                   "on the condensed QP, dense Hessian)")
    p.add_argument("--compute-delay", type=float, default=1.0, metavar="SAMPLES",
                   help="computation delay, samples: u_k is applied from t_k + d ts")
    p.add_argument("--disturbance", default="input", choices=["input", "output"],
                   help="where the observer's constant disturbance enters")
    p.add_argument("--observer-bandwidth", type=float, default=200.0, metavar="HZ",
                   help="decay rate of the observer's slowest error mode, Hz")
    p.add_argument("--max-iter", type=int, default=1000, help="QP iteration bound per step")
    p.add_argument("--tolerance", type=float, default=1e-6,
                   help="QP tolerance in the scaled variables (inputs / their bound)")
    p.add_argument("--trajectory", metavar="CSV", default=None,
                   help="a trajectory file: check that the bounds admit its positions (exit 3)")
    add_common_options(p, out_help="the MPC document to write (mpc.json)")
    p.set_defaults(func=run)


def _settings(args: argparse.Namespace) -> Any:
    from optnano.mpc import MpcSettings

    values: dict[str, Any] = {"ts_s": args.ts, "horizon": args.horizon, "solver": args.solver,
                              "compute_delay": args.compute_delay, "disturbance": args.disturbance,
                              "observer_bandwidth_hz": args.observer_bandwidth,
                              "max_iter": args.max_iter, "tolerance": args.tolerance}
    for k in ("q", "r", "rd", "umin", "umax", "dumax"):
        v = getattr(args, k)
        if v is not None:
            values[k] = v[0] if len(v) == 1 else list(v)
    try:
        return MpcSettings.from_dict(values, where="")
    except InputError as exc:  # the library names its parameters; here they are options
        text = str(exc)
        for name, flag in _FLAGS.items():
            text = re.sub(rf"\b{name}\b", flag, text)
        raise InputError(text) from None


#: MpcSettings' fields by the options that set them
_FLAGS = {"observer_bandwidth_hz": "--observer-bandwidth", "ts_s": "--ts", "horizon": "--horizon",
          "compute_delay": "--compute-delay", "max_iter": "--max-iter", "tolerance": "--tolerance"}


def _check_grid(t: Any, ts_s: float, source: str) -> None:
    """InputError unless the trajectory's samples are ts_s (s) apart, as optnano simulate."""
    step = float(t[-1] - t[0]) / (len(t) - 1) if len(t) > 1 else ts_s
    if abs(step - ts_s) > 1e-9 * ts_s:
        raise InputError(f"{source} is sampled every {step:.6g} s but the MPC (--ts) runs every "
                         f"{ts_s:.6g} s; generate the trajectory with --ts {ts_s:.6g} (or give "
                         f"--ts {step:.6g}).")


def run(args: argparse.Namespace) -> int:
    from optnano.mpc import MpcController, design_mpc, design_to_dict, load_coupled_plant
    from optnano.mpc.reference import check_reference, read_reference

    if not args.out:
        raise InputError("no output file; give -o/--out PATH (for example -o mpc.json).")
    check_writable(args.out)
    settings = _settings(args)
    plant = load_coupled_plant(args.plant)
    design = design_mpc(plant, settings, source=str(args.plant))
    if args.trajectory:
        t, R = read_reference(args.trajectory, design.axes)
        _check_grid(t, design.ts_s, str(args.trajectory))
        check_reference(design, R, t, source=str(args.trajectory))
    ctrl = MpcController(design)  # sets the solver up once: its settings go into the document
    doc = to_jsonable(design_to_dict(design, ctrl.backend.settings_dict()))
    atomic_write(args.out, json.dumps(doc, indent=2) + "\n")
    summary = {"wrote": args.out, "axes": list(design.axes), "ts": design.ts_s,
               "horizon": design.horizon, "solver": design.solver.value,
               "qp_variables": ctrl.form.P.shape[0], "qp_rows": ctrl.form.A.shape[0],
               "states": int(design.model.A.shape[0]),
               "observer_spectral_radius": design.observer.spectral_radius}
    if args.json:
        emit_json(summary)
    else:
        sys.stdout.write(f"wrote {args.out}: MPC of {args.plant} (axes {', '.join(design.axes)}), "
                         f"ts {design.ts_s:g} s, horizon {design.horizon}, {design.solver.value} on "
                         f"{summary['qp_variables']} variables / {summary['qp_rows']} rows\n")
    return 0

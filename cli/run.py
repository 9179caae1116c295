"""``optnano run [PROBLEM] --out DIR``: the whole pipeline of a problem file."""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from pathlib import Path
from typing import Any

from optnano.errors import InputError
from optnano.run import run_pipeline, summary_text
from optnano.problem import default_problem, list_problems, load_problem
from optnano_cli.common import Formatter, StepProgress, emit_json, positive_int

__all__ = ["register", "run"]

EXAMPLE = """examples:
  optnano run --out result/                    # the bundled default problem (piezo_2dof)
  optnano run xy_stage --out xy/               # another bundled problem, by name
  optnano run my_stage.yaml --out my_stage/    # your own problem file
  optnano run --list                           # the bundled problems
"""


def register(sub: Any) -> None:
    p = sub.add_parser(
        "run", help="run a problem file end to end (identify, tune, export, trajectories, "
        "simulate, mpc, report)",
        description="Run the pipeline of a problem file: frequency-response data (the "
        "problem's file, an FRF estimated from its measured time series, or synthetic data from "
        "its plant), identification, controller tuning under the problem's margins (on the "
        "model, and on the measured FRF when the problem says so, then checked on the data), "
        "export of the gains (C header, coefficient files), the problem's trajectories, the "
        "closed-loop simulations on the stage it describes and (with an mpc section) its "
        "model-predictive controller, "
        "with a summary. With no PROBLEM it runs the bundled default problem. DIR receives "
        "model.json, gains.json, the C header, the trajectory and simulation CSVs, mpc.json, "
        "summary.txt, summary.json and, last, the reports report.html and report.pdf (see "
        "optnano report); nothing is written if any step fails.",
        epilog=EXAMPLE, formatter_class=Formatter)
    p.add_argument("problem", nargs="?", default=None,
                   help="a problem file (YAML) or the name of a bundled problem")
    p.add_argument("--out", "-o", metavar="DIR", default=None, help="output folder (required)")
    p.add_argument("--list", action="store_true", help="list the bundled problems and exit")
    p.add_argument("--json", action="store_true", help="print the run summary as JSON on stdout")
    p.add_argument("--debug", action="store_true", help="show a Python traceback on errors")
    p.add_argument("--max-samples", type=positive_int, default=None, metavar="N",
                   help="the most samples a trajectory may have (default 2,000,000; refused "
                   "before any work past it)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.list:
        for name in list_problems():
            pr = load_problem(name)
            sys.stdout.write(f"{name:<14} {pr.title}\n")
        return 0
    if not args.out:
        raise InputError("--out DIR is required (the folder that receives the results).")
    _check_out_folder(Path(args.out))
    problem = load_problem(args.problem) if args.problem else default_problem()
    with StepProgress() as steps:
        result = run_pipeline(problem, args.out, progress=steps, max_samples=args.max_samples)
    if result.removed:
        sys.stderr.write(f"optnano run: removed {len(result.removed)} file(s) of the earlier run in "
                         f"{args.out} that this run does not write: {', '.join(result.removed)}\n")
    sim = next((st.summary for st in result.steps if st.name == "simulate"), {})
    tune = next((st.summary for st in result.steps if st.name == "tune"), {})
    for warning in (tune.get("check_on_data") or {}).get("warnings", []) + sim.get("warnings", []):
        sys.stderr.write(f"optnano run: WARNING: {warning}\n")
    if args.json:
        emit_json(result.to_dict())
    else:
        sys.stdout.write(summary_text(result) + "\n")
    return 0


def _check_out_folder(out: Path) -> None:
    """Before any work: ``out`` is (or can be made) a folder we can write in; else exit 2."""
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out}: is not a folder; give a folder for the results.")
    base = out
    while not base.exists() and base != base.parent:
        base = base.parent
    try:
        if not base.is_dir():
            raise OSError(f"{base} is not a folder")
        shutil.rmtree(tempfile.mkdtemp(prefix=".optnano-check-", dir=base))
    except OSError as exc:
        raise InputError(f"--out {out}: cannot create or write the folder there "
                         f"({exc.strerror or exc}).") from None

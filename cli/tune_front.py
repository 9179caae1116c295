"""``optnano tune --pareto``: the trade-off curves, written as CSV.

The bandwidth-noise curve of the fixed structures (min-noise over a sweep of bandwidths,
:mod:`optnano.tune.pareto`) and the crossover-noise front of a composition (max-crossover under
a sweep of command-noise bounds, :mod:`optnano.tune.front`).
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from optnano.atomic import atomic_write, check_writable
from optnano.errors import InputError
from optnano.tune import DiscreteMethod, LoopSpec, Tuner, tune
from optnano.tune.design import DesignBounds
from optnano.tune.pareto import pareto, pareto_csv
from optnano.tune.structures import make_structure
from optnano_cli.common import emit_json, progress

__all__ = ["run_front", "run_pareto"]


def run_front(args: argparse.Namespace, plants: list[Any], names: list[str], bands: list[Any],
               structure: Any, cons: Any, design: DesignBounds) -> int:
    """``--pareto CSV`` of a composition: the crossover against the command noise (max-crossover
    designs under a sweep of --max-command-noise bounds), written as CSV."""
    from optnano.tune.front import front_csv, gaps_text, noise_front

    check_writable(args.pareto)

    def solve(d: DesignBounds) -> Any:
        return tune(plants, structure, cons, ts_s=args.ts, plant_names=names,
                    compute_delay_samples=args.compute_delay, method=args.discretise,
                    n_starts=args.starts, bands=bands,
                    trust_beyond_band=args.trust_model_beyond_band, design=d)

    progress("optnano tune: sweeping the crossover against the command noise ...")
    points = noise_front(solve, design, n_points=args.pareto_points)
    return _written(args, points, front_csv(points), "crossover-noise", gaps_text(points))


def run_pareto(args: argparse.Namespace, plants: list[Any], names: list[str], structure: Any,
                cons: Any, smc: Any) -> int:
    """``--pareto CSV``: the bandwidth-noise trade-off, written as CSV."""
    check_writable(args.pareto)
    if smc is not None:
        raise InputError("--pareto works with lag-lead, pid and lag-lead+notch; not smc.")
    st = make_structure(structure, n_notches=args.notches)
    tuner = Tuner(plants, st, LoopSpec(args.ts, args.compute_delay), names,
                  DiscreteMethod.parse(args.discretise), n_starts=args.starts)
    progress("optnano tune: sweeping bandwidth against noise ...")
    points = pareto(tuner, cons, n_points=args.pareto_points)
    return _written(args, points, pareto_csv(points), "trade-off")


def _written(args: argparse.Namespace, points: list[Any], csv_text: str, what: str,
             gaps: str = "") -> int:
    """Write a front's CSV to ``--pareto`` atomically and say so (``--json``: the points),
    with the front's ``gaps`` in words."""
    atomic_write(args.pareto, csv_text)
    if args.json:
        emit_json({"pareto": args.pareto, "points": [p.to_dict() for p in points]})
    else:
        sys.stdout.write(f"optnano tune: {sum(p.feasible for p in points)} of {len(points)} "
                         f"{what} points feasible, written to {args.pareto}\n")
        if gaps:
            sys.stdout.write(f"optnano tune: {gaps}\n")
    return 0

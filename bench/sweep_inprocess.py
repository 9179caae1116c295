"""Benchmark: a sweep's point in process, by part (not a test; run
``python bench/sweep_inprocess.py [--base DIR] [--points 100] [--repeats 9]``).

The case of ``bench/sweep.py`` (the piezo seed's 10 um circle, its smc, points over the eq. (3)
box and the hysteresis spread).  Prints the CPU time a point (``time.process_time``, the
minimum over the repeats: on a shared machine the least disturbed run) of

- ``problem_at``: the point's problem checked as at load (field by field);
- ``problem + stage``: the same and its :class:`~optnano.simulate.stage.Stage`;
- ``batch``: ``evaluate_batch`` of all the points (the batched path: what a worker runs).

``--base DIR``: the same with the optnano of another checkout (``git archive main | tar -x -C
DIR``), to compare two versions in one sitting; run both alternately.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Callable

HERE = Path(__file__).resolve().parent


def _use(base: str | None) -> None:
    """Import optnano from ``base`` instead of the installed (editable) one."""
    if base:
        sys.meta_path[:] = [f for f in sys.meta_path if "editable" not in repr(f).lower()]
        sys.path.insert(0, os.path.abspath(base))


def _best(fn: Callable[[], Any], n: int, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        c0 = time.process_time()
        fn()
        best = min(best, time.process_time() - c0)
    return best / n * 1e3


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--base", help="an optnano checkout to import instead")
    ap.add_argument("--points", type=int, default=100)
    ap.add_argument("--repeats", type=int, default=9)
    args = ap.parse_args()
    _use(args.base)
    sys.path.insert(1, str(HERE))
    import sweep as B  # bench/sweep.py: the case

    import optnano
    from optnano.simulate.stage import stage_from_problem
    from optnano.sweep.api import _references, _setup
    from optnano.sweep.evaluate import Evaluator, design_base, evaluate_batch

    folder = Path(tempfile.mkdtemp(prefix="optnano-bench-point-"))
    spec = B._spec(folder, args.points + 1, B._gains(folder), ["simulate"])
    s = _setup(spec)
    ev = Evaluator(s.spec, s.vary, s.base, s.base_doc, design_base(s.spec, s.base, s.gains),
                   _references(s), s.where)
    evaluate_batch(ev, s.points[:1])  # what loads once
    pts, n = s.points[1:], args.points
    print(f"optnano from {Path(optnano.__file__).parent.parent}; load average "
          f"{' '.join(f'{v:.2f}' for v in os.getloadavg())}; {n} points, min of {args.repeats}")
    print(f"  problem_at        {_best(lambda: [ev.problem_at(p) for p in pts], n, args.repeats):7.3f} ms CPU a point")
    print(f"  problem + stage   {_best(lambda: [stage_from_problem(ev.problem_at(p), inverse_models=False) for p in pts], n, args.repeats):7.3f} ms CPU a point")
    print(f"  batch             {_best(lambda: evaluate_batch(ev, pts), n, max(3, args.repeats // 2)):7.3f} ms CPU a point")


if __name__ == "__main__":
    main()

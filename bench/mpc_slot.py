"""Benchmark: the MPC's five simulations of the default run with the Python slot's compiled
shortcut stretches (:mod:`optnano.simulate.kernel_slot`) against the controller's Python step
on every sample (the same controller with ``compiled_stretches=False``: the slot as it was).  CPU seconds (process time) of the five ``simulate`` calls, median of the repeats, the
two paths alternated; and whether every column and the QP counts are equal (bit for bit).

    python bench/mpc_slot.py [--repeats 3]
"""

from __future__ import annotations

import optnano_cli  # noqa: F401  (first: one BLAS thread before NumPy loads, as `optnano` runs)

import argparse
import os
import shutil
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from optnano.mpc import MpcController
from optnano.problem import default_problem
from optnano.run import trajectory_step
from optnano.run.mpc import mpc_design_step
from optnano.simulate import simulate


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    problem = default_problem()
    staging = Path(tempfile.mkdtemp(prefix="optnano-bench-mpc-slot-"))
    try:
        files = [f for f in trajectory_step(problem, 1e-4, staging).files if f.endswith(".csv")]
        built = mpc_design_step(problem, 1e-4, staging)
        assert built is not None
        times: dict[str, list[float]] = {"python step": [], "compiled stretches": []}
        equal = True
        for rep in range(args.repeats + 1):  # the first round unmeasured (numba's cache loaded)
            got = {}
            for name in times:
                ctrls = [MpcController(built.design, compiled_stretches=name != "python step")
                         for _ in files]
                t0 = time.process_time()
                got[name] = [simulate(problem, c, staging / f) for c, f in zip(ctrls, files)]
                if rep:
                    times[name].append(time.process_time() - t0)
                got[name + " qp"] = [c.stats.to_dict() for c in ctrls]
            a, b = got["python step"], got["compiled stretches"]
            equal &= all(np.array_equal(x.columns[k], y.columns[k]) for x, y in zip(a, b)
                         for k in x.columns) and got["python step qp"] == got["compiled stretches qp"]
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    n = sum(q["steps"] for q in got["compiled stretches qp"])
    print(f"default run's MPC (piezo_2dof, daqp), {len(files)} trajectories, {n} samples; CPU s, "
          f"median of {args.repeats}; load {', '.join(f'{x:.1f}' for x in os.getloadavg())}")
    mp, mc = (statistics.median(times[k]) for k in times)
    print(f"{'python step':24s} {mp:8.3f}\n{'compiled stretches':24s} {mc:8.3f}  ({mc / mp:.2f})")
    print(f"every column and the QP counts bit-equal: {equal}")


if __name__ == "__main__":
    main()

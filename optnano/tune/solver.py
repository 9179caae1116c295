"""IPOPT behind an adapter: native return statuses mapped by name to our own.

The solver is built once per problem shape (structure, objective, Ms, number of grid rows
rounded up to a bucket; see :func:`optnano.tune.climb.nlp_bundle`) and reused for every start,
every constraint-generation round, every back-off round and every Pareto point: only the numeric
parameter vector, the constraint bounds and the starting point change.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from enum import Enum
from typing import Any

import casadi as ca
import numpy as np

from optnano.interrupt import interruptible

__all__ = ["SolverStatus", "SolveOutcome", "IpoptSolver"]


class SolverStatus(str, Enum):
    """Our statuses.

    SOLVED, ACCEPTABLE and MAX_ITERATIONS give candidate answers: the tuner never takes the
    optimiser's word for them but verifies each one independently, and reports the status of
    the chosen one (MAX_ITERATIONS: verified feasible, optimality not proven).  The others
    (infeasible, failed) are discarded.
    """

    SOLVED = "solved"
    ACCEPTABLE = "acceptable"
    INFEASIBLE = "infeasible"
    MAX_ITERATIONS = "max-iterations"
    FAILED = "failed"


_IPOPT_STATUS: dict[str, SolverStatus] = {
    "Solve_Succeeded": SolverStatus.SOLVED,
    "Solved_To_Acceptable_Level": SolverStatus.ACCEPTABLE,
    "Infeasible_Problem_Detected": SolverStatus.INFEASIBLE,
    "Maximum_Iterations_Exceeded": SolverStatus.MAX_ITERATIONS,
    "Maximum_CpuTime_Exceeded": SolverStatus.MAX_ITERATIONS,
    "Maximum_WallTime_Exceeded": SolverStatus.MAX_ITERATIONS,
    "Restoration_Failed": SolverStatus.FAILED,
    "Error_In_Step_Computation": SolverStatus.FAILED,
    "Search_Direction_Becomes_Too_Small": SolverStatus.FAILED,
    "Diverging_Iterates": SolverStatus.FAILED,
    "Invalid_Number_Detected": SolverStatus.FAILED,
    "Not_Enough_Degrees_Of_Freedom": SolverStatus.FAILED,
    "User_Requested_Stop": SolverStatus.FAILED,
    "Internal_Error": SolverStatus.FAILED,
}


@dataclass
class SolveOutcome:
    """One IPOPT run.

    Attributes
    ----------
    x : numpy.ndarray
        Final point (scaled decision variables).
    f : float
        Final objective (the NLP's, not verified).
    status : SolverStatus
        Mapped status.
    native_status : str
        IPOPT's ``return_status``.
    iterations : int
        IPOPT iterations.
    time_s : float
        Wall time, s.
    """

    x: np.ndarray
    f: float
    status: SolverStatus
    native_status: str
    iterations: int
    time_s: float

    @property
    def accepted(self) -> bool:
        """True for the statuses listed as candidates (each then verified independently)."""
        return self.status in (SolverStatus.SOLVED, SolverStatus.ACCEPTABLE,
                               SolverStatus.MAX_ITERATIONS)


class IpoptSolver:
    """An IPOPT ``nlpsol`` for one problem shape.

    Parameters
    ----------
    nlp : dict
        ``{x, p, f, g}`` CasADi expressions.
    max_iter : int
        IPOPT's iteration limit.
    """

    def __init__(self, nlp: dict[str, Any], max_iter: int = 150) -> None:
        opts: dict[str, Any] = {
            "expand": True,
            "print_time": False,
            "error_on_fail": False,
            # OPTNANO_IPOPT_PRINT=5 shows IPOPT's log (a debugging aid; silent by default)
            "ipopt.print_level": int(os.environ.get("OPTNANO_IPOPT_PRINT", "0")),
            "ipopt.sb": "yes",
            "ipopt.max_iter": int(max_iter),
            "ipopt.tol": 1e-8,
            "ipopt.acceptable_tol": 1e-5,
            "ipopt.acceptable_iter": 10,
            "ipopt.mu_strategy": "adaptive",
            "ipopt.bound_relax_factor": 0.0,
        }
        self._solver = ca.nlpsol("optnano_tune", "ipopt", nlp, opts)

    def solve(self, x0: np.ndarray, p: np.ndarray, lbx: np.ndarray, ubx: np.ndarray,
              lbg: np.ndarray, ubg: np.ndarray) -> SolveOutcome:
        """Run IPOPT from ``x0`` with parameters ``p``."""
        t0 = time.perf_counter()
        x0c = np.clip(np.asarray(x0, float), lbx, ubx)
        try:
            with interruptible():  # CasADi swallows Ctrl-C: raised here when the solve returns
                sol = self._solver(x0=x0c, p=p, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        except RuntimeError as exc:  # CasADi evaluation errors (NaN in the model)
            return SolveOutcome(x0c, float("nan"), SolverStatus.FAILED, f"error: {exc}", 0,
                                time.perf_counter() - t0)
        stats = self._solver.stats()
        self.last_stats = stats
        native = str(stats.get("return_status", "unknown"))
        status = _IPOPT_STATUS.get(native, SolverStatus.FAILED)
        x = np.asarray(sol["x"]).ravel()
        f = float(sol["f"])
        if not (np.all(np.isfinite(x)) and np.isfinite(f)):
            status = SolverStatus.FAILED
        return SolveOutcome(x, f, status, native, int(stats.get("iter_count", 0)),
                            time.perf_counter() - t0)

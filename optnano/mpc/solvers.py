"""QP backends behind one interface, their statuses mapped by name.

Each backend is set up once with a :class:`~optnano.mpc.qp.QpForm` (the matrices never change)
and then solves for new vectors, warm-started from the previous step.  ``solve`` never raises
for a failed QP: it returns a :class:`QpResult` whose status says what happened, and the
controller decides (hold the last feasible command, count it).
"""

from __future__ import annotations

import enum
import warnings
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from optnano.errors import InputError
from optnano.mpc.qp import QpForm
from optnano.mpc.settings import SolverName

__all__ = ["QpStatus", "QpResult", "QpBackend", "OsqpBackend", "DaqpBackend", "make_backend",
           "OSQP_STATUS", "DAQP_EXITFLAG", "INF"]

#: bounds beyond this are "no bound" for the backends
INF = 1e20


class QpStatus(str, enum.Enum):
    """What a QP solve gave."""

    SOLVED = "solved"
    INACCURATE = "solved-inaccurate"
    MAX_ITER = "max-iter"
    INFEASIBLE = "infeasible"
    FAILED = "failed"

    @property
    def usable(self) -> bool:
        """Whether the solution may be applied (solved to the tolerance asked)."""
        return self is QpStatus.SOLVED


@dataclass(frozen=True)
class QpResult:
    """A QP solution: z, the status and the iterations spent (z may hold NaN when the status is
    not SOLVED; the controller checks the command it takes from z)."""

    z: np.ndarray
    status: QpStatus
    iterations: int
    active: int = -1
    """Constraints active at the solution (nonzero multipliers); -1 when the solver does not
    say."""


class QpBackend(Protocol):
    """What the controller needs of a QP solver."""

    name: str

    def solve(self, q: np.ndarray, l: np.ndarray, u: np.ndarray) -> QpResult:
        """Solve for new vectors (warm-started)."""

    def settings_dict(self) -> dict[str, Any]:
        """The settings in use (JSON-able), for the MPC document."""

    def clear_warm_start(self) -> None:
        """Start the next solve as after a solution with no active constraint (the controller
        applied the unconstrained optimum without the solver)."""


#: OSQP 1.x status *names* (osqp.SolverStatus member names) -> ours; any other is FAILED
OSQP_STATUS: dict[str, QpStatus] = {
    "OSQP_SOLVED": QpStatus.SOLVED,
    "OSQP_SOLVED_INACCURATE": QpStatus.INACCURATE,
    "OSQP_MAX_ITER_REACHED": QpStatus.MAX_ITER,
    "OSQP_TIME_LIMIT_REACHED": QpStatus.MAX_ITER,
    "OSQP_PRIMAL_INFEASIBLE": QpStatus.INFEASIBLE,
    "OSQP_PRIMAL_INFEASIBLE_INACCURATE": QpStatus.INFEASIBLE,
    "OSQP_DUAL_INFEASIBLE": QpStatus.FAILED,
    "OSQP_DUAL_INFEASIBLE_INACCURATE": QpStatus.FAILED,
    "OSQP_NON_CVX": QpStatus.FAILED,
    "OSQP_SIGINT": QpStatus.FAILED,
    "OSQP_UNSOLVED": QpStatus.FAILED,
}

#: DAQP exit flags (daqp's include/constants.h names) -> ours; any other is FAILED
DAQP_EXITFLAG: dict[int, tuple[str, QpStatus]] = {
    1: ("EXIT_OPTIMAL", QpStatus.SOLVED),
    2: ("EXIT_SOFT_OPTIMAL", QpStatus.INACCURATE),
    -1: ("EXIT_INFEASIBLE", QpStatus.INFEASIBLE),
    -2: ("EXIT_CYCLE", QpStatus.FAILED),
    -3: ("EXIT_UNBOUNDED", QpStatus.FAILED),
    -4: ("EXIT_ITERLIMIT", QpStatus.MAX_ITER),
    -5: ("EXIT_NONCONVEX", QpStatus.FAILED),
    -6: ("EXIT_OVERDETERMINED_INITIAL", QpStatus.FAILED),
}


_FAILED = ("", QpStatus.FAILED)


def _finite(b: np.ndarray) -> np.ndarray:
    return np.clip(b, -INF, INF)


class OsqpBackend:
    """OSQP 1.x with its real-time settings: warm starting, no polishing, a bounded iteration
    count, no rho adaptation by time, the status checked by name on every solve.

    eps: the variables are scaled to about 1 (inputs divided by their bound), so eps_abs =
    eps_rel = ``tolerance`` (1e-6 by default) is 1e-6 of the input range, about 10 uV on a
    10 V input and 0.1 nm of piezo stroke, well below the D/A step (0.3 mV).
    """

    name = "osqp"

    def __init__(self, form: QpForm, tolerance: float = 1e-6, max_iter: int = 200) -> None:
        import osqp
        import scipy.sparse as sp

        self._osqp = osqp
        q, l, u = form.vectors(np.zeros(form.Fq.shape[1]))
        self.settings = {"warm_starting": True, "polishing": False, "max_iter": int(max_iter),
                         "eps_abs": float(tolerance), "eps_rel": float(tolerance),
                         "eps_prim_inf": 1e-9, "eps_dual_inf": 1e-9, "check_termination": 5,
                         "adaptive_rho": True, "adaptive_rho_interval": 25, "scaling": 10,
                         "verbose": False}
        self._solver = osqp.OSQP(algebra="builtin")
        self._solver.setup(sp.triu(sp.csc_matrix(form.P), format="csc"), q, sp.csc_matrix(form.A),
                           _finite(l), _finite(u), **self.settings)
        self._names = {int(m.value): m.name for m in osqp.SolverStatus}

    def solve(self, q: np.ndarray, l: np.ndarray, u: np.ndarray) -> QpResult:
        self._solver.update(q=q, l=l, u=u)  # finite: the controller clips once
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # statuses are handled below, by name
            res = self._solver.solve(raise_error=False)
        name = self._names.get(int(res.info.status_val), "")
        status = OSQP_STATUS.get(name, QpStatus.FAILED)
        z = np.asarray(res.x, dtype=float)
        if status.usable and not np.all(np.isfinite(z)):
            status = QpStatus.FAILED
        return QpResult(z, status, int(res.info.iter))

    def settings_dict(self) -> dict[str, Any]:
        return {k: v for k, v in self.settings.items() if k != "verbose"}

    def clear_warm_start(self) -> None:
        """Nothing: the controller takes the shortcut only with daqp (OSQP is not exact)."""


class DaqpBackend:
    """DAQP (dual active-set, exact) on a QP whose first rows are simple bounds.

    The workspace is set up once (``daqp.Model``); each step updates f and the moving bounds,
    and the active set of the previous step is the warm start.
    """

    name = "daqp"

    def __init__(self, form: QpForm, tolerance: float = 1e-6, max_iter: int = 200) -> None:
        import daqp

        if form.n_box != form.P.shape[0]:
            raise InputError("DAQP needs the condensed formulation (simple bounds on every "
                             "variable first).")
        q, l, u = form.vectors(np.zeros(form.Fq.shape[1]))
        self._A = np.ascontiguousarray(form.A[form.n_box:])
        self._model = daqp.Model()
        # primal_tol: constraint violation accepted (scaled inputs); dual_tol stays at DAQP's
        # 1e-12: a looser one accepts wrong-signed multipliers, i.e. a wrong active set
        self.settings = {"primal_tol": float(tolerance), "iter_limit": int(max_iter)}
        flag = self._model.setup(np.ascontiguousarray(form.P), q, self._A, _finite(u), _finite(l),
                                 np.zeros(l.size, dtype=np.int32))
        flag = flag[0] if isinstance(flag, tuple) else flag
        if flag < 0:
            raise InputError(f"DAQP could not set the QP up (exit flag {flag}): the Hessian is "
                             "not positive definite.")
        self._model.settings = self.settings
        self._no_active = np.zeros(l.size, dtype=np.int32)
        self._cold = False

    def solve(self, q: np.ndarray, l: np.ndarray, u: np.ndarray) -> QpResult:
        if self._cold:  # no active constraint to start from (DAQP's sense flags cleared)
            self._cold = False
            self._model.update(f=q, bupper=u, blower=l, sense=self._no_active)
        else:  # finite: the controller clips once
            self._model.update(f=q, bupper=u, blower=l)
        x, _fval, flag, info = self._model.solve()
        status = DAQP_EXITFLAG.get(flag, _FAILED)[1]
        # finiteness: checked by the caller
        return QpResult(x, status, info["iterations"], int(np.count_nonzero(info["lam"])))

    def settings_dict(self) -> dict[str, Any]:
        return dict(self.settings)

    def clear_warm_start(self) -> None:
        self._cold = True


class GiBackend:
    """optnano's dual active-set solver (:mod:`optnano.mpc.gi`, compiled by numba) on the
    condensed QP: exact, warm-started from the previous solve's active set."""

    name = "gi"
    _STATUS = (QpStatus.SOLVED, QpStatus.MAX_ITER, QpStatus.INFEASIBLE)

    def __init__(self, form: QpForm, tolerance: float = 1e-6, max_iter: int = 1000) -> None:
        from optnano.mpc.gi import constraint_rows, gi_qp

        if form.n_box != form.P.shape[0]:
            raise InputError("the gi solver needs the condensed formulation.")
        self._Hinv = np.ascontiguousarray(0.5 * (np.linalg.inv(form.P) + np.linalg.inv(form.P).T))
        self._rows = constraint_rows(form.A)
        self._qp = gi_qp()
        nv, nc = form.P.shape[0], form.A.shape[0]
        self._ws = (np.zeros(2 * nc, dtype=np.int64), np.zeros(nv + 1, dtype=np.int64),
                    np.zeros(nv + 1), np.zeros((nv + 1, nv)), np.zeros((nv + 1, nv)),
                    np.zeros(nv), np.zeros(nv), np.zeros(nv + 1), np.zeros(nv + 1),
                    np.zeros(nv + 1), np.zeros(nv + 2, dtype=np.int64))
        self.settings = {"tolerance": min(float(tolerance), 1e-9), "max_iter": int(max_iter)}

    def solve(self, q: np.ndarray, l: np.ndarray, u: np.ndarray) -> QpResult:
        i1, a1, i2, a2 = self._rows
        x = -self._Hinv @ q
        st, its = self._qp(x, l, u, self._Hinv, i1, i2, a1, a2, self.settings["tolerance"],
                           self.settings["max_iter"], *self._ws)
        return QpResult(x, self._STATUS[st], int(its))

    def settings_dict(self) -> dict[str, Any]:
        return dict(self.settings)

    def clear_warm_start(self) -> None:
        """Nothing: the controller takes the shortcut only with daqp (gi's step starts from the
        unconstrained minimum itself, compiled)."""


def make_backend(name: SolverName, form: QpForm, tolerance: float, max_iter: int) -> QpBackend:
    """The backend ``name`` set up on ``form``."""
    if name is SolverName.DAQP:
        return DaqpBackend(form, tolerance, max_iter)
    if name is SolverName.GI:
        return GiBackend(form, tolerance, max_iter)
    return OsqpBackend(form, tolerance, max_iter)


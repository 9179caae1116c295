"""The MPC as a controller object: ``reset()`` and ``step(y, r_preview) -> u``.

Every step: the observer's correction from the measured outputs, the QP's vectors from the
estimate and the preview (one matrix-vector product, the matrices composed once), the QP solve
(warm-started), the command clipped onto the bounds (so that a solver tolerance never shows as
a violated bound), then the observer's prediction.  With DAQP (exact), a step whose QP's
unconstrained optimum meets every bound applies that optimum (it is the QP's solution) from one
composed product, without the solver (:mod:`optnano.mpc.shortcut`).  A step whose QP is infeasible or failed
holds the last command and is counted; one that stops at the iteration bound applies its
(clipped) iterate and is counted as inexact.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from optnano.errors import InputError
from optnano.mpc.condensed import build_condensed
from optnano.mpc.design import MpcDesign
from optnano.mpc.observer import state_scales
from optnano.mpc.qp import QpForm, from_condensed
from optnano.mpc.settings import SolverName
from optnano.mpc.shortcut import MARGIN, build_shortcut
from optnano.mpc.solvers import INF, QpBackend, QpStatus, make_backend
from optnano.mpc.sparse import build_sparse

__all__ = ["MpcController", "MpcStats", "ShortcutView", "StepMatrices", "build_form", "step_matrices"]

_SOLVED = QpStatus.SOLVED
_MAX = np.maximum.reduce


@dataclass
class MpcStats:
    """What the controller has done since ``reset``."""

    steps: int = 0
    held: int = 0
    """Steps whose QP was infeasible or failed: the last command was held."""
    inexact: int = 0
    """Steps that stopped at the iteration bound or solved inaccurately."""
    unconstrained: int = 0
    """Steps whose QP's unconstrained optimum met every bound: that optimum (the QP's solution)
    was applied without calling the solver (solved, zero iterations)."""
    max_iterations: int = 0
    """The most iterations of one solver call (0 when no step called the solver)."""
    solver_statuses: Counter = field(default_factory=Counter)
    """The statuses of the steps that called the solver."""

    @property
    def statuses(self) -> Counter:
        """Every step's status: the solver's, and solved for the unconstrained steps."""
        out = Counter(self.solver_statuses)
        if self.unconstrained:
            out[QpStatus.SOLVED] += self.unconstrained
        return out

    def to_dict(self) -> dict[str, object]:
        return {"steps": self.steps, "held": self.held, "inexact": self.inexact,
                "unconstrained": self.unconstrained, "max_iterations": self.max_iterations,
                "statuses": {k.value: v for k, v in self.statuses.items()}}


def build_form(design: MpcDesign, solver: SolverName) -> QpForm:
    """The QP form a backend needs: condensed for DAQP and osqp-condensed, sparse for OSQP."""
    pred = design.prediction()
    if solver is SolverName.OSQP:
        n, nd = pred.n_plant, pred.n_dist
        sx = state_scales(design.model.A[:n, :n], design.model.held * design.u_scale()[None, :])
        d_scale = (design.u_scale() if design.observer.disturbance.value == "input"
                   else np.abs(np.diag(design.model.C[:, :n] @ np.linalg.pinv(
                       np.eye(n) - design.model.A[:n, :n]) @ design.model.held)) * design.u_scale())
        x_scale = np.concatenate([sx, d_scale[:nd], np.tile(design.u_scale(), pred.n_buffer)])
        return build_sparse(pred, design.horizon, design.weights, design.bounds, x_scale,
                            design.u_scale())
    return from_condensed(build_condensed(pred, design.horizon, design.weights, design.bounds))


@dataclass(frozen=True)
class StepMatrices:
    """One step as matrix products, composed once.

    With z = [xo; b; y; u_(k-1); r_(k+1..k+N)] (xo: the observer's predicted [x; d], b: the
    buffered commands), ``W z = [q; shift; xo_next - Nu u_k]``: the QP's linear term, the shift
    of its moving bound rows, and (with ``Nu u_k`` added) the next predicted estimate.
    """

    W: np.ndarray
    Nu: np.ndarray
    nq: int
    ns: int
    slices: dict[str, slice]


def step_matrices(design: MpcDesign, form: QpForm) -> StepMatrices:
    """The composed step of ``design`` for the QP ``form``."""
    pred = design.prediction()
    A_o, C_o = design.observer.augmented(design.model)
    no, nu, ny, N = A_o.shape[0], pred.nu, pred.ny, design.horizon
    nb = pred.n_buffer * nu
    n = design.model.n_plant
    L = design.observer.L
    nz = no + nb + ny + nu + N * ny
    Jx = np.zeros((no, nz))  # the corrected estimate [x; d](k|k)
    Jx[:, :no] = np.eye(no) - L @ C_o
    Jx[:, no:no + nb] = -L @ design.model.C[:, n:]
    Jx[:, no + nb:no + nb + ny] = L
    J = np.zeros((pred.nx + nu + N * ny, nz))  # p = [x; d; b; u_prev; R]
    J[:no] = Jx
    J[no:no + nb, no:no + nb] = np.eye(nb)
    J[no + nb:, no + nb + ny:] = np.eye(nu + N * ny)
    Nx = A_o @ Jx
    Nx[:n, no:no + nb] += design.model.A[:n, n:]
    Nu = np.zeros((no, nu))
    Nu[:n] = design.model.B[:n]
    W = np.ascontiguousarray(np.vstack([form.Fq @ J, form.Fs @ J, Nx]))
    slices = {"xo": slice(0, no), "b": slice(no, no + nb), "y": slice(no + nb, no + nb + ny),
              "u": slice(no + nb + ny, no + nb + ny + nu), "r": slice(no + nb + ny + nu, nz)}
    return StepMatrices(W, Nu, form.Fq.shape[0], form.Fs.shape[0], slices)


@dataclass(frozen=True)
class ShortcutView:
    """What a compiled loop needs to take a controller's shortcut steps itself: the product
    ``G`` (:class:`~optnano.mpc.shortcut.Shortcut`), the controller's ``[z; 1]`` (written in
    place), where the outputs, the preview and the last command sit in it, the size of the
    state the product updates, the check rows and their margin."""

    G: np.ndarray
    z: np.ndarray
    y_at: int
    r_at: int
    u_at: int
    n_state: int
    check_start: int
    check_stop: int
    margin: float


class MpcController:
    """The MPC of a design, ready to run.

    Parameters
    ----------
    design : MpcDesign
    solver : SolverName, optional
        Override the design's backend.
    shortcut : bool, optional
        With an exact solver (daqp), apply the QP's unconstrained optimum when it meets every
        bound, without calling the solver (:mod:`optnano.mpc.shortcut`; the same plan to
        rounding).  False: the solver on every step.
    compiled_stretches : bool, optional
        Let the simulator's Python slot take the shortcut steps, with the stage, in compiled
        stretches (:meth:`shortcut_view`; the same commands to the bit).  False: every step
        through :meth:`step` in Python (the reference the compiled stretches are checked and
        timed against).
    """

    def __init__(self, design: MpcDesign, solver: SolverName | None = None,
                 shortcut: bool = True, *, compiled_stretches: bool = True) -> None:
        self.design = design
        self.compiled_stretches = compiled_stretches
        self.shortcut = shortcut
        self.solver_name = solver or design.solver
        self.form = build_form(design, self.solver_name)
        self.backend: QpBackend = make_backend(self.solver_name, self.form, design.tolerance,
                                               design.max_iter)
        self.horizon = design.horizon
        pred = design.prediction()
        self._nr = self.horizon * pred.ny
        self.nu, self.ny, self.nb = pred.nu, pred.ny, pred.n_buffer * pred.nu
        self._compose(design)
        self._shortcut_setup(shortcut and self.solver_name is SolverName.DAQP)
        self._gi: tuple | None = (self._gi_setup(design) if self.solver_name is SolverName.GI
                                  else None)
        self.stats = MpcStats()
        self.reset()

    def _gi_setup(self, design: MpcDesign) -> tuple:
        """The compiled step and its packed data and workspaces."""
        from optnano.mpc.gi import gi_data, gi_step, pack

        g = gi_data(design)
        self._x = np.zeros(g.nv)
        self._u_out = np.zeros(self.nu)
        sl = g.slices
        F, I, M = pack(g, min(design.tolerance, 1e-9), design.max_iter, self.nu, sl["y"].start,
                       sl["u"].start, sl["r"].start)
        return (gi_step(), F, I, M)

    def with_bounds(self, umin: np.ndarray, umax: np.ndarray) -> "MpcController":
        """A controller of this design with the input box ``[umin, umax]`` (the plant's input
        units; the slew bound, solver, shortcut and compiled stretches kept)."""
        import dataclasses

        b = self.design.bounds
        bounds = type(b)(np.asarray(umin, float), np.asarray(umax, float), b.dumax)
        return MpcController(dataclasses.replace(self.design, bounds=bounds), self.solver_name,
                             self.shortcut, compiled_stretches=self.compiled_stretches)

    @property
    def needs_warm_up(self) -> bool:
        """True when the first step would compile code: the gi backend's compiled step, not
        yet compiled in this process (numba compiles it on first use, ~10-20 s, and caches it
        on disk; a later process loads it in well under a second)."""
        return self._gi is not None and not self._gi[0].signatures

    def warm_up(self) -> None:
        """Compile (or load from numba's cache) what the first step would, now, so that no
        step's time includes it: the gi step is run once on copies of its data and state, with
        zero outputs and references (the controller's state is left as it was)."""
        if self._gi is None:
            return
        kernel, F, I, M = self._gi
        kernel(np.zeros(self.ny), np.zeros(self._nr), self._zw.copy(), self._u_out.copy(),
               self._x.copy(), F.copy(), I.copy(), M.copy())

    def _shortcut_setup(self, on: bool) -> None:
        """The composed unconstrained step (:mod:`optnano.mpc.shortcut`), when ``on``."""
        fast = (build_shortcut(self.form, self._W, self._Nu, self._nq, self._ns,
                               self._sl["xo"].stop, self.nb) if on else None)
        self._fast = fast
        self._fast_G = np.zeros((0, 0)) if fast is None else fast.G
        self._fast_rows = slice(0) if fast is None else fast.check
        ns = 0 if fast is None else fast.n_state
        self._z_state, self._g_state, self._g_u = self._z[:ns], slice(self.nu, self.nu + ns), slice(
            0, self.nu)
        self._cold = False  # the last step took the shortcut: no active set to warm-start from
        self._try_fast = fast is not None  # False after a solve with an active bound: then the
        # next step goes to the solver first (its QP most likely has one too)

    @property
    def takes_shortcut(self) -> bool:
        """True when the next step tries the shortcut first (:meth:`shortcut_view`)."""
        return self._try_fast

    def shortcut_view(self) -> ShortcutView | None:
        """The shortcut's product and the controller's ``[z; 1]`` (the array itself, written
        in place), for a compiled loop that takes the shortcut steps itself
        (:mod:`optnano.simulate.kernel_slot`); None without a shortcut.  Such a loop records
        the steps it took with :meth:`record_shortcut`.  None too with
        ``compiled_stretches=False``."""
        fast = self._fast
        if fast is None or not self.compiled_stretches:
            return None
        sl = self._sl
        return ShortcutView(fast.G, self._z, sl["y"].start, sl["r"].start, sl["u"].start,
                            fast.n_state, fast.check.start, fast.check.stop, MARGIN)

    def record_shortcut(self, steps: int) -> None:
        """``steps`` shortcut steps taken outside :meth:`step` (by a compiled loop on
        :meth:`shortcut_view`'s arrays), counted as :meth:`step` counts its own."""
        if steps <= 0:
            return
        st = self.stats
        st.steps += steps
        st.unconstrained += steps
        self.last_status = _SOLVED
        self._cold = True

    @property
    def ts_s(self) -> float:
        return self.design.ts_s

    def _compose(self, design: MpcDesign) -> None:
        sm = step_matrices(design, self.form)
        self._W, self._Nu, self._nq, self._ns = sm.W, sm.Nu, sm.nq, sm.ns
        self._sl = sm.slices
        nz = sm.W.shape[1]
        self._z = np.zeros(nz + 1)  # [z; 1]: the shortcut's product takes the constant
        self._z[nz] = 1.0
        self._zw = self._z[:nz]
        self._umin, self._umax = design.bounds.umin, design.bounds.umax
        self._dumax = design.bounds.dumax
        self._umin_l, self._umax_l = self._umin.tolist(), self._umax.tolist()
        self._dumax_l = self._dumax.tolist()
        self._lo = np.clip(self.form.l0, -INF, INF)
        self._hi = np.clip(self.form.u0, -INF, INF)
        rows = self.form.rows
        contiguous = rows.size and np.all(np.diff(rows) == 1)
        self._rows = slice(int(rows[0]), int(rows[-1]) + 1) if contiguous else rows
        self._l0r, self._u0r = self._lo[self._rows].copy(), self._hi[self._rows].copy()
        # views of z and of the bound vectors the step writes in place (no per-step lookups)
        z = self._z
        self._zy, self._zr, self._zu = z[sm.slices["y"]], z[sm.slices["r"]], z[sm.slices["u"]]
        self._zxo, self._zb = z[sm.slices["xo"]], z[sm.slices["b"]]
        self._lo_rows = self._lo[self._rows] if isinstance(self._rows, slice) else None
        self._hi_rows = self._hi[self._rows] if isinstance(self._rows, slice) else None
        self._first = self.form.first

    _GI_STATUS = (QpStatus.SOLVED, QpStatus.MAX_ITER, QpStatus.INFEASIBLE, QpStatus.FAILED)

    def _step_gi(self, y: np.ndarray, R: np.ndarray) -> np.ndarray:
        """The compiled step: observer, QP, clipping and bookkeeping in one call."""
        assert self._gi is not None  # only called when set up (not input validation)
        kernel, F, I, M = self._gi
        st, its = kernel(y, R, self._zw, self._u_out, self._x, F, I, M)
        status = self._GI_STATUS[st]
        s = self.stats
        s.steps += 1
        s.solver_statuses[status] += 1
        if its > s.max_iterations:
            s.max_iterations = its
        if st == 1:
            s.inexact += 1
        elif st >= 2:
            s.held += 1
        self.last_status = status
        return self._u_out.copy()

    def _clip(self, u: np.ndarray, u_prev: np.ndarray) -> np.ndarray | None:
        """u onto the box and the slew bound around u_prev (removes solver-tolerance excess);
        None when u is not finite."""
        out = u.tolist()
        if not all(map(math.isfinite, out)):
            return None
        for i, (a, p) in enumerate(zip(out, u_prev.tolist())):
            lo = max(self._umin_l[i], p - self._dumax_l[i])
            hi = min(self._umax_l[i], p + self._dumax_l[i])
            out[i] = lo if a < lo else (hi if a > hi else a)
        return np.array(out)

    def reset(self, u0: np.ndarray | None = None) -> None:
        """Back to the initial state: zero estimate, every buffered command ``u0`` (default 0,
        clipped onto the bounds)."""
        u = np.zeros(self.nu) if u0 is None else np.asarray(u0, dtype=float).reshape(self.nu)
        u = np.clip(u, self._umin, self._umax)
        self._z[:-1] = 0.0
        self._cold = True  # no active set carried over from before the reset
        self._try_fast = self._fast is not None
        self._z[self._sl["b"]] = np.tile(u, self.nb // self.nu) if self.nb else 0.0
        self._z[self._sl["u"]] = u
        if self._gi is not None:  # the compiled step's warm start: none after a reset (as the C)
            _, _, I, M = self._gi
            I[M[3 * 29] + M[3 * 29 + 1] - 1] = 0
        self.stats = MpcStats()
        self.last_status = QpStatus.SOLVED

    def step(self, y: np.ndarray, r_preview: np.ndarray) -> np.ndarray:
        """One sample: measured outputs y (ny, m) and the preview r_(k+1) ... r_(k+N) (N x ny, m)
        -> the command u_k (nu, V), to be applied after the computation delay."""
        R = np.asarray(r_preview, dtype=float).reshape(-1)
        if R.size != self._nr or (y.size if type(y) is np.ndarray else np.size(y)) != self.ny:
            raise InputError(f"step takes {self.ny} outputs and {self.horizon} x {self.ny} "
                             f"references (received {np.size(y)} and {R.size} values).")
        if self._try_fast:  # the shortcut: one product, one maximum (see optnano.mpc.shortcut)
            self._zy[:] = y
            self._zr[:] = R
            g = self._fast_G @ self._z
            if not _MAX(g[self._fast_rows]) <= -MARGIN:  # a bound would bind (or not finite:
                return self._step_solver()  # the solver's path holds the command)
            # the unconstrained optimum meets every bound: it is the QP's solution
            self._z_state[:] = g[self._g_state]  # next [xo; b]
            u = g[self._g_u]
            self._zu[:] = u
            st = self.stats
            st.steps += 1
            st.unconstrained += 1
            self.last_status = _SOLVED
            self._cold = True
            return u
        if self._gi is not None:
            return self._step_gi(np.asarray(y, dtype=float), R)
        self._zy[:] = y
        self._zr[:] = R
        return self._step_solver()

    def _step_solver(self) -> np.ndarray:
        """The step through the QP solver (z holds y and the preview already)."""
        w = self._W @ self._zw
        nq, ns = self._nq, self._ns
        if ns:
            sh = w[nq:nq + ns]
            if self._lo_rows is not None:
                np.add(self._l0r, sh, out=self._lo_rows)
                np.add(self._u0r, sh, out=self._hi_rows)
            else:
                self._lo[self._rows] = self._l0r + sh
                self._hi[self._rows] = self._u0r + sh
        if self._cold:  # warm start as after a solve with no active constraint
            self._cold = False
            self.backend.clear_warm_start()
        res = self.backend.solve(w[:nq], self._lo, self._hi)
        # a bound active now: the next step's QP most likely has one too, so it goes straight
        # to the solver (skipping the shortcut's product saves its time; either path is exact)
        self._try_fast = self._fast is not None and res.active <= 0
        u_prev = self._zu
        st = self.stats
        status = res.status
        st.steps += 1
        st.solver_statuses[status] += 1
        if res.iterations > st.max_iterations:
            st.max_iterations = res.iterations
        self.last_status = status
        u = None
        if status is QpStatus.SOLVED or status is QpStatus.MAX_ITER or status is QpStatus.INACCURATE:
            u = self._clip(self.form.u_scale * res.z[self._first], u_prev)
            if status is not QpStatus.SOLVED and u is not None:
                st.inexact += 1
        if u is None:  # infeasible, failed or not finite: hold the last command
            if status is QpStatus.SOLVED:
                st.solver_statuses[QpStatus.SOLVED] -= 1
                st.solver_statuses[QpStatus.FAILED] += 1
                self.last_status = QpStatus.FAILED
            st.held += 1
            u = u_prev.copy()
        np.add(w[nq + ns:], self._Nu @ u, out=self._zxo)
        if self.nb:
            b = self._zb
            b[self.nu:] = b[:-self.nu].copy()
            b[:self.nu] = u
        u_prev[:] = u
        return u

    def plan(self, xi: np.ndarray, u_prev: np.ndarray,
             r_preview: np.ndarray) -> tuple[np.ndarray, QpStatus]:
        """Solve the QP for a given prediction state, without the observer: the planned
        commands u_k ... u_(k+N-1) (N x nu, V) and the status.

        Parameters
        ----------
        xi : numpy.ndarray
            The prediction state [x; d; b] (plant states, disturbance, buffered commands).
        u_prev : numpy.ndarray
            The last command u_(k-1), V.
        r_preview : numpy.ndarray
            N x ny references r_(k+1) ... r_(k+N), m.
        """
        p = np.concatenate([np.asarray(xi, dtype=float), np.asarray(u_prev, dtype=float),
                            np.asarray(r_preview, dtype=float).reshape(-1)])
        q, lo, hi = self.form.vectors(p)
        res = self.backend.solve(q, np.clip(lo, -INF, INF), np.clip(hi, -INF, INF))
        first = self.form.first.start
        v = res.z[first:first + self.horizon * self.nu]
        U = (np.tile(self.form.u_scale, self.horizon) * v).reshape(self.horizon, self.nu)
        return U, res.status

    def estimate(self) -> dict[str, np.ndarray]:
        """The observer's predicted plant state and disturbance for the next sample."""
        n = self.design.model.n_plant
        xo = self._z[self._sl["xo"]]
        return {"x": xo[:n].copy(), "d": xo[n:].copy()}

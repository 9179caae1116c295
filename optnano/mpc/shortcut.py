"""The step whose QP has no active constraint, as one matrix-vector product (exact).

The condensed QP ``min 1/2 v'Pv + q'v  s.t.  l <= A v <= u`` is strictly convex (P positive
definite), so its unconstrained minimiser ``v* = -P^-1 q`` is its solution whenever v* meets
every constraint (the KKT conditions hold with zero multipliers).  Everything in a step is
linear in the step vector z = [xo; b; y; u_(k-1); R] (:class:`~optnano.mpc.controller.
StepMatrices`): q, the moving bounds, hence v*, its constraint rows, the command u_k and the
next state of the controller.  :func:`build_shortcut` composes them once into one matrix over
[z; 1] whose product gives

* the command u_k (V),
* the controller's next [xo; b] (the observer's prediction and the shifted command buffer),
* one row per finite bound, ``(A_r v* - bound_r) / w_r`` for upper bounds and
  ``(bound_r - A_r v*) / w_r`` for lower ones (w_r: the half-width of the row's interval), all
  <= 0 exactly when v* is feasible (NaN when z is not finite: then the solver's path runs,
  which holds the last command; without any bound, rows that are -1 for a finite command).

The controller applies the product when its largest check row is at most ``-MARGIN`` (v* lies
inside every bound by 1e-9 of the interval's half-width, far above the rounding of the product,
so a command it applies never leaves a bound) and runs the QP solver otherwise.  Only exact
(active-set) solvers take the shortcut: their solution of such a QP is v* itself, to rounding.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from optnano.mpc.qp import QpForm

__all__ = ["MARGIN", "Shortcut", "build_shortcut"]

#: how far inside every bound (a fraction of the row's half-width) v* must lie to be applied
MARGIN = 1e-9
#: bounds at or beyond this magnitude are "no bound" (as the backends' INF)
_NO_BOUND = 1e20


@dataclass(frozen=True)
class Shortcut:
    """The composed unconstrained step: ``g = G [z; 1]``.

    Attributes
    ----------
    G : numpy.ndarray
        (nu + n_state + n_check) x (nz + 1).
    n_state : int
        Rows nu .. nu + n_state of g are the next z[:n_state] (= [xo; b]).
    check : slice
        The check rows of g (v* is applied when their maximum is <= -MARGIN).
    """

    G: np.ndarray
    n_state: int
    check: slice


def _check_rows(form: QpForm, V: np.ndarray, shift: np.ndarray) -> np.ndarray:
    """One row over [z; 1] per finite bound of the QP: <= 0 when v* = V z meets it."""
    nz = V.shape[1]
    Av = form.A @ V  # the constraint rows of v*, without their moving part
    Av[form.rows] -= shift  # the rows that move with u_(k-1): A_r v* - shift_r against l0, u0
    lo, hi = form.l0, form.u0
    has_lo, has_hi = np.abs(lo) < _NO_BOUND, np.abs(hi) < _NO_BOUND
    half = np.where(has_lo & has_hi, 0.5 * (np.where(has_hi, hi, 0.0) - np.where(has_lo, lo, 0.0)),
                    1.0)
    rows = []
    for r in np.flatnonzero(has_hi):
        rows.append(np.append(Av[r], -hi[r]) / half[r])
    for r in np.flatnonzero(has_lo):
        rows.append(np.append(-Av[r], lo[r]) / half[r])
    return np.array(rows) if rows else np.zeros((0, nz + 1))


def build_shortcut(form: QpForm, W: np.ndarray, Nu: np.ndarray, nq: int, ns: int,
                   n_obs: int, n_buffer: int) -> Shortcut:
    """The unconstrained step of the condensed QP ``form`` for the composed step ``W`` (see
    :func:`~optnano.mpc.controller.step_matrices`: ``W z = [q; shift; xo_next - Nu u_k]``).

    Parameters
    ----------
    form : QpForm
        The condensed QP (z = v, A = [I; S]).
    W, Nu : numpy.ndarray
        The composed step and the input's part of the observer's prediction.
    nq, ns : int
        Rows of W that are q and the bound shift.
    n_obs, n_buffer : int
        Sizes of xo and of the command buffer b (entries) in z.
    """
    nz = W.shape[1]
    nu = Nu.shape[1]
    V = -np.linalg.solve(form.P, W[:nq])  # v* = V z
    U = form.u_scale[:, None] * V[form.first]  # u_k = U z (V)
    state = np.zeros((n_obs + n_buffer, nz))
    state[:n_obs] = W[nq + ns:] + Nu @ U  # xo_next
    if n_buffer:
        state[n_obs:n_obs + nu] = U  # b_next = [u_k; b[:-nu]]
        state[n_obs + nu:, n_obs:n_obs + n_buffer - nu] = np.eye(n_buffer - nu)
    shift = np.zeros((form.rows.size, nz)) if ns == 0 else W[nq:nq + ns]
    checks = _check_rows(form, V, shift)
    if checks.shape[0] == 0:  # no bound at all: rows that are -1 for a finite command only
        checks = np.hstack([1e-300 * U, -np.ones((nu, 1))])
    top = np.hstack([np.vstack([U, state]), np.zeros((nu + state.shape[0], 1))])
    G = np.ascontiguousarray(np.vstack([top, checks]))
    n0 = nu + state.shape[0]
    return Shortcut(G, state.shape[0], slice(n0, n0 + checks.shape[0]))

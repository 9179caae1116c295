"""The sparse formulation of the MPC: states and inputs as variables, the dynamics as equalities.

Variables z = [xi_1/T; ...; xi_N/T; v_0; ...; v_(N-1)] (states divided by their scales T,
inputs by u_scale), constraints::

    xi_1/T - As v_0            = As xi_0/T          (the only rows that move with p)
    xi_(i+1)/T - As xi_i/T - Bs v_i = 0
    umin/s <= v_i <= umax/s,   |v_i - v_(i-1)| <= dumax/s  (v_(-1) = u_(k-1)/s)

and the same cost as :mod:`optnano.mpc.condensed`, so both give the same commands.  This is the
form OSQP's MPC examples use: P and A are sparse and grow linearly with the horizon.
"""

from __future__ import annotations

import numpy as np

from optnano.mpc.condensed import target_matrix, difference_matrix
from optnano.mpc.prediction import Bounds, Prediction, Weights
from optnano.mpc.qp import QpForm

__all__ = ["build_sparse"]


def build_sparse(pred: Prediction, horizon: int, weights: Weights, bounds: Bounds,
                 x_scale: np.ndarray, u_scale: np.ndarray) -> QpForm:
    """The sparse QP (dense arrays of the sparse matrices; the backend keeps the pattern).

    Parameters
    ----------
    x_scale : numpy.ndarray
        Scale of every entry of xi (its own units).
    u_scale : numpy.ndarray
        Input scale per axis (V).
    """
    N, nx, nu, ny = horizon, pred.nx, pred.nu, pred.ny
    nX, nV = N * nx, N * nu
    n_p = nx + nu + N * ny
    Tm = np.diag(x_scale)
    As = np.diag(1.0 / x_scale) @ pred.A @ Tm
    Bs = np.diag(1.0 / x_scale) @ pred.B @ np.diag(u_scale)
    s = np.tile(u_scale, N)
    CT = pred.C @ Tm
    Qy = np.diag(weights.q)
    P = np.zeros((nX + nV, nX + nV))
    Fq = np.zeros((nX + nV, n_p))
    for i in range(N):
        blk = slice(i * nx, (i + 1) * nx)
        P[blk, blk] = CT.T @ Qy @ CT
        Fq[blk, nx + nu + i * ny:nx + nu + (i + 1) * ny] = -CT.T @ Qy
    Dm = difference_matrix(N, nu)
    Rb, Rdb = np.diag(np.tile(weights.r, N)), np.diag(np.tile(weights.rd, N))
    P[nX:, nX:] = s[:, None] * (Rb + Dm.T @ Rdb @ Dm) * s[None, :]
    E = np.zeros((nV, n_p))
    E[:nu, nx:nx + nu] = np.eye(nu)
    Fq[nX:] = -(s[:, None] * (Rb @ target_matrix(pred, N) + Dm.T @ Rdb @ E))
    c = float(np.max(np.diag(P)))
    P, Fq = P / c, Fq / c
    # dynamics
    Aeq = np.zeros((nX, nX + nV))
    for i in range(N):
        Aeq[i * nx:(i + 1) * nx, i * nx:(i + 1) * nx] = np.eye(nx)
        Aeq[i * nx:(i + 1) * nx, nX + i * nu:nX + (i + 1) * nu] = -Bs
        if i:
            Aeq[i * nx:(i + 1) * nx, (i - 1) * nx:i * nx] = -As
    Abox = np.hstack([np.zeros((nV, nX)), np.eye(nV)])
    blocks = [Aeq, Abox]
    l0 = [np.zeros(nX), np.tile(bounds.umin, N) / s]
    u0 = [np.zeros(nX), np.tile(bounds.umax, N) / s]
    Fs = np.zeros((nx, n_p))
    Fs[:, :nx] = As @ np.diag(1.0 / x_scale)
    rows = [np.arange(nx)]
    shifts = [Fs]
    if bounds.has_slew:
        blocks.append(np.hstack([np.zeros((nV, nX)), Dm]))
        l0.append(-np.tile(bounds.dumax, N) / s)
        u0.append(np.tile(bounds.dumax, N) / s)
        rows.append(nX + nV + np.arange(nu))
        Fsl = np.zeros((nu, n_p))
        Fsl[:, nx:nx + nu] = np.diag(1.0 / u_scale)
        shifts.append(Fsl)
    A = np.vstack(blocks)
    # the box rows are not the first rows here: n_box = 0 (no simple bounds on z[:n])
    return QpForm(P, A, Fq, np.concatenate(l0), np.concatenate(u0), np.concatenate(rows),
                  np.vstack(shifts), 0, slice(nX, nX + nu), u_scale)

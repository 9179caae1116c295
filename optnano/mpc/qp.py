"""One QP form for every formulation and backend: fixed matrices, affine vectors.

``min 1/2 z'Pz + q'z  s.t.  l <= A z <= u`` with q = Fq p, and l = l0 + shift, u = u0 + shift
where only the rows ``rows`` shift, by ``Fs p``.  The first command is
``u_k = u_scale * z[first]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from optnano.mpc.condensed import CondensedQP

__all__ = ["QpForm", "from_condensed"]


@dataclass(frozen=True)
class QpForm:
    """A parametric QP.

    Attributes
    ----------
    P, A : numpy.ndarray
        Hessian (nz x nz, positive definite) and constraint matrix (m x nz), dense.
    Fq : numpy.ndarray
        q = Fq p.
    l0, u0 : numpy.ndarray
        Constraint bounds without the parameter term (+-inf allowed).
    rows : numpy.ndarray
        Indices of the constraint rows whose bounds shift with p.
    Fs : numpy.ndarray
        The shift of those rows, Fs p (len(rows) x np).
    n_box : int
        The first n_box rows of A are the identity on z[:n_box] (simple bounds).
    first : slice
        Where the first command (scaled) sits in z.
    u_scale : numpy.ndarray
        u_k = u_scale * z[first] (V).
    """

    P: np.ndarray
    A: np.ndarray
    Fq: np.ndarray
    l0: np.ndarray
    u0: np.ndarray
    rows: np.ndarray
    Fs: np.ndarray
    n_box: int
    first: slice
    u_scale: np.ndarray

    def vectors(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, l, u) for the parameter vector p."""
        q = self.Fq @ p
        l, u = self.l0.copy(), self.u0.copy()
        if self.rows.size:
            sh = self.Fs @ p
            l[self.rows] += sh
            u[self.rows] += sh
        return q, l, u


def from_condensed(qp: CondensedQP) -> QpForm:
    """The condensed QP as a QpForm: z = v, A = [I; S]."""
    nv, nu = qp.nv, qp.nu
    A = np.vstack([np.eye(nv), qp.S])
    n_p = qp.F.shape[1]
    if qp.S.shape[0]:
        rows = nv + np.arange(nu)
        Fs = np.zeros((nu, n_p))
        Fs[:, qp.nx:qp.nx + nu] = np.diag(1.0 / qp.u_scale)
    else:
        rows, Fs = np.zeros(0, dtype=int), np.zeros((0, n_p))
    return QpForm(qp.H, A, qp.F, np.concatenate([qp.box_lo, qp.slew_lo]),
                  np.concatenate([qp.box_hi, qp.slew_hi]), rows, Fs, nv, slice(0, nu), qp.u_scale)

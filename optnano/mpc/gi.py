"""The Goldfarb-Idnani dual active-set QP and the whole MPC step, compiled by numba.

The same algorithm, the same data and the same order of operations as the exported C
(:mod:`optnano.mpc.c_solver`, :mod:`optnano.mpc.export_c`), so the Python controller with
``solver="gi"`` and the C sources give the same commands to rounding.  One compiled call does
the observer update, the QP and the bookkeeping: no Python-level array operations per step.
The kernels are compiled on first use (a few seconds) and cached on disk by numba.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from optnano.mpc.condensed import build_condensed
from optnano.mpc.design import MpcDesign
from optnano.mpc.qp import from_condensed
from optnano.mpc.solvers import INF

__all__ = ["GiData", "gi_data", "gi_step", "gi_qp", "pack", "constraint_rows"]


@dataclass(frozen=True)
class GiData:
    """Everything the compiled step reads (also what the C export writes).

    ``W`` rows: the unconstrained minimiser x0 = -H^-1 f (nv), the shift of the moving rows
    (ns), the next observer prediction without the command term (no); columns: z.
    """

    W: np.ndarray
    Nu: np.ndarray
    Hinv: np.ndarray
    lo0: np.ndarray
    hi0: np.ndarray
    shift_rows: np.ndarray
    ci1: np.ndarray
    ci2: np.ndarray
    ca1: np.ndarray
    ca2: np.ndarray
    u_scale: np.ndarray
    umin: np.ndarray
    umax: np.ndarray
    dumax: np.ndarray
    nv: int
    ns: int
    no: int
    nb: int
    slices: dict[str, slice]


def constraint_rows(A: np.ndarray) -> tuple[np.ndarray, ...]:
    """Each row of A as at most two (index, coefficient) pairs."""
    from optnano.errors import InputError

    i1, i2 = np.zeros(A.shape[0], dtype=np.int64), -np.ones(A.shape[0], dtype=np.int64)
    a1, a2 = np.zeros(A.shape[0]), np.zeros(A.shape[0])
    for r, row in enumerate(A):
        nz = np.flatnonzero(row)
        if nz.size == 0 or nz.size > 2:
            raise InputError("the dense active-set solver handles constraint rows of one or two "
                             f"inputs only (row {r} has {nz.size}).")
        i1[r], a1[r] = nz[0], row[nz[0]]
        if nz.size == 2:
            i2[r], a2[r] = nz[1], row[nz[1]]
    return i1, a1, i2, a2


def gi_data(design: MpcDesign) -> GiData:
    """The compiled step's data for ``design`` (the condensed QP)."""
    from optnano.mpc.controller import step_matrices

    qp = build_condensed(design.prediction(), design.horizon, design.weights, design.bounds)
    form = from_condensed(qp)
    sm = step_matrices(design, form)
    Hinv = np.linalg.inv(qp.H)
    Hinv = 0.5 * (Hinv + Hinv.T)
    nv = qp.nv
    W = np.ascontiguousarray(np.vstack([-Hinv @ sm.W[:nv], sm.W[nv:]]))
    i1, a1, i2, a2 = constraint_rows(form.A)
    sl = sm.slices
    return GiData(W, np.ascontiguousarray(sm.Nu), np.ascontiguousarray(Hinv),
                  np.clip(form.l0, -INF, INF), np.clip(form.u0, -INF, INF),
                  form.rows.astype(np.int64), i1, i2, a1, a2, qp.u_scale.copy(),
                  np.clip(design.bounds.umin, -INF, INF), np.clip(design.bounds.umax, -INF, INF),
                  np.clip(design.bounds.dumax, -INF, INF), nv, sm.ns, sl["xo"].stop,
                  sl["b"].stop - sl["b"].start, sl)


def pack(g: GiData, tol: float, max_iter: int, nu: int, zy: int, zu: int,
         zr: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(F, I, M): every float array, every int array and their offsets/shapes, plus the
    scalars, for the packed kernel (few arguments: numba's call overhead grows with them)."""
    nv, nc = g.nv, g.lo0.size
    floats = [g.W, g.Nu, g.Hinv, g.lo0, g.hi0, g.ca1, g.ca2, g.u_scale, g.umin, g.umax, g.dumax,
              np.array([tol]), np.zeros(nv + 1), np.zeros((nv + 1, nv)), np.zeros((nv + 1, nv)),
              np.zeros(nv), np.zeros(nv), np.zeros(nv + 1), np.zeros(nv + 1),
              np.zeros(g.W.shape[0]), np.zeros(nc), np.zeros(nc), np.zeros(nu), np.zeros(nv + 1)]
    ints = [g.shift_rows if g.shift_rows.size else np.zeros(1, dtype=np.int64), g.ci1, g.ci2,
            np.zeros(2 * nc, dtype=np.int64), np.zeros(nv + 1, dtype=np.int64),
            np.zeros(nv + 2, dtype=np.int64)]  # the last: previous active set, count at the end
    M = np.zeros(90 + 7, dtype=np.int64)
    F_parts, off = [], 0
    for i, a in enumerate(floats):
        M[3 * i:3 * i + 3] = (off, a.shape[0], a.shape[1] if a.ndim == 2 else 1)
        F_parts.append(a.ravel())
        off += a.size
    I_parts, off = [], 0
    for j, a in enumerate(ints):
        i = 24 + j
        M[3 * i:3 * i + 3] = (off, a.size, 1)
        I_parts.append(a.astype(np.int64))
        off += a.size
    M[90:] = (g.ns, g.no, g.nb, zy, zu, zr, max_iter)
    return np.concatenate(F_parts), np.concatenate(I_parts), M


def gi_step() -> Any:
    """The compiled (packed) step kernel (numba compiles it on first use, cached on disk)."""
    from optnano.mpc.gi_kernels import packed

    return packed


def gi_qp() -> Any:
    """The compiled QP solver alone (for :class:`optnano.mpc.solvers.GiBackend`)."""
    from optnano.mpc.gi_kernels import qp_solve

    return qp_solve

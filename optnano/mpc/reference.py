"""References for the MPC: a trajectory file's positions, and whether the bounds admit them."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from optnano.errors import DataError, InfeasibleError
from optnano.mpc.design import MpcDesign
from optnano.trajectory.reference import Reference, grid_step, parse_rows

__all__ = ["read_reference", "reference_positions", "check_reference"]


def read_reference(path: str | os.PathLike[str], axes: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
    """(t, R): the times (s) and the positions of ``axes`` (m, one column each) of a trajectory CSV.

    A single-axis trajectory (no column for the other axes) holds the missing axes at 0.

    Raises
    ------
    DataError
        Unreadable file, no ``t`` or no position column, or a non-finite value.
    """
    p = Path(path)
    from optnano.npytable import is_npy, read_table_npy

    if is_npy(p):  # the binary form of a large trajectory (optnano trajectory -o x.npy)
        cols = read_table_npy(p)
        if "t" not in cols or not any(a in cols for a in axes):
            raise DataError(f"{p}: expected the columns t and {' or '.join(axes)} (received "
                            f"{', '.join(cols)}).")
        t = cols["t"]
        R = np.column_stack([cols[a] if a in cols else np.zeros(t.size) for a in axes])
        if t.size < 1 or not (np.all(np.isfinite(t)) and np.all(np.isfinite(R))):
            raise DataError(f"{p}: a trajectory needs samples of finite numbers.")
        return t, R
    try:
        lines = [ln for ln in p.read_text().splitlines() if ln.strip() and not ln.startswith("#")]
    except OSError as exc:
        raise DataError(f"{p}: cannot read the trajectory ({exc.strerror}).") from None
    if len(lines) < 2:
        raise DataError(f"{p}: a trajectory needs a header row and at least one sample.")
    header = [h.strip() for h in lines[0].split(",")]
    if "t" not in header or not any(a in header for a in axes):
        raise DataError(f"{p}: expected the columns t and {' or '.join(axes)} (received "
                        f"{', '.join(header)}).")
    try:
        data = parse_rows(lines[1:])
    except ValueError:
        raise DataError(f"{p}: every value must be a number.") from None
    if data.ndim != 2 or data.shape[1] != len(header) or not np.all(np.isfinite(data)):
        raise DataError(f"{p}: rows must have {len(header)} finite numbers.")
    t = data[:, header.index("t")]
    if t.size > 1:
        grid_step(t, str(p))  # a gap or a repeated row named where it is (as optnano simulate)
    R = np.zeros((t.size, len(axes)))
    for j, a in enumerate(axes):
        if a in header:
            R[:, j] = data[:, header.index(a)]
    return t, R


def reference_positions(ref: Reference, axes: tuple[str, ...]) -> np.ndarray:
    """The positions of ``axes`` (m, one column each) of the simulator's references; an axis
    the references do not name stays at 0."""
    R = np.zeros((ref.n, len(axes)))
    for j, a in enumerate(axes):
        if a in ref.axes:
            R[:, j] = ref.pos[:, ref.axes.index(a)]
    return R


def check_reference(design: MpcDesign, R: np.ndarray, t: np.ndarray | None = None,
                    source: str = "the reference") -> None:
    """Raise when the input bounds exclude a point of the reference (its steady input lies outside).

    Raises
    ------
    InfeasibleError
        The first sample whose steady command is outside [umin, umax], named with its time.
    """
    U = design.steady_input(R)
    lo, hi = design.bounds.umin, design.bounds.umax
    bad = np.argwhere((U < lo - 1e-12) | (U > hi + 1e-12))
    if bad.size:
        k, j = int(bad[0, 0]), int(bad[0, 1])
        when = f"t = {t[k]:.6g} s" if t is not None else f"sample {k}"
        unit = dict(design.units or {}).get("input", "V")
        out = dict(design.units or {}).get("output", "m")
        raise InfeasibleError(
            f"{source}: the input bounds exclude the reference: at {when} axis {design.axes[j]} "
            f"at {R[k, j]:.6g} {out} needs {U[k, j]:.6g} {unit} held, outside [{lo[j]:g}, "
            f"{hi[j]:g}] {unit}; widen the bounds or move the reference.",
            best={"sample": k, "axis": design.axes[j], "steady_input": float(U[k, j])})

"""What a trajectory file reads back as, kept by its writer (the run's trajectory step), so
that the run's readers of the file (the MPC's reference check, the simulations, the report)
do not parse the text it has just written.

A trajectory CSV holds its positions, velocities, accelerations and jerks with 17 significant
digits (``%.17g``), which a correctly rounded reader (``numpy.loadtxt``) parses back to the
same doubles, and its times with 15 (``%.15g``), parsed back here by Python's ``float`` of
that text (correctly rounded, as the reader).  :func:`keep_trajectory` puts both forms a
reader asks the file cache for (:mod:`optnano.simulate.filecache`): the
:class:`~optnano.trajectory.reference.Reference` of
:func:`~optnano.trajectory.reference.read_reference` (kind ``"trajectory"``) and the named
columns of :func:`optnano.report.rundir.read_columns` (kind ``TABLE_KIND``).
``tests/test_run_readback.py`` compares them with what the readers parse from the file.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from optnano.errors import InputError
from optnano.simulate.filecache import TABLE_KIND, put
from optnano.trajectory.reference import AXIS_NAMES, Reference, grid_step

__all__ = ["keep_trajectory", "TRAJECTORY_KIND"]

#: the file cache's kind of a trajectory file read as references (``optnano.simulate``,
#: the run's MPC runs and checks)
TRAJECTORY_KIND = "trajectory"


def read_back(traj: Any) -> dict[str, np.ndarray]:
    """The columns of ``traj``'s CSV (:meth:`~optnano.trajectory.sampling.Trajectory.
    csv_text`) as a correctly rounded reader parses them: name -> column."""
    table = traj.table()
    t = np.array([float(v) for v in np.char.mod("%.15g", table[:, 0]).tolist()], dtype=float)
    cols = {"t": t}
    for i, name in enumerate(traj.columns[1:], 1):
        cols[name] = table[:, i].copy()  # %.17g: the same double
    return cols


def keep_trajectory(path: Path, traj: Any) -> None:
    """Keep what the trajectory CSV ``path``, just written from ``traj``, reads back as (both
    kinds, see the module's docstring); nothing is kept for a ``.npy`` file (read without
    parsing) or references a reader would refuse (it then says why, as before)."""
    if path.suffix != ".csv":
        return
    cols = read_back(traj)
    if not all(np.all(np.isfinite(c)) for c in cols.values()):
        return
    where = str(path)
    try:
        ts = grid_step(cols["t"], where)
    except InputError:
        return
    axes = tuple(a for a in AXIS_NAMES if all(f"{p}{a}" in cols for p in ("", "v", "a")))
    stack = lambda p: np.column_stack([cols[f"{p}{a}"] for a in axes])  # noqa: E731
    put(TRAJECTORY_KIND, path, Reference(cols["t"], stack(""), stack("v"), stack("a"), ts, axes,
                                         where))
    put(TABLE_KIND, path, cols)

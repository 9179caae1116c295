"""What the run's trajectory step keeps for a trajectory CSV it writes (optnano.run.readback)
is what the readers parse from that file: the references of ``read_reference`` and the named
columns of the report's ``read_columns``, double for double."""

from __future__ import annotations

import numpy as np
import pytest

from optnano.problem import default_problem
from optnano.report.rundir import _read_columns
from optnano.run.readback import TRAJECTORY_KIND, keep_trajectory, read_back
from optnano.simulate import filecache
from optnano.trajectory import trajectory_from_spec
from optnano.trajectory.reference import read_reference
from optnano.trajectory.sampling import Trajectory, TrajectoryKind


def _same_reference(a, b):
    for name in ("t", "pos", "vel", "acc"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
        assert getattr(a, name).shape == getattr(b, name).shape, name
    assert (a.ts_s, a.axes, a.source) == (b.ts_s, b.axes, b.source)


@pytest.mark.parametrize("index", range(5))
def test_kept_trajectory_is_what_the_readers_parse(tmp_path, index):
    problem = default_problem()
    spec = problem.trajectories[index]
    traj = trajectory_from_spec(spec, ts_s=1e-4)
    path = traj.write(tmp_path / f"trajectory_{index}.csv")
    filecache.clear()
    keep_trajectory(path, traj)
    kept = filecache.by_file(TRAJECTORY_KIND, path, lambda: pytest.fail("not kept"))
    _same_reference(kept, read_reference(path))
    cols = filecache.by_file(filecache.TABLE_KIND, path, lambda: pytest.fail("not kept"))
    parsed = _read_columns(path)
    assert list(cols) == list(parsed)
    for name in parsed:
        assert np.array_equal(cols[name], parsed[name]), name


def test_read_back_of_awkward_numbers_equals_loadtxt():
    rng = np.random.default_rng(7)
    n = 4000
    # times that 15 digits do not hold exactly, values across magnitudes and signs, zeros
    t = np.cumsum(rng.uniform(0.5, 1.5, n)) * 1e-4 / 3
    cols = [rng.standard_normal(n) * 10.0 ** rng.integers(-300, 300, n) for _ in range(8)]
    cols[3][::7] = 0.0
    cols[5][::11] = -0.0
    traj = Trajectory(t, np.column_stack(cols[0::4]), np.column_stack(cols[1::4]),
                      np.column_stack(cols[2::4]), np.column_stack(cols[3::4]),
                      TrajectoryKind.POLY, 1e-4 / 3, float(t[-1]))
    text = traj.csv_text()
    parsed = np.loadtxt(text.splitlines()[1:], delimiter=",")
    back = read_back(traj)
    assert list(back) == traj.columns
    for i, name in enumerate(traj.columns):
        assert np.array_equal(back[name], parsed[:, i]), name
    assert not np.array_equal(back["t"], t)  # 15 digits: the times do change on the way


def test_a_npy_trajectory_is_not_kept(tmp_path):
    traj = trajectory_from_spec(default_problem().trajectories[0], ts_s=1e-4)
    path = traj.write(tmp_path / "trajectory.npy")
    filecache.clear()
    keep_trajectory(path, traj)
    assert filecache.by_file(TRAJECTORY_KIND, path, lambda: "read") == "read"

"""A simulation table kept as its file reads back (issue 17: the run's report no longer parses
the ~30 simulation CSVs it just wrote): ``parsed_back`` gives, bit for bit, what
``numpy.loadtxt`` (a correctly rounded reader, the independent reference) reads from the
writer's text, and ``read_columns`` returns it until the file changes."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
from hypothesis import example, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from optnano.report.rundir import read_columns
from optnano.simulate.csvtext import parsed_back, table_csv
from optnano.simulate.result import SimResult

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)


def _loadtxt(table: np.ndarray) -> np.ndarray:
    text = table_csv([f"c{i}" for i in range(table.shape[1])], table)
    return np.loadtxt(io.StringIO(text), delimiter=",", skiprows=1, ndmin=2)


@settings(max_examples=60, deadline=None)
@given(arrays(np.float64, st.tuples(st.integers(1, 30), st.integers(1, 4)), elements=finite))
@example(np.array([[0.0, -0.0, 1e-300, 5e300], [2.5e-12, -123456789012345.0, 0.1, 1e-23]]))
def test_the_table_read_back_is_what_the_reader_parses(table: np.ndarray) -> None:
    back = parsed_back(table)
    assert back.shape == table.shape
    assert np.array_equal(back.view(np.int64), _loadtxt(table).view(np.int64))


def test_wide_ranges_of_magnitude_read_back_bit_for_bit() -> None:
    rng = np.random.default_rng(7)
    t = rng.standard_normal((4000, 5)) * 10.0 ** rng.integers(-40, 30, (4000, 5))
    assert np.array_equal(parsed_back(t).view(np.int64), _loadtxt(t).view(np.int64))


def test_read_columns_gives_the_written_table_until_the_file_changes(tmp_path: Path) -> None:
    t = np.linspace(0.0, 1.0, 501)
    res = SimResult({"t": t, "r_x": np.sin(7 * t) * 1e-6, "e_x": np.cos(3 * t) * 3e-12}, {})
    path = tmp_path / "sim.csv"
    res.to_csv(path)
    kept = read_columns(path)
    parsed = {k: v for k, v in np.load(_npz(path)).items()}
    for name in ("t", "r_x", "e_x"):
        assert np.array_equal(kept[name], parsed[name])
    path.write_text("t,r_x\n0,1\n1,2\n")  # edited: read again
    assert list(read_columns(path)) == ["t", "r_x"]


def _npz(path: Path) -> io.BytesIO:
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    names = path.read_text().splitlines()[0].split(",")
    out = io.BytesIO()
    np.savez(out, **{n: data[:, i] for i, n in enumerate(names)})
    out.seek(0)
    return out

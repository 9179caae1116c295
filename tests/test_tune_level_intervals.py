"""The forbidden-level intervals packed per shape (optnano/tune/level_intervals.py): the sort-free
packing of the margins' groups gives the stable sort's arrays to the bit."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings, strategies as hs

from optnano.tune.level_intervals import pack, pack_groups


@settings(max_examples=200, deadline=None)
@given(hs.integers(1, 9), hs.lists(hs.lists(hs.integers(0, 8), max_size=15), min_size=1,
                                   max_size=5), hs.booleans(), hs.integers(0, 2**31 - 1))
def test_groups_pack_as_the_stable_sort(S: int, groups: list[list[int]], sort: bool,
                                        seed: int) -> None:
    rng = np.random.default_rng(seed)
    rows = [np.array(sorted(r) if sort else r, dtype=np.int64) % S for r in groups]
    if sort:
        rows = [np.sort(r) for r in rows]
    los = [rng.normal(size=r.size) for r in rows]
    his = [lo + rng.random(r.size) for lo, r in zip(los, rows)]
    want = pack(S, np.concatenate(rows), np.concatenate(los), np.concatenate(his))
    got = pack_groups(S, rows, los, his)
    assert got[0].shape == want[0].shape
    assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])


def test_no_interval_gives_one_free_column() -> None:
    lo, hi = pack_groups(3, [np.zeros(0, np.int64)], [np.zeros(0)], [np.zeros(0)])
    assert lo.shape == (3, 1) and np.all(np.isinf(lo)) and np.all(np.isinf(hi))


def _finite_rows(x: np.ndarray) -> list[list[float]]:
    return [[float(v) for v in row if np.isfinite(v)] for row in x]


@settings(max_examples=300, deadline=None)
@given(hs.integers(1, 5), hs.integers(1, 3), hs.integers(2, 30), hs.integers(0, 2**31 - 1),
       hs.integers(1, 6))
def test_joined_runs_leave_the_free_levels_unchanged(S: int, P: int, N: int, seed: int,
                                                     n: int) -> None:
    """The phase-margin intervals of a random walk of log |L0| over the grid (one per segment,
    each a random part of it: runs that overlap, touch to the bit, or leave gaps), with the
    gain-margin intervals beside them: the free levels of the joined runs are the free levels
    of the intervals one by one (the same floats, in order; inf after them)."""
    from optnano.tune.level_intervals import free_levels, runs_joined

    rng = np.random.default_rng(seed)
    rows, plants, ks, los, his = [], [], [], [], []
    for r in range(S):
        for p in range(P):
            a = np.cumsum(rng.normal(size=N)) * rng.choice([1e-3, 1.0])  # log |L0| along the grid
            for k in range(N - 1):
                if rng.random() < 0.3:
                    continue  # not near -180 deg: no interval
                u = np.sort(rng.random(2)) if rng.random() < 0.4 else np.array([0.0, 1.0])
                la, lb = a[k] + u * (a[k + 1] - a[k])
                rows.append(r), plants.append(p), ks.append(k)
                los.append(min(la, lb)), his.append(max(la, lb))
    row, plant, k = (np.array(v, dtype=np.int64) for v in (rows, plants, ks))
    lo, hi = np.array(los, float), np.array(his, float)
    gm_rows = np.sort(rng.integers(0, S, 3))
    gm_lo = rng.normal(size=3) * 3
    gm = ([gm_rows], [gm_lo], [gm_lo + rng.random(3)])
    t_min = rng.normal(size=S) * 2
    want = free_levels(*pack_groups(S, [row] + gm[0], [lo] + gm[1], [hi] + gm[2]), t_min, n)
    jr, jl, jh = runs_joined(row, plant, k, lo, hi)
    assert sum(x.size for x in jr) <= row.size
    got = free_levels(*pack_groups(S, jr + gm[0], jl + gm[1], jh + gm[2]), t_min, n)
    assert _finite_rows(got) == _finite_rows(want)

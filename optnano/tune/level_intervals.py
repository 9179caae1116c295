"""The forbidden gain levels of many shapes as per-shape interval lists, and their free levels.

:func:`optnano.tune.levels.forbidden_levels` gives, for S shapes, open intervals of forbidden
levels t = -log k, each tagged with its shape (row).  Here they are joined where a run of grid
segments gives a chain of touching intervals (:func:`runs_joined`), packed into (S, K) arrays
padded with inf (:func:`pack`, :func:`pack_groups`), sorted once per chunk
(:class:`SortedIntervals`) and read for the left ends of the free components above a lowest
level (:func:`free_levels`).  Everything is per row: a shape's free levels never depend on the
other shapes of its batch.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["runs_joined", "pack", "pack_groups", "SortedIntervals", "free_levels",
           "free_levels_sorted"]


def runs_joined(row: np.ndarray, plant: np.ndarray, k: np.ndarray, lo: np.ndarray,
                hi: np.ndarray) -> tuple[list[np.ndarray], list[np.ndarray], list[np.ndarray]]:
    """The phase-margin intervals of consecutive grid segments (one shape, one plant), each
    overlapping or touching the next, as one interval (lowest lo, highest hi) per such run:
    [rows], [los], [his] (rows non-decreasing where ``row`` is, as the margins' are).

    The free levels (:func:`free_levels`) read the intervals through their union alone, with
    intervals that touch joined (a level is free where an interval's left end lies strictly
    above every right end before it), and a chain of intervals each overlapping or touching
    the next has that union: the free levels are the same floats.  A shape's phase stays near
    -180 deg over tens of grid points, so its list shrinks from about one interval a segment
    to a few (on ``2modes-8``: 44 a shape to about 4), and the packing, sorting and scanning
    of the lists with it."""
    if row.size < 2:
        return [row], [lo], [hi]
    link = ((row[1:] == row[:-1]) & (plant[1:] == plant[:-1]) & (k[1:] == k[:-1] + 1)
            & (np.maximum(lo[1:], lo[:-1]) <= np.minimum(hi[1:], hi[:-1])))
    start = np.flatnonzero(np.concatenate([[True], ~link]))
    return ([row[start]], [np.minimum.reduceat(lo, start)], [np.maximum.reduceat(hi, start)])


def pack(S: int, row: np.ndarray, lo: np.ndarray, hi: np.ndarray
         ) -> tuple[np.ndarray, np.ndarray]:
    """Per-row interval lists as (S, K) arrays padded with inf (K the longest list), each row's
    intervals in their order in ``row``."""
    order = np.argsort(row, kind="stable")
    row, lo, hi = row[order], lo[order], hi[order]
    counts = np.bincount(row, minlength=S)
    K = max(int(counts.max()) if counts.size else 0, 1)
    start = np.concatenate([[0], np.cumsum(counts)[:-1]])
    pos = np.arange(row.size) - start[row]
    out_lo, out_hi = np.full((S, K), np.inf), np.full((S, K), np.inf)
    out_lo[row, pos], out_hi[row, pos] = lo, hi
    return out_lo, out_hi


def pack_groups(S: int, rows: list[np.ndarray], los: list[np.ndarray],
                his: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """:func:`pack` of the groups' concatenation, without its sort when every group's rows
    are non-decreasing (the margins' groups are: each comes from ``nonzero`` over row-major
    arrays): a row's intervals are then the first group's in order, then the second's ...,
    which is where the stable sort puts them; the same arrays to the bit."""
    if any(r.size > 1 and bool(np.any(r[1:] < r[:-1])) for r in rows):
        return pack(S, np.concatenate(rows), np.concatenate(los), np.concatenate(his))
    counts = [np.bincount(r, minlength=S) for r in rows]
    total = np.sum(counts, axis=0) if counts else np.zeros(S, int)
    K = max(int(total.max()) if total.size else 0, 1)
    out_lo, out_hi = np.full((S, K), np.inf), np.full((S, K), np.inf)
    before = np.zeros(S, int)  # each row's intervals in the groups placed so far
    for r, lo, hi, c in zip(rows, los, his, counts):
        if r.size:
            first = np.cumsum(c) - c  # each row's first index in this group
            pos = np.arange(r.size) - first[r] + before[r]
            out_lo[r, pos], out_hi[r, pos] = lo, hi
        before += c
    return out_lo, out_hi


@dataclass
class SortedIntervals:
    """Per row, the open intervals (lo, hi) sorted by their left ends and the running maximum
    of their right ends: what :func:`free_levels` needs that does not depend on ``t_min``
    (sorted once per chunk, read by every round of the level search)."""

    lo: np.ndarray
    run_max: np.ndarray

    @classmethod
    def of(cls, lo: np.ndarray, hi: np.ndarray) -> "SortedIntervals":
        order = np.argsort(lo, axis=1)
        hi_s = np.take_along_axis(hi, order, axis=1)
        return cls(np.take_along_axis(lo, order, axis=1), np.maximum.accumulate(hi_s, axis=1))


def free_levels(lo: np.ndarray, hi: np.ndarray, t_min: np.ndarray, n: int) -> np.ndarray:
    """Per row, the left ends (ascending, >= t_min) of the first ``n`` components of the set
    covered by no open interval (lo, hi) of that row; (S, n), inf where there are fewer."""
    return free_levels_sorted(SortedIntervals.of(lo, hi), t_min, n)


def free_levels_sorted(si: SortedIntervals, t_min: np.ndarray, n: int) -> np.ndarray:
    """:func:`free_levels` of intervals sorted once (:class:`SortedIntervals`)."""
    S, K = si.lo.shape
    # the frontier of contiguous coverage from t_min: an interval starting beyond it leaves a
    # free component [frontier, its start)
    front = np.maximum(si.run_max, t_min[:, None])
    prev = np.concatenate([t_min[:, None], front[:, :-1]], axis=1)
    gap = si.lo > prev
    m = min(n, K)
    count = np.cumsum(gap, axis=1)  # the first m gaps of each row, in order
    r, k = np.nonzero(gap & (count <= m))
    ends = np.full((S, m + 1), np.inf)
    ends[r, count[r, k] - 1] = prev[r, k]
    ends[:, m] = front[:, -1]  # free above the last interval
    return np.sort(ends, axis=1)[:, :n]

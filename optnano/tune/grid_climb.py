"""A pattern search on the design grid's exact levels: the local stage of a composition.

The global stage's coarse grid leaves a composition's best shapes a few corner spacings from
their optimum, and the optimum of a composition often lies on a ridge that no single
parameter climbs (an integral corner and a lead zero that trade places, a lead pole and a
low-pass) or on a bound.  From each of the best distinct basins, every free shape parameter is
moved alone and every pair of them in the same and in opposite directions, by a step (log);
all the moves of one iteration are scored at once (:func:`optnano.tune.levels.levels`: the
exact best gain of each shape on the design grid, the margins, the design bounds).  The best
improving move is repeated with a doubled, quadrupled ... step in one batch (the pattern move
of Hooke and Jeeves); when nothing improves the step is halved, down to
:data:`MIN_STEP`.  Everything runs on numpy arrays: a few thousand shapes in all, each scored
in about 50 us, against the seconds of an NLP build and its solves.
"""

from __future__ import annotations

from typing import Generator

import numpy as np

from optnano.tune.levels import LevelGrid, levels, scores
from optnano.tune.setup import TuneProblem
from optnano.tune.shape_stability import StableBest
from optnano.tune.spec import Constraints, Objective

__all__ = ["grid_climb", "in_family", "FIRST_STEP", "MIN_STEP", "MAX_ITERATIONS"]

#: the first step (log: a factor 2), the last (a factor 1.005), iterations per basin at most
FIRST_STEP, MIN_STEP, MAX_ITERATIONS = float(np.log(2.0)), float(np.log(1.005)), 80
#: the pattern move's multiples of an improving step, tried together
_PATTERN_MULTIPLES = (2.0, 4.0, 8.0, 16.0)
#: free parameters up to which pairs are also moved in the same direction (beyond, the
#: moves of an iteration would double for little: the evolution covers those directions)
_ALL_PAIRS_UP_TO = 5
#: an improvement smaller than this (log of the score's unit) is none
_MIN_GAIN = 1e-5
#: improving moves of one batch checked stable by the closed-loop poles, best first
#: (:mod:`optnano.tune.shape_stability`), before the batch counts as no improvement
_STABILITY_CHECKS = 4


def _directions(n_free: int) -> np.ndarray:
    """Unit moves in the free parameters' logs: each alone (both signs), each pair in opposite
    directions and, up to :data:`_ALL_PAIRS_UP_TO` free parameters, in the same direction
    (both signs), rows."""
    eye = np.eye(n_free)
    rows = [eye, -eye]
    for i in range(n_free):
        for j in range(i + 1, n_free):
            for si, sj in (((1, 1), (1, -1), (-1, 1), (-1, -1)) if n_free <= _ALL_PAIRS_UP_TO
                           else ((1, -1), (-1, 1))):
                d = np.zeros(n_free)
                d[i], d[j] = si, sj
                rows.append(d[None])
    return np.concatenate(rows)


class _Shapes:
    """Moves of unit-gain shapes in log space, clipped to the bounds, in the family's order."""

    def __init__(self, problem: TuneProblem, x0: np.ndarray) -> None:
        st = problem.structure
        self.problem = problem
        self.g = st.gain_params[0]
        self.free = np.array([i for i in range(x0.size) if i not in st.gain_params], int)
        lo, hi = st.log_bounds(problem.ctx, x0)
        self.lo, self.hi = lo[self.free], hi[self.free]

    def rows(self, lx: np.ndarray, moves: np.ndarray) -> np.ndarray:
        """Unit-gain shapes exp(lx + moves) (free logs; ``moves`` rows)."""
        st = self.problem.structure
        out = np.ones((len(moves), self.free.size + len(st.gain_params)))
        out[:, self.free] = np.exp(lx[None, :] + moves)
        return in_family(self.problem, out, self.free, self.lo, self.hi)

    def logs(self, x: np.ndarray) -> np.ndarray:
        """The free parameters' logs of shape ``x``."""
        return np.log(np.asarray(x, float)[self.free])


def in_family(problem: TuneProblem, shapes: np.ndarray, free: np.ndarray, lo: np.ndarray,
              hi: np.ndarray) -> np.ndarray:
    """``shapes`` (rows) inside the structure's family: each ordered pair in its order
    (:meth:`Composition.project`) and every free parameter inside its log bounds ``lo``,
    ``hi``, twice (a lead's zero clipped to its bound above the pole's, then swapped with the
    pole, would put the pole beyond its bound, e.g. beyond Nyquist)."""
    project = getattr(problem.structure, "project", None)
    out = np.array(shapes, float, copy=True)
    for _ in range(2):
        out = project(out) if callable(project) else out
        out[:, free] = np.exp(np.clip(np.log(out[:, free]), lo, hi))
    return out


def _score(problem: TuneProblem, shapes: np.ndarray, grid: LevelGrid, cons: Constraints,
           objective: Objective) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    t, wc = levels(problem, shapes, grid, cons)
    return scores(problem, shapes, t, wc, cons, objective), t, wc


#: what a climb asks to have scored (rows), and what it is given back: (score, t, wc)
_Scored = tuple[np.ndarray, np.ndarray, np.ndarray]


class _Memo:
    """The climbs' scores by shape: a shape asked for again (a climb's move back to its last
    centre, a move clipped to a bound onto its centre, two climbs on one ridge) is not scored
    again.  A shape's level does not depend on the others of its batch (every step of
    :func:`~optnano.tune.levels.levels` is per row), so the values are the ones scoring it
    again would give, to the bit; on three compositions of ``bench/tune.py --compose``
    (integrator+lead+notch+lowpass on 2modes-8, 3modes-11, issue7-mbk-520Hz, with the default
    bounds) 12 to 49 % of the climbs' shapes are repeats."""

    def __init__(self, problem: TuneProblem, grid: LevelGrid, cons: Constraints,
                 objective: Objective) -> None:
        self.problem, self.grid, self.cons, self.objective = problem, grid, cons, objective
        self.known: dict[bytes, tuple[float, float, float]] = {}

    def scored(self, shapes: np.ndarray) -> _Scored:
        """(score, t, wc) of each row of ``shapes``, only the rows not seen before scored."""
        keys = [row.tobytes() for row in shapes]
        new: dict[bytes, int] = {}
        for i, k in enumerate(keys):
            if k not in self.known and k not in new:
                new[k] = i
        if new:
            idx = np.fromiter(new.values(), int, len(new))
            sc, t, wc = _score(self.problem, shapes[idx], self.grid, self.cons, self.objective)
            for j, k in enumerate(new):
                self.known[k] = (float(sc[j]), float(t[j]), float(wc[j]))
        out = np.array([self.known[k] for k in keys], float).reshape(-1, 3)
        return out[:, 0], out[:, 1], out[:, 2]


def _climb_one(problem: TuneProblem, x0: np.ndarray, dirs: np.ndarray, first_step: float
               ) -> Generator[np.ndarray, _Scored, tuple[np.ndarray, int]]:
    """Climb from unit-gain shape ``x0``: a generator that yields each batch of shapes it
    needs scored and is sent their (score, t, wc); it returns its optimum's row (shape, t,
    wc, score) and how many shapes it had scored.  :func:`grid_climb` runs the climbs of
    every base side by side, their batches scored together (one call of
    :func:`~optnano.tune.levels.levels` per round instead of one per climb: each shape's
    level does not depend on the others of its batch)."""
    sh = _Shapes(problem, x0)
    x0 = sh.rows(sh.logs(x0), np.zeros((1, sh.free.size)))[0]  # inside the family first
    lx = sh.logs(x0)
    s0, t0, w0 = yield x0[None]
    gate = StableBest(problem)  # a move is taken only if its closed loop is stable
    s_base = float(gate.admit(x0[None], t0, w0, s0, 1)[0])
    best = (s_base, x0, float(t0[0]), float(w0[0]))
    step, n = first_step, 1
    for _ in range(MAX_ITERATIONS):
        if step < MIN_STEP:
            break
        shapes = sh.rows(lx, dirs * step)
        sc, t, wc = yield shapes
        n += len(shapes)
        gate.best = best[0] + _MIN_GAIN
        sc = gate.admit(shapes, t, wc, sc, _STABILITY_CHECKS)
        j = int(np.argmax(sc))
        if not sc[j] > best[0] + _MIN_GAIN:
            step *= 0.5
            continue
        cand = (float(sc[j]), shapes[j], float(t[j]), float(wc[j]))
        # the pattern move: further along the improving direction, in one batch
        far = sh.rows(lx, np.array([dirs[j] * step * m for m in _PATTERN_MULTIPLES]))
        sf, tf, wf = yield far
        n += len(far)
        gate.best = cand[0] + _MIN_GAIN
        sf = gate.admit(far, tf, wf, sf, _STABILITY_CHECKS)
        k = int(np.argmax(sf))
        if sf[k] > cand[0] + _MIN_GAIN:
            cand = (float(sf[k]), far[k], float(tf[k]), float(wf[k]))
        best = cand
        lx = sh.logs(best[1])
    s, x, t_, w_ = best
    return np.concatenate([x, [t_, w_, s]]), n


def grid_climb(problem: TuneProblem, grid: LevelGrid, cons: Constraints, objective: Objective,
               bases: np.ndarray, first_step: float = FIRST_STEP
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
    """The climbed optimum of each unit-gain shape of ``bases`` (rows) on ``grid``, from steps
    of ``first_step`` (log) down to :data:`MIN_STEP`.

    Returns
    -------
    shapes, t, wc, score : numpy.ndarray
        The optima (unit-gain rows), their levels (t = -log k), coarse crossovers (rad/s) and
        scores (:func:`optnano.tune.levels.scores`), one per base.
    n_evaluated : int
        Distinct shapes scored.
    """
    bases = np.atleast_2d(np.asarray(bases, float))
    n_par = bases.shape[1]
    if not len(bases):
        z = np.zeros(0)
        return np.zeros((0, n_par)), z, z, z, 0
    n_free = n_par - len(problem.structure.gain_params)
    dirs = _directions(n_free)
    climbs = [_climb_one(problem, x, dirs, first_step) for x in bases]
    asks: dict[int, np.ndarray] = {i: next(c) for i, c in enumerate(climbs)}
    rows: list[np.ndarray] = [np.zeros(0)] * len(climbs)
    memo = _Memo(problem, grid, cons, objective)
    while asks:  # one round: every running climb's batch scored together
        order = list(asks)
        sc, t, wc = memo.scored(np.concatenate([asks[i] for i in order]))
        at = 0
        for i in order:
            m = len(asks[i])
            try:
                asks[i] = climbs[i].send((sc[at:at + m], t[at:at + m], wc[at:at + m]))
            except StopIteration as done:
                rows[i] = done.value[0]
                del asks[i]
            at += m
    out = np.array(rows)
    return (out[:, :n_par], out[:, n_par], out[:, n_par + 1], out[:, n_par + 2],
            len(memo.known))

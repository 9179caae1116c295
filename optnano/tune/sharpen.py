"""The global stage's last pass: a sampling search that follows narrow ridges of the crossover.

Where the best design threads the loop between the arms of the margin cross (the phase of a
lightly damped zero pair near a plant mode comes within a few degrees of -180 deg without
crossing it, at a loop gain between 1/GM and 1), the crossover rises along a ridge a fraction
of a damping ratio wide that ends on a cliff.  The local NLP cannot reach such designs (its
smooth margin region, a rounded diamond around -1, excludes the gap between the arms) and the
pattern search's axis steps stop short of the ridge's end.

:func:`sharpen_pool` re-scores the best shapes of the global stage's pool on a grid
(:func:`feature_grid`) dense around the plants' lightly damped poles and the shapes' own
lightly damped zeros and poles, where the design grid is too coarse for features as narrow as
theirs, and climbs from the best basins with :func:`covariance_search`: shapes drawn from a
Gaussian in the structure's search coordinates
(:meth:`~optnano.tune.structures.base.ControllerStructure.shape_coordinates`) centred on the
best shape so far, its covariance refitted each round to the best samples (the cross-entropy
method, elitist), so that it stretches along the ridge and shrinks across it.  Each shape's
gain is exact (:mod:`optnano.tune.levels`), and a new best counts only once an 8 times denser
grid confirms it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from optnano.tune.levels import grid_of, levels, scores
from optnano.tune.setup import TuneProblem
from optnano.tune.spec import Constraints, Objective
from optnano.tune.structures.base import ControllerStructure

__all__ = ["SearchSettings", "sharpen_pool", "covariance_search", "feature_grid",
           "controller_features"]

#: a controller's zero or pole pair counts as lightly damped below this damping ratio
_LIGHT = 0.3
#: half-width (damping ratios) and spacing (fraction of a damping ratio) of the dense points
#: around each lightly damped feature; at most this many points per cluster
_HALF_WIDTH, _SPACING, _MAX_CLUSTER, _MAX_SPAN = 10.0, 0.125, 400, 1.5
#: basins the search climbs from
_BASINS = 2
#: the best shapes of the pool re-scored on the dense grid at a time, and how many times at most
_RESCORE, _RESCORE_ROUNDS = 24, 4
#: how much denser the grid of the check of each new best is
_CONFIRM_DENSITY = 8.0
#: how far apart (log, some shape parameter) the basins climbed from must be
_BASIN_GAP = 1.2
#: samples of a round re-scored by the dense check at most
_CONFIRM = 3
#: multiples of the last improving step tried in each round besides the samples
_STRETCH = np.array([0.5, 1.0, 2.0, 4.0])


@dataclass(frozen=True)
class SearchSettings:
    """Budget and step of :func:`covariance_search`.

    Attributes
    ----------
    sigma0 : float
        Initial standard deviation of each search coordinate (0.1: 10 % of a log one).
    samples : int
        Shapes drawn per round.
    elite : int
        Best shapes (the best so far among them) the covariance is refitted to.
    rounds : int
        Rounds at most.
    patience : int
        Rounds in a row without improvement that end the search.
    sigma_min : float
        The search ends once every standard deviation is below this (log).
    seed : int
        Seed of the sampler (the search is deterministic).
    """

    sigma0: float = 0.1
    samples: int = 40
    elite: int = 8
    rounds: int = 20
    patience: int = 6
    sigma_min: float = 3e-4
    seed: int = 7


#: ``score(shapes) -> (level, coarse crossover rad/s, score)``: the exact-gain evaluation of
#: unit-gain shapes (rows), higher score better, -inf where no gain meets the margins
ScoreFn = Callable[[np.ndarray], "tuple[np.ndarray, np.ndarray, np.ndarray]"]


Pool = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


class DenseScorer:
    """The exact-gain levels and scores of shapes (:mod:`optnano.tune.levels`) on the design
    grid made dense around the plants' lightly damped poles and the shapes' own lightly damped
    zero and pole pairs (:func:`feature_grid`; ``density`` times the points)."""

    def __init__(self, problem: TuneProblem, cons: Constraints, objective: Objective) -> None:
        self.problem, self.cons, self.objective = problem, cons, objective

    def loop_frequency(self, w_ctrl: float) -> float:
        """The loop frequency (rad/s) where the plain Tustin map shows a controller frequency
        (the inverse of :meth:`TuneProblem.warp`; unchanged for an analogue loop)."""
        ts = self.problem.loop.ts_s
        if not self.problem.warped or ts is None:
            return float(w_ctrl)
        return float(2.0 / ts * np.arctan(w_ctrl * ts / 2.0))

    def __call__(self, shapes: np.ndarray, density: float = 1.0
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        pb = self.problem
        feats = [(self.loop_frequency(w), z) for w, z in controller_features(pb.structure, shapes)]
        grid = grid_of(pb, feature_grid(pb.w, list(pb.ctx.poles) + feats, density))
        t, wc = levels(pb, shapes, grid, self.cons)
        return t, wc, scores(pb, shapes, t, wc, self.cons, self.objective)


def _rescored(score: DenseScorer, pool: Pool) -> None:
    """The pool's best scores (from the design grid, where a feature narrower than its spacing
    can hide a crossing) re-scored densely, in place, until the best of the pool is a
    re-scored one."""
    shapes, t, wc, sc = pool
    exact = np.zeros(sc.size, bool)
    for _ in range(_RESCORE_ROUNDS):
        order = np.argsort(-sc)
        top = order[~exact[order] & np.isfinite(sc[order])][:_RESCORE]
        if not top.size or exact[order[0]]:
            break
        t[top], wc[top], sc[top] = score(shapes[top])
        exact[top] = True


def _basins(structure: ControllerStructure, pool: Pool, n: int) -> list[np.ndarray]:
    """The best ``n`` feasible shapes of the pool, at unit gain, a basin apart (some
    parameter but the first, gain set, differs by more than :data:`_BASIN_GAP` in log)."""
    shapes, t, _, sc = pool
    g0 = structure.gain_params[0]
    chosen: list[np.ndarray] = []
    for j in np.argsort(-sc):
        if len(chosen) >= n or not np.isfinite(sc[j]):
            break
        x = structure.with_gain(shapes[j], float(np.exp(-t[j])))
        if all(np.max(np.abs(np.log(x[1:]) - np.log(c[1:]))) > _BASIN_GAP for c in chosen):
            chosen.append(x)
    return [structure.with_gain(x, 1.0 / x[g0]) for x in chosen]


def sharpen_pool(problem: TuneProblem, cons: Constraints, objective: Objective,
                 shapes: np.ndarray, t: np.ndarray, wc: np.ndarray, sc: np.ndarray) -> Pool:
    """The global stage's pool (unit-gain shapes, levels, coarse crossovers rad/s, scores)
    with its best re-scored densely and the shapes :func:`covariance_search` climbs through
    from its best basins added."""
    st = problem.structure
    score = DenseScorer(problem, cons, objective)
    pool: Pool = (shapes, t.copy(), wc.copy(), sc.copy())
    _rescored(score, pool)
    found = [pool]
    for x in _basins(st, pool, _BASINS):
        lo, hi = st.log_bounds(problem.ctx, x)
        free = [i for i in range(x.size) if i not in st.gain_params]

        def to_shapes(y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            out = st.from_shape_coordinates(y)
            ok = np.all(np.isfinite(out), axis=1)
            inside = out[ok]
            inside[:, free] = np.exp(np.clip(np.log(inside[:, free]), lo[free], hi[free]))
            out[ok] = inside
            y = y.copy()
            y[ok] = st.shape_coordinates(inside)
            return out, y

        found.append(covariance_search(score, st.shape_coordinates(x)[0], to_shapes,
                                       lambda s: score(s, _CONFIRM_DENSITY)))
    xs, ts, wcs, scs = (np.concatenate(v) for v in zip(*found))
    return xs, ts, wcs, scs


#: ``to_shapes(y) -> (shapes, y)``: the unit-gain shapes (rows; NaN outside the family) of
#: search coordinates ``y`` (rows), and the coordinates as realised (after any clipping)
ShapeFn = Callable[[np.ndarray], "tuple[np.ndarray, np.ndarray]"]


def _scored(score: ScoreFn, shapes: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:data:`ScoreFn` on the rows of ``shapes`` inside the family (-inf on the others)."""
    ok = np.all(np.isfinite(shapes), axis=1)
    t, wc, sc = np.full(len(shapes), np.inf), np.zeros(len(shapes)), np.full(len(shapes), -np.inf)
    if ok.any():
        t[ok], wc[ok], sc[ok] = score(shapes[ok])
    return t, wc, sc


def _confirmed(confirm: ScoreFn, shapes: np.ndarray, t: np.ndarray, wc: np.ndarray,
               sc: np.ndarray, order: np.ndarray, best: float) -> int | None:
    """The best sample that beats ``best`` once re-scored by ``confirm`` (its figures then
    replace the round's in ``t``, ``wc``, ``sc``), among the first :data:`_CONFIRM` that beat
    it; None if none does."""
    for j in order[:_CONFIRM]:
        if not (np.isfinite(sc[j]) and sc[j] > best):
            return None
        t[j:j + 1], wc[j:j + 1], sc[j:j + 1] = confirm(shapes[j:j + 1])
        if np.isfinite(sc[j]) and sc[j] > best:
            return int(j)
    return None


def covariance_search(score: ScoreFn, y0: np.ndarray, to_shapes: ShapeFn, confirm: ScoreFn,
                      settings: SearchSettings = SearchSettings()
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Shapes around coordinates ``y0``, climbing their ridge (elitist cross-entropy).

    Each round samples around the best coordinates so far (and along its last improving
    step), and refits the covariance to the best samples relative to it.  A sample becomes
    the best only once ``confirm`` (the same levels on a denser grid: a search that climbs
    towards a loop touching the margins learns to hide crossings between grid points) agrees
    that it improves.  Returns the best
    shape of each round that improved on the one before (rows, the last the best) with their
    levels, coarse crossovers (rad/s) and scores; empty if the start has no feasible gain and
    no sample found one.
    """
    rng = np.random.default_rng(settings.seed)
    x0, y = to_shapes(np.atleast_2d(np.asarray(y0, float)))
    t, wc, sc = _scored(score, x0)
    best_y, best = y[0], float(sc[0])
    kept: list[tuple[np.ndarray, float, float, float]] = []
    if np.isfinite(best):
        kept.append((x0[0], float(t[0]), float(wc[0]), best))
    n = best_y.size
    cov = np.eye(n) * settings.sigma0 ** 2
    step = np.zeros(n)
    stale = 0
    for _ in range(settings.rounds):
        y = rng.multivariate_normal(best_y, cov, size=settings.samples, method="cholesky")
        # along the last improving step, further (a ridge keeps its direction for a while)
        shapes, y = to_shapes(np.vstack([y, best_y + np.outer(_STRETCH, step)]))
        t, wc, sc = _scored(score, shapes)
        order = np.argsort(-sc)
        j = _confirmed(confirm, shapes, t, wc, sc, order, best)
        if j is not None:
            step = y[j] - best_y
            best_y, best, stale = y[j], float(sc[j]), 0
            kept.append((shapes[j], float(t[j]), float(wc[j]), best))
        else:
            stale += 1
        if not np.isfinite(best):
            cov *= 0.5  # nothing feasible yet: look closer to the start
        else:
            top = [y[j] for j in order[:settings.elite] if np.isfinite(sc[j])]
            d = np.array(top) - best_y if top else np.zeros((0, n))
            fit = d.T @ d / max(len(top), 1) if len(top) >= 2 else cov * 0.25
            cov = 0.3 * cov + 0.7 * fit + np.eye(n) * (0.1 * settings.sigma_min) ** 2
        if stale >= settings.patience or np.sqrt(np.max(np.diag(cov))) < settings.sigma_min:
            break
    if not kept:
        m = x0.shape[1]
        return np.zeros((0, m)), np.zeros(0), np.zeros(0), np.zeros(0)
    xs, ts, wcs, scs = zip(*kept)
    return np.array(xs), np.array(ts), np.array(wcs), np.array(scs)


def controller_features(structure: ControllerStructure,
                        shapes: np.ndarray) -> list[tuple[float, float]]:
    """(natural frequency rad/s, damping ratio) of the lightly damped (below :data:`_LIGHT`)
    zero and pole pairs of the controllers of ``shapes`` (rows)."""
    pairs = structure.complex_pairs(shapes)
    keep = pairs[:, 1] < _LIGHT
    return [(float(w), float(z)) for w, z in pairs[keep]]


def feature_grid(base: np.ndarray, features: list[tuple[float, float]],
                 density: float = 1.0) -> np.ndarray:
    """``base`` (rad/s, increasing) with dense points around each feature (wn rad/s on the
    loop's frequency axis, damping ratio): +-:data:`_HALF_WIDTH` damping ratios (at most a
    factor :data:`_MAX_SPAN` either side) spaced by :data:`_SPACING` of one.  Features of
    similar damping (within a factor 2) whose spans overlap share one cluster (the samples of
    one round: one zero pair each, close together).  ``density`` multiplies the points."""
    pts = [base]
    groups: list[list[float]] = []  # [lo, hi, zeta_min] in log frequency
    for wn, zeta in sorted(features, key=lambda f: (f[1], f[0])):
        z = max(zeta, 1e-4)
        half = min(_HALF_WIDTH * z, np.log(_MAX_SPAN))
        lo, hi = np.log(wn) - half, np.log(wn) + half
        g = next((g for g in groups if z <= 2 * g[2] and lo <= g[1] and hi >= g[0]), None)
        if g is None:
            groups.append([lo, hi, z])
        else:
            g[0], g[1] = min(g[0], lo), max(g[1], hi)
    for lo, hi, z in groups:
        n = int(min(np.ceil(density * (hi - lo) / (_SPACING * z)) + 1, density * _MAX_CLUSTER))
        pts.append(np.exp(np.linspace(lo, hi, n)))
    w = np.concatenate(pts)
    w = np.unique(w[(w >= base[0]) & (w <= base[-1])])
    return w[np.concatenate([[True], np.diff(np.log(w)) > 1e-7])]

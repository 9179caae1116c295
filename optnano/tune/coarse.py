"""The global stage: an exhaustive coarse grid of shapes, each with its exact best gain.

Every shape of the structure's coarse grid (:meth:`ControllerStructure.shape_grid`: e.g. for the
lag-lead every placement of the two zeros and of the two poles on corner frequencies spread over
the design range and around each lightly damped mode, in any order) is evaluated at unit gain
on a coarse frequency grid, L0 = C0 P for every plant.  With L = k L0 the margins constrain the
gain level t = -log k alone, and exactly:

* a gain crossing (|L| = 1, i.e. log |L0| = t) inside a grid segment where the phase of L0
  lies within PM of -180 deg forbids the levels of that part of the segment;
* a phase crossing (L0 on the negative real axis, at log |L0| = a) forbids (a - G, a + G);
* an Ms bound forbids, at each point, the levels where k L0 falls inside the circle of radius
  1 / Ms around -1.

The largest gain allowed (the smallest free level, found for all shapes at once by sorting the
forbidden intervals) gives each shape's crossover; the best shapes, stable by their closed-loop
poles and distinct from one another, seed the local NLP.  Nothing is approximated but the
grid: every crossing between grid points is linearly interpolated, in log magnitude and phase.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from optnano.errors import InputError
from optnano.linsys.features import design_grid
from optnano.tune.setup import TuneProblem
from optnano.tune.spec import Constraints, Objective

__all__ = ["CoarseResult", "global_starts", "forbidden_levels", "free_levels",
           "nyquist_stable_levels",
           "COARSE_PER_DECADE", "COARSE_CLUSTER", "COARSE_CLUSTER_MANY"]

#: the coarse grid: points per decade and per lightly damped mode (fewer with many plants)
COARSE_PER_DECADE, COARSE_CLUSTER, COARSE_CLUSTER_MANY = 16, 5, 5
#: with this many plants or more the first grid is screened on the first plant alone, and the
#: best fraction of its shapes (at least a minimum number) evaluated on every plant
_SCREEN_PLANTS, _SCREEN_FRACTION, _SCREEN_MIN = 4, 0.3, 200
#: shapes evaluated together (bounds the memory: chunk x plants x points x 3 intervals)
_CHUNK_ELEMENTS = 4_000_000
#: how far inside the free set the chosen level lies (nats: 0.2 % of gain), and the free
#: components per shape whose stability is counted (the first stable one is taken)
_INSIDE, _COMPONENTS = 2e-3, 4
#: refinement passes (corner factor of each) and the shapes refined around in each
#: (and how far apart, log, the shapes refined around must be: one per basin)
_REFINE, _REFINE_TOP, _REFINE_GAP = (2.0 ** 0.5, 2.0 ** 0.25), 8, 1.2
#: the pattern search's steps on the design grid, the moves made at each step size at most
#: (while the best score improves by more than _PATTERN_GAIN, log); with many plants (no local
#: NLP after it) one move at each of the first two step sizes: moving further on the design
#: grid's levels ends on shapes the verifier refuses
_PATTERN, _PATTERN_TOP_MANY = (2.0 ** 0.125, 2.0 ** 0.0625, 2.0 ** 0.03125), 3
_PATTERN_MOVES, _PATTERN_GAIN = 4, 1e-3
_PATTERN_MANY, _PATTERN_MOVES_MANY = _PATTERN[:2], 1
#: basins moved from after the first move at a step size
_PATTERN_TOP_MOVES = 2
#: shapes whose stability is checked before giving up
_MAX_STABILITY_CHECKS = 40


@dataclass
class CoarseResult:
    """The global stage's answer.

    Attributes
    ----------
    starts : list of (numpy.ndarray, float)
        Parameters (gain set) and their coarse crossover (rad/s), best first.
    n_shapes : int
        Shapes evaluated.
    best_crossover_rad_s : float
        The best stable shape's coarse crossover (nan if none).
    """

    starts: list[tuple[np.ndarray, float]]
    n_shapes: int
    best_crossover_rad_s: float


def _wrap(x: np.ndarray) -> np.ndarray:
    return np.pi - np.mod(np.pi - x, 2 * np.pi)


@dataclass
class _Segments:
    """The grid segments of S shapes x P plants whose phase comes near -180 deg (|psi| < 90 deg
    at an end): the only ones where a margin can bind.  Flat arrays, one entry per segment."""

    row: np.ndarray
    plant: np.ndarray
    a0: np.ndarray
    da: np.ndarray
    p0: np.ndarray
    dp: np.ndarray

    @classmethod
    def of(cls, a: np.ndarray, phase: np.ndarray) -> "_Segments":
        """From log |L0| and psi = arg L0 + pi (any branch), both (S, P, N)."""
        c = np.cos(phase)
        near = (c[..., :-1] > 0.0) | (c[..., 1:] > 0.0)  # |psi| < 90 deg at an end
        srow, splant, sidx = np.nonzero(near)
        p0 = _wrap(phase[srow, splant, sidx])
        dp = _wrap(phase[srow, splant, sidx + 1] - phase[srow, splant, sidx])
        a0 = a[srow, splant, sidx]
        return cls(srow, splant, a0, a[srow, splant, sidx + 1] - a0, p0, dp)

    def phase_crossings(self) -> tuple[np.ndarray, np.ndarray]:
        """(mask of segments where psi changes sign, their interpolated log |L0|)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            u0 = -self.p0 / self.dp
        cross = (np.abs(self.dp) > 1e-12) & (u0 >= 0.0) & (u0 < 1.0) & (np.abs(self.p0) < 0.5 * np.pi)
        return cross, self.a0 + np.where(cross, u0, 0.0) * self.da


def forbidden_levels(a: np.ndarray, phase: np.ndarray, gm_nat: float, pm_rad: float,
                     ms_inv: float | None, nyquist_real: bool,
                     seg: _Segments | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Forbidden gain levels t = -log k of each shape: (lo, hi) arrays of shape (S, K).

    Parameters
    ----------
    a, phase : numpy.ndarray
        (S, P, N): log |L0| and psi = arg L0 + pi (the phase distance of L0 from -180 deg, any
        branch) of S shapes on P plants at N increasing frequencies.
    gm_nat, pm_rad : float
        Gain margin (natural log) and phase margin (rad).
    ms_inv : float or None
        1 / Ms (the radius around -1 that |1 + L| must stay out of), or None.
    nyquist_real : bool
        The last point is the Nyquist frequency of a digital loop (L real there).

    Returns
    -------
    (lo, hi) : numpy.ndarray
        Open intervals per row (padded with (inf, inf)).
    """
    S = a.shape[0]
    seg = _Segments.of(a, phase) if seg is None else seg
    # PM: the part u of each segment where |p0 + u dp| < PM, mapped to levels a0 + u da
    flat = np.abs(seg.dp) < 1e-12
    with np.errstate(divide="ignore", invalid="ignore"):
        u1 = (-pm_rad - seg.p0) / seg.dp
        u2 = (pm_rad - seg.p0) / seg.dp
    inside = np.abs(seg.p0) < pm_rad
    ulo = np.where(flat, np.where(inside, 0.0, 1.0), np.clip(np.minimum(u1, u2), 0.0, 1.0))
    uhi = np.where(flat, np.where(inside, 1.0, 0.0), np.clip(np.maximum(u1, u2), 0.0, 1.0))
    has = uhi > ulo
    la, lb = seg.a0[has] + ulo[has] * seg.da[has], seg.a0[has] + uhi[has] * seg.da[has]
    rows, los, his = [seg.row[has]], [np.minimum(la, lb)], [np.maximum(la, lb)]
    # GM: phase crossings at the interpolated level
    cross, apc = seg.phase_crossings()
    rows.append(seg.row[cross])
    los.append(apc[cross] - gm_nat)
    his.append(apc[cross] + gm_nat)
    if nyquist_real:
        end = np.cos(phase[..., -1]) > 0.0  # L real and negative at the Nyquist frequency
        r_, p_ = np.nonzero(end)
        rows.append(r_)
        los.append(a[r_, p_, -1] - gm_nat)
        his.append(a[r_, p_, -1] + gm_nat)
    if ms_inv is not None:
        # |1 + m e^{j(pi + psi)}| < r with m = |L| = exp(a - t): m^2 - 2 m cos psi + 1 - r^2 < 0
        c = np.cos(phase)
        r_, p_, i_ = np.nonzero(c * c - 1.0 + ms_inv ** 2 > 0)
        cc = c[r_, p_, i_]
        sq = np.sqrt(cc * cc - 1.0 + ms_inv ** 2)
        m_lo, m_hi = cc - sq, cc + sq
        ok = m_hi > 0
        av = a[r_, p_, i_][ok]
        rows.append(r_[ok])
        los.append(av - np.log(m_hi[ok]))
        with np.errstate(divide="ignore"):
            his.append(av - np.log(np.where(m_lo[ok] > 0, m_lo[ok], 0.0)))
    return _compact(S, np.concatenate(rows), np.concatenate(los), np.concatenate(his))


def _compact(S: int, row: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-row interval lists as (S, K) arrays padded with inf (K the longest list)."""
    order = np.argsort(row, kind="stable")
    row, lo, hi = row[order], lo[order], hi[order]
    counts = np.bincount(row, minlength=S)
    K = max(int(counts.max()) if counts.size else 0, 1)
    start = np.concatenate([[0], np.cumsum(counts)[:-1]])
    pos = np.arange(row.size) - start[row]
    out_lo, out_hi = np.full((S, K), np.inf), np.full((S, K), np.inf)
    out_lo[row, pos], out_hi[row, pos] = lo, hi
    return out_lo, out_hi


def free_levels(lo: np.ndarray, hi: np.ndarray, t_min: np.ndarray, n: int) -> np.ndarray:
    """Per row, the left ends (ascending, >= t_min) of the first ``n`` components of the set
    covered by no open interval (lo, hi) of that row; (S, n), inf where there are fewer."""
    S = lo.shape[0]
    order = np.argsort(lo, axis=1)
    lo_s = np.take_along_axis(lo, order, axis=1)
    hi_s = np.take_along_axis(hi, order, axis=1)
    # the frontier of contiguous coverage from t_min: an interval starting beyond it leaves a
    # free component [frontier, its start)
    front = np.maximum(np.maximum.accumulate(hi_s, axis=1), t_min[:, None])
    prev = np.concatenate([t_min[:, None], front[:, :-1]], axis=1)
    gap = lo_s > prev
    first = np.argsort(~gap, axis=1, kind="stable")[:, :n]
    rows = np.arange(S)[:, None]
    ends = np.where(gap[rows, first], prev[rows, first], np.inf)
    ends = np.concatenate([ends, front[:, -1:]], axis=1)  # free above the last interval
    return np.sort(ends, axis=1)[:, :n]


def nyquist_stable_levels(a: np.ndarray, phase: np.ndarray, t: np.ndarray, n_int: np.ndarray,
                          n_unstable: np.ndarray, seg: _Segments | None = None) -> np.ndarray:
    """Closed-loop stability of k L0 at the levels t = -log k (the Nyquist count on the grid).

    The count of :func:`optnano.linsys.margins.nyquist_stable`, in closed form for many levels:
    the unwrapped phase change of 1 + L along the grid is its principal change plus 2 pi per
    counter-clockwise crossing of the negative real axis left of -1 (a phase crossing of L0
    with log |L0| > t).

    Parameters
    ----------
    a, phase : numpy.ndarray
        (S, P, N): log |L0| and psi = arg L0 + pi (any branch).
    t : numpy.ndarray
        (S, K) levels.
    n_int, n_unstable : numpy.ndarray
        (P,) integrators of the loop and open-loop poles outside the stability region.

    Returns
    -------
    numpy.ndarray of bool, (S, K): stable on every plant.
    """
    S, P = a.shape[:2]
    K = t.shape[1]
    seg = _Segments.of(a, phase) if seg is None else seg
    cross, apc = seg.phase_crossings()
    r, p, ac = seg.row[cross], seg.plant[cross], apc[cross]
    sgn = np.sign(seg.dp[cross])  # +1: L crosses the negative real axis counter-clockwise
    n_ccw = np.zeros((S, K, P))
    for k in range(K):
        np.add.at(n_ccw[:, k, :], (r, p), sgn * (ac > t[r, k]))

    def principal(i: int) -> np.ndarray:
        m = np.exp(a[:, None, :, i] - t[:, :, None])
        return np.angle(1.0 - m * np.exp(1j * phase[:, None, :, i]))  # 1 + L, L = -|L0| e^{j psi}

    phi0, phi1 = principal(0), principal(-1)
    delta = (phi1 - phi0) + 2 * np.pi * n_ccw
    kk = np.round((2 * phi0 + n_int[None, None] * np.pi) / (2 * np.pi))
    arc = 2 * phi0 - 2 * np.pi * kk
    winding = (2 * delta + arc) / (2 * np.pi)
    ok = (np.abs(winding - np.round(winding)) < 0.1) & (np.round(winding) == n_unstable[None, None])
    return np.all(ok, axis=2)


def _crossover(w: np.ndarray, a: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Worst-case (over plants) lowest crossover, rad/s, of each shape at level t; (S,)."""
    below = a < t[:, None, None]
    idx = np.argmax(below, axis=2)  # (S, P)
    none = ~below.any(axis=2)
    i = np.clip(idx, 1, w.size - 1)
    S, P = idx.shape
    ss, pp = np.meshgrid(np.arange(S), np.arange(P), indexing="ij")
    a_prev, a_here = a[ss, pp, i - 1], a[ss, pp, i]
    tt = t[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        f = np.clip((a_prev - tt) / (a_prev - a_here), 0.0, 1.0)
    wc = np.exp(np.log(w[i - 1]) + f * np.log(w[i] / w[i - 1]))
    wc = np.where(none, w[-1], np.where(idx == 0, w[0], wc))
    return np.min(wc, axis=1)


def _evaluate_chunk(problem: TuneProblem, shapes: np.ndarray, w: np.ndarray, w_ctrl: np.ndarray,
                    aP: np.ndarray, phP: np.ndarray, cons: Constraints,
                    t_cap: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(level t, coarse crossover rad/s) of each shape; t = inf where no level is free."""
    st = problem.structure
    cols = [shapes[:, j:j + 1] for j in range(shapes.shape[1])]
    lm, ph = st.logpolar(w_ctrl[None, :], cols, [np.log(c) for c in cols])
    a = lm[:, None, :] + aP[None]
    phase = ph[:, None, :] + phP[None] + np.pi
    G = cons.gm_db * np.log(10.0) / 20.0
    ms_inv = None if cons.ms_db is None else 10.0 ** (-cons.ms_db / 20.0)
    seg = _Segments.of(a, phase)
    lo, hi = forbidden_levels(a, phase, G, np.radians(cons.pm_deg), ms_inv, problem.loop.digital,
                              seg)
    # a crossover inside the grid on every plant: t above each plant's lowest log |L0|
    t_min = np.max(np.min(a, axis=2), axis=1)
    cand = free_levels(lo, hi, t_min, _COMPONENTS) + _INSIDE
    # loop gain above 1 at the grid's lowest frequency, and the structure's own gain bound
    t_max = np.minimum(np.min(a[:, :, 0], axis=1), t_cap)
    ok = np.isfinite(cand) & (cand < t_max[:, None])
    ok &= nyquist_stable_levels(a, phase, np.where(ok, cand, 0.0), problem.n_int_ctrl
                                + np.array(problem.n_int_plant), np.array(problem.n_unstable), seg)
    first = np.argmax(ok, axis=1)
    t = np.where(ok.any(axis=1), cand[np.arange(cand.shape[0]), first], np.inf)
    wc = np.where(np.isfinite(t), _crossover(w, a, np.where(np.isfinite(t), t, 0.0)), 0.0)
    return t, wc


def _distinct(x: np.ndarray, chosen: list[np.ndarray], gap: float) -> bool:
    """True if some shape parameter of ``x`` differs from each chosen one by > ``gap`` (log)."""
    lx = np.log(x[1:]) if x.size > 1 else np.log(x)
    return all(np.max(np.abs(lx - (np.log(c[1:]) if c.size > 1 else np.log(c)))) > gap
               for c in chosen)


def _levels(problem: TuneProblem, shapes: np.ndarray, grid: "_CoarseGrid",
            cons: Constraints) -> tuple[np.ndarray, np.ndarray]:
    """(level t, coarse crossover rad/s) of every shape, in chunks."""
    st = problem.structure
    if len(shapes) == 0:
        return np.zeros(0), np.zeros(0)
    t_cap = np.array([-np.log(f) if f > 0 else np.inf
                      for f in (st.min_gain_factor(x) for x in shapes)])
    chunk = max(1, _CHUNK_ELEMENTS // (3 * grid.aP.shape[0] * grid.w.size))
    t_all, wc_all = [], []
    for i in range(0, len(shapes), chunk):
        t, wc = _evaluate_chunk(problem, shapes[i:i + chunk], grid.w, grid.w_ctrl, grid.aP,
                                grid.phP, cons, t_cap[i:i + chunk])
        t_all.append(t)
        wc_all.append(wc)
    return np.concatenate(t_all), np.concatenate(wc_all)


@dataclass
class _CoarseGrid:
    w: np.ndarray
    w_ctrl: np.ndarray
    aP: np.ndarray
    phP: np.ndarray


def _scores(problem: TuneProblem, shapes: np.ndarray, t: np.ndarray, wc: np.ndarray,
            cons: Constraints, objective: Objective) -> np.ndarray:
    """What the stage ranks by (higher is better; -inf where no level is free)."""
    ok = np.isfinite(t)
    if objective is Objective.MIN_NOISE and cons.bandwidth_hz:
        ok &= wc >= 2 * np.pi * cons.bandwidth_hz
    score = np.log(np.maximum(wc, 1e-300))
    if objective is Objective.MAX_INTEGRAL_GAIN:
        st = problem.structure
        lig = []
        for x in shapes:
            try:
                lig.append(float(st.log_integral_gain(np.log(x))))
            except InputError:
                lig.append(-np.inf)
        score = np.array(lig) - t
    return np.where(ok, score, -np.inf)


def _pick(problem: TuneProblem, shapes: np.ndarray, t: np.ndarray, wc: np.ndarray,
          score: np.ndarray, n_keep: int, check: bool,
          gap: float = 0.35) -> list[tuple[np.ndarray, float]]:
    """The best ``n_keep`` distinct shapes, gains set (stable by closed-loop poles if ``check``)."""
    st = problem.structure
    chosen: list[np.ndarray] = []
    out: list[tuple[np.ndarray, float]] = []
    checks = 0
    for j in np.argsort(-score):
        if not np.isfinite(score[j]) or len(out) >= n_keep or checks >= _MAX_STABILITY_CHECKS:
            break
        x = st.with_gain(shapes[j], float(np.exp(-t[j])))
        if not _distinct(x, chosen, gap):
            continue
        if check:
            checks += 1
            try:
                if not st.valid(x) or not problem.stable(st.controller(x), float(wc[j])):
                    continue
            except InputError:
                continue
        chosen.append(x)
        out.append((x, float(wc[j])))
    return out


@dataclass
class _Pool:
    """Shapes evaluated on one grid: their levels, coarse crossovers and scores."""

    problem: TuneProblem
    grid: _CoarseGrid
    cons: Constraints
    objective: Objective
    shapes: np.ndarray
    t: np.ndarray
    wc: np.ndarray
    score: np.ndarray
    n_evaluated: int = 0

    @classmethod
    def of(cls, problem: TuneProblem, grid: _CoarseGrid, cons: Constraints, objective: Objective,
           shapes: np.ndarray) -> "_Pool":
        pool = cls(problem, grid, cons, objective, np.zeros((0, len(problem.structure.names))),
                   np.zeros(0), np.zeros(0), np.zeros(0))
        pool.add(shapes)
        return pool

    def add(self, shapes: np.ndarray) -> None:
        """Evaluate ``shapes`` (rows), moved inside the structure's bounds, and add them."""
        shapes = _inside(self.problem, np.asarray(shapes, float).reshape(
            -1, len(self.problem.structure.names)))
        t, wc = _levels(self.problem, shapes, self.grid, self.cons)
        sc = _scores(self.problem, shapes, t, wc, self.cons, self.objective)
        self.shapes, self.t = np.concatenate([self.shapes, shapes]), np.concatenate([self.t, t])
        self.wc, self.score = np.concatenate([self.wc, wc]), np.concatenate([self.score, sc])
        self.n_evaluated += len(shapes)

    def best_units(self, n: int) -> np.ndarray:
        """The best ``n`` shapes of distinct basins, at unit gain (rows)."""
        st = self.problem.structure
        top = _pick(self.problem, self.shapes, self.t, self.wc, self.score, n, check=False,
                    gap=_REFINE_GAP)
        return np.array([st.with_gain(x, 1.0 / x[st.gain_params[0]]) for x, _ in top]).reshape(
            -1, len(st.names))


def _prewarped(problem: TuneProblem, x: np.ndarray, wc: float) -> tuple[np.ndarray, float]:
    """A shape evaluated by the plain Tustin map, as the continuous controller whose Tustin map
    prewarped at ``wc`` (how the verifier and the export discretise it) is the same discrete
    controller (:meth:`ControllerStructure.scale_frequency`; unchanged where there is none)."""
    ts = problem.loop.ts_s
    if not problem.warped or ts is None or not 0 < wc < 0.95 * problem.loop.nyquist_rad_s:
        return x, wc
    c = (wc * ts / 2.0) / np.tan(wc * ts / 2.0)
    y = problem.structure.scale_frequency(x, c)
    return (x, wc) if y is None else (y, wc)


def _inside(problem: TuneProblem, shapes: np.ndarray) -> np.ndarray:
    """``shapes`` with every parameter but the gain clipped to the structure's bounds (the
    bounds the local NLP has: a refined corner beyond them would start it outside its box),
    duplicates dropped."""
    st = problem.structure
    if not len(shapes):
        return shapes
    lo, hi = st.log_bounds(problem.ctx, shapes[0])
    free = [i for i in range(shapes.shape[1]) if i not in st.gain_params]
    out = shapes.copy()
    out[:, free] = np.exp(np.clip(np.log(out[:, free]), lo[free], hi[free]))
    return np.unique(out, axis=0)


def _screened(problem: TuneProblem, shapes: np.ndarray, grid: _CoarseGrid, cons: Constraints,
              objective: Objective) -> np.ndarray:
    """The best fraction of ``shapes`` on the first plant alone (for many plants)."""
    one = _CoarseGrid(grid.w, grid.w_ctrl, grid.aP[:1], grid.phP[:1])
    t1, wc1 = _levels(problem, shapes, one, cons)
    s1 = _scores(problem, shapes, t1, wc1, cons, objective)
    keep = np.argsort(-s1)[:max(_SCREEN_MIN, int(_SCREEN_FRACTION * len(shapes)))]
    return shapes[keep[np.isfinite(s1[keep])]]


def _grid_of(problem: TuneProblem, w: np.ndarray, p_loop: np.ndarray,
             prewarp: float | None = None) -> _CoarseGrid:
    return _CoarseGrid(w, problem.warp(prewarp, w), np.log(np.abs(p_loop)), np.angle(p_loop))


def global_starts(problem: TuneProblem, cons: Constraints, objective: Objective,
                  n_keep: int) -> CoarseResult:
    """The ``n_keep`` best distinct stable shapes of the coarse grid, their gains set.

    The structure's shape grid is evaluated first (screened on one plant when there are many);
    the structure then adds shapes built on the best (:meth:`ControllerStructure.expand`), the
    best basins are refined twice on finer grids around them
    (:meth:`ControllerStructure.neighbours`), and last a pattern search around the best runs
    on the NLP's design grid, where the levels are closest to the verified ones.  For
    ``max-crossover`` (and ``min-noise``, restricted to crossovers above the bandwidth) shapes
    rank by coarse crossover; for ``max-integral-gain`` by integral gain.
    """
    st = problem.structure
    many = len(problem.plants) >= _SCREEN_PLANTS
    w = design_grid(problem.plants, problem.loop, per_decade=COARSE_PER_DECADE,
                    cluster_points=COARSE_CLUSTER_MANY if many else COARSE_CLUSTER)
    grid = _grid_of(problem, w, np.array(problem.responses(w)[0]))
    shapes = np.asarray(st.shape_grid(problem.ctx), dtype=float)
    n_grid = len(shapes)
    first = _screened(problem, shapes, grid, cons, objective) if many else shapes
    pool = _Pool.of(problem, grid, cons, objective, first)
    for factor in (None,) + _REFINE:
        base = pool.best_units(_REFINE_TOP)
        if not len(base):
            break
        pool.add(st.expand(base, problem.ctx) if factor is None
                 else np.concatenate([st.neighbours(x, factor) for x in base]))
    n_top = _PATTERN_TOP_MANY if many else _REFINE_TOP
    fine = _Pool.of(problem, _grid_of(problem, problem.w, np.array(problem.p_loop)), cons,
                    objective, pool.best_units(n_top))
    for factor in _PATTERN_MANY if many else _PATTERN:
        for move in range(_PATTERN_MOVES_MANY if many else _PATTERN_MOVES):
            best = float(np.max(fine.score, initial=-np.inf))
            base = fine.best_units(n_top if move == 0 else min(n_top, _PATTERN_TOP_MOVES))
            if not len(base):
                break
            fine.add(np.concatenate([st.neighbours(x, factor) for x in base]))
            if not np.max(fine.score, initial=-np.inf) > best + _PATTERN_GAIN:
                break
    out = [_prewarped(problem, x, wc)
           for x, wc in _pick(problem, fine.shapes, fine.t, fine.wc, fine.score, n_keep, check=True)]
    n_shapes = n_grid + (pool.n_evaluated - len(first)) + fine.n_evaluated
    return CoarseResult(out, n_shapes, out[0][1] if out else float("nan"))

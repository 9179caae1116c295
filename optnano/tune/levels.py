"""The exact best gain of many shapes at once: forbidden gain levels on a frequency grid.

Each shape is evaluated at unit gain on a frequency grid, L0 = C0 P for every plant.  With
L = k L0 the margins constrain the gain level t = -log k alone, and exactly:

* a gain crossing (|L| = 1, i.e. log |L0| = t) inside a grid segment where the phase of L0
  lies within PM of -180 deg forbids the levels of that part of the segment;
* a phase crossing (L0 on the negative real axis, at log |L0| = a) forbids (a - G, a + G);
* an Ms bound forbids, at each point, the levels where k L0 falls inside the circle of radius
  1 / Ms around -1.

The largest gain allowed (the smallest free level, found for all shapes at once by sorting the
forbidden intervals) that gives a stable loop (the Nyquist count, in closed form per level)
gives each shape's crossover.  Nothing is approximated but the grid: every crossing between
grid points is linearly interpolated, in log magnitude and phase.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from optnano.errors import InputError
from optnano.linsys.angle import wrap_pi
from optnano.tune.level_bounds import (INSIDE, beyond_band_floor, crossover_rad_s,
                                       integral_rounds, lf_sensitivity_filter)
from optnano.tune.level_intervals import (SortedIntervals, free_levels, free_levels_sorted,
                                          pack_groups, runs_joined)
from optnano.tune.setup import TuneProblem
from optnano.tune.spec import Constraints, Objective

__all__ = ["LevelGrid", "grid_of", "levels", "scores", "forbidden_levels", "free_levels",
           "nyquist_stable_levels"]

#: shapes evaluated together (bounds the memory: chunk x plants x points x 3 intervals)
_CHUNK_ELEMENTS = 4_000_000
#: the free components per shape whose stability is counted (the first stable one is taken)
_COMPONENTS = 4


@dataclass
class LevelGrid:
    """A frequency grid (rad/s) with the controller's evaluation frequencies (Tustin-warped)
    and every plant's log |P| and arg P on it ((P, N) arrays)."""

    w: np.ndarray
    w_ctrl: np.ndarray
    aP: np.ndarray
    phP: np.ndarray


def grid_of(problem: TuneProblem, w: np.ndarray, p_loop: np.ndarray | None = None,
            prewarp: float | None = None) -> LevelGrid:
    """The :class:`LevelGrid` of ``w`` (rad/s); ``p_loop`` the plants' loop responses on it
    (computed if not given)."""
    p = np.array(problem.responses(w)[0]) if p_loop is None else np.asarray(p_loop)
    return LevelGrid(w, problem.warp(prewarp, w), np.log(np.abs(p)), np.angle(p))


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
    #: each segment's index along the grid (segment k joins points k and k + 1)
    k: np.ndarray
    _crossings: tuple[np.ndarray, np.ndarray] | None = field(default=None, init=False, repr=False)

    @classmethod
    def of(cls, a: np.ndarray, phase: np.ndarray, wrapped: bool = False) -> "_Segments":
        """From log |L0| and psi = arg L0 + pi (any branch; ``wrapped``: in (-pi, pi]), both
        (S, P, N)."""
        S, P, N = phase.shape
        near_pt = np.abs(phase) < 0.5 * np.pi if wrapped else np.cos(phase) > 0.0
        near = near_pt[..., :-1] | near_pt[..., 1:]  # |psi| < 90 deg at an end
        seg = np.flatnonzero(near)  # segment k of row r, plant p: (r P + p)(N - 1) + k
        at = seg + seg // (N - 1)  # its first point in the flat (S, P, N) arrays
        srow, splant = seg // (P * (N - 1)), (seg // (N - 1)) % P
        ph, af = phase.reshape(-1), a.reshape(-1)
        ph0, ph1 = ph[at], ph[at + 1]
        p0 = ph0 if wrapped else wrap_pi(ph0)
        dp = wrap_pi(ph1 - ph0)
        a0 = af[at]
        return cls(srow, splant, a0, af[at + 1] - a0, p0, dp, seg % (N - 1))

    def rows_of(self, rows: np.ndarray, S: int) -> "_Segments":
        """The segments of shapes ``rows`` (increasing indices into S shapes), renumbered
        0 .. len(rows) - 1: every value the same (each one belongs to its shape alone)."""
        new = np.full(S, -1)
        new[rows] = np.arange(rows.size)
        keep = new[self.row] >= 0
        out = _Segments(new[self.row[keep]], self.plant[keep], self.a0[keep], self.da[keep],
                        self.p0[keep], self.dp[keep], self.k[keep])
        if self._crossings is not None:
            out._crossings = (self._crossings[0][keep], self._crossings[1][keep])
        return out

    def phase_crossings(self) -> tuple[np.ndarray, np.ndarray]:
        """(mask of segments where psi changes sign, their interpolated log |L0|); computed
        once (the margins and the Nyquist count both read them)."""
        if self._crossings is None:
            with np.errstate(divide="ignore", invalid="ignore"):
                u0 = -self.p0 / self.dp
            cross = ((np.abs(self.dp) > 1e-12) & (u0 >= 0.0) & (u0 < 1.0)
                     & (np.abs(self.p0) < 0.5 * np.pi))
            self._crossings = (cross, self.a0 + np.where(cross, u0, 0.0) * self.da)
        return self._crossings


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
    rows, los, his = runs_joined(seg.row[has], seg.plant[has], seg.k[has],
                                 np.minimum(la, lb), np.maximum(la, lb))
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
    return pack_groups(S, rows, los, his)


def nyquist_stable_levels(a: np.ndarray, phase: np.ndarray, t: np.ndarray, n_int: np.ndarray,
                          n_unstable: np.ndarray, seg: _Segments | None = None,
                          closed: np.ndarray | None = None) -> np.ndarray:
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
    closed : numpy.ndarray of bool, optional
        (P,) plants whose curve is closed from the grid's end to 0 through the disc |L| < 1
        (measured data held below 1 above their top): 1 + L ends at angle 0.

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
    # counted per (row, level, plant) by one bincount (sums of +-1: exact)
    where = (r[:, None] * K + np.arange(K)[None, :]) * P + p[:, None]
    n_ccw = np.bincount(where.ravel(), weights=(sgn[:, None] * (ac[:, None] > t[r])).ravel(),
                        minlength=S * K * P).reshape(S, K, P)

    def principal(i: int) -> np.ndarray:
        m = np.exp(a[:, None, :, i] - t[:, :, None])
        return np.angle(1.0 - m * np.exp(1j * phase[:, None, :, i]))  # 1 + L, L = -|L0| e^{j psi}

    phi0, phi1 = principal(0), principal(-1)
    if closed is not None and closed.any():
        phi1 = np.where(closed[None, None, :], 0.0, phi1)
    delta = (phi1 - phi0) + 2 * np.pi * n_ccw
    kk = np.round((2 * phi0 + n_int[None, None] * np.pi) / (2 * np.pi))
    arc = 2 * phi0 - 2 * np.pi * kk
    winding = (2 * delta + arc) / (2 * np.pi)
    ok = (np.abs(winding - np.round(winding)) < 0.1) & (np.round(winding) == n_unstable[None, None])
    return np.all(ok, axis=2)


def _design_limits(problem: TuneProblem, st_cols: list[np.ndarray], lm: np.ndarray,
                   w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(lowest, highest) gain level of each shape from the design's |C| bounds: peak |C| above
    a frequency (t >= max log |C0| - log c there) and |C| at a low frequency
    (t <= log |C0(f)| - log g); exact, as the gain only scales C."""
    d = problem.design
    S = lm.shape[0]
    t_lo, t_hi = np.full(S, -np.inf), np.full(S, np.inf)
    st = problem.structure
    if d.max_c_db is not None and d.max_c_above_hz is not None:
        sel = w >= 2 * np.pi * d.max_c_above_hz
        if sel.any():
            t_lo = np.max(lm[:, sel], axis=1) - d.max_c_db * np.log(10.0) / 20.0
    if d.min_lf_gain_db is not None and d.min_lf_gain_hz is not None:
        w_lf = problem.warp(None, np.array([2 * np.pi * d.min_lf_gain_hz]))
        lm_lf, _ = st.logpolar(w_lf[None, :], st_cols, [np.log(c) for c in st_cols])
        t_hi = np.asarray(lm_lf, float).reshape(S, -1)[:, 0] - d.min_lf_gain_db * np.log(10.0) / 20.0
    return t_lo, t_hi


class _NoiseBound:
    """The coarse command noise of S shapes as a function of their level t (trapezoid on the
    grid; the verifier integrates exactly): what does not depend on t (|L0|, cos arg L0,
    |C0|^2 and the trapezoid weights) is computed once per chunk, each round of
    :func:`_evaluate_chunk` then costs products and one sum."""

    def __init__(self, problem: TuneProblem, w: np.ndarray, lm: np.ndarray, a: np.ndarray,
                 phase: np.ndarray) -> None:
        d = problem.design
        self.on = d.max_command_noise is not None and d.noise_rms is not None
        if not self.on:
            return
        top = np.pi / problem.loop.ts_s if problem.loop.ts_s else float(w[-1])
        dw = np.zeros_like(w)
        dw[1:] += 0.5 * np.diff(w)
        dw[:-1] += 0.5 * np.diff(w)
        self.ea = np.exp(a)
        self.ea2 = self.ea * self.ea
        self.c2 = 2.0 * np.cos(phase)
        self.wc2 = (np.exp(2.0 * lm) * (dw / top))[:, None, :]
        self.sigma, self.cap = float(d.noise_rms or 0.0), float(d.max_command_noise or 1.0)

    def excess(self, t: np.ndarray) -> np.ndarray:
        """log(worst RMS command / its bound) of each shape at level t; 0 without a bound."""
        if not self.on:
            return np.zeros(t.shape[0])
        k = np.exp(-np.where(np.isfinite(t), t, 0.0))[:, None, None]
        s2 = np.maximum(1.0 - self.c2 * self.ea * k + self.ea2 * (k * k), 1e-300)
        ms = np.max(np.sum(self.wc2 / s2, axis=2), axis=1) * (k[:, 0, 0] ** 2)
        rms = self.sigma * np.sqrt(ms)
        return np.log(np.maximum(rms, 1e-300) / self.cap)


def _loop_polar(st: Any, w_ctrl: np.ndarray, cols: list[np.ndarray], phP: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, bool]:
    """(log |C0| (S, N), psi = arg L0 + pi (S, P, N), whether psi is wrapped to (-pi, pi]).

    A structure with :meth:`polar` (a composition: its response's direction as one complex
    product, :func:`~optnano.tune.structures.grouped.grouped_polar`) gives psi as one atan2 of
    -C0 P per point; the others their unwrapped phase from :meth:`logpolar`."""
    logs = [np.log(c) for c in cols]
    polar = getattr(st, "polar", None)
    if polar is None:
        lm, ph = st.logpolar(w_ctrl[None, :], cols, logs)
        return lm, np.asarray(ph, float)[:, None, :] + phP[None] + np.pi, False
    lm, cr, ci = polar(w_ctrl[None, :], cols, logs)
    S, N = cols[0].shape[0], w_ctrl.size
    cp, sp = np.cos(phP)[None], np.sin(phP)[None]
    if np.shape(cr) != (S, N) or np.shape(ci) != (S, N):  # a parameter fixed: one row
        cr, ci = np.broadcast_to(cr, (S, N)), np.broadcast_to(ci, (S, N))
    cr, ci = cr[:, None, :], ci[:, None, :]
    return lm, np.arctan2(-(cr * sp + ci * cp), -(cr * cp - ci * sp)), True


#: rounds of raising a shape's level until its coarse command noise meets the bound
_NOISE_ROUNDS = 4
def _chosen(intervals: SortedIntervals, t_from: np.ndarray, t_max: np.ndarray, a: np.ndarray,
            phase: np.ndarray, seg: _Segments, n_int: np.ndarray, n_unstable: np.ndarray,
            closed: np.ndarray) -> np.ndarray:
    """Per shape, the first of its free levels at or above ``t_from`` below ``t_max`` whose
    loop is stable (inf where none)."""
    cand = free_levels_sorted(intervals, t_from, _COMPONENTS) + INSIDE
    ok = np.isfinite(cand) & (cand < t_max[:, None])
    ok &= nyquist_stable_levels(a, phase, np.where(ok, cand, 0.0), n_int, n_unstable, seg,
                                closed)
    first = np.argmax(ok, axis=1)
    return np.where(ok.any(axis=1), cand[np.arange(cand.shape[0]), first], np.inf)


def _evaluate_chunk(problem: TuneProblem, shapes: np.ndarray, w: np.ndarray, w_ctrl: np.ndarray,
                    aP: np.ndarray, phP: np.ndarray, cons: Constraints,
                    t_cap: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(level t, coarse crossover rad/s) of each shape; t = inf where no level is free."""
    st = problem.structure
    cols = [shapes[:, j:j + 1] for j in range(shapes.shape[1])]
    lm, phase, wrapped = _loop_polar(st, w_ctrl, cols, phP)
    lm = np.broadcast_to(np.asarray(lm, float), (shapes.shape[0], w.size))
    a = lm[:, None, :] + aP[None]
    G = cons.gm_db * np.log(10.0) / 20.0
    ms_inv = None if cons.ms_db is None else 10.0 ** (-cons.ms_db / 20.0)
    seg = _Segments.of(a, phase, wrapped)
    lo, hi = forbidden_levels(a, phase, G, np.radians(cons.pm_deg), ms_inv, problem.loop.digital,
                              seg)
    intervals = SortedIntervals.of(lo, hi)
    t_lo_d, t_hi_d = _design_limits(problem, cols, lm, w)
    # a crossover inside the grid on every plant: t above each plant's lowest log |L0|
    t_min = np.maximum(np.max(np.min(a, axis=2), axis=1), t_lo_d)
    closed = np.zeros(a.shape[1], bool)
    for j in range(a.shape[1]):  # measured data stopping below Nyquist: |L| < 1 above their top
        i = problem.top_index(j, w)
        if i is not None:
            t_min = np.maximum(t_min, np.max(a[:, j, i:], axis=1) + INSIDE)
            closed[j] = True
    t_min = np.maximum(t_min, beyond_band_floor(problem, w, a, G))
    # loop gain above 1 at the grid's lowest frequency, and the structure's own gain bound
    t_max = np.minimum(np.minimum(np.min(a[:, :, 0], axis=1), t_cap), t_hi_d)

    n_int = problem.n_int_ctrl + np.array(problem.n_int_plant)
    n_unstable = np.array(problem.n_unstable)

    def chosen(t_from: np.ndarray, only: np.ndarray | None = None) -> np.ndarray:
        """The first free stable level at or above ``t_from`` of each shape (inf where none);
        ``only`` (bool, (S,)): of those shapes alone (the others inf; each shape's level is its
        own: the same values as of all of them)."""
        if only is None or only.all():
            return _chosen(intervals, t_from, t_max, a, phase, seg, n_int, n_unstable, closed)
        out = np.full(t_from.shape, np.inf)
        rows = np.flatnonzero(only)
        if rows.size:
            out[rows] = _chosen(SortedIntervals(intervals.lo[rows], intervals.run_max[rows]),
                                t_from[rows], t_max[rows], a[rows], phase[rows],
                                seg.rows_of(rows, a.shape[0]), n_int, n_unstable, closed)
        return out

    t = chosen(t_min)
    noise = _NoiseBound(problem, w, lm, a, phase)
    for _ in range(_NOISE_ROUNDS if noise.on else 0):
        over = noise.excess(t)
        bad = np.isfinite(t) & (over > 0)
        if not bad.any():
            break
        t = np.where(bad, chosen(np.where(bad, t + over + 1e-3, t_min), bad), t)
    else:
        if noise.on:
            t = np.where(noise.excess(t) > 1e-3, np.inf, t)
    wc_t = None  # the crossovers at t where it is finite, once known
    if problem.design.min_integral_corner is not None and problem.n_int_ctrl > 0:
        t, wc_t = integral_rounds(problem, cols, w, lm, a, t, chosen)
    if problem.design.max_lf_sensitivity_db is not None:
        t = lf_sensitivity_filter(problem, w, a, phase, t, wc_t)
    if wc_t is None:
        wc_t = crossover_rad_s(w, a, np.where(np.isfinite(t), t, 0.0))
    return t, np.where(np.isfinite(t), wc_t, 0.0)


def levels(problem: TuneProblem, shapes: np.ndarray, grid: LevelGrid,
            cons: Constraints) -> tuple[np.ndarray, np.ndarray]:
    """(level t, coarse crossover rad/s) of every shape (unit-gain rows) on ``grid``, in
    chunks; t = inf where no gain meets the margins with a stable loop."""
    st = problem.structure
    if len(shapes) == 0:
        return np.zeros(0), np.zeros(0)
    floor = st.min_gain_factors(shapes)
    with np.errstate(divide="ignore"):
        t_cap = np.where(floor > 0, -np.log(np.where(floor > 0, floor, 1.0)), np.inf)
    chunk = max(1, _CHUNK_ELEMENTS // (3 * grid.aP.shape[0] * grid.w.size))
    t_all, wc_all = [], []
    for i in range(0, len(shapes), chunk):
        t, wc = _evaluate_chunk(problem, shapes[i:i + chunk], grid.w, grid.w_ctrl, grid.aP,
                                grid.phP, cons, t_cap[i:i + chunk])
        t_all.append(t)
        wc_all.append(wc)
    return np.concatenate(t_all), np.concatenate(wc_all)


def scores(problem: TuneProblem, shapes: np.ndarray, t: np.ndarray, wc: np.ndarray,
            cons: Constraints, objective: Objective) -> np.ndarray:
    """What the stage ranks by (higher is better; -inf where no level is free)."""
    ok = np.isfinite(t)
    if objective in (Objective.MIN_NOISE, Objective.MAX_REJECTION) and cons.bandwidth_hz:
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
    elif objective is Objective.MAX_REJECTION:
        score = rejection_scores(problem, shapes, t)
    return np.where(ok, score, -np.inf)


def rejection_scores(problem: TuneProblem, shapes: np.ndarray, t: np.ndarray) -> np.ndarray:
    """min over plants of log |1 + L| at the design's rejection frequency, each shape at its
    level t (higher is better: the lowest worst-case |S| there)."""
    hz = problem.design.rejection_hz
    if hz is None:
        raise InputError("the max-rejection objective needs its frequency (max-rejection@HZ).")
    w0 = np.array([2 * np.pi * hz])
    st = problem.structure
    cols = [shapes[:, j:j + 1] for j in range(shapes.shape[1])]
    lm, ph = st.logpolar(problem.warp(None, w0)[None, :], cols, [np.log(c) for c in cols])
    lm = np.broadcast_to(np.asarray(lm, float), (len(shapes), 1))[:, 0]
    ph = np.broadcast_to(np.asarray(ph, float), (len(shapes), 1))[:, 0]
    tt = np.where(np.isfinite(t), t, 0.0)
    out = np.full(len(shapes), np.inf)
    for pl in problem.responses(w0)[0]:
        L = np.exp(lm - tt) * np.exp(1j * ph) * pl[0]
        out = np.minimum(out, np.log(np.abs(1.0 + L)))
    return out

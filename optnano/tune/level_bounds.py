"""The engineer's bounds on the global stage's gain levels (docs/default-objective.md).

:func:`optnano.tune.levels.levels` gives each shape its exact best gain level t = -log k
under the margins; the functions here move or refuse that level for the bounds beside them:
the integral corner f_i = K_i / min |C0| >= r f_c (:func:`integral_rounds`: the bound is
gain-free but moves with the crossover), |S| at f_c / 20 (:func:`lf_sensitivity_filter`), and
the gain floor that keeps the loop gain-stabilised above a model's fitted band
(:func:`beyond_band_floor`).  Shapes are rows; a level of inf refuses the shape.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from optnano.tune.setup import TuneProblem

__all__ = ["INSIDE", "crossover_rad_s", "beyond_band_floor", "lf_sensitivity_filter",
           "lf_judged", "integral_rounds"]

#: how far inside the free set a chosen level lies (nats: 0.2 % of gain)
INSIDE = 2e-3
#: rounds of lowering a shape's crossover until its integral corner meets the bound, and the
#: frequency (a fraction of the grid's lowest) where K_i = w |C0| is read
_INTEGRAL_ROUNDS, _KI_BELOW = 4, 1e-5


def crossover_rad_s(w: np.ndarray, a: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Worst-case (over plants) lowest crossover, rad/s, of each shape at level t; (S,)."""
    S, P, N = a.shape
    below = a < t[:, None, None]
    idx = np.argmax(below, axis=2)  # (S, P)
    base = np.arange(S * P).reshape(S, P) * N  # each (shape, plant) row's first point
    flat_a, flat_below = a.reshape(-1), below.reshape(-1)
    none = ~flat_below[base + idx]  # argmax gives 0 where no point is below
    i = np.minimum(np.maximum(idx, 1), N - 1)
    a_prev, a_here = flat_a[base + i - 1], flat_a[base + i]
    tt = t[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        f = np.minimum(np.maximum((a_prev - tt) / (a_prev - a_here), 0.0), 1.0)
    wc = np.exp(np.log(w[i - 1]) + f * np.log(w[i] / w[i - 1]))
    wc = np.where(none, w[-1], np.where(idx == 0, w[0], wc))
    return np.min(wc, axis=1)


def _log_ki(problem: TuneProblem, cols: list[np.ndarray], w0: float, S: int) -> np.ndarray:
    """log K_i of each shape at unit gain: log (w |C0(j w)|) far below the grid."""
    w_lo = np.array([w0 * _KI_BELOW])
    lm_lo = problem.structure.logmag(w_lo[None, :], cols, [np.log(c) for c in cols])
    return np.asarray(lm_lo, float).reshape(S, -1)[:, 0] + float(np.log(w_lo[0]))


def beyond_band_floor(problem: TuneProblem, w: np.ndarray, a: np.ndarray,
                       G: float) -> np.ndarray:
    """The lowest level that gain-stabilises the loop above each model's fitted band
    (|L| <= -GM there, :mod:`optnano.tune.beyond`) and above the measured data that continue
    it, where the search has no local NLP after it (design bounds, ``max-rejection``): its
    verified starts must meet that rule as they stand.  Nothing when the models are trusted
    there."""
    from optnano.tune.measured import MeasuredPlant

    floor = np.full(a.shape[0], -np.inf)
    if problem.trust_beyond_band or not (problem.design.bounded
                                         or problem.design.rejection_hz is not None):
        return floor
    data = [p.data.band_hz for p in problem.plants
            if isinstance(p, MeasuredPlant) and p.model_band is None]
    for j, band in enumerate(problem.bands[:a.shape[1]]):  # the grid's plants (screened: one)
        if band is None:
            continue
        top = float(band[1])
        for lo, hi in sorted(data):  # data that start inside the covered range extend it
            if lo <= top * (1 + 1e-9):
                top = max(top, float(hi))
        sel = w > 2 * np.pi * top * (1 + 1e-9)
        if sel.any():
            floor = np.maximum(floor, np.max(a[:, j, sel], axis=1) + G + INSIDE)
    return floor


def lf_sensitivity_filter(problem: TuneProblem, w: np.ndarray, a: np.ndarray,
                           phase: np.ndarray, t: np.ndarray, wc: np.ndarray | None = None
                           ) -> np.ndarray:
    """The levels of the shapes whose worst |S| at f_c / 20 meets the bound (t = inf for the
    others; the loop at level t read between the grid's points, at the grid's lowest point
    when f_c / 20 lies below it); ``wc`` the shapes' crossovers (rad/s) at t where it is
    finite, if known."""
    from optnano.tune.design import LF_SENSITIVITY_AT

    lim = float(problem.design.max_lf_sensitivity_db or 0.0)
    # the grid's plants are the problem's first a.shape[1] (the coarse search screens its
    # shapes on the first plant alone when there are many)
    judged = np.array(lf_judged(problem.plants))[:a.shape[1]]
    if not judged.any():
        return t
    ok_t = np.isfinite(t)
    tt = np.where(ok_t, t, 0.0)
    if wc is None:
        wc = crossover_rad_s(w, a, tt)
    x = np.clip(np.interp(np.log(LF_SENSITIVITY_AT * wc), np.log(w), np.arange(w.size)),
                0, w.size - 1)
    i0 = np.minimum(x.astype(int), w.size - 2)
    f = (x - i0)[:, None]
    rows = np.arange(a.shape[0])
    def L0(i: np.ndarray) -> np.ndarray:  # (S, P): L at unit gain at grid index i of each row
        return -np.exp(a[rows, :, i] + 1j * phase[rows, :, i])  # psi = arg L0 + pi

    L = ((1 - f) * L0(i0) + f * L0(i0 + 1)) * np.exp(-tt)[:, None]
    s_db = np.max(-20 * np.log10(np.abs(1.0 + L[:, judged])), axis=1)
    return np.where(ok_t & (s_db <= lim), t, np.inf)


def lf_judged(plants: Any) -> list[bool]:
    """Which plants the low-frequency sensitivity bound reads: every model, and measured data
    with a model standing in below its band (data alone say nothing a factor 20 below the
    crossover when it lies below their lowest line)."""
    from optnano.tune.measured import MeasuredPlant

    return [not (isinstance(p, MeasuredPlant) and p.stand_in is None) for p in plants]


def integral_rounds(problem: TuneProblem, cols: list[np.ndarray], w: np.ndarray,
                     lm: np.ndarray, a: np.ndarray, t: np.ndarray, chosen: Any
                     ) -> tuple[np.ndarray, np.ndarray]:
    """The levels with the integral-corner bound met: f_i = K_i / min |C0| >= r f_c (the
    lowest |C0| on the grid at or below w_c), and each shape's crossover (rad/s) at its
    returned level where that is finite.

    The bound is gain-free (K_i and |C0| scale alike) but moves with the crossover: a shape
    that misses it at its level gets the first free stable level whose crossover lies at or
    below the highest grid frequency where it holds; still missing after
    :data:`_INTEGRAL_ROUNDS`, it is refused (t = inf).
    """
    r = float(problem.design.min_integral_corner or 0.0)
    S = lm.shape[0]
    lw = np.log(w)
    log_r = np.log(r)
    low = np.minimum.accumulate(lm, axis=1)  # the lowest log |C0| at or below each w_j
    log_ki = _log_ki(problem, cols, float(w[0]), S)
    rows = np.arange(S)

    def g_at(i: np.ndarray) -> np.ndarray:
        """log(f_i / (r w_j)) of each shape at its grid index i (the bound holds where >= 0)."""
        return log_ki - low[rows, i] - lw[i] - log_r

    def excess(tt: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        wc = crossover_rad_s(w, a, np.where(np.isfinite(tt), tt, 0.0))
        x = np.clip(np.interp(np.log(wc), lw, np.arange(w.size)), 0, w.size - 1)
        i0 = np.minimum(x.astype(int), w.size - 2)
        f = x - i0
        return -((1 - f) * g_at(i0) + f * g_at(i0 + 1)), wc

    g: np.ndarray | None = None  # on the whole grid, once a shape misses the bound
    lowest: np.ndarray | None = None
    for _ in range(_INTEGRAL_ROUNDS):
        over, wc = excess(t)
        bad = np.isfinite(t) & (over > 0)
        if not bad.any():
            return t, wc
        if g is None or lowest is None:
            g = log_ki[:, None] - low - lw[None, :] - log_r
            lowest = np.minimum.accumulate(np.min(a, axis=1), axis=1)  # level putting w_c <= w_j
        ok = (g >= 0) & (w[None, :] < wc[:, None])
        j = w.size - 1 - np.argmax(ok[:, ::-1], axis=1)
        has = ok.any(axis=1)
        t_from = np.where(has, np.maximum(lowest[rows, j] + INSIDE, t), np.inf)
        t = np.where(bad, np.where(has, chosen(np.where(has, t_from, 0.0), bad & has), np.inf), t)
    over, wc = excess(t)
    return np.where(np.isfinite(t) & (over > 1e-3), np.inf, t), wc

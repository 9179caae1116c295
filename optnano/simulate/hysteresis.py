"""Bouc-Wen hysteresis stepped exactly, calibrated to a loop width, identified from a loop.

With n = 1 the Bouc-Wen law dh = alpha du - beta |du| h - gamma du |h| is, along an input that
moves monotonically in direction s, the linear equation dh/du = alpha - (beta s + gamma sgn h) h.
Its solution is an exponential in u, so a jump of the held input from u0 to u1 (what a D/A and a
zero-order hold make) moves h exactly (:func:`bouc_wen_step`; the one place where h may change
sign along the jump is found in closed form).  The loop does not depend on time (rate
independence), so a sampled staircase gives the h of the continuous path through its samples.

The plant sees ``(u - h) / (1 - kappa)``, kappa the secant slope of h over the major loop
(:func:`secant_slope`): the hysteresis then widens the loop without changing the secant gain of
the stage over its range (the seed's 84 um at 9.9 V), which is what the linear model carries.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from optnano.errors import InputError, SolveError
from optnano.jit import njit

__all__ = ["bouc_wen_step", "bouc_wen_path", "settled_h", "secant_slope", "loop_width_fraction",
           "calibrate_alpha", "LoopFit", "identify_bouc_wen"]


@njit(cache=True, inline="always")
def _expm1(x: float) -> float:
    """exp(x) - 1 to double precision: a Taylor polynomial for |x| < 2**-8 (its remainder is
    below 1e-18 of the value there), libm's expm1 beyond."""
    if abs(x) < 0.00390625:
        return x * (1.0 + x * (0.5 + x * (1.0 / 6.0 + x * (1.0 / 24.0 + x * (1.0 / 120.0 + x * (1.0 / 720.0))))))
    return math.expm1(x)


@njit(cache=True, inline="always")
def _regime(h: float, du: float, alpha: float, lam: float) -> float:
    """h after a move ``du`` along dh/du = alpha - lam h (one sign regime), exactly."""
    if lam == 0.0:
        return h + alpha * du
    # h_eq + (h - h_eq) exp(-lam du), written as an increment: no cancellation for small moves
    return h + (alpha / lam - h) * -_expm1(-lam * du)


@njit(cache=True, inline="always")
def bouc_wen_step(h: float, du: float, alpha: float, beta: float, gamma: float) -> float:
    """h after the input moves by ``du`` (monotonically), exactly; V.

    Parameters
    ----------
    h : float
        Hysteresis voltage before the move, V.
    du : float
        Input change, V (signed).
    alpha, beta, gamma : float
        Bouc-Wen parameters (n = 1): dimensionless, 1/V, 1/V.

    Notes
    -----
    Along the move h follows the regime of its sign; when that sign is against the move, h runs
    monotonically towards zero, so the regime's end point tells whether h crossed zero inside the
    move (opposite sign).  Only then is the crossing located (a logarithm) and the rest of the
    move run in the other regime: one exponential per step in the common case.
    """
    if du == 0.0 or alpha == 0.0:
        return h
    s = 1.0 if du > 0.0 else -1.0
    sig = s if h == 0.0 else (1.0 if h > 0.0 else -1.0)
    lam = beta * s + gamma * sig
    h1 = _regime(h, du, alpha, lam)
    if sig == s or h1 * sig > 0.0:
        return h1
    # h reached zero inside the move: where (input distance delta), then the move's rest
    if lam == 0.0:
        delta = -h / alpha
    else:
        delta = math.log1p(-h * lam / alpha) / lam
    if abs(delta) >= abs(du):  # rounding at the crossing itself: the move ends on zero
        return h1
    return _regime(0.0, du - delta, alpha, beta * s + gamma * s)


@njit(cache=True)
def _path(u: np.ndarray, h0: float, alpha: float, beta: float, gamma: float) -> np.ndarray:
    out = np.empty(u.size)
    h = h0
    out[0] = h
    for k in range(1, u.size):
        h = bouc_wen_step(h, u[k] - u[k - 1], alpha, beta, gamma)
        out[k] = h
    return out


def bouc_wen_path(u_v: np.ndarray, alpha: float, beta_per_v: float, gamma_per_v: float,
                  h0_v: float = 0.0) -> np.ndarray:
    """h (V) along the input samples ``u_v`` (V), each interval a monotone move (exact)."""
    u = np.ascontiguousarray(np.asarray(u_v, dtype=float).ravel())
    if u.size == 0 or not np.all(np.isfinite(u)):
        raise InputError("the Bouc-Wen input must be a non-empty array of finite values.")
    return _path(u, float(h0_v), float(alpha), float(beta_per_v), float(gamma_per_v))


@njit(cache=True)
def _linspace_into(out: np.ndarray, pos: int, start: float, stop: float, num: int) -> int:
    """``np.linspace(start, stop, num)`` written into ``out[pos:pos + num]``, value for value
    (numpy's own formula: ``k * step + start``, the last value ``stop``); returns ``pos + num``."""
    div = num - 1
    delta = stop - start
    step = delta / div
    for k in range(num):
        if step == 0.0:  # numpy's branch for a denormal step
            out[pos + k] = k / div * delta + start
        else:
            out[pos + k] = k * step + start
    out[pos + num - 1] = stop
    return pos + num


@njit(cache=True)
def _settled(start: float, a: float, b: float, alpha: float, beta: float, gamma: float) -> float:
    """h (V) at the end of the settling path start -> b -> a -> b -> a -> start (200, 400, 400,
    400, 200 samples, from h = 0): :meth:`Stage.effects`'s two cycles over the run's range."""
    u = np.empty(1600)
    pos = _linspace_into(u, 0, start, b, 200)
    pos = _linspace_into(u, pos, b, a, 400)
    pos = _linspace_into(u, pos, a, b, 400)
    pos = _linspace_into(u, pos, b, a, 400)
    _linspace_into(u, pos, a, start, 200)
    return _path(u, 0.0, alpha, beta, gamma)[-1]


def settled_h(start_v: float, a_v: float, b_v: float, alpha: float, beta_per_v: float,
              gamma_per_v: float) -> float:
    """h (V) after the actuator is cycled twice between ``a_v`` and ``b_v`` from ``start_v``
    and back (the path of 200 + 400 + 400 + 400 + 200 samples, each leg ``np.linspace``; from
    h = 0): equal, bit for bit, to :func:`bouc_wen_path` of that concatenated path, last value,
    without building it in numpy (a sweep settles every point's stage).

    Parameters
    ----------
    start_v, a_v, b_v : float
        Start (and end) of the path, its two turning points, V.
    alpha, beta_per_v, gamma_per_v : float
        Bouc-Wen parameters: dimensionless, 1/V, 1/V.
    """
    ends = (float(start_v), float(a_v), float(b_v))
    if not all(math.isfinite(v) for v in ends):
        raise InputError("the Bouc-Wen input must be a non-empty array of finite values.")
    return float(_settled(*ends, float(alpha), float(beta_per_v), float(gamma_per_v)))


def _major_loop(alpha: float, beta: float, gamma: float, lo: float, hi: float,
                points: int = 2001) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(u grid, h ascending, h descending) on the periodic major loop lo <-> hi."""
    up = np.linspace(lo, hi, points)
    cycle = np.concatenate([up, up[::-1][1:]] * 4)
    h = bouc_wen_path(cycle, alpha, beta, gamma)
    n = 2 * points - 1
    last = h[-n:]
    return up, last[:points], last[points - 1:][::-1]


def secant_slope(alpha: float, beta_per_v: float, gamma_per_v: float, lo_v: float, hi_v: float) -> float:
    """kappa = (h(hi) - h(lo)) / (hi - lo) on the periodic major loop (dimensionless)."""
    if alpha == 0.0:
        return 0.0
    _, asc, _ = _major_loop(alpha, beta_per_v, gamma_per_v, lo_v, hi_v)
    return float((asc[-1] - asc[0]) / (hi_v - lo_v))


def loop_width_fraction(alpha: float, beta_per_v: float, gamma_per_v: float, lo_v: float,
                        hi_v: float) -> float:
    """The widest gap between the branches of the stage's major loop, as a fraction of its stroke.

    The stage moves as (u - h) / (1 - kappa), so the stroke over the loop is hi - lo (in input
    units) and the gap at input u is (h_asc(u) - h_desc(u)) / (1 - kappa), in absolute value.
    """
    if alpha == 0.0:
        return 0.0
    _, asc, desc = _major_loop(alpha, beta_per_v, gamma_per_v, lo_v, hi_v)
    kappa = (asc[-1] - asc[0]) / (hi_v - lo_v)
    return float(np.max(np.abs(asc - desc)) / (1.0 - kappa) / (hi_v - lo_v))


def calibrate_alpha(width_fraction: float, beta_per_v: float, gamma_per_v: float, lo_v: float,
                    hi_v: float) -> float:
    """The alpha whose major loop is ``width_fraction`` of the stroke wide (exact: h is linear in
    alpha at fixed beta, gamma, so width = alpha w1 / (1 - alpha kappa1))."""
    if not 0.0 < width_fraction < 0.5:
        raise InputError(f"the loop width must be a fraction in (0, 0.5) (received {width_fraction!r}).")
    _, asc, desc = _major_loop(1.0, beta_per_v, gamma_per_v, lo_v, hi_v)
    k1 = (asc[-1] - asc[0]) / (hi_v - lo_v)
    w1 = np.max(np.abs(asc - desc)) / (hi_v - lo_v)
    return float(width_fraction / (w1 + width_fraction * k1))


@dataclass(frozen=True)
class LoopFit:
    """Bouc-Wen parameters identified from a quasi-static loop x = g (u - h(u)) + x0.

    Attributes
    ----------
    gain_m_per_v, alpha, beta_per_v, gamma_per_v, offset_m : float
        The identified values.
    rms_residual_m : float
        RMS of the fit residual, m.
    status : str
        The least-squares solver's status, by name.
    """

    gain_m_per_v: float
    alpha: float
    beta_per_v: float
    gamma_per_v: float
    offset_m: float
    rms_residual_m: float
    status: str


_LSQ_STATUS = {1: "gtol", 2: "ftol", 3: "xtol", 4: "ftol+xtol"}


def identify_bouc_wen(u_v: np.ndarray, x_m: np.ndarray, h0_v: float | None = 0.0) -> LoopFit:
    """Fit g, alpha, beta, gamma, x0 to a measured quasi-static loop (least squares, scaled).

    Parameters
    ----------
    u_v : array_like
        Input voltage samples, V (slow enough that the dynamics do not matter).
    x_m : array_like
        Measured position samples, m.
    h0_v : float or None
        h at the first sample, V (0 for a loop started from the virgin state; None: fitted).

    Raises
    ------
    SolveError
        If the least-squares solver does not converge.
    """
    from scipy.optimize import least_squares

    u = np.asarray(u_v, dtype=float).ravel()
    x = np.asarray(x_m, dtype=float).ravel()
    if u.size != x.size or u.size < 10 or not (np.all(np.isfinite(u)) and np.all(np.isfinite(x))):
        raise InputError("a loop needs at least 10 finite (u, x) samples of equal length.")
    span_u = float(np.ptp(u)) or 1.0
    g0 = float(np.polyfit(u, x, 1)[0])
    xs = float(np.ptp(x)) or 1.0

    free_h0 = h0_v is None

    def model(p: np.ndarray) -> np.ndarray:
        g, a, b, gm, x0 = g0 * np.exp(p[0]), np.exp(p[1]), np.exp(p[2]) / span_u, p[3] / span_u, p[4] * xs
        h0 = p[5] * span_u if free_h0 else float(h0_v)  # type: ignore[arg-type]
        h = _path(np.ascontiguousarray(u), h0, a, b, gm)
        return (g * (u - h) + x0 - x) / xs

    def residual(p: np.ndarray) -> np.ndarray:
        return model(p)

    best = None
    for a0, b0, c0 in ((0.2, 2.0, 0.5), (0.5, 5.0, 1.0), (0.1, 1.0, -0.5)):
        p0 = np.array([np.log(1.0 / (1.0 - a0 / 2)), np.log(a0), np.log(b0), c0, 0.0, 0.0])
        lo = np.array([-3.0, np.log(1e-4), np.log(1e-3), -50.0, -10.0, -1.0])
        hi = np.array([3.0, np.log(10.0), np.log(200.0), 50.0, 10.0, 1.0])
        if not free_h0:
            p0, lo, hi = p0[:5], lo[:5], hi[:5]
        sol = least_squares(residual, p0, bounds=(lo, hi), x_scale="jac", xtol=1e-14, ftol=1e-14,
                            gtol=1e-14, max_nfev=4000)
        if sol.status in _LSQ_STATUS and (best is None or sol.cost < best.cost):
            best = sol
    if best is None:
        raise SolveError("the Bouc-Wen loop fit did not converge from any starting point.")
    p = best.x
    return LoopFit(gain_m_per_v=float(g0 * np.exp(p[0])), alpha=float(np.exp(p[1])),
                   beta_per_v=float(np.exp(p[2]) / span_u), gamma_per_v=float(p[3] / span_u),
                   offset_m=float(p[4] * xs), rms_residual_m=float(np.sqrt(np.mean((best.fun * xs) ** 2))),
                   status=_LSQ_STATUS[best.status])

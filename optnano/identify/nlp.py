"""The identification NLP: CasADi expressions over the whole grid, solved by IPOPT.

The residual is the log of the complex ratio model/data, split into log-magnitude and phase
(``0.5 log(re^2 + im^2)`` and ``atan2(im, re)`` of the ratio, so the data's phase wrapping does
not matter), weighted (coherence), under a pseudo-Huber loss so a few outliers do not drag the
fit.  The data enter as NLP parameters, so one solver serves every data set of the same model
structure and (padded) grid size: it is built once and cached (CasADi build time is real time
for a user).  Decision variables are scaled: log-parameters for positive quantities, linear
parameters divided by their initial magnitude.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from functools import lru_cache
from typing import Any, Callable

import casadi as ca
import numpy as np

from optnano.errors import NotConvergedError
from optnano.ipopt import IpoptSolver, SolveOutcome, SolverStatus

__all__ = ["Transform", "Layout", "FitSolution", "solve_fit", "pad_size", "EXACT_FIT_STATUS"]

_PAD = 128


class Transform(enum.Enum):
    """How a scaled decision variable p maps to a model parameter theta."""

    LOG = "log"  #: theta = scale * exp(p); positive parameters (m, b, k, fn, zeta)
    LINEAR = "linear"  #: theta = scale * p; signed parameters (residues, coefficients)
    NONNEG = "nonneg"  #: theta = scale * p with p >= 0 (delay)


@dataclass(frozen=True)
class Layout:
    """The model structure of one fit: parameter transforms and the response function.

    Attributes
    ----------
    key : str
        Identifies the structure (cache key together with the grid size).
    transforms : tuple of Transform
        One per parameter.
    response : callable
        ``response(w, theta) -> (re, im)``, CasADi-compatible, ``theta`` a list of MX.
        ``w`` is the angular frequency divided by the NLP parameter ``w0`` (rad/s), so that
        polynomial models can work in normalised frequency; the delay (if any) is the last
        parameter and is applied by the NLP with the true frequency.
    delay : bool
        Whether the last parameter is a transport delay (s).
    bounds : tuple of (lo, hi)
        Bounds on the scaled variables p.
    """

    key: str
    transforms: tuple[Transform, ...]
    response: Callable
    delay: bool
    bounds: tuple[tuple[float, float], ...]

    @property
    def n(self) -> int:
        return len(self.transforms)


def pad_size(n: int) -> int:
    """The padded grid size for ``n`` points (a multiple of 128, so solvers are reused)."""
    return int(_PAD * int(np.ceil(n / _PAD)))


def _theta_exprs(layout: Layout, p: ca.MX, scale: ca.MX) -> list[ca.MX]:
    out = []
    for i, tr in enumerate(layout.transforms):
        out.append(scale[i] * (ca.exp(p[i]) if tr is Transform.LOG else p[i]))
    return out


def _pseudo_huber(r: ca.MX, delta: ca.MX) -> ca.MX:
    return delta**2 * (ca.sqrt(1 + (r / delta) ** 2) - 1)


@dataclass
class _Compiled:
    solver: IpoptSolver
    post: ca.Function  # (p, P) -> r (2n), theta, dr/dp, dtheta/dp
    n_pad: int


@dataclass
class FitSolution:
    """The optimum of one fit.

    Attributes
    ----------
    theta : numpy.ndarray
        Model parameters (unscaled), delay last if fitted.
    theta_stderr : numpy.ndarray
        Their standard errors (from the Jacobian at the optimum, robust weights).
    objective : float
        Final loss.
    status : str
        IPOPT's return status.
    iterations : int
        IPOPT iterations.
    residual_rms : float
        RMS of the weighted log residual (magnitude and phase together).
    p : numpy.ndarray
        The scaled decision variables at the optimum.
    residual_sigma : float
        Robust (MAD) scale of the weighted log residual.
    theta_cov : numpy.ndarray or None
        Covariance of ``theta`` (its diagonal is ``theta_stderr`` squared).
    """

    theta: np.ndarray
    theta_stderr: np.ndarray
    objective: float
    status: str
    iterations: int
    residual_rms: float
    p: np.ndarray
    residual_sigma: float = float("nan")
    theta_cov: np.ndarray | None = None


#: a fit whose weighted log residual (RMS) is below this is exact to double precision: the
#: loss (~r^2) then changes by less than the machine epsilon, so IPOPT's search direction
#: becomes too small to take without the fit being in doubt (noise-free data)
EXACT_RESIDUAL = float(np.sqrt(np.finfo(float).eps))
#: IPOPT's status at such an exact fit, accepted as converged there, or where the loss is
#: verified stationary by a Gauss-Newton step of its own (:data:`STATIONARY_STEP`)
EXACT_FIT_STATUS = "Search_Direction_Becomes_Too_Small"
#: IPOPT's search direction also becomes too small at the optimum of a noisy fit whose loss
#: cannot decrease in double precision (four starts ending at one loss to 14 digits): such an
#: outcome is accepted when the Gauss-Newton step of the robust (IRLS-weighted) residual from
#: it, on the variables off their bounds, is below this many standard errors of every variable
STATIONARY_STEP = 1e-3


@lru_cache(maxsize=64)
def _compile(layout: Layout, n_pad: int) -> _Compiled:
    npar = layout.n
    p = ca.MX.sym("p", npar)
    # data: w (rad/s), data re, data im, weight, scale (npar), w0, delta
    P = ca.MX.sym("P", 4 * n_pad + npar + 2)
    w = P[0:n_pad]
    hr = P[n_pad:2 * n_pad]
    hi = P[2 * n_pad:3 * n_pad]
    wt = P[3 * n_pad:4 * n_pad]
    scale = P[4 * n_pad:4 * n_pad + npar]
    w0 = P[4 * n_pad + npar]
    delta = P[4 * n_pad + npar + 1]
    theta = _theta_exprs(layout, p, scale)
    n_model = npar - (1 if layout.delay else 0)
    mr, mi = layout.response(w / w0, theta[:n_model])
    if layout.delay:
        tau = theta[-1]
        c, s = ca.cos(w * tau), ca.sin(w * tau)
        mr, mi = mr * c + mi * s, mi * c - mr * s
    # ratio model / data
    d2 = hr * hr + hi * hi
    rr = (mr * hr + mi * hi) / d2
    ri = (mi * hr - mr * hi) / d2
    lmag = 0.5 * ca.log(rr * rr + ri * ri)
    ph = ca.atan2(ri, rr)
    sw = ca.sum1(wt)
    # divided by delta^2: about (r/delta)^2 / 2 per point, O(0.1-1) at a good fit, so the
    # barrier of the (safeguard) bounds never dominates the objective
    f = ca.sum1(wt * (_pseudo_huber(lmag, delta) + _pseudo_huber(ph, delta))) / (sw * delta**2)
    opts: dict[str, Any] = {
        "ipopt.tol": 1e-10, "ipopt.acceptable_tol": 1e-7, "ipopt.max_iter": 400,
        "ipopt.mu_strategy": "monotone", "ipopt.mu_init": 1e-6,
    }
    name = "fit_" + "".join(c if c.isalnum() else "x" for c in layout.key) + f"_n{n_pad}"
    problem: dict[str, Any] = {"x": p, "p": P, "f": f}
    solver = IpoptSolver(problem, opts, name=name)
    r = ca.vertcat(ca.sqrt(wt) * lmag, ca.sqrt(wt) * ph)
    th = ca.vertcat(*theta)
    post = ca.Function("fit_post", [p, P], [r, th, ca.jacobian(r, p), ca.jacobian(th, p)])
    return _Compiled(solver, post, n_pad)


def _pack(w, H, wt, scale, w0, delta, n_pad):
    n = w.size
    pw = np.full(n_pad, w[-1])
    pr = np.ones(n_pad)
    pi = np.zeros(n_pad)
    pwt = np.zeros(n_pad)
    pw[:n], pr[:n], pi[:n], pwt[:n] = w, H.real, H.imag, wt
    return np.concatenate([pw, pr, pi, pwt, scale, [w0, delta]])


def solve_fit(layout: Layout, w: np.ndarray, H: np.ndarray, weight: np.ndarray,
              scale: np.ndarray, starts: list[np.ndarray], w0: float = 1.0,
              delta: float = 0.05) -> FitSolution:
    """Solve the fit from each start; return the best accepted optimum.

    Parameters
    ----------
    layout : Layout
        The model structure.
    w : numpy.ndarray
        Angular frequencies, rad/s.
    H : numpy.ndarray
        Complex data (same quantity as the model).
    weight : numpy.ndarray
        Non-negative weight per point (mean about 1).
    scale : numpy.ndarray
        Parameter scales (theta = scale * transform(p)).
    starts : list of numpy.ndarray
        Initial scaled variables p.
    w0 : float
        Frequency normalisation for the model's response (rad/s).
    delta : float
        Pseudo-Huber transition (in log units: 0.05 = 5 %).

    Raises
    ------
    NotConvergedError
        If no start gives an accepted IPOPT status and finite parameters.
    """
    n_pad = pad_size(w.size)
    comp = _compile(layout, n_pad)
    P = _pack(w, H, weight, scale, w0, delta, n_pad)
    fval, p_opt, status, iters = _best_start(comp, layout, P, starts)
    th, se, cov_th, rms, robust = _statistics(comp, layout, p_opt, P, weight, delta, w.size)
    return FitSolution(th, se, fval, status, iters, rms, p_opt, robust, cov_th)


def _best_start(comp: _Compiled, layout: Layout, P: np.ndarray,
                starts: list[np.ndarray]) -> tuple[float, np.ndarray, str, int]:
    """IPOPT from each start (clipped onto the bounds); the lowest loss among the accepted
    outcomes (:func:`_accepted`).

    Returns
    -------
    objective : float
        The loss at the best optimum.
    p : numpy.ndarray
        Its scaled variables.
    status : str
        IPOPT's return status.
    iterations : int
        IPOPT's iterations.

    Raises
    ------
    NotConvergedError
        If no start is accepted, naming the statuses seen.
    """
    lbx = [b[0] for b in layout.bounds]
    ubx = [b[1] for b in layout.bounds]
    best: SolveOutcome | None = None
    statuses = []
    for p0 in starts:
        out = comp.solver.solve(p0, P, lbx, ubx)
        statuses.append(out.native_status)
        if _accepted(comp, out, P, lbx, ubx) and (best is None or out.f < best.f):
            best = out
    if best is None:
        raise NotConvergedError(
            f"the fit did not converge from any of {len(starts)} starts (IPOPT: "
            f"{', '.join(sorted(set(statuses)))}); try `fmin_hz`/`fmax_hz` to narrow the band or "
            "another model order.")
    return best.f, best.x, best.native_status, best.iterations


def _accepted(comp: _Compiled, out: SolveOutcome, P: np.ndarray, lbx: list[float],
              ubx: list[float]) -> bool:
    """Whether an outcome is an optimum: IPOPT solved (or to its acceptable level), or its
    search direction became too small where the loss is verified stationary: at an exact fit
    (weighted log residual RMS below :data:`EXACT_RESIDUAL`: noise-free data, where nothing is
    left to decrease), or where a Gauss-Newton step from it moves no variable by
    :data:`STATIONARY_STEP` of its standard error (:func:`_gauss_newton_step_se`)."""
    if out.status in (SolverStatus.SOLVED, SolverStatus.ACCEPTABLE):
        return True
    if out.native_status != EXACT_FIT_STATUS or not np.isfinite(out.f):
        return False
    r, _, J, _ = comp.post(out.x, P)
    r = np.array(r).ravel()
    n_pad = comp.n_pad
    n_used = 2 * max(int(np.count_nonzero(P[3 * n_pad:4 * n_pad])), 1)  # padding has weight 0
    if np.sqrt(float(r @ r) / n_used) <= EXACT_RESIDUAL:
        return True
    x = np.asarray(out.x, dtype=float).ravel()
    lo, hi = np.asarray(lbx, dtype=float), np.asarray(ubx, dtype=float)
    tol = 1e-8 * (1.0 + np.abs(x))
    free = (x - lo > tol) & (hi - x > tol)
    step = _gauss_newton_step_se(r, np.array(J)[:, free], float(P[-1]), n_used)
    return bool(np.isfinite(step) and step < STATIONARY_STEP)


def _gauss_newton_step_se(r: np.ndarray, J: np.ndarray, delta: float, n_used: int) -> float:
    """The largest variable's Gauss-Newton step of the IRLS-weighted residual, in its standard
    errors (the same weights and covariance as :func:`_statistics`); inf if it cannot be formed.

    Parameters
    ----------
    r : numpy.ndarray
        The weighted log residual (nepers and rad) at the point.
    J : numpy.ndarray
        Its Jacobian over the variables considered (the free ones).
    delta : float
        The pseudo-Huber transition (log units).
    n_used : int
        The number of residuals from data points (padding excluded).
    """
    if J.shape[1] == 0:
        return 0.0
    irls = 1.0 / np.sqrt(1.0 + (r / delta) ** 2)
    rw = r * np.sqrt(irls)
    Jw = J * np.sqrt(irls)[:, None]
    try:
        step = -np.linalg.lstsq(Jw, rw, rcond=None)[0]
        inv = np.linalg.pinv(Jw.T @ Jw)
    except np.linalg.LinAlgError:
        return float("inf")
    sigma2 = float(rw @ rw) / max(n_used - J.shape[1], 1)
    se = np.sqrt(np.maximum(np.diag(inv), 0.0) * sigma2)
    if not np.all(se > 0):
        return float("inf")
    return float(np.max(np.abs(step) / se))


def _statistics(comp: _Compiled, layout: Layout, p_opt: np.ndarray, P: np.ndarray,
                weight: np.ndarray, delta: float,
                n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, float, float]:
    """The parameters at the optimum and how well they are known.

    Parameters
    ----------
    comp : _Compiled
        The fit's functions.
    layout : Layout
        The model structure.
    p_opt : numpy.ndarray
        The scaled variables at the optimum.
    P : numpy.ndarray
        The packed data (padded grid).
    weight : numpy.ndarray
        The weight per point.
    delta : float
        The pseudo-Huber transition (log units).
    n : int
        The number of data points (before padding).

    Returns
    -------
    theta : numpy.ndarray
        Model parameters (unscaled).
    theta_stderr : numpy.ndarray
        Their standard errors from the Jacobian with the loss's robust (IRLS) weights (nan if
        the covariance could not be formed).
    theta_cov : numpy.ndarray or None
        Their covariance.
    residual_rms : float
        RMS of the weighted log residual (nepers and rad together).
    residual_sigma : float
        Robust (MAD) scale of the weighted log residual over the data points.
    """
    r, th, J, Jth = comp.post(p_opt, P)
    r = np.array(r).ravel()
    th = np.array(th).ravel()
    J = np.array(J)
    Jth = np.array(Jth)
    # robust (IRLS) weights of the pseudo-Huber loss at the optimum
    n_used = int(np.count_nonzero(weight)) * 2
    irls = 1.0 / np.sqrt(1.0 + (r / delta) ** 2)
    rw = r * np.sqrt(irls)
    Jw = J * np.sqrt(irls)[:, None]
    dof = max(n_used - layout.n, 1)
    sigma2 = float(rw @ rw) / dof
    cov_th: np.ndarray | None
    try:
        cov_p = sigma2 * np.linalg.pinv(Jw.T @ Jw)
        cov_th = Jth @ cov_p @ Jth.T
        se = np.sqrt(np.maximum(np.diag(cov_th), 0.0))
    except np.linalg.LinAlgError:
        cov_th, se = None, np.full(th.size, np.nan)
    rms = float(np.sqrt(np.sum(r * r) / max(float(np.sum(weight)) * 2, 1e-300)))
    n_pad = comp.n_pad
    used = np.concatenate([r[:n], r[n_pad:n_pad + n]])
    robust = 1.4826 * float(np.median(np.abs(used)))
    return th, se, cov_th, rms, robust

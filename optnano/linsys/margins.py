"""Margins at every crossing, and closed-loop stability: the independent verification.

The loop response L(j w) is evaluated exactly (the plant's exact delay, or the exact sampled
plant and the discrete controller's own sections) on a dense grid; every gain crossover
(|L| = 1) and every phase crossover (L on the negative real axis) is bracketed on the grid and
refined by Brent's method on the exact response.  Margins are reported for each crossing and
worst-case.  Because margins do not prove stability, the closed-loop poles are computed too:
exactly in z for a digital loop; with a Padé approximant of the plant delay for an analogue
loop.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np
from scipy.optimize import brentq, minimize_scalar

from optnano.linsys.angle import wrap_pi
from optnano.linsys.statespace import feedback_a

__all__ = ["LoopMargins", "loop_margins", "closed_loop_poles_discrete",
           "closed_loop_poles_continuous"]

LoopFn = Callable[[np.ndarray], np.ndarray]


@dataclass
class LoopMargins:
    """Margins of one loop L = C P, every crossing, verified on the exact response.

    Attributes
    ----------
    plant : str
        The plant's name (its file).
    gm_db : float
        Worst gain margin, dB: at the phase crossover whose |20 log10 |L|| is smallest, signed
        (negative when |L| > 1 there); +inf without a phase crossover.
    pm_deg : float
        Worst phase margin, deg: at the gain crossover whose phase lies nearest -180 deg, signed
        (negative when the phase lies below -180 deg there); +inf without a gain crossover.
    ms_db : float
        Peak sensitivity max |1 / (1 + L)|, dB (+inf when the closed loop is unstable: written
        as null in the gains document).
    crossover_hz : float
        The lowest gain crossover, Hz (nan if none).
    stable : bool
        Closed-loop stability from the closed-loop poles.
    gain_crossings_hz, phase_margins_deg : list of float
        Every gain crossover and its phase margin.
    phase_crossings_hz, gain_margins_db : list of float
        Every phase crossover and its gain margin.
    max_pole : float
        max |z| (digital) or max Re(s) (continuous, rad/s) of the closed-loop poles.
    stability_method : str
        ``"closed-loop poles (z)"`` or ``"closed-loop poles (s, Pade order N)"``.
    ms_hz : float
        Frequency of the peak sensitivity, Hz.
    """

    plant: str
    gm_db: float
    pm_deg: float
    ms_db: float
    crossover_hz: float
    stable: bool
    gain_crossings_hz: list[float] = field(default_factory=list)
    phase_margins_deg: list[float] = field(default_factory=list)
    phase_crossings_hz: list[float] = field(default_factory=list)
    gain_margins_db: list[float] = field(default_factory=list)
    max_pole: float = float("nan")
    stability_method: str = ""
    ms_hz: float = float("nan")

    def meets(self, gm_db: float | None, pm_deg: float | None, ms_db: float | None,
              tol: float = 1e-6) -> bool:
        """True if stable and every crossing satisfies the bounds."""
        ok = self.stable
        if gm_db is not None:
            ok &= all(abs(g) >= gm_db - tol for g in self.gain_margins_db)
        if pm_deg is not None:
            ok &= all(abs(p) >= pm_deg - tol for p in self.phase_margins_deg)
        if ms_db is not None:
            ok &= self.ms_db <= ms_db + tol
        return bool(ok)

    def violation(self, gm_db: float | None, pm_deg: float | None, ms_db: float | None) -> float:
        """How far the bounds are missed (dB or deg, summed; 0 if met; +100 if unstable)."""
        v = 0.0 if self.stable else 100.0
        if gm_db is not None and self.gain_margins_db:
            v += max(0.0, gm_db - min(abs(g) for g in self.gain_margins_db))
        if pm_deg is not None and self.phase_margins_deg:
            v += max(0.0, pm_deg - min(abs(p) for p in self.phase_margins_deg))
        if ms_db is not None and np.isfinite(self.ms_db):
            v += max(0.0, self.ms_db - ms_db)
        return v

    def ms_text(self) -> str:
        """Ms for a summary line: ``"Ms 4.21 dB"``, or why there is none."""
        return f"Ms {self.ms_db:.2f} dB" if np.isfinite(self.ms_db) else "Ms n/a (closed loop unstable)"

    def to_dict(self) -> dict[str, Any]:
        """The gains document's per-plant ``margins`` entry (contract fields first)."""
        def f(x: float) -> float | None:
            return None if not np.isfinite(x) else float(x)

        return {
            "plant": self.plant, "gm_db": f(self.gm_db), "pm_deg": f(self.pm_deg),
            "ms_db": f(self.ms_db), "crossover_hz": f(self.crossover_hz),
            "stable": bool(self.stable),
            "gain_crossings_hz": [float(v) for v in self.gain_crossings_hz],
            "phase_margins_deg": [float(v) for v in self.phase_margins_deg],
            "phase_crossings_hz": [float(v) for v in self.phase_crossings_hz],
            "gain_margins_db": [float(v) for v in self.gain_margins_db],
            "stability": self.stability_method,
        }


def _root(f: Callable[[float], float], a: float, b: float) -> float:
    """The root of ``f`` in [a, b] (rad/s) whose grid values changed sign there.

    Evaluated one point at a time, ``f`` can differ from the vectorised grid evaluation in the
    last digits; when a value that small leaves [a, b] unbracketed, the end nearer zero is the
    crossing."""
    fa, fb = f(a), f(b)
    if fa * fb > 0 or not (np.isfinite(fa) and np.isfinite(fb)):
        return a if abs(fa) <= abs(fb) else b
    return float(brentq(f, a, b, xtol=1e-12 * a, rtol=1e-12))


#: a grid point whose phase lies this close to -180 deg (rad), closer than both neighbours, is
#: searched for two crossings between its neighbours (a loop that dips across the negative
#: real axis between grid points, e.g. near a zero pair that almost cancels a mode)
_NEAR_PSI = np.radians(10.0)


def _hidden_phase_crossings(L: LoopFn, w: np.ndarray, psi: np.ndarray) -> list[float]:
    """Phase crossings (rad/s) that come in pairs inside two grid intervals, so that the grid
    sees no sign change of psi: at each local minimum of |psi| below :data:`_NEAR_PSI`, the
    signed psi is minimised between the neighbours; a sign change there gives both roots."""
    out: list[float] = []
    a = np.abs(psi)
    idx = np.nonzero((a[1:-1] < _NEAR_PSI) & (a[1:-1] <= a[:-2]) & (a[1:-1] <= a[2:])
                     & (np.sign(psi[:-2]) == np.sign(psi[1:-1]))
                     & (np.sign(psi[2:]) == np.sign(psi[1:-1])))[0] + 1
    for i in idx:
        sgn = float(np.sign(psi[i])) or 1.0

        def f(x: float) -> float:
            return float(wrap_pi(np.angle(L(np.array([x]))[0]) + np.pi))

        lo, hi = float(w[i - 1]), float(w[i + 1])
        res = minimize_scalar(lambda x: sgn * f(x), bounds=(lo, hi), method="bounded",
                              options={"xatol": 1e-12 * lo})
        xm = float(res.x)
        if sgn * f(xm) < 0:  # the curve crossed the negative real axis and came back
            out += [_root(f, lo, xm), _root(f, xm, hi)]
    return out


def _dense_grid(w_min: float, w_max: float, n_dense: int,
                extra_w: np.ndarray | None) -> np.ndarray:
    """The evaluation grid, rad/s: ``n_dense`` log-spaced points on [w_min, w_max] merged with
    the ``extra_w`` points (rad/s) that lie strictly inside the range."""
    w = np.geomspace(w_min, w_max, n_dense)
    if extra_w is not None and len(extra_w):
        ex = np.asarray(extra_w, dtype=float)
        w = np.unique(np.concatenate([w, ex[(ex > w_min) & (ex < w_max)]]))
    return w


def _gain_crossings(L: LoopFn, w: np.ndarray,
                    mag: np.ndarray) -> tuple[list[float], list[float]]:
    """Every gain crossover (|L| = 1) bracketed on the grid and refined on the exact response.

    Parameters
    ----------
    L : callable
        Exact loop response of angular frequencies (rad/s).
    w : ndarray
        The grid, rad/s.
    mag : ndarray
        ln |L| on the grid (nepers).

    Returns
    -------
    crossings_w : list of float
        The gain crossovers, rad/s, increasing.
    phase_margins_deg : list of float
        The signed phase margin at each, deg.
    """
    gc_w: list[float] = []
    pms: list[float] = []
    idx = np.nonzero(np.sign(mag[:-1]) * np.sign(mag[1:]) <= 0)[0]
    for i in idx:
        if mag[i] == 0.0 and i > 0 and mag[i - 1] == 0.0:
            continue
        a, b = w[i], w[i + 1]
        if mag[i] * mag[i + 1] < 0:
            wc = _root(lambda x: float(np.log(np.abs(L(np.array([x]))[0]))), a, b)
        else:
            wc = a if mag[i] == 0.0 else b
        hc = L(np.array([wc]))[0]
        gc_w.append(wc)
        pms.append(float(np.degrees(wrap_pi(np.angle(hc) + np.pi))))
    return gc_w, pms


def _phase_crossings(L: LoopFn, w: np.ndarray, h: np.ndarray, psi: np.ndarray, w_max: float,
                     include_end: bool) -> tuple[list[float], list[float]]:
    """Every phase crossover (L on the negative real axis), refined on the exact response.

    psi changes sign where the curve crosses the negative real axis (not where psi jumps
    between +pi and -pi on the positive real axis); pairs of crossings hidden between grid
    points come from :func:`_hidden_phase_crossings`; crossings closer than 1e-9 relative are
    one.

    Parameters
    ----------
    L : callable
        Exact loop response of angular frequencies (rad/s).
    w : ndarray
        The grid, rad/s.
    h : ndarray
        L on the grid (complex).
    psi : ndarray
        The signed distance of the phase from -180 deg on the grid, rad.
    w_max : float
        The grid's end, rad/s.
    include_end : bool
        Count a crossing at exactly ``w_max`` (a digital loop is real at Nyquist).

    Returns
    -------
    crossings_w : list of float
        The phase crossovers, rad/s, increasing.
    gain_margins_db : list of float
        The signed gain margin -20 log10 |L| at each, dB.
    """
    pc_w: list[float] = []
    gms: list[float] = []
    im = h.imag
    cross = np.nonzero((np.sign(im[:-1]) * np.sign(im[1:]) <= 0)
                       & (np.abs(psi[:-1]) < np.pi / 2) & (np.abs(psi[1:]) < np.pi / 2))[0]
    found = []
    for i in cross:
        a, b = w[i], w[i + 1]
        if im[i] * im[i + 1] < 0:
            found.append(_root(lambda x: float(np.imag(L(np.array([x]))[0])), a, b))
        else:
            found.append(a if im[i] == 0.0 else b)
    found += _hidden_phase_crossings(L, w, psi)
    for wp in sorted(found):
        if pc_w and abs(wp - pc_w[-1]) <= 1e-9 * wp:
            continue
        hp = L(np.array([wp]))[0]
        pc_w.append(wp)
        gms.append(float(-20.0 * np.log10(np.abs(hp))))
    if include_end:
        he = L(np.array([w_max]))[0]
        if he.real < 0 and abs(he.imag) <= 1e-6 * abs(he) and (not pc_w or pc_w[-1] < w_max * (1 - 1e-9)):
            pc_w.append(w_max)
            gms.append(float(-20.0 * np.log10(np.abs(he))))
    return pc_w, gms


def _peak_sensitivity(L: LoopFn, w: np.ndarray, h: np.ndarray) -> tuple[float, float]:
    """Peak sensitivity max |1 / (1 + L)| (absolute, not dB) and its angular frequency (rad/s):
    the grid maximum, then a bounded refinement between its neighbours."""
    s_mag = np.abs(1.0 / (1.0 + h))
    j = int(np.argmax(s_mag))
    ms, w_ms = float(s_mag[j]), float(w[j])
    lo, hi = w[max(j - 1, 0)], w[min(j + 1, w.size - 1)]
    if hi > lo:
        res = minimize_scalar(lambda x: -float(np.abs(1.0 / (1.0 + L(np.array([x]))[0]))),
                              bounds=(lo, hi), method="bounded", options={"xatol": 1e-10 * lo})
        if -float(res.fun) > ms:
            ms, w_ms = -float(res.fun), float(res.x)
    return ms, w_ms


def _worst(vals: list[float]) -> float:
    """The margin (dB or deg) nearest zero, +inf when there is no crossing."""
    return min(vals, key=abs) if vals else float("inf")


def loop_margins(L: LoopFn, w_min: float, w_max: float, plant: str = "",
                 extra_w: np.ndarray | None = None, n_dense: int = 20000,
                 stable: bool = True, max_pole: float = float("nan"),
                 stability_method: str = "", include_end: bool = False) -> LoopMargins:
    """Every gain and phase crossover of ``L`` on [w_min, w_max] rad/s, refined exactly.

    Parameters
    ----------
    L : callable
        Exact loop response, complex, of an array of angular frequencies (rad/s).
    w_min, w_max : float
        Range, rad/s.
    plant : str
        The plant's name, recorded in the result.
    extra_w : array, optional
        Further points (rad/s, around lightly damped modes) merged into the dense grid.
    n_dense : int
        Number of log-spaced grid points.
    stable, max_pole, stability_method
        The closed-loop stability verdict, recorded in the result (see :class:`LoopMargins`).
    include_end : bool
        Count a phase crossover at exactly ``w_max`` (a digital loop is real at Nyquist).

    Returns
    -------
    LoopMargins
        Every crossing and the worst-case margins.
    """
    w = _dense_grid(w_min, w_max, n_dense, extra_w)
    h = L(w)
    mag = np.log(np.abs(h))
    psi = wrap_pi(np.angle(h) + np.pi)  # distance from -180 deg, signed
    gc_w, pms = _gain_crossings(L, w, mag)
    pc_w, gms = _phase_crossings(L, w, h, psi, w_max, include_end)
    ms, w_ms = _peak_sensitivity(L, w, h)
    return LoopMargins(
        plant=plant, gm_db=_worst(gms), pm_deg=_worst(pms), ms_db=float(20.0 * np.log10(ms)),
        crossover_hz=float(gc_w[0] / (2 * np.pi)) if gc_w else float("nan"), stable=stable,
        gain_crossings_hz=[x / (2 * np.pi) for x in gc_w], phase_margins_deg=pms,
        phase_crossings_hz=[x / (2 * np.pi) for x in pc_w], gain_margins_db=gms,
        max_pole=max_pole, stability_method=stability_method, ms_hz=w_ms / (2 * np.pi),
    )


def closed_loop_poles_discrete(plant_ss: Any, ctrl_ss: tuple[np.ndarray, ...]) -> np.ndarray:
    """Closed-loop poles (z) of a sampled plant (a sampled ``System``) and a discrete controller."""
    Ac, Bc, Cc, Dc = ctrl_ss
    A = feedback_a(plant_ss.A, plant_ss.B, plant_ss.C, plant_ss.D, Ac, Bc, Cc, Dc)
    if not np.all(np.isfinite(A)):
        return np.array([np.inf])
    return np.linalg.eigvals(A)


def closed_loop_poles_continuous(plant: Any, ctrl: Any, w_top: float) -> tuple[np.ndarray, int]:
    """Closed-loop poles (s, rad/s) with the plant delay as a Padé approximant.

    The Padé order is chosen so that its phase is accurate up to ``w_top`` (rad/s, the highest
    frequency where the loop gain matters): order >= w_top * delay + 4, at most 20.
    """
    ss = plant.state_space()
    Ap, Bp, Cp, Dp = ss.A, ss.B, ss.C, ss.D
    order = 0
    if plant.delay_s > 0:
        import control

        order = int(min(20, np.ceil(w_top * plant.delay_s) + 4))
        num, den = control.pade(plant.delay_s, order)
        pade = control.ss(control.tf(num, den))
        # series: u -> pade -> plant
        Aq, Bq, Cq, Dq = (np.atleast_2d(np.asarray(v, dtype=float)) for v in (pade.A, pade.B, pade.C, pade.D))
        n1, n2 = Aq.shape[0], Ap.shape[0]
        A = np.zeros((n1 + n2, n1 + n2))
        A[:n1, :n1], A[n1:, :n1], A[n1:, n1:] = Aq, Bp @ Cq, Ap
        Ap, Bp = A, np.vstack([Bq, Bp @ Dq])
        Cp, Dp = np.hstack([Dp @ Cq, Cp]), Dp @ Dq
    Ac, Bc, Cc, Dc = ctrl.state_space()
    A = feedback_a(Ap, Bp, Cp, Dp, Ac, Bc, Cc, Dc)
    if not np.all(np.isfinite(A)):
        return np.array([np.inf]), order
    return np.linalg.eigvals(A), order


def nyquist_stable(h: np.ndarray, n_integrators: int, n_unstable: int) -> bool | None:
    """Closed-loop stability from the Nyquist argument count on a grid (None if unreliable).

    ``h`` is L on an increasing positive-frequency grid that starts where the integrators
    dominate and ends at the Nyquist frequency (digital) or where |L| << 1 (analogue).  The
    winding of 1 + L around 0 along the whole contour (both frequency halves, and the
    indentation that counts the ``n_integrators`` poles at s = 0 / z = 1 as stable) must equal
    the number ``n_unstable`` of open-loop poles outside the stability region.
    """
    g = 1.0 + np.asarray(h, dtype=complex)
    if np.any(g == 0) or not np.all(np.isfinite(g)):
        return None
    ph = np.unwrap(np.angle(g))
    if np.any(np.abs(np.diff(ph)) > 2.0):  # grid too coarse to follow the curve
        return None
    phi0, phi1 = ph[0], ph[-1]
    # indentation: from -phi0 to +phi0, clockwise by about n_integrators * pi
    k = np.round((2 * phi0 + n_integrators * np.pi) / (2 * np.pi))
    arc = 2 * phi0 - 2 * np.pi * k
    total = 2 * (phi1 - phi0) + arc
    winding = total / (2 * np.pi)
    if abs(winding - np.round(winding)) > 0.1:
        return None
    return bool(int(np.round(winding)) == n_unstable)

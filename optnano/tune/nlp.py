"""The tuning NLP: the smooth margin, sensitivity and bandwidth constraints on a frequency grid.

Constraints on every plant p and grid point w_i, with a = log |L| and phi = arg L:

* margins (a smooth region around -1 in Nichols coordinates): a diamond with rounded corners
  through (a, phi + 180) = (+-G, 0) and (0, +-PM), see :func:`margin_region`.
  Outside it every phase crossover has |20 log10 |L|| >= GM and every gain crossover has a phase
  distance >= PM from -180 deg, at every crossing.  ``1 + cos phi`` is periodic, so no phase
  unwrapping is ever needed, and the curve can never pass through -1 (which keeps the
  encirclement count, hence stability, of a stable starting point along the solver's path).
* peak sensitivity: log |1 + L|^2 >= -2 log(Ms).
* bandwidth: a >= 0 below the crossover variable t and a >= -40 (log w - t) above it, joined
  smoothly by a softplus of width 0.02 in log frequency (shifted so that |L| >= 0.986 at t) (``max-crossover``), or a >= 0 below
  the required bandwidth (``min-noise``).

The decision variables are log-parameters, offset by a reference vector so that they start near
zero; every grid-constraint row (plant, frequency, kind) is data, a CasADi parameter, so one
solver serves every start, every subset of rows (constraint generation) and every grid.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum
from typing import Any

import casadi as ca
import numpy as np

from optnano.plants import symbolic as sym
from optnano.tune.spec import Constraints, Objective
from optnano.tune.structures.base import ControllerStructure

__all__ = ["GridData", "RowKind", "row_kinds", "GridRows", "grid_rows",
           "NlpLayout", "build_nlp", "full_nlp", "grid_bounds", "pack_parameters"]

#: slope (log-log) and width (log frequency) of the smooth "loop gain above 1 below t" bound
_STEP_SLOPE, _STEP_EPS, _STEP_SHIFT = 40.0, 0.02, 4.0
#: loop-gain floor below the crossover (log): |L| >= 1.02 keeps the verified |L| > 1 between
#: grid points, so the optimiser cannot park a plateau of |L| = 1 below the crossover
_GAIN_FLOOR = 0.02
_DELTA = 0.05


@dataclass
class GridData:
    """Numeric data of the problem on the design grid.

    Attributes
    ----------
    w : numpy.ndarray
        Grid, rad/s.
    w_ctrl : numpy.ndarray
        Where the continuous controller is evaluated (the Tustin-warped frequencies), rad/s.
    p_loop : list of numpy.ndarray
        Each plant as the controller sees it (sampled, delays included), complex.
    p_noise : list of numpy.ndarray
        Each continuous plant P(j w) (the amplifier-noise path T_dx = P / (1 + L)), complex.
    df_hz : numpy.ndarray
        Trapezoid weights on the linear frequency axis, Hz.
    """

    w: np.ndarray
    w_ctrl: np.ndarray
    p_loop: list[np.ndarray]
    p_noise: list[np.ndarray]
    df_hz: np.ndarray


class RowKind(IntEnum):
    """What one grid-constraint row of the NLP bounds (>= 0 when met)."""

    MARGIN = 0   #: outside the margin region (:func:`margin_region`)
    MS = 1       #: log |1 + L|^2 + log Ms^2
    STEP = 2     #: loop gain above 1 below the crossover variable (max-crossover)
    BAND = 3     #: loop gain above 1 below the required bandwidth (min-noise)
    ROLLOFF = 4  #: -log |L| (the top of the grid only: the loop has rolled off there)


def row_kinds(objective: Objective, has_ms: bool) -> tuple[RowKind, ...]:
    """The row kinds of a problem, in the order of the NLP's one-hot kind parameters."""
    kinds = [RowKind.MARGIN] + ([RowKind.MS] if has_ms else [])
    if objective is Objective.MAX_CROSSOVER:
        kinds.append(RowKind.STEP)
    elif objective is Objective.MIN_NOISE:
        kinds.append(RowKind.BAND)
    return tuple(kinds + [RowKind.ROLLOFF])


@dataclass
class GridRows:
    """Grid-constraint rows: one (plant, frequency, kind) each, their data NLP parameters.

    Attributes
    ----------
    w_ctrl, logw, bmask : numpy.ndarray
        Controller frequency (Tustin-warped), log frequency and bandwidth mask (1 below it).
    a_p, ph_p : numpy.ndarray
        log |P_loop| and arg P_loop of the row's plant at its frequency.
    kind : numpy.ndarray of int
        Index into :func:`row_kinds`.
    plant, point : numpy.ndarray of int
        The row's plant and grid point (neighbours are rows of the same plant and kind).
    """

    w_ctrl: np.ndarray
    logw: np.ndarray
    bmask: np.ndarray
    a_p: np.ndarray
    ph_p: np.ndarray
    kind: np.ndarray
    plant: np.ndarray
    point: np.ndarray

    @property
    def size(self) -> int:
        return int(self.kind.size)

    def take(self, idx: np.ndarray) -> "GridRows":
        """The rows ``idx`` (in that order)."""
        i = np.asarray(idx, dtype=int)
        return GridRows(*(getattr(self, f)[i] for f in
                          ("w_ctrl", "logw", "bmask", "a_p", "ph_p", "kind", "plant", "point")))


def grid_rows(data: GridData, kinds: tuple[RowKind, ...], bandwidth_rad_s: float | None) -> GridRows:
    """Every row of the problem on ``data``'s grid (its last point the top), blocks of
    (plant, kind) in order; the roll-off row of each plant last in its block."""
    w, N = data.w, data.w.size
    mask = np.ones_like(w) if bandwidth_rad_s is None else (w <= bandwidth_rad_s).astype(float)
    parts: list[list[np.ndarray]] = [[] for _ in range(8)]
    for j, pl in enumerate(data.p_loop):
        a_p, ph_p = np.log(np.abs(pl)), np.angle(pl)
        for k, kind in enumerate(kinds):
            sel = np.arange(N) if kind is not RowKind.ROLLOFF else np.array([N - 1])
            for lst, v in zip(parts, (data.w_ctrl[sel], np.log(w[sel]), mask[sel], a_p[sel],
                                      ph_p[sel], np.full(sel.size, k), np.full(sel.size, j), sel)):
                lst.append(v)
    arrays = [np.concatenate(v) for v in parts]
    return GridRows(*arrays[:5], *(a.astype(int) for a in arrays[5:]))


@dataclass
class NlpLayout:
    """Where things sit in the NLP's variable and parameter vectors.

    Attributes
    ----------
    n_par : int
        Structure parameters.
    n_rows : int
        Grid-constraint rows R (their data are parameters: any R rows of any grid).
    objective : Objective
        What is optimised.
    kinds : tuple of RowKind
        The row kinds (:func:`row_kinds`).
    n_extra_lin : int
        Linear constraints on the log-parameters.
    n_noise, n_plants : int
        Points and plants of the noise integral (min-noise; 0 otherwise).
    """

    n_par: int
    n_rows: int
    objective: Objective
    kinds: tuple[RowKind, ...]
    n_extra_lin: int
    n_noise: int = 0
    n_plants: int = 0

    @property
    def n_x(self) -> int:
        return self.n_par + 1 if self.objective in (Objective.MAX_CROSSOVER, Objective.MIN_NOISE) else self.n_par

    @property
    def n_p_grid(self) -> int:
        """Parameters up to the end of the rows' data and the bounds."""
        return self.n_par + (5 + len(self.kinds)) * self.n_rows + 3

    @property
    def n_p(self) -> int:
        """Length of the parameter vector."""
        return self.n_p_grid + (2 + 3 * self.n_plants) * self.n_noise + (self.n_plants if self.n_noise else 0)


def margin_region(a: Any, cphi: Any, G: Any, one_m_cos: Any) -> Any:
    """>= 0 outside the smoothed diamond around -1 in Nichols coordinates (NumPy or CasADi).

    The diamond |a| / G + |psi| / PM >= 1 (psi the phase distance from -180 deg, measured
    through (1 + cos phi) / (1 - cos PM)) has its corners exactly at the margins and is far less
    conservative than an ellipse between them; ``_DELTA`` rounds its corners for IPOPT.
    """
    sq = ca.sqrt if sym.is_symbolic(a, cphi) else np.sqrt
    u = (a / G) ** 2
    v = (1.0 + cphi) / one_m_cos
    return sq(u + _DELTA ** 2) + sq(v + _DELTA ** 2) - 1.0 - _DELTA


def _softplus(u: Any) -> Any:
    return ca.log1p(ca.exp(-ca.fabs(u))) + ca.fmax(u, 0.0)


def build_nlp(structure: ControllerStructure, n_rows: int, objective: Objective, has_ms: bool,
              n_noise: int = 0, n_plants: int = 0,
              extra_linear: list[tuple[np.ndarray, float, float]] | None = None
              ) -> tuple[dict[str, Any], NlpLayout]:
    """The CasADi pieces of the tuning problem (vectorised MX over the grid rows).

    Returns ``{x, p, f, g_grid, g_always, lba, uba}``: ``g_grid`` has R rows (each >= 0), each
    one (plant, frequency, kind) given by parameters, its kind chosen by one-hot parameters;
    ``g_always`` the noise bounds and the linear constraints.  The tuner passes the rows that
    matter (constraint generation, :class:`GridRows`), so one solver serves every subset of R
    rows, every grid and every number of plants.

    Parameter vector p = [log_ref (n_par), per row: w_ctrl, log w, bandwidth mask, log|P_loop|,
    arg P_loop (R each), one-hot kind (R per kind), G, 1 - cos PM, log Ms^2], then for
    min-noise the noise grid: [w_ctrl, log df (n_noise each), per plant: log|P_loop|,
    arg P_loop, log|P_noise| (n_noise each), noise offset (n_plants)].  ``n_noise = 0`` leaves
    the noise bound out (for evaluating ``g_grid`` alone).
    """
    n, R, Nn = len(structure.names), int(n_rows), int(n_noise)
    kinds = row_kinds(objective, has_ms)
    lin = list(structure.linear_constraints()) + list(extra_linear or [])
    layout = NlpLayout(n, R, objective, kinds, len(lin), Nn, int(n_plants) if Nn else 0)
    y = ca.MX.sym("y", layout.n_x)
    p = ca.MX.sym("p", layout.n_p)
    log_ref = p[:n]
    blocks = [p[n + i * R: n + (i + 1) * R] for i in range(5 + len(kinds))]
    w_ctrl, logw, bmask, a_p, ph_p = blocks[:5]
    o = n + (5 + len(kinds)) * R
    G, one_m_cos, log_ms2 = p[o], p[o + 1], p[o + 2]
    lx = log_ref + y[:n]
    xs = [ca.exp(lx[i]) for i in range(n)]
    lxs = [lx[i] for i in range(n)]
    lm_c, ph_c = structure.logpolar(w_ctrl, xs, lxs)
    a = lm_c + a_p
    cphi = ca.cos(ph_c + ph_p)
    g_grid = 0
    for onehot, kind in zip(blocks[5:], kinds):
        val = _row_value(kind, a, cphi, G, one_m_cos, log_ms2, logw, y, n, bmask)
        g_grid = g_grid + onehot * val
    always: list[Any] = []  # other constraints, with their bounds
    lba: list[float] = []
    uba: list[float] = []
    if objective is Objective.MIN_NOISE:
        f = y[n]
        if Nn:
            always = _noise_bounds(structure, p, o + 3, Nn, int(n_plants), xs, lxs, y[n])
            lba, uba = [0.0] * len(always), [np.inf] * len(always)
    elif objective is Objective.MAX_CROSSOVER:
        f = -y[n]
    else:
        f = -(structure.log_integral_gain(lxs) - structure.log_integral_gain([log_ref[i] for i in range(n)]))
    for a_row, lb, ub in lin:
        always.append(ca.dot(ca.DM(a_row), lx))
        lba.append(lb)
        uba.append(ub)
    out = {"x": y, "p": p, "f": f, "g_grid": g_grid,
           "g_always": ca.vertcat(*always) if always else ca.MX(0, 1),
           "lba": np.array(lba, dtype=float), "uba": np.array(uba, dtype=float)}
    return out, layout


def _row_value(kind: RowKind, a: Any, cphi: Any, G: Any, one_m_cos: Any, log_ms2: Any,
               logw: Any, y: Any, n: int, bmask: Any) -> Any:
    """One grid row's constraint (>= 0) of ``kind``: ``a`` = log|L|, ``cphi`` = cos arg L,
    ``logw`` = log w, ``y[n]`` the log crossover variable (the objectives that have one)."""
    if kind is RowKind.MARGIN:
        return margin_region(a, cphi, G, one_m_cos)
    if kind is RowKind.MS:
        return ca.log(1.0 + 2.0 * ca.exp(a) * cphi + ca.exp(2.0 * a)) + log_ms2
    if kind is RowKind.STEP:
        # a >= floor well below t, a >= -slope (log w - t) well above: |L| may roll off
        return a - _GAIN_FLOOR + (_STEP_SLOPE * _STEP_EPS + _GAIN_FLOOR) * _softplus(
            (logw - y[n]) / _STEP_EPS - _STEP_SHIFT)
    if kind is RowKind.BAND:
        return a - _GAIN_FLOOR + 1e3 * (1.0 - bmask)
    # the loop has rolled off below -GM at the top of the grid (the Nyquist frequency of a
    # digital loop): without it IPOPT, whose iterates need not be feasible, can land on loops
    # with |L| >> 1 everywhere that meet every grid constraint and encircle -1
    return -a


def _noise_bounds(structure: ControllerStructure, p: Any, o: int, Nn: int, n_plants: int,
                  xs: list[Any], lxs: list[Any], eta: Any) -> list[Any]:
    """min-noise: eta >= log of each plant's noise integral (>= 0 each), from the noise grid's
    parameters starting at ``p[o]``."""
    wn_ctrl, logdf = p[o: o + Nn], p[o + Nn: o + 2 * Nn]
    o += 2 * Nn
    lm_n, ph_n = structure.logpolar(wn_ctrl, xs, lxs)
    noise_off = p[o + 3 * Nn * n_plants: o + 3 * Nn * n_plants + n_plants]
    out = []
    for j in range(n_plants):
        base = o + 3 * Nn * j
        aPn, phPn, aN = (p[base + i * Nn: base + (i + 1) * Nn] for i in range(3))
        an = lm_n + aPn
        log_1pl2 = ca.log(1.0 + 2.0 * ca.exp(an) * ca.cos(ph_n + phPn) + ca.exp(2.0 * an))
        # log sum df |P|^2 / |1 + L|^2, computed with an offset against underflow
        v = 2.0 * aN - log_1pl2 + logdf - noise_off[j]
        out.append(eta - (ca.log(ca.sum1(ca.exp(v))) + noise_off[j]))
    return out


def full_nlp(built: dict[str, Any]) -> dict[str, Any]:
    """The NLP ``{x, p, f, g}`` with ``g = [g_grid; g_always]``."""
    return {"x": built["x"], "p": built["p"], "f": built["f"],
            "g": ca.vertcat(built["g_grid"], built["g_always"])}


def grid_bounds(built: dict[str, Any], n_rows: int, free: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Constraint bounds of :func:`full_nlp`: grid rows >= 0 except the ``free`` ones (padding).

    The always-on rows keep their bounds.
    """
    lbg_grid = np.zeros(n_rows)
    lbg_grid[np.asarray(free, dtype=int)] = -np.inf
    lbg = np.concatenate([lbg_grid, built["lba"]])
    ubg = np.concatenate([np.full(n_rows, np.inf), built["uba"]])
    return lbg, ubg


def pack_parameters(layout: NlpLayout, log_ref: np.ndarray, rows: GridRows, cons: Constraints,
                    noise: GridData | None = None) -> np.ndarray:
    """The numeric parameter vector of :func:`build_nlp` for ``rows`` (and the noise grid)."""
    if rows.size != layout.n_rows:
        raise ValueError(f"{rows.size} grid rows for an NLP of {layout.n_rows}.")
    onehot = [(rows.kind == k).astype(float) for k in range(len(layout.kinds))]
    parts = [np.asarray(log_ref, float), rows.w_ctrl, rows.logw, rows.bmask, rows.a_p, rows.ph_p,
             *onehot]
    G = cons.gm_db * np.log(10.0) / 20.0
    one_m_cos = 1.0 - np.cos(np.radians(cons.pm_deg))
    log_ms2 = 2.0 * np.log(10.0 ** ((cons.ms_db or 0.0) / 20.0))
    parts.append(np.array([G, one_m_cos, log_ms2]))
    if layout.n_noise:
        if noise is None or noise.w.size != layout.n_noise:
            raise ValueError(f"the NLP needs a noise grid of {layout.n_noise} points.")
        log_df = np.log(noise.df_hz)
        parts += [noise.w_ctrl, log_df]
        offs = []
        for pl, pn in zip(noise.p_loop, noise.p_noise):
            aN = np.log(np.abs(pn))
            parts += [np.log(np.abs(pl)), np.angle(pl), aN]
            offs.append(float(np.max(2 * aN + log_df)))
        parts.append(np.array(offs))
    return np.concatenate(parts)

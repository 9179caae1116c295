"""The tuning problem as plain data: plants, structure, loop, design grid and plant responses.

Every search stage (:mod:`~optnano.tune.scan`, :mod:`~optnano.tune.local`,
:mod:`~optnano.tune.evaluate`, :mod:`~optnano.tune.recover`) reads a :class:`TuneProblem`; the
only thing a stage changes in it is the NLP's grid (:class:`~optnano.tune.climb.NlpGrid`: the
verified crossings that fell between grid points).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from optnano.errors import InputError
from optnano.linsys.controller import Controller
from optnano.linsys.discretise import DiscreteController, DiscreteMethod, discretise, tustin_warp
from optnano.linsys.features import design_grid, lightly_damped_modes, lightly_damped_poles
from optnano.linsys.loop import LoopSpec, sampled_loop_plant
from optnano.linsys.margins import closed_loop_poles_continuous, closed_loop_poles_discrete
from optnano.lti import System
from optnano.plants.base import Plant
from optnano.tune.climb import NlpGrid
from optnano.tune.measured import (MeasuredPlant, context_floor, is_measured, measured_grid,
                                   measured_modes)
from optnano.tune.design import DesignBounds
from optnano.tune.structures.base import ControllerStructure, StructureContext

__all__ = ["TuneProblem", "build_problem"]

#: points per decade of the NLP's design grid (fewer with more than MANY_PLANTS plants: the
#: NLP's rows grow with plants x points), and per lightly damped mode (+-5 zeta)
DESIGN_PER_DECADE, DESIGN_PER_DECADE_MANY, DESIGN_CLUSTER, MANY_PLANTS = 40, 24, 11, 3


@dataclass
class TuneProblem:
    """One tuning problem: what every stage of the search reads.

    Attributes
    ----------
    plants, names : list
        The plants and their names.
    structure : ControllerStructure
        The controller family.
    loop : LoopSpec
        Sample time and computation delay.
    method : DiscreteMethod
        Discretisation of the continuous controller.
    w : numpy.ndarray
        The NLP's design grid, rad/s.
    sampled : list of System
        The plants sampled at ``loop`` (empty for an analogue loop).
    p_loop, p_noise : list of numpy.ndarray
        On ``w``: each plant as the controller sees it, and P(j w) (the noise path).
    w_verify : numpy.ndarray
        The verifier's extra grid (denser around the modes), rad/s.
    df : numpy.ndarray
        Trapezoid weights of ``w`` on the linear frequency axis, Hz.
    grid : NlpGrid
        The NLP's grid with the verified crossings added to it.
    ctx : StructureContext
        Grid range, lightly damped modes, sample time (for the structures' starts and bounds).
    n_int_plant, n_unstable : list of int
        Per plant: open-loop poles on, and beyond, the stability boundary (Nyquist count).
    n_int_ctrl : int
        Integrators of the structure.
    bands : list of (tuple of float or None)
        Per plant: the model's fitted band, Hz (None: none recorded, the model is trusted).
    trust_beyond_band : bool
        Trust the models above their fitted bands (else the loop there must be
        gain-stabilised, :mod:`optnano.tune.beyond`).
    design : DesignBounds
        Bounds beside the margins (command noise, |C| at low and high frequencies) and the
        max-rejection frequency.
    data_tops : list of (float or None)
        Per plant: for measured data that stop below the Nyquist frequency, their top, rad/s,
        where the loop must have rolled off below 1 (the count assumes |L| < 1 beyond the
        data); None for models and data reaching Nyquist.
    verified : dict
        The candidates :func:`optnano.tune.evaluate.evaluate` has verified on this problem, by
        (parameters, prewarp, constraints, objective): a start verified in the refinement is
        verified again as it stands when its gain is eased, and the verification is most of a
        candidate's cost (a new problem, e.g. from :func:`dataclasses.replace`, starts empty).
    """

    def top_index(self, j: int, w: np.ndarray) -> int | None:
        """The last point of grid ``w`` (rad/s) inside plant ``j``'s data (None: no top)."""
        top = self.data_tops[j] if j < len(self.data_tops) else None
        if top is None:
            return None
        i = int(np.searchsorted(w, top * (1 + 1e-9), side="right")) - 1
        return i if 0 <= i < w.size else None

    plants: list[Plant]
    names: list[str]
    structure: ControllerStructure
    loop: LoopSpec
    method: DiscreteMethod
    w: np.ndarray
    sampled: list[System | None]
    p_loop: list[np.ndarray]
    p_noise: list[np.ndarray]
    w_verify: np.ndarray
    df: np.ndarray
    grid: NlpGrid
    ctx: StructureContext
    n_int_plant: list[int]
    n_unstable: list[int]
    n_int_ctrl: int
    bands: list[tuple[float, float] | None] = field(default_factory=list)
    trust_beyond_band: bool = False
    design: DesignBounds = DesignBounds()
    data_tops: list[float | None] = field(default_factory=list)
    _cache: dict = field(default_factory=dict, repr=False)
    verified: dict = field(default_factory=dict, init=False, repr=False)

    def loop_responses_cached(self, w: np.ndarray) -> list[np.ndarray]:
        """Each plant as the controller sees it at ``w`` (rad/s), cached by the grid (the
        design figures' uniform grid is the same for every candidate)."""
        key = (w.size, float(w[0]), float(w[-1]))
        if key not in self._cache:
            self._cache[key] = self.responses(w)[0]
        return self._cache[key]

    @property
    def warped(self) -> bool:
        """True when the controller is evaluated at Tustin-warped frequencies."""
        return self.loop.digital and self.method is DiscreteMethod.TUSTIN

    def responses(self, w: np.ndarray) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """Each plant as the controller sees it, and P(j w), at ``w`` (rad/s)."""
        return _responses(self.plants, self.sampled, self.loop, w)

    def warp(self, prewarp: float | None, w: np.ndarray | None = None) -> np.ndarray:
        """Where the continuous controller is evaluated for the loop at ``w`` (rad/s)."""
        w = self.w if w is None else w
        if self.warped:
            assert self.loop.ts_s is not None
            return tustin_warp(w, self.loop.ts_s, prewarp)
        return w

    def grid_crossover(self, x: np.ndarray, prewarp: float | None = None) -> float:
        """Worst-case lowest crossover on the design grid (rad/s), log-log interpolated."""
        c = self.structure.response(self.warp(prewarp), x)
        best = np.inf
        for pl in self.p_loop:
            a = np.log(np.abs(c * pl))
            below = np.nonzero(a < 0.0)[0]
            wc = self.w[below[0]] if below.size else self.w[-1]
            if below.size and below[0] > 0:
                i = below[0]
                t = a[i - 1] / (a[i - 1] - a[i])
                wc = float(np.exp(np.log(self.w[i - 1]) + t * np.log(self.w[i] / self.w[i - 1])))
            best = min(best, wc)
        return float(best)

    def discrete(self, ctrl: Controller, prewarp: float | None) -> DiscreteController | None:
        """The discrete controller of ``ctrl`` (prewarped at ``prewarp`` below 0.95 Nyquist)."""
        if not self.loop.digital:
            return None
        assert self.loop.ts_s is not None
        pw = prewarp if (prewarp and prewarp < 0.95 * self.loop.nyquist_rad_s) else None
        return discretise(ctrl, self.loop.ts_s, self.method, pw)

    def stable(self, ctrl: Controller, prewarp: float | None) -> bool:
        """Closed-loop stability on every plant (discrete poles, or Pade for analogue; the
        Nyquist count on the data for a measured plant)."""
        try:
            dc = self.discrete(ctrl, prewarp)
            for i, p in enumerate(self.plants):
                if isinstance(p, MeasuredPlant):
                    if not p.stable(self.loop, ctrl, dc):
                        return False
                elif self.loop.digital:
                    assert dc is not None
                    sp = self.sampled[i]
                    assert sp is not None
                    if not np.max(np.abs(closed_loop_poles_discrete(sp, dc.state_space()))) < 1 - 1e-9:
                        return False
                elif not np.max(closed_loop_poles_continuous(p, ctrl, self.w[-1])[0].real) < 0:
                    return False
            return True
        except (InputError, np.linalg.LinAlgError, ValueError):
            return False

    def grid_of_plants(self, per_decade: int, cluster_points: int) -> np.ndarray:
        """A design grid of this problem's plants (:func:`problem_grid`), rad/s."""
        return problem_grid(self.plants, self.loop, per_decade, cluster_points)

    @property
    def models(self) -> list[Plant]:
        """The model plants (not measured data)."""
        return [p for p in self.plants if not is_measured(p)]


def _responses(plants: Sequence[Plant], sampled: Sequence[System | None], loop: LoopSpec,
               w: np.ndarray) -> tuple[list[np.ndarray], list[np.ndarray]]:
    f = w / (2 * np.pi)
    p_loop = []
    for i, p in enumerate(plants):
        if isinstance(p, MeasuredPlant):
            p_loop.append(p.loop_freqresp_w(w, loop))
        elif loop.digital:
            sp = sampled[i]
            assert sp is not None
            p_loop.append(sp.freqresp_w(w)[:, 0, 0])
        else:
            p_loop.append(p.freqresp(f))
    return p_loop, [p.freqresp(f) for p in plants]


def _boundary_poles(plants: Sequence[Plant], sampled: Sequence[System | None],
                    loop: LoopSpec) -> tuple[list[int], list[int]]:
    """Per plant: poles on the stability boundary (s = 0 / z = 1) and beyond it."""
    n_int, n_unst = [], []
    for i, p in enumerate(plants):
        if isinstance(p, MeasuredPlant):
            n_int.append(int(p.data.poles_at_zero))
            n_unst.append(int(p.data.unstable_poles))
            continue
        if loop.digital:
            sp = sampled[i]
            assert sp is not None
            ev = np.linalg.eigvals(sp.A)
            on = np.abs(ev - 1.0) < 1e-9
            n_unst.append(int(np.sum((np.abs(ev) > 1 + 1e-9) & ~on)))
        else:
            A = p.state_space().A
            ev = np.linalg.eigvals(A) if A.size else np.zeros(0)
            on = np.abs(ev) < 1e-9
            n_unst.append(int(np.sum((ev.real > 1e-9) & ~on)))
        n_int.append(int(np.sum(on)))
    return n_int, n_unst


def problem_grid(plants: Sequence[Plant], loop: LoopSpec, per_decade: int,
                 cluster_points: int) -> np.ndarray:
    """The design grid (rad/s) of models and measured plants: the models' grid
    (:func:`~optnano.linsys.features.design_grid`) and the measured plants' bands
    (:func:`~optnano.tune.measured.measured_grid`); only the data's bands without models."""
    models = [p for p in plants if not is_measured(p)]
    models += [p.stand_in for p in plants if isinstance(p, MeasuredPlant) and p.stand_in is not None]
    data_w = measured_grid(plants, loop, per_decade)
    if not models:
        return data_w
    w = design_grid(models, loop, per_decade=per_decade, cluster_points=cluster_points)
    if not data_w.size:
        return w
    g = np.unique(np.concatenate([w, data_w]))
    return g[np.concatenate([[True], np.diff(np.log(g)) > 1e-6])]


def with_points(w: np.ndarray, extra: np.ndarray) -> np.ndarray:
    """Grid ``w`` (rad/s) with the ``extra`` points that fall inside its range."""
    if not extra.size:
        return w
    return np.unique(np.concatenate([w, extra[(extra > w[0]) & (extra < w[-1])]]))


def build_problem(plants: Sequence[Plant], structure: ControllerStructure, loop: LoopSpec,
                  names: Sequence[str], method: DiscreteMethod = DiscreteMethod.TUSTIN,
                  per_decade: int = DESIGN_PER_DECADE,
                  bands: Sequence[tuple[float, float] | None] | None = None,
                  trust_beyond_band: bool = False,
                  design: DesignBounds | None = None) -> TuneProblem:
    """Sample the plants, build the grids and evaluate the plants on them (``bands``: each
    model's fitted band, Hz, or None)."""
    if not plants:
        raise InputError("tune needs at least one plant.")
    plants = list(plants)
    if len(plants) > MANY_PLANTS and per_decade == DESIGN_PER_DECADE:
        per_decade = DESIGN_PER_DECADE_MANY
    extra = np.asarray(structure.grid_points(), float)
    w = with_points(problem_grid(plants, loop, per_decade, DESIGN_CLUSTER), extra)
    sampled: list[System | None] = ([None if is_measured(p) else sampled_loop_plant(p, loop)
                                          for p in plants] if loop.digital else [])
    p_loop, p_noise = _responses(plants, sampled, loop, w)
    f = w / (2 * np.pi)
    df = np.zeros_like(f)
    df[1:] += 0.5 * np.diff(f)
    df[:-1] += 0.5 * np.diff(f)
    grid = NlpGrid(w, p_loop, p_noise, lambda v: _responses(plants, sampled, loop, v))
    models = [p for p in plants if not is_measured(p)]
    models += [p.stand_in for p in plants if isinstance(p, MeasuredPlant) and p.stand_in is not None]
    d_modes, d_poles = measured_modes(plants, w[0], w[-1])
    ctx = StructureContext(context_floor(plants, float(w[0])), float(w[-1]),
                           tuple(sorted(set(lightly_damped_modes(models, w[0], w[-1])) | set(d_modes))),
                           loop.ts_s,
                           poles=tuple(sorted(set(lightly_damped_poles(models, w[0], w[-1]))
                                              | set(d_poles))))
    n_int, n_unst = _boundary_poles(plants, sampled, loop)
    probe = structure.controller(structure.starts(float(np.sqrt(w[0] * w[-1])), ctx)[0])
    band_list: list[tuple[float, float] | None] = (list(bands) if bands is not None
                                                    else [None] * len(plants))
    if len(band_list) != len(plants):
        raise InputError(f"{len(band_list)} fitted bands for {len(plants)} plants.")
    return TuneProblem(plants, list(names), structure, loop, method, w, sampled, p_loop, p_noise,
                       with_points(problem_grid(plants, loop, 100, 21), extra), df, grid, ctx,
                       n_int, n_unst,
                       probe.n_integrators, band_list, bool(trust_beyond_band),
                       design or DesignBounds(), _data_tops(plants, loop))


def _data_tops(plants: Sequence[Plant], loop: LoopSpec) -> list[float | None]:
    """Per plant: the top of measured data below the Nyquist frequency, rad/s, else None (and
    None when a stand-in model completes the count above the data)."""
    out: list[float | None] = []
    for p in plants:
        top = (2 * np.pi * p.data.band_hz[1]
               if isinstance(p, MeasuredPlant) and p.stand_in is None else None)
        if top is not None and loop.digital and top >= loop.nyquist_rad_s * (1 - 1e-9):
            top = None
        out.append(top)
    return out

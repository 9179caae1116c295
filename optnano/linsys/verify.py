"""Independent verification of a controller on every plant: exact loop, margins, stability.

For a digital loop the controller is the discrete one actually written (its second-order
sections, evaluated by ``scipy.signal.sosfreqz``) and the plant is sampled exactly; the
closed-loop poles are those of the discrete loop.  For an analogue loop the plant's exact delay
is used for the margins and a Padé approximant for the poles.  Nothing here shares code with the
optimiser's constraint formulation.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from optnano.errors import InputError
from optnano.plants.base import Plant
from optnano.linsys.controller import Controller
from optnano.linsys.discretise import DiscreteController
from optnano.linsys.features import design_grid
from optnano.linsys.loop import LoopSpec, loop_response, sampled_loop_plant
from optnano.linsys.sampled import SampledPlant
from optnano.linsys.margins import (LoopMargins, closed_loop_poles_continuous,
                                  closed_loop_poles_discrete, loop_margins)

__all__ = ["verify_controller", "noise_figures"]


def verify_controller(ctrl: Controller | None, plants: Sequence[Plant], names: Sequence[str],
                      loop: LoopSpec, discrete: DiscreteController | None = None,
                      n_dense: int = 20000, *, sampled: Sequence[SampledPlant] | None = None,
                      grid: np.ndarray | None = None) -> list[LoopMargins]:
    """Margins at every crossing and closed-loop stability of ``ctrl`` on each plant.

    Parameters
    ----------
    ctrl : Controller or None
        The continuous controller (used for an analogue loop; may be None for a digital one).
    plants, names : sequences
        Plants and their names (for the report).
    loop : LoopSpec
        Sample time and computation delay; digital loops need ``discrete``.
    discrete : DiscreteController, optional
        The discrete controller to verify (digital loops).
    n_dense : int
        Points of the dense log grid the crossings are bracketed on.
    sampled : sequence of SampledPlant, optional
        The plants already sampled by :func:`optnano.linsys.sampled.sample_plant` at ``loop`` (a tuner verifying
        many candidates samples once); default: sampled here.
    grid : numpy.ndarray, optional
        :func:`design_grid` of the plants (rad/s), merged into the dense grid; default: built here.
    """
    if loop.digital and discrete is None:
        raise InputError("a digital loop (--ts) needs the discrete controller to verify.")
    if discrete is not None and loop.ts_s is not None and abs(discrete.ts_s - loop.ts_s) > 1e-12 * loop.ts_s:
        raise InputError(f"the discrete controller's sample time {discrete.ts_s} s differs from "
                         f"--ts {loop.ts_s} s.")
    if not loop.digital and ctrl is None:
        raise InputError("an analogue loop needs the continuous controller to verify.")
    if grid is None:
        grid = design_grid(list(plants), loop)
    if sampled is not None and len(sampled) != len(plants):
        raise InputError(f"{len(sampled)} sampled plants for {len(plants)} plants.")
    w_lo = grid[0] / 10.0
    out = []
    for i, (plant, name) in enumerate(zip(plants, names)):
        if loop.digital:
            assert loop.ts_s is not None and discrete is not None
            sp = sampled[i] if sampled is not None else sampled_loop_plant(plant, loop)

            def L_digital(w: np.ndarray, sp: SampledPlant = sp, plant: Plant = plant) -> np.ndarray:
                return loop_response(plant, w, loop, discrete=discrete, sampled=sp)

            poles = closed_loop_poles_discrete(sp.ss, discrete.state_space())
            rho = float(np.max(np.abs(poles))) if poles.size else 0.0
            m = loop_margins(L_digital, w_lo, loop.nyquist_rad_s, plant=name, extra_w=grid,
                             n_dense=n_dense, stable=bool(rho < 1.0 - 1e-10), max_pole=rho,
                             stability_method="closed-loop poles (z)", include_end=True)
        else:
            w_hi = grid[-1] * 10.0

            def L_analogue(w: np.ndarray, plant: Plant = plant) -> np.ndarray:
                return loop_response(plant, w, loop, controller=ctrl)

            m0 = loop_margins(L_analogue, w_lo, w_hi, plant=name, extra_w=grid, n_dense=n_dense)
            w_top = 2 * np.pi * max(m0.gain_crossings_hz + m0.phase_crossings_hz + [grid[-1] / (2 * np.pi) / 100])
            assert ctrl is not None  # checked above
            poles, order = closed_loop_poles_continuous(plant, ctrl, w_top)
            sigma = float(np.max(poles.real)) if poles.size else -np.inf
            scale = float(np.max(np.abs(poles))) if poles.size else 1.0
            m0.stable = bool(sigma < -1e-10 * max(scale, 1.0))
            m0.max_pole = sigma
            m0.stability_method = ("closed-loop poles (s)" if order == 0 else
                                   f"closed-loop poles (s, Pade order {order})")
            m = m0
        if not m.stable:
            # the peak of |1/(1+L)| on the frequency axis is no sensitivity of an unstable loop
            m.ms_db = float("inf")
        out.append(m)
    return out


def noise_figures(loop_response: np.ndarray, plant_response: np.ndarray,
                  f_hz: np.ndarray) -> tuple[float, float]:
    """Amplifier-noise figures of T_dx = P / (1 + L) (the XY seed's eq. 7) on a grid.

    Returns
    -------
    (rms, area_ratio)
        ``rms`` = sqrt(integral |T_dx|^2 df) (output per unit white-noise density, e.g.
        m per A/sqrt(Hz)); ``area_ratio`` = integral |T_dx| df / integral |P| df (the seed's
        "area under the transfer function" compared with the open loop; < 1 is an improvement).
    """
    t = np.abs(plant_response / (1.0 + loop_response))
    rms = float(np.sqrt(np.trapezoid(t ** 2, f_hz)))
    area = float(np.trapezoid(t, f_hz) / np.trapezoid(np.abs(plant_response), f_hz))
    return rms, area

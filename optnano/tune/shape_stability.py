"""Closed-loop stability of a design-grid search's best shapes, by the loop's poles.

The design grid's exact levels (:func:`optnano.tune.levels.levels`) judge a shape's
closed-loop stability by the Nyquist count on the grid's frequencies.  A composition can cancel
a lightly damped plant mode with a notch's zeros; the closed loop then keeps a pole pair beside
the mode whose Nyquist loop is a tiny circle between two grid points, stable or not by a hair.
On ``mbk-5`` (``bench/tune.py --compose``, integrator+lead+notch+lowpass) the evolution and the
climb ended on such shapes: 757 Hz on the grid, closed-loop poles at 877 Hz with
``|z| = 1.0026`` (stable at 0.9 of the gain), which the verifier refuses; the stage then
returned its next basin, 479 Hz, 0.66 of the independent reference.  Which side of the hair a
search lands on followed the last bits of numpy's vector maths (the same code gave 479 Hz
with AVX-512 and 854 Hz without).

The searches therefore check, by the closed-loop poles (:meth:`TuneProblem.stable`, the
verifier's own test), every shape that would become their best: a shape no stable one has
matched yet.  Each check costs 0.2-0.4 ms, and a search makes a few hundred at most.
"""

from __future__ import annotations

import numpy as np

from optnano.errors import InputError
from optnano.tune.setup import TuneProblem

__all__ = ["stable_shape", "StableBest"]


def stable_shape(problem: TuneProblem, unit: np.ndarray, t: float, wc: float) -> bool:
    """Whether unit-gain shape ``unit`` with its gain ``exp(-t)`` is a controller of the
    family whose closed loop is stable on every plant (discretised prewarped at ``wc``, rad/s,
    as the verifier does)."""
    st = problem.structure
    if not np.isfinite(t):
        return False
    x = st.with_gain(np.asarray(unit, float), float(np.exp(-t)))
    try:
        return bool(st.valid(x) and problem.stable(st.controller(x), float(wc)))
    except InputError:
        return False


class StableBest:
    """A search's best score among shapes checked stable, and the check of new shapes.

    Parameters
    ----------
    problem : TuneProblem
        The tuning problem (its plants, loop and structure).
    best : float
        The score a new shape must beat to be checked (``-inf``: every finite one).
    """

    def __init__(self, problem: TuneProblem, best: float = -np.inf) -> None:
        self.problem = problem
        self.best = float(best)
        self.checks = 0

    def admit(self, shapes: np.ndarray, t: np.ndarray, wc: np.ndarray,
              score: np.ndarray, cap: int) -> np.ndarray:
        """``score`` with every shape above the best found unstable (or beyond the ``cap``
        checks of this call) set to ``-inf``; the best is raised to the best stable one.

        Parameters
        ----------
        shapes : numpy.ndarray
            Unit-gain shapes (rows).
        t, wc, score : numpy.ndarray
            Their levels (t = -log k), coarse crossovers (rad/s) and scores.
        cap : int
            Checks at most, best score first.
        """
        out = np.array(score, float, copy=True)
        above = np.nonzero(np.isfinite(out) & (out > self.best))[0]
        done = 0
        for j in above[np.argsort(-out[above], kind="stable")]:
            if done >= cap:
                out[j] = -np.inf
                continue
            done += 1
            if stable_shape(self.problem, shapes[j], float(t[j]), float(wc[j])):
                self.best = max(self.best, float(out[j]))
                break
            out[j] = -np.inf
        # the shapes above the new best that were not checked (ranked below the stable one)
        # stay as they are: they are not above it
        self.checks += done
        return out

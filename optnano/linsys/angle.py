"""Angles wrapped to (-pi, pi] (-pi itself only by rounding), fast and equal to the bit to ``pi - mod(pi - x, 2 pi)``.

numpy's floating-point ``mod`` is ``fmod`` corrected by the sign, about 25 ns an element here
(the levels of the tuner's global stage wrap every phase step of every shape, the verifier a
20,000-point grid per candidate).  For the usual case, ``r = pi - x`` in [-2 pi, 4 pi) (a phase
difference of two wrapped angles, an ``angle`` plus pi), the same value is one subtraction or
addition of 2 pi chosen by two comparisons: ``fmod`` of such an ``r`` is ``r`` itself or
``r - 2 pi`` (exact), and numpy's sign correction adds 2 pi to a negative one.  Elements
outside that range (and non-finite ones) go through ``numpy.mod``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["wrap_pi"]

_TWO_PI = 2.0 * np.pi


def wrap_pi(x: np.ndarray) -> np.ndarray:
    """``x`` (rad) wrapped to (-pi, pi] (-pi itself only by rounding):
    ``pi - numpy.mod(pi - x, 2 pi)``, element for element the same floats.

    Parameters
    ----------
    x : numpy.ndarray
        Angles, rad.

    Returns
    -------
    numpy.ndarray
        The wrapped angles, rad (NaN where ``x`` is not finite).
    """
    r = np.pi - np.asarray(x, dtype=float)
    m = np.where(r >= _TWO_PI, r - _TWO_PI, np.where(r < 0.0, r + _TWO_PI, r))
    far = ~((r >= -_TWO_PI) & (r < 2.0 * _TWO_PI))  # beyond one turn either way, or NaN
    if np.any(far):
        m[far] = np.mod(r[far], _TWO_PI)
    return np.pi - m

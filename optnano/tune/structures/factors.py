"""Log-magnitude and phase of first- and second-order factors (NumPy or CasADi).

Shared by every structure: ``lm_first(w, a)`` = log |j w + a|, ``ph_first`` its phase,
``lm_second``/``ph_second`` those of (j w)^2 + 2 zeta wn j w + wn^2.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from optnano.plants import symbolic as sym

__all__ = ["HALF_PI", "lm_first", "ph_first", "lm_second", "ph_second"]

HALF_PI = 0.5 * np.pi


def lm_first(w: Any, a: Any) -> Any:
    """log |j w + a| for a > 0."""
    return 0.5 * sym.log(w * w + a * a)


def ph_first(w: Any, a: Any) -> Any:
    """arg (j w + a) for a > 0, w >= 0."""
    return sym.atan2(w, a + 0.0 * w)


def lm_second(w: Any, wn: Any, zeta: Any) -> Any:
    re = wn * wn - w * w
    im = 2.0 * zeta * wn * w
    return 0.5 * sym.log(re * re + im * im)


def ph_second(w: Any, wn: Any, zeta: Any) -> Any:
    return sym.atan2(2.0 * zeta * wn * w, wn * wn - w * w)

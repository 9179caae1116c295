"""A PID with a first-order derivative filter: kp + ki / s + kd s / (1 + s / wd)."""

from __future__ import annotations

from itertools import combinations_with_replacement
from typing import Any

import numpy as np

from optnano.linsys.controller import Controller
from optnano.plants import symbolic as sym
from optnano.tune.structures.base import (RATIOS, ControllerStructure, ParamVector, Structure,
                                          StructureContext, freq_bounds)

__all__ = ['PID']


class PID(ControllerStructure):
    """kp + ki / s + kd s / (1 + s / wd); wd in rad/s."""

    structure = Structure.PID

    @property
    def names(self) -> tuple[str, ...]:
        return ("kp", "ki", "kd", "wd")

    def logpolar(self, w: Any, x: ParamVector, lx: ParamVector) -> tuple[Any, Any]:
        kp, ki, kd, wd = x
        d = wd * wd + w * w
        re = kp + kd * wd * w * w / d
        im = -ki / w + kd * w * wd * wd / d
        return 0.5 * sym.log(re * re + im * im), sym.atan2(im, re)

    def controller(self, x: ParamVector) -> Controller:
        kp, ki, kd, wd = (float(v) for v in x)
        num = [kp + kd * wd, kp * wd + ki, ki * wd]
        c = Controller.from_num_den(num, [1.0, wd, 0.0])
        return Controller(c.zeros, np.array([0.0, -wd]), c.gain)

    def starts(self, wc_rad_s: float, ctx: StructureContext) -> list[np.ndarray]:
        # K (s + a)(s + b) / (s (s + wd)) with a <= b <= wd at wc * {1/10, ..., 10}
        top = ctx.w_max_rad_s * 2.5
        out = []
        for ra, rb, rd in combinations_with_replacement(RATIOS, 3):
            a, b, wd = ra * wc_rad_s, rb * wc_rad_s, min(max(rd * wc_rad_s, 1.01 * rb * wc_rad_s), top)
            ki = a * b / wd
            kp = max((a + b) - ki, 1e-6 * (a + b)) / wd
            kd = max(1.0 - kp, 1e-3) / wd
            out.append(np.array([kp, ki, kd, wd]))
        # integral-dominated shapes (the classical design of a resonant axis: an integrator
        # crossing well below the resonance, small proportional and derivative action whose
        # corners ki/kp lie far above the crossover, so the loop gain keeps falling there)
        for rp in (0.05, 0.005, 5e-4):
            for rd in (1.0, 10.0):
                out.append(np.array([rp / wc_rad_s, 1.0, 0.1 * rp / wc_rad_s ** 2,
                                     min(rd * wc_rad_s, top)]))
        return out

    def scale_gain(self, x: np.ndarray, factor: float) -> np.ndarray:
        y = np.array(x, dtype=float)
        y[:3] *= factor
        return y

    def log_integral_gain(self, lx: ParamVector) -> Any:
        return lx[1]

    def log_bounds(self, ctx: StructureContext, ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = super().log_bounds(ctx, ref)
        flo, fhi = freq_bounds(ctx)
        lo[3], hi[3] = flo, fhi
        return lo, hi

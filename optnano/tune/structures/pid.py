"""A PID with a first-order derivative filter: kp + ki / s + kd s / (1 + s / wd)."""

from __future__ import annotations

from itertools import combinations_with_replacement
from typing import Any

import numpy as np

from optnano.linsys.controller import Controller
from optnano.plants import symbolic as sym
from optnano.tune.structures.base import (COARSE_CORNERS_PER_DECADE, RATIOS, ControllerStructure,
                                          ParamVector, Structure, StructureContext,
                                          corner_values, freq_bounds, sorted_pairs)

__all__ = ['PID', 'PID_PAIR_DAMPING']

#: damping ratios of the complex zero pairs on the global stage's grid
PID_PAIR_DAMPING = (0.15, 0.5)
#: zero pairs placed on a lightly damped plant pole: frequency and damping relative to the pole's
PID_ON_MODE_FREQ, PID_ON_MODE_DAMPING = (0.97, 1.0, 1.03), (0.5, 1.0, 2.0)
#: the sampling search's damping coordinate is linear below this damping ratio, log above
PID_ZETA_SCALE = 0.1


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

    #: kp, ki and kd scale together
    gain_params = (0, 1, 2)
    #: the zero pair's best place is on a lightly damped mode, a little above it
    sharpen = True

    @staticmethod
    def from_zeros(a: np.ndarray, b: np.ndarray, wd: np.ndarray) -> np.ndarray:
        """Unit-gain (kp, ki, kd, wd) rows of (s + a)(s + b) / (s (s + wd)) (a, b may be a
        complex pair given as their sum a + b and product a b: see :meth:`from_poly`)."""
        return PID.from_poly(a + b, a * b, wd)

    @staticmethod
    def from_poly(s1: np.ndarray, s0: np.ndarray, wd: np.ndarray) -> np.ndarray:
        """Unit-gain rows of (s^2 + s1 s + s0) / (s (s + wd)); rows with kp or kd <= 0 dropped."""
        ki = s0 / wd
        kp = (s1 - ki) / wd
        kd = (1.0 - kp) / wd
        out = np.column_stack([kp, ki, kd, wd])
        return out[(kp > 0) & (kd > 0)]

    def shape_coordinates(self, x: np.ndarray) -> np.ndarray:
        # (log wz, zeta, log wd) of (s^2 + 2 zeta wz s + wz^2) / (s (s + wd)), zeta linear
        # below PID_ZETA_SCALE (log above): the zero pair's place in the s-plane relative to
        # wz, where a ridge of the crossover (a pair near a mode) runs diagonally
        kp, ki, kd, wd = np.atleast_2d(np.asarray(x, float)).T
        g = kp + kd * wd
        s1, s0 = (kp * wd + ki) / g, ki * wd / g
        wz = np.sqrt(s0)
        u = PID_ZETA_SCALE * np.arcsinh(s1 / (2 * wz) / PID_ZETA_SCALE)
        return np.column_stack([np.log(wz), u, np.log(wd)])

    def from_shape_coordinates(self, y: np.ndarray) -> np.ndarray:
        lwz, u, lwd = np.atleast_2d(np.asarray(y, float)).T
        wz, wd = np.exp(lwz), np.exp(lwd)
        zeta = PID_ZETA_SCALE * np.sinh(u / PID_ZETA_SCALE)
        ki = wz * wz / wd
        kp = (2 * zeta * wz - ki) / wd
        kd = (1.0 - kp) / wd
        out = np.column_stack([kp, ki, kd, wd])
        out[(kp <= 0) | (kd <= 0) | (zeta <= 0)] = np.nan  # kp, kd > 0: outside the family
        return out

    def complex_pairs(self, shapes: np.ndarray) -> np.ndarray:
        # the zero pair when complex (zeta < 1); the poles 0 and -wd are real
        y = self.shape_coordinates(shapes)
        wz, zeta = np.exp(y[:, 0]), PID_ZETA_SCALE * np.sinh(y[:, 1] / PID_ZETA_SCALE)
        keep = zeta < 1.0
        return np.column_stack([wz[keep], zeta[keep]])

    def shape_grid(self, ctx: StructureContext) -> np.ndarray:
        # real zeros a <= b and a lightly to well damped pair, the filter pole anywhere
        c = corner_values(ctx, COARSE_CORNERS_PER_DECADE)
        pairs = sorted_pairs(c)
        rows = []
        for wd in c:
            rows.append(self.from_zeros(pairs[:, 0], pairs[:, 1], np.full(len(pairs), wd)))
            for zeta in PID_PAIR_DAMPING:
                rows.append(self.from_poly(2 * zeta * c, c * c, np.full(len(c), wd)))
            # a lightly damped pair on each lightly damped plant pole (cancelling the resonance)
            for wn, zeta in ctx.poles:
                wz = wn * np.repeat(PID_ON_MODE_FREQ, len(PID_ON_MODE_DAMPING))
                zz = max(zeta, 1e-4) * np.tile(PID_ON_MODE_DAMPING, len(PID_ON_MODE_FREQ))
                rows.append(self.from_poly(2 * zz * wz, wz * wz, np.full(len(wz), wd)))
        return np.concatenate(rows)

    def neighbours(self, x: np.ndarray, factor: float) -> np.ndarray:
        # move the zeros (through the numerator's coefficients) and the filter pole
        kp, ki, kd, wd = (float(v) for v in x)
        g = kp + kd * wd
        s1, s0 = (kp * wd + ki) / g, ki * wd / g
        steps = np.array([1.0 / factor, 1.0, factor])
        m1, m0, md = (v.ravel() for v in np.meshgrid(steps, steps, steps, indexing="ij"))
        return self.from_poly(s1 * m1, s0 * m0, wd * md)

    def scale_frequency(self, x: np.ndarray, c: float) -> np.ndarray | None:
        # kp + ki c / s + (kd / c) s / (1 + s / (c wd))
        kp, ki, kd, wd = (float(v) for v in x)
        return np.array([kp, ki * c, kd / c, wd * c])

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

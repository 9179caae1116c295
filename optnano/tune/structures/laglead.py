"""The lag-lead family: k (s + z1)(s + z2) / (s (s + p1)(s + p2)), frequencies in rad/s.

The whole family: the zeros and the poles in any order (a lead, zeros below poles; a lag, a pole
below the zeros, that rolls the loop off before a resonance; or both), the swap symmetry removed
by z1 <= z2 and p1 <= p2 only.
"""

from __future__ import annotations

from itertools import combinations_with_replacement
from typing import Any

import numpy as np

from optnano.linsys.controller import Controller
from optnano.plants import symbolic as sym
from optnano.tune.structures.base import (RATIOS, ControllerStructure, ParamVector, Structure,
                                          COARSE_CORNERS_PER_DECADE, StructureContext,
                                          corner_values, freq_bounds, sorted_pairs)
from optnano.tune.structures.factors import HALF_PI, lm_first, ph_first

__all__ = ['LagLead']


class LagLead(ControllerStructure):
    """k (s + z1)(s + z2) / (s (s + p1)(s + p2)), frequencies in rad/s."""

    structure = Structure.LAG_LEAD

    @property
    def names(self) -> tuple[str, ...]:
        return ("k", "z1", "z2", "p1", "p2")

    def logpolar(self, w: Any, x: ParamVector, lx: ParamVector) -> tuple[Any, Any]:
        _, z1, z2, p1, p2 = x
        lm = (lx[0] + lm_first(w, z1) + lm_first(w, z2) - sym.log(w)
              - lm_first(w, p1) - lm_first(w, p2))
        ph = (ph_first(w, z1) + ph_first(w, z2) - HALF_PI
              - ph_first(w, p1) - ph_first(w, p2))
        return lm, ph

    def controller(self, x: ParamVector) -> Controller:
        k, z1, z2, p1, p2 = (float(v) for v in x)
        return Controller(np.array([-z1, -z2]), np.array([0.0, -p1, -p2]), k)

    def starts(self, wc_rad_s: float, ctx: StructureContext) -> list[np.ndarray]:
        # zeros and poles in any order (z1 <= z2, p1 <= p2) at wc * {1/10, 1/3, 1, 3, 10}:
        # lead shapes (zeros below poles) and gain-stabilising lag shapes (a pole below)
        top = ctx.w_max_rad_s * 2.5
        out = []
        for z1, z2 in combinations_with_replacement(RATIOS, 2):
            for p1, p2 in combinations_with_replacement(RATIOS, 2):
                c = np.minimum(np.array([z1, z2, p1, p2]) * wc_rad_s, top)
                out.append(np.concatenate([[1.0], c]))
        return out

    def shape_grid(self, ctx: StructureContext) -> np.ndarray:
        # every placement of the zeros and of the poles on the corner values, in any order
        return self.grid_on(corner_values(ctx, COARSE_CORNERS_PER_DECADE))

    def neighbours(self, x: np.ndarray, factor: float) -> np.ndarray:
        out = super().neighbours(x, factor)
        out[:, 1:3].sort(axis=1)  # z1 <= z2, p1 <= p2: the swap symmetry stays removed
        out[:, 3:5].sort(axis=1)
        return np.unique(out, axis=0)

    @staticmethod
    def grid_on(corners: np.ndarray) -> np.ndarray:
        """Unit-gain shapes with (z1 <= z2) and (p1 <= p2) each a pair of ``corners``."""
        pairs = sorted_pairs(np.asarray(corners, float))
        iz, ip = np.meshgrid(np.arange(len(pairs)), np.arange(len(pairs)), indexing="ij")
        zs, ps = pairs[iz.ravel()], pairs[ip.ravel()]
        return np.column_stack([np.ones(len(zs)), zs, ps])

    def scale_frequency(self, x: np.ndarray, c: float) -> np.ndarray | None:
        # k (s/c + z)(s/c + z) / ((s/c)(s/c + p)(s/c + p)) = k c (s + c z)^2 / (s (s + c p)^2)
        return np.asarray(x, float) * c

    def scale_gain(self, x: np.ndarray, factor: float) -> np.ndarray:
        y = np.array(x, dtype=float)
        y[0] *= factor
        return y

    def log_integral_gain(self, lx: ParamVector) -> Any:
        return lx[0] + lx[1] + lx[2] - lx[3] - lx[4]

    def log_bounds(self, ctx: StructureContext, ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = super().log_bounds(ctx, ref)
        flo, fhi = freq_bounds(ctx)
        lo[1:5], hi[1:5] = flo, fhi
        return lo, hi

    def linear_constraints(self) -> list[tuple[np.ndarray, float, float]]:
        # z1 <= z2 and p1 <= p2 remove the swap symmetry, and nothing else: a pole may lie
        # below the zeros (a lag that rolls the loop off before a resonance)
        return [(np.array([0, -1, 1, 0, 0.0]), 0.0, np.inf),
                (np.array([0, 0, 0, -1, 1.0]), 0.0, np.inf)]

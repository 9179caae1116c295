"""The crossover-noise front of a composition: max-crossover designs under a sweep of bounds on
the command noise.

The highest crossover with no noise bound (but every other bound asked) sets the front's top
and its command noise N_top; then the crossover is maximised again with the RMS command from
the sensor noise bounded by each of ``n_points`` levels log-spaced from N_top / ``span`` up to
N_top.  Each point is verified as every tuned design is (margins, the bounds, the noise on the
written controller); a level no design meets is flagged, not raised.  The sensor noise is the
design's (``sensor_noise`` or ``quantisation``), or 1 (per unit RMS of white sensor noise).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any, Callable, Sequence

import numpy as np

from optnano.errors import InfeasibleError, InputError
from optnano.tune.design import DesignBounds
from optnano.tune.result import TuneResult

__all__ = ["FrontPoint", "noise_front", "front_csv", "front_gaps", "gaps_text", "GAP_RATIO"]

#: between two neighbouring feasible points of the front, a fall of the crossover by more
#: than this factor is a gap (no verified design between them: the front is not continuous
#: there); the bounds of neighbouring points differ by span^(1/(n-1)), 1.6-2 by default, and
#: a continuous front's crossover falls by less than that
GAP_RATIO = 3.0


@dataclass(frozen=True)
class FrontPoint:
    """One point of the front (verified figures).

    Attributes
    ----------
    max_command_noise : float or None
        The bound on the RMS command (command units; None: the unbounded top).
    feasible : bool
        Whether a verified design meets it.
    crossover_hz : float
        Verified worst-case lowest crossover, Hz.
    command_noise_rms : float
        Verified RMS command from the sensor noise, command units.
    gm_db, pm_deg, ms_db : float
        Worst verified margins over the plants (GM and PM as distances, >= 0).
    result : TuneResult or None
        The design (None where infeasible).
    """

    max_command_noise: float | None
    feasible: bool
    crossover_hz: float = float("nan")
    command_noise_rms: float = float("nan")
    gm_db: float = float("nan")
    pm_deg: float = float("nan")
    ms_db: float = float("nan")
    result: TuneResult | None = None

    def to_dict(self) -> dict[str, Any]:
        """The CSV row as a JSON-ready dict (NaN as None)."""
        out: dict[str, Any] = {"max_command_noise": self.max_command_noise,
                               "feasible": self.feasible}
        for k in ("crossover_hz", "command_noise_rms", "gm_db", "pm_deg", "ms_db"):
            v = float(getattr(self, k))
            out[k] = v if np.isfinite(v) else None
        return out


def _point(cap: float | None, res: TuneResult, sigma: float) -> FrontPoint:
    fig = res.info.noise.get("design") or {}
    ms = res.margins
    return FrontPoint(cap, True, float(min(m.crossover_hz for m in ms)),
                      float(fig["command_noise_per_unit"]) * sigma,
                      float(min(abs(m.gm_db) for m in ms)), float(min(abs(m.pm_deg) for m in ms)),
                      float(max(m.ms_db for m in ms)), res)


def noise_front(solve: Callable[[DesignBounds], TuneResult], design: DesignBounds,
                n_points: int = 8, span: float = 30.0) -> list[FrontPoint]:
    """The front of crossover against command noise (its gaps: :func:`front_gaps`).

    Parameters
    ----------
    solve : callable
        ``solve(design) -> TuneResult``: one max-crossover tune under ``design`` (the plants,
        structure, margins and loop fixed); raises InfeasibleError when nothing verifies.
    design : DesignBounds
        The other bounds (its ``max_command_noise`` is replaced by each point's).
    n_points : int
        Bounded points below the top (>= 2).
    span : float
        The lowest bound is the top's noise over ``span`` (> 1).

    Returns
    -------
    list of FrontPoint
        The unbounded top first, then the bounded points from the highest bound down.
    """
    if n_points < 2 or not span > 1:
        raise InputError(f"`n_points` must be >= 2 and `span` > 1 (received {n_points}, {span}).")
    sigma = design.noise_rms if design.noise_rms is not None else 1.0
    base = design if design.noise_rms is not None else replace(design, sensor_noise=1.0)
    top = solve(replace(base, max_command_noise=None))
    points = [_point(None, top, sigma)]
    n_top = points[0].command_noise_rms
    for cap in np.geomspace(n_top * 0.999, n_top / span, n_points):
        try:
            res = solve(replace(base, max_command_noise=float(cap)))
        except InfeasibleError:
            points.append(FrontPoint(float(cap), False))
            continue
        points.append(_point(float(cap), res, sigma))
    return _monotone(points, sigma)


def _monotone(points: list[FrontPoint], sigma: float) -> list[FrontPoint]:
    """The front with every point at least as good as the tighter ones after it: a design
    that meets a tighter noise bound meets every looser one, so where the search under a
    looser bound ended lower (or found nothing), the tighter point's design is that bound's
    answer too.  Found by a new user: 173.26 Hz at a bound of 0.0098 and 173.98 Hz at 0.0050."""
    out = list(points)
    best: FrontPoint | None = None
    for i in range(len(out) - 1, -1, -1):
        p = out[i]
        if best is not None and best.result is not None and (
                not p.feasible or best.crossover_hz > p.crossover_hz):
            out[i] = _point(p.max_command_noise, best.result, sigma)
        elif p.feasible:
            best = p
    return out


def front_gaps(points: Sequence[FrontPoint], ratio: float = GAP_RATIO
               ) -> list[tuple[FrontPoint, FrontPoint]]:
    """The gaps of a front: (upper, lower) pairs of neighbouring feasible points (in the
    front's order, infeasible points skipped) whose crossover falls by more than ``ratio``."""
    ok = [p for p in points if p.feasible and np.isfinite(p.crossover_hz)]
    return [(a, b) for a, b in zip(ok, ok[1:]) if a.crossover_hz > ratio * b.crossover_hz]


def gaps_text(points: Sequence[FrontPoint]) -> str:
    """The front's gaps in words (empty when it has none), e.g. "gap: the crossover falls
    from 117 Hz to 4.19 Hz between the noise bounds 0.000157 and 7.96e-05 (no verified
    design between them)"."""
    parts = []
    for a, b in front_gaps(points):
        hi = "none" if a.max_command_noise is None else f"{a.max_command_noise:.3g}"
        lo = "none" if b.max_command_noise is None else f"{b.max_command_noise:.3g}"
        parts.append(f"gap: the crossover falls from {a.crossover_hz:.3g} Hz to "
                     f"{b.crossover_hz:.3g} Hz between the noise bounds {hi} and {lo} "
                     f"(no verified design between them)")
    return "; ".join(parts)


def front_csv(points: Sequence[FrontPoint]) -> str:
    """The front as CSV text (one header row; the top's bound empty)."""
    lines = ["max_command_noise,feasible,crossover_hz,command_noise_rms,gm_db,pm_deg,ms_db"]
    for p in points:
        cap = "" if p.max_command_noise is None else f"{p.max_command_noise:.9g}"
        lines.append(",".join([cap, "1" if p.feasible else "0"] +
                              [f"{v:.9g}" for v in (p.crossover_hz, p.command_noise_rms,
                                                     p.gm_db, p.pm_deg, p.ms_db)]))
    return "\n".join(lines) + "\n"

"""Results that depend on the tuner's own box: parameters on their bounds, unbounded objectives.

The corner frequencies are bounded to the design grid's range and the gains to +-40 nats around
the starting point.  A chosen design with a corner on such a bound is reported (the objective
may improve beyond it); a crossover at the top of a continuous loop's grid means that nothing
in the problem bounds the objective, and no design is returned.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from optnano.errors import UnboundedError
from optnano.tune.candidate import Candidate
from optnano.tune.local import LocalSearch
from optnano.tune.spec import Objective

__all__ = ["at_bounds", "check_bounded", "BOUND_TOL_LOG", "TOP_FRACTION"]

#: a log-parameter this close to its bound (relative 0.2 %) sits on it
BOUND_TOL_LOG = 2e-3
#: a continuous loop's crossover above this fraction of the grid's top is limited by the grid
TOP_FRACTION = 1.0 / 3.0


def at_bounds(local: LocalSearch, cand: Candidate) -> list[dict[str, Any]]:
    """The chosen design's parameters that sit on the tuner's bounds (name, side, value)."""
    st = local.problem.structure
    lx = np.log(np.asarray(cand.x, float))
    out: list[dict[str, Any]] = []
    for i, name in enumerate(st.names):
        for side, b in (("lower", local.lo[i]), ("upper", local.hi[i])):
            if np.isfinite(b) and abs(lx[i] - b) <= BOUND_TOL_LOG:
                entry: dict[str, Any] = {"parameter": name, "bound": side,
                                         "value": float(cand.x[i])}
                if st.given_bound(i):
                    entry["given"] = True  # the user's own bound, not the tuner's range
                out.append(entry)
    return out


def check_bounded(local: LocalSearch, cand: Candidate) -> None:
    """Raise :class:`UnboundedError` when the chosen design is limited by the grid alone.

    A continuous loop whose verified crossover reaches the top of the design grid (a hundred
    times the highest plant feature) meets the margins at any crossover: nothing bounds the
    max-crossover objective (or, through the crossover, the integral gain).
    """
    pb = local.problem
    if pb.loop.digital or local.objective is Objective.MIN_NOISE:
        return
    w_top = float(pb.w[-1])
    wc = 2 * np.pi * min(m.crossover_hz for m in cand.margins)
    if np.isfinite(wc) and wc >= TOP_FRACTION * w_top:
        raise UnboundedError(
            f"the {local.objective.value} objective is unbounded: on a continuous loop without "
            f"delay any crossover meets the margins (the best design crossed over at "
            f"{wc / (2 * np.pi):.4g} Hz, the top of the {w_top / (2 * np.pi):.4g} Hz design "
            "range). What bounds it is a sample time (`ts_s`: the zero-order hold and the "
            "computation delay) or a plant delay (delay_s in the model).")

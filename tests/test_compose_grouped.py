"""The NumPy response of a composition (factors multiplied in groups, one log and one atan2
per group: :mod:`optnano.tune.structures.grouped`) against the blocks' own factor sums
(:func:`~optnano.tune.structures.blocks.block_logpolar`, the form the NLP uses): the same
log-magnitude and the same unwrapped phase (not modulo 2 pi) to rounding, over every block
type, parameters across six decades and frequencies from far below to far above them."""

from __future__ import annotations

import numpy as np
import pytest

from optnano.tune.structures import make_structure
from optnano.tune.structures.blocks import BlockType, block_logpolar
from optnano.tune.structures.grouped import grouped_logpolar

#: log-magnitudes reach ~40 (nats) and phases ~10 rad here: rounding is ~1e-14
TOL = 1e-11


def _factor_sum(blocks, values, w):
    lm, ph = 0.0, 0.0
    for kind, (v, lv) in zip(blocks, values):
        a, p = block_logpolar(kind, w, v, lv)
        lm, ph = lm + a, ph + p
    return lm, ph


@pytest.mark.parametrize("text", [
    "integrator+lead+notch+lowpass", "integrator+lead+lowpass", "lag+peak+lowpass2",
    "lead-lag+notch:2+lowpass2", "integrator:2+lead:2+lowpass", "peak@3.46+lead",
    "integrator+lag+lead-lag+notch+peak+lowpass+lowpass2",
])
def test_grouped_response_equals_the_factor_sum(text: str) -> None:
    st = make_structure(text)
    rng = np.random.default_rng(7)
    S, n = 300, len(st.names)
    x = np.exp(rng.uniform(np.log(1e-1), np.log(1e5), (S, n)))
    for i, name in enumerate(st.names):
        if "zeta" in name:
            x[:, i] = np.exp(rng.uniform(np.log(1e-3), 0.0, S))
    cols = [x[:, j:j + 1] for j in range(n)]
    lcols = [np.log(c) for c in cols]
    w = np.logspace(-3, 6, 4000)[None, :]
    lm, ph = st.logpolar(w, cols, lcols)
    lm0, ph0 = _factor_sum([b.type for b in st.blocks], st._values(cols, lcols), w)
    assert np.max(np.abs(lm - lm0)) < TOL
    assert np.max(np.abs(ph - ph0)) < TOL
    # the direction alone (the global stage's levels): one complex product
    lm2, cr, ci = st.polar(w, cols, lcols)
    assert np.max(np.abs(lm2 - lm0)) < TOL
    assert np.max(np.abs(cr - np.cos(ph0))) < TOL and np.max(np.abs(ci - np.sin(ph0))) < TOL
    # one shape as a vector (how the scan and freqresp call it)
    lm1, ph1 = st.logpolar(w[0], list(x[0]), list(np.log(x[0])))
    assert np.max(np.abs(lm1 - lm0[0])) < TOL and np.max(np.abs(ph1 - ph0[0])) < TOL


def test_notch_with_its_own_pole_frequency() -> None:
    """A notch and a peak whose pole frequency is not the zero's (two second-order factors,
    phase up to +-pi each) and a second-order low-pass in one composition."""
    rng = np.random.default_rng(3)
    S = 400
    f = lambda lo, hi: np.exp(rng.uniform(np.log(lo), np.log(hi), (S, 1)))  # noqa: E731
    blocks = [BlockType.GAIN, BlockType.NOTCH, BlockType.PEAK, BlockType.LOWPASS2,
              BlockType.LEAD_LAG]
    v = [[f(1, 10)], [f(1, 1e5), f(1e-3, 1), f(1, 1e5), f(1e-3, 1)],
         [f(1, 1e5), f(1e-3, 1), f(1, 1e5), f(1e-3, 1)], [f(1, 1e5), f(0.1, 1)],
         [f(1, 1e5), f(1, 1e5)]]
    values = [(vv, [np.log(u) for u in vv]) for vv in v]
    w = np.logspace(-2, 6, 5000)[None, :]
    lm, ph = grouped_logpolar(blocks, values, w)
    lm0, ph0 = _factor_sum(blocks, values, w)
    assert np.max(np.abs(lm - lm0)) < TOL
    assert np.max(np.abs(ph - ph0)) < TOL


@pytest.mark.parametrize("design", [False, True])
def test_levels_from_the_direction_equal_the_unwrapped_phase(monkeypatch: pytest.MonkeyPatch,
                                                             design: bool) -> None:
    """The global stage's exact levels and coarse crossovers of 1500 random shapes, from the
    composition's direction (psi wrapped, one atan2 of -C0 P) and from its unwrapped phase
    (the structure's logpolar, as every other structure): equal to rounding, the same
    shapes refused; margins only and with the engineer's default bounds."""
    from optnano.linsys.loop import LoopSpec
    from optnano.plants import plant_from_dict
    from optnano.tune.design import ENGINEER_DEFAULTS, DesignBounds
    from optnano.tune.grid_climb import in_family
    from optnano.tune.levels import grid_of, levels
    from optnano.tune.setup import build_problem
    from optnano.tune.spec import Constraints
    from optnano.tune.structures import Composition

    import json
    from pathlib import Path

    data = json.loads((Path(__file__).parent / "data" / "tune_reference_compose.json").read_text())
    case = next(c for c in data["cases"] if c["name"] == "3modes-11")  # three modes, 10 kHz
    model = case["model"]
    bounds = (DesignBounds(min_integral_corner=ENGINEER_DEFAULTS.integral_corner,
                           max_lf_sensitivity_db=ENGINEER_DEFAULTS.lf_sensitivity_db)
              if design else None)
    st = make_structure("integrator+lead+notch+lowpass")
    pb = build_problem([plant_from_dict(model)], st, LoopSpec(case["ts_s"], 1.0), ["p"],
                       design=bounds)
    cons = Constraints(case["gm_db"], case["pm_deg"])
    grid = grid_of(pb, pb.w, np.array(pb.p_loop))
    lo, hi = st.log_bounds(pb.ctx, np.ones(len(st.names)))
    free = np.array([i for i in range(len(st.names)) if i not in st.gain_params])
    rng = np.random.default_rng(11)
    shapes = np.ones((1500, len(st.names)))
    shapes[:, free] = np.exp(lo[free] + (hi[free] - lo[free]) * rng.random((1500, free.size)))
    shapes = in_family(pb, shapes, free, lo[free], hi[free])
    t1, w1 = levels(pb, shapes, grid, cons)
    monkeypatch.delattr(Composition, "polar")
    t0, w0 = levels(pb, shapes, grid, cons)
    assert np.array_equal(np.isfinite(t0), np.isfinite(t1))
    ok = np.isfinite(t0)
    assert ok.sum() > 200  # enough shapes with a free level to judge
    assert np.max(np.abs(t1[ok] - t0[ok])) < 1e-9
    assert np.max(np.abs(np.log(w1[ok] / w0[ok]))) < 1e-9

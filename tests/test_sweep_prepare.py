"""The per-point preparation a sweep runs at every point, made cheaper: each fast form is the
slow one's value, bit for bit (the sweep's rows must equal the plain API's, exactly)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from optnano.errors import InputError
from optnano.simulate.hysteresis import bouc_wen_path, settled_h

_V = st.floats(-12.0, 12.0, allow_nan=False)


def _settled_by_numpy(start: float, a: float, b: float, alpha: float, beta: float,
                      gamma: float) -> float:
    """The settling path as Stage.effects built it before: five np.linspace legs."""
    path = np.concatenate([np.linspace(start, b, 200), np.linspace(b, a, 400),
                           np.linspace(a, b, 400), np.linspace(b, a, 400),
                           np.linspace(a, start, 200)])
    return float(bouc_wen_path(path, alpha, beta, gamma)[-1])


@settings(max_examples=300, deadline=None)
@given(_V, _V, _V, st.floats(0.0, 0.6), st.floats(0.0, 0.2), st.floats(-0.1, 0.1))
def test_settled_h_is_the_linspace_path_bit_for_bit(start, a, b, alpha, beta, gamma):
    fast, slow = settled_h(start, a, b, alpha, beta, gamma), _settled_by_numpy(start, a, b,
                                                                                alpha, beta, gamma)
    assert fast == slow or (np.isnan(fast) and np.isnan(slow))  # NaN: the law's own overflow


@pytest.mark.parametrize("start, a, b", [(0.0, 0.0, 0.0), (1.0, 1.0, 1.0), (2.0, -3.0, 2.0),
                                         (5e-324, 0.0, 5e-324), (4.9, 1e-300, 9.9)])
def test_settled_h_on_degenerate_legs(start, a, b):
    """Legs of zero (or denormal) length: numpy's divide-first branch, repeated samples."""
    assert settled_h(start, a, b, 0.36, 0.04, 0.01) == _settled_by_numpy(start, a, b, 0.36,
                                                                         0.04, 0.01)


def test_settled_h_refuses_a_non_finite_path():
    with pytest.raises(InputError, match="finite"):
        settled_h(0.0, float("nan"), 1.0, 0.3, 0.1, 0.05)


# -- the base converted once ------------------------------------------------------------------

def _piezo_doc():
    from pathlib import Path

    import optnano_problems
    from optnano.yaml_reader import read_yaml

    path = Path(optnano_problems.__file__).parent / "piezo_2dof.yaml"
    return read_yaml(path.read_text(), str(path)), str(path)


@pytest.mark.parametrize("params", [
    {"plant.x.m": 1.1, "plant.y.k": 0.95, "stage.hysteresis.alpha": 1.2},
    {"plant.x.m": 0.9, "plant.x.b": 1.4, "plant.x.k": 1.05},
    {"stage.hysteresis.alpha": 0.8},
])
def test_a_point_on_the_converted_base_is_the_point_on_the_base(params):
    """apply_point on the base converted once (the resonance-written axes as m, b, k) writes
    the mapping that apply_point on the base writes at every point."""
    from optnano.sweep.points import apply_point, converted_base
    from optnano.sweep.spec import VarySpec

    doc, where = _piezo_doc()
    before = json.dumps(doc, sort_keys=True)
    vary = {p: VarySpec(uniform=[0.5, 1.5], relative=True) for p in params}
    conv = converted_base(doc, list(params), where)
    assert json.dumps(doc, sort_keys=True) == before  # the base is not changed
    if any(p.startswith("plant.") for p in params):
        assert conv is not doc and "m" in conv["plant"]["x" if "plant.x.m" in params else "y"]
    slow, tops = apply_point(doc, params, vary, where)
    fast, tops2 = apply_point(conv, params, vary, where)
    assert json.dumps(fast, sort_keys=True) == json.dumps(slow, sort_keys=True) and tops == tops2


def test_a_resonance_varied_beside_m_is_not_converted_first():
    """plant.x.first_resonance_hz varied with plant.x.m: the order of the writes matters,
    so the base is left as it is (each point rewrites it, in order, as before)."""
    from optnano.sweep.points import converted_base

    doc, where = _piezo_doc()
    assert converted_base(doc, ["plant.x.first_resonance_hz", "plant.x.m"], where) is doc
    assert converted_base(doc, ["plant.q.m"], where) is doc  # no such axis: each point says so

"""python-control's own margin test cases (control/tests/margin_test.py: the ``tsys`` systems
and Bavafi-Toosi's "tricky systems" with their gains K) through ``optnano tune --check``, the
controller written as a pure gain the two ways users write it.

Independent references: the closed-loop poles of python-control's ``feedback(K P, 1)`` decide
stability; its ``stability_margins`` gives the gain and phase margins where both libraries
define them alike (a stable loop with one crossing of each kind).
"""

from __future__ import annotations

import json
import warnings

import control
import numpy as np
import pytest

s = control.TransferFunction.s

_TSYS = {
    "tf 1/2": control.tf([1, 2], [1, 2, 3]),
    "tf 0/3": control.tf([1], [1, 2, 3, 4]),
    "ss unstable": control.ss([[1.0, 4.0], [3.0, 2.0]], [[1.0], [-4.0]], [[1.0, 0.0]], [[0.0]]),
    "lightly damped": (8.75 * (4 * s**2 + 0.4 * s + 1)) / ((100 * s + 1) * (s**2 + 0.22 * s + 1))
    / (s**2 / 10.0**2 + 2 * 0.04 * s / 10.0 + 1),
    "first order": 1 / (1 + s),
    "lead": 3 * (10 + s) / (2 + s),
    "non-minimum phase": 0.01 * (10 - s) / (2 + s) / (1 + s),
}
_EX21 = 0.002 * (s + 0.02) * (s + 0.05) * (s + 5) * (s + 10) / (
    (s - 0.0005) * (s + 0.0001) * (s + 0.01) * (s + 0.2) * (s + 1) * (s + 100) ** 2)
_ZMORE = {
    "typem1": s / (s + 1), "type0": 1 / (s + 1) ** 3, "type1": (s + 0.1) / s / (s + 1),
    "type2": (s + 0.1) / s**2 / (s + 1), "type3": (s + 0.1) * (s + 0.1) / s**3 / (s + 1),
    "example21": _EX21, "example23": ((s + 0.1) ** 2 + 1) * (s - 0.1) / (((s + 0.1) ** 2 + 4) * (s + 1)),
    "example25a": s / (s**2 + 2 * s + 2) ** 4,
    "example26a": ((s - 0.1) ** 2 + 1) / ((s + 0.1) * ((s - 0.2) ** 2 + 4)),
}
# (system, K) as in margin_test.py: K = 1 for the tsys systems, the listed K for the others
CASES = [(name, 1.0) for name in _TSYS] + [
    ("typem1", 2.0), ("type0", 0.8), ("type0", 2.0), ("type1", 1.0), ("type2", 1.0),
    ("type3", 1.0), ("example21", 1.0), ("example21", 1000.0), ("example21", 5000.0),
    ("example23", 1.0), ("example25a", 1.0), ("example25a", 100.0), ("example26a", 1.0),
]


def _system(name: str):
    return _TSYS.get(name, _ZMORE.get(name))


def _model_doc(sys) -> dict:
    if isinstance(sys, control.StateSpace):
        return {"schema": "optnano.model/1", "kind": "ss",
                "parameters": {k: np.asarray(getattr(sys, k)).tolist() for k in "ABCD"}}
    num, den = (np.asarray(v[0][0], dtype=float) for v in control.tfdata(sys))
    return {"schema": "optnano.model/1", "kind": "tf",
            "parameters": {"num": num.tolist(), "den": den.tolist()}}


def _reference(sys, k: float) -> tuple[bool, tuple]:
    poles = control.feedback(k * sys, 1).poles()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gm, pm, _, wpc, wgc, _ = control.stability_margins(k * sys)
    return bool(np.max(poles.real) < -1e-9), (gm, pm, wpc, wgc)


@pytest.mark.parametrize("name, k", CASES, ids=[f"{n} K={k:g}" for n, k in CASES])
def test_pure_gain_check_agrees_with_python_control(cli, tmp_path, name, k):
    sys = _system(name)
    plant = tmp_path / "plant.json"
    plant.write_text(json.dumps(_model_doc(sys)))
    # the two ways a pure gain is written, alternating over the cases
    form = ({"zeros": [], "poles": [], "gain": k} if CASES.index((name, k)) % 2 == 0
            else {"num": [k], "den": [1.0]})
    gains = tmp_path / "k.json"
    gains.write_text(json.dumps({"schema": "optnano.gains/1", "continuous": form}))
    r = cli("tune", "--check", gains, "--plant", plant, "--json")
    stable, (gm, pm, wpc, wgc) = _reference(sys, k)
    assert r.code == (0 if stable else 3), r
    m = json.loads(r.out)["margins"][0]
    assert m["stable"] is stable
    if not stable:
        assert "unstable" in r.err
        return
    crossings = json.loads(r.out)["margins"][0]
    n_gc, n_pc = len(crossings["gain_crossings_hz"]), len(crossings["phase_crossings_hz"])
    if n_pc == 1 and np.isfinite(gm) and gm > 0:
        assert m["gm_db"] == pytest.approx(20 * np.log10(gm), abs=0.02)
        assert 2 * np.pi * crossings["phase_crossings_hz"][0] == pytest.approx(wpc, rel=2e-3)
    if n_gc == 1 and np.isfinite(pm):
        assert abs(m["pm_deg"]) == pytest.approx(abs(pm), abs=0.05)
        assert 2 * np.pi * crossings["gain_crossings_hz"][0] == pytest.approx(wgc, rel=2e-3)
    if n_gc == 0:
        assert not np.isfinite(pm)

"""Compositions of loop-shaping blocks: parsing, the response, the gains document, import.

The block responses are checked against the blocks' formulas written here with numpy, the
gains document's sections against scipy (``sosfreqz``), and a block list read back is the same
controller."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings, strategies as hs
from scipy import signal

from optnano.errors import InputError
from optnano.plants import plant_from_dict
from optnano.tune import Constraints, tune
from optnano.tune.blocks_io import load_block_list
from optnano.tune.structures import Composition, make_structure
from optnano.tune.structures.compose_spec import ParamState, parse_composition

MBK = {"schema": "optnano.model/1", "kind": "mbk",
       "parameters": {"m": 0.1115, "b": 36.4, "k": 1.19e6}, "delay_s": 0.0,
       "units": {"input": "V", "output": "m"}}


def _optnano(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "optnano_cli.main", *args],
                          capture_output=True, text=True)


def test_parse_repeat_fix_bound_and_tie() -> None:
    blocks = parse_composition("lead-lag+notch:2+lowpass+peak@3.46[zeta_p=0.002..1]")
    assert [b.label for b in blocks] == ["gain1", "lead-lag1", "notch1", "notch2", "lowpass1",
                                         "peak1"]
    peak = blocks[-1]
    assert peak.param("fz_hz").state is ParamState.FIXED and peak.param("fz_hz").value == 3.46
    assert peak.param("fp_hz").state is ParamState.FIXED
    assert (peak.param("zeta_p").lo, peak.param("zeta_p").hi) == (0.002, 1.0)
    assert blocks[2].param("fp_hz").state is ParamState.TIED  # a symmetric notch by default
    comp = Composition(blocks)
    # k, lead-lag fz fp, 2 x notch (fz zeta_z zeta_p), lowpass fp, peak zeta_z zeta_p
    assert len(comp.names) == 1 + 2 + 6 + 1 + 2


@pytest.mark.parametrize("text, words", [
    ("lead+wobble", "block type"),
    ("lead@10", "two corners"),
    ("notch:0", "repeat count"),
    ("peak@-3", "positive"),
    ("lead[fz_hz=5..2]", "below the upper"),
    ("lowpass[zeta=0.5]", "no parameter"),
    ("gain+gain+lead", "at most one gain"),
])
def test_parse_errors_name_the_block(text: str, words: str) -> None:
    with pytest.raises(InputError, match=words):
        parse_composition(text)


def _block_formula(kind: str, s: np.ndarray, v: dict[str, float]) -> np.ndarray:
    """The blocks' responses as documented (Hz, ratios), written out independently."""
    w = {k: 2 * np.pi * x for k, x in v.items() if k.endswith("_hz")}
    if kind == "integrator":
        return (s + w["f_hz"]) / s
    if kind in ("lead", "lag", "lead-lag"):
        return (s / w["fz_hz"] + 1) / (s / w["fp_hz"] + 1)
    if kind in ("notch", "peak"):
        wz, wp = w["fz_hz"], w["fp_hz"]
        return (wp ** 2 / wz ** 2) * (s * s + 2 * v["zeta_z"] * wz * s + wz * wz) / (
            s * s + 2 * v["zeta_p"] * wp * s + wp * wp)
    if kind == "lowpass":
        return 1 / (s / w["fp_hz"] + 1)
    if kind == "lowpass2":
        wp = w["fp_hz"]
        return wp * wp / (s * s + 2 * v["zeta"] * wp * s + wp * wp)
    raise AssertionError(kind)


@settings(max_examples=25, deadline=None)
@given(hs.lists(hs.floats(-1.0, 1.0), min_size=16, max_size=16))
def test_response_and_zeros_poles_equal_the_block_formulas(u: list[float]) -> None:
    comp = make_structure("integrator+lead+lag+notch+peak[fp_hz=free]+lowpass2")
    assert isinstance(comp, Composition)
    x = np.array([10 ** (2 * u[0])] + [
        (2 * np.pi * 100 * 10 ** u[i]) if "zeta" not in n else 10 ** (-abs(u[i]))
        for i, n in enumerate(comp.names[1:], start=1)])
    # keep the orderings the blocks require (lead fz <= fp, lag fp <= fz, notch zz <= zp ...)
    vals = comp.block_values(x)
    for d, b in zip(vals, comp.blocks):
        if b.type.value == "lead" and d["fz_hz"] > d["fp_hz"]:
            d["fz_hz"], d["fp_hz"] = d["fp_hz"], d["fz_hz"]
        if b.type.value == "lag" and d["fp_hz"] > d["fz_hz"]:
            d["fz_hz"], d["fp_hz"] = d["fp_hz"], d["fz_hz"]
    x = comp.x_from_values(vals)
    f = np.geomspace(1.0, 1e4, 50)
    s = 2j * np.pi * f
    expected = vals[0]["k"] * np.prod([_block_formula(b.type.value, s, d)
                                       for b, d in zip(comp.blocks[1:], vals[1:])], axis=0)
    np.testing.assert_allclose(comp.response(2 * np.pi * f, x), expected, rtol=1e-9)
    np.testing.assert_allclose(comp.controller(x).freqresp_w(2 * np.pi * f), expected, rtol=1e-8)


@pytest.fixture(scope="module")
def tuned(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    d = tmp_path_factory.mktemp("compose")
    model = d / "mbk.json"
    model.write_text(json.dumps(MBK))
    out = d / "gains.json"
    r = _optnano("tune", "--plant", str(model), "--structure", "integrator+lead+lowpass",
                 "--gm", "12.9", "--pm", "37.2", "--ts", "2e-4", "-o", str(out))
    assert r.returncode == 0, r.stderr
    return model, json.loads(out.read_text())


def test_gains_document_blocks_are_its_sections(tuned: tuple[Path, dict]) -> None:
    _, doc = tuned
    assert doc["structure"] == "integrator+lead+lowpass"
    assert [b["type"] for b in doc["blocks"]] == ["gain", "integrator", "lead", "lowpass"]
    # the product of the blocks (Tustin at the document's prewarp) is the written controller
    k, fi, lead, lp = doc["blocks"]
    z = [-2 * np.pi * fi["f_hz"], -2 * np.pi * lead["fz_hz"]]
    p = [0.0, -2 * np.pi * lead["fp_hz"], -2 * np.pi * lp["fp_hz"]]
    g = k["k"] * (lead["fp_hz"] / lead["fz_hz"]) * 2 * np.pi * lp["fp_hz"]
    f = np.geomspace(1.0, 2000.0, 200)
    _, h = signal.freqs_zpk(z, p, g, worN=2 * np.pi * f)
    cont = doc["continuous"]
    h_doc = np.polyval(cont["num"], 2j * np.pi * f) / np.polyval(cont["den"], 2j * np.pi * f)
    np.testing.assert_allclose(h_doc, h, rtol=1e-8)
    assert doc["margins"][0]["gm_db"] >= 12.9 - 1e-6 and doc["margins"][0]["pm_deg"] >= 37.2 - 1e-6


def test_block_list_checked_and_refined(tuned: tuple[Path, dict], tmp_path: Path) -> None:
    model, doc = tuned
    blocks = tmp_path / "design.json"
    blocks.write_text(json.dumps(doc["blocks"]))
    # checked as the continuous product, discretised by Tustin at the loop's rate
    r = _optnano("tune", "--check", str(blocks), "--plant", str(model), "--ts", "2e-4", "--json")
    assert r.returncode in (0, 3), r.stderr
    m = json.loads(r.stdout)["margins"][0]
    assert abs(m["crossover_hz"] - doc["margins"][0]["crossover_hz"]) < 0.02 * doc["margins"][0]["crossover_hz"]
    # refined from it: never worse than the design it started from, verified as given
    comp, x = load_block_list(blocks)
    res = tune([plant_from_dict(MBK)], comp, Constraints(12.0, 35.0), ts_s=2e-4, start=x)
    assert res.objective_value >= m["crossover_hz"] * 0.999


def test_block_list_errors_name_the_field(tmp_path: Path) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps([{"type": "lead", "fz_hz": 10, "fp_hz": -3}]))
    with pytest.raises(InputError, match=r"blocks\[0\].*fp_hz.*positive"):
        load_block_list(bad)
    bad.write_text(json.dumps([{"type": "peak", "f": 3}]))
    with pytest.raises(InputError, match="unknown field"):
        load_block_list(bad)
    # found by a new user: reversed bounds, a start outside its own bounds and a misspelt
    # type were taken silently or without the block's place
    lp = {"type": "lowpass", "fp_hz": 1500, "bounds": {"fp_hz": [2000, 1000]}}
    bad.write_text(json.dumps([{"type": "gain"}, lp]))
    with pytest.raises(InputError, match=r"blocks\[1\].*lower bound 2000 must be below"):
        load_block_list(bad)
    bad.write_text(json.dumps([{"type": "gain"}, {**lp, "fp_hz": 900,
                                                   "bounds": {"fp_hz": [1000, 2000]}}]))
    with pytest.raises(InputError, match=r"blocks\[1\].*900 is outside its own bounds"):
        load_block_list(bad)
    bad.write_text(json.dumps([{"type": "gain"}, {**lp, "bounds": {"fp_hz": [1000]}}]))
    with pytest.raises(InputError, match=r"expected \[low, high\]"):
        load_block_list(bad)
    bad.write_text(json.dumps([{"type": "gain"}, {"type": "lowpas"}]))
    with pytest.raises(InputError, match=r"bad.json: blocks\[1\]: unknown block type 'lowpas'"):
        load_block_list(bad)


def test_a_given_bound_is_said_as_the_users(tuned: tuple[Path, dict], tmp_path: Path) -> None:
    """A parameter on a bound the user gave is said as that bound, not as the tuner's (it
    said 'the Nyquist frequency' and '--poles-beyond-nyquist lifts it' for a low-pass bounded
    to 1-2 kHz by the user)."""
    model, _ = tuned
    out = tmp_path / "g.json"
    r = _optnano("tune", "--plant", str(model), "--structure",
                 "integrator+lead+lowpass[fp_hz=100..200]", "--gm", "12.9", "--pm", "37.2",
                 "--ts", "2e-4", "-o", str(out))
    assert r.returncode == 0, r.stderr
    at = json.loads(out.read_text())["solver"]["at_bounds"]
    lp = [b for b in at if b["parameter"] == "lowpass1.fp_hz"]
    assert lp and lp[0].get("given") is True
    line = next(x for x in r.stderr.splitlines() if "lowpass1.fp_hz" in x)
    assert "range you gave it" in line and "Nyquist" not in line


def test_cli_refuses_bad_composition_and_objective(tuned: tuple[Path, dict], tmp_path: Path) -> None:
    model, _ = tuned
    out = tmp_path / "g.json"
    r = _optnano("tune", "--plant", str(model), "--structure", "lead+wobble", "-o", str(out))
    assert r.returncode == 2 and "wobble" in r.stderr and "Traceback" not in r.stderr
    r = _optnano("tune", "--plant", str(model), "--structure", "lead+lowpass",
                 "--objective", "max-rejection@x", "-o", str(out))
    assert r.returncode == 2 and "max-rejection@HZ" in r.stderr
    r = _optnano("tune", "--plant", str(model), "--max-command-noise", "1", "-o", str(out))
    assert r.returncode == 2 and "--sensor-noise" in r.stderr
    assert not out.exists()

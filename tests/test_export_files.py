"""JSON, TOML and CSV coefficient files: content, exact coefficients, JSON == TOML read back."""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import numpy as np
import pytest
import tomllib
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import signal

from optnano.export import (
    ExportFormat,
    coefficient_document,
    dumps_toml,
    gains_from_dict,
    load_gains,
    render,
)

FS_HZ = 10_000.0


def _gains_doc(sos: np.ndarray, **extra) -> dict:
    doc = {
        "schema": "optnano.gains/1", "structure": "lag-lead+notch",
        "parameters": {"k": 3.0e4, "z1": 125.66, "notches": [{"fn_hz": 1315.0, "zeta": 0.02}],
                       "unused": None},
        # the continuous controller the sections are the Tustin discretisation of (export checks)
        "continuous": {"zeros": [[-2 * np.pi * 15, 0.0], [-2 * np.pi * 120, 0.0]],
                       "poles": [[0.0, 0.0], [-2 * np.pi * 700, 0.0], [-2 * np.pi * 2000, 0.0]],
                       "gain": 2.5e4},
        "discrete": {"ts": 1.0 / FS_HZ, "method": "tustin", "sos": np.asarray(sos).tolist()},
        "margins": [
            {"plant": "y0.json", "gm_db": 13.4, "pm_deg": 41.0, "ms_db": 5.1,
             "crossover_hz": 95.5, "stable": True, "gain_crossings_hz": [95.5]},
            {"plant": "y5mm.json", "gm_db": float("inf"), "pm_deg": 37.9, "ms_db": None},
        ],
        "constraints": {"gm_db": 12.9, "pm_deg": 37.2, "ms_db": 6.0},
        "units": {"error": "m", "command": "A"},
        "objective": {"name": "max-crossover", "value": 95.5},
        "solver": {"status": "solved", "time_s": 0.4},
    }
    doc.update(extra)
    return doc


SOS = signal.zpk2sos(*signal.bilinear_zpk([-2 * np.pi * 15, -2 * np.pi * 120],
                                          [0.0, -2 * np.pi * 700, -2 * np.pi * 2000],
                                          2.5e4, FS_HZ))


@pytest.fixture
def gains_file(tmp_path: Path) -> Path:
    p = tmp_path / "gains.json"
    p.write_text(json.dumps(_gains_doc(SOS)), encoding="utf-8")  # inf written as Infinity
    return p


def _export(cli, gains: Path, fmt: str, out: Path, *extra: str) -> str:
    res = cli("export", gains, "--format", fmt, "-o", out, *extra)
    assert res.code == 0, res
    assert res.err == ""
    return out.read_text(encoding="utf-8")


def test_json_and_toml_read_back_equal(cli, gains_file, tmp_path):
    j = json.loads(_export(cli, gains_file, "json", tmp_path / "c.json", "--name", "xy"))
    t = tomllib.loads(_export(cli, gains_file, "toml", tmp_path / "c.toml", "--name", "xy"))
    assert j == t
    # the coefficients come back bit for bit
    np.testing.assert_array_equal(np.array(j["sos"]), SOS)
    assert j["schema"] == "optnano.coefficients/1"
    assert j["name"] == "xy" and j["source"] == "gains.json"
    assert j["ts_s"] == 1e-4 and j["fs_hz"] == 10_000.0 and j["method"] == "tustin"
    assert j["form"] == "transposed-direct-form-II" and j["n_sections"] == SOS.shape[0]
    assert j["units"] == {"error": "m", "command": "A"}
    assert j["constraints"] == {"gm_db": 12.9, "pm_deg": 37.2, "ms_db": 6.0}
    assert j["margins"][0] == {"plant": "y0.json", "gm_db": 13.4, "pm_deg": 41.0,
                               "ms_db": 5.1, "crossover_hz": 95.5, "stable": True}
    # infinite gain margin (no phase crossing): strict JSON, 1e308 as optnano --json writes it;
    # the null Ms is left out (TOML has no null)
    assert j["margins"][1] == {"plant": "y5mm.json", "gm_db": 1e308, "pm_deg": 37.9}
    assert j["parameters"] == {"k": 3.0e4, "z1": 125.66,
                               "notches": [{"fn_hz": 1315.0, "zeta": 0.02}]}


def test_json_output_is_strict_json(cli, gains_file, tmp_path):
    text = _export(cli, gains_file, "json", tmp_path / "c.json")

    def reject(token: str) -> float:
        raise AssertionError(f"non-standard JSON constant {token}")

    json.loads(text, parse_constant=reject)


def test_csv_has_header_rows_and_metadata(cli, gains_file, tmp_path):
    text = _export(cli, gains_file, "csv", tmp_path / "c.csv")
    comments = [ln for ln in text.splitlines() if ln.startswith("#")]
    body = [ln for ln in text.splitlines() if not ln.startswith("#")]
    assert body[0] == "section,b0,b1,b2,a0,a1,a2"
    rows = list(csv.DictReader(io.StringIO("\n".join(body))))
    assert [int(r["section"]) for r in rows] == list(range(SOS.shape[0]))
    got = np.array([[float(r[c]) for c in ("b0", "b1", "b2", "a0", "a1", "a2")] for r in rows])
    np.testing.assert_array_equal(got, SOS)
    joined = "\n".join(comments)
    assert "# ts_s = 0.0001" in joined and "# fs_hz = 10000.0" in joined
    assert "# error_unit = m" in joined and "# command_unit = A" in joined
    # margins as distances from the critical point with their side (signed values in JSON)
    assert ("y0.json: GM 13.4 dB (|L| below 1), PM 41 deg (phase above -180 deg), Ms 5.1 dB, "
            "crossover 95.5 Hz, stable" in joined)
    assert "y5mm.json: GM inf (no phase crossover), PM 37.9 deg" in joined
    assert "GM >= 12.9 dB, PM >= 37.2 deg, Ms <= 6 dB" in joined
    # the comments all come first, so numpy reads the table after them
    data = np.loadtxt(io.StringIO(text), delimiter=",", skiprows=len(comments) + 1, ndmin=2)
    np.testing.assert_array_equal(data[:, 1:], SOS)


def test_format_from_suffix_and_json_summary(cli, gains_file, tmp_path):
    for suffix, first in ((".h", "/*"), (".toml", "# "), (".csv", "# "), (".json", "{")):
        out = tmp_path / f"ctrl{suffix}"
        res = cli("export", gains_file, "-o", out, "--json")
        assert res.code == 0, res
        assert out.read_text().startswith(first)
        summary = json.loads(res.out)
        assert summary["out"] == str(out) and summary["n_sections"] == SOS.shape[0]
        assert summary["ts_s"] == 1e-4


def test_no_margins_and_no_units_use_defaults(tmp_path):
    doc = _gains_doc(SOS)
    for key in ("margins", "units", "constraints", "parameters", "structure"):
        del doc[key]
    g = gains_from_dict(doc, source="hand.json")
    assert g.units == {"error": "m", "command": "V"} and g.margins == ()
    header = render(g, ExportFormat.C)
    assert "Margins: none in the gains document." in header
    assert "optnano_ctrl_step" in header
    assert tomllib.loads(render(g, ExportFormat.TOML)) == json.loads(render(g, ExportFormat.JSON))


def test_load_gains_normalises_a0_within_rounding(tmp_path):
    sos = SOS.copy()
    sos[0] *= 1.0 + 4e-16  # a0 one ulp or so off 1, as a careless normalisation might leave it
    p = tmp_path / "g.json"
    p.write_text(json.dumps(_gains_doc(sos)))
    g = load_gains(p)
    assert np.all(g.sos[:, 3] == 1.0)
    np.testing.assert_allclose(g.sos, SOS, rtol=1e-15, atol=0)


# -- the TOML writer on its own: random JSON-like trees read back equal with tomllib ------------

_keys = st.text(st.characters(codec="utf-8", exclude_categories=("Cs",)), min_size=1, max_size=8)
_floats = st.floats(allow_nan=False, allow_infinity=True)
_scalars = st.one_of(st.booleans(), st.integers(-2**63, 2**63 - 1), _floats,
                     st.text(st.characters(codec="utf-8", exclude_categories=("Cs",)),
                             max_size=12))
_values = st.recursive(
    _scalars,
    lambda inner: st.one_of(st.lists(inner, max_size=4),
                            st.dictionaries(_keys, inner, max_size=4)),
    max_leaves=12)


@settings(max_examples=150, deadline=None)
@given(st.dictionaries(_keys, _values, max_size=6))
def test_toml_writer_round_trips(doc):
    assert tomllib.loads(dumps_toml(doc, header=["a comment\nwith a newline\x00"])) == doc


def test_toml_writer_keeps_inf_and_rejects_none():
    assert tomllib.loads(dumps_toml({"x": math.inf, "y": [-math.inf]})) == {"x": math.inf,
                                                                           "y": [-math.inf]}
    with pytest.raises(ValueError, match="null"):
        dumps_toml({"x": None})


def test_coefficient_document_matches_between_formats_for_every_margin_shape():
    doc = _gains_doc(SOS, margins=[{"plant": "p", "gm_db": None}, {"gm_db": -math.inf}])
    g = gains_from_dict(doc)
    c = coefficient_document(g, "n")
    assert c["margins"] == [{"plant": "p"}, {"plant": "plant 2", "gm_db": -1e308}]
    assert tomllib.loads(dumps_toml(c)) == json.loads(json.dumps(c))

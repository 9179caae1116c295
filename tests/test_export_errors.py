"""Bad input to optnano export: exit 2, a message naming file and field, no output written."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest
from scipy import signal

from optnano.errors import InputError, ModelError
from optnano.export import check_section_stable, section_poles, validate_c_name, validate_sos
from optnano.linsys.sos import count_integrators

GOOD = {
    "schema": "optnano.gains/1", "structure": "pid",
    "discrete": {"ts": 2e-4, "method": "tustin",
                 "sos": signal.butter(4, 300.0, fs=5000.0, output="sos").tolist()},
    "margins": [{"plant": "model.json", "gm_db": 10.0, "pm_deg": 45.0}],
}


def _mutated(path_and_value):
    doc = copy.deepcopy(GOOD)
    for path, value in path_and_value:
        node = doc
        for key in path[:-1]:
            node = node[key]
        if value is _DELETE:
            del node[path[-1]]
        else:
            node[path[-1]] = value
    return doc


_DELETE = object()

BAD_DOCS = {
    "wrong schema": ([(("schema",), "optnano.model/1")], "field schema is 'optnano.model/1'"),
    "no schema": ([(("schema",), _DELETE)], "expected 'optnano.gains/1'"),
    "no discrete": ([(("discrete",), _DELETE)], "has no field discrete"),
    "discrete not object": ([(("discrete",), [1, 2])], "field discrete must be an object"),
    "ts missing": ([(("discrete", "ts"), _DELETE)], "field discrete.ts must be a number"),
    "ts negative": ([(("discrete", "ts"), -1e-4)], "expected a sample time > 0 s"),
    "ts NaN": ([(("discrete", "ts"), float("nan"))], "field discrete.ts must be finite"),
    "sos empty": ([(("discrete", "sos"), [])], "field discrete.sos must be a non-empty list"),
    "sos short row": ([(("discrete", "sos", 1), [1, 0, 0, 1, 0])],
                      "field discrete.sos[1] must be a row of six numbers"),
    "sos string": ([(("discrete", "sos", 0, 2), "0.5")],
                   "field discrete.sos[0][2] must be a number (received '0.5')"),
    "sos bool": ([(("discrete", "sos", 0, 2), True)], "field discrete.sos[0][2] must be a number"),
    "sos inf": ([(("discrete", "sos", 1, 4), float("inf"))],
                "field discrete.sos[1][4] must be finite"),
    "sos nan": ([(("discrete", "sos", 0, 0), float("nan"))],
                "field discrete.sos[0][0] must be finite"),
    "a0 not 1": ([(("discrete", "sos", 1, 3), 2.0)], "field discrete.sos[1]: a0 is 2.0; expected 1"),
    "zero numerator": ([(("discrete", "sos", 0), [0, 0, 0, 1, 0.5, 0])],
                       "field discrete.sos[0]: the numerator b0, b1, b2 is all zeros"),
    "unstable real": ([(("discrete", "sos", 1), [1, 0, 0, 1, -1.7, 0.6])],
                      "the section's poles are 1.2 (|z| = 1.2), 0.5"),
    "unstable complex": ([(("discrete", "sos", 0), [1, 0, 0, 1, -1.0, 1.2])],
                         "|z| = 1.09544511501"),
    "margins not list": ([(("margins",), {"gm_db": 3})], "field margins must be a list"),
    "margin NaN": ([(("margins", 0, "pm_deg"), float("nan"))],
                   "field margins[0].pm_deg must be finite"),
    "margin text": ([(("margins", 0, "gm_db"), "12 dB")], "field margins[0].gm_db must be a number"),
    "stable not bool": ([(("margins", 0, "stable"), "yes")],
                        "field margins[0].stable must be true or false"),
    "units unknown key": ([(("units",), {"input": "V"})], "field units has unknown key(s) input"),
    "parameters NaN": ([(("parameters",), {"k": float("nan")})],
                       "field parameters.k must be finite"),
}


@pytest.mark.parametrize("case", sorted(BAD_DOCS))
def test_bad_gains_document_exit_2_and_nothing_written(cli, tmp_path, case):
    changes, message = BAD_DOCS[case]
    gains = tmp_path / "gains.json"
    gains.write_text(json.dumps(_mutated(changes)), encoding="utf-8")
    new_out = tmp_path / "new.h"
    res = cli("export", gains, "--format", "c", "-o", new_out)
    assert res.code == 2, res
    assert str(gains) in res.err and message in res.err, res.err
    assert "Traceback" not in res.err
    assert not new_out.exists()
    # an existing output is left exactly as it was, and no temporary file is left behind
    old_out = tmp_path / "old.toml"
    old_out.write_bytes(b"previous content\n")
    res = cli("export", gains, "--format", "toml", "-o", old_out)
    assert res.code == 2
    assert old_out.read_bytes() == b"previous content\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["gains.json", "old.toml"]


@pytest.fixture
def good(tmp_path: Path) -> Path:
    p = tmp_path / "gains.json"
    p.write_text(json.dumps(GOOD), encoding="utf-8")
    return p


@pytest.mark.parametrize("name, message", [
    ("1ctrl", "not a valid C identifier"), ("my-ctrl", "not a valid C identifier"),
    ("_ctrl", "not a valid C identifier"), ("ctrl x", "not a valid C identifier"),
    ("int", "is a C keyword"), ("c" * 49, "expected at most 48"), ("", "not a valid C"),
    ("ctrl\u00e9", "not a valid C identifier"),
])
def test_bad_name_exit_2(cli, good, tmp_path, name, message):
    out = tmp_path / "ctrl.h"
    out.write_text("keep me")
    res = cli("export", good, "--format", "c", "--name", name, "-o", out)
    assert res.code == 2 and message in res.err, res
    assert out.read_text() == "keep me"


def test_bad_usage_exit_2(cli, good, tmp_path):
    res = cli("export", good, "--format", "yaml", "-o", tmp_path / "x.yaml")
    assert res.code == 2 and "invalid choice" in res.err
    res = cli("export", good, "--format", "c")
    assert res.code == 2 and "-o/--out" in res.err
    res = cli("export", good, "-o", tmp_path / "ctrl.txt")
    assert res.code == 2 and "cannot tell the format from the suffix '.txt'" in res.err
    res = cli("export", tmp_path / "missing.json", "-o", tmp_path / "c.h")
    assert res.code == 2 and "missing.json: no such file" in res.err
    res = cli("export", good, "-o", tmp_path / "no" / "such" / "folder" / "c.h")
    assert res.code == 2 and "does not exist" in res.err
    res = cli("export", good, "--format", "json", "-o", good)
    assert res.code == 2 and "is the gains document itself" in res.err
    assert json.loads(good.read_text()) == GOOD
    broken = tmp_path / "broken.json"
    broken.write_text("{\"schema\": ")
    res = cli("export", broken, "-o", tmp_path / "c.h")
    assert res.code == 2 and "broken.json: not valid JSON (line 1" in res.err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["broken.json", "gains.json"]


def test_help_has_an_example(cli):
    res = cli("export", "--help")
    assert res.code == 0
    assert "optnano export gains.json --format c" in res.out and "--name" in res.out


# -- the section checks, against closed forms --------------------------------------------------

@pytest.mark.parametrize("row, n_int", [
    ([1, 1, 0, 1, -1.0, 0.0], 1),                   # PI: pole at exactly 1
    ([1, 0, 0, 1, -1.6, 0.6], 1),                   # poles 1 and 0.6
    ([1, 0, 0, 1, -2.0, 1.0], 2),                   # double integrator
    ([1, 0, 0, 1, -0.5, 0.0], 0),
])
def test_integrators_are_accepted(row, n_int):
    assert count_integrators(row) == n_int
    check_section_stable(row)


@pytest.mark.parametrize("row", [
    [1, 0, 0, 1, 1.0, 0.0],                          # pole at -1 (Nyquist alternation)
    [1, 0, 0, 1, 0.0, 1.0],                          # poles +-j, an undamped oscillator
    [1, 0, 0, 1, -2 * np.cos(0.3), 1.0],             # poles on the unit circle at +-0.3 rad
    [1, 0, 0, 1, -(1 + 1.0000001), 1.0000001],       # poles 1 and 1.0000001
    [1, 0, 0, 1, -1.0000001, 0.0],                   # one pole just outside
    [1, 0, 0, 1, -2.1, 1.1],                         # poles 1 and 1.1
])
def test_unstable_sections_rejected(row):
    with pytest.raises(ModelError, match="strictly inside the unit circle"):
        check_section_stable(row, "discrete.sos[0]", "g.json")


def test_stability_check_agrees_with_roots_on_random_sections():
    """The Jury triangle (exact on coefficients) against numpy's roots, away from the edge."""
    rng = np.random.default_rng(11)
    rows = np.c_[np.ones((4000, 3)), np.ones(4000), rng.uniform(-2.5, 2.5, (4000, 2))]
    for row in rows:
        radius = np.max(np.abs(section_poles(row)), initial=0.0)
        if abs(radius - 1.0) < 1e-9:
            continue
        if radius < 1.0:
            check_section_stable(row)
        else:
            with pytest.raises(ModelError):
                check_section_stable(row)


def test_validate_sos_and_name_directly():
    sos = validate_sos([[1, 2, 1, 1, -0.5, 0.25]])
    assert sos.shape == (1, 6) and sos.dtype == float
    np.testing.assert_allclose(np.abs(section_poles(sos[0])), [0.5, 0.5], rtol=1e-14)
    assert validate_c_name("x_axis_2") == "x_axis_2"
    with pytest.raises(InputError):
        validate_c_name("x-axis")

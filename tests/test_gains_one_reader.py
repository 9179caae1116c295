"""One gains reader: a malformed gains file is the same clean exit 2 in tune --check and export."""

from __future__ import annotations

import json

import pytest

from optnano.plants import MBK
from optnano.plants.document import save_model

GOOD = {"schema": "optnano.gains/1", "continuous": {"num": [2.0], "den": [1.0]},
        "discrete": {"ts": 1e-4, "method": "tustin", "sos": [[2.0, 0.0, 0.0, 1.0, 0.0, 0.0]]}}


@pytest.mark.parametrize("edit, message", [
    (lambda d: d["discrete"].update(sos=[[2.0, 0.0, 0.0, 1.0, 0.0]]),
     "field discrete.sos[0] must be a row of six numbers"),
    (lambda d: d["discrete"].update(sos=[[2.0, 0.0, "x", 1.0, 0.0, 0.0]]),
     "field discrete.sos[0][2] must be a number"),
    (lambda d: d["discrete"].update(sos=[]), "field discrete.sos must be a non-empty list"),
    (lambda d: d["discrete"].update(ts=-1.0), "discrete.ts"),
])
def test_a_malformed_gains_file_is_exit_2_in_check_and_export(cli, tmp_path, edit, message):
    save_model(MBK(m=0.0243, b=5.36, k=1.18e5), tmp_path / "p.json")
    doc = json.loads(json.dumps(GOOD))
    edit(doc)
    gains = tmp_path / "g.json"
    gains.write_text(json.dumps(doc))
    check = cli("tune", "--check", gains, "--plant", tmp_path / "p.json")
    export = cli("export", gains, "--format", "c", "-o", tmp_path / "c.h")
    for r in (check, export):
        assert r.code == 2 and message in r.err and "Traceback" not in r.err, r
    assert not (tmp_path / "c.h").exists()


def test_the_good_pure_gain_file_checks_and_exports(cli, tmp_path):
    save_model(MBK(m=0.0243, b=5.36, k=1.18e5), tmp_path / "p.json")
    gains = tmp_path / "g.json"
    gains.write_text(json.dumps(GOOD))
    assert cli("tune", "--check", gains, "--plant", tmp_path / "p.json").code == 0
    r = cli("export", gains, "--format", "c", "-o", tmp_path / "c.h")
    assert r.code == 0 and "sections equal the continuous controller" in (tmp_path / "c.h").read_text()

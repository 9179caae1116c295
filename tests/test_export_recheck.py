"""Export re-verifies a gains document that may have been edited by hand, or says it did not."""

from __future__ import annotations

import json
import warnings

import control
import numpy as np
import pytest

from optnano.gains import controller_dict, discrete_dict
from optnano.linsys.controller import Controller
from optnano.linsys.discretise import discretise
from optnano.linsys.loop import LoopSpec
from optnano.linsys.verify import verify_controller
from optnano.plants import MBK
from optnano.plants.document import save_model

TS = 1e-4
PLANT = MBK(m=0.0243, b=5.36, k=1.18e5)


def _controller() -> Controller:
    # an integrator with a lead: k (s + z) / (s (s + p)), crossover near 100 Hz
    return Controller(zeros=np.array([-2 * np.pi * 30.0 + 0j]),
                      poles=np.array([0j, -2 * np.pi * 2000.0 + 0j]), gain=3.0e7)


@pytest.fixture
def gains_files(tmp_path):
    """A gains document as the tuner writes it (margins verified on model.json), and the plant."""
    save_model(PLANT, tmp_path / "model.json")
    ctrl = _controller()
    dc = discretise(ctrl, TS, "tustin", prewarp_rad_s=2 * np.pi * 100.0)
    (m,) = verify_controller(ctrl, [PLANT], ["model.json"], LoopSpec(TS, 1.0), discrete=dc)
    doc = {"schema": "optnano.gains/1", "structure": "lag-lead", "parameters": {},
           "continuous": controller_dict(ctrl), "discrete": discrete_dict(dc),
           "margins": [{"plant": "model.json", "gm_db": m.gm_db, "pm_deg": m.pm_deg,
                        "ms_db": m.ms_db, "crossover_hz": m.crossover_hz, "stable": m.stable}],
           "constraints": {"gm_db": 6.0, "pm_deg": 30.0}, "loop": {"compute_delay_samples": 1.0}}
    path = tmp_path / "gains.json"
    path.write_text(json.dumps(doc, indent=2))
    return path, doc, m


def _export(cli, path, out):
    r = cli("export", path, "--format", "c", "-o", out)
    assert r.code == 0, r
    return r, out.read_text()


def test_an_unedited_document_is_reverified(cli, gains_files, tmp_path):
    path, _, m = gains_files
    r, header = _export(cli, path, tmp_path / "c.h")
    assert "Checked at export: the sections equal the continuous controller" in header
    assert "Margins re-verified at export on the plant models" in header
    assert f"model.json: GM {m.gm_db:.3g} dB" in header and "NOT re-checked" not in header
    assert "WARNING" not in header and "WARNING" not in r.err
    # independent reference for the re-verified margin: python-control on the sampled loop
    P = control.c2d(control.tf([1.0], [PLANT.m, PLANT.b, PLANT.k]), TS, "zoh")
    dc = discretise(_controller(), TS, "tustin", prewarp_rad_s=2 * np.pi * 100.0)
    C = control.tf(np.poly(dc.zeros) * dc.gain, np.poly(dc.poles), TS)
    z = control.tf([1.0], [1.0, 0.0], TS)  # one sample of computation delay
    with warnings.catch_warnings():  # python-control falls back to its frd method here
        warnings.simplefilter("ignore", UserWarning)
        gm, _, _, _ = control.margin(P * C * z)
    assert 20 * np.log10(gm) == pytest.approx(m.gm_db, abs=0.05)


def test_edited_sections_are_flagged(cli, gains_files, tmp_path):
    path, doc, _ = gains_files
    doc["discrete"]["sos"][0][0] *= 1.5  # a hand edit of one coefficient
    path.write_text(json.dumps(doc))
    r, header = _export(cli, path, tmp_path / "c.h")
    assert "sections DIFFER from the continuous controller" in header
    assert "WARNING" in r.err and "DIFFER" in r.err


def test_edited_margins_that_do_not_hold_are_flagged(cli, gains_files, tmp_path):
    path, doc, m = gains_files
    doc["margins"][0]["gm_db"] = m.gm_db + 10.0  # claims more than the controller has
    path.write_text(json.dumps(doc))
    r, header = _export(cli, path, tmp_path / "c.h")
    assert "recorded margins on model.json do not hold" in header
    assert f"re-verified {m.gm_db:.4g} dB" in header and "do not hold" in r.err


def test_margins_without_a_plant_are_stated_as_not_checked(cli, gains_files, tmp_path):
    path, doc, _ = gains_files
    (tmp_path / "model.json").unlink()
    r, header = _export(cli, path, tmp_path / "c.h")
    assert "NOT re-checked at export" in header and "model.json: GM" in header
    for fmt, name in (("csv", "c.csv"), ("toml", "c.toml")):
        r = cli("export", path, "--format", fmt, "-o", tmp_path / name)
        assert r.code == 0 and "NOT re-checked" in (tmp_path / name).read_text()
    r = cli("export", path, "--format", "json", "-o", tmp_path / "c.json")
    checked = json.loads((tmp_path / "c.json").read_text())["checked"]
    assert checked["margins_not_checked"] == ["model.json"] and checked["sections_match"]

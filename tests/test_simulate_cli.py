"""``optnano simulate``: outputs, summary, and every bad input (exit 2 / 3, no CSV written)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy import signal

from optnano.plants import save_model
from optnano.plants.mbk import mbk_from_resonance

TS = 1e-4
AXIS = mbk_from_resonance(350.0, 0.05, 8.4848e-6)


def _gains(path, ts=TS, gain=1.0):
    w = 2 * np.pi
    z, p = [-w * 8.0, -w * 60.0], [0.0, -w * 40.0, -w * 90.0]
    s = 1j * w * 5.0
    k = gain / abs(np.prod(s - np.array(z)) / np.prod(s - np.array(p)) * AXIS.freqresp(5.0))
    sos = signal.zpk2sos(*signal.bilinear_zpk(z, p, k, 1.0 / ts))
    path.write_text(json.dumps({"schema": "optnano.gains/1", "structure": "lag-lead", "parameters": {},
                                "discrete": {"ts": ts, "method": "tustin", "sos": sos.tolist()},
                                "loop": {"ts": ts, "compute_delay_samples": 1.0}}))
    return path


@pytest.fixture
def files(tmp_path, cli):
    model = tmp_path / "axis.json"
    save_model(AXIS, model)
    coupled = tmp_path / "plant.json"
    assert cli("plant", "piezo_2dof", "--coupled", "-o", coupled).code == 0
    poly = tmp_path / "poly.csv"
    assert cli("trajectory", "poly", "--order", "7", "--amplitude", "2e-6", "--move-time", "0.02",
               "--ts", str(TS), "-o", poly).code == 0
    circle = tmp_path / "circle.csv"
    assert cli("trajectory", "circle", "--radius", "1e-6", "--frequency", "20", "--revolutions", "1",
               "--ts", str(TS), "-o", circle).code == 0
    return {"model": model, "coupled": coupled, "poly": poly, "circle": circle,
            "gains": _gains(tmp_path / "g.json"), "dir": tmp_path}


def test_simulate_writes_the_contract_columns_and_summary(files, cli):
    out = files["dir"] / "sim.csv"
    r = cli("simulate", "--plant", files["coupled"], "--controller", files["gains"], "--trajectory",
            files["circle"], "--json", "-o", out)
    assert r.code == 0, r
    header = out.read_text().splitlines()[0].split(",")
    assert header == ["t", "r_x", "y_x", "u_x", "e_x", "r_y", "y_y", "u_y", "e_y"]
    m = json.loads(r.out)
    assert m["schema"] == "optnano.sim/1" and set(m["axes"]) == {"x", "y"}
    for key in ("rms_error_m", "max_error_m", "steady_error_m", "max_abs_command", "saturated_samples"):
        assert key in m["axes"]["x"]
    assert {"max_error_m", "rms_error_m"} <= set(m["contour"])
    assert set(m["controller_time_us"]) == {"median", "p99", "max"}
    assert m["samples"] == len(out.read_text().splitlines()) - 1 and m["time_s"] > 0
    assert m["ellipse"]["reference_radius_m"] == pytest.approx(1e-6, rel=1e-9)
    # the non-ideal stage adds the measured column; the seed fixes the noise
    a, b = files["dir"] / "a.csv", files["dir"] / "b.csv"
    for p in (a, b):
        assert cli("simulate", "--plant", "piezo_2dof", "--controller", "open-loop", "--trajectory",
                   files["poly"], "--seed", "4", "-o", p).code == 0
    assert "ym_x" in a.read_text().splitlines()[0]
    assert a.read_text() == b.read_text()


def test_trajectory_off_the_controller_grid(files, cli):
    slow = files["dir"] / "slow.csv"
    assert cli("trajectory", "poly", "--order", "7", "--amplitude", "2e-6", "--move-time", "0.02",
               "--ts", "2e-4", "-o", slow).code == 0
    out = files["dir"] / "sim.csv"
    r = cli("simulate", "--plant", files["model"], "--controller", files["gains"], "--trajectory", slow,
            "-o", out)
    assert r.code == 2 and "--ts 0.0001" in r.err and not out.exists()


def test_mismatched_axes_and_sample_times(files, cli):
    out = files["dir"] / "sim.csv"
    r = cli("simulate", "--plant", files["coupled"], "--controller", f"z={files['gains']}",
            "--trajectory", files["poly"], "-o", out)
    assert r.code == 2 and "'z'" in r.err
    other = _gains(files["dir"] / "g2.json", ts=2e-4)
    r = cli("simulate", "--plant", files["coupled"], "--controller", f"x={files['gains']}",
            "--controller", f"y={other}", "--trajectory", files["poly"], "-o", out)
    assert r.code == 2 and "different sample times" in r.err
    r = cli("simulate", "--plant", files["model"], "--controller", other, "--trajectory",
            files["poly"], "-o", out)
    assert r.code == 2 and "--ts 0.0002" in r.err
    assert not out.exists()


def test_unstable_loop_is_exit_3_and_leaves_the_old_csv(files, cli):
    out = files["dir"] / "sim.csv"
    out.write_text("old\n")
    hot = _gains(files["dir"] / "hot.json", gain=300.0)
    r = cli("simulate", "--plant", files["model"], "--controller", hot, "--trajectory", files["poly"],
            "-o", out)
    assert r.code == 3 and "unstable" in r.err and "Traceback" not in r.err
    assert out.read_text() == "old\n"


def test_nan_in_files(files, cli):
    bad = files["dir"] / "nan.csv"
    lines = files["poly"].read_text().splitlines()
    cells = lines[5].split(",")
    cells[1] = "nan"
    lines[5] = ",".join(cells)
    bad.write_text("\n".join(lines) + "\n")
    out = files["dir"] / "sim.csv"
    r = cli("simulate", "--plant", files["model"], "--controller", files["gains"], "--trajectory", bad,
            "-o", out)
    assert r.code == 2 and "row 6" in r.err and "column x" in r.err
    doc = json.loads(files["gains"].read_text())
    doc["discrete"]["sos"][0][1] = float("nan")
    g = files["dir"] / "nan.json"
    g.write_text(json.dumps(doc).replace("NaN", "NaN"))
    r = cli("simulate", "--plant", files["model"], "--controller", g, "--trajectory", files["poly"],
            "-o", out)
    assert r.code == 2 and "nan.json" in r.err
    r = cli("simulate", "--plant", files["dir"] / "missing.json", "--controller", "open-loop",
            "--trajectory", files["poly"], "-o", out)
    assert r.code == 2
    assert not out.exists()

"""The C99 header: compiles warning-free, reproduces scipy's sosfilt, resets, names don't clash."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
from scipy import signal

GCC = shutil.which("gcc")
pytestmark = pytest.mark.skipif(GCC is None, reason="gcc is not installed")

CFLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]
#: stricter still, to keep the header clean in other people's builds
EXTRA = ["-Wshadow", "-Wconversion", "-Wdouble-promotion", "-Wstrict-prototypes",
         "-Wmissing-prototypes", "-Wcast-qual", "-Wundef", "-Wfloat-equal"]
FS_HZ = 5000.0
N_SAMPLES = 4000
REL_TOL = 1e-9


def _lag_lead_zpk(fs_hz: float, method: str):
    """K (s+z1)(s+z2) / (s (s+p1)(s+p2)), the XY seed's eq. (6) form, discretised at fs_hz."""
    w = 2 * np.pi
    z, p, k = [-w * 20.0, -w * 150.0], [0.0, -w * 900.0, -w * 2500.0], 3.0e4
    if method == "tustin":
        return signal.bilinear_zpk(z, p, k, fs_hz)
    # ZOH on the state space; zeros as the finite generalised eigenvalues of the system pencil
    # (not via a polynomial, whose leading numerator coefficient is a rounding residue)
    a, b, c, d = signal.zpk2ss(z, p, k)
    ad, bd, cd, dd, _ = signal.cont2discrete((a, b, c, d), 1.0 / fs_hz, method="zoh")
    n = ad.shape[0]
    pencil = np.block([[ad, bd], [cd, dd]])
    mass = np.block([[np.eye(n), np.zeros((n, 1))], [np.zeros((1, n + 1))]])
    ev = scipy.linalg.eigvals(pencil, mass)
    zd = ev[np.isfinite(ev)]
    pd = np.linalg.eigvals(ad)
    z0 = -0.5 + 0.0j  # any point that is neither a pole nor a zero fixes the gain
    h0 = (cd @ np.linalg.solve(z0 * np.eye(n) - ad, bd) + dd).item()
    kd = (h0 * np.prod(z0 - pd) / np.prod(z0 - zd)).real
    return zd, pd, kd


def _sos_cases() -> dict[str, np.ndarray]:
    fs = FS_HZ
    lag_lead = signal.zpk2sos(*_lag_lead_zpk(fs, "tustin"))
    lag_lead_zoh = signal.zpk2sos(*_lag_lead_zpk(fs, "zoh"))
    # a PI controller kp + ki/s by Tustin: one first-order section with its pole at z = 1
    kp, ki, ts = 2.0, 300.0, 1.0 / fs
    pi = np.array([[kp + ki * ts / 2, -kp + ki * ts / 2, 0.0, 1.0, -1.0, 0.0]])
    # lag-lead with a notch at a lightly damped mode (1.3 kHz), from zeros/poles/gain
    wn, w = 2 * np.pi * 1300.0, 2 * np.pi
    notch_z = np.roots([1, 2 * 0.02 * wn, wn**2])
    notch_p = np.roots([1, 2 * 0.5 * wn, wn**2])
    z = np.r_[-w * 20.0, -w * 150.0, notch_z]
    p = np.r_[0.0, -w * 900.0, -w * 2500.0, notch_p]
    lag_lead_notch = signal.zpk2sos(*signal.bilinear_zpk(z, p, 3.0e4, fs))
    return {
        "butter2_1section": signal.butter(2, 400.0, fs=fs, output="sos"),
        "ellip6_3sections": signal.ellip(6, 0.5, 60.0, 900.0, fs=fs, output="sos"),
        "lag_lead_tustin_integrator": lag_lead,
        "lag_lead_zoh_integrator": lag_lead_zoh,
        "pi_1section_integrator": pi,
        "lag_lead_notch_3sections": lag_lead_notch,
    }


CASES = _sos_cases()


def _write_gains(path: Path, sos: np.ndarray, ts: float = 1.0 / FS_HZ, **extra) -> Path:
    doc = {"schema": "optnano.gains/1", "structure": "lag-lead",
           "discrete": {"ts": ts, "method": "tustin", "sos": np.asarray(sos).tolist()},
           "margins": [{"plant": "model.json", "gm_db": 13.1, "pm_deg": 40.2, "ms_db": 5.3,
                        "crossover_hz": 118.0}],
           "constraints": {"gm_db": 12.9, "pm_deg": 37.2}, **extra}
    path.write_text(json.dumps(doc), encoding="utf-8")
    return path


def _signal(n: int, seed: int = 3) -> np.ndarray:
    """Steps, a sine and noise: zero mean overall so that an integrator stays bounded."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / FS_HZ
    steps = np.repeat(rng.choice([-1.0, 0.0, 1.0], size=n // 200 + 1), 200)[:n]
    return 1e-6 * (steps + 0.5 * np.sin(2 * np.pi * 37.0 * t) + 0.1 * rng.standard_normal(n))


_MAIN = """\
#include <stdio.h>
#include <string.h>
{includes}

#define MAX_N 20000
static double x[MAX_N];

int main(void)
{{
    int n = 0, i;
{states}
    while (n < MAX_N && scanf("%lf", &x[n]) == 1) {{
        ++n;
    }}
{runs}
    return 0;
}}
"""

_RUN = """\
    memset(&s_{name}, 0x55, sizeof s_{name});   /* garbage: reset must clear it */
    {name}_reset(&s_{name});
    for (i = 0; i < n; ++i) {{
        printf("%.17g\\n", {name}_step(&s_{name}, x[i]));
    }}
    {name}_reset(&s_{name});
    for (i = 0; i < n; ++i) {{
        printf("%.17g\\n", {name}_step(&s_{name}, x[i]));
    }}
"""


def _build(tmp: Path, headers: dict[str, Path], extra_flags: list[str] = ()) -> Path:
    """Compile a test main that includes each header (twice) and runs each controller."""
    includes = "\n".join(f'#include "{h.name}"\n#include "{h.name}"' for h in headers.values())
    states = "\n".join(f"    {n}_state s_{n};" for n in headers)
    runs = "\n".join(_RUN.format(name=n) for n in headers)
    main = tmp / "main.c"
    main.write_text(_MAIN.format(includes=includes, states=states, runs=runs), encoding="utf-8")
    exe = tmp / "main"
    proc = subprocess.run([GCC, *CFLAGS, *extra_flags, "-O2", "-I", str(tmp), str(main), "-o",
                           str(exe)], capture_output=True, text=True, timeout=60, check=False)
    assert proc.returncode == 0, proc.stderr
    return exe


def _run(exe: Path, x: np.ndarray, n_outputs: int) -> np.ndarray:
    text = "\n".join(format(v, ".17g") for v in x) + "\n"
    proc = subprocess.run([str(exe)], input=text, capture_output=True, text=True, timeout=60, check=False)
    assert proc.returncode == 0, proc.stderr
    y = np.array([float(v) for v in proc.stdout.split()])
    assert y.size == n_outputs * 2 * x.size
    return y.reshape(n_outputs, 2, x.size)


def _export(cli, tmp: Path, sos: np.ndarray, name: str) -> Path:
    gains = _write_gains(tmp / f"{name}_gains.json", sos)
    out = tmp / f"{name}.h"
    res = cli("export", gains, "--format", "c", "--name", name, "-o", out)
    assert res.code == 0, res
    return out


def _rel_err(y: np.ndarray, ref: np.ndarray) -> float:
    return float(np.max(np.abs(y - ref)) / np.max(np.abs(ref)))


@pytest.mark.parametrize("case", sorted(CASES))
def test_header_reproduces_sosfilt(cli, tmp_path, case):
    sos = CASES[case]
    header = _export(cli, tmp_path, sos, "ctrl")
    exe = _build(tmp_path, {"ctrl": header}, EXTRA)
    x = _signal(N_SAMPLES)
    y = _run(exe, x, 1)[0]
    ref = signal.sosfilt(sos, x)
    assert np.max(np.abs(ref)) > 0
    assert _rel_err(y[0], ref) <= REL_TOL
    # reset from garbage and from a used state give the same run, bit for bit
    np.testing.assert_array_equal(y[0], y[1])


def test_integrator_is_really_integrating(cli, tmp_path):
    """A constant error drives the lag-lead's output up linearly (the pole at z = 1 survived)."""
    sos = CASES["lag_lead_tustin_integrator"]
    exe = _build(tmp_path, {"ctrl": _export(cli, tmp_path, sos, "ctrl")})
    x = np.full(3000, 1e-6)
    y = _run(exe, x, 1)[0, 0]
    _, p, _ = _lag_lead_zpk(FS_HZ, "tustin")
    assert np.sum(np.isclose(p, 1.0, atol=1e-12)) == 1
    slope = np.diff(y[-500:]) * FS_HZ  # d(command)/dt per 1e-6 of error, after the transient
    # the integral gain of K (s+z1)(s+z2) / (s (s+p1)(s+p2)) is K z1 z2 / (p1 p2)
    w = 2 * np.pi
    ki = 3.0e4 * (w * 20.0) * (w * 150.0) / ((w * 900.0) * (w * 2500.0))
    np.testing.assert_allclose(slope, ki * 1e-6, rtol=1e-6)
    assert _rel_err(y, signal.sosfilt(sos, x)) <= REL_TOL


def test_two_names_in_one_translation_unit(cli, tmp_path):
    a, b = CASES["ellip6_3sections"], CASES["lag_lead_tustin_integrator"]
    headers = {"xaxis": _export(cli, tmp_path, a, "xaxis"),
               "yaxis": _export(cli, tmp_path, b, "yaxis")}
    exe = _build(tmp_path, headers, EXTRA)
    x = _signal(2000, seed=7)
    y = _run(exe, x, 2)
    assert _rel_err(y[0, 0], signal.sosfilt(a, x)) <= REL_TOL
    assert _rel_err(y[1, 0], signal.sosfilt(b, x)) <= REL_TOL


def test_header_is_self_contained(cli, tmp_path):
    """No #include, no allocation, no external symbol: the object file needs nothing."""
    header = _export(cli, tmp_path, CASES["lag_lead_notch_3sections"], "ctrl")
    text = header.read_text(encoding="utf-8")
    assert "#include" not in text
    assert not re.search(r"\b(malloc|calloc|free|printf|memset)\b", text)
    unit = tmp_path / "unit.c"
    unit.write_text('#include "ctrl.h"\n'
                    "double run(ctrl_state *s, double e);\n"
                    "double run(ctrl_state *s, double e) { ctrl_reset(s); return ctrl_step(s, e); }\n",
                    encoding="utf-8")
    obj = tmp_path / "unit.o"
    proc = subprocess.run([GCC, *CFLAGS, *EXTRA, "-O0", "-c", str(unit), "-o", str(obj)],
                          capture_output=True, text=True, timeout=60, check=False)
    assert proc.returncode == 0, proc.stderr
    nm = shutil.which("nm")
    if nm:
        undefined = subprocess.run([nm, "-u", str(obj)], capture_output=True, text=True, check=False).stdout
        assert undefined.strip() == ""


def test_header_documents_and_round_trips_coefficients(cli, tmp_path):
    sos = CASES["lag_lead_notch_3sections"]
    text = _export(cli, tmp_path, sos, "ctrl").read_text(encoding="utf-8")
    assert "#ifndef ctrl_H_INCLUDED" in text and "#endif" in text
    assert "#define ctrl_TS_S 0.00020000000000000001" in text  # %.17g of 1/5000
    assert "#define ctrl_N_SECTIONS 3" in text
    assert "Sample time: 0.0002 s (5000 Hz)" in text
    assert "in m;" in text and "in V." in text
    assert ("model.json: GM 13.1 dB (|L| below 1), PM 40.2 deg (phase above -180 deg), Ms 5.3 dB, "
            "crossover 118 Hz" in text)
    # every coefficient printed reads back to the same double
    block = text.split("static const double c[ctrl_N_SECTIONS][5] = {", 1)[1].split("};", 1)[0]
    rows = [[float(v) for v in r.split(",")] for r in re.findall(r"\{([^{}]*)\}", block)]
    np.testing.assert_array_equal(np.array(rows), sos[:, [0, 1, 2, 4, 5]])


def test_hostile_plant_names_cannot_break_the_comment(cli, tmp_path):
    sos = CASES["butter2_1section"]
    gains = _write_gains(tmp_path / "g.json", sos, margins=[
        {"plant": "evil */ int x; /* ??/\n\\", "gm_db": 10.0}])
    gains_doc = json.loads(gains.read_text())
    gains_doc["units"] = {"error": "um */", "command": "V??="}
    gains.write_text(json.dumps(gains_doc))
    out = tmp_path / "evil.h"
    assert cli("export", gains, "--format", "c", "--name", "evil", "-o", out).code == 0
    exe = _build(tmp_path, {"evil": out}, ["-Wtrigraphs", "-Wcomment"])
    x = _signal(500)
    assert _rel_err(_run(exe, x, 1)[0, 0], signal.sosfilt(sos, x)) <= REL_TOL

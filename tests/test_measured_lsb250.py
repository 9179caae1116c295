"""The third measured system: KU Leuven's LSB250 lab linear-guide stage (meco-group/lc_toolbox
``3cfaa69``, ``Examples/Standalone/LAB_LSB250/exp1.mat``, ``exp2.mat``; LGPL-3.0), from the raw
dSPACE records to a controller checked on the measured FRF.

The records are not in this repository (see ``tests/data/measured/lsb250/SOURCE.md``): the
tests run where they are found (``OPTNANO_LSB250`` = a folder holding them,
``tests/data/measured/lsb250/`` or ``../shared/measured/lsb250/`` beside the checkout) and skip
with that reason elsewhere.  Every reference here shares no optnano code: the records read by
scipy's ``loadmat`` directly, the period found from the input's own periodicity, a per-period
DFT in numpy, ``scipy.signal.csd``/``welch``, another realisation of the experiment, and
python-control's ``frd`` + ``stability_margins``.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
import scipy.io as sio
import scipy.signal as ss

from optnano.frf import read_frf

ROOT = Path(__file__).resolve().parent.parent
FS = 1000.0  # the dSPACE model's fixed step (1 ms); the logged time stamps jitter around it
FILES = ("exp1.mat", "exp2.mat")


def _data_dir() -> Path | None:
    env = os.environ.get("OPTNANO_LSB250")
    for d in ([Path(env)] if env else []) + [ROOT / "tests" / "data" / "measured" / "lsb250",
                                             ROOT.parent / "shared" / "measured" / "lsb250"]:
        if all((d / f).is_file() for f in FILES):
            return d
    return None


DATA = _data_dir()
pytestmark = pytest.mark.skipif(
    DATA is None, reason="the LSB250 records (meco-group/lc_toolbox 3cfaa69, LGPL-3.0) are not "
    "in this repository: see tests/data/measured/lsb250/SOURCE.md")


def _raw(name: str) -> dict[str, np.ndarray]:
    """The signals of a ControlDesk record by label, read by scipy alone."""
    stem = name.removesuffix(".mat")
    rec = sio.loadmat(DATA / name, squeeze_me=True, struct_as_record=False)[stem]  # type: ignore[operator]
    return {y.Name: np.asarray(y.Data, dtype=float) for y in rec.Y} | {"t": rec.X.Data}


def _period(u: np.ndarray) -> int:
    """The input's period: the lag (4900..5100) with the smallest u[n + L] - u[n]."""
    lags = np.arange(4900, 5101)
    return int(lags[np.argmin([np.mean((u[L:] - u[:-L]) ** 2) for L in lags])])


def _dft_reference(name: str, output: str = "enc1 (mm)") -> tuple[np.ndarray, np.ndarray,
                                                                 np.ndarray, np.ndarray]:
    """Lines, H = mean(Y) / mean(U) per period, std of H (Pintelon & Schoukens 2012, eq. 2-42
    form), and the per-period H: the leading samples beyond whole periods and one transient
    period dropped."""
    s = _raw(name)
    u, y = s["input (V)"], s[output]
    n = _period(u)
    extra = u.size % n
    P = u.size // n - 1
    U = np.fft.rfft(u[extra + n:].reshape(P, n), axis=1)
    Y = np.fft.rfft(y[extra + n:].reshape(P, n), axis=1)
    level = np.abs(U.mean(0))
    k = np.flatnonzero(level > 0.1 * level.max())
    Um, Ym = U[:, k].mean(0), Y[:, k].mean(0)
    H = Ym / Um
    dU, dY = U[:, k] - Um, Y[:, k] - Ym
    rel = (np.sum(np.abs(dY) ** 2, 0) / np.abs(Ym) ** 2 + np.sum(np.abs(dU) ** 2, 0) / np.abs(Um) ** 2
           - 2 * np.real(np.sum(dY * np.conj(dU), 0) / (Ym * np.conj(Um)))) / (P - 1)
    return k, H, np.abs(H) * np.sqrt(np.maximum(rel, 0) / P), Y[:, k] / U[:, k]


def _estimate(cli, tmp_path: Path, name: str, *extra: object) -> Path:
    out = tmp_path / f"{name}.csv"
    r = cli("frf", "estimate", DATA / name, "--input", "input (V)", "--output",  # type: ignore[operator]
            "enc1 (mm)", "--period", 4999, "--fs", FS, "--leftover", "start", "--units",
            "mm per V", *extra, "-o", out)
    assert r.code == 0, r.err
    return out


def test_the_excitation_period_and_lines():
    """The input repeats every 4999 samples to 1e-9 V (not the 5000 of the design's 0.2 Hz
    resolution), 20 whole periods and 630 samples; it excites lines 1..100 (0.2..20 Hz) flat to
    1 dB and nothing else above -25 dB."""
    u = _raw("exp1.mat")["input (V)"]
    n = _period(u)
    assert n == 4999 and divmod(u.size, n) == (20, 630)
    assert np.max(np.abs(u[n:] - u[:-n])) < 1e-9
    U = np.abs(np.fft.rfft(u[630:630 + n]))
    db = 20 * np.log10(U / U.max())
    assert np.all(db[1:101] > -1.0) and np.all(db[101:] < -25.0) and db[0] < -25.0


def test_estimate_equals_a_per_period_dft(cli, tmp_path):
    out = _estimate(cli, tmp_path, "exp1.mat")
    k, H, std, _ = _dft_reference("exp1.mat")
    frf = read_frf(out)
    assert k.tolist() == list(range(1, 101))
    np.testing.assert_allclose(frf.freq_hz, k * FS / 4999, rtol=1e-12)
    np.testing.assert_allclose(frf.H, H, rtol=1e-9)
    np.testing.assert_allclose(frf.std, std, rtol=1e-9)
    assert frf.units == {"input": "V", "output": "mm"}


def test_h1_equals_scipy_csd_welch_and_the_periodic_estimate(cli, tmp_path):
    """H1 with one period per segment (boxcar, no overlap, no detrend) equals scipy's
    csd / welch on the same samples to 1e-9; on the excited lines it lies within twice the
    periodic estimate's typical std of it (H1 keeps the transient period and averages
    cross-spectra)."""
    out = _estimate(cli, tmp_path, "exp1.mat", "--method", "h1", "--window", "boxcar",
                    "--nperseg", 4999, "--overlap", 0, "--detrend", "none", "--fmax", 20.1)
    s = _raw("exp1.mat")
    u, y = s["input (V)"], s["enc1 (mm)"]
    kw = dict(fs=FS, window="boxcar", nperseg=4999, noverlap=0, detrend=False)
    f, puy = ss.csd(u, y, **kw)
    _, puu = ss.welch(u, **kw)
    h1 = read_frf(out)
    keep = (f > 0) & (f <= 20.1)
    np.testing.assert_allclose(h1.freq_hz, f[keep], rtol=1e-12)
    np.testing.assert_allclose(h1.H, (puy / puu)[keep], rtol=1e-9)
    _, H, std, _ = _dft_reference("exp1.mat")
    assert np.median(np.abs(h1.H / H - 1)) < 2 * np.median(std / np.abs(H))


def test_two_realisations_show_the_stage_is_not_linear_below_2_hz():
    """Each record is periodic to its noise (per-period std of H about 0.3 %), but the four
    random-phase realisations of the same amplitude spectrum disagree: by a factor up to 2
    below 1 Hz (friction: pre-sliding, stick-slip) and by about 10 % above 2 Hz.  This is why
    the lc_toolbox demo drops lines 1..10 from its parametric fit and why the fit is judged
    against another realisation, not against the per-period std."""
    _, H1, std1, _ = _dft_reference("exp1.mat")
    _, H2, _, _ = _dft_reference("exp2.mat")
    low, band = slice(0, 5), slice(10, 100)
    assert np.median(std1 / np.abs(H1)) < 0.01
    assert np.max(np.abs(np.abs(H2[low] / H1[low]) - 1)) > 0.5
    assert 0.03 < np.median(np.abs(H2[band] / H1[band] - 1)) < 0.3


def _model_response(doc: dict, f: np.ndarray) -> np.ndarray:
    """A modal model document's response, written out here."""
    p, s = doc["parameters"], 2j * np.pi * f
    h = sum(m["residue"] / (s ** 2 + 2 * m["zeta"] * 2 * np.pi * m["fn_hz"] * s
                            + (2 * np.pi * m["fn_hz"]) ** 2) for m in p["modes"])
    h = h + p.get("feedthrough", 0.0)
    if p.get("rigid"):
        h = h + p["rigid"]["residue"] / (s * (s + 2 * np.pi * p["rigid"]["pole_hz"]))
    return h * np.exp(-s * doc.get("delay_s", 0.0))


def _identify(cli, tmp_path: Path) -> tuple[Path, Path, dict]:
    data = _estimate(cli, tmp_path, "exp1.mat", "--sampled")
    model = tmp_path / "model.json"
    r = cli("identify", data, "--model", "modes:1+rigid+delay", "--fmin", 1.9, "-o", model)
    assert r.code == 0, r.err
    return data, model, json.loads(model.read_text())


def test_identify_a_free_two_mass_stage(cli, tmp_path):
    """modes:1+rigid+delay on 2..20 Hz (the lc_toolbox demo's band): a negative-gain free mass
    (V -> mm: the encoder counts against the drive) and one mode at the resonance that the far
    encoder (enc2) peaks at in every realisation, 13.2 Hz (+-2 lines); a delay of one 1 kHz
    sample (+-50 %).  The model is as close to exp1 as exp2 is, and no further from exp2 (an
    independent realisation) than exp1 is, to 25 %: within the data's scatter on the band."""
    _, _, doc = _identify(cli, tmp_path)
    p = doc["parameters"]
    assert len(p["modes"]) == 1 and p["rigid"]["residue"] < 0 and p["modes"][0]["residue"] < 0
    k2, H2far, _, _ = _dft_reference("exp1.mat", "enc2 (mm)")
    f = k2 * FS / 4999
    hi = f > 10
    f_peak = f[hi][np.argmax(np.abs(H2far[hi]))]
    assert abs(f_peak - 13.2) < 0.1
    assert abs(p["modes"][0]["fn_hz"] - f_peak) <= 2 * FS / 4999
    assert 0.5e-3 <= doc["delay_s"] <= 1.5e-3
    k, H1, _, _ = _dft_reference("exp1.mat")
    _, H2, _, _ = _dft_reference("exp2.mat")
    band = k >= 10
    M = _model_response(doc, k * FS / 4999)
    spread = np.median(np.abs(H2[band] / H1[band] - 1))
    assert np.median(np.abs(M[band] / H1[band] - 1)) <= spread
    assert np.median(np.abs(M[band] / H2[band] - 1)) <= 1.25 * spread


def _control_margins(L: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, ...]:
    """python-control's gain crossings (Hz) and phase margins (deg), and its phase crossings
    (Hz) and gain margins (dB), of L on the points f."""
    import control

    gm, pm, _, wpc, wgc, _ = control.stability_margins(control.frd(L, 2 * np.pi * f),
                                                       returnall=True)
    og, op = np.argsort(wgc), np.argsort(wpc)
    return (np.asarray(wgc)[og] / (2 * np.pi), np.asarray(pm)[og],
            np.asarray(wpc)[op] / (2 * np.pi), 20 * np.log10(np.asarray(gm)[op]))


def _step_between_lines(L: np.ndarray, f: np.ndarray, fc: float) -> tuple[float, float]:
    """How far two interpolations between the points may differ at ``fc``: the phase change
    (deg) between the two lines around it, and the range of |L| (dB) over the four lines
    around it (python-control's ``stability_margins`` interpolates the points by a spline,
    ``FRD(smooth=True)``, whose pieces span four points; ours is piecewise in log f)."""
    i = min(max(int(np.searchsorted(f, fc)) - 1, 0), f.size - 2)
    db = 20 * np.log10(np.abs(L[max(i - 1, 0):i + 3]))
    return abs(float(np.degrees(np.angle(L[i + 1] / L[i])))), float(np.ptp(db))


def _assert_check_equals_python_control(margins: dict, L: np.ndarray, f: np.ndarray) -> None:
    """Same gain and phase crossings, each within one line spacing; each phase margin within
    the phase change and each gain margin within the range of |L| over the points
    around it (the two interpolate differently between points, :func:`_step_between_lines`);
    Ms on the points equal."""
    gc, pm, pc, gm = _control_margins(L, f)
    assert len(margins["gain_crossings_hz"]) == gc.size >= 1
    np.testing.assert_allclose(margins["gain_crossings_hz"], gc, atol=FS / 4999)
    for fc, ours, theirs in zip(gc, margins["phase_margins_deg"], pm):
        step = _step_between_lines(L, f, fc)[0]
        assert abs(ours - theirs) <= step + 0.05, (fc, ours, theirs, step)
    assert margins["pm_deg"] == pytest.approx(min(margins["phase_margins_deg"]))
    ms = 20 * np.log10(np.max(1 / np.abs(1 + L)))
    assert margins["ms_db"] >= ms - 1e-9 and margins["ms_db"] - ms < 0.5
    assert len(margins["phase_crossings_hz"]) == pc.size == len(np.flatnonzero(
        (np.sign(L.imag[:-1]) != np.sign(L.imag[1:])) & (L.real[:-1] < 0)))
    np.testing.assert_allclose(margins["phase_crossings_hz"], pc, atol=FS / 4999)
    for fc, ours, theirs in zip(pc, margins["gain_margins_db"], gm):
        step = _step_between_lines(L, f, fc)[1]
        assert abs(ours - theirs) <= step + 0.05, (fc, ours, theirs, step)


def _pid_gains(path: Path, kp: float, fi: float, fd: float, ff: float) -> None:
    """A gains document of kp (1 + wi/s) (1 + s/wd) / (1 + s/wf) (continuous), written here."""
    wi, wd, wf = 2 * np.pi * fi, 2 * np.pi * fd, 2 * np.pi * ff
    num = kp * wf / wd * np.polymul([1, wi], [1, wd])
    den = np.polymul([1, 0], [1, wf])
    doc = {"schema": "optnano.gains/1", "structure": "pid",
           "continuous": {"num": num.tolist(), "den": den.tolist()}, "discrete": None}
    path.write_text(json.dumps(doc))


def _check(cli, gains: Path, data: Path, model: Path) -> dict:
    r = cli("tune", "--check", gains, "--plant", data, "--model", model, "--gm", 6, "--pm", 45,
            "--json")
    assert r.code in (0, 1), r.err
    return json.loads(r.out)["margins"][0]


def test_check_a_hand_pid_on_the_data_equals_python_control(cli, tmp_path):
    """A negative-gain PID (-0.1 V/mm, integral at 0.5 Hz, lead 3..40 Hz: a 5.4 Hz crossover)
    checked on the measured FRF: the margins equal python-control's on the same points."""
    data, model, _ = _identify(cli, tmp_path)
    gains = tmp_path / "pid.json"
    _pid_gains(gains, -0.1, 0.5, 3.0, 40.0)
    m = _check(cli, gains, data, model)
    frf = read_frf(data)
    g = json.loads(gains.read_text())["continuous"]
    s = 2j * np.pi * frf.freq_hz
    L = np.polyval(g["num"], s) / np.polyval(g["den"], s) * frf.H
    _assert_check_equals_python_control(m, L, frf.freq_hz)
    assert m["on_data"] is True and m["sampled"] is True


@pytest.mark.slow
def test_tune_on_the_model_and_check_on_the_data(cli, tmp_path):
    """A PID tuned on the identified model (GM 6 dB, PM 45 deg) holds its margins on the
    measured FRF (stable by the Nyquist count with the plant's one pole at s = 0 and the PID's
    integrator, the model standing in below and above the data), and the check's margins
    equal python-control's.

    This was an xfail: the count's grid below the data stopped at a hundredth of the lowest
    line (2 mHz), above this PID's integral zeros (0.75 mHz), and closed the curve by the
    integrators' indentation where they do not dominate; it called the loop unstable.  A
    numpy count on the same data, the model below them down to 1 nHz, finds no encirclement
    (docs/loop-on-data.md)."""
    data, model, _ = _identify(cli, tmp_path)
    gains = tmp_path / "pid.json"
    # the model is of data measured through the loop's D/A and A/D: it describes the digital
    # loop at the records' 1 kHz, so tune needs that sample time and adds no second hold
    r = cli("tune", "--plant", model, "--structure", "pid", "--gm", 6, "--pm", 45, "--starts", 2,
            "--ts", 1e-3, "-o", gains)
    assert r.code == 0, r.err
    m = _check(cli, gains, data, model)
    assert m["stable"] is True and m["pm_deg"] >= 45 - 5  # the model's PM, minus the scatter
    frf = read_frf(data)
    from scipy import signal

    sos = np.array(json.loads(gains.read_text())["discrete"]["sos"])
    _, C = signal.sosfreqz(sos, worN=2 * np.pi * frf.freq_hz * 1e-3)
    L = C * frf.H  # sampled data: L = C(z) H at the lines, nothing added
    _assert_check_equals_python_control(m, L, frf.freq_hz)

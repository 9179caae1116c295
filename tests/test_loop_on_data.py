"""The loop on measured data (issue 16 item 4): margins at every crossing on the data points,
Ms, and stability by the Nyquist count, against independent references that share no optnano
code: python-control's ``frd`` + ``stability_margins`` on the same points, a brute-force dense
interpolation written here, and the closed-loop poles of the true plant (python-control)."""

from __future__ import annotations

import control
import numpy as np
import pytest

from optnano.frf.data import FRF
from optnano.linsys.controller import Controller
from optnano.linsys.dataloop import DataPlant, data_margins
from optnano.linsys.loop import LoopSpec

TWO_PI = 2 * np.pi
#: the data: 1 Hz to 5 kHz, 3000 log-spaced lines
F = np.geomspace(1.0, 5000.0, 3000)
#: the true plant: modes at 150 Hz (zeta 0.03) and 2.12 kHz (zeta 0.01), 20 us of delay
MODES = [(150.0, 0.03, 890.0), (2120.0, 0.01, 2.0e3)]
DELAY = 2e-5


def true_tf(rigid: float = 0.0) -> control.TransferFunction:
    """The true plant as a python-control transfer function (delay excluded)."""
    s = control.tf("s")
    g = 0 * s
    for fn, z, r in MODES:
        wn = TWO_PI * fn
        g = g + r / (s ** 2 + 2 * z * wn * s + wn ** 2)
    if rigid:
        g = g + rigid / s ** 2
    return g


def true_response(f: np.ndarray, rigid: float = 0.0) -> np.ndarray:
    s = 1j * TWO_PI * f
    h = sum(r / (s ** 2 + 2 * z * TWO_PI * fn * s + (TWO_PI * fn) ** 2) for fn, z, r in MODES)
    if rigid:
        h = h + rigid / s ** 2
    return h * np.exp(-s * DELAY)


def pid(kp: float, fi: float, fd: float, ff: float) -> Controller:
    """kp (1 + wi/s) (1 + s/wd) / (1 + s/wf) as zeros, poles, gain."""
    wi, wd, wf = TWO_PI * fi, TWO_PI * fd, TWO_PI * ff
    return Controller(np.array([-wi, -wd]), np.array([0.0, -wf]), kp * wf / wd)


CTRL = pid(1.2e3, 20.0, 150.0, 2500.0)


def data_plant(rigid: float = 0.0, **kw: object) -> DataPlant:
    return DataPlant(FRF(F, true_response(F, rigid)), "data", **kw)  # type: ignore[arg-type]


def _dense_crossings(ctrl: Controller, n: int = 400_000) -> tuple[np.ndarray, np.ndarray]:
    """Brute force: the data interpolated (log |P|, unwrapped phase linear in log f) on a
    dense grid, L = C P, and the frequencies (Hz) where |L| crosses 1 and where L crosses the
    negative real axis (linear interpolation between dense points)."""
    H = true_response(F)
    fd = np.geomspace(F[0], F[-1], n)
    lf = np.log(fd)
    a = np.interp(lf, np.log(F), np.log(np.abs(H)))
    ph = np.interp(lf, np.log(F), np.unwrap(np.angle(H)))
    s = 1j * TWO_PI * fd
    c = ctrl.gain * np.prod([s - z for z in ctrl.zeros], axis=0) / np.prod(
        [s - p for p in ctrl.poles], axis=0)
    L = c * np.exp(a + 1j * ph)
    la = np.log(np.abs(L))
    i = np.nonzero(np.sign(la[:-1]) != np.sign(la[1:]))[0]
    gc = fd[i] + (fd[i + 1] - fd[i]) * la[i] / (la[i] - la[i + 1])
    im = L.imag
    j = np.nonzero((np.sign(im[:-1]) != np.sign(im[1:])) & (L.real[:-1] < 0))[0]
    pc = fd[j] + (fd[j + 1] - fd[j]) * im[j] / (im[j] - im[j + 1])
    return gc, pc


def test_data_margins_equal_a_dense_interpolation_and_python_control_frd() -> None:
    m = data_margins(data_plant(), LoopSpec(None), controller=CTRL)
    gc, pc = _dense_crossings(CTRL)
    # every crossing found, at the brute-force frequency (dense grid: 1e-5 relative spacing)
    assert len(m.gain_crossings_hz) == gc.size >= 1
    assert len(m.phase_crossings_hz) == pc.size >= 1
    np.testing.assert_allclose(m.gain_crossings_hz, gc, rtol=1e-4)
    np.testing.assert_allclose(m.phase_crossings_hz, pc, rtol=1e-4)
    # python-control on the same points (its own spline between them): 0.1 % / 0.1 dB / 0.2 deg
    L = CTRL.freqresp_w(TWO_PI * F) * true_response(F)
    gm, pm, _, wpc, wgc, _ = (np.atleast_1d(np.asarray(v, dtype=float)) for v in
                              control.stability_margins(control.frd(L, TWO_PI * F), returnall=True))
    np.testing.assert_allclose(m.gain_crossings_hz, np.sort(wgc) / TWO_PI, rtol=1e-3)
    np.testing.assert_allclose(m.phase_margins_deg, pm[np.argsort(wgc)], atol=0.2)
    np.testing.assert_allclose(m.phase_crossings_hz, np.sort(wpc) / TWO_PI, rtol=1e-3)
    np.testing.assert_allclose(m.gain_margins_db, 20 * np.log10(gm[np.argsort(wpc)]), atol=0.1)
    assert m.band_hz == (1.0, 5000.0) and m.to_dict()["on_data"] is True


def _poles_stable(ctrl: Controller, rigid: float = 0.0) -> bool:
    """The closed loop of the true plant (delay as a Pade approximant of order 8), by
    python-control: every pole left of the imaginary axis."""
    num, den = control.pade(DELAY, 8)
    c = control.tf(*ctrl.num_den())
    cl = control.feedback(c * true_tf(rigid) * control.tf(num, den), 1)
    return bool(np.max(np.real(control.poles(cl))) < 0)


@pytest.mark.parametrize("factor", [0.5, 1.0, 6.0, 12.0, 20.0])
def test_nyquist_count_on_data_agrees_with_the_true_closed_loop_poles(factor: float) -> None:
    ctrl = Controller(CTRL.zeros, CTRL.poles, CTRL.gain * factor)
    m = data_margins(data_plant(), LoopSpec(None), controller=ctrl)
    assert m.stable is _poles_stable(ctrl)


def test_free_rotor_needs_its_poles_at_zero_counted() -> None:
    """A free rotor (2 poles at s = 0) and a resonance: stable with the PID only when the
    count includes the plant's two integrators (and the truth says stable)."""
    rigid = 5.0e3
    ctrl = pid(8.0, 2.0, 30.0, 2000.0)
    assert _poles_stable(ctrl, rigid)
    right = data_margins(data_plant(rigid, poles_at_zero=2), LoopSpec(None), controller=ctrl)
    wrong = data_margins(data_plant(rigid, poles_at_zero=0), LoopSpec(None), controller=ctrl)
    assert right.stable and not wrong.stable


def test_data_that_start_above_the_friction_pole_need_the_model_to_count() -> None:
    """The motor bench's case: a rotor with friction (an integrator and a pole at 2.4 Hz) and a
    mode at 76 Hz, measured on 11-250 Hz, under a PD-like controller (the loop's phase at 11 Hz
    is -80 deg, not the -180 deg of its two integrators).  Alone, the count cannot close the
    curve below the data and says so; with the model standing in below and above the data it
    equals the closed-loop poles of the true plant (python-control, Pade(6) delay)."""
    from optnano.plants import Modal, Mode, Rigid

    tau = 116e-6
    model = Modal(modes=[Mode(76.07, 0.0191, 102.24)], feedthrough=-4.66e-6,
                  rigid=Rigid(103.5, 2.361), delay_s=tau)
    s = control.tf("s")
    wn, a = TWO_PI * 76.07, TWO_PI * 2.361
    num, den = control.pade(tau, 6)
    truth = (103.5 / (s * (s + a)) + 102.24 / (s ** 2 + 2 * 0.0191 * wn * s + wn ** 2)
             - 4.66e-6) * control.tf(num, den)
    f = np.arange(11.0, 251.0)
    plant = DataPlant(FRF(f, model.freqresp(f)), "rotor", poles_at_zero=1)
    verdicts = []
    for k in (1.0, 8.0):
        ctrl = Controller(np.array([-0.01136 + 0.38325j, -0.01136 - 0.38325j]),
                          np.array([0.0, -10893.9]), 37060.3 * k)
        cl = control.feedback(control.tf(*ctrl.num_den()) * truth, 1)
        true_stable = bool(np.max(np.real(control.poles(cl))) < 0)
        alone = data_margins(plant, LoopSpec(None), controller=ctrl)
        assert not alone.stable and alone.stability_method.startswith("not determined")
        both = data_margins(plant, LoopSpec(None), controller=ctrl, model=model)
        assert both.stable is true_stable
        verdicts.append(true_stable)
    assert verdicts == [True, False]


def test_the_count_below_the_data_reaches_under_the_controllers_own_zeros() -> None:
    """The LSB250 case (issue 16's xfail): a mass on guides with friction (an integrator and a
    pole at 0.33 Hz, negative gain) and a mode at 13.4 Hz, measured on 0.2-20 Hz, under a PID
    whose integral zeros sit at 0.00075 Hz, 270 times below the data's lowest line.  The model
    stands in below the data; the count must follow it down past those zeros, where the two
    integrators (the plant's and the PID's) dominate, before the indentation closes the curve.
    Stopped at a hundredth of the lowest line (0.002 Hz) it called a stable loop unstable.
    Reference: the closed-loop poles of the true plant (python-control, Pade(6) delay), for
    the PID as tuned and with 100 times its gain (past its 35 dB gain margin: unstable)."""
    from optnano.plants import Modal, Mode, Rigid

    tau = 1.039e-3
    model = Modal(modes=[Mode(13.3771, 0.0814, -2128.2)], feedthrough=-0.0612,
                  rigid=Rigid(-6221.56, 0.333139), delay_s=tau)
    s = control.tf("s")
    wn, a = TWO_PI * 13.3771, TWO_PI * 0.333139
    num, den = control.pade(tau, 6)
    truth = (-6221.56 / (s * (s + a)) - 2128.2 / (s ** 2 + 2 * 0.0814 * wn * s + wn ** 2)
             - 0.0612) * control.tf(num, den)
    f = np.arange(1, 101) * 0.20004
    plant = DataPlant(FRF(f, model.freqresp(f)), "stage", poles_at_zero=1)
    zeros = np.array([-0.000245778 + 0.004741968j, -0.000245778 - 0.004741968j])
    verdicts = []
    for k in (1.0, 100.0):
        ctrl = Controller(zeros, np.array([0.0, -7.67545]), -0.0223915 * k)
        assert np.max(np.abs(ctrl.zeros)) < TWO_PI * f[0] / 100
        cl = control.feedback(control.tf(*ctrl.num_den()) * truth, 1)
        true_stable = bool(np.max(np.real(control.poles(cl))) < 0)
        m = data_margins(plant, LoopSpec(None), controller=ctrl, model=model)
        assert m.stable is true_stable, (k, m.stability_method)
        verdicts.append(true_stable)
    assert verdicts == [True, False]

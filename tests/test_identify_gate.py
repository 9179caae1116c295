"""Identification that answers right or says it cannot: stable tf fits, a goodness-of-fit gate."""

from __future__ import annotations

import json

import numpy as np
import pytest

from optnano.errors import PoorFitError
from optnano.frf import FRF
from optnano.frf.writer import write_frf
from optnano.identify import identify
from optnano.identify.families import expand_factors, stable_factors
from optnano.plants import MBK, Modal, Mode

F = np.logspace(0, 3.7, 600)


def _realistic(seed: int) -> FRF:
    """A stable three-mode plant with a 50 us delay (not in the model), 3 % noise and a
    narrow noise feature (a 1.5x bump over 8 points): what measured data look like."""
    rng = np.random.default_rng(seed)
    plant = Modal(modes=[Mode(80.0, 0.02, 1.0), Mode(900.0, 0.03, -0.3), Mode(2500.0, 0.01, 0.2)])
    H = plant.freqresp(F) * np.exp(-2j * np.pi * F * 50e-6)
    H = H * (1 + 0.03 * (rng.normal(size=F.size) + 1j * rng.normal(size=F.size)))
    i = int(rng.integers(100, 550))
    H[i:i + 8] *= 1.5 * np.exp(1j * rng.uniform(-1, 1))
    return FRF(freq_hz=F, H=H)


def _poles(plant) -> np.ndarray:
    return np.roots(plant.den)


def test_stable_factors_round_trip_and_reflect():
    den = np.poly([-1.0 + 5j, -1.0 - 5j, -3.0, -0.5, 2.0])  # one unstable real root
    fac = stable_factors(den)
    assert np.all(fac > 0)
    back = np.sort_complex(np.roots(expand_factors(fac, 5)))
    want = np.sort_complex(np.array([-1.0 + 5j, -1.0 - 5j, -3.0, -0.5, -2e-3]))
    np.testing.assert_allclose(back, want, rtol=1e-9, atol=1e-9)


def test_tf_fit_of_a_stable_plant_is_stable():
    """tf:6/8 fitted freely puts a real pole in the right half-plane on these data (+2.4e5
    rad/s: the issue's symptom on KAGRA data); the default fit keeps every pole in the left
    half-plane and explains the data as well (nrmse within 10 %)."""
    frf = _realistic(2)
    free = identify(frf, model="tf:6/8", allow_unstable=True)
    assert np.max(_poles(free.plant).real) > 0  # the failure the constraint prevents
    assert free.fit["unstable_poles"] >= 1
    stable = identify(frf, model="tf:6/8")
    assert np.max(_poles(stable.plant).real) < 0
    assert stable.fit["unstable_poles"] == 0 and stable.fit["status"] == "converged"
    assert stable.fit["nrmse"] <= 1.1 * free.fit["nrmse"]
    assert stable.fit["quality"]["passed"]
    # where the free fit went unstable, the stable one sits at the edge, and says so
    assert "ask for an unstable pole" in stable.fit["warnings"][0]


def test_stable_tf_recovers_a_known_plant():
    """An exact 2-zero/4-pole plant with 1 % noise: poles and gain recovered to 1 %."""
    rng = np.random.default_rng(0)
    truth = Modal(modes=[Mode(80.0, 0.02, 1.0), Mode(900.0, 0.03, -0.3)])
    H = truth.freqresp(F) * (1 + 0.01 * (rng.normal(size=F.size) + 1j * rng.normal(size=F.size)))
    res = identify(FRF(freq_hz=F, H=H), model="tf:2/4")
    assert "warnings" not in res.fit
    got = np.sort_complex(_poles(res.plant))
    want = np.sort_complex(np.linalg.eigvals(truth.state_space().A))
    np.testing.assert_allclose(got, want, rtol=1e-2)
    assert np.all(np.isfinite(res.stderr["den"]))
    # standard errors of the denominator against the scatter over noise draws
    dens = []
    for s in range(1, 6):
        r = np.random.default_rng(s)
        Hs = truth.freqresp(F) * (1 + 0.01 * (r.normal(size=F.size) + 1j * r.normal(size=F.size)))
        dens.append(identify(FRF(freq_hz=F, H=Hs), model="tf:2/4").plant.den)
    spread = np.std(np.array(dens), axis=0)[1:]
    ratio = np.array(res.stderr["den"][1:]) / spread
    assert np.all((ratio > 0.2) & (ratio < 5)), ratio


# -- the goodness-of-fit gate -----------------------------------------------------------------

def _pure_noise() -> FRF:
    rng = np.random.default_rng(0)
    f = np.logspace(1, 3.3, 400)
    return FRF(freq_hz=f, H=1e-6 * (rng.normal(size=f.size) + 1j * rng.normal(size=f.size)))


def _two_mode() -> FRF:
    rng = np.random.default_rng(0)
    f = np.logspace(1, 3.3, 400)
    plant = Modal(modes=[Mode(60.0, 0.02, 1.0), Mode(700.0, 0.02, 3.0)])
    H = plant.freqresp(f) * (1 + 0.01 * (rng.normal(size=f.size) + 1j * rng.normal(size=f.size)))
    return FRF(freq_hz=f, H=H)


@pytest.mark.parametrize("data, model, reason", [
    (_pure_noise, "mbk", "hardly better than a constant"),
    (_pure_noise, "modes:1", "hardly better than a constant"),
    (_pure_noise, "tf:1/2", "hardly better than a constant"),
    (_two_mode, "mbk", "times the data's noise level"),
    (_two_mode, "modes:1", "times the data's noise level"),
    (_two_mode, "tf:0/2", "times the data's noise level"),
])
def test_a_fit_that_does_not_describe_the_data_is_refused(data, model, reason):
    frf = data()
    with pytest.raises(PoorFitError) as exc:
        identify(frf, model=model)
    assert reason in str(exc.value)
    figures = exc.value.figures
    assert figures["passed"] is False and figures["residual"] > 0 and figures["noise"] > 0
    kept = identify(frf, model=model, accept_poor_fit=True)
    assert kept.fit["quality"]["passed"] is False and kept.fit["quality"]["reasons"]


def test_the_gate_figures_measure_the_noise_that_was_added():
    """1 % complex noise (0.71 % per component): the noise level and the residual of a
    correct model are both that, within 20 % (0.87 x for the 95 % trimmed RMS)."""
    rng = np.random.default_rng(1)
    truth = MBK(m=0.02, b=5.0, k=1.0e5)
    f = np.logspace(1, 3.3, 800)
    sd = 0.01 / np.sqrt(2)
    H = truth.freqresp(f) * (1 + sd * (rng.normal(size=f.size) + 1j * rng.normal(size=f.size)))
    q = identify(FRF(freq_hz=f, H=H), model="mbk").fit["quality"]
    assert q["passed"]
    assert q["noise"] == pytest.approx(sd, rel=0.2)
    assert q["residual"] == pytest.approx(0.87 * sd, rel=0.2)
    assert q["resonance_estimate"] >= q["residual"]


def test_cli_exit_3_with_the_figures_and_the_option_that_keeps_it(tmp_path, cli):
    data = tmp_path / "two.csv"
    write_frf(_two_mode(), data)
    out = tmp_path / "m.json"
    r = cli("identify", data, "--model", "mbk", "-o", out)
    assert r.code == 3 and "does not describe the data" in r.err and "--accept-poor-fit" in r.err
    assert "noise level" in r.err and not out.exists()
    r = cli("identify", data, "--model", "mbk", "--accept-poor-fit", "-o", out)
    assert r.code == 0 and "POOR FIT, accepted" in r.out
    assert json.loads(out.read_text())["fit"]["quality"]["passed"] is False

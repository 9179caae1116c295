"""Identification: known parameters recovered from synthetic data, standard errors, errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from optnano import identify
from optnano.errors import DataError, ModelError, NotConvergedError
from optnano.frf import FRF, Quantity
from optnano.frf.writer import write_frf
from optnano.identify import parse_model_spec
from optnano.plants import MBK, Modal, Mode, TransferFunction, mbk_from_resonance

PIEZO = MBK(m=0.12, b=35.0, k=1.4e6)  # fn ~ 543 Hz, zeta ~ 0.043


def noisy(plant, f, noise=0.01, seed=0, outliers=0, coherence=None, quantity=Quantity.DISPLACEMENT):
    rng = np.random.default_rng(seed)
    H = plant.freqresp(f) * (1 + noise * (rng.normal(size=f.size) + 1j * rng.normal(size=f.size)) / np.sqrt(2))
    if outliers:
        idx = rng.choice(f.size, outliers, replace=False)
        H[idx] *= 4.0 * np.exp(1j * rng.uniform(-2, 2, outliers))
    H = H * (1j * 2 * np.pi * f) ** quantity.power
    return FRF(f, H, coherence, quantity)


def rel(a, b):
    return abs(a / b - 1)


@pytest.mark.parametrize("columns", ["re_im", "db_deg"])
def test_mbk_recovered_from_csv_with_coherence_and_outliers(tmp_path, columns):
    f = np.logspace(1, 4, 1500)
    coh = 0.98 - 0.2 * np.exp(-((f - 2000) / 500) ** 2)
    frf = noisy(PIEZO, f, noise=0.01, seed=3, outliers=8, coherence=coh)
    path = tmp_path / f"piezo_{columns}.csv"
    write_frf(frf, path, columns=columns)
    res = identify(path, model="mbk")
    p = res.parameters
    assert rel(p["m"], PIEZO.m) < 2e-3 and rel(p["k"], PIEZO.k) < 2e-3
    assert rel(p["b"], PIEZO.b) < 5e-3
    assert res.fit["status"] == "converged" and res.fit["points"] == 1500
    # outliers do not drag the fit: the robust residual is at the noise level
    assert 0.007 < res.fit["robust_nrmse"] < 0.014
    doc = res.to_dict()
    assert doc["schema"] == "optnano.model/1" and doc["kind"] == "mbk"
    assert set(doc["stderr"]) == {"m", "b", "k"}


def test_standard_errors_match_monte_carlo_scatter():
    f = np.logspace(1, 4, 600)
    est, ses = [], []
    for seed in range(24):
        r = identify(noisy(PIEZO, f, noise=0.01, seed=100 + seed), model="mbk")
        est.append([r.parameters[n] for n in "mbk"])
        ses.append([r.stderr[n] for n in "mbk"])
    est, ses = np.array(est), np.array(ses)
    scatter = est.std(axis=0, ddof=1)
    reported = ses.mean(axis=0)
    ratio = scatter / reported
    assert np.all((ratio > 0.5) & (ratio < 1.8)), ratio
    # and the estimates are unbiased to well within the scatter
    assert np.all(np.abs(est.mean(axis=0) - [PIEZO.m, PIEZO.b, PIEZO.k]) < 3 * scatter)


def test_resonance_method_matches_eq8_and_is_reported_beside_the_fit():
    f = np.logspace(1, 4, 1500)
    res = identify(noisy(PIEZO, f, noise=0.002, seed=1), model="mbk", method="resonance")
    r = res.resonance
    assert r is not None
    # eq. (8) applied to what was read off the data
    ref = mbk_from_resonance(r.fr_hz, r.zeta, r.static_gain)
    assert res.plant.parameters_dict() == pytest.approx(ref.parameters_dict(), rel=1e-12)
    # the estimate is close (peak picking), the fit is much closer
    assert rel(res.plant.k, PIEZO.k) < 0.01 and rel(r.fr_hz, 543.3) < 0.01
    assert rel(res.fitted.m, PIEZO.m) < 1e-3
    assert res.fit["method"] == "resonance" and "fitted_parameters" in res.fit


def test_modal_hammer_accelerance_of_a_three_mode_stage():
    true = Modal(modes=[Mode(180.0, 0.012, 3.0e3), Mode(950.0, 0.02, -4.0e3), Mode(2600.0, 0.01, 8.0e3)])
    f = np.linspace(20, 4000, 1600)
    frf = noisy(true, f, noise=0.01, seed=7, quantity=Quantity.ACCELERATION)
    res = identify(frf, model="modes:3")
    got = res.parameters["modes"]
    for g, t in zip(got, true.modes):
        assert rel(g["fn_hz"], t.fn_hz) < 5e-3 * 0.2  # far better than the 0.5 % asked
        assert rel(g["zeta"], t.zeta) < 0.05
        assert rel(g["residue"], t.residue) < 0.02
    assert res.fit["quantity"] == "acceleration"


def test_modes_auto_chooses_the_number_of_modes():
    true = Modal(modes=[Mode(120.0, 0.01, 2.0e3), Mode(800.0, 0.02, -3.0e3), Mode(2500.0, 0.015, 5.0e3)])
    f = np.logspace(1, np.log10(5e3), 1200)
    res = identify(noisy(true, f, seed=2), model="modes:auto")
    assert res.spec.n_modes == 3
    fns = [m["fn_hz"] for m in res.parameters["modes"]]
    assert np.allclose(fns, [120, 800, 2500], rtol=5e-3)
    assert any(c.model == "modes:2" for c in res.candidates)


def test_rational_plant_with_delay():
    wn = 2 * np.pi * 300
    true = TransferFunction(num=[2e10], den=[1, 2 * 0.05 * wn, wn**2]).with_delay(2e-4)
    f = np.logspace(1, np.log10(2e3), 800)
    res = identify(noisy(true, f, seed=4), model="tf:0/2+delay")
    assert res.plant.delay_s == pytest.approx(2e-4, rel=0.01)
    assert res.plant.den[2] == pytest.approx(wn**2, rel=2e-3)
    assert res.plant.num[0] == pytest.approx(2e10, rel=5e-3)
    assert "delay_s" in res.stderr and res.to_dict()["delay_s"] == res.plant.delay_s


def test_mbk_with_delay():
    true = PIEZO.with_delay(5e-5)
    f = np.logspace(1, 4, 1000)
    res = identify(noisy(true, f, seed=5), model="mbk+delay")
    assert res.plant.delay_s == pytest.approx(5e-5, rel=0.01)
    assert rel(res.plant.k, PIEZO.k) < 2e-3


def test_tf_two_zeros_six_poles_of_the_xy_seed_eq5():
    # the XY seed's printed plant, eq. (5)
    num = 2.45e11 * np.array([1, 7672, 1.507e7])
    den = np.polymul([1, 6.82, 1.22e4], np.polymul([1, 24.05, 7.12e3], [1, 5491, 7.73e6]))
    true = TransferFunction(num=list(num), den=list(np.concatenate([[0], den])))  # 6 poles, 2 zeros
    f = np.logspace(0, 3, 900)
    res = identify(noisy(true, f, noise=0.005, seed=6), model="tf:2/6")
    poles = np.sort_complex(np.roots(res.plant.den))
    ref = np.sort_complex(np.roots(den))
    # the two lightly damped pairs (13.4 and 17.6 Hz) are recovered closely; the heavily damped
    # pole pair near 440 Hz nearly cancels its zero pair and is only weakly identifiable
    light = np.abs(ref.real) / np.abs(ref) < 0.2
    assert light.sum() == 4
    for p in ref[light]:
        assert np.min(np.abs(poles - p)) / abs(p) < 2e-3
    assert res.fit["nrmse"] < 0.006


def test_band_limits_and_too_few_points():
    f = np.logspace(1, 4, 300)
    frf = noisy(PIEZO, f, seed=8)
    res = identify(frf, model="mbk", fmin_hz=100, fmax_hz=2000)
    lo, hi = res.fit["band_hz"]
    assert lo >= 100 and hi <= 2000
    with pytest.raises(DataError, match="too few"):
        identify(frf, model="modes:4", fmin_hz=100, fmax_hz=103)
    with pytest.raises(DataError, match="no points"):
        identify(frf, model="mbk", fmin_hz=2e4)


def test_unknown_models_are_rejected():
    for bad in ("mkb", "modes:0", "modes:x", "tf:3/2", "tf:1", "mbk+dealy"):
        with pytest.raises(ModelError):
            parse_model_spec(bad)
    assert str(parse_model_spec("TF:2/4+delay")) == "tf:2/4+delay"


def _ipopt_reports(monkeypatch, status):
    """IPOPT reporting ``status`` on every solve: its statistics (CasADi's
    ``Function.stats()``) are what the fit reads, so the report is fed in there."""
    import casadi

    real = casadi.Function.stats

    def stats(self, *args):
        out = dict(real(self, *args))
        if "return_status" in out:
            out.update(return_status=status, success=False)
        return out

    monkeypatch.setattr(casadi.Function, "stats", stats)


@pytest.fixture
def ipopt_stops_at_its_limit(monkeypatch):
    """IPOPT reporting, on every solve, that it stopped at its iteration limit."""
    _ipopt_reports(monkeypatch, "Maximum_Iterations_Exceeded")


def test_solver_status_is_checked(ipopt_stops_at_its_limit):
    f = np.logspace(1, 4, 200)
    with pytest.raises(NotConvergedError, match="did not converge.*Maximum_Iterations_Exceeded"):
        identify(noisy(PIEZO, f), model="mbk")


def test_cli_identify_writes_document_and_reports_both_methods(tmp_path, cli):
    f = np.logspace(1, 4, 800)
    data = tmp_path / "x.csv"
    write_frf(noisy(PIEZO, f, seed=9), data)
    out = tmp_path / "model.json"
    r = cli("identify", data, "--model", "mbk", "-o", out)
    assert r.code == 0, r
    assert "resonance (eq. 8)" in r.out and "converged" in r.out
    doc = json.loads(out.read_text())
    assert doc["kind"] == "mbk" and doc["fit"]["points"] == 800
    assert rel(doc["parameters"]["k"], PIEZO.k) < 3e-3
    r = cli("identify", data, "--model", "modes:2", "--json")
    assert r.code == 0 and json.loads(r.out)["model"]["kind"] == "modes"


def test_cli_identify_errors_leave_existing_output(tmp_path, cli, request):
    f = np.logspace(1, 4, 100)
    data = tmp_path / "x.csv"
    write_frf(noisy(PIEZO, f, seed=9), data)
    out = tmp_path / "model.json"
    out.write_text("precious")
    r = cli("identify", data, "--model", "modes:3", "--fmin", "100", "--fmax", "130", "-o", out)
    assert r.code == 2 and "too few" in r.err and "Traceback" not in r.err
    r = cli("identify", tmp_path / "missing.csv", "-o", out)
    assert r.code == 2 and "missing.csv" in r.err
    r = cli("identify", data, "--model", "bogus", "-o", out)
    assert r.code == 2 and "unknown model" in r.err
    r = cli("identify", data, "-o", tmp_path / "nofolder" / "m.json")
    assert r.code == 2 and "does not exist" in r.err
    request.getfixturevalue("ipopt_stops_at_its_limit")
    r = cli("identify", data, "-o", out)
    assert r.code == 3 and "did not converge" in r.err
    assert out.read_text() == "precious"


def test_coherence_weighting_improves_the_fit_where_noise_follows_coherence():
    f = np.logspace(1, 4, 800)
    # coherence dips around the resonance, and the noise follows it (up to 9 %)
    coh = 0.998 - 0.8 * np.exp(-((np.log(f) - np.log(543)) / 0.5) ** 2)
    sd = 0.002 * np.sqrt((1 - coh) / coh) / np.sqrt((1 - 0.998) / 0.998)
    err_w, err_u = [], []
    for seed in range(6):
        rng = np.random.default_rng(seed)
        H = PIEZO.freqresp(f) * (1 + sd * (rng.normal(size=f.size) + 1j * rng.normal(size=f.size)))
        frf = FRF(f, H, coh)
        a = identify(frf, model="mbk").parameters
        b = identify(frf, model="mbk", use_coherence=False).parameters
        err_w.append(rel(a["m"], PIEZO.m))
        err_u.append(rel(b["m"], PIEZO.m))
    assert np.mean(err_w) < 0.5 * np.mean(err_u)
    assert np.mean(err_w) < 5e-4


def test_quantity_declared_in_the_file_is_used(tmp_path, cli):
    from optnano.frf.synth import frequency_grid, synthesize

    data = synthesize(PIEZO, frequency_grid(10, 1e4, 600), noise=0.01, quantity="acceleration", seed=3)
    path = tmp_path / "hammer.csv"
    write_frf(data, path)
    res = identify(path, model="mbk")
    assert res.fit["quantity"] == "acceleration" and rel(res.parameters["k"], PIEZO.k) < 3e-3
    r = cli("identify", path, "--json")
    assert r.code == 0 and json.loads(r.out)["model"]["fit"]["quantity"] == "acceleration"


def test_multi_mode_frf_of_the_lumped_flexure_stage_with_low_coherence_regions():
    """The XY seed's 5-DOF model at y = 5 mm, with a constant noise floor (coherence falls
    where the response is small): the observable modes are found and placed to 0.1 %."""
    from optnano.frf.synth import frequency_grid, synthesize
    from optnano.plants.lumped import xy_seed_plant

    plant = xy_seed_plant(5e-3)
    f = frequency_grid(1.0, 2000.0, 2000)
    data = synthesize(plant, f, noise=0.01, coherence="snr", outliers=4, seed=11)
    res = identify(data, model="modes:auto")
    fns = np.array([m["fn_hz"] for m in res.parameters["modes"]])
    true = plant.natural_frequencies_hz()
    # the modes near 372 Hz (stages 2 and 4 against each other) do not reach the motion stage
    observable = [true[0], true[1], true[4]]
    assert res.spec.n_modes == 3
    np.testing.assert_allclose(fns, observable, rtol=1e-3)
    assert res.fit["weighted_by_coherence"]


def test_cli_identify_plot(tmp_path, cli):
    f = np.logspace(1, 4, 300)
    data = tmp_path / "x.csv"
    write_frf(noisy(PIEZO, f, seed=9), data)
    png = tmp_path / "fit.png"
    r = cli("identify", data, "--plot", png)
    assert r.code == 0 and png.read_bytes()[:4] == b"\x89PNG"


def test_optnano_identify_stays_the_function_after_submodule_imports():
    import importlib

    import optnano

    import inspect

    from optnano.identify.api import identify as function

    importlib.import_module("optnano.identify.nlp")
    importlib.import_module("optnano.identify.families")
    # the subpackage is callable as the function, whatever was imported before
    assert callable(optnano.identify)
    assert inspect.signature(optnano.identify) == inspect.signature(function)


#: the default run's identified X axis (the plant of the reported defect)
RUN_X = MBK(m=0.024250849297752015, b=5.3594578323761235, k=117888.27145486009)


@pytest.mark.parametrize("plant, model", [(PIEZO, "mbk"), (PIEZO, "tf:0/2"), (RUN_X, "mbk"),
                                          (RUN_X, "mbk+delay")])
def test_noise_free_data_are_an_exact_fit_not_a_failure(plant, model):
    """Noise-free data: IPOPT ends at the exact optimum with Search_Direction_Becomes_Too_Small
    (nothing left to decrease); that is convergence, and the true parameters come back to
    the precision of the data."""
    f = np.logspace(0, np.log10(5000), 600)
    truth = plant.with_delay(20e-6) if model.endswith("+delay") else plant
    res = identify(FRF(f, truth.freqresp(f)), model=model)
    assert res.fit["status"] == "converged"
    assert res.fit["nrmse"] < 1e-9
    np.testing.assert_allclose(res.plant.freqresp(f), truth.freqresp(f), rtol=1e-8)
    if model == "mbk+delay":
        assert res.plant.delay_s == pytest.approx(20e-6, rel=1e-6)


@pytest.fixture
def ipopt_direction_too_small(monkeypatch):
    """IPOPT reporting Search_Direction_Becomes_Too_Small on every solve."""
    _ipopt_reports(monkeypatch, "Search_Direction_Becomes_Too_Small")


def test_direction_too_small_at_the_optimum_of_noisy_data_is_converged(ipopt_direction_too_small):
    """On data with 1 % noise IPOPT's search direction can become too small at the optimum (the
    loss cannot decrease in double precision): where a Gauss-Newton step from the point moves
    no parameter by a thousandth of its standard error, that is convergence, and the
    parameters are the solved fit's."""
    f = np.logspace(1, 4, 200)
    solved = identify(noisy(PIEZO, f), model="mbk")
    res = identify(noisy(PIEZO, f), model="mbk")
    assert res.fit["status"] == "converged"
    assert res.fit["solver_status"] == "Search_Direction_Becomes_Too_Small"
    for name in ("m", "b", "k"):
        assert res.parameters[name] == pytest.approx(solved.parameters[name], rel=1e-9)


@pytest.fixture
def ipopt_stalls_at_its_start(monkeypatch):
    """IPOPT reporting Search_Direction_Becomes_Too_Small at the point it started from."""
    import dataclasses

    from optnano.ipopt import IpoptSolver, SolverStatus

    real = IpoptSolver.solve

    def solve(self, x0, *args, **kwargs):
        out = real(self, x0, *args, **kwargs)
        return dataclasses.replace(out, x=np.asarray(x0, dtype=float),
                                   status=SolverStatus.FAILED,
                                   native_status="Search_Direction_Becomes_Too_Small")

    monkeypatch.setattr(IpoptSolver, "solve", solve)


def test_direction_too_small_away_from_the_optimum_is_not_converged(ipopt_stalls_at_its_start):
    """The same status where the loss still decreases (the starting guesses on noisy data,
    neither an exact fit nor stationary) is a failure, named as IPOPT's status."""
    f = np.logspace(1, 4, 200)
    with pytest.raises(NotConvergedError, match="Search_Direction_Becomes_Too_Small"):
        identify(noisy(PIEZO, f), model="mbk")


def test_fit_report_is_typed_and_is_the_documents_fit():
    """``res.fit`` has typed attributes; its ``to_dict`` is the document's ``fit``, in the
    order the documents have always had (contract keys first)."""
    f = np.logspace(1, 4, 300)
    res = identify(noisy(PIEZO, f), model="mbk")
    fit = res.fit
    assert isinstance(fit.nrmse, float) and 0.005 < fit.nrmse < 0.05
    assert fit.band_hz == (pytest.approx(10.0), pytest.approx(1e4))
    assert fit.quality is not None and not fit.quality.poor and fit.unstable_poles == 0
    doc = res.to_dict()["fit"]
    assert list(doc)[:16] == ["status", "points", "nrmse", "robust_nrmse", "time_s", "method",
                              "solver", "solver_status", "iterations", "loss", "loss_delta",
                              "band_hz", "quantity", "weighted_by_coherence", "weighted_by",
                              "sampled"]
    assert doc["nrmse"] == fit.nrmse == fit["nrmse"] and doc["quality"] == fit.quality.to_dict()
    rm = identify(noisy(PIEZO, f), model="mbk", method="resonance").fit
    assert rm.method == "resonance" and rm.fitted_nrmse == pytest.approx(fit.nrmse, rel=1e-6)
    assert list(rm.to_dict())[-3:] == ["fitted_nrmse", "fitted_parameters", "fitted_stderr"]

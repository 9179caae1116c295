"""The numpy evaluations of second-order sections (response, realisation, zeros/poles/gain)
against scipy.signal's own, on random sections including first-order and strictly proper ones.

optnano evaluates sections with numpy so that the processes that draw and simulate need not
import scipy.signal; these must give scipy's figures."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from scipy import signal

from optnano.linsys.sos import sos_freqresp, sos_state_space, sos_zpk


def _random_sos(rng: np.random.Generator, case: int) -> np.ndarray:
    n = int(rng.integers(1, 4))
    sos = rng.normal(size=(n, 6))
    sos[:, 3] = 1.0
    if case % 3 == 0 and case % 7:  # first-order sections
        sos[:, 2] = sos[:, 5] = 0.0
    if case % 5 == 0:  # strictly proper (b0 = 0)
        sos[:, 0] = 0.0
    if case % 7 == 0:  # b0 = b1 = 0
        sos[:, 0] = sos[:, 1] = 0.0
    return sos


@pytest.mark.parametrize("case", range(60))
def test_sections_match_scipy(case: int) -> None:
    rng = np.random.default_rng(1000 + case)
    sos = _random_sos(rng, case)
    w = np.concatenate([[0.0, np.pi], rng.uniform(0.0, np.pi, 40)])
    _, h_ref = signal.sosfreqz(sos, worN=w)
    h = sos_freqresp(sos, w)
    assert np.max(np.abs(h - h_ref) / np.abs(h_ref)) < 1e-12

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", signal.BadCoefficients)
        z_ref, p_ref, k_ref = signal.sos2zpk(sos)
        blocks = [signal.tf2ss(s[:3], s[3:]) for s in sos]
    z, p, k = sos_zpk(sos)
    assert z.shape == z_ref.shape and p.shape == p_ref.shape
    assert np.allclose(np.sort_complex(z), np.sort_complex(z_ref), rtol=1e-12, atol=1e-12)
    assert np.allclose(np.sort_complex(p), np.sort_complex(p_ref), rtol=1e-12, atol=1e-12)
    assert k == pytest.approx(k_ref, rel=1e-14)

    # the cascade's realisation: scipy's block per section, wired in series, and its response
    A, B, C, D = sos_state_space(sos)
    assert A.shape == (2 * sos.shape[0],) * 2
    for i, (a_, b_, c_, d_) in enumerate(blocks):
        np.testing.assert_allclose(A[2 * i:2 * i + 2, 2 * i:2 * i + 2], np.atleast_2d(a_), atol=1e-15)
        assert float(np.atleast_2d(d_)[0, 0]) == pytest.approx(sos[i, 0] / sos[i, 3], abs=1e-15)
    zs = np.exp(1j * w[2:10])
    h_ss = np.array([(C @ np.linalg.solve(zz * np.eye(A.shape[0]) - A, B) + D)[0, 0] for zz in zs])
    np.testing.assert_allclose(h_ss, h_ref[2:10], rtol=1e-9)

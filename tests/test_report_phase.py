"""The fit plot puts the data's and the model's phase on the same branch."""

from __future__ import annotations

import numpy as np

from optnano.frf import FRF
from optnano.plants import MBK
from optnano.report import plot_fit
from optnano.report.plots import phases_on_one_branch


def test_data_and_model_phase_on_one_branch_with_a_delay_and_a_coarse_grid(tmp_path):
    """A 2 ms delay on a 100-point log grid to 5 kHz turns the phase by up to 230 deg between
    data points: unwrapping the data alone lands branches 360 deg away from the model."""
    plant = MBK(m=0.02, b=5.0, k=1.0e5).with_delay(2e-3)
    f = np.geomspace(10, 5000, 100)
    rng = np.random.default_rng(0)
    H = plant.freqresp(f) * (1 + 0.02 * (rng.normal(size=f.size) + 1j * rng.normal(size=f.size)))
    dense = np.geomspace(f[0], f[-1], 2000)
    ph_data, ph_dense = phases_on_one_branch(f, H, dense, plant.freqresp(dense), plant.freqresp(f))
    # independent reference: the exact phase of m-b-k plus delay, continuous in f
    w = 2 * np.pi * f
    exact = np.degrees(-np.arctan2(5.0 * w, 1.0e5 - 0.02 * w**2) - w * 2e-3)
    assert np.max(np.abs(ph_data - exact)) < 5.0  # within the 2 % noise, on the same branch
    wd = 2 * np.pi * dense
    exact_dense = np.degrees(-np.arctan2(5.0 * wd, 1.0e5 - 0.02 * wd**2) - wd * 2e-3)
    assert np.max(np.abs(ph_dense - exact_dense)) < 1e-6
    naive = np.degrees(np.unwrap(np.angle(H)))
    assert np.max(np.abs(naive - exact)) > 300  # what the plot drew before
    out = plot_fit(FRF(freq_hz=f, H=H), plant, tmp_path / "fit.png")
    assert out.stat().st_size > 10_000

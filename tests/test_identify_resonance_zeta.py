"""The resonance method's damping (the piezo seed's eq. 8 estimate, shown beside every m-b-k fit)
read between the lines of the half-power band (optnano/identify/resonance.py: half_power).

Found by a new user: on 200 lines at 10 Hz around the piezo axis's 351 Hz mode (zeta 0.05, a
35 Hz half-power band) the estimate read zeta 0.101 and b +104 %, the band's edges taken at the
first line below -3 dB of a median-smoothed peak.  The reference is the data's own m, b, k
(the receptance written here with numpy)."""

from __future__ import annotations

import numpy as np
import pytest

from optnano.frf.data import FRF
from optnano.identify.resonance import resonance_estimate

M, K = 0.02425, 1.1786e5
WN = np.sqrt(K / M)


def _frf(zeta: float, f: np.ndarray) -> FRF:
    b = 2 * zeta * np.sqrt(K * M)
    w = 2 * np.pi * f
    return FRF(f, 1.0 / (K - M * w ** 2 + 1j * b * w))


@pytest.mark.parametrize("zeta", [0.03, 0.05, 0.1])
@pytest.mark.parametrize("spacing_hz", [1.0, 10.0])
def test_damping_between_the_lines(zeta: float, spacing_hz: float) -> None:
    f = np.arange(5.0, 2000.0, spacing_hz)
    est = resonance_estimate(_frf(zeta, f))
    # the half-power band of a second-order mode is 2 zeta fn to O(zeta^2) (3 % at zeta 0.1)
    # and linear interpolation in dB between lines at 10 Hz adds at most a few per cent on a
    # band of two lines (zeta 0.03: 21 Hz)
    assert est.zeta == pytest.approx(zeta, rel=0.08)
    fr = WN / (2 * np.pi) * np.sqrt(1 - 2 * zeta ** 2)
    assert est.fr_hz == pytest.approx(fr, rel=2e-3)
    b = 2 * zeta * np.sqrt(K * M)
    assert est.plant.b == pytest.approx(b, rel=0.1)


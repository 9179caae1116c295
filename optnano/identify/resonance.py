"""The piezo seed's own estimate: m, b, k from the first resonance (its eq. 8)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from optnano.errors import SolveError
from optnano.frf.data import FRF
from optnano.identify.initial import pick_peaks
from optnano.plants.mbk import MBK, mbk_from_resonance

__all__ = ["ResonanceEstimate", "resonance_estimate", "half_power"]


@dataclass(frozen=True)
class ResonanceEstimate:
    """What the resonance method read off the data and the m-b-k it gives.

    Attributes
    ----------
    fr_hz : float
        The first resonance (magnitude peak), Hz.
    zeta : float
        Damping ratio (half-power bandwidth, or given).
    static_gain : float
        Static gain, output per input (m/V), extrapolated from the lowest frequency.
    plant : MBK
        m, b, k by eq. (8).
    """

    fr_hz: float
    zeta: float
    static_gain: float
    plant: MBK


def resonance_estimate(frf: FRF, zeta: float | None = None) -> ResonanceEstimate:
    """m, b, k from the first resonance of receptance data (the seed's eq. 8).

    Parameters
    ----------
    frf : FRF
        Frequency-response data (any quantity; converted to receptance).
    zeta : float, optional
        Damping ratio; by default from the half-power bandwidth of the peak.

    Raises
    ------
    SolveError
        If the data show no resonance peak.
    """
    rec = frf.to_receptance()
    peaks = pick_peaks(rec.freq_hz, rec.H, min_prominence_db=3.0)
    if not peaks:
        raise SolveError(f"{frf.source}: no resonance peak in the data, so the resonance method "
                         "cannot be used; fit the model instead (`method` 'fit').")
    first = min(peaks[:3], key=lambda p: p.fn_hz)
    wr = 2 * np.pi * first.fn_hz * np.sqrt(max(1 - 2 * first.zeta**2, 0.05))
    fr_hz = wr / (2 * np.pi)
    band = half_power(rec.freq_hz, np.abs(rec.H), fr_hz)
    if band is not None:
        fr_hz = band[1]
    z = float(zeta if zeta is not None else first.zeta if band is None else band[0])
    wn = wr / np.sqrt(max(1 - 2 * z**2, 0.05))
    w_lo = rec.w_rad_s[: max(3, rec.freq_hz.size // 50)]
    h_lo = np.abs(rec.H[: w_lo.size])
    x = w_lo / wn
    g0 = float(np.median(h_lo * np.abs(1 - x**2 + 2j * z * x)))
    plant = mbk_from_resonance(fr_hz, z, g0)
    return ResonanceEstimate(fr_hz, z, g0, plant)


def half_power(f_hz: np.ndarray, mag: np.ndarray, near_hz: float) -> tuple[float, float] | None:
    """The damping ratio and the peak's frequency (Hz) from the half-power (-3 dB) band of
    the peak of ``mag`` nearest ``near_hz``, read between the lines: the peak's height and
    frequency from a parabola through its top three lines (in dB), each band edge interpolated
    linearly (in dB) between the lines on either side of it; zeta = bandwidth / (2 f_peak).
    None when either edge is not in the data.

    On a coarse grid the edges at the first line below -3 dB and the peak at its highest
    line overstate the band: 200 lines at 10 Hz around a 351 Hz mode of zeta 0.05 (a 35 Hz
    band, three to four lines) read 0.101 that way; read between the lines, 0.05
    (``tests/test_identify_resonance_zeta.py``).
    """
    db = 20 * np.log10(np.maximum(mag, 1e-300))
    i0 = int(np.argmin(np.abs(f_hz - near_hz)))
    lo_i, hi_i = max(i0 - 2, 0), min(i0 + 3, f_hz.size)
    i = lo_i + int(np.argmax(db[lo_i:hi_i]))
    if not 0 < i < f_hz.size - 1:
        return None
    peak, f_peak = float(db[i]), float(f_hz[i])
    y0, y1, y2 = db[i - 1], db[i], db[i + 1]
    den = y0 - 2 * y1 + y2
    if den < 0:
        d = 0.5 * (y0 - y2) / den
        if abs(d) < 1:
            peak = float(y1 - 0.25 * (y0 - y2) * d)
            step = (f_hz[i + 1] - f_hz[i - 1]) / 2
            f_peak = float(f_hz[i] + d * step)
    level = peak - 10 * np.log10(2.0)
    lo = i
    while lo > 0 and db[lo] > level:
        lo -= 1
    hi = i
    while hi < db.size - 1 and db[hi] > level:
        hi += 1
    if db[lo] > level or db[hi] > level:
        return None

    def edge(a: int, b: int) -> float:  # db[a] <= level < db[b] (or the reverse)
        t = (level - db[a]) / (db[b] - db[a])
        return float(f_hz[a] + t * (f_hz[b] - f_hz[a]))

    bw = edge(hi, hi - 1) - edge(lo, lo + 1)
    return float(np.clip(bw / (2 * f_peak), 1e-4, 0.5)), f_peak

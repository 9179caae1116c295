"""Margins in words: the distance from the critical point, where, and on which side.

A margin is stored signed (``gm_db`` negative when |L| > 1 at the phase crossover, ``pm_deg``
negative when the phase lies below -180 deg at the gain crossover; see
:class:`optnano.linsys.margins.LoopMargins`), which a reader takes for a violated bound next to
"stable": a loop that crosses 0 dB a second time beyond -180 deg has PM -45.6 deg and is as
robust there as one with +45.6 deg.  The text gives the distance, the crossing's frequency and
the side instead; documents keep the signed values.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

__all__ = ["gm_text", "pm_text", "margins_text"]


def _fmt_hz(f: float) -> str:
    return f"{f / 1e3:.4g} kHz" if f >= 1e3 else f"{f:.4g} Hz"


def _at(freqs: Sequence[float], values: Sequence[float], worst: float) -> float | None:
    """The frequency of the crossing whose margin is ``worst`` (None if not listed)."""
    for f, v in zip(freqs, values):
        if math.isclose(v, worst, rel_tol=1e-9, abs_tol=1e-9):
            return float(f)
    return None


def _data_band(m: Mapping[str, Any]) -> str | None:
    """``"11-250 Hz"`` for a loop on measured data (``on_data`` with its ``band_hz``), else
    None: there a missing crossing means none inside the data, not none at all."""
    band = m.get("band_hz")
    if not m.get("on_data") or not isinstance(band, Sequence) or len(band) != 2:
        return None
    lo, hi = (float(v) for v in band)
    return f"{lo:.5g}-{hi:.5g} Hz"  # as the check's "on the data 11-250 Hz" says it


def gm_text(m: Mapping[str, Any]) -> str:
    """``"GM 13.1 dB at 150 Hz (|L| below 1)"``, or ``"GM inf (no phase crossover)"`` (on
    measured data: ``"GM: no phase crossover on the data (11-250 Hz)"``, the loop beyond the
    data's band being untested there)."""
    gm = m.get("gm_db")
    if gm is None or not math.isfinite(gm):
        band = _data_band(m)
        return (f"GM: no phase crossover on the data ({band})" if band
                else "GM inf (no phase crossover)")
    f = _at(m.get("phase_crossings_hz", []), m.get("gain_margins_db", []), gm)
    where = f" at {_fmt_hz(f)}" if f is not None else ""
    side = "|L| below 1" if gm >= 0 else "|L| above 1: the gain may fall that much"
    return f"GM {abs(gm):.3g} dB{where} ({side})"


def pm_text(m: Mapping[str, Any]) -> str:
    """``"PM 45.6 deg at 1.2 kHz (phase beyond -180 deg)"``, or ``"PM inf (no gain crossover)"``
    (on measured data: ``"PM: no gain crossover on the data (11-250 Hz)"``).  A margin over 90
    deg is a crossing on the far side of the unit circle from -1: its phase is said instead of
    a side (``"PM 166 deg at 325.7 Hz (phase +14.5 deg)"``)."""
    pm = m.get("pm_deg")
    if pm is None or not math.isfinite(pm):
        band = _data_band(m)
        return (f"PM: no gain crossover on the data ({band})" if band
                else "PM inf (no gain crossover)")
    f = _at(m.get("gain_crossings_hz", []), m.get("phase_margins_deg", []), pm)
    where = f" at {_fmt_hz(f)}" if f is not None else ""
    if abs(pm) > 90.0:
        phase = pm % 360.0 - 180.0  # the phase -180 + pm, in [-180, 180)
        side = f"phase {phase:+.3g} deg"
    else:
        side = "phase above -180 deg" if pm >= 0 else "phase beyond -180 deg"
    return f"PM {abs(pm):.3g} deg{where} ({side})"


def margins_text(m: Mapping[str, Any] | Any) -> str:
    """GM, PM, Ms and stability of one loop in words (a ``margins`` entry or a LoopMargins)."""
    d = m if isinstance(m, Mapping) else m.to_dict()
    parts = [gm_text(d), pm_text(d)]
    ms = d.get("ms_db")
    if ms is not None and math.isfinite(ms):
        parts.append(f"Ms {ms:.3g} dB")
    elif d.get("stable") is False:
        parts.append("Ms n/a (closed loop unstable)")
    cross = d.get("crossover_hz")
    if cross is not None and math.isfinite(cross):
        parts.append(f"crossover {_fmt_hz(cross)}")
    stable = d.get("stable")
    if stable is not None:
        parts.append("stable" if stable else "UNSTABLE")
    return ", ".join(parts)

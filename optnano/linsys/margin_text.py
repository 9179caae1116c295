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


def gm_text(m: Mapping[str, Any]) -> str:
    """``"GM 13.1 dB at 150 Hz (|L| below 1)"``, or ``"GM inf (no phase crossover)"``."""
    gm = m.get("gm_db")
    if gm is None or not math.isfinite(gm):
        return "GM inf (no phase crossover)"
    f = _at(m.get("phase_crossings_hz", []), m.get("gain_margins_db", []), gm)
    where = f" at {_fmt_hz(f)}" if f is not None else ""
    side = "|L| below 1" if gm >= 0 else "|L| above 1: the gain may fall that much"
    return f"GM {abs(gm):.3g} dB{where} ({side})"


def pm_text(m: Mapping[str, Any]) -> str:
    """``"PM 45.6 deg at 1.2 kHz (phase beyond -180 deg)"``, or ``"PM inf (no gain crossover)"``."""
    pm = m.get("pm_deg")
    if pm is None or not math.isfinite(pm):
        return "PM inf (no gain crossover)"
    f = _at(m.get("gain_crossings_hz", []), m.get("phase_margins_deg", []), pm)
    where = f" at {_fmt_hz(f)}" if f is not None else ""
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

"""A model is trusted only where it was fitted: the loop beyond a model's fitted band.

A model identified on ``fit.band_hz`` says nothing reliable above the band's top: a resonance
there that the data did not show, or showed and the fit left out, is not in the model.  So
above the band the loop on the model must be *gain-stabilised* (|L| at most -GM dB: whatever
the plant's phase there, the loop keeps its gain margin), unless

- measured data in the same problem cover every frequency above the band where it is not
  (their margins are then checked like every plant's): ``data``; or
- the user says the model holds beyond its band (``trust_model``): ``trusted``.

Below the band's bottom nothing is required (the loop gain is high there by design; a model
fitted from 1 Hz is not asked to be small at 0.1 Hz).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from typing import Any, Sequence

import numpy as np

from optnano.linsys.controller import Controller
from optnano.linsys.dataloop import DataPlant
from optnano.linsys.discretise import DiscreteController
from optnano.linsys.features import plant_features
from optnano.linsys.loop import LoopSpec, loop_response
from optnano.lti import System
from optnano.plants.base import Plant

__all__ = ["BeyondBand", "BeyondResult", "beyond_band", "summary_status", "margin_dicts"]

#: points of the log grid above the band (the model's modes there are added, +-1 % around each)
N_ABOVE = 1500
#: an analogue loop is examined up to this multiple of the band's top (or of its highest mode)
ANALOGUE_SPAN = 100.0
#: "above the band": beyond its top by more than this relative amount (the search's rule)
_ABOVE_REL = 1e-9


class BeyondBand(str, Enum):
    """Which rule held for the loop above a model's fitted band."""

    GAIN_STABILISED = "gain-stabilised"  #: |L| <= -GM dB on the model above the band
    TRUSTED = "trusted"                  #: the user trusts the model beyond its band
    DATA = "data"                        #: measured data cover where it is not gain-stabilised
    NOT_MET = "not-met"                  #: none of them: the margins are not established


@dataclass(frozen=True)
class BeyondResult:
    """The loop above one model's fitted band.

    Attributes
    ----------
    plant : str
        The model's name.
    band_hz : tuple of float
        The fitted band, Hz.
    status : BeyondBand
        Which rule held (``NOT_MET``: none).
    peak_db, peak_hz : float
        The highest 20 log10 |L| above the band on the model (dB) and where (Hz).
    limit_db : float
        The gain-stabilisation limit, -GM dB.
    region_hz : tuple of float or None
        From the first to the last frequency above the band where |L| > limit (Hz).
    covered_by : str or None
        The data plant that covers the region (``DATA``).
    """

    plant: str
    band_hz: tuple[float, float]
    status: BeyondBand
    peak_db: float
    peak_hz: float
    limit_db: float
    region_hz: tuple[float, float] | None = None
    covered_by: str | None = None

    @property
    def ok(self) -> bool:
        return self.status is not BeyondBand.NOT_MET

    @property
    def shortfall_db(self) -> float:
        """How far |L| exceeds the limit above the band, dB (0 when it does not)."""
        return max(0.0, self.peak_db - self.limit_db)

    def message(self) -> str:
        """Why the loop above the band is not established, in words."""
        lo, hi = self.band_hz
        return (f"{self.plant} was fitted on {lo:g} to {hi:g} Hz, and above {hi:g} Hz its loop "
                f"reaches |L| = {self.peak_db:.2f} dB at {self.peak_hz:.4g} Hz, {self.shortfall_db:.2f} "
                f"dB above the gain-stabilisation limit {self.limit_db:.2f} dB (-GM): the model "
                "is not known there. Give measured data covering "
                f"{self.region_hz[0]:.4g} to {self.region_hz[1]:.4g} Hz as another plant, lower "
                "the loop gain there, or say the model holds (trust it beyond its band)"
                if self.region_hz else f"{self.plant}: beyond its band")

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"status": self.status.value,
                               "band_hz": [float(self.band_hz[0]), float(self.band_hz[1])],
                               "peak_db": float(self.peak_db), "peak_hz": float(self.peak_hz),
                               "limit_db": float(self.limit_db)}
        if self.region_hz is not None:
            out["region_hz"] = [float(self.region_hz[0]), float(self.region_hz[1])]
        if self.covered_by:
            out["covered_by"] = self.covered_by
        return out


def _grid_above(plant: Plant, f_top_band: float, loop: LoopSpec) -> np.ndarray:
    """Angular frequencies (rad/s) strictly above the band's top, to Nyquist (digital) or
    :data:`ANALOGUE_SPAN` times the band's top or highest mode (analogue).  The top itself is
    inside the fitted band (and where the search's own bound stops:
    :func:`optnano.tune.level_bounds.beyond_band_floor` reads w > top (1 + 1e-9)): a loop at
    -GM there is no loop above the band."""
    w0 = 2 * np.pi * f_top_band
    wn, zeta = plant_features(plant)
    if loop.digital:
        w1 = loop.nyquist_rad_s
    else:
        w1 = ANALOGUE_SPAN * max(w0, float(np.max(wn)) if wn.size else w0)
    if w1 <= w0:
        return np.zeros(0)
    w = np.geomspace(w0, w1, N_ABOVE)
    if wn.size:
        near = np.concatenate([m * (1 + np.linspace(-0.01, 0.01, 41)) for m in wn])
        w = np.unique(np.concatenate([w, near[(near > w0) & (near < w1)]]))
    return w[w > w0 * (1 + _ABOVE_REL)]


def beyond_band(plant: Plant, name: str, band_hz: tuple[float, float], loop: LoopSpec,
                gm_db: float, controller: Controller | None = None,
                discrete: DiscreteController | None = None,
                data: Sequence[DataPlant] = (), trust_model: bool = False,
                sampled: System | None = None, held: bool = False) -> BeyondResult:
    """Which rule holds for the loop above ``plant``'s fitted band.

    Parameters
    ----------
    plant, name : Plant, str
        The model and its name.
    band_hz : tuple of float
        Its fitted band, Hz.
    loop : LoopSpec
        Sample time and computation delay.
    gm_db : float
        The gain-margin bound, dB: the limit above the band is -gm_db.
    controller, discrete : optional
        The controller (continuous, or the sections of a digital loop).
    data : sequence of DataPlant
        Measured plants of the same problem.
    trust_model : bool
        The model holds beyond its band (``TRUSTED`` when it is not gain-stabilised).
    sampled : System, optional
        ``plant`` already sampled at ``loop``.
    held : bool
        The model already holds the digital loop's hold and delay (identified from data
        measured through the loop): L = C_d(e^(j w ts)) P(j w), nothing added.
    """
    limit = -float(gm_db)
    w = _grid_above(plant, band_hz[1], loop)
    if w.size == 0:
        return BeyondResult(name, band_hz, BeyondBand.GAIN_STABILISED, -np.inf, np.nan, limit)
    if held and loop.digital and discrete is not None:
        L = discrete.freqresp_w(w) * plant.freqresp(w / (2 * np.pi))
    else:
        L = loop_response(plant, w, loop, controller=controller, discrete=discrete,
                          sampled=sampled)
    db = 20 * np.log10(np.maximum(np.abs(L), 1e-300))
    j = int(np.argmax(db))
    peak, peak_hz = float(db[j]), float(w[j] / (2 * np.pi))
    over = np.nonzero(db > limit)[0]
    if over.size == 0:
        return BeyondResult(name, band_hz, BeyondBand.GAIN_STABILISED, peak, peak_hz, limit)
    region = (float(w[over[0]] / (2 * np.pi)), float(w[over[-1]] / (2 * np.pi)))
    for d in data:
        lo, hi = d.band_hz
        top_ok = hi >= region[1] * (1 - 1e-9) or (
            loop.digital and hi >= loop.nyquist_rad_s / (2 * np.pi) * (1 - 1e-9))
        if lo <= region[0] * (1 + 1e-9) and top_ok:
            return BeyondResult(name, band_hz, BeyondBand.DATA, peak, peak_hz, limit, region,
                                d.label)
    status = BeyondBand.TRUSTED if trust_model else BeyondBand.NOT_MET
    return BeyondResult(name, band_hz, status, peak, peak_hz, limit, region)


def margin_dicts(margins: Sequence[Any], results: Sequence[BeyondResult]) -> list[dict[str, Any]]:
    """Each plant's margins as written in a document, with the rule that held above its
    fitted band (``beyond_band``, ``beyond_band_detail``) where it has one."""
    by_plant = {r.plant: r for r in results}
    out = []
    for m in margins:
        d = m.to_dict()
        if m.plant in by_plant:
            d["beyond_band"] = by_plant[m.plant].status.value
            d["beyond_band_detail"] = by_plant[m.plant].to_dict()
        out.append(d)
    return out


def summary_status(results: Sequence[BeyondResult]) -> str | None:
    """The gains document's ``beyond_band``: the weakest rule that held over the models
    (``trusted`` before ``data`` before ``gain-stabilised``); None without fitted bands."""
    if not results:
        return None
    for s in (BeyondBand.NOT_MET, BeyondBand.TRUSTED, BeyondBand.DATA):
        if any(r.status is s for r in results):
            return s.value
    return BeyondBand.GAIN_STABILISED.value

"""The declared poles at s = 0 of a measured plant against its model and its data.

The Nyquist count on measured data (:mod:`optnano.linsys.dataloop`) closes the curve below the
data by the indentation around the loop's integrators, the plant's among them; those cannot
be seen in data and are declared (``poles_at_zero``), and the declared number decides the
verdict.  :func:`poles_at_zero_check` compares it with what can be seen:

- the stand-in model's own poles at s = 0 (exact: its state matrix' eigenvalues at 0);
- the data's slope over their lowest lines: n poles at s = 0 fall at -20 n dB/decade below
  every other pole and zero, so the slope at the data's bottom counts them only if nothing else
  lies below the data (a friction pole below the band steepens it by one, a spring's
  stiction flattens it); with a model, the model's slope on the same lines tells whether the
  model follows the data there.

A disagreement is said in words (:attr:`PolesAtZeroCheck.warnings`), never acted on: which
number is right is the engineer's call.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from optnano.linsys.dataloop import DataPlant
from optnano.plants.base import Plant

__all__ = ["PolesAtZeroCheck", "poles_at_zero_check", "low_slope", "boundary_poles", "SLOPE_SPAN_DEC",
           "SLOPE_LINES", "SLOPE_TOLERANCE"]

#: the data's lowest lines the slope is fitted over: a fifth of a decade ...
SLOPE_SPAN_DEC = 0.2
#: ... and at least this many lines
SLOPE_LINES = 3
#: slopes (poles, i.e. units of -20 dB/decade) within this of each other agree: half the step
#: between two whole counts
SLOPE_TOLERANCE = 0.5


def low_slope(f_hz: np.ndarray, h: np.ndarray) -> tuple[float, tuple[float, float], int]:
    """The least-squares slope of log10 |h| against log10 f over the lowest lines (the lowest
    :data:`SLOPE_SPAN_DEC` decade, at least :data:`SLOPE_LINES` lines): (slope, the lines'
    band in Hz, the number of lines).  -1 per pole at s = 0 (-20 dB/decade)."""
    f = np.asarray(f_hz, dtype=float)
    a = np.abs(np.asarray(h, dtype=complex))
    n = int(np.sum(f <= f[0] * 10 ** SLOPE_SPAN_DEC))
    n = min(max(n, SLOPE_LINES), f.size)
    x, y = np.log10(f[:n]), np.log10(a[:n])
    slope = float(np.polyfit(x, y, 1)[0]) if n >= 2 else float("nan")
    return slope, (float(f[0]), float(f[n - 1])), n


@dataclass
class PolesAtZeroCheck:
    """The declared poles at s = 0 of one measured plant against its model and its data.

    Attributes
    ----------
    plant : str
        The measured plant's name.
    declared : int
        The poles at s = 0 the Nyquist count uses.
    model : int or None
        The stand-in model's poles at s = 0 (None without a model).
    data_slope : float
        The data's slope over ``slope_band_hz``, decades of |H| per decade of frequency
        (-1 per pole at s = 0).
    model_slope : float or None
        The model's slope on the same lines (None without a model).
    slope_band_hz : tuple of float
        The lowest and highest line the slopes are fitted over, Hz.
    warnings : list of str
        Each disagreement in words (empty when every number agrees).
    """

    plant: str
    declared: int
    model: int | None
    data_slope: float
    model_slope: float | None
    slope_band_hz: tuple[float, float]
    warnings: list[str] = field(default_factory=list)

    @property
    def data_poles(self) -> int:
        """The poles at s = 0 the data's slope alone suggests (the nearest whole number)."""
        return int(np.round(-self.data_slope))

    @property
    def agrees(self) -> bool:
        """No disagreement found."""
        return not self.warnings

    def to_dict(self) -> dict[str, Any]:
        """The entry of a check's ``poles_at_zero`` list (slopes in dB/decade)."""
        return {"plant": self.plant, "declared": self.declared, "model": self.model,
                "data_slope_db_per_decade": 20 * self.data_slope,
                "data_poles": self.data_poles,
                "model_slope_db_per_decade": (None if self.model_slope is None
                                              else 20 * self.model_slope),
                "slope_band_hz": list(self.slope_band_hz), "agrees": self.agrees,
                "warnings": list(self.warnings)}


def boundary_poles(plant: Plant) -> tuple[int, int]:
    """A model's poles at s = 0 and right of the imaginary axis (for the Nyquist count):
    eigenvalues of its state matrix within 1e-9 (relative) of 0, and right of the axis."""
    A = plant.state_space().A
    if A.size == 0:
        return 0, 0
    ev = np.linalg.eigvals(A)
    scale = max(float(np.max(np.abs(ev))), 1.0)
    on = np.abs(ev) < 1e-9 * scale
    return int(np.sum(on)), int(np.sum((ev.real > 1e-9 * scale) & ~on))


def poles_at_zero_check(data: DataPlant, model: Plant | None = None) -> PolesAtZeroCheck:
    """Compare ``data.poles_at_zero`` with ``model``'s poles at s = 0 and with the slopes of
    the data (and of the model) over the data's lowest lines.

    Warned: a model whose count differs from the declared one; without a model, data whose
    slope is not that of the declared count (to :data:`SLOPE_TOLERANCE`); with one, a model
    whose slope there is not the data's (its count below the data then rests on a model that
    does not follow them)."""
    f, h = data.frf.freq_hz, data.frf.H
    slope, band, _ = low_slope(f, h)
    n = int(data.poles_at_zero)
    out = PolesAtZeroCheck(data.label, n, None, slope, None, band)
    where = f"{band[0]:.3g}-{band[1]:.3g} Hz"
    seen = (f"the data's lowest lines ({where}) fall at {20 * slope:+.0f} dB/decade, as "
            f"{out.data_poles} pole(s) at s = 0 would")
    if model is None:
        if abs(slope + n) > SLOPE_TOLERANCE:
            out.warnings.append(
                f"{data.label}: {n} pole(s) at s = 0 declared, but {seen}: a pole or zero below "
                "the data (friction, a spring) changes that slope too, and the Nyquist count "
                f"below the data assumes {n}; a model of the plant that follows the data "
                "there settles it")
        return out
    out.model = boundary_poles(model)[0]
    out.model_slope = low_slope(f, model.freqresp(f))[0]
    if out.model != n:
        out.warnings.append(
            f"{data.label}: {n} pole(s) at s = 0 declared, but the model standing in below "
            f"and above the data has {out.model}; the Nyquist count uses the declared {n} with "
            "the model's curve below the data")
    if abs(slope - out.model_slope) > SLOPE_TOLERANCE:
        out.warnings.append(
            f"{data.label}: {seen}, but the model falls at {20 * out.model_slope:+.0f} "
            f"dB/decade there ({out.model} pole(s) at s = 0; {n} declared): the model does "
            "not follow the data at their low end, and the Nyquist count below the data "
            "rests on the model")
    return out

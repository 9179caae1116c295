"""Settings of synthetic FRF data, as a problem file's ``frf.synth`` section or CLI options give them."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from optnano.frf.columns import ColumnSet
from optnano.frf.data import Quantity
from optnano.settings_keys import convert_values, refuse_unknown_keys
from optnano.frf.synth import (
    CoherenceModel,
    Spacing,
    SynthData,
    frequency_grid,
    parse_coherence,
    synthesize_with_truth,
)

__all__ = ["SynthSettings", "synthesize_from_settings"]


@dataclass(frozen=True)
class SynthSettings:
    """How to make synthetic FRF data (the defaults of ``optnano frf synth``).

    Every field is checked by :meth:`from_dict`; the grid and noise arguments are checked again
    by :func:`frequency_grid` and :func:`synthesize_with_truth` when used.
    """

    fmin_hz: float = 1.0
    """First frequency, Hz (> 0)."""
    fmax_hz: float = 5000.0
    """Last frequency, Hz (> fmin_hz)."""
    points: int = 1500
    """Number of frequencies (>= 2)."""
    spacing: Spacing = Spacing.LOG
    """Grid spacing: log or lin."""
    noise: float = 0.01
    """Relative noise level: RMS of |H/H0 - 1| (for the snr coherence model, at the median
    response level)."""
    coherence: None | float | CoherenceModel = None
    """None (no column), a constant in (0, 1], or ``CoherenceModel.SNR``."""
    averages: int = 10
    """Number of averages the snr coherence model assumes (>= 1)."""
    outliers: int = 0
    """Number of spiked points."""
    seed: int = 0
    """Random seed."""
    quantity: Quantity = Quantity.DISPLACEMENT
    """What the data measures: displacement, velocity or acceleration."""
    columns: ColumnSet = ColumnSet.RE_IM
    """CSV columns of the response when the data is written."""

    @classmethod
    def known_keys(cls) -> tuple[str, ...]:
        """The field names, in order."""
        return tuple(f.name for f in dataclasses.fields(cls))

    @classmethod
    def from_dict(cls, values: Mapping[str, Any], where: str = "frf.synth",
                  base: SynthSettings | None = None) -> SynthSettings:
        """Settings from a mapping (strings accepted for the enums); missing keys keep ``base``.

        Parameters
        ----------
        values : mapping
            Field name -> value; None values are ignored (not given).
        where : str
            Name of the section or file, for messages ("" for none: command-line options,
            whose messages already name the option).
        base : SynthSettings, optional
            The values of the keys not given (default: the defaults).

        Raises
        ------
        InputError
            An unknown key (the message lists the known ones) or a value of the wrong type.
        """
        refuse_unknown_keys(values, cls.known_keys(), where or "settings")
        out = convert_values(values, _convert, where, lambda key, exc: str(exc))
        return dataclasses.replace(base or cls(), **out)

    def grid(self) -> np.ndarray:
        """The frequency grid, Hz."""
        return frequency_grid(self.fmin_hz, self.fmax_hz, self.points, self.spacing)


def _whole(key: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        if isinstance(value, float) and value.is_integer():
            return int(value)
        raise TypeError(f"expected a whole number (received {value!r}).")
    return int(value)


def _number(value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.number)):
        raise TypeError(f"expected a number (received {value!r}).")
    return float(value)


def _convert(key: str, value: Any) -> Any:
    if key in ("fmin_hz", "fmax_hz", "noise"):
        return _number(value)
    if key in ("points", "averages", "outliers", "seed"):
        return _whole(key, value)
    if key == "spacing":
        return Spacing.parse(value)
    if key == "coherence":
        return parse_coherence(value)
    if key == "quantity":
        return Quantity.parse(value)
    return ColumnSet.parse(value)  # columns


def synthesize_from_settings(plant: Any, settings: SynthSettings) -> SynthData:
    """Synthetic data from ``plant`` as ``settings`` say; see :func:`synthesize_with_truth`."""
    return synthesize_with_truth(plant, settings.grid(), noise=settings.noise,
                                 coherence=settings.coherence, outliers=settings.outliers,
                                 seed=settings.seed, quantity=settings.quantity,
                                 averages=settings.averages)

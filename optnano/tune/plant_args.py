"""What a ``--plant`` names: a model document, or measured data (an FRF file or ``FOLDER:y/u``).

:func:`load_plant_arg` reads either: a model document (``optnano.model/1``, any kind, one axis
of a coupled one) becomes a :class:`~optnano.plants.Plant` with its fitted band
(:func:`model_band`); an FRF file (CSV, ``.mat``) or one channel of a MIMO FRF folder becomes a
:class:`~optnano.linsys.dataloop.DataPlant`.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from optnano.errors import ModelError
from optnano.frf.data import FRF
from optnano.linsys.dataloop import DataPlant
from optnano.linsys.held_model import is_held_document
from optnano.linsys.polecount import boundary_poles
from optnano.plants.base import Plant

__all__ = ["PlantArg", "load_plant_arg", "model_band", "boundary_poles", "is_model_document"]

_DATA_SUFFIXES = (".csv", ".mat", ".txt", ".tsv")


@dataclass(frozen=True)
class PlantArg:
    """One ``--plant``: a model (with its fitted band, if recorded) or measured data.

    Attributes
    ----------
    name : str
        As given (``model.json``, ``model.json[x]``, ``data.csv``, ``FOLDER:y/u``).
    model : Plant or None
        The model plant.
    band_hz : tuple of float or None
        The model's fitted band (``fit.band_hz``), Hz; None when the document has none.
    data : DataPlant or None
        The measured plant.
    stand_in : Plant or None
        For data: a model of the same plant (``--model``), standing in for the data below and
        above their band in the Nyquist count.
    held : bool
        The model was identified from data measured through the loop's D/A and A/D
        (``fit.sampled: true``): it already holds the hold and the loop's delay, and a digital
        loop adds neither (:func:`optnano.tune.measured.held_model_plant`).
    """

    name: str
    model: Plant | None = None
    band_hz: tuple[float, float] | None = None
    data: DataPlant | None = None
    stand_in: Plant | None = None
    held: bool = False

    @property
    def on_data(self) -> bool:
        return self.data is not None


def model_band(doc: Mapping[str, Any], source: str = "") -> tuple[float, float] | None:
    """The fitted band ``fit.band_hz`` of a model document (Hz), or None if it has none.

    Raises
    ------
    ModelError
        A ``band_hz`` that is not two increasing positive numbers.
    """
    fit = doc.get("fit")
    if not isinstance(fit, Mapping) or fit.get("band_hz") is None:
        return None
    b = fit["band_hz"]
    w = f"{source}: " if source else ""
    ok = (isinstance(b, list) and len(b) == 2
          and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in b))
    if not ok or not (0 < float(b[0]) < float(b[1]) < np.inf):
        raise ModelError(f"{w}field fit.band_hz must be [low, high] in Hz with 0 < low < high "
                         f"(received {b!r}).")
    return float(b[0]), float(b[1])


def is_model_document(path: str | os.PathLike[str]) -> bool:
    """True when ``path`` is a JSON file (by suffix or first character)."""
    p = Path(path)
    if p.suffix.lower() == ".json":
        return True
    if p.suffix.lower() in _DATA_SUFFIXES or not p.is_file():
        return False
    with open(p, "rb") as fh:
        head = fh.read(64).lstrip()
    return head[:1] == b"{"


def _read_data(text: str) -> tuple[FRF, bool]:
    """An FRF file, or ``FOLDER:y/u`` of a MIMO FRF folder, and whether it was measured
    through the loop (``# sampled: true``)."""
    from optnano.frf.reader import read_frf_file

    frf = read_frf_file(text).frf
    frf.source = text
    return frf, bool(frf.sampled)


def load_plant_arg(text: str, axis: str | None = None, poles_at_zero: int | None = None,
                   pole_model: Plant | None = None) -> PlantArg:
    """Read one ``--plant``.

    Parameters
    ----------
    text : str
        A model document, an FRF file or ``FOLDER:y/u``.
    axis : str, optional
        The axis of a coupled model document.
    poles_at_zero : int, optional
        For data: the plant's poles at s = 0.
    pole_model : Plant, optional
        For data: a model of the plant, whose poles at s = 0 and right of the axis the data's
        plant has (``poles_at_zero`` overrides the poles at zero), and which stands in for the
        data below and above their band in the Nyquist count.
    """
    if is_model_document(text):
        from optnano.jsonable import read_json
        from optnano.linsys.mimo import load_axis_plant

        plant = load_axis_plant(text, axis)
        doc = read_json(text, "a model document (model.json)")
        band = model_band(doc, text) if isinstance(doc, Mapping) else None
        held = is_held_document(doc)
        return PlantArg(f"{text}[{axis}]" if axis else text, model=plant, band_hz=band, held=held)
    frf, sampled = _read_data(text)
    n0, nu = boundary_poles(pole_model) if pole_model is not None else (0, 0)
    if poles_at_zero is not None:
        n0 = int(poles_at_zero)
    return PlantArg(text, data=DataPlant(frf, text, sampled, n0, nu), stand_in=pole_model)

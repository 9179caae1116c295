"""The plants the tuner's search designs on: the plants given, their common sign taken out
(:mod:`optnano.tune.sign`), and for the sliding-mode structure the nominal and the 8 corners of
its parameter box in place of the first plant."""

from __future__ import annotations

from typing import Any, Sequence

from optnano.errors import InputError
from optnano.plants.base import Plant
from optnano.tune.measured import is_measured
from optnano.tune.sign import common_sign, negated
from optnano.tune.structures import SmcSpec, Structure, smc_plants

__all__ = ["design_plants", "smc_corners"]


def design_plants(s: Structure, plants: list[Plant], plant_names: Sequence[str] | None,
                  bands: Sequence[tuple[float, float] | None] | None, smc: SmcSpec | None
                  ) -> tuple[int, list[Plant], list[str], Any, SmcSpec | None]:
    """The plants the search designs on: their common sign taken out (-1: designed on -P, the
    controller negated after), and for ``smc`` the nominal and the 8 corners of the bound box;
    with their names, bands and the smc spec.  Returns (sign, plants, names, bands, smc)."""
    names = list(plant_names) if plant_names is not None else [f"plant{i + 1}" for i in range(len(plants))]
    if len(names) != len(plants):
        raise InputError(f"{len(names)} plant names for {len(plants)} plants.")
    sign = common_sign(plants, names) if s is not Structure.SMC else 1
    if sign < 0:
        plants = [negated(p) for p in plants]
    if s is Structure.SMC and any(is_measured(p) for p in plants):
        raise InputError("structure smc is designed on an mbk model; tune it on a model of the "
                         "measured plant and check it on the data.")
    if s is Structure.SMC:
        smc, plants, bands, names = smc_corners(smc, plants, bands, names)
    return sign, plants, names, bands, smc


def smc_corners(smc: SmcSpec | None, plants: list[Plant],
                bands: Sequence[tuple[float, float] | None] | None, names: list[str]
                ) -> tuple[SmcSpec, list[Plant], Sequence[tuple[float, float] | None] | None,
                           list[str]]:
    """For ``smc``: the spec (from the first plant, an mbk model, when not given), and the
    plants, bands and names with the first plant replaced by the nominal and the 8 corners
    of the bound box."""
    if smc is None:
        if not plants:
            raise InputError("structure smc needs an mbk plant in `plants`.")
        smc = SmcSpec.from_plant(plants[0])
    delay = plants[0].delay_s if plants else 0.0
    corners = smc_plants(smc, delay)
    plants = [p for _, p in corners] + plants[1:]
    if bands is not None:
        bands = [bands[0]] * len(corners) + list(bands[1:])
    names = [f"{names[0] if names else 'smc'}:{n}" for n, _ in corners] + names[1:]
    return smc, plants, bands, names

"""The ``stage:`` section of a problem file, checked by :mod:`optnano.schema` at load.

Each value is written ``{value, unit, source}`` in the bundled problems (the unit is the
plant's input unit, V or A, or m for the position A/D; not converted).  The section becomes
:class:`~optnano.simulate.settings.StageSettings`, which checks every relation.
"""

from __future__ import annotations

import copy
import dataclasses
from dataclasses import dataclass
from typing import Any

from optnano.schema import quantity
from optnano.simulate.settings import StageSettings

__all__ = ["StageSection"]


@dataclass(frozen=True)
class ConverterSection:
    """``dac`` / ``adc``: word length, range [low, high], or one step (resolution)."""

    bits: int | None = None
    range: list[float] | None = quantity(None, None)
    resolution: float | None = quantity(None, None)


@dataclass(frozen=True)
class AmplifierSection:
    """``amplifier``: gain (output per D/A unit), output range, output noise RMS."""

    gain: float = quantity(None, 1.0)
    range: list[float] | None = quantity(None, None)
    noise_rms: float = quantity(None, 0.0)


@dataclass(frozen=True)
class HysteresisSection:
    """``hysteresis``: Bouc-Wen (n = 1) in the plant's input unit, and its major loop."""

    alpha: float = quantity(None, 0.0)
    beta_per_v: float = quantity(None, 0.0)
    gamma_per_v: float = quantity(None, 0.0)
    major_loop: list[float] | None = quantity(None, None)


@dataclass(frozen=True)
class CreepSection:
    """``creep``: logarithmic creep per decade, its reference time and span."""

    gamma: float = quantity(None, 0.0)
    t0_s: float = 0.1
    decades: float = quantity(None, 4.0)


@dataclass(frozen=True)
class WorkspaceSection:
    """``workspace``: each axis's position range [low, high], m, about the operating point's
    rest position (the trajectories' frame)."""

    x_m: list[float] | None = None
    y_m: list[float] | None = None


@dataclass(frozen=True)
class StageSection:
    """``stage``: the non-ideal stage ``optnano simulate`` and ``optnano run`` simulate."""

    operating_point: float = quantity(None, 0.0)
    dac: ConverterSection | None = None
    amplifier: AmplifierSection | None = None
    hysteresis: HysteresisSection | None = None
    creep: CreepSection | None = None
    adc: ConverterSection | None = None
    sensor_noise_rms: float = quantity(None, 0.0)
    workspace: WorkspaceSection | None = None

    def __post_init__(self) -> None:
        self.settings()  # every relation checked at load (InputError is a ValueError)

    def settings(self) -> StageSettings:
        """The typed settings of the simulator (built once per section: both are frozen)."""
        cached = self.__dict__.get("_settings")
        if cached is None:
            cached = self._build_settings()
            self.__dict__["_settings"] = cached  # not a field: equality and repr ignore it
        return cached  # type: ignore[no-any-return]

    def _build_settings(self) -> StageSettings:
        return StageSettings.from_dict(_plain(self), where="")

    def revised(self, **changes: Any) -> "StageSection":
        """``dataclasses.replace(self, **changes)``, its settings built from this section's
        with only the changed fields converted again (a sweep's point changes one
        sub-section).  The same checks as building the whole settings: each field of
        :meth:`StageSettings.from_dict` is converted from its own value alone, and the
        settings have no check across fields.

        Raises
        ------
        InputError
            A changed value the settings refuse (the message names the field as
            :meth:`settings` does).
        """
        converted = {}
        for name, value in changes.items():
            plain = _plain(value)
            converted[name] = (StageSettings.convert_field(name, plain) if plain is not None
                               else _DEFAULTS[name])
        settings = dataclasses.replace(self.settings(), **converted)
        new = copy.copy(self)  # frozen: the fields set as replace would, __post_init__'s
        for name, value in changes.items():  # one check (the settings) done above
            object.__setattr__(new, name, value)
        new.__dict__["_settings"] = settings
        return new


def _plain(v: Any) -> Any:
    """A section as the mapping :meth:`StageSettings.from_dict` reads (None fields left out)."""
    if dataclasses.is_dataclass(v) and not isinstance(v, type):
        return {f.name: _plain(getattr(v, f.name)) for f in dataclasses.fields(v)
                if getattr(v, f.name) is not None}
    return v


#: each settings field's default (a section field given as None)
_DEFAULTS = {f.name: getattr(StageSettings(), f.name) for f in dataclasses.fields(StageSettings)}

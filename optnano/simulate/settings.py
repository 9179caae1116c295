"""The non-ideal stage a problem file describes: its ``stage`` section, as typed settings.

The chain every command passes through, per axis (the controller's command ``u`` is in the
plant's input unit, V for the piezo stage, A for the voice-coil stage)::

    u + operating_point -> D/A (clip to range, quantise) -> amplifier (gain, noise, clip)
      -> hysteresis (Bouc-Wen, rate independent) -> creep (logarithmic) -> linear plant
    position + sensor noise -> A/D (clip, quantise) -> what the controller reads

Every field has a docstring with its unit; :meth:`StageSettings.from_dict` refuses unknown keys
and lists the known ones, like the other problem-file sections.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from optnano.errors import InputError
from optnano.settings_keys import refuse_unknown_keys

__all__ = ["ConverterSettings", "AmplifierSettings", "HysteresisSettings", "CreepSettings",
           "StageSettings"]


def _number(value: Any, where: str, low: float | None = None) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.number)):
        raise InputError(f"{where} must be a number (received {value!r}).")
    v = float(value)
    if not np.isfinite(v) or (low is not None and v < low):
        bound = f" >= {low:g}" if low is not None else ""
        raise InputError(f"{where} must be a finite number{bound} (received {value!r}).")
    return v


def _pair(value: Any, where: str) -> tuple[float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise InputError(f"{where} must be a pair [low, high] (received {value!r}).")
    lo, hi = (_number(v, where) for v in value)
    if not lo < hi:
        raise InputError(f"{where} must have low < high (received {value!r}).")
    return lo, hi


def _from_mapping(cls: Any, values: Any, where: str, convert: dict[str, Any]) -> Any:
    """``cls(**values)`` with every key converted; unknown keys refused with the known ones."""
    if not isinstance(values, Mapping):
        raise InputError(f"{where} must be a mapping (received {type(values).__name__}).")
    refuse_unknown_keys(values, [f.name for f in dataclasses.fields(cls)], where or "stage")
    out = {k: convert[k](v, f"{where}.{k}" if where else k) for k, v in values.items()
           if v is not None}
    return cls(**out)


@dataclass(frozen=True)
class ConverterSettings:
    """A D/A or A/D converter: clipping to ``range`` and quantisation to ``resolution``."""

    bits: int | None = None
    """Word length, bit (None: no quantisation unless ``resolution`` is given)."""
    range: tuple[float, float] = (-np.inf, np.inf)
    """Full-scale range [low, high] in the signal's unit (V for a D/A, m for a position A/D)."""
    resolution: float | None = None
    """One least-significant bit, signal unit; derived from ``bits`` and ``range`` if absent."""

    @property
    def lsb(self) -> float:
        """The quantisation step (0 for none), signal unit."""
        if self.resolution is not None:
            return float(self.resolution)
        if self.bits is None or not np.all(np.isfinite(self.range)):
            return 0.0
        return float((self.range[1] - self.range[0]) / 2.0 ** self.bits)

    @classmethod
    def from_dict(cls, values: Any, where: str) -> "ConverterSettings":
        def bits(v: Any, w: str) -> int:
            n = _number(v, w, 1)
            if not n.is_integer() or n > 32:
                raise InputError(f"{w} must be a whole number of bits, 1..32 (received {v!r}).")
            return int(n)

        return _from_mapping(cls, values, where, {
            "bits": bits, "range": _pair, "resolution": lambda v, w: _number(v, w, 0.0)})


@dataclass(frozen=True)
class AmplifierSettings:
    """The power amplifier between the D/A and the actuator."""

    gain: float = 1.0
    """Output per unit of D/A output (V/V for the piezo amplifier)."""
    range: tuple[float, float] = (-np.inf, np.inf)
    """Output range [low, high], output unit (V): the output clips there."""
    noise_rms: float = 0.0
    """White output noise, RMS over the Nyquist band of the loop, output unit."""

    @classmethod
    def from_dict(cls, values: Any, where: str) -> "AmplifierSettings":
        return _from_mapping(cls, values, where, {
            "gain": lambda v, w: _number(v, w, 1e-300), "range": _pair,
            "noise_rms": lambda v, w: _number(v, w, 0.0)})


@dataclass(frozen=True)
class HysteresisSettings:
    """Bouc-Wen hysteresis (n = 1) in the plant's input unit (V at the amplifier input):
    dh = alpha du - beta |du| h - gamma du |h|; the plant sees u - h, rescaled so that the
    major loop's secant gain is the linear plant's (see :mod:`optnano.simulate.hysteresis`)."""

    alpha: float = 0.0
    """Dimensionless gain of the input rate (0: no hysteresis)."""
    beta_per_v: float = 0.0
    """Coefficient of |du| h, 1/V."""
    gamma_per_v: float = 0.0
    """Coefficient of du |h|, 1/V."""
    major_loop: tuple[float, float] = (0.0, 9.9)
    """The input range [low, high] of the major loop whose secant gain is preserved, V."""

    @classmethod
    def from_dict(cls, values: Any, where: str) -> "HysteresisSettings":
        out = _from_mapping(cls, values, where, {
            "alpha": lambda v, w: _number(v, w, 0.0), "beta_per_v": lambda v, w: _number(v, w, 0.0),
            "gamma_per_v": _number, "major_loop": _pair})
        if out.alpha > 0 and (out.beta_per_v + out.gamma_per_v <= 0
                              or out.beta_per_v < abs(out.gamma_per_v)):
            raise InputError(f"{where}: Bouc-Wen needs beta_per_v + gamma_per_v > 0 and "
                             f"beta_per_v >= |gamma_per_v| (received {out.beta_per_v}, "
                             f"{out.gamma_per_v}).")
        return out


@dataclass(frozen=True)
class CreepSettings:
    """Logarithmic creep x(t) = x(t0) (1 + gamma log10(t / t0)) after a step, realised as a bank
    of first-order elements (linear, so the sampling stays exact)."""

    gamma: float = 0.0
    """Creep per decade of time (dimensionless; 0.01-0.02 for piezo stacks; 0: none)."""
    t0_s: float = 0.1
    """Reference time of the law, s."""
    decades: float = 4.0
    """Decades of time after t0 over which the law holds, > 0."""

    @classmethod
    def from_dict(cls, values: Any, where: str) -> "CreepSettings":
        return _from_mapping(cls, values, where, {
            "gamma": lambda v, w: _number(v, w, 0.0), "t0_s": lambda v, w: _number(v, w, 1e-9),
            "decades": lambda v, w: _number(v, w, 0.5)})


def _workspace(values: Any, where: str) -> dict[str, tuple[float, float]]:
    """``{x_m: [low, high], y_m: [low, high]}`` -> ``{"x": (low, high), ...}`` (m)."""
    if not isinstance(values, Mapping):
        raise InputError(f"{where} must be a mapping of AXIS_m: [low, high] (received "
                         f"{type(values).__name__}).")
    out = {}
    for key, pair in values.items():
        if pair is None:
            continue
        if not (isinstance(key, str) and key.endswith("_m") and len(key) > 2):
            raise InputError(f"{where}.{key}: expected a field AXIS_m (x_m, y_m) holding the "
                             "axis's position range [low, high] in m.")
        out[key[:-2]] = _pair(pair, f"{where}.{key}")
    return out


@dataclass(frozen=True)
class StageSettings:
    """The non-ideal stage of a problem file (section ``stage``); defaults are ideal."""

    operating_point: float = 0.0
    """Command at rest, plant-input unit (V): the references are deviations from the position
    it gives, so that both directions of a move stay inside the amplifier's range."""
    dac: ConverterSettings = field(default_factory=ConverterSettings)
    """The D/A converter, in the plant's input unit."""
    amplifier: AmplifierSettings = field(default_factory=AmplifierSettings)
    """The amplifier."""
    hysteresis: HysteresisSettings = field(default_factory=HysteresisSettings)
    """Actuator hysteresis."""
    creep: CreepSettings = field(default_factory=CreepSettings)
    """Actuator creep."""
    adc: ConverterSettings = field(default_factory=ConverterSettings)
    """The position A/D converter, m (range about the operating point)."""
    sensor_noise_rms: float = 0.0
    """White position-sensor noise, RMS, m."""
    workspace: dict[str, tuple[float, float]] = field(default_factory=dict)
    """Axis -> the position range [low, high] the mechanism reaches, m, in the trajectories'
    frame (0 at the operating point's rest position): a reference outside it is refused."""

    @classmethod
    def known_keys(cls) -> tuple[str, ...]:
        """The field names, in order."""
        return tuple(f.name for f in dataclasses.fields(cls))

    @classmethod
    def from_dict(cls, values: Any, where: str = "stage") -> "StageSettings":
        """Settings from a mapping (values already unwrapped from ``{value, unit, source}``).

        Raises
        ------
        InputError
            An unknown key (the message lists the known ones) or a value out of range.
        """
        return _from_mapping(cls, values, where, _STAGE_FIELDS)

    @classmethod
    def convert_field(cls, name: str, value: Any, where: str = "") -> Any:
        """One field's value as :meth:`from_dict` converts it (``where``: the enclosing
        path, as given to :meth:`from_dict`).

        Raises
        ------
        InputError
            The value is out of range (or ``name`` is not a field).
        """
        if name not in _STAGE_FIELDS:
            refuse_unknown_keys({name: value}, list(cls.known_keys()), where or "stage")
        return _STAGE_FIELDS[name](value, f"{where}.{name}" if where else name)

    def ideal(self) -> "StageSettings":
        """The same operating point (and workspace, a limit of the mechanism) with every
        non-ideal effect off."""
        return StageSettings(operating_point=self.operating_point,
                             amplifier=AmplifierSettings(gain=self.amplifier.gain),
                             workspace=dict(self.workspace))

    def actuator_range(self) -> tuple[float, float]:
        """The commands the D/A and the amplifier pass unclipped, [low, high], plant-input
        unit, absolute (the operating point included): the D/A range and the amplifier's
        output range over its gain."""
        lo, hi = self.dac.range
        g = self.amplifier.gain
        a_lo, a_hi = self.amplifier.range
        return max(lo, a_lo / g), min(hi, a_hi / g)


#: how :meth:`StageSettings.from_dict` converts each field (each from its own value alone)
_STAGE_FIELDS: dict[str, Any] = {
    "operating_point": _number, "dac": ConverterSettings.from_dict,
    "amplifier": AmplifierSettings.from_dict, "hysteresis": HysteresisSettings.from_dict,
    "creep": CreepSettings.from_dict, "adc": ConverterSettings.from_dict,
    "sensor_noise_rms": lambda v, w: _number(v, w, 0.0),
    "workspace": _workspace}

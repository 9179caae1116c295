"""The stage's sensor noise and actuator range, as the tuner's default design bounds need them.

The command noise an engineer accepts is judged against what the stage has: the RMS of the
sensor's noise (its white noise and its quantisation step q, RMS q / sqrt(12), together) and
the actuator's range (the largest |command|).  A problem states them in ``tune``
(``sensor_noise_rms``, ``sensor_quantisation``, ``command_range``, each with its source), or
in ``stage`` (``sensor_noise_rms``, ``adc.resolution`` or ``adc.range`` over ``2^adc.bits``,
``dac.range``); ``tune`` wins where both do.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["StageSensor", "stage_sensor"]


@dataclass(frozen=True)
class StageSensor:
    """What the default command-noise bound is judged against.

    Attributes
    ----------
    noise_rms : float or None
        RMS of the sensor's noise, sensor units (white noise and quantisation together).
    command_range : float or None
        The actuator's range, command units (the largest |command|).
    source : str
        Where both came from, in words.
    """

    noise_rms: float | None
    command_range: float | None
    source: str


def _adc_step(adc: Any) -> float | None:
    """The A/D's step: its resolution, or its range over 2^bits."""
    if adc is None:
        return None
    if adc.resolution:
        return float(adc.resolution)
    if adc.range and adc.bits:
        return float(adc.range[1] - adc.range[0]) / 2.0 ** int(adc.bits)
    return None


def stage_sensor(problem: Any) -> StageSensor:
    """The sensor's noise and the actuator's range of ``problem`` (None where it states none)."""
    tune, stage = problem.section("tune"), problem.section("stage")
    where = []
    white = tune.sensor_noise_rms if tune is not None else None
    step = tune.sensor_quantisation if tune is not None else None
    rng = tune.command_range if tune is not None else None
    if white is not None or step is not None:
        where.append("tune.sensor_noise_rms/sensor_quantisation")
    elif stage is not None:
        white, step = float(stage.sensor_noise_rms or 0.0), _adc_step(stage.adc)
        where.append("stage.sensor_noise_rms and stage.adc")
    if rng is not None:
        where.append("tune.command_range")
    elif stage is not None and stage.dac is not None and stage.dac.range:
        lo, hi = stage.dac.range
        rng = float(max(abs(lo), abs(hi)))
        where.append("stage.dac.range")
    var = (white or 0.0) ** 2 + ((step or 0.0) ** 2) / 12.0
    noise = float(np.sqrt(var)) if var > 0 else None
    return StageSensor(noise, float(rng) if rng else None, ", ".join(where) or "none stated")

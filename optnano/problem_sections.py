"""The typed sections of a problem file (``optnano.problem/1``), checked by :mod:`optnano.schema`.

One frozen dataclass per section (and per plant type); a field's SI unit is declared with
:func:`~optnano.schema.quantity` or read from its name (``fmin_hz`` is in Hz).  Relations
between fields are checked in ``__post_init__``.  Sections defined elsewhere (the simulator's
stage, MPC) are dataclasses of the same kind, registered with
:func:`optnano.problem.register_section`.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from enum import Enum
from typing import Any

from optnano.schema import quantity

__all__ = ["PlantType", "TunePlant", "FrfSection", "IdentifySection", "TuneSection",
           "ExportSection", "MbkAxisSection", "MbkPlantSection", "Coupled2dofPlantSection",
           "XyLumpedPlantSection", "TfPlantSection", "MeasuredPlantSection", "PLANT_SECTIONS",
           "EXPORT_FORMATS", "ESTIMATE_KEYS"]

EXPORT_FORMATS = ("c", "json", "toml", "csv")


class PlantType(str, Enum):
    """How the ``plant`` section builds the true plant."""

    COUPLED2DOF = "coupled2dof"
    MBK = "mbk"
    XY_LUMPED = "xy-lumped"
    TF = "tf"
    MEASURED = "measured"  #: no model: the plant is what ``frf.estimate`` / ``frf.file`` measured


class TunePlant(str, Enum):
    """Entries of ``tune.plants``: the identified model, or every true plant of the problem."""

    IDENTIFIED = "identified"
    PHYSICAL = "physical"
    MEASURED = "measured"  #: the measured FRF itself (the loop on the data)


@dataclass(frozen=True)
class FrfSection:
    """``frf``: where the frequency-response data comes from."""

    synth: dict[str, Any] | None = None
    """Synthetic data settings (the keys of :class:`optnano.frf.settings.SynthSettings`)."""
    file: str | None = None
    """A measured FRF file, relative to the problem file."""
    quantity: str | None = None
    """What the file's response measures (displacement, velocity, acceleration)."""
    estimate: dict[str, Any] | None = None
    """Raw time series to estimate the FRF from (the keys of :data:`ESTIMATE_KEYS`, as
    ``optnano frf estimate`` takes them; ``files`` relative to the problem file)."""

    def __post_init__(self) -> None:
        given = [k for k in ("synth", "file", "estimate") if getattr(self, k) is not None]
        if len(given) > 1:
            raise ValueError(f"give one of synth, file, estimate (received {', '.join(given)}).")


@dataclass(frozen=True)
class IdentifySection:
    """``identify``: the model fitted to the data."""

    model: str = "mbk"
    """Model name: mbk, modes:N, modes:auto, tf:NZ/NP, each optionally +delay."""
    quantity: str | None = None
    """What the data measures."""
    fmin_hz: float | None = None
    """Lowest frequency used, Hz."""
    fmax_hz: float | None = None
    """Highest frequency used, Hz."""
    method: str = "fit"
    """fit (IPOPT) or resonance (the seeds' eq. (8) estimate)."""
    allow_unstable: bool = False
    """tf models: allow right-half-plane poles."""
    accept_poor_fit: bool = False
    """Keep a fit that fails the goodness-of-fit gate."""

    def __post_init__(self) -> None:
        for name in ("fmin_hz", "fmax_hz"):
            v = getattr(self, name)
            if v is not None and v <= 0:
                raise ValueError(f"{name} must be > 0 Hz (received {v!r}).")
        if self.fmin_hz is not None and self.fmax_hz is not None and self.fmin_hz >= self.fmax_hz:
            raise ValueError(f"expected fmin_hz < fmax_hz (received {self.fmin_hz!r}, "
                             f"{self.fmax_hz!r}).")


@dataclass(frozen=True)
class TuneSection:
    """``tune``: the controller structure, the margins it must meet and the loop."""

    structure: str = "lag-lead"
    """lag-lead, pid, lag-lead+notch, smc, or a composition of loop-shaping blocks
    (``integrator+lead+notch+lowpass``, as ``optnano tune --structure`` takes)."""
    gm_db: float = quantity("dB", 6.0)
    """Lowest gain margin, dB."""
    pm_deg: float = quantity("deg", 45.0)
    """Lowest phase margin, deg."""
    ms_db: float | None = quantity("dB", None)
    """Highest peak sensitivity, dB."""
    ts_s: float | None = None
    """Sample period of the digital controller, s."""
    objective: str = "max-crossover"
    """max-crossover, max-integral-gain, min-noise or max-rejection@HZ."""
    plants: list[TunePlant] = field(default_factory=lambda: [TunePlant.IDENTIFIED])
    """The plants the controller must hold on."""
    bandwidth_hz: float | None = None
    """Lowest closed-loop bandwidth, Hz."""
    integral_corner: float | None = quantity("1", 0.05)
    """Lowest integral corner f_i = K_i / min |C| (up to the crossover) as a fraction of the
    crossover (null: none); every structure with an integrator but smc
    (docs/default-objective.md)."""
    lf_sensitivity_db: float | None = quantity("dB", -20.0)
    """Highest |S| at the crossover / 20, dB (null: none); every structure but smc."""
    sensor_noise_rms: float | None = quantity(None, None)
    """RMS of the sensor's noise, sensor units (default: from ``stage``)."""
    sensor_quantisation: float | None = quantity(None, None)
    """The sensor's quantisation step, sensor units (default: from ``stage.adc``)."""
    command_range: float | None = quantity(None, None)
    """The actuator's range, command units (the largest |command|; default: from
    ``stage.dac``): the command noise is bounded by 1 % of it."""
    max_command_noise: float | None = quantity(None, None)
    """Highest RMS command from the sensor's noise, command units (default: 1 % of
    ``command_range``)."""

    def __post_init__(self) -> None:
        from optnano.errors import InputError
        from optnano.tune import Objective, Structure
        from optnano.tune.structures import make_structure

        fixed = [str(m.value) for m in Structure if m is not Structure.COMPOSITION]
        if str(self.structure).lower() not in fixed:
            try:  # a composition of loop-shaping blocks, as optnano tune --structure takes
                make_structure(str(self.structure))
            except InputError as exc:
                raise ValueError(f"structure is {self.structure!r}: neither one of "
                                 f"{', '.join(fixed)} nor a composition of blocks joined by '+' "
                                 f"(e.g. integrator+lead+notch+lowpass; {exc})") from None
        try:
            Objective.parse_with_frequency(str(self.objective))
        except InputError:
            raise ValueError(f"objective is {self.objective!r}; expected one of max-crossover, "
                             "max-integral-gain, min-noise, or max-rejection@HZ (the lowest "
                             "|S| at HZ, e.g. max-rejection@50).") from None
        from optnano.tune.spec import margin_problem

        problem = margin_problem(self.gm_db, self.pm_deg, self.ms_db, self.bandwidth_hz)
        if problem is not None:  # the whole file is checked at load, before any step runs
            raise ValueError(problem)
        if not self.plants:
            raise ValueError("plants must not be empty (identified, physical).")
        if self.ts_s is not None and self.ts_s <= 0:
            raise ValueError(f"ts_s must be > 0 s (received {self.ts_s!r}).")


@dataclass(frozen=True)
class ExportSection:
    """``export``: the files written for a real-time controller."""

    formats: list[str] = field(default_factory=lambda: ["c", "json"])
    """Any of c, json, toml, csv."""
    name: str = "optnano_ctrl"
    """The C identifier of the controller."""

    def __post_init__(self) -> None:
        bad = [f for f in self.formats if f not in EXPORT_FORMATS]
        if bad:
            raise ValueError(f"formats must be a list of {', '.join(EXPORT_FORMATS)} "
                             f"(received {self.formats!r}).")
        if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", self.name):
            raise ValueError(f"name must be a C identifier (received {self.name!r}).")


# -- plant sections ---------------------------------------------------------------------------

@dataclass(frozen=True)
class MbkAxisSection:
    """One m-b-k axis: either ``m, b, k`` or the resonance form."""

    first_resonance_hz: float | None = None
    """Undamped natural frequency, Hz."""
    damping_ratio: float | None = quantity("1", None)
    """Damping ratio, 1."""
    static_gain_m_per_v: float | None = None
    """Static gain 1/k, m/V."""
    m: float | None = quantity("kg", None)
    """Mass, kg."""
    b: float | None = quantity("N*s/m", None)
    """Damping, N s/m."""
    k: float | None = quantity("N/m", None)
    """Stiffness, N/m."""


@dataclass(frozen=True)
class MbkPlantSection(MbkAxisSection):
    """``plant`` of type mbk."""

    type: str = "mbk"
    delay_s: float = 0.0
    """Transport delay, s."""


@dataclass(frozen=True)
class Coupled2dofPlantSection:
    """``plant`` of type coupled2dof: two m-b-k axes coupled at the output."""

    type: str
    x: MbkAxisSection
    y: MbkAxisSection
    primary_axis: str = "x"
    """The axis the pipeline identifies and tunes (x or y)."""
    c_xy: float = quantity("1", 0.0)
    """Output coupling of x from y, 1."""
    c_yx: float = quantity("1", 0.0)
    """Output coupling of y from x, 1."""
    compensation_c_xy: float | None = quantity("1", None)
    """The x-from-y ratio eq. (10)'s compensation matrix uses (measured), 1; default c_xy."""
    compensation_c_yx: float | None = quantity("1", None)
    """The y-from-x ratio eq. (10)'s compensation matrix uses (measured), 1; default c_yx."""

    def __post_init__(self) -> None:
        if self.primary_axis not in ("x", "y"):
            raise ValueError(f"primary_axis must be x or y (received {self.primary_axis!r}).")


@dataclass(frozen=True)
class XyLumpedPlantSection:
    """``plant`` of type xy-lumped: the XY seed's 5-DOF lumped model (defaults: the seed's)."""

    type: str
    input: str = "current"
    """current (the seed's P(s), m/A) or force (the mechanism, m/N)."""
    y_ms_m: float | list[float] = 0.0
    """Y offset(s) of the motion stage, m: one plant per offset."""
    mass_stage_kg: float | None = None
    mass_voice_coil_kg: float | None = None
    mass_motion_stage_kg: float | None = None
    beam_length_m: float | None = None
    beam_thickness_m: float | None = None
    beam_height_m: float | None = None
    youngs_modulus_pa: float | None = None
    actuator_constant_n_per_a: float | None = None
    zeta_rigid: float | None = quantity("1", None)
    zeta_flex: float | None = quantity("1", None)
    include_axial_load: bool = True


@dataclass(frozen=True)
class TfPlantSection:
    """``plant`` of type tf: num(s)/den(s), descending powers of s."""

    type: str
    num: list[float]
    den: list[float]
    delay_s: float = 0.0
    """Transport delay, s."""


@dataclass(frozen=True)
class MeasuredPlantSection:
    """``plant`` of type measured: no model of the plant; the run estimates its FRF from the
    time series of ``frf.estimate`` (or reads ``frf.file``), identifies it, and tunes on the
    identified model and, with ``tune.plants: [..., measured]``, on the data themselves."""

    type: str
    poles_at_zero: int = 0
    """The plant's poles at s = 0 (a free rotor: 1 with friction, 2 without), which the data
    cannot show: the Nyquist count on the data needs them."""
    unstable_poles: int = 0
    """The plant's poles right of the imaginary axis."""

    def __post_init__(self) -> None:
        for name in ("poles_at_zero", "unstable_poles"):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v < 0:
                raise ValueError(f"{name} must be a whole number >= 0 (received {v!r}).")


#: the keys of ``frf.estimate`` (``files``, ``input`` and ``output`` required)
ESTIMATE_KEYS = ("files", "input", "output", "channel", "method", "period", "transient_periods",
                 "fs_hz", "fmin_hz", "fmax_hz", "units", "quantity", "sampled", "nperseg",
                 "overlap", "window", "lines_from", "leftover")


#: plant.type -> its section
PLANT_SECTIONS: dict[PlantType, type] = {
    PlantType.COUPLED2DOF: Coupled2dofPlantSection, PlantType.MBK: MbkPlantSection,
    PlantType.XY_LUMPED: XyLumpedPlantSection, PlantType.TF: TfPlantSection,
    PlantType.MEASURED: MeasuredPlantSection,
}

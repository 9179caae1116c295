"""Design bounds in the engineer's terms, beside the margins, and their verified figures.

* ``max_command_noise`` (V rms): the RMS command u = -C S n that white sensor noise n of RMS
  ``sensor_noise`` (or the sensor's quantisation step q, RMS q / sqrt(12)) produces.  A digital
  loop: n is white over 0 .. Nyquist (a sampled sequence), var u = sigma^2 * mean |C S|^2 over
  the band; an analogue loop: n white over 0 .. the design range's top frequency.
* ``min_lf_gain_db`` at ``min_lf_gain_hz``: |C| at that frequency at least this (the integral
  action an engineer can live with: the error left after a move or under a constant
  disturbance shrinks with it).
* ``max_c_db`` above ``max_c_above_hz``: peak |C| above that frequency at most this.
* ``rejection_hz``: the frequency of the ``max-rejection`` objective (lowest |S| there).
* ``min_integral_corner``: the integral corner f_i = K_i / min |C| at least this fraction of
  the crossover f_c (K_i = lim s C(s), s -> 0; min |C| the controller's lowest gain between
  1e-3 f_c and f_c, its proportional level: below f_i the integral action outweighs it, and an
  error left under a constant disturbance decays with it).  A controller without an integrator has no integral corner: the bound does not apply
  (``integral_corner_ratio`` is then None).
* ``max_lf_sensitivity_db``: |S| at f_c / 20 (:data:`LF_SENSITIVITY_AT`) at most this, worst
  plant: the loop's gain a factor 20 below the crossover; -20 dB is |L| >= 10 there (a pure
  integral loop through f_c has |L| = 20 there, -26 dB).

:func:`design_figures` evaluates all of them for a verified controller (exact loop, dense
uniform grid for the noise); :func:`level_limits` gives the global stage's exact gain-level
limits per shape for the two |C| bounds.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any, Sequence

import numpy as np

from optnano.errors import InputError

__all__ = ["DesignBounds", "LF_SENSITIVITY_AT", "ENGINEER_DEFAULTS", "EngineerDefaults",
           "with_engineer_defaults", "design_figures", "integral_corner_hz", "noise_points", "NOISE_POINTS"]

#: points of the uniform grid over 0 .. Nyquist (or the design top) for the command noise
NOISE_POINTS = 4096
#: where the low-frequency sensitivity bound is read, a fraction of the crossover (f_c / 20)
LF_SENSITIVITY_AT = 0.05


def _positive(name: str, v: float | None) -> None:
    if v is not None and not (np.isfinite(v) and v > 0):
        raise InputError(f"{name} must be a positive finite number (received {v!r}).")


@dataclass(frozen=True)
class DesignBounds:
    """Bounds beside the margins (all optional) and the max-rejection frequency.

    Attributes
    ----------
    max_command_noise : float or None
        Upper bound on the RMS command from the sensor noise, command units (V).
    sensor_noise : float or None
        RMS of white sensor noise, sensor units (m, rad).
    quantisation : float or None
        The sensor's quantisation step, sensor units (noise RMS q / sqrt(12)).
    min_lf_gain_db, min_lf_gain_hz : float or None
        Lower bound on |C| (dB of command per sensor unit) at that frequency (Hz).
    max_c_db, max_c_above_hz : float or None
        Upper bound on |C| (dB) at every frequency above ``max_c_above_hz`` (Hz).
    rejection_hz : float or None
        Frequency of the ``max-rejection`` objective, Hz.
    min_integral_corner : float or None
        Lowest integral corner f_i / f_c (a fraction of the worst-case crossover, 0 < r < 1);
        applies to controllers with an integrator.
    max_lf_sensitivity_db : float or None
        Highest worst-case |S| (dB, < 0) at f_c / 20.
    """

    max_command_noise: float | None = None
    sensor_noise: float | None = None
    quantisation: float | None = None
    min_lf_gain_db: float | None = None
    min_lf_gain_hz: float | None = None
    max_c_db: float | None = None
    max_c_above_hz: float | None = None
    rejection_hz: float | None = None
    min_integral_corner: float | None = None
    max_lf_sensitivity_db: float | None = None

    def __post_init__(self) -> None:
        for name in ("max_command_noise", "sensor_noise", "quantisation", "min_lf_gain_hz",
                     "max_c_above_hz", "rejection_hz", "min_integral_corner"):
            _positive(name, getattr(self, name))
        r = self.min_integral_corner
        if r is not None and not r < 1.0:
            raise InputError("`min_integral_corner` is a fraction of the crossover, 0 < r < 1 "
                             f"(received {r!r}).")
        s = self.max_lf_sensitivity_db
        if s is not None and not (np.isfinite(s) and s < 0):
            raise InputError("`max_lf_sensitivity_db` is a level of |S| below 0 dB "
                             f"(received {s!r}).")
        if self.sensor_noise is not None and self.quantisation is not None:
            raise InputError("give the sensor noise or its quantisation step, not both.")
        if self.max_command_noise is not None and self.noise_rms is None:
            raise InputError("a bound on the command noise needs the sensor noise (its RMS) or "
                             "the sensor's quantisation step.")
        for db, hz, what in ((self.min_lf_gain_db, self.min_lf_gain_hz, "min_lf_gain"),
                             (self.max_c_db, self.max_c_above_hz, "max_c")):
            if (db is None) != (hz is None):
                raise InputError(f"{what} needs both a level (dB) and a frequency (Hz).")
            if db is not None and not np.isfinite(db):
                raise InputError(f"{what} level must be finite (received {db!r}).")

    @property
    def noise_rms(self) -> float | None:
        """RMS of the sensor noise (sensor units), from the noise or the quantisation step."""
        if self.sensor_noise is not None:
            return float(self.sensor_noise)
        if self.quantisation is not None:
            return float(self.quantisation) / np.sqrt(12.0)
        return None

    @property
    def bounded(self) -> bool:
        """Whether any bound beyond the margins is asked for."""
        return any(v is not None for v in (self.max_command_noise, self.min_lf_gain_db,
                                           self.max_c_db, self.min_integral_corner,
                                           self.max_lf_sensitivity_db))

    def text(self) -> list[str]:
        """Each bound asked for, in words (``"|C| >= 130 dB at 1 Hz"``; empty: none)."""
        out = []
        if self.min_lf_gain_db is not None and self.min_lf_gain_hz is not None:
            out.append(f"|C| >= {self.min_lf_gain_db:g} dB at {self.min_lf_gain_hz:g} Hz")
        if self.max_c_db is not None and self.max_c_above_hz is not None:
            out.append(f"|C| <= {self.max_c_db:g} dB above {self.max_c_above_hz:g} Hz")
        if self.max_command_noise is not None:
            out.append(f"command noise <= {self.max_command_noise:g} rms")
        if self.min_integral_corner is not None:
            out.append(f"integral corner >= {self.min_integral_corner:g} x the crossover")
        if self.max_lf_sensitivity_db is not None:
            out.append(f"|S| <= {self.max_lf_sensitivity_db:g} dB at the crossover / 20")
        return out

    def to_dict(self) -> dict[str, float]:
        """The gains document's ``constraints`` additions (only what was given)."""
        out = {}
        for name in ("max_command_noise", "sensor_noise", "quantisation", "min_lf_gain_db",
                     "min_lf_gain_hz", "max_c_db", "max_c_above_hz", "rejection_hz",
                     "min_integral_corner", "max_lf_sensitivity_db"):
            v = getattr(self, name)
            if v is not None:
                out[name] = float(v)
        return out


@dataclass(frozen=True)
class EngineerDefaults:
    """The bounds ``optnano tune`` and ``optnano run`` put on a design unless told otherwise
    (docs/default-objective.md says why these levels).

    Attributes
    ----------
    integral_corner : float
        Lowest integral corner f_i / f_c (f_i = K_i / min |C| up to the crossover): 1/20.
    lf_sensitivity_db : float
        Highest |S| at f_c / 20, dB: -20 (|L| >= 10 there).
    noise_share : float
        Highest RMS command from the sensor's noise, as a fraction of the actuator's range
        (its largest |command|): 1 %.
    """

    integral_corner: float = 0.05
    lf_sensitivity_db: float = -20.0
    noise_share: float = 0.01


#: the one place of the default levels
ENGINEER_DEFAULTS = EngineerDefaults()


def with_engineer_defaults(bounds: DesignBounds, command_range: float | None = None,
                           integral: bool = True,
                           defaults: EngineerDefaults = ENGINEER_DEFAULTS) -> DesignBounds:
    """``bounds`` with every engineer's bound it does not set given its default.

    Parameters
    ----------
    bounds : DesignBounds
        What was asked (a field that is set is kept).
    command_range : float, optional
        The actuator's range, command units (the largest |command|); with the sensor's noise
        in ``bounds`` the command noise is bounded by ``noise_share`` of it.
    integral : bool
        Whether to fill the integral-corner and low-frequency sensitivity bounds.
    """
    out = bounds
    if integral and out.min_integral_corner is None:
        out = replace(out, min_integral_corner=defaults.integral_corner)
    if integral and out.max_lf_sensitivity_db is None:
        out = replace(out, max_lf_sensitivity_db=defaults.lf_sensitivity_db)
    if (out.max_command_noise is None and out.noise_rms is not None and command_range
            and command_range > 0):
        out = replace(out, max_command_noise=defaults.noise_share * float(command_range))
    return out


def noise_points(ts_s: float | None, top_rad_s: float) -> tuple[np.ndarray, float]:
    """(midpoints of a uniform grid, rad/s; the band's top, rad/s) of the noise integral."""
    top = np.pi / ts_s if ts_s else float(top_rad_s)
    w = (np.arange(NOISE_POINTS) + 0.5) * (top / NOISE_POINTS)
    return w, top


def command_noise(c_resp: np.ndarray, p_loop: Sequence[np.ndarray], sigma: float) -> float:
    """Worst-case (over plants) RMS command of white sensor noise of RMS ``sigma`` (uniform
    grid responses: the controller ``c_resp`` and each plant as the controller sees it)."""
    worst = 0.0
    for pl in p_loop:
        cs = c_resp / (1.0 + c_resp * pl)
        worst = max(worst, float(sigma * np.sqrt(np.mean(np.abs(cs) ** 2))))
    return worst


def design_figures(bounds: DesignBounds, c_of_w: Any, responses: Any, ts_s: float | None,
                   top_rad_s: float, crossover_hz: float | None = None,
                   integrators: int = 0, w_min_rad_s: float | None = None,
                   lf_judged: Sequence[bool] | None = None) -> dict[str, Any]:
    """The verified design figures and which bounds they meet.

    Parameters
    ----------
    bounds : DesignBounds
        What was asked.
    c_of_w : callable
        w (rad/s) -> C(j w) as it runs (the discrete controller's response when digital).
    responses : callable
        w (rad/s) -> list of each plant's loop response (as the controller sees it).
    ts_s, top_rad_s : float
        Sample time (None: analogue) and the design range's top (rad/s).
    crossover_hz : float, optional
        The verified worst-case (lowest) crossover, Hz: the integral corner is read against it.
    integrators : int
        The controller's poles at s = 0 (the integral corner is defined for one or more).
    w_min_rad_s : float, optional
        The design range's lowest frequency, rad/s: the controller's lowest gain below the
        crossover is sought above it.
    lf_judged : sequence of bool, optional
        Per plant: whether |S| at f_c / 20 is read on it (default every plant).

    Returns
    -------
    dict
        ``command_noise`` (RMS per unit sensor-noise RMS, and with the noise given),
        ``lf_gain_db``, ``max_c_db``, ``rejection_db`` (|S| at the rejection frequency, worst
        plant), ``integral_corner_hz`` and ``integral_corner_ratio`` (f_i and f_i / f_c),
        ``misses`` (what fails, in words) and ``shortfall`` (summed relative misses).
    """
    out: dict[str, Any] = {"misses": [], "shortfall": 0.0}
    w, _ = noise_points(ts_s, top_rad_s)
    per_unit = command_noise(c_of_w(w), responses(w), 1.0)
    out["command_noise_per_unit"] = per_unit
    if bounds.noise_rms is not None:
        out["command_noise_rms"] = per_unit * bounds.noise_rms
        if bounds.max_command_noise is not None and out["command_noise_rms"] > bounds.max_command_noise:
            out["misses"].append(f"command noise {out['command_noise_rms']:.4g} rms > "
                                 f"{bounds.max_command_noise:.4g}")
            out["shortfall"] += float(np.log(out["command_noise_rms"] / bounds.max_command_noise))
    if bounds.min_lf_gain_hz is not None:
        g = float(20 * np.log10(abs(c_of_w(np.array([2 * np.pi * bounds.min_lf_gain_hz]))[0])))
        out["lf_gain_db"] = g
        if bounds.min_lf_gain_db is not None and g < bounds.min_lf_gain_db:
            out["misses"].append(f"|C| {g:.2f} dB at {bounds.min_lf_gain_hz:g} Hz < "
                                 f"{bounds.min_lf_gain_db:g} dB")
            out["shortfall"] += (bounds.min_lf_gain_db - g) / 20.0
    if bounds.max_c_above_hz is not None:
        wa = 2 * np.pi * bounds.max_c_above_hz
        top = np.pi / ts_s if ts_s else top_rad_s
        wg = np.geomspace(wa, max(top, wa * 1.0001), 2000)
        peak = float(20 * np.log10(np.max(np.abs(c_of_w(wg)))))
        out["max_c_db"] = peak
        if bounds.max_c_db is not None and peak > bounds.max_c_db:
            out["misses"].append(f"peak |C| {peak:.2f} dB above {bounds.max_c_above_hz:g} Hz > "
                                 f"{bounds.max_c_db:g} dB")
            out["shortfall"] += (peak - bounds.max_c_db) / 20.0
    if crossover_hz is not None and np.isfinite(crossover_hz) and crossover_hz > 0:
        _integral_corner(out, bounds, c_of_w, float(crossover_hz), integrators, w_min_rad_s)
        _lf_sensitivity(out, bounds, c_of_w, responses, float(crossover_hz), lf_judged)
    if bounds.rejection_hz is not None:
        w0 = np.array([2 * np.pi * bounds.rejection_hz])
        c0 = c_of_w(w0)[0]
        out["rejection_db"] = float(max(-20 * np.log10(abs(1.0 + c0 * pl[0]))
                                        for pl in responses(w0)))
    return out


#: the frequency (a fraction of the crossover) at which K_i = lim w |C(j w)| is read, and the
#: points of the log grid on which the controller's lowest gain below the crossover is found
_KI_AT, _MIN_POINTS = 1e-5, 400


def integral_corner_hz(c_of_w: Any, crossover_hz: float, w_min: float | None = None) -> float:
    """f_i = K_i / min |C| / (2 pi), Hz: where the integral action's asymptote K_i / w meets the
    controller's lowest gain below the crossover (its proportional level: a PI's plateau, a
    lead's foot, an integral controller's gain at the crossover).  K_i = w |C(j w)| read at
    1e-5 w_c (a controller with one integrator); min |C| over w_min .. w_c on a log grid
    (w_min, rad/s: default 1e-3 w_c)."""
    wc = 2 * np.pi * crossover_hz
    w_lo = _KI_AT * wc
    w = np.geomspace(w_min if w_min else 1e-3 * wc, wc, _MIN_POINTS)
    c = np.abs(c_of_w(np.concatenate([[w_lo], w])))
    return float(w_lo * c[0] / np.min(c[1:]) / (2 * np.pi))


def _integral_corner(out: dict[str, Any], bounds: DesignBounds, c_of_w: Any, fc: float,
                     integrators: int, w_min: float | None) -> None:
    """The integral corner's figures (and its miss) into ``out``."""
    if integrators < 1:
        out["integral_corner_hz"] = out["integral_corner_ratio"] = None
        return
    fi = integral_corner_hz(c_of_w, fc, w_min)
    out["integral_corner_hz"], out["integral_corner_ratio"] = fi, fi / fc
    r = bounds.min_integral_corner
    if r is not None and fi < r * fc * (1 - 1e-9):
        out["misses"].append(f"integral corner {fi:.4g} Hz < {r:g} x the crossover {fc:.4g} Hz")
        out["shortfall"] += float(np.log(r * fc / fi))


def _lf_sensitivity(out: dict[str, Any], bounds: DesignBounds, c_of_w: Any, responses: Any,
                    fc: float, judged: Sequence[bool] | None) -> None:
    """The worst |S| at f_c / 20 over the judged plants (and its miss) into ``out``."""
    w0 = np.array([2 * np.pi * LF_SENSITIVITY_AT * fc])
    c0 = c_of_w(w0)[0]
    resp = responses(w0)
    keep = [pl for i, pl in enumerate(resp) if judged is None or judged[i]]
    if not keep:
        return
    s_db = float(max(-20 * np.log10(abs(1.0 + c0 * pl[0])) for pl in keep))
    out["lf_sensitivity_db"] = s_db
    lim = bounds.max_lf_sensitivity_db
    if lim is not None and s_db > lim + 1e-9:
        out["misses"].append(f"|S| {s_db:.2f} dB at {LF_SENSITIVITY_AT * fc:.4g} Hz (the "
                             f"crossover / {1 / LF_SENSITIVITY_AT:g}) > {lim:g} dB")
        out["shortfall"] += (s_db - lim) / 20.0

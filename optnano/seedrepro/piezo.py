"""The piezo seed's (000) experiments as the paper ran them, beside its figures.

Sec. V: "the 1-DOF desired trajectory is a jerk-free oscillatory motion defined by polynomials of
fourth to seventh order, with a maximum 20 um displacement" -- read two ways: a swing
0 -> +20 -> 0 -> -20 -> 0 um (the problem's trajectory) and 0 -> 20 -> 0 um (one-sided).  Each
row is simulated under both readings, with optnano's tuned controller and with the paper's own
design (eq. (8) and its gain rule, :mod:`optnano.seedrepro.designs`), the errors as the
interferometer reads them (reference minus the measured position).  Values the paper leaves out
(move time, circle frequency) are simulated at the ends of their plausible range (the problem's
``seeds`` section).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from optnano.errors import InputError, ModelError
from optnano.seedrepro.common import Run, run, tolerance_of
from optnano.seedrepro.designs import Eq8Design, eq8_smc_document
from optnano.seedrepro.rows import Kind, Reading, SeedRow, Sense
from optnano.simulate.stage import Stage

__all__ = ["PiezoSetup", "piezo_rows", "setup_from_problem"]

SYM, ONE = "symmetric", "one-sided"
READING = {SYM: "+-20 um swing (0 -> +A -> 0 -> -A -> 0)", ONE: "0 -> 20 um -> 0 (one-sided)"}


@dataclass
class PiezoSetup:
    """What every piezo experiment needs.

    Attributes
    ----------
    problem : Problem
    stage : Stage
        The stage of the problem file (coupling, hysteresis, creep, converters, noise).
    tuned : dict
        optnano's tuned smc gains document.
    eq8 : dict or None
        The paper's eq. (8) design as a gains document (None with ``eq8_error``).
    poly : dict
        The problem's first polynomial trajectory (order, amplitude, move time, dwell, cycles).
    circles : list of dict
        The problem's circles.
    ts_s : float
    settings : SeedsSection or None
    """

    problem: Any
    stage: Stage
    tuned: dict[str, Any]
    eq8: dict[str, Any] | None
    poly: dict[str, Any]
    circles: list[dict[str, Any]]
    ts_s: float
    settings: Any
    eq8_error: str = ""
    cache: dict[Any, Run] = field(default_factory=dict)
    refs: dict[Any, Any] = field(default_factory=dict)
    """The sampled references by trajectory spec: built once, run under every controller."""

    def sim(self, ctrl: str, pattern: str = SYM, free: bool = False, **over: Any) -> Run:
        """The poly trajectory (``pattern``; ``over`` replaces its fields) under ``ctrl``:
        ``smc`` (optnano's), ``eq8`` (the paper's), ``open-loop``, ``open-loop+compensation``;
        ``free``: the Y axis gets no command (sec. V-C)."""
        spec = {**self.poly, "pattern": pattern, **over}
        return self._run(ctrl, spec, free)

    def circle(self, ctrl: str, spec: dict[str, Any], **over: Any) -> Run:
        return self._run(ctrl, {**spec, **over}, False)

    def _run(self, ctrl: str, spec: dict[str, Any], free: bool) -> Run:
        key = (ctrl, tuple(sorted((k, str(v)) for k, v in spec.items())), free)
        if key not in self.cache:
            kw: dict[str, Any] = {"free_axes": ["y"]} if free else {}
            if ctrl.startswith("open-loop"):
                controller: Any = "open-loop"
                kw["compensate_coupling"] = ctrl.endswith("compensation")
            else:
                controller = self.tuned if ctrl == "smc" else self.eq8
            if controller is None:
                from optnano.trajectory.reference import Reference

                self.cache[key] = Run(None, Reference(np.zeros(1), np.zeros((1, 1)), np.zeros((1, 1)),
                                                      np.zeros((1, 1)), self.ts_s, ("x",)),
                                      self.eq8_error)
            else:
                self.cache[key] = run(self.stage, controller, self._reference(key[1], spec),
                                      self.ts_s, **kw)
        return self.cache[key]

    def _reference(self, key: Any, spec: dict[str, Any]) -> Any:
        """The references of ``spec`` sampled at ``ts_s`` (as :func:`~optnano.seedrepro.common.
        run` samples a spec), kept by ``key``: the same trajectory under other controllers."""
        if key not in self.refs:
            from optnano.trajectory import trajectory_from_spec
            from optnano.trajectory.reference import reference_from_trajectory

            self.refs[key] = reference_from_trajectory(trajectory_from_spec(dict(spec),
                                                                            ts_s=self.ts_s))
        return self.refs[key]


def _eq8(problem: Any, tuned: dict[str, Any], ratio: float) -> tuple[dict[str, Any] | None, str]:
    """The paper's design from the identified model's resonance and damping."""
    from optnano.tune import SmcSpec

    p = tuned.get("parameters") or {}
    try:
        m, b, k = float(p["m_hat"]), float(p["b_hat"]), float(p["k_hat"])
        design = Eq8Design(math.sqrt(k / m) / (2 * math.pi), b / (2 * math.sqrt(k * m)), ratio, k)
        est = design.estimates()
        d_max = _fact(problem, "model.disturbance_bound_v", 0.0)
        target = _fact(problem, "results.tracking_error_steady_m", 8e-9)
        amp = max([float(t.get("amplitude_m", 0.0)) for t in problem.trajectories] + [20e-6])
        spec = SmcSpec(m_hat=est["m_hat"], b_hat=est["b_hat"], k_hat=k, dm=float(p["dm"]),
                       db=float(p["db"]), dk=float(p["dk"]), x_max_m=amp, d_max_v=d_max,
                       e_ss_target_m=target)
        return eq8_smc_document(design, tuned, spec.k_s, target), ""
    except (KeyError, ValueError, InputError, ModelError) as exc:
        return None, f"no eq. (8) design: {exc}"


def _fact(problem: Any, key: str, default: float) -> float:
    try:
        return float(problem.fact(key))
    except (ModelError, TypeError, ValueError):
        return default


def setup_from_problem(problem: Any, stage: Stage, tuned: dict[str, Any]) -> PiezoSetup | None:
    """The setup, or None when the problem has no polynomial trajectory or no smc design."""
    polys = [t for t in problem.trajectories if t.get("kind") == "poly"]
    if not polys or tuned.get("structure") != "smc":
        return None
    settings = problem.section("seeds")
    ratio = settings.eq8_ratio if settings is not None else 0.5
    eq8, err = _eq8(problem, tuned, ratio)
    poly = {k: v for k, v in polys[0].items() if k != "pattern"}
    ts = float(tuned.get("loop", {}).get("ts") or tuned["discrete"]["ts"])
    return PiezoSetup(problem, stage, tuned, eq8, poly, [t for t in problem.trajectories
                                                        if t.get("kind") == "circle"],
                      ts, settings, err)


def _poly_setup(s: PiezoSetup, what: str) -> str:
    p = s.poly
    return (f"order-{p['order']} jerk-free oscillation, A = {1e6 * float(p['amplitude_m']):g} um, "
            f"move {float(p['move_time_s']):g} s, dwell {float(p.get('dwell_s', 0)):g} s, "
            f"{p.get('cycles', 1)} cycle(s), X moving, {1 / s.ts_s:g} Hz loop; {what}; error = "
            "reference - interferometer reading, then 50 ms at rest")


def _val(r: Run, axis: str, key: str) -> float | None:
    a = r.axis(axis)
    return None if a is None else float(getattr(a, key))


def _readings(s: PiezoSetup, ctrl: str, axis: str, key: str, free: bool = False,
              eq8: bool = True) -> list[Reading]:
    """Both readings of the trajectory with ``ctrl`` (and the paper's design when ``eq8``)."""
    out = []
    for pat in (SYM, ONE):
        r = s.sim(ctrl, pat, free)
        out.append(Reading(f"{ctrl}, {READING[pat]}", _val(r, axis, key), primary=pat == SYM,
                           note=r.message))
    if eq8:
        for pat in (SYM, ONE):
            r = s.sim("eq8", pat, free)
            out.append(Reading(f"paper's eq. (8) design, {READING[pat]}", _val(r, axis, key),
                               note=r.message))
    return out


def _move_time_readings(s: PiezoSetup, free: bool) -> list[Reading]:
    ends = (s.settings.move_times_s if s.settings is not None else None) or []
    out = []
    for t in ends:
        r = s.sim("smc", SYM, free, move_time_s=float(t))
        out.append(Reading(f"smc, move time {t:g} s", _val(r, "x", "max_m"), note=r.message))
    return out


def piezo_rows(s: PiezoSetup) -> list[SeedRow]:
    """Every reproducible figure of seed 000, simulated as the paper ran it."""
    rows = [_coupling_ratio_row(s), _hysteresis_row(s)]
    rows += _open_loop_rows(s)
    rows += _closed_loop_rows(s)
    rows += _circle_rows(s)
    return rows


def _coupling_ratio_row(s: PiezoSetup) -> SeedRow:
    """Fig. 5(b): y_coupling / x_primary with X driven, Y at zero voltage."""
    vals = []
    for pat in (SYM, ONE):
        r = s.sim("open-loop", pat)
        if r.result is not None:
            c = r.result.columns
            vals.append(Reading(f"open loop, {READING[pat]}",
                                float(np.max(np.abs(c["y_y"] - c["y_y"][0])) /
                                      np.max(np.abs(c["y_x"] - c["y_x"][0]))), primary=pat == SYM))
    sysm = s.problem.system()
    comp = getattr(sysm, "comp_c_yx", None)
    if comp is not None and abs(comp - sysm.c_yx) > 1e-12:
        other = _with_coupling(s, comp)
        r = run(other, "open-loop", {**s.poly, "pattern": SYM}, s.ts_s)
        if r.result is not None:
            c = r.result.columns
            vals.append(Reading(f"open loop, plant coupled by the measured {100 * comp:.3g} %",
                                float(np.max(np.abs(c["y_y"] - c["y_y"][0])) /
                                      np.max(np.abs(c["y_x"] - c["y_x"][0])))))
    return SeedRow(
        "000", "Fig. 5(b), sec. IV-C", "cross-axis coupling ratio y_coupling / x_primary",
        "X driven open loop, Y at zero voltage; peak Y over peak X (true positions)",
        float(comp if comp is not None else 0.0089), Sense.ABOUT, "1", vals,
        assumption=("the plant's coupling: this problem sets it to 1.125 % from sec. V-B's "
                    "225 nm on 20 um; the measured 0.89 % of Fig. 5(b) drives the compensation"),
        cause=("the paper's own figures disagree: 0.89 % measured (Fig. 5(b)) against 225 nm / "
               "20 um = 1.125 % in open-loop tracking (sec. V-B); a plant at 0.89 % reproduces "
               "Fig. 5(b) and gives 181 nm instead of 225 nm"),
        tolerance=tolerance_of(2))


def _with_coupling(s: PiezoSetup, c_yx: float) -> Stage:
    """The problem's stage with the plant's y-from-x coupling set to ``c_yx``."""
    from dataclasses import replace

    from optnano.simulate.stage import Stage as _Stage

    sysm = replace(s.problem.system(), c_yx=float(c_yx))
    return _Stage(sysm.system(), s.stage.settings, sysm.compensation_matrix(),
                  dict(s.stage.inverse_models), s.stage.name)


def _hysteresis_row(s: PiezoSetup) -> SeedRow:
    """Fig. 5(b)'s loop: its width as the stage's Bouc-Wen model gives it (a calibration)."""
    from optnano.simulate.hysteresis import loop_width_fraction

    hy = s.stage.settings.hysteresis
    width = None
    if hy.alpha > 0 and hy.major_loop is not None:
        width = loop_width_fraction(hy.alpha, hy.beta_per_v, hy.gamma_per_v, *hy.major_loop)
    return SeedRow(
        "000", "Fig. 5(b), sec. IV-C", "hysteresis loop width (X, 0 -> 9.9 V -> 0)",
        "the stage's Bouc-Wen model over its major loop; widest gap between the branches over "
        "the stroke", 0.12, Sense.ABOUT, "1",
        [Reading("the stage's Bouc-Wen loop", width, primary=True)], kind=Kind.CALIBRATION,
        assumption=("Fig. 5(b) has no legible numbers: the 12 % width is assumed (typical of "
                    "preloaded stacks) and the model calibrated to it"))


def _open_loop_rows(s: PiezoSetup) -> list[SeedRow]:
    x = SeedRow("000", "sec. V-B, Table III", "open loop, eq. (9): X tracking error",
                _poly_setup(s, "open-loop inverse controller eq. (9), no compensation; max |e|"),
                2.0e-6, Sense.BELOW, "m", _readings(s, "open-loop", "x", "max_m", eq8=False),
                assumption=("the reading of 'a maximum 20 um displacement': a +-20 um swing "
                            "doubles the hysteresis loop's span"),
                cause="hysteresis (Bouc-Wen, 12 % loop, assumed) and creep, as the paper says")
    y = SeedRow("000", "sec. V-B, Table III", "open loop: Y cross-coupling while X moves",
                _poly_setup(s, "open loop, Y at zero command; max |Y|"), 225e-9, Sense.ABOUT,
                "m", _readings(s, "open-loop", "y", "max_m", eq8=False), kind=Kind.CALIBRATION,
                assumption="the plant's coupling 1.125 % is set from this figure (225 nm / 20 um)",
                tolerance=tolerance_of(3))
    yc = SeedRow("000", "sec. V-B, Fig. 7, Table III",
                 "open loop with eq. (10) compensation: Y cross-coupling",
                 _poly_setup(s, "eq. (9) with the eq. (10) matrix of the measured 0.91 / 0.89 %"),
                 65e-9, Sense.ABOUT, "m",
                 _readings(s, "open-loop+compensation", "y", "max_m", eq8=False),
                 cause=("the compensation is built from the measured 0.89 %, the plant couples "
                        "by 1.125 %: the 0.235 % left over is the paper's 65 nm; a compensation "
                        "from the plant's own ratio would cancel it exactly"),
                 tolerance=tolerance_of(2))
    return [x, y, yc]


def _closed_loop_rows(s: PiezoSetup) -> list[SeedRow]:
    ex = SeedRow("000", "Fig. 8, sec. V-C, Table IV", "closed loop, Y free: X tracking error",
                 _poly_setup(s, "robust sliding-mode control on X, Y left free; max |e|"),
                 50e-9, Sense.BELOW, "m",
                 _readings(s, "smc", "x", "max_m", free=True) + _move_time_readings(s, True),
                 assumption=("the controller's bandwidth (optnano's tuned smc against the "
                             "paper's eq. (8) gains) and the move time (Fig. 6 has no time axis)"),
                 cause=("the eq. (8) rule sets omega_n = omega_rm / 2 and estimates the mass "
                        "4x the true one; optnano's tuned loop crosses over higher"))
    ey = SeedRow("000", "Fig. 8, sec. V-C", "closed loop, Y free: Y cross-coupling",
                 _poly_setup(s, "X closed loop, Y left free; max |Y|"), 225e-9, Sense.BELOW, "m",
                 _readings(s, "smc", "y", "max_m", free=True, eq8=False), kind=Kind.CALIBRATION,
                 assumption="the plant's 1.125 % coupling is set from sec. V-B's 225 nm")
    yc = SeedRow("000", "Fig. 9, sec. V-D, Table IV",
                 "closed loop on both axes: Y cross-coupling error",
                 _poly_setup(s, "the same controller on Y holding zero; max |e_y|"), 10e-9,
                 Sense.ABOUT, "m", _readings(s, "smc", "y", "max_m"),
                 assumption=("the Y loop's rejection of the coupling, i.e. its bandwidth: "
                             "optnano's tuned smc rejects it more than the eq. (8) design"),
                 tolerance=tolerance_of(1))
    return [ex, ey, yc]


def _circle_rows(s: PiezoSetup) -> list[SeedRow]:
    rows = []
    ends = (s.settings.circle_frequencies_hz if s.settings is not None else None) or []
    largest = max((float(c["radius_m"]) for c in s.circles), default=0.0)
    for spec in s.circles:
        rad, f0 = float(spec["radius_m"]), float(spec["frequency_hz"])
        read: list[Reading] = []
        steady: list[Reading] = []
        for ctrl, label in (("smc", "smc"), ("eq8", "paper's eq. (8) design")):
            r = s.circle(ctrl, spec)
            dyn = [_val(r, a, "dynamic_m") for a in ("x", "y")]
            read.append(Reading(f"{label}, {f0:g} Hz", None if None in dyn else max(dyn),  # type: ignore[type-var]
                                primary=ctrl == "smc", note=r.message))
            st = [_val(r, a, "steady_m") for a in ("x", "y")]
            steady.append(Reading(f"{label}, {f0:g} Hz", None if None in st else max(st),  # type: ignore[type-var]
                                  primary=ctrl == "smc", note=r.message))
        # the frequency matters where the error is the loop's lag (the largest circle); the
        # small circles' errors are the sensor's and the hysteresis's (checked: 1 um and 250 nm
        # stay within 1 nm of each other at 1 and 10 Hz)
        for f in (ends if rad == largest else []):
            r = s.circle("smc", spec, frequency_hz=float(f))
            dyn = [_val(r, a, "dynamic_m") for a in ("x", "y")]
            read.append(Reading(f"smc, {f:g} Hz", None if None in dyn else max(dyn),  # type: ignore[type-var]
                                note=r.message))
        what = (f"circle r = {_um(rad)}, {spec['revolutions']} revolutions at {f0:g} Hz (assumed), "
                f"{1 / s.ts_s:g} Hz loop, both axes closed loop; worst axis, error = reference "
                "- interferometer reading")
        rows.append(SeedRow("000", "Fig. 10/11, sec. V-E, Table V",
                            f"closed loop: circle r = {_um(rad)}, dynamic error", what + "; while moving",
                            20e-9, Sense.BELOW, "m", read,
                            assumption="the circle's frequency (not given) and the controller's bandwidth"))
        rows.append(SeedRow("000", "sec. V-E", f"closed loop: circle r = {_um(rad)}, steady error",
                            what + "; at rest 20 ms after the circle", 8e-9, Sense.BELOW, "m",
                            steady, kind=Kind.DESIGN_TARGET,
                            assumption=("both designs are built to eq. (7)'s bound e_ss <= 8 nm, "
                                        "the paper's figure: a design target, not its own yardstick")))
    return rows


def _um(v: float) -> str:
    return f"{v * 1e6:g} um" if v >= 1e-6 else f"{v * 1e9:g} nm"

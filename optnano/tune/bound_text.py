"""Parameters on the tuner's bounds, said in words: what the bound costs and what frees it.

A design whose parameter sits on a bound is limited by that bound, not by the margins.  Each
sentence names the parameter, where it sits, what it costs in the engineer's terms (the
integral action's time constant, the controller's gain up to Nyquist and the command noise it
gives, the settling time of a narrow filter) and which option frees it.  The library speaks
of parameters; the command line maps them to its options (``OPTIONS`` below is the one place).
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from optnano.tune.structures.blocks import BLOCK_PARAMS, BlockType, ParamKind

__all__ = ["bound_reasons", "design_notes", "result_notes", "param_kind", "settling_time_s"]

#: the options that free each kind of bound (the command line's names)
OPTIONS = {
    "lf": "--min-lf-gain DB@HZ (or --objective max-integral-gain)",
    "noise": "--max-command-noise V with --sensor-noise M or --quantisation M",
    "nyquist": "--poles-beyond-nyquist",
    "block": "a bound of its own, e.g. --structure 'peak@3.46[zeta_p=0.0005..1]'",
    "corner": "--integral-corner R (a lower fraction, or off)",
    "lf_s": "--lf-sensitivity DB (a higher level, or off)",
    "max_noise": "--max-command-noise V (or a wider --actuator-range)",
    "judge_noise": "--quantisation M or --sensor-noise M with --actuator-range U",
}
#: a design figure this close to its bound is said to sit on it (relative; dB for |S|)
_ON_BOUND_REL, _ON_BOUND_DB = 0.02, 0.2
_TWO_PI = 2.0 * np.pi


def param_kind(name: str) -> tuple[str, ParamKind | None, BlockType | None]:
    """(parameter, kind, block type) of a parameter name: a composition's ``label.param`` or
    a fixed structure's (``z1``/``p2`` of the lag-lead, ``wd`` of the PID, ``notch1_wn`` ...)."""
    if "." in name:
        label, pname = name.split(".", 1)
        btype = next((b for b in BlockType if label.rstrip("0123456789") == b.value), None)
        kinds = dict(BLOCK_PARAMS[btype]) if btype is not None else {}
        return pname, kinds.get(pname), btype
    if name in ("z1", "z2") or name.endswith("_wn"):
        return name, ParamKind.ZERO_HZ, None
    if name in ("p1", "p2", "wd"):
        return name, ParamKind.POLE_HZ, None
    if "zeta" in name:
        return name, ParamKind.DAMPING, None
    return name, ParamKind.GAIN, None


def settling_time_s(margins: Sequence[Any], ts_s: float | None) -> float:
    """The slowest closed-loop time constant over the plants, s (from the verified poles)."""
    worst = 0.0
    for m in margins:
        mp = float(getattr(m, "max_pole", np.nan))
        if not np.isfinite(mp):
            continue
        if ts_s:
            tau = -ts_s / np.log(mp) if 0 < mp < 1 else np.inf
        else:
            tau = -1.0 / mp if mp < 0 else np.inf
        worst = max(worst, float(tau))
    return worst


def _hz(v: float, kind: ParamKind | None, composition: bool) -> str:
    """A frequency parameter as written (rad/s inside the tuner)."""
    return f"{v / _TWO_PI:.4g} Hz"


def _one(b: dict[str, Any], figures: dict[str, Any], tau_s: float, nyquist_hz: float | None,
         composition: bool) -> str:
    pname, kind, btype = param_kind(str(b["parameter"]))
    side, v = b["bound"], float(b["value"])
    head = f"{b['parameter']} "
    if kind in (ParamKind.ZERO_HZ, ParamKind.POLE_HZ):
        head += f"= {_hz(v, kind, composition)} sits on its {side} bound"
    else:
        head += f"= {v:.4g} sits on its {side} bound"
    per_unit = figures.get("command_noise_per_unit")
    noise = (f"; the command noise is {per_unit:.3g} rms per unit rms of sensor noise"
             if per_unit is not None else "")
    if b.get("given"):  # the user's own [NAME=LO..HI] or block-list bounds
        return (head + f" (the {side} end of the range you gave it): the design would move it "
                f"further. Widen that range ({OPTIONS['block']}) to let it.")
    if kind is ParamKind.ZERO_HZ and side == "lower" and (btype in (None, BlockType.INTEGRATOR)):
        return (head + f" (the design range's lowest corner): the integral action is as weak as "
                f"that allows, an error left after a move or under a constant disturbance "
                f"decays with the slowest closed-loop time constant, {tau_s:.3g} s. "
                f"Ask for the integral action you need with {OPTIONS['lf']}.")
    if kind is ParamKind.POLE_HZ and side == "upper":
        where = (f"the Nyquist frequency, {nyquist_hz:.4g} Hz" if composition and nyquist_hz
                 else "the top of the design range")
        frees = (OPTIONS["nyquist"] + " lifts it; " if composition else "") + OPTIONS["noise"]
        return (head + f" ({where}): the controller keeps its high-frequency gain up to there"
                f"{noise}. {frees} makes that cost a bound.")
    if btype is BlockType.INTEGRATOR and side == "upper":
        return (head + " (the top of the design range): the block is a pure integral action "
                "wi / s at every frequency that matters (the most integral action the margins "
                "allow); nothing is lost by it.")
    if kind is ParamKind.ZERO_HZ and side == "upper":
        return (head + " (the top of the design range): the zero acts above every frequency "
                "that matters, as if the block were a pure pole or gain there; the composition "
                "may do without it.")
    if kind is ParamKind.DAMPING and side == "lower":
        return (head + ": the filter is as narrow and deep (or high) as allowed; a narrower one "
                "settles more slowly (time constant 1 / (zeta w)) and misses a line that drifts "
                f"by more than zeta * f. Widen or narrow its range with {OPTIONS['block']}.")
    if kind is ParamKind.DAMPING and side == "upper":
        return (head + ": the pair is as well damped as a complex pair can be (a real pair "
                "beyond it); the block could be a first-order one.")
    if not composition:  # a fixed structure's range has no option of its own
        return (head + ": the design is limited by the structure's fixed range, not by the "
                "margins (a composition of blocks takes bounds of its own).")
    return (head + ": the design is limited by the tuner's box, not by the margins; "
            f"move the bound with {OPTIONS['block']}.")


def bound_reasons(at_bounds: Sequence[dict[str, Any]], figures: dict[str, Any] | None,
                  margins: Sequence[Any], ts_s: float | None, composition: bool) -> list[str]:
    """One sentence per parameter on a bound (the gain bound of +-40 nats is never reached
    by a sensible design and is reported plainly)."""
    tau = settling_time_s(margins, ts_s)
    nyq = 0.5 / ts_s if ts_s else None
    return [_one(b, figures or {}, tau, nyq, composition) for b in at_bounds]


def design_notes(design: Any, figures: dict[str, Any], smc: bool = False) -> list[str]:
    """The engineer's bounds (:class:`~optnano.tune.design.DesignBounds`) that bind, what
    they cost and what frees them; the controller without integral action; and a command
    noise left unjudged for want of the sensor's noise or the actuator's range."""
    out = []
    r, fi = design.min_integral_corner, figures.get("integral_corner_ratio")
    if r is not None and fi is not None and fi <= r * (1 + 2.5 * _ON_BOUND_REL):
        out.append(f"the integral corner sits on its bound, {r:g} x the crossover "
                   f"({figures['integral_corner_hz']:.4g} Hz): a stronger integral action "
                   f"than the crossover alone would choose, paid for in crossover; {OPTIONS['corner']} "
                   "trades it back.")
    from optnano.tune.design import ENGINEER_DEFAULTS  # the default design's f_c / 20

    if r is None and fi is not None and not smc and fi < ENGINEER_DEFAULTS.integral_corner:
        out.append(f"the integral action is weak: its corner is {figures['integral_corner_hz']:.4g} "
                   f"Hz, {fi:.2g} x the crossover, below the f_c / 20 the default design asks "
                   "for (not asked here), so an error left after a move or under a constant "
                   "disturbance decays slowly; --integral-corner R (tune.integral_corner in a "
                   "problem file) asks for a stronger one.")
    if "integral_corner_ratio" in figures and fi is None and not smc:
        out.append("the controller has no integrator: a constant disturbance leaves a steady "
                   "error (add an integrator block, or use lag-lead or pid).")
    lim, s_db = design.max_lf_sensitivity_db, figures.get("lf_sensitivity_db")
    if lim is not None and s_db is not None and s_db >= lim - _ON_BOUND_DB:
        out.append(f"|S| at the crossover / 20 sits on its bound, {lim:g} dB: the loop gain "
                   f"there is what limits the crossover; {OPTIONS['lf_s']} trades it back.")
    cap, noise = design.max_command_noise, figures.get("command_noise_rms")
    if cap is not None and noise is not None and noise >= cap * (1 - _ON_BOUND_REL):
        out.append(f"the command noise sits on its bound, {cap:.4g} rms: the controller's "
                   f"high-frequency gain is what limits the crossover; {OPTIONS['max_noise']} "
                   "moves it.")
    per_unit = figures.get("command_noise_per_unit")
    if noise is None and per_unit is not None and not smc:
        out.append(f"the command noise, {per_unit:.4g} rms per unit rms of sensor noise, was not "
                   f"judged against the actuator's range: give {OPTIONS['judge_noise']}.")
    return out


def result_notes(result: Any) -> list[str]:
    """What is said of a tuned design in words (``optnano tune``'s ``note:`` lines and the
    run's summary): the design bounds that bind and their cost, then every parameter on a
    bound with what it costs and which option frees it."""
    figures = result.info.noise.get("design")
    return (design_notes(result.design, figures or {}, result.structure.value == "smc")
            + bound_reasons(result.info.at_bounds, figures, result.margins, result.loop.ts_s,
                            result.blocks is not None))

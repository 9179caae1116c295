"""The tuner's typed result; ``to_dict()`` is its gains document (``schema optnano.gains/1``)."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any


from optnano.gains import GAINS_SCHEMA, controller_dict, discrete_dict
from optnano.linsys.controller import Controller
from optnano.linsys.discretise import DiscreteController
from optnano.linsys.loop import LoopSpec
from optnano.linsys.margins import LoopMargins
from optnano.tune.beyond import margin_dicts, summary_status
from optnano.tune.solver import SolverStatus
from optnano.tune.spec import Constraints, Objective
from optnano.tune.design import DesignBounds
from optnano.tune.info import TuneInfo
from optnano.tune.structures.base import ControllerStructure, Structure
from optnano.tune.structures.composition import Composition

__all__ = ["TuneResult", "GAINS_SCHEMA", "controller_dict", "discrete_dict"]

_OBJECTIVE_UNITS = {Objective.MAX_CROSSOVER: "Hz", Objective.MAX_INTEGRAL_GAIN: "controller units/s",
                    Objective.MIN_NOISE: "output RMS per unit input noise density (e.g. m per A/sqrt(Hz))",
                    Objective.MAX_REJECTION: "dB (worst-case |S| at the rejection frequency)"}


@dataclass
class TuneResult:
    """A verified controller.

    Attributes
    ----------
    structure : Structure
        The structure tuned.
    parameters : dict
        Named parameters (for ``smc`` every named gain of eqs. 4-7).
    controller : Controller
        Continuous zeros/poles/gain (for ``smc`` the linear equivalent in the boundary layer).
    discrete : DiscreteController or None
        Second-order sections at the sample time (None for an analogue design).
    margins : list of LoopMargins
        Verified margins, every crossing, per plant.
    constraints : Constraints
        The bounds asked for.
    objective : Objective
        What was optimised.
    objective_value : float
        Its verified value (worst case over the plants).
    status : SolverStatus
        IPOPT's mapped status for the chosen start.
    native_status : str
        IPOPT's ``return_status``.
    time_s : float
        Wall time of the whole tuning, s.
    loop : LoopSpec
        Sample time and computation delay.
    info : TuneInfo
        Starts, solves, iterations, back-off rounds, stage times, parameters on bounds,
        noise figures, the loop beyond the fitted bands, the plants' sign
        (``info.to_dict()``: the same as a plain dict).
    units : dict
        ``{"error": ..., "command": ...}``: the controller's input (the plants' output unit)
        and output (the plants' input unit).
    """

    structure: Structure
    parameters: dict[str, float]
    controller: Controller
    discrete: DiscreteController | None
    margins: list[LoopMargins]
    constraints: Constraints
    objective: Objective
    objective_value: float
    status: SolverStatus
    native_status: str
    time_s: float
    loop: LoopSpec
    info: TuneInfo = field(default_factory=TuneInfo)
    units: dict[str, str] = field(default_factory=lambda: {"error": "m", "command": "V"})
    #: the composition's text and block list (compositions only)
    structure_text: str = ""
    blocks: list[dict[str, Any]] | None = None
    design: DesignBounds = field(default_factory=DesignBounds)

    @classmethod
    def from_candidate(cls, st: ControllerStructure, cand: Any, cons: Constraints, obj: Objective,
                       loop: LoopSpec, info: TuneInfo, time_s: float,
                       design: DesignBounds | None = None) -> "TuneResult":
        """Assemble from the tuner's chosen candidate."""
        named = getattr(st, "named_gains", None)
        params = named(cand.x) if callable(named) else st.params_dict(cand.x)
        full = replace(info, noise=cand.noise, beyond_band=list(cand.beyond))
        blocks = st.blocks_document(cand.x) if isinstance(st, Composition) else None
        text = st.text if isinstance(st, Composition) else ""
        return cls(st.structure, params, cand.ctrl, cand.discrete, cand.margins, cons, obj,
                   float(cand.value), cand.outcome.status, cand.outcome.native_status, time_s,
                   loop, full, structure_text=text, blocks=blocks,
                   design=design or DesignBounds())

    @property
    def status_name(self) -> str:
        """The status as written in the gains document."""
        return self.status.value

    def to_dict(self) -> dict[str, Any]:
        """The gains document of the contract."""
        info = self.info
        noise = info.noise
        margins = margin_dicts(self.margins, info.beyond_band)
        out: dict[str, Any] = {
            "schema": GAINS_SCHEMA,
            "structure": self.structure_text or self.structure.value,
            "parameters": {k: float(v) for k, v in self.parameters.items()},
            "continuous": controller_dict(self.controller),
            "discrete": discrete_dict(self.discrete) if self.discrete is not None else None,
            "margins": margins,
            "units": dict(self.units),
            "constraints": {**self.constraints.to_dict(), **self.design.to_dict()},
            "objective": {"name": self.objective.value, "value": float(self.objective_value),
                          "units": _OBJECTIVE_UNITS[self.objective],
                          "noise_rms_worst": noise.get("rms_worst"),
                          "noise_area_ratio_worst": noise.get("area_ratio_worst"),
                          "design": _design_public(noise.get("design"))},
            "loop": {"ts": self.loop.ts_s, "compute_delay_samples": self.loop.compute_delay_samples,
                     "zoh": bool(self.loop.digital)},
            "solver": {"status": self.status_name, "ipopt_status": self.native_status,
                       "time_s": float(self.time_s), "starts": info.starts,
                       "solves": info.solves, "iterations": info.iterations,
                       "backoff_rounds": info.backoff_rounds,
                       "at_bounds": list(info.at_bounds),
                       "verified": "dense grid + refined crossings + closed-loop poles"},
        }
        if info.plant_sign < 0:
            out["plant_sign"] = -1
            out["sign_note"] = ("the plants' low-frequency gain is negative: the loop was designed "
                                "on -P and the controller's gain is negative (parameters are "
                                "those of -C)")
        status = summary_status(info.beyond_band)
        if status is not None:
            out["beyond_band"] = status
        if self.blocks is not None:
            out["blocks"] = self.blocks
        return out


def _design_public(fig: dict[str, Any] | None) -> dict[str, Any] | None:
    """The verified design figures as written (command noise per unit sensor noise RMS, ...)."""
    if not fig:
        return None
    return {k: v for k, v in fig.items() if k not in ("misses", "shortfall")}

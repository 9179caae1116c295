"""What one tuning did, beside the controller it found: :class:`TuneInfo` (``TuneResult.info``)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from optnano.tune.beyond import BeyondResult

__all__ = ["TuneInfo"]


@dataclass
class TuneInfo:
    """The solve's statistics and the chosen controller's side figures.

    Attributes
    ----------
    time_s : float
        Wall time of the solve (global stage, local NLPs, back-off, verification), s.
    iterations : int
        IPOPT iterations over every local solve.
    solves : int
        Local NLP solves (0 when the global stage's verified shapes were final).
    starts : int
        Starting points tried (seeds and the global stage's starts).
    backoff_rounds : int
        Back-off rounds after the free solves.
    stages_s : dict of str to float
        Wall time per named stage of the solve (``global``, ``seeds``, ``local``, ...), s.
    stages_cpu_s : dict of str to float
        CPU time per named stage, s (on a shared machine, the stage's own cost).
    at_bounds : list of dict
        The chosen parameters on the tuner's search bounds: ``{"parameter", "bound"
        ("lower" | "upper"), "value"}``.
    noise : dict
        The chosen controller's noise figures on the design grid: ``rms_worst`` and
        ``area_ratio_worst`` (output RMS per unit input noise density, worst plant), ``rms``
        and ``area_ratio`` (per plant), ``design`` (the verified design figures, or None).
    beyond_band : list of BeyondResult
        The loop above each model's fitted band (empty without fitted bands).
    plant_sign : int
        -1 when the plants' low-frequency gain is negative (the loop was designed on -P and
        the controller's gain negated), else 1.
    """

    time_s: float = 0.0
    iterations: int = 0
    solves: int = 0
    starts: int = 0
    backoff_rounds: int = 0
    stages_s: dict[str, float] = field(default_factory=dict)
    stages_cpu_s: dict[str, float] = field(default_factory=dict)
    at_bounds: list[dict[str, Any]] = field(default_factory=list)
    noise: dict[str, Any] = field(default_factory=dict)
    beyond_band: list[BeyondResult] = field(default_factory=list)
    plant_sign: int = 1

    def to_dict(self) -> dict[str, Any]:
        """The plain dict ``TuneResult.info`` was before it was typed: the same keys in the
        same order (``plant_sign`` only when -1), ``beyond_band`` as the results' dicts."""
        out: dict[str, Any] = {
            "time_s": self.time_s, "iterations": self.iterations, "solves": self.solves,
            "starts": self.starts, "backoff_rounds": self.backoff_rounds,
            "stages_s": dict(self.stages_s), "stages_cpu_s": dict(self.stages_cpu_s),
            "at_bounds": [dict(b) for b in self.at_bounds], "noise": self.noise,
            "beyond_band": [r.to_dict() for r in self.beyond_band]}
        if self.plant_sign < 0:
            out["plant_sign"] = -1
        return out

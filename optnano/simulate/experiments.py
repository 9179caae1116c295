"""The seeds' experiments, simulated: every trajectory open loop, open loop with the eq. (10)
decoupling, and closed loop with the tuned controller (for a gains controller also with the
plant's low-frequency inverse fed forward), and the seeds' figures beside them.

``run_experiments`` is what ``optnano run`` calls after the trajectory step.  For a one-axis
trajectory on a two-axis stage it also runs the closed loop with the other axis left free (the
piezo seed's sec. V-C, where the cross-coupling shows) beside the one where that axis holds zero
(sec. V-D).  The seeds' figures beside these runs, set up as the papers ran them, are
:mod:`optnano.seedrepro`'s.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from optnano.errors import InputError
from optnano.simulate.api import simulate
from optnano.simulate.result import DivergedError, SimResult
from optnano.simulate.feedforward import low_frequency_inverse
from optnano.trajectory.reference import read_reference
from optnano.simulate.stage import Stage, stage_from_problem

__all__ = ["ExperimentRun", "run_experiments", "HOLD_S"]

#: seconds at rest appended to every trajectory, so that a steady error exists to measure
HOLD_S = 0.05
OPEN_LOOP, COMPENSATED = "open-loop", "open-loop+compensation"
#: suffix of the tuned controller's name when the model feedforward is added
WITH_FF = "+feedforward"


@dataclass
class ExperimentRun:
    """One simulation of the run (``steps.simulate.runs`` entry, plus its CSV name)."""

    trajectory: str
    controller: str
    metrics: dict[str, Any]
    file: str | None = None
    variant: str = ""
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def feedforward(self) -> bool:
        """A run of the tuned controller with the model feedforward added."""
        return self.controller.endswith(WITH_FF)

    def to_dict(self) -> dict[str, Any]:
        """The summary's entry: ``controller`` one of the contract's (a feedforward run is the
        tuned structure's, with ``"feedforward": true``)."""
        ctrl = self.controller.removesuffix(WITH_FF)
        d: dict[str, Any] = {"trajectory": self.trajectory, "controller": ctrl,
                             "metrics": self.metrics}
        if self.feedforward:
            d["feedforward"] = True
        if self.file:
            d["file"] = self.file
        if self.variant:
            d["variant"] = self.variant
        return {**d, **self.extra}


def _file_tag(structure: str) -> str:
    """The structure's part of a simulation's file name: ``lag_lead``, ``lag_lead+notch``
    (the fixed structures as always), a composition's text with every run of characters other
    than letters and digits one ``_`` (``integrator_lead_lowpass_peak_50_zeta_p_0_01_1``:
    no brackets, ``@`` or ``=`` in a file name)."""
    import re

    if structure in ("lag-lead", "pid", "lag-lead+notch", "smc", "closed-loop"):
        return structure.replace("-", "_")
    return re.sub(r"[^A-Za-z0-9]+", "_", structure).strip("_")


def _one(stage: Stage, ctrl: Any, ref: Any, name: str, traj: str, staging: Path, tag: str,
         **kw: Any) -> ExperimentRun:
    try:
        res: SimResult = simulate(stage, ctrl, ref, hold_s=HOLD_S, seed=1, **kw)
    except DivergedError as exc:
        return ExperimentRun(traj, name, {"diverged": True, "message": str(exc)})
    out = f"sim_{Path(traj).stem.removeprefix('trajectory_')}_{tag}.csv"
    out = res.write(staging / out).name  # .npy past the CSV limit
    return ExperimentRun(traj, name, res.metrics, out)


def run_experiments(problem: Any, gains: Path | Mapping[str, Any], trajectory_files: list[str], staging: Path,
                    extra: dict[str, Any] | None = None,
                    references: Mapping[str, Any] | None = None
                    ) -> tuple[list[ExperimentRun], list[ExperimentRun]]:
    """(the contract's runs, the extra 'other axis free' runs) of every trajectory.

    Parameters
    ----------
    problem : Problem
        The loaded problem (its stage: coupling, hysteresis, ... from the ``stage`` section).
    gains : Path or mapping
        The tuned gains document, or its file.
    trajectory_files : list of str
        Trajectory file names inside ``staging`` (each written there); ``references`` may
        hold them already read (name -> :class:`~optnano.trajectory.reference.Reference`).
    staging : Path
        Where the trajectories are and the ``sim_*.csv`` files go.
    extra : dict, optional
        More controllers by name (``{"mpc": controller}``), run closed loop on every trajectory.
    """
    import json

    stage = stage_from_problem(problem)
    doc = gains if isinstance(gains, Mapping) else json.loads(Path(gains).read_text())
    structure = str(doc.get("structure") or "closed-loop")
    runs: list[ExperimentRun] = []
    free: list[ExperimentRun] = []
    can_invert = len(stage.inverse_models) == stage.system.n_inputs
    for traj in trajectory_files:
        ref = (references or {}).get(traj) or read_reference(staging / traj)
        two_axis_stage = stage.system.n_inputs > 1
        if can_invert:
            runs.append(_one(stage, OPEN_LOOP, ref, OPEN_LOOP, traj, staging, "open_loop"))
            if two_axis_stage:
                runs.append(_one(stage, OPEN_LOOP, ref, COMPENSATED, traj, staging,
                                 "open_loop_compensated", compensate_coupling=True))
        runs.append(_one(stage, gains, ref, structure, traj, staging, _file_tag(structure)))
        if structure != "smc" and _invertible(stage):
            runs.append(_one(stage, gains, ref, f"{structure}{WITH_FF}", traj, staging,
                             f"{_file_tag(structure)}_feedforward", feedforward=True))
        if two_axis_stage and len(ref.axes) == 1:
            other = [a for a in stage.axes if a not in ref.axes]
            r = _one(stage, gains, ref, structure, traj, staging,
                     f"{_file_tag(structure)}_{other[0]}_free", free_axes=other)
            r.variant = f"{other[0]} axis free, no controller"
            r.extra["free_axis"] = other[0]
            free.append(r)
        for name, ctrl in (extra or {}).items():
            runs.append(_one(stage, ctrl, ref, name, traj, staging, name))
    return runs, free


def _invertible(stage: Stage) -> bool:
    """Has every axis a low-frequency inverse to feed forward (no integrator)?"""
    try:
        for a in stage.axes:
            low_frequency_inverse(stage.system, a, 0.0)
    except InputError:
        return False
    return True

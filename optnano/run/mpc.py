"""The mpc step of ``optnano run``, in two halves: the design (the problem's ``mpc:`` section
for its coupled stage, exported to C), which needs neither the tuning nor the trajectories,
and the runs (the designed controller simulated on every trajectory)."""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from optnano.jsonable import to_jsonable
from optnano.run.result import StepResult
from optnano.problem import Problem

__all__ = ["MpcDesign", "mpc_design_step", "mpc_simulations", "mpc_result", "mpc_runs",
           "mpc_step"]


@dataclass
class MpcDesign:
    """The first half of the mpc step (:func:`mpc_design_step`): the designed controller, its
    document and the files written; it needs neither the tuning nor the trajectories."""

    design: Any
    doc: dict[str, Any]
    name: str
    files: list[str]
    time_s: float


def mpc_design_step(problem: Problem, ts_s: float, staging: Path) -> MpcDesign | None:
    """The problem's ``mpc:`` section designed for the coupled stage and exported to C.

    Writes ``mpc.json`` and ``NAME.h``/``NAME.c``; None when the problem has no (enabled)
    ``mpc:`` section.
    """
    from optnano.mpc import MpcController, design_mpc, design_to_dict
    from optnano.mpc.export_c import export_c
    from optnano.mpc.model import check_coupled

    section = problem.section("mpc")
    if section is None or not section.enabled:
        return None
    t0 = time.perf_counter()
    plant = check_coupled(problem.system().system(), str(problem.path))
    design = design_mpc(plant, section.settings(ts_s), source=str(problem.path))
    ctrl = MpcController(design)
    doc = to_jsonable(design_to_dict(design, ctrl.backend.settings_dict()))
    (staging / "mpc.json").write_text(json.dumps(doc, indent=2) + "\n")
    exported = export_c(design, section.name, staging)
    files = ["mpc.json"] + [Path(f).name for f in exported.files]
    return MpcDesign(design, doc, section.name, files, time.perf_counter() - t0)


def mpc_simulations(problem: Problem, built: MpcDesign, trajectories: list[str],
                    staging: Path) -> tuple[list[dict[str, Any]], float]:
    """The designed MPC simulated on each of ``trajectories`` (the stage the problem describes,
    every effect on); writes ``sim_NN_KIND_mpc.csv``.  Returns the runs (controller ``mpc``,
    for ``steps.simulate.runs``) and their time, s."""
    t0 = time.perf_counter()
    runs = [_mpc_run(problem, built.design, traj, staging) for traj in trajectories]
    return runs, time.perf_counter() - t0


def _mpc_run(problem: Problem, design: Any, traj: str, staging: Path) -> dict[str, Any]:
    """The designed MPC simulated on one trajectory file; writes its ``sim_NN_KIND_mpc.csv``."""
    from optnano.mpc import MpcController
    from optnano.mpc.reference import check_reference, reference_positions
    from optnano.simulate import simulate
    from optnano.simulate.filecache import by_file
    from optnano.trajectory.reference import read_reference

    path = staging / traj  # read once (kept as simulate keeps it): checked here, simulated below
    ref = by_file("trajectory", path, lambda: read_reference(path))
    R = reference_positions(ref, design.axes)
    # the bounds are absolute, in the linear model's coordinates (simulate shifts them to its
    # deviations from the start: optnano/simulate/operating_point.py)
    check_reference(design, R, ref.t, source=f"{problem.path}: mpc, {traj}")
    res = simulate(problem, MpcController(design), ref)
    stem = Path(traj).stem.replace("trajectory_", "sim_")
    out = res.write(staging / f"{stem}_mpc.csv").name  # .npy past the CSV limit
    return {"trajectory": traj, "controller": "mpc", "metrics": res.metrics, "file": out,
            "qp": res.metrics["qp"]}


def mpc_result(built: MpcDesign, runs: list[dict[str, Any]],
               runs_time_s: float) -> tuple[StepResult, list[dict[str, Any]]]:
    """The mpc step from its design and its runs (in trajectory order); ``time_s`` is the
    design's time plus the runs' (``runs_time_s``, wherever they ran)."""
    design, doc = built.design, built.doc
    summary = {"axes": list(design.axes), "ts_s": design.ts_s, "horizon": design.horizon,
               "solver": design.solver.value, "name": built.name,
               "weights": doc["weights"], "bounds": doc["bounds"],
               "observer": {"disturbance": design.observer.disturbance.value,
                            "spectral_radius": design.observer.spectral_radius},
               "runs": [{k: r[k] for k in ("trajectory", "file")} | {
                   "rms_contour_m": r["metrics"].get("contour", {}).get("rms_error_m"),
                   "max_errors_m": {a: m["max_error_m"] for a, m in r["metrics"]["axes"].items()},
                   "controller_time_us": r["metrics"].get("controller_time_us"),
                   "qp": r["qp"]} for r in runs]}
    files = list(built.files) + [r["file"] for r in runs]
    return StepResult("mpc", summary, files, built.time_s + runs_time_s), runs


def mpc_runs(problem: Problem, built: MpcDesign, trajectories: list[str],
             staging: Path) -> tuple[StepResult, list[dict[str, Any]]]:
    """The second half of the mpc step: :func:`mpc_simulations` on every trajectory, then
    :func:`mpc_result`."""
    runs, seconds = mpc_simulations(problem, built, trajectories, staging)
    return mpc_result(built, runs, seconds)


def mpc_step(problem: Problem, ts_s: float, trajectories: list[str],
             staging: Path) -> tuple[StepResult, list[dict[str, Any]]] | None:
    """The problem's ``mpc:`` section: build the MPC of the coupled stage, export it to C and
    simulate it on every trajectory (:func:`mpc_design_step`, then :func:`mpc_runs`).

    Writes ``mpc.json``, ``NAME.h``/``NAME.c`` and ``sim_NN_KIND_mpc.csv``; returns the step
    and the simulation runs (controller ``mpc``) for ``steps.simulate.runs``.  None when the
    problem has no (enabled) ``mpc:`` section.
    """
    built = mpc_design_step(problem, ts_s, staging)
    return None if built is None else mpc_runs(problem, built, trajectories, staging)

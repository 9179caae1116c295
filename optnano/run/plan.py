"""The plan of ``optnano run``: its steps as data (name, needs, produces), each a call of a pure
step function (:mod:`optnano.run.steps`, :mod:`~optnano.run.simulate`, :mod:`~optnano.run.mpc`,
:mod:`~optnano.run.report`) on the results of the steps it needs.  The package docstring
(:mod:`optnano.run`) draws it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from optnano.problem import Problem
from optnano.run.checks import check_mpc_references, simulation_warnings
from optnano.run.executor import Step
from optnano.run.mpc import MpcDesign, mpc_design_step, mpc_runs
from optnano.run.report import DesignFigures, design_figures, report_step, stage_problem
from optnano.run.result import StepResult
from optnano.run.simulate import simulate_step
from optnano.run.steps import (export_step, identify_step, measure_step, trajectory_step,
                               tune_step)

__all__ = ["RunContext", "PLAN", "STEP_ORDER", "announced_count"]

Results = Mapping[str, Any]


@dataclass(frozen=True)
class RunContext:
    """What every step of a run may read: the problem, the staging folder, the run's options."""

    problem: Problem
    staging: Path
    out_dir: str
    ts_s: float
    command_line: list[str] | None = None
    max_samples: int | None = None


def _measure(ctx: RunContext, r: Results) -> tuple[Any, StepResult]:
    return measure_step(ctx.problem, ctx.staging)


def _identify(ctx: RunContext, r: Results) -> tuple[Any, StepResult]:
    return identify_step(ctx.problem, r["measure"][0], ctx.staging)


def _tune(ctx: RunContext, r: Results) -> tuple[dict[str, Any], StepResult]:
    return tune_step(ctx.problem, r["identify"][0], ctx.staging, r["measure"][0])


def _export(ctx: RunContext, r: Results) -> StepResult:
    doc, tuned = r["tune"]
    return export_step(ctx.problem, ctx.staging, tuned.models, gains=doc, verified=tuned.verified)


def _trajectory(ctx: RunContext, r: Results) -> StepResult:
    return trajectory_step(ctx.problem, ctx.ts_s, ctx.staging, ctx.max_samples)


def _trajectory_files(r: Results) -> list[str]:
    return [f for f in r["trajectory"].files if f.endswith((".csv", ".npy"))]


def _mpc_design(ctx: RunContext, r: Results) -> MpcDesign | None:
    return mpc_design_step(ctx.problem, ctx.ts_s, ctx.staging)


def _mpc_check(ctx: RunContext, r: Results) -> None:
    """The MPC's bounds against every trajectory, before any simulation starts."""
    if r["mpc_design"] is not None:
        check_mpc_references(ctx.problem, r["mpc_design"].design, _trajectory_files(r),
                             ctx.staging)


def _simulate(ctx: RunContext, r: Results) -> StepResult:
    if ctx.problem.measured:  # no model of the stage to simulate: the loop is checked on data
        return StepResult("simulate", {"runs": [], "skipped": "the plant is measured data: no "
                                       "stage model to simulate"}, [])
    return simulate_step(ctx.problem, ctx.staging, r["tune"][0], _trajectory_files(r))


def _mpc(ctx: RunContext, r: Results) -> tuple[StepResult, list[dict[str, Any]]] | None:
    built = r["mpc_design"]
    return None if built is None else mpc_runs(ctx.problem, built, _trajectory_files(r),
                                               ctx.staging)


def _stage(ctx: RunContext, r: Results) -> None:
    stage_problem(ctx.problem, ctx.staging, ctx.command_line)


def design_steps(r: Results) -> list[StepResult]:
    """The StepResults of the design steps, in the summary's order."""
    return [r["measure"][1], r["identify"][1], r["tune"][1], r["export"], r["trajectory"]]


def _figures(ctx: RunContext, r: Results) -> DesignFigures:
    return design_figures(ctx.problem, ctx.staging, design_steps(r), ctx.out_dir)


def _collect(ctx: RunContext, r: Results) -> list[StepResult]:
    """Every step's result in the summary's order, the MPC's runs added to the simulations'
    and the simulations' warnings set (before the report, which shows them)."""
    steps = design_steps(r)
    sim = r["simulate"]
    steps.append(sim)
    if r.get("mpc") is not None:
        step, runs = r["mpc"]
        steps.append(step)
        sim.summary.setdefault("runs", []).extend(runs)
    sim.summary["warnings"] = simulation_warnings(sim.summary)
    return steps


def _report(ctx: RunContext, r: Results) -> StepResult:
    return report_step(ctx.problem, ctx.staging, r["collect"], ctx.out_dir, ctx.command_line,
                       r["figures"])


def _mpc_enabled(problem: Problem) -> bool:
    section = problem.section("mpc")
    return section is not None and bool(section.enabled)


#: the design steps, whose results the figures and the report show
_DESIGN = ("measure", "identify", "tune", "export", "trajectory")

PLAN: tuple[Step, ...] = (
    Step("measure", (), ("frf.csv",), _measure, main_thread=True,
         say=lambda c, r: f"measure: {c.problem.name}"),
    Step("mpc_design", (), ("mpc.json", "NAME.h", "NAME.c"), _mpc_design),
    Step("stage", (), ("problem.yaml", "provenance.json"), _stage),
    Step("identify", ("measure",), ("model.json",), _identify, main_thread=True,
         say=lambda c, r: (f"identify: {c.problem.identify.get('model', 'mbk')} on "
                           f"{len(r['measure'][0])} points")),
    Step("tune", ("identify", "measure"), ("gains.json",), _tune, main_thread=True,
         say=lambda c, r: f"tune: {c.problem.tune.get('structure', 'lag-lead')}"),
    Step("export", ("tune",), ("NAME.h", "NAME_coeffs.json", "..."), _export, main_thread=True,
         say=lambda c, r: "export"),
    Step("trajectory", (), ("trajectory_*.csv",), _trajectory, after=("export",),
         say=lambda c, r: (f"trajectories at {c.ts_s:g} s" if not c.problem.measured
                           else "trajectories: none (the plant is measured data)")),
    Step("mpc_check", ("mpc_design", "trajectory"), (), _mpc_check),
    Step("simulate", ("tune", "trajectory", "mpc_check"), ("sim_*.csv",), _simulate,
         say=lambda c, r: ("simulate: every trajectory on the stage (open loop where the plant "
                           "has an inverse, closed loop)" if not c.problem.measured else
                           "simulate: none (no model of the stage; the loop is checked on the "
                           "data)")),
    Step("mpc", ("mpc_design", "trajectory", "mpc_check"), ("sim_*_mpc.csv",), _mpc,
         say=lambda c, r: ("mpc: the coupled stage's MPC, simulated on every trajectory"
                           if r["mpc_design"] is not None else None)),
    Step("figures", (*_DESIGN, "mpc_design", "stage"), ("fit.png", "loop.png"), _figures),
    Step("collect", (*_DESIGN, "simulate", "mpc"), (), _collect),
    Step("report", ("collect", "figures"), ("report.html", "report.pdf"), _report,
         main_thread=True, say=lambda c, r: "report: report.html and report.pdf"),
)

#: the steps that say a progress line, for the count ``[i/n]`` (mpc only when enabled)
STEP_ORDER = ("measure", "identify", "tune", "export", "trajectory", "simulate", "mpc", "report")


def announced_count(problem: Problem) -> int:
    """How many progress lines a run of ``problem`` says."""
    return len(STEP_ORDER) - (0 if _mpc_enabled(problem) else 1)

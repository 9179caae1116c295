"""The run's report steps: the problem staged, the design figures drawn while the simulations
run, the reports written last (see :mod:`optnano.run`)."""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from optnano.errors import ModelError
from optnano.run.result import RunResult, StepResult
from optnano.problem import Problem

if TYPE_CHECKING:
    from optnano.report.figrender import RenderedFigure

__all__ = ["stage_problem", "design_figures", "report_step", "DesignFigures", "PNG_FIGURES"]


@dataclass
class DesignFigures:
    """The design figures drawn while the simulations ran, and what building them read and
    computed (:class:`optnano.report.build.ReportMemo`), which the report step reuses."""

    figures: dict[str, RenderedFigure] = field(default_factory=dict)
    memo: Any = None


def stage_problem(problem: Problem, staging: Path, command_line: list[str] | None = None) -> None:
    """Stage ``problem.yaml`` (the problem file, verbatim) and ``provenance.json``, so that
    ``optnano report DIR`` rebuilds the same reports from the folder alone."""
    from optnano.report.provenance import provenance_record

    text = Path(problem.path).read_text(encoding="utf-8")
    (staging / "problem.yaml").write_text(text, encoding="utf-8")
    record = provenance_record(text, str(problem.path), command_line)
    (staging / "provenance.json").write_text(json.dumps(record, indent=2) + "\n")


#: the run's figures as PNG: each file, the report's figure it shows and its dots per inch
PNG_FIGURES = {"fit.png": ("fit", 130.0), "loop.png": ("bode", 130.0)}


def design_figures(problem: Problem, staging: Path, steps: list[StepResult],
                   out_dir: str) -> DesignFigures:
    """The report's figures of the data and fit, the loop and the trajectories, drawn from the
    staged documents (complete once the trajectories are written; the simulations do not
    change them): drawn while the simulations run, used by :func:`report_step`.  Also stages
    ``fit.png`` (the data against the model) and ``loop.png`` (the loop on every plant), the
    same figures as PNG (:data:`PNG_FIGURES`)."""
    from optnano.report.build import ReportMemo, draw_figures

    summary = RunResult(problem.name, problem.title, out_dir, steps).to_dict()
    memo = ReportMemo()
    drawn = draw_figures(staging, summary, problem, png=dict(PNG_FIGURES.values()), memo=memo)
    for name, (key, _) in PNG_FIGURES.items():
        fig = drawn.get(key)
        if fig is None or fig.png is None:
            raise ModelError(f"{name}: the report of this run has no {key} figure to draw it "
                             "from (the run's documents are incomplete).")
        (staging / name).write_bytes(fig.png)
    return DesignFigures(drawn, memo)


def report_step(problem: Problem, staging: Path, steps: list[StepResult], out_dir: str,
                command_line: list[str] | None = None,
                figures: DesignFigures | None = None) -> StepResult:
    """The last step: ``report.html`` and ``report.pdf`` from the staged documents (see
    :func:`optnano.report.write_report`; ``figures``: those drawn already, with what drawing
    them read and computed).

    Stages ``problem.yaml`` and ``provenance.json`` first unless they are there
    (:func:`stage_problem`).
    """
    from optnano.report import write_report

    t0 = time.perf_counter()
    if not (staging / "provenance.json").is_file():
        stage_problem(problem, staging, command_line)
    summary = RunResult(problem.name, problem.title, out_dir, steps).to_dict()
    files = write_report(staging, summary=summary, command_line=command_line, problem=problem,
                         figures=figures.figures if figures is not None else None,
                         memo=figures.memo if figures is not None else None)
    return StepResult("report", files.to_dict(), ["report.html", "report.pdf", "problem.yaml",
                                                  "provenance.json"], time.perf_counter() - t0)

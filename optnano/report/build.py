"""Build the report of a run folder and write ``report.html`` and ``report.pdf``.

:func:`build_report` reads the folder's documents (:mod:`optnano.report.rundir`), rebuilds the
tuned loop as the tuner verified it (:mod:`optnano.report.loopdata`) and assembles the sections;
:func:`write_report` renders both files in memory and writes them atomically (a failure leaves
the folder as it was).
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping, Sequence

import numpy as np

from optnano.atomic import atomic_write, check_writable
from optnano.errors import InputError, OptnanoError
from optnano.report.content import FigureBlock, Para, Report, Section, TableBlock
from optnano.report.figrender import RenderedFigure, render_figures
from optnano.report.rundir import RunFolder, load_run

if TYPE_CHECKING:
    from optnano.report.pdfplace import Placement

__all__ = ["build_report", "write_report", "draw_figures", "ReportFiles", "ReportMemo",
           "REPORT_FILES", "DESIGN_SECTIONS"]

REPORT_FILES = ("report.html", "report.pdf")
#: the sections whose figures show only what exists before the simulations (data and fit, the
#: loop, the trajectories)
DESIGN_SECTIONS = ("fit", "loop", "trajectories")


@dataclass
class ReportFiles:
    """What :func:`write_report` wrote."""

    html: Path
    pdf: Path
    html_bytes: int
    pdf_bytes: int
    figures: int
    time_s: float
    sections: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        return {"html": self.html.name, "pdf": self.pdf.name, "html_bytes": self.html_bytes,
                "pdf_bytes": self.pdf_bytes, "figures": self.figures, "time_s": self.time_s,
                "sections": list(self.sections)}


@dataclass
class ReportMemo:
    """What one build of a folder's report read and computed from the design documents, kept
    for the next build of the same folder while those documents are unchanged (``optnano run``
    builds the report twice: its design figures while the simulations run, then the whole
    report; the second build reuses the first's FRF, model, loop and trajectory tables).

    Attributes
    ----------
    frf : FRF or None
        ``frf.csv`` as read.
    plant : Plant or None
        ``model.json``'s plant.
    loop : tuple or None
        The loop curves, step responses and plants that could not be rebuilt (:func:`_loop`).
    tables : dict
        The trajectory tables, file name -> columns.
    filled : bool
        Whether a build has filled it.
    """

    frf: Any = None
    plant: Any = None
    loop: tuple[list[Any], list[Any], list[str]] | None = None
    tables: dict[str, Any] = field(default_factory=dict)
    filled: bool = False


def _problem(run: RunFolder, given: Any = None) -> tuple[Any, str | None, str | None]:
    """The folder's problem, its text, and why it could not be loaded (None when it was)."""
    from optnano.problem import load_problem

    if run.problem_path is None:
        return None, None, None
    text = run.problem_path.read_text(encoding="utf-8", errors="replace")
    if given is not None:
        return given, text, None
    try:
        return load_problem(run.problem_path), text, None
    except OptnanoError as exc:  # e.g. a data file next to the original problem: show what we can
        return None, text, str(exc)


def _loop(run: RunFolder, plant: Any, problem: Any,
          frf: Any = None) -> tuple[list[Any], list[Any], list[str]]:
    from optnano.report.loopdata import data_curves, loop_curves, loop_plants, step_response

    if not run.gains:
        return [], [], []
    physical = list(zip(problem.plant_labels(), problem.plants())) if problem is not None else []
    if plant is not None and run.model_path is not None:  # a plant named by its file's path
        physical += [(str(m.get("plant")), plant) for m in run.gains.get("margins") or []
                     if Path(str(m.get("plant", ""))).name == run.model_path.name]
    plants, missing = loop_plants(run.gains, plant, physical)
    on_data = data_curves(run.gains, frf)  # the loop on the measured lines, beside the models'
    missing = [n for n in missing if n not in {c.name for c in on_data}]
    curves = loop_curves(run.gains, plants) + on_data
    cross = [float(m.get("crossover_hz")) for m in run.gains.get("margins") or []
             if isinstance(m.get("crossover_hz"), (int, float)) and m.get("crossover_hz", 0) > 0]
    duration = 12.0 / min(cross) if cross else 0.05
    sampled = {c.name: c.sampled for c in curves}
    steps = [(name, *step_response(run.gains, p, duration, sampled=sampled.get(name)))
             for name, p in plants]
    return curves, steps, missing


def _provenance_section(run: RunFolder, now: dict[str, Any]) -> Section:
    from optnano.report.provenance import provenance_rows

    sec = Section("provenance", "Provenance")
    if run.provenance:
        sec.blocks.append(TableBlock(["item", "value"], provenance_rows(run.provenance),
                                     "The run (provenance.json, written by optnano run).",
                                     key="provenance-run"))
    else:
        sec.blocks.append(Para("The folder has no provenance.json (a run of an older optnano).", "note"))
    sec.blocks.append(TableBlock(["item", "value"], provenance_rows(now)[:2] + provenance_rows(now)[4:6],
                                 "This report was built by:", key="provenance-report"))
    return sec


def _provenance_now(now: dict[str, Any]) -> Section:
    from optnano.report.provenance import provenance_rows

    return Section("provenance", "Provenance", [TableBlock(
        ["item", "value"], provenance_rows(now)[:2] + provenance_rows(now)[4:6],
        "This report was built by:", key="provenance-report")])


def build_report(folder: str | os.PathLike[str], summary: dict[str, Any] | None = None,
                 command_line: Sequence[str] | None = None, problem: Any = None,
                 memo: ReportMemo | None = None) -> Report:
    """The report of a run folder (no file written).

    Parameters
    ----------
    folder : path-like
        The run folder.
    summary : dict, optional
        The run summary, when ``summary.json`` is not written yet (``optnano run`` builds the
        report before it writes the summary that lists the report).
    command_line : sequence of str, optional
        The command building the report (for provenance; default ``sys.argv``).
    problem : Problem, optional
        The loaded ``problem.yaml`` (``optnano run`` has it already); default: read it.
    memo : ReportMemo, optional
        Filled by this build when empty; when filled (by an earlier build of the same folder,
        whose design documents have not changed since), its FRF, plant, loop and trajectory
        tables are used instead of reading and computing them again.
    """
    from optnano.frf.reader import read_frf
    from optnano.plants.document import plant_from_dict
    from optnano.report.provenance import provenance_record
    from optnano.report.sections_design import (controller_section, fit_section, loop_section,
                                                problem_section)
    from optnano.report.sections_motion import simulation_section, trajectory_section
    from optnano.report.sections_results import results_section
    from optnano.report.seedfigs import seed_of, seed_section

    from optnano.report.sections_sweep import SWEEP_SCHEMA, sweep_report, sweep_summary

    sweep = summary if (summary or {}).get("schema") == SWEEP_SCHEMA else (
        sweep_summary(Path(folder)) if summary is None else None)
    if sweep is not None:  # a sweep's folder: its section, by the same renderers
        now = provenance_record(None, None, command_line)
        return sweep_report(Path(folder), sweep, _provenance_now(now))
    memo = ReportMemo() if memo is None else memo
    run = load_run(folder, summary, memo.tables)
    problem, problem_text, problem_error = _problem(run, problem)
    if not memo.filled:
        memo.frf = read_frf(run.frf_path) if run.frf_path is not None else None
        memo.plant = plant_from_dict(run.model, source=str(run.model_path)) if run.model else None
        memo.loop = _loop(run, memo.plant, problem, memo.frf)
        memo.filled = True
    frf, plant = memo.frf, memo.plant
    curves, steps, missing = memo.loop or ([], [], [])
    units = (run.model or {}).get("units") or {}
    noise_units = f"{units.get('output', 'm')}/{units.get('input', 'V')}"
    # results first, then how they came about; the problem's inputs last
    sections = [results_section(run), fit_section(run, frf, plant),
                loop_section(run, curves, steps, missing, noise_units), controller_section(run),
                trajectory_section(run), simulation_section(run, _has_simulate())]
    title = f"optnano report: {run.summary.get('problem', run.path.name)}"
    now = provenance_record(problem_text, str(run.problem_path) if run.problem_path else None,
                            command_line)
    date = (run.provenance or now).get("date_utc")
    report = Report(title, f"{run.summary.get('title', '')} — run of {date}, optnano "
                    f"{now['versions']['optnano']}", sections)
    report.number_figures()
    numbers = {f.key: f.number for f in report.figures()}
    seed = seed_of(problem.provenance) if problem is not None else None
    if run.origin == "run" or seed is not None:
        report.sections.append(seed_section(run, seed, numbers))
        report.number_figures()  # the seed section's own figures follow the others
    if run.origin == "run" or problem is not None:
        report.sections.append(problem_section(problem, problem_text, problem_error))
    report.sections.append(_provenance_section(run, now))
    return report


def _has_simulate() -> bool:
    import importlib.util

    return importlib.util.find_spec("optnano.sim") is not None or \
        importlib.util.find_spec("optnano.simulate") is not None


def write_report(folder: str | os.PathLike[str], summary: dict[str, Any] | None = None,
                 command_line: Sequence[str] | None = None, problem: Any = None,
                 figures: Mapping[str, RenderedFigure] | None = None,
                 memo: ReportMemo | None = None) -> ReportFiles:
    """Build the report of ``folder`` and write ``report.html`` and ``report.pdf`` into it.

    Both are rendered in memory first and then written atomically, so a failure leaves any
    existing reports exactly as they were.  Each figure is drawn once for both reports (SVG
    for the HTML, a one-page PDF placed into the PDF's page).

    Parameters
    ----------
    figures : mapping, optional
        Figures drawn already (figure key -> :class:`RenderedFigure`, e.g. by
        :func:`draw_figures` while the run was still simulating); the report's other figures
        are drawn here.
    memo : ReportMemo, optional
        What an earlier build of this folder's report read and computed (:func:`draw_figures`'s),
        reused (see :func:`build_report`).

    Raises
    ------
    InputError
        The folder is not a run folder, a document is invalid, or it is not writable.
    """
    from optnano.report.html import render_html
    from optnano.report.pdf import PAGE_H_IN, render_pages
    from optnano.report.pdfplace import place_figures

    t0 = time.perf_counter()
    path = Path(folder)
    if path.exists() and not path.is_dir():
        raise InputError(f"{path}: is a file, not a folder (optnano report reads a folder of "
                         "optnano documents, such as one that optnano run wrote).")
    if not path.is_dir():
        raise InputError(f"{path}: no such folder (optnano report reads a folder of optnano "
                         "documents, such as one that optnano run wrote).")
    for name in REPORT_FILES:
        check_writable(path / name)
    report = build_report(path, summary, command_line, problem, memo)
    have = {k: v for k, v in (figures or {}).items() if k in {b.key for b in report.figures()}}
    drawn = {**have, **render_figures([b for b in report.figures() if b.key not in have])}
    pages, placements, outline = render_pages(report)
    html_text = render_html(report, drawn)
    pdf_bytes = place_figures(pages, placements, {k: f.pdf for k, f in drawn.items()}, PAGE_H_IN,
                              outline)
    html_path = atomic_write(path / REPORT_FILES[0], html_text)
    pdf_path = atomic_write(path / REPORT_FILES[1], pdf_bytes)
    return ReportFiles(html_path, pdf_path, len(html_text.encode("utf-8")), len(pdf_bytes),
                       len(report.figures()), float(np.round(time.perf_counter() - t0, 4)),
                       tuple(sec.key for sec in report.sections))


def draw_figures(folder: str | os.PathLike[str], summary: dict[str, Any],
                 problem: Any = None, sections: Sequence[str] = DESIGN_SECTIONS,
                 png: Mapping[str, float] | None = None,
                 memo: ReportMemo | None = None) -> dict[str, RenderedFigure]:
    """The figures of ``sections`` of the report of ``folder`` as it is now, drawn (those
    named in ``png``, figure key -> dots per inch, also as PNG).

    ``optnano run`` draws the design and trajectory figures while the simulations run: the
    documents they show (the data, the model, the gains, the trajectories) are complete by
    then and no longer change, so each figure is the one the finished report would draw.
    """
    report = build_report(folder, summary, problem=problem, memo=memo)
    blocks = [b for sec in report.sections if sec.key in sections for b in sec.blocks
              if isinstance(b, FigureBlock)]
    drawn = render_figures(blocks, png=png)
    return {b.key: drawn[b.key] for b in blocks}

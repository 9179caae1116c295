"""What a run folder holds, read once for the report.

``optnano run`` leaves documents in its folder (``summary.json``, ``model.json``, ``gains.json``,
``frf.csv``, the trajectory and simulation CSVs, the exported files, ``problem.yaml`` and
``provenance.json``).  :func:`load_run` reads every one that is there; the report shows what it
finds and says what is missing.  Only ``summary.json`` is required.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from optnano.errors import InputError, ModelError
from optnano.jsonable import read_json

__all__ = ["Table", "SimRun", "RunFolder", "load_run", "read_columns", "SIM_AXES"]

#: the axis suffixes of a simulation CSV (``r_x, y_x, u_x, e_x`` ...)
SIM_AXES = ("x", "y")

Table = dict[str, np.ndarray]


@dataclass
class SimRun:
    """One simulation of the run: ``summary.json`` ``steps.simulate.runs`` entry and its CSV.

    Attributes
    ----------
    trajectory : str
        The trajectory file's name.
    controller : str
        ``open-loop``, ``open-loop+compensation``, the tuned structure or ``mpc``.
    metrics : dict
        The simulation summary (``optnano.sim/1``: ``axes``, ``contour`` ...).
    file : str or None
        The ``sim_*.csv`` it wrote, when known.
    columns : dict or None
        That CSV's columns (name -> array; ``t`` in s, positions in m).
    variant : str
        How the run differs from the plain one (``other axis free`` ...), or ``""``.
    """

    trajectory: str
    controller: str
    metrics: dict[str, Any]
    file: str | None = None
    columns: Table | None = None
    variant: str = ""

    @property
    def label(self) -> str:
        """The controller, with the variant when there is one (``smc (other axis free)``)."""
        return f"{self.controller} ({self.variant})" if self.variant else self.controller

    @property
    def axes(self) -> list[str]:
        """The axes present in the CSV (or the metrics)."""
        if self.columns is not None:
            return [a for a in SIM_AXES if f"e_{a}" in self.columns]
        return [a for a in SIM_AXES if a in (self.metrics.get("axes") or {})]


@dataclass
class RunFolder:
    """The documents of one run folder (None where a document is absent)."""

    path: Path
    summary: dict[str, Any]
    model: dict[str, Any] | None = None
    gains: dict[str, Any] | None = None
    mpc: dict[str, Any] | None = None
    frf_path: Path | None = None
    problem_path: Path | None = None
    provenance: dict[str, Any] | None = None
    trajectories: dict[str, Table] = field(default_factory=dict)
    sims: list[SimRun] = field(default_factory=list)
    exports: list[str] = field(default_factory=list)
    #: what the folder holds that the report cannot show, or lacks that it should (each names
    #: the file and why); the report lists them at its start
    notes: list[str] = field(default_factory=list)
    #: ``"run"`` (a folder optnano run wrote: summary.json) or ``"documents"`` (found by content)
    origin: str = "run"
    #: the files the model, gains and MPC documents were read from
    model_path: Path | None = None
    gains_path: Path | None = None
    mpc_path: Path | None = None

    def step(self, name: str) -> dict[str, Any]:
        """``summary.json`` ``steps.NAME`` (empty when the step did not run)."""
        steps = self.summary.get("steps") or {}
        out = steps.get(name) if isinstance(steps, dict) else None
        return out if isinstance(out, dict) else {}


def read_columns(path: Path, max_rows: int | None = None) -> Table:
    """A numeric CSV with one header row (``#`` lines are comments), or a ``.npy`` table of
    named columns, as name -> column; a simulation table that this process wrote is not parsed
    again (what its writer kept: the same numbers, :meth:`optnano.simulate.result.SimResult.
    to_csv`).

    Raises
    ------
    ModelError
        The file is unreadable, has no header, or a value is not a number.
    """
    if max_rows is None:
        from optnano.simulate.filecache import TABLE_KIND, by_file

        return dict(by_file(TABLE_KIND, path, lambda: _read_columns(path)))
    return _read_columns(path, max_rows)


def _read_columns(path: Path, max_rows: int | None = None) -> Table:
    """A numeric CSV with one header row (``#`` lines are comments), or a ``.npy`` table of
    named columns (:mod:`optnano.npytable`: large trajectories and simulations), as name ->
    column.

    Raises
    ------
    ModelError
        The file is unreadable, has no header, or a value is not a number.
    """
    from optnano.npytable import is_npy, read_table_npy

    if is_npy(path):
        try:
            cols = dict(read_table_npy(path))
        except InputError as exc:
            raise ModelError(str(exc)) from None
        return {n: c[:max_rows] if max_rows is not None else c for n, c in cols.items()}
    try:
        with open(path, encoding="utf-8") as fh:
            header, header_line = "", 0
            for header_line, line in enumerate(fh, 1):
                if line.strip() and not line.lstrip().startswith("#"):
                    header = line
                    break
            names = [h.strip() for h in header.split(",")]
            if not header or not all(names):
                raise ModelError(f"{path}: no header row (expected column names such as t, x).")
            try:
                data = np.loadtxt(fh, delimiter=",", comments="#", ndmin=2, max_rows=max_rows)
            except ValueError:
                fh.seek(0)
                raise ModelError(_bad_row(path, fh, header_line, len(names))) from None
    except OSError as exc:
        raise ModelError(f"{path}: cannot read it ({exc.strerror}).") from None
    except UnicodeDecodeError:
        raise ModelError(f"{path}: not a text CSV (expected UTF-8 text).") from None
    if data.size and data.shape[1] != len(names):
        raise ModelError(f"{path}: {data.shape[1]} values per row for {len(names)} columns.")
    if data.size and not np.all(np.isfinite(data)):
        row, col = (int(v) for v in np.argwhere(~np.isfinite(data))[0])
        raise ModelError(f"{path}: line {_data_line(path, header_line, row)}, column "
                         f"{names[col]}: {data[row, col]} (expected a finite number).")
    return {n: data[:, i] if data.size else np.zeros(0) for i, n in enumerate(names)}


def _data_line(path: Path, header_line: int, row: int) -> int:
    """The line number of data row ``row`` (0-based, comments and blank lines skipped) of the
    CSV whose header is line ``header_line``."""
    with open(path, encoding="utf-8") as fh:
        seen = -1
        for n, line in enumerate(fh, 1):
            if n > header_line and line.split("#", 1)[0].strip():
                seen += 1
                if seen == row:
                    return n
    return header_line + row + 1


def _bad_row(path: Path, fh: Any, header_line: int, ncol: int) -> str:
    """The message for the first line after the header (line ``header_line``) of ``fh`` that
    is not ``ncol`` numbers."""
    for n, line in enumerate(fh, 1):
        text = line.split("#", 1)[0].strip()
        if n <= header_line or not text:
            continue
        values = text.split(",")
        if len(values) != ncol:
            return (f"{path}: line {n} has {len(values)} values, the header names {ncol} "
                    "columns (a truncated or edited file?).")
        for v in values:
            try:
                float(v)
            except ValueError:
                return f"{path}: line {n}: {v.strip()!r} is not a number."
    return f"{path}: not a numeric CSV (expected {ncol} numbers per line after the header)."


def _optional_json(path: Path, what: str) -> dict[str, Any] | None:
    if not path.exists():
        return None
    doc = read_json(path, what)
    if not isinstance(doc, dict):
        raise ModelError(f"{path}: {what} must be a JSON object.")
    return doc


def _gains_json(path: Path) -> dict[str, Any] | None:
    """gains.json, checked here so that a bad field is reported with the file's name."""
    from optnano.gains import gains_from_dict

    doc = _optional_json(path, "a gains document (gains.json)")
    if doc is not None:
        gains_from_dict(doc, source=str(path))
    return doc


def _sim_runs(folder: Path, summary: dict[str, Any]) -> list[SimRun]:
    steps = summary.get("steps") or {}
    sim = (steps.get("simulate") or {}) if isinstance(steps, dict) else {}
    runs: list[SimRun] = []
    listed = sim.get("runs") or []
    for key in ("runs", "other_axis_free", "feedforward"):
        for i, r in enumerate(sim.get(key) or []):
            if key == "other_axis_free" and r in listed:
                continue  # also in runs (with its free_axis): read once
            if not isinstance(r, dict) or not isinstance(r.get("metrics", {}), dict):
                raise ModelError(f"{folder / 'summary.json'}: steps.simulate.{key}[{i}] must be "
                                 "an object with trajectory, controller and metrics.")
            file = r.get("file") or r.get("sim")
            variant = r.get("variant") or ("other axis free" if key == "other_axis_free" else "")
            ctrl = str(r.get("controller", "")) + ("+feedforward" if r.get("feedforward") else "")
            run = SimRun(str(r.get("trajectory", "")), ctrl,
                         dict(r.get("metrics") or {}), str(file) if file else None,
                         variant=str(variant))
            if run.file and (folder / run.file).is_file():
                run.columns = read_columns(folder / run.file)
            runs.append(run)
    return runs


def _missing_csv_notes(runs: list[SimRun]) -> list[str]:
    """A note per simulation whose CSV is listed but not in the folder (its curves are then
    absent from the figures, its numbers only in the tables)."""
    return [f"{r.file or 'a simulation CSV'} ({r.trajectory}, {r.label}): listed in summary.json "
            "but not in the folder; its curves are missing from the tracking, command and "
            "circle figures (its numbers are in the tables)." for r in runs if r.columns is None]


def _mpc_note(path: Path, doc: dict[str, Any] | None) -> str | None:
    """Why an MPC document cannot be used as it is (it is read as the controller would be), or
    None."""
    if doc is None:
        return None
    from optnano.mpc.document import design_from_dict

    try:
        design_from_dict(doc, source=str(path))
    except (InputError, ValueError) as exc:
        return f"{exc} The MPC's settings below are shown as written, not as a usable controller."
    return None


def load_run(folder: str | os.PathLike[str], summary: dict[str, Any] | None = None,
             tables: dict[str, Table] | None = None) -> RunFolder:
    """Read every document of a folder.

    A folder ``optnano run`` wrote is read by its ``summary.json``; ``summary`` stands in for it
    when that is not written yet (``optnano run`` builds the report before it writes the
    summary that lists the report).  Any other folder is read by content
    (:func:`optnano.report.discover.discover`): every model, gains and MPC document by its
    schema, FRF, trajectory and simulation CSVs by their headers.

    ``tables``: the trajectory tables read already by an earlier load of the same folder (file
    name -> columns; the files have not changed since), reused, and the ones read now added.

    Raises
    ------
    InputError
        The folder is missing or holds no optnano document, or a document is invalid (the
        message names the file).
    """
    path = Path(folder)
    if path.exists() and not path.is_dir():
        raise InputError(f"{path}: is a file, not a folder (optnano report reads a folder of "
                         "optnano documents).")
    if not path.is_dir():
        raise InputError(f"{path}: no such folder (optnano report reads a folder of optnano "
                         "documents).")
    if summary is None:
        summary = _optional_json(path / "summary.json", "a run summary (summary.json)")
    run = (_run_folder(path, summary, {} if tables is None else tables) if summary is not None
           else _documents_folder(path))
    note = _mpc_note(run.mpc_path, run.mpc) if run.mpc_path is not None else None
    if note:
        run.notes.append(note)
    run.notes += _missing_csv_notes(run.sims)
    return run


def _run_folder(path: Path, summary: dict[str, Any], tables: dict[str, Table]) -> RunFolder:
    """A folder optnano run wrote, read by the names it gives its documents."""
    run = RunFolder(path, summary,
                    model=_optional_json(path / "model.json", "a model document (model.json)"),
                    gains=_gains_json(path / "gains.json"),
                    mpc=_optional_json(path / "mpc.json", "an MPC document (mpc.json)"),
                    provenance=_optional_json(path / "provenance.json",
                                              "a provenance record (provenance.json)"))
    run.model_path = path / "model.json" if run.model is not None else None
    run.gains_path = path / "gains.json" if run.gains is not None else None
    run.mpc_path = path / "mpc.json" if run.mpc is not None else None
    if (path / "frf.csv").is_file():
        run.frf_path = path / "frf.csv"
    if (path / "problem.yaml").is_file():
        run.problem_path = path / "problem.yaml"
    for name in sorted(p.name for p in [*path.glob("trajectory_*.csv"),
                                        *path.glob("trajectory_*.npy")]):
        if name not in tables:
            tables[name] = read_columns(path / name)
        run.trajectories[name] = tables[name]
    run.sims = _sim_runs(path, summary)
    exported = [*run.step("export").get("files", []),
                *[f for f in run.step("mpc").get("files", []) if f.endswith((".h", ".c"))]]
    run.exports = [f for f in dict.fromkeys(exported) if (path / f).is_file()]
    return run


def _documents_folder(path: Path) -> RunFolder:
    """A folder of the user's own documents (no summary.json), read by content."""
    from optnano.report.discover import discover, sim_metrics_from_columns

    found = discover(path)
    if not (found.documents or found.frf or found.trajectories or found.sims):
        raise InputError(f"{path}: holds no optnano document (no summary.json, and no model, "
                         "gains or MPC document, FRF, trajectory or simulation CSV).")
    docs = found.documents
    sims = []
    for p in found.sims:
        cols = read_columns(p)
        sims.append(SimRun(p.name, "simulation", sim_metrics_from_columns(cols), p.name, cols))
    summary = {"schema": "optnano.documents/1", "problem": path.resolve().name,
               "title": "the optnano documents of this folder",
               "steps": {"simulate": {"runs": [{"trajectory": r.trajectory, "controller":
                                                r.controller, "metrics": r.metrics,
                                                "file": r.file} for r in sims]}}}
    run = RunFolder(path, summary, origin="documents", sims=sims, notes=list(found.notes))
    if "model" in docs:
        run.model, run.model_path = _optional_json(docs["model"], "a model document"), docs["model"]
    if "gains" in docs:
        run.gains, run.gains_path = _gains_json(docs["gains"]), docs["gains"]
    if "mpc" in docs:
        run.mpc, run.mpc_path = _optional_json(docs["mpc"], "an MPC document"), docs["mpc"]
    run.frf_path = found.frf
    for p in found.trajectories:
        run.trajectories[p.name] = read_columns(p)
    run.exports = sorted(p.name for p in path.glob("*.h"))
    if run.gains is not None and run.model is None:
        run.notes.append(f"{docs['gains'].name}: no model document in the folder, so the loop "
                         "cannot be drawn (its stored margins are shown).")
    return run

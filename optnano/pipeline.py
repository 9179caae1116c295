"""``optnano run``: a problem file end to end.

measure (synthetic data where the seed gives none) -> identify -> tune -> export -> trajectories
-> summary.  Each step is a function of its own that takes the previous step's result, so later
steps (simulation, reports) are added without touching the others.  Every file is produced in
a staging folder first and moved into the output folder only when every step has succeeded: a
failed run leaves no new output and existing files exactly as they were.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from optnano.atomic import atomic_write
from optnano.errors import InputError, ModelError
from optnano.frf import FRF
from optnano.identify import IdentifyResult, identify
from optnano.jsonable import to_jsonable
from optnano.linsys.margin_text import margins_text
from optnano.plants import MBK, Plant
from optnano.problem import Problem

__all__ = ["StepResult", "RunResult", "measure_step", "identify_step", "tune_step",
           "export_step", "trajectory_step", "mpc_step", "report_step", "run_pipeline"]

Progress = Callable[[str], None]


@dataclass
class StepResult:
    """What one step gave: a summary (JSON-able), the files it wrote and its time."""

    name: str
    summary: dict[str, Any]
    files: list[str] = field(default_factory=list)
    time_s: float = 0.0
    #: plant models by name, for later steps (tune: the plants its margins name); not in the summary
    models: dict[str, Any] = field(default_factory=dict)


@dataclass
class RunResult:
    """The whole run."""

    problem: str
    title: str
    out_dir: str
    steps: list[StepResult]
    removed: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return {"schema": "optnano.run/1", "problem": self.problem, "title": self.title,
                "out_dir": self.out_dir,
                "steps": {s.name: {**s.summary, "files": s.files, "time_s": s.time_s}
                          for s in self.steps},
                "files": sorted({f for s in self.steps for f in s.files}),
                "removed": list(self.removed)}


def _f(v: float, unit: str = "") -> str:
    return f"{v:.4g}{(' ' + unit) if unit else ''}"


# -- steps ------------------------------------------------------------------------------------

def measure_step(problem: Problem, staging: Path) -> tuple[FRF, StepResult]:
    """The frequency-response data: the problem's file, or synthetic data from its plant."""
    from optnano.frf.reader import read_frf
    from optnano.frf.settings import SynthSettings, synthesize_from_settings
    from optnano.frf.writer import write_frf

    t0 = time.perf_counter()
    spec = problem.frf or {}
    if "file" in spec:
        path = Path(problem.path).parent / str(spec["file"])
        frf = read_frf(path, quantity=spec.get("quantity"))
        origin = f"measured data {path.name}"
    else:
        settings = SynthSettings.from_dict(spec.get("synth", {}), where=f"{problem.path}: frf.synth")
        frf = synthesize_from_settings(problem.plant(), settings).frf
        origin = (f"synthetic data from the problem's plant ({settings.noise * 100:g} % noise, "
                  f"{settings.outliers} outliers, seed {settings.seed})")
    write_frf(frf, staging / "frf.csv")
    summary = {"origin": origin, "points": len(frf), "fmin_hz": float(frf.freq_hz[0]),
               "fmax_hz": float(frf.freq_hz[-1]), "quantity": frf.quantity.value}
    return frf, StepResult("measure", summary, ["frf.csv"], time.perf_counter() - t0)


def identify_step(problem: Problem, frf: FRF, staging: Path) -> tuple[IdentifyResult, StepResult]:
    """Fit the problem's model to the data; writes ``model.json``."""
    t0 = time.perf_counter()
    spec = dict(problem.identify or {})
    res = identify(frf, model=spec.get("model", "mbk"), fmin_hz=spec.get("fmin_hz"),
                   fmax_hz=spec.get("fmax_hz"), method=spec.get("method", "fit"),
                   allow_unstable=bool(spec.get("allow_unstable", False)),
                   accept_poor_fit=bool(spec.get("accept_poor_fit", False)))
    (staging / "model.json").write_text(json.dumps(res.to_dict(), indent=2) + "\n")
    from optnano.report import plot_fit

    plot_fit(frf, res.plant, staging / "fit.png",
             f"{problem.name}: {res.spec} fitted to {len(frf)} points")
    summary: dict[str, Any] = {"model": str(res.spec), "parameters": res.parameters,
                               "stderr": res.stderr, "nrmse": res.fit["nrmse"],
                               "robust_nrmse": res.fit["robust_nrmse"],
                               "status": res.fit["status"]}
    # compare with the problem's true plant, which the synthetic data came from
    true = problem.plant()
    if isinstance(res.plant, MBK) and isinstance(true, MBK):
        summary["true"] = true.parameters_dict()
        summary["error_rel"] = {n: res.parameters[n] / getattr(true, n) - 1 for n in "mbk"}
    if res.resonance is not None:
        summary["resonance_method"] = res.resonance.plant.parameters_dict()
    return res, StepResult("identify", summary, ["model.json", "fit.png"], time.perf_counter() - t0)


def _tune_plants(problem: Problem, identified: Plant) -> tuple[list[Plant], list[str]]:
    wanted = list((problem.tune or {}).get("plants", ["identified"]))
    plants: list[Plant] = []
    names: list[str] = []
    for w in wanted:
        if w == "identified":
            plants.append(identified)
            names.append("identified")
        elif w == "physical":
            phys = problem.plants()
            labels = problem.plant_labels() if hasattr(problem, "plant_labels") else None
            for i, p in enumerate(phys):
                plants.append(p)
                names.append(labels[i] if labels else f"physical[{i}]")
        else:
            raise ModelError(f"{problem.path}: tune.plants entry {w!r}; expected identified or physical.")
    return plants, names


def tune_step(problem: Problem, identified: IdentifyResult, staging: Path) -> tuple[dict[str, Any], StepResult]:
    """Tune the problem's controller on the identified (and physical) plants; writes ``gains.json``."""
    from optnano.tune import Constraints, SmcSpec, save_gains, tune

    t0 = time.perf_counter()
    spec = dict(problem.tune or {})
    structure = str(spec.get("structure", "lag-lead"))
    cons = Constraints(gm_db=float(spec.get("gm_db", 6.0)), pm_deg=float(spec.get("pm_deg", 45.0)),
                       ms_db=spec.get("ms_db"), bandwidth_hz=spec.get("bandwidth_hz"))
    plants, names = _tune_plants(problem, identified.plant)
    smc = None
    if structure == "smc":
        if not isinstance(identified.plant, MBK):
            raise ModelError(f"{problem.path}: tune.structure smc needs an mbk model (identify.model: mbk).")
        bounds = {"m": 0.2, "b": 0.5, "k": 0.2}
        try:
            bounds.update(problem.fact("model.parameter_bounds_rel"))
        except ModelError:
            pass
        amp = max([float(t.get("amplitude_m", 0.0)) for t in problem.trajectories] + [20e-6])
        target = 8e-9
        try:
            target = float(problem.fact("results.tracking_error_steady_m"))
        except ModelError:
            pass
        d_max = 0.0  # the lumped disturbance the switching gain must cover (eq. 6b)
        try:
            d_max = float(problem.fact("model.disturbance_bound_v"))
        except ModelError:
            pass
        m = identified.plant
        smc = SmcSpec(m_hat=m.m, b_hat=m.b, k_hat=m.k, dm=bounds["m"], db=bounds["b"],
                      dk=bounds["k"], x_max_m=amp, d_max_v=d_max, e_ss_target_m=target)
    result = tune(plants, structure=structure, constraints=cons, ts_s=spec.get("ts_s"),
                  objective=spec.get("objective", "max-crossover"), plant_names=names, smc=smc)
    doc = to_jsonable(result.to_dict())
    save_gains(doc, staging / "gains.json")
    tuned_on = list(plants)
    from optnano.report import plot_loops

    if smc is not None:  # the loop on the nominal plant and on every corner of the bound box
        from optnano.tune import smc_plants

        corners = smc_plants(smc, delay_s=identified.plant.delay_s)
        tuned_on = [p for _, p in corners] + plants[1:]  # the tuner's order (its margins' names)
        plants, names = [p for _, p in corners], [n for n, _ in corners]
    plot_loops(doc, plants, names, staging / "loop.png",
               fmin_hz=max(0.1, float(problem.frf.get("synth", {}).get("fmin_hz", 1.0))),
               title=f"{problem.name}: {structure} loop on every plant")
    summary = {"structure": structure, "parameters": doc.get("parameters"),
               "constraints": doc.get("constraints"), "margins": doc.get("margins"),
               "objective": doc.get("objective"), "ts_s": spec.get("ts_s")}
    margin_names = [str(m.get("plant")) for m in doc.get("margins") or []]
    models = dict(zip(margin_names, tuned_on)) if len(margin_names) == len(tuned_on) else {}
    return doc, StepResult("tune", summary, ["gains.json", "loop.png"], time.perf_counter() - t0,
                           models)


def export_step(problem: Problem, staging: Path,
                plants: dict[str, Plant] | None = None) -> StepResult:
    """Export the gains for a real controller: C header and coefficient files; ``plants``
    (name -> model, the plants the gains were tuned on) lets export re-check the margins."""
    from optnano.export import ExportFormat, export_many

    t0 = time.perf_counter()
    spec = dict(problem.export or {})
    name = str(spec.get("name", "optnano_ctrl"))
    suffix = {"c": ".h", "json": "_coeffs.json", "toml": ".toml", "csv": "_coeffs.csv"}
    files = []
    for fmt in spec.get("formats", ["c", "json"]):
        if fmt not in suffix:
            raise ModelError(f"{problem.path}: export.formats entry {fmt!r}; expected one of "
                             f"{', '.join(suffix)}.")
        files.append(f"{name}{suffix[fmt]}")
    # one read and one re-verification of the gains for every format
    export_many(staging / "gains.json",
                [(staging / out, ExportFormat(fmt)) for out, fmt in
                 zip(files, spec.get("formats", ["c", "json"]))], name=name, plants=plants)
    return StepResult("export", {"name": name, "formats": list(spec.get("formats", ["c", "json"]))},
                      files, time.perf_counter() - t0)


def trajectory_step(problem: Problem, ts_s: float, staging: Path) -> StepResult:
    """Sample the problem's trajectories at the controller's period; one CSV each."""
    from optnano.trajectory import trajectory_from_spec

    t0 = time.perf_counter()
    files, rows = [], []
    for i, spec in enumerate(problem.trajectories):
        traj = trajectory_from_spec(spec, ts_s=ts_s, where=f"{problem.path}: trajectories[{i}]")
        label = str(spec.get("kind"))
        if label == "poly":
            label += str(spec.get("order"))
        out = f"trajectory_{i + 1:02d}_{label}.csv"
        traj.to_csv(staging / out)
        files.append(out)
        rows.append({"file": out, **traj.summary()})
    return StepResult("trajectory", {"ts_s": ts_s, "trajectories": rows}, files,
                      time.perf_counter() - t0)


def simulate_step(problem: Problem, staging: Path, trajectory_files: list[str]) -> StepResult:
    """Simulate every trajectory open loop, with the eq. (10) decoupling, and closed loop with
    the tuned controller, on the stage the problem describes; the seeds' figures beside them."""
    from optnano.simulate.experiments import run_experiments, seed_comparison

    t0 = time.perf_counter()
    runs, free = run_experiments(problem, staging / "gains.json", trajectory_files, staging)
    structure = str(problem.tune.get("structure", "lag-lead"))
    summary = {"runs": [r.to_dict() for r in [*runs, *free]],  # free ones: "free_axis" says so
               "other_axis_free": [r.to_dict() for r in free],
               "seed_comparison": seed_comparison(problem, runs, free, structure)}
    files = [r.file for r in [*runs, *free] if r.file]
    return StepResult("simulate", summary, files, time.perf_counter() - t0)


def mpc_step(problem: Problem, ts_s: float, trajectories: list[str],
             staging: Path) -> tuple[StepResult, list[dict[str, Any]]] | None:
    """The problem's ``mpc:`` section: build the MPC of the coupled stage, export it to C and
    simulate it on every trajectory (the stage the problem describes, every effect on).

    Writes ``mpc.json``, ``NAME.h``/``NAME.c`` and ``sim_NN_KIND_mpc.csv``; returns the step
    and the simulation runs (controller ``mpc``) for ``steps.simulate.runs``.  None when the
    problem has no (enabled) ``mpc:`` section.
    """
    from optnano.linsys.mimo import mimo_from_plant
    from optnano.mpc import MpcController, design_mpc, design_to_dict
    from optnano.mpc.export_c import export_c
    from optnano.mpc.model import check_coupled
    from optnano.mpc.reference import check_reference, read_reference
    from optnano.simulate import simulate

    section = problem.section("mpc")
    if section is None or not section.enabled:
        return None
    t0 = time.perf_counter()
    plant = check_coupled(mimo_from_plant(problem.system()), str(problem.path))
    design = design_mpc(plant, section.settings(ts_s), source=str(problem.path))
    ctrl = MpcController(design)
    doc = to_jsonable(design_to_dict(design, ctrl.backend.settings_dict()))
    (staging / "mpc.json").write_text(json.dumps(doc, indent=2) + "\n")
    exported = export_c(design, section.name, staging)
    files = ["mpc.json"] + [Path(f).name for f in exported.files]
    runs = []
    for traj in trajectories:
        t, R = read_reference(staging / traj, design.axes)
        check_reference(design, R - R[0], t, source=f"{problem.path}: mpc, {traj}")
        run_ctrl = MpcController(design)  # an object, so that its QP counts can be read after
        res = simulate(problem, run_ctrl, staging / traj)
        out = traj.replace("trajectory_", "sim_").replace(".csv", "_mpc.csv")
        res.to_csv(staging / out)
        files.append(out)
        runs.append({"trajectory": traj, "controller": "mpc", "metrics": res.metrics,
                     "file": out, "qp": run_ctrl.stats.to_dict()})
    summary = {"axes": list(design.axes), "ts_s": design.ts_s, "horizon": design.horizon,
               "solver": design.solver.value, "name": section.name,
               "weights": doc["weights"], "bounds": doc["bounds"],
               "observer": {"disturbance": design.observer.disturbance.value,
                            "spectral_radius": design.observer.spectral_radius},
               "runs": [{k: r[k] for k in ("trajectory", "file")} | {
                   "rms_contour_m": r["metrics"].get("contour", {}).get("rms_error_m"),
                   "max_errors_m": {a: m["max_error_m"] for a, m in r["metrics"]["axes"].items()},
                   "controller_time_us": r["metrics"].get("controller_time_us"),
                   "qp": r["qp"]} for r in runs]}
    return StepResult("mpc", summary, files, time.perf_counter() - t0), runs


class _Numbered:
    """The progress callback with each step numbered ``[i/n]`` as it starts."""

    def __init__(self, say: Progress, total: int) -> None:
        self.say, self.total, self.done = say, total, 0

    def __call__(self, message: str) -> None:
        self.done += 1
        self.say(f"[{self.done}/{max(self.total, self.done)}] {message}")


def _add_mpc(problem: Problem, ts_s: float, steps: list[StepResult], staging: Path,
             say: Progress) -> None:
    """Run :func:`mpc_step` and put its runs into ``steps.simulate.runs`` (created if absent)."""
    traj = next((s for s in steps if s.name == "trajectory"), None)
    files = [f for f in (traj.files if traj else []) if f.endswith(".csv")]
    say("mpc: the coupled stage's MPC, simulated on every trajectory")
    got = mpc_step(problem, ts_s, files, staging)
    if got is None:
        return
    step, runs = got
    steps.append(step)
    sim = next((s for s in steps if s.name == "simulate"), None)
    if sim is None:
        sim = StepResult("simulate", {"runs": []}, [], 0.0)
        steps.append(sim)
    sim.summary.setdefault("runs", []).extend(runs)


def report_step(problem: Problem, staging: Path, steps: list[StepResult], out_dir: str,
                command_line: list[str] | None = None) -> StepResult:
    """The last step: ``report.html`` and ``report.pdf`` from the staged documents.

    Also stages ``problem.yaml`` (the problem file, verbatim) and ``provenance.json``, so that
    ``optnano report DIR`` rebuilds the same reports from the folder alone.
    """
    from optnano.report import write_report
    from optnano.report.provenance import provenance_record

    t0 = time.perf_counter()
    text = Path(problem.path).read_text(encoding="utf-8")
    (staging / "problem.yaml").write_text(text, encoding="utf-8")
    record = provenance_record(text, str(problem.path), command_line)
    (staging / "provenance.json").write_text(json.dumps(record, indent=2) + "\n")
    summary = RunResult(problem.name, problem.title, out_dir, steps).to_dict()
    files = write_report(staging, summary=summary, command_line=command_line, problem=problem)
    return StepResult("report", files.to_dict(), ["report.html", "report.pdf", "problem.yaml",
                                                  "provenance.json"], time.perf_counter() - t0)


# -- the pipeline -------------------------------------------------------------------------------

def _prepare_out(out_dir: str | os.PathLike[str]) -> Path:
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InputError(f"{out}: exists and is not a folder; --out names a folder.")
    anchor = out
    while not anchor.exists():
        anchor = anchor.parent
    if not os.access(anchor, os.W_OK | os.X_OK):
        raise InputError(f"{out}: cannot create or write it ({anchor} is not writable).")
    return out


def _earlier_run_files(out: Path) -> list[str]:
    """The files an earlier run wrote into ``out``, from its ``summary.json`` (plain names only)."""
    try:
        doc = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return []
    if not isinstance(doc, dict) or doc.get("schema") != "optnano.run/1":
        return []
    files = doc.get("files", [])
    if not isinstance(files, list):
        return []
    return [f for f in files if isinstance(f, str) and f == Path(f).name and not f.startswith(".")]


def run_pipeline(problem: Problem, out_dir: str | os.PathLike[str],
                 progress: Progress | None = None,
                 command_line: list[str] | None = None) -> RunResult:
    """Run a problem end to end and write its results into ``out_dir``.

    Parameters
    ----------
    problem : Problem
        A loaded problem file (:func:`optnano.problem.load_problem`).
    out_dir : path-like
        Folder to receive ``frf.csv``, ``model.json``, ``gains.json``, the C header and
        coefficient files, the trajectory CSVs and ``summary.txt`` / ``summary.json``.
        Created if missing; files of the same names are replaced.  The files of an earlier run
        (listed in the folder's ``summary.json``) that this run does not write are removed, so
        no stale header or trajectory is left beside the new ones (:attr:`RunResult.removed`);
        other files are left alone.
    progress : callable, optional
        Called with a line of text as each step starts.
    command_line : list of str, optional
        The command that started the run, for the reports' provenance (default ``sys.argv``).

    Raises
    ------
    InputError, SolveError
        From any step; nothing is written then.
    """
    out = _prepare_out(out_dir)
    say = progress or (lambda _msg: None)
    staging = Path(tempfile.mkdtemp(prefix=".optnano-run-"))
    from optnano.simulate import warm_up_in_background

    warm_up_in_background()  # numba's start-up overlaps the identification and tuning
    try:
        steps: list[StepResult] = []
        mpc = problem.section("mpc")
        step = _Numbered(say, 8 if mpc is not None and mpc.enabled else 7)
        step(f"measure: {problem.name}")
        frf, st = measure_step(problem, staging)
        steps.append(st)
        step(f"identify: {problem.identify.get('model', 'mbk')} on {len(frf)} points")
        ident, st = identify_step(problem, frf, staging)
        steps.append(st)
        step(f"tune: {problem.tune.get('structure', 'lag-lead')}")
        gains, st = tune_step(problem, ident, staging)
        steps.append(st)
        step("export")
        steps.append(export_step(problem, staging, st.models))
        ts = float(problem.tune.get("ts_s") or 1e-4)
        step(f"trajectories at {ts:g} s")
        steps.append(trajectory_step(problem, ts, staging))
        step("simulate: open loop, open loop + eq. (10), closed loop")
        steps.append(simulate_step(problem, staging, steps[-1].files))
        _add_mpc(problem, ts, steps, staging, step)
        step("report: report.html and report.pdf")
        steps.append(report_step(problem, staging, steps, str(out), command_line))
        steps.append(StepResult("summary", {}, ["summary.txt", "summary.json"], 0.0))
        files = [f for s in steps for f in s.files]
        stale = sorted(f for f in set(_earlier_run_files(out)) - set(files)
                       if (out / f).is_file() and not (out / f).is_symlink())
        result = RunResult(problem.name, problem.title, str(out), steps, stale)
        (staging / "summary.json").write_text(json.dumps(to_jsonable(result.to_dict()), indent=2) + "\n")
        (staging / "summary.txt").write_text(summary_text(result) + "\n")
        out.mkdir(parents=True, exist_ok=True)
        for f in files:  # each file atomically in place (through a link to its target)
            atomic_write(out / f, (staging / f).read_bytes())
        for f in stale:
            (out / f).unlink(missing_ok=True)
        return result
    finally:
        shutil.rmtree(staging, ignore_errors=True)


def _mpc_lines(m: dict[str, Any] | None) -> list[str]:
    """summary.txt lines of the mpc step (none without one)."""
    if not m:
        return []
    b = m.get("bounds", {})
    out = [f"  mpc       {m.get('name')}: axes {', '.join(m.get('axes', []))}, Ts {m.get('ts_s')} s, "
           f"horizon {m.get('horizon')}, {m.get('solver')}, u in [{b.get('umin')}, {b.get('umax')}] V, "
           f"|du| <= {b.get('dumax')} V/sample; simulated on the stage:"]
    for r in m.get("runs", []):
        errs = ", ".join(f"{a} {1e9 * v:.3g} nm" for a, v in (r.get("max_errors_m") or {}).items())
        contour = r.get("rms_contour_m")
        ctime = (r.get("controller_time_us") or {}).get("median")
        qp = r.get("qp") or {}
        out.append(f"            {r['trajectory']}: max error {errs}"
                   + (f", RMS contour {1e9 * contour:.3g} nm" if contour is not None else "")
                   + (f", step {ctime:.3g} us (median)" if ctime is not None else "")
                   + (f", QP held {qp.get('held', 0)}, inexact {qp.get('inexact', 0)}" if qp else ""))
    return out


def summary_text(result: RunResult) -> str:
    """The human-readable summary of a run."""
    d = {s.name: s.summary for s in result.steps}
    lines = [f"optnano run: {result.problem} ({result.title})"]
    m = d.get("measure", {})
    lines.append(f"  measure   {m.get('points')} points, {_f(m.get('fmin_hz', 0))} to "
                 f"{_f(m.get('fmax_hz', 0))} Hz, {m.get('quantity')}: {m.get('origin')}")
    i = d.get("identify", {})
    prm = i.get("parameters", {})
    if "modes" in prm:
        ptxt = ", ".join(f"{_f(md['fn_hz'], 'Hz')} (zeta {md['zeta']:.3g})" for md in prm["modes"])
    else:
        ptxt = ", ".join(f"{k} {_f(v)}" for k, v in prm.items() if not isinstance(v, (list, dict)))
    lines.append(f"  identify  {i.get('model')}: {ptxt}; nrmse {_f(i.get('nrmse', np.nan))} "
                 f"(robust {_f(i.get('robust_nrmse', np.nan))}), {i.get('status')}")
    if "error_rel" in i:
        lines.append("            vs the true plant: " + ", ".join(
            f"{k} {100 * v:+.3f} %" for k, v in i["error_rel"].items()))
    t = d.get("tune", {})
    items = [f"{k} {_f(v)}" for k, v in (t.get("parameters") or {}).items()
             if isinstance(v, (int, float))]
    row = f"  tune      {t.get('structure')} at Ts {t.get('ts_s')} s:"
    for it in items:  # wrapped to about 100 columns
        if len(row) + len(it) + 2 > 100:
            lines.append(row + ",")
            row = "           "
        row += (" " if row.endswith(":") or not row.strip() else ", ") + it
    lines.append(row)
    for mg in t.get("margins") or []:  # distances from the critical point, crossing, side
        lines.append(f"            {mg.get('plant')}: {margins_text(mg)}")
    e = d.get("export", {})
    lines.append(f"  export    {e.get('name')}: " + ", ".join(
        next(s.files for s in result.steps if s.name == "export")))
    tr = d.get("trajectory", {})
    for row in tr.get("trajectories", []):
        lines.append(f"  trajectory {row['file']}: {row.get('kind')}, "
                     f"{_f(row.get('duration_s', np.nan), 's')}, {row.get('samples')} samples")
    lines += _simulate_lines(d.get("simulate", {}))
    lines += _mpc_lines(d.get("mpc"))
    lines.append(f"  wrote {result.out_dir}/: " + ", ".join(
        f for s in result.steps for f in s.files))
    if result.removed:
        lines.append("  removed the earlier run's " + ", ".join(result.removed))
    return "\n".join(lines)


def _simulate_lines(sim: dict[str, Any]) -> list[str]:
    """summary.txt lines of the simulate step: one per run, then the seeds' figures beside ours."""
    from optnano.simulate.experiments import comparison_text

    lines = []
    listed = sim.get("runs", [])
    for r in [*listed, *(f for f in sim.get("other_axis_free", []) if f not in listed)]:
        m = r.get("metrics", {})
        label = r["controller"] + (f" ({r['variant']})" if r.get("variant") else "")
        if m.get("diverged"):
            lines.append(f"  simulate  {r['trajectory']}, {label}: DIVERGED ({m.get('message')})")
            continue
        errs = ", ".join(f"{a} max {_f(v['max_error_m'], 'm')} (steady {_f(v['steady_error_m'], 'm')})"
                         for a, v in m.get("axes", {}).items())
        lines.append(f"  simulate  {r['trajectory']}, {label}: {errs}")
    rows = sim.get("seed_comparison") or []
    if rows:
        lines.append("  the seeds' figures beside the simulated ones:")
        lines += comparison_text(rows)
    return lines

"""The design steps of ``optnano run``: pure functions of the problem and the step before.

Each takes typed inputs (the loaded :class:`~optnano.problem.Problem`, the previous step's
result object) and returns its result object and a :class:`~optnano.run.result.StepResult`
(summary, the files it wrote into ``staging``, its time).  Later steps take these objects as
they are: the tune step's gains document goes to export and simulate in memory.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping, Sequence

from optnano.errors import ModelError
from optnano.jsonable import to_jsonable
from optnano.plants import MBK, Plant
from optnano.problem import Problem
from optnano.run.result import StepResult

if TYPE_CHECKING:
    from optnano.frf import FRF
    from optnano.identify import IdentifyResult

__all__ = ["measure_step", "identify_step", "tune_step", "tune_problem", "smc_spec_for",
           "export_step", "trajectory_step"]


# -- steps ------------------------------------------------------------------------------------

def measure_step(problem: Problem, staging: Path) -> tuple[FRF, StepResult]:
    """The frequency-response data: the problem's file, or synthetic data from its plant."""
    from optnano.frf.reader import read_frf
    from optnano.frf.settings import SynthSettings, synthesize_from_settings
    from optnano.frf.writer import write_frf

    t0 = time.perf_counter()
    spec = problem.frf or {}
    if "estimate" in spec:
        frf, origin = _estimated(problem, spec["estimate"])
    elif "file" in spec:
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


def _estimated(problem: Problem, spec: Mapping[str, Any]) -> tuple[FRF, str]:
    """``frf.estimate``: the FRF of the raw time series (one channel: ``channel`` OUT/IN of
    several), as ``optnano frf estimate`` computes it."""
    from optnano.estimate import estimate
    from optnano.problem import estimate_settings

    where = f"{problem.path}: field frf.estimate"
    settings = estimate_settings(spec, where)
    ins = spec["input"] if isinstance(spec["input"], list) else str(spec["input"]).split(",")
    outs = spec["output"] if isinstance(spec["output"], list) else str(spec["output"]).split(",")
    res = estimate(list(spec["files"]), ins, outs, settings)
    keys = {f"{o}/{i}": k for k, (o, i) in zip(res.channels, res.channels)}
    wanted = spec.get("channel")
    if wanted is None and len(keys) > 1:
        raise ModelError(f"{where}: {len(keys)} channels ({', '.join(keys)}); name the one the "
                         "run tunes (channel: OUT/IN).")
    if wanted is not None and wanted not in keys:
        raise ModelError(f"{where}.channel is {wanted!r}; the estimate has {', '.join(keys)}.")
    key = keys[wanted] if wanted is not None else next(iter(res.channels))
    frf = res.channels[key]
    names = ", ".join(Path(f).name for f in spec["files"])
    how = res.summary.get("method", res.method.value)
    return frf, (f"estimated from the time series {names} ({how}; channel {key[0]}/{key[1]} of "
                 f"{len(res.channels)})")


def identify_step(problem: Problem, frf: FRF, staging: Path) -> tuple[IdentifyResult, StepResult]:
    """Fit the problem's model to the data; writes ``model.json``."""
    from optnano.identify import identify

    t0 = time.perf_counter()
    spec = dict(problem.identify or {})
    res = identify(frf, model=spec.get("model", "mbk"), fmin_hz=spec.get("fmin_hz"),
                   fmax_hz=spec.get("fmax_hz"), method=spec.get("method", "fit"),
                   allow_unstable=bool(spec.get("allow_unstable", False)),
                   accept_poor_fit=bool(spec.get("accept_poor_fit", False)))
    (staging / "model.json").write_text(json.dumps(res.to_dict(), indent=2) + "\n")
    summary: dict[str, Any] = {"model": str(res.spec), "parameters": res.parameters,
                               "stderr": res.stderr, "nrmse": res.fit["nrmse"],
                               "robust_nrmse": res.fit["robust_nrmse"],
                               "status": res.fit["status"]}
    # compare with the problem's true plant, which the synthetic data came from
    true = None if problem.measured else problem.plant()
    if isinstance(res.plant, MBK) and isinstance(true, MBK):
        summary["true"] = true.parameters_dict()
        summary["error_rel"] = {n: res.parameters[n] / getattr(true, n) - 1 for n in "mbk"}
    if res.resonance is not None:
        summary["resonance_method"] = res.resonance.plant.parameters_dict()
    return res, StepResult("identify", summary, ["model.json", "fit.png"], time.perf_counter() - t0)


def measured_plant(problem: Problem, frf: FRF, identified: Plant | None) -> Plant:
    """The measured FRF as a tuner plant (the loop on the data), the identified model completing
    its Nyquist count below and above the data; its poles at s = 0 and right of the axis from
    ``plant.poles_at_zero`` / ``plant.unstable_poles`` (or the model's)."""
    from optnano.linsys.dataloop import DataPlant
    from optnano.tune.measured import MeasuredPlant
    from optnano.tune.plant_args import boundary_poles

    spec = problem.plant_spec
    if problem.measured:
        n0, nu = int(spec.get("poles_at_zero", 0)), int(spec.get("unstable_poles", 0))
    else:
        n0, nu = boundary_poles(identified) if identified is not None else (0, 0)
    data = DataPlant(frf, "measured", bool(frf.sampled), n0, nu)
    return MeasuredPlant(data=data, stand_in=identified)


def _tune_plants(problem: Problem, identified: Plant,
                 frf: FRF | None = None) -> tuple[list[Plant], list[str]]:
    wanted = list((problem.tune or {}).get("plants", ["identified"]))
    plants: list[Plant] = []
    names: list[str] = []
    for w in wanted:
        if w == "measured":
            if frf is None:
                raise ModelError(f"{problem.path}: tune.plants entry measured needs the measured "
                                 "FRF (the run's measure step).")
            plants.append(measured_plant(problem, frf, identified))
            names.append("measured")
        elif w == "identified":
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


def smc_spec_for(problem: Problem, plant: Plant) -> Any:
    """The sliding-mode design's inputs (:class:`~optnano.tune.SmcSpec`) for ``plant`` (an mbk
    model, the estimate): the eq. (3) bounds, motion and disturbance bounds from the facts."""
    from optnano.tune import SmcSpec

    if not isinstance(plant, MBK):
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
    return SmcSpec(m_hat=plant.m, b_hat=plant.b, k_hat=plant.k, dm=bounds["m"], db=bounds["b"],
                   dk=bounds["k"], x_max_m=amp, d_max_v=d_max, e_ss_target_m=target)


def tune_problem(problem: Problem, identified: Plant, structure: str | None = None,
                 extra: list[tuple[str, Plant]] | None = None,
                 identified_band: tuple[float, float] | None = None,
                 frf: FRF | None = None) -> tuple[Any, list[Plant], list[str], Any]:
    """Tune the problem's controller (``structure``: default its ``tune.structure``) on
    ``identified`` (and the physical plants its ``tune.plants`` names, and ``extra``).

    ``identified_band`` is the identified model's fitted band (Hz, ``fit.band_hz``): above it
    the loop must be gain-stabilised on the model or covered by measured data, as in
    ``optnano tune`` (:mod:`optnano.tune.beyond`); the physical plants are the problem's truth.

    Returns (the TuneResult, the plants, their names, the SmcSpec or None).
    """
    from optnano.tune import Constraints, tune

    spec = dict(problem.tune or {})
    structure = structure or str(spec.get("structure", "lag-lead"))
    cons = Constraints(gm_db=float(spec.get("gm_db", 6.0)), pm_deg=float(spec.get("pm_deg", 45.0)),
                       ms_db=spec.get("ms_db"), bandwidth_hz=spec.get("bandwidth_hz"))
    plants, names = _tune_plants(problem, identified, frf)
    for name, plant in extra or []:
        plants.append(plant)
        names.append(name)
    smc = smc_spec_for(problem, identified) if structure == "smc" else None
    bands = [identified_band if n == "identified" else None for n in names]
    result = tune(plants, structure=structure, constraints=cons, ts_s=spec.get("ts_s"),
                  objective=spec.get("objective", "max-crossover"), plant_names=names, smc=smc,
                  bands=bands if any(b is not None for b in bands) else None,
                  design=problem_design(problem) if smc is None else None)
    return result, plants, names, smc


def problem_design(problem: Problem) -> Any:
    """The engineer's design bounds of the problem's ``tune`` section with the default
    objective, max-crossover (docs/default-objective.md): the integral corner and |S| at the
    crossover / 20, and the command noise within 1 % of the actuator's range for the stage's
    sensor (:func:`optnano.run.sensor.stage_sensor`); none with another objective."""
    from optnano.run.sensor import stage_sensor
    from optnano.tune.design import DesignBounds, with_engineer_defaults

    from optnano.tune import Objective

    sec = problem.section("tune")
    if sec is not None and Objective.parse_with_frequency(sec.objective)[0] is not Objective.MAX_CROSSOVER:
        return DesignBounds()  # another objective is the problem's own choice
    sensor = stage_sensor(problem)
    bounds = DesignBounds(sensor_noise=sensor.noise_rms,
                          max_command_noise=sec.max_command_noise if sec is not None else None,
                          min_integral_corner=sec.integral_corner if sec is not None else None,
                          max_lf_sensitivity_db=sec.lf_sensitivity_db if sec is not None else None)
    return with_engineer_defaults(bounds, sensor.command_range, integral=False)


def tune_step(problem: Problem, identified: IdentifyResult, staging: Path,
              frf: FRF | None = None) -> tuple[dict[str, Any], StepResult]:
    """Tune the problem's controller on the identified (and physical) plants; writes ``gains.json``."""
    from optnano.tune import save_gains
    from optnano.tune.bound_text import result_notes

    t0 = time.perf_counter()
    spec = dict(problem.tune or {})
    structure = str(spec.get("structure", "lag-lead"))
    fit = identified.fit  # a FitReport (or the mapping of an older result)
    band = fit.get("band_hz") if callable(getattr(fit, "get", None)) else None
    result, plants, names, smc = tune_problem(
        problem, identified.plant, structure,
        identified_band=(float(band[0]), float(band[1])) if band else None, frf=frf)
    doc = to_jsonable(result.to_dict())
    save_gains(doc, staging / "gains.json")
    tuned_on = list(plants)
    if smc is not None:  # the loop on the nominal plant and on every corner of the bound box
        from optnano.tune import smc_plants

        corners = smc_plants(smc, delay_s=identified.plant.delay_s)
        tuned_on = [p for _, p in corners] + plants[1:]  # the tuner's order (its margins' names)
        plants, names = [p for _, p in corners], [n for n, _ in corners]
    check = _check_on_data(doc, plants, names)
    summary = {"structure": structure, "parameters": doc.get("parameters"),
               "constraints": doc.get("constraints"), "margins": doc.get("margins"),
               "objective": doc.get("objective"), "ts_s": spec.get("ts_s"),
               "beyond_band": doc.get("beyond_band"), "notes": result_notes(result)}
    if check is not None:
        summary["check_on_data"] = check
    margin_names = [str(m.get("plant")) for m in doc.get("margins") or []]
    from optnano.tune.measured import is_measured

    models = ({n: p for n, p in zip(margin_names, tuned_on) if not is_measured(p)}
              if len(margin_names) == len(tuned_on) else {})  # export re-checks the models
    return doc, StepResult("tune", summary, ["gains.json", "loop.png"], time.perf_counter() - t0,
                           models, list(zip(names, plants)), list(result.margins))


def _check_on_data(doc: Mapping[str, Any], plants: list[Plant],
                   names: list[str]) -> dict[str, Any] | None:
    """The gains document checked on every measured plant as ``optnano tune --check GAINS
    --plant DATA`` does (its own loop and bounds): meets or which bound it misses, the band,
    the Nyquist count, the declared poles at s = 0 against the model and the data (warnings
    in words); None without measured plants."""
    from optnano.tune.check import check_loop
    from optnano.tune.measured import MeasuredPlant
    from optnano.tune.plant_args import PlantArg

    args = [PlantArg(n, data=p.data, stand_in=p.stand_in) for n, p in zip(names, plants)
            if isinstance(p, MeasuredPlant) and not p.held_model]
    if not args:
        return None
    res = check_loop(doc, args)
    b = res.bounds
    bounds = [t for t in (f"GM >= {b.gm_db:g} dB" if b.gm_db is not None else "",
                          f"PM >= {b.pm_deg:g} deg" if b.pm_deg is not None else "",
                          f"Ms <= {b.ms_db:g} dB" if b.ms_db is not None else "") if t]
    m = res.margins[0]
    band = getattr(m, "band_hz", (float("nan"), float("nan")))
    return {"meets": not res.misses(), "misses": [x.text for x in res.misses()],
            "bounds": bounds, "band_hz": [float(band[0]), float(band[1])],
            "stability": f"{'stable' if m.stable else 'NOT stable'} ({m.stability_method})",
            "margins": [mm.to_dict() for mm in res.margins],
            "poles_at_zero": [c.to_dict() for c in res.poles_at_zero],
            "warnings": res.warnings}


def export_step(problem: Problem, staging: Path,
                plants: dict[str, Plant] | None = None,
                gains: Mapping[str, Any] | None = None,
                verified: Sequence[Any] | None = None) -> StepResult:
    """Export the gains for a real controller: C header and coefficient files; ``plants``
    (name -> model, the plants the gains were tuned on) lets export re-check the margins;
    ``gains``: the tune step's document (default: ``staging/gains.json``, read); ``verified``:
    the margins the tuner verified for that document's controller on ``plants`` in this run,
    taken as export's re-verification instead of computing them again."""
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
    done = export_many(gains if gains is not None else staging / "gains.json",
                       [(staging / out, ExportFormat(fmt)) for out, fmt in
                        zip(files, spec.get("formats", ["c", "json"]))], name=name, plants=plants,
                       verified=verified)
    summary: dict[str, Any] = {"name": name, "formats": list(spec.get("formats", ["c", "json"]))}
    if any(r.format is ExportFormat.C for r in done):
        summary["c_law"] = done[0].law  # sections, or the sliding-mode law itself (smc)
    return StepResult("export", summary, files, time.perf_counter() - t0)


def trajectory_step(problem: Problem, ts_s: float, staging: Path,
                    max_samples: int | None = None) -> StepResult:
    """Sample the problem's trajectories at the controller's period; one CSV each."""
    from optnano.run.readback import keep_trajectory
    from optnano.trajectory import trajectory_from_spec

    t0 = time.perf_counter()
    files, rows = [], []
    for i, spec in enumerate(problem.trajectories):
        traj = trajectory_from_spec(spec, ts_s=ts_s, where=f"{problem.path}: trajectories[{i}]",
                                    max_samples=max_samples)
        label = str(spec.get("kind"))
        if label == "poly":
            label += str(spec.get("order"))
        written = traj.write(staging / f"trajectory_{i + 1:02d}_{label}.csv")  # .npy if large
        keep_trajectory(written, traj)  # its readers in this run take it without parsing it
        out = written.name
        files.append(out)
        rows.append({"file": out, **traj.summary()})
    return StepResult("trajectory", {"ts_s": ts_s, "trajectories": rows}, files,
                      time.perf_counter() - t0)

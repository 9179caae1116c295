"""Problem files: a nanopositioning system and the pipeline to run on it (YAML, ``optnano.problem/1``).

A problem file names the system (``name``, ``title``), records what is known about it
(``facts``), says how to build its true plant(s) (``plant``), and carries the pipeline sections
``frf``, ``identify``, ``tune``, ``trajectories`` and ``export`` that ``optnano run`` uses.

Every physical value is written ``{value: ..., unit: ..., source: ...}``, its source being the
seed paper's section or equation, or ``"assumed: <why>"``.  In ``facts`` every leaf must be
written so; in ``plant`` every number must; pipeline sections may use plain values.  Loading
unwraps the values (:attr:`Problem.facts`, the sections) and keeps the sources and units by
dotted path (:attr:`Problem.provenance`, :attr:`Problem.units`).  Bundled problems, installed as
the package ``optnano_problems``, are loaded by name (``load_problem("piezo_2dof")``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from optnano import schema
from optnano.errors import InputError, ModelError
from optnano.plants.base import Plant
from optnano.problem_plants import build_system, built_for, field_where, is_number
from optnano.problem_sections import (
    PLANT_SECTIONS,
    ExportSection,
    FrfSection,
    IdentifySection,
    PlantType,
    TunePlant,
    TuneSection,
)
from optnano.schema import Context, Sourcing
from optnano.yaml_reader import read_yaml

__all__ = [
    "DEFAULT_PROBLEM",
    "SCHEMA",
    "PlantType",
    "Problem",
    "TunePlant",
    "bundled_problem_path",
    "default_problem",
    "list_problems",
    "load_problem",
    "register_section",
]

SCHEMA = "optnano.problem/1"
DEFAULT_PROBLEM = "piezo_2dof"


# top-level key -> the section that checks it (registered sections join these)
_CORE_SECTIONS: dict[str, type] = {"frf": FrfSection, "identify": IdentifySection,
                                   "tune": TuneSection, "export": ExportSection}
_STRINGS = {"schema": True, "name": True, "title": True, "description": False}
#: sections defined in other modules: top-level key -> "module:Class" (imported when a file has
#: the section) or the class; add an entry here, or call :func:`register_section`
_EXTRA_SECTIONS: dict[str, str | type] = {
    "mpc": "optnano.mpc.section:MpcSection",
    "stage": "optnano.simulate.section:StageSection",
    "seeds": "optnano.seedrepro.section:SeedsSection",
}


def register_section(name: str, section: str | type) -> None:
    """Add a top-level section to problem files, checked at load like the built-in ones.

    Parameters
    ----------
    name : str
        The top-level key (``"stage"``, ``"mpc"``).
    section : dataclass type or ``"module:Class"``
        A frozen dataclass of :mod:`optnano.schema` fields; a string is imported when a file
        with that section is loaded (so registering costs no import).

    After loading, ``problem.section(name)`` is the checked instance (None when the file has
    no such section) and ``problem.raw_sections[name]`` the checked values as a plain dict.
    """
    if name in _CORE_SECTIONS or name in _STRINGS or name in ("facts", "plant", "trajectories"):
        raise ValueError(f"{name!r} is a built-in section of problem files.")
    _EXTRA_SECTIONS[name] = section


def _section_class(name: str) -> type:
    if name in _CORE_SECTIONS:
        return _CORE_SECTIONS[name]
    entry = _EXTRA_SECTIONS[name]
    if isinstance(entry, str):
        import importlib

        module, _, attr = entry.partition(":")
        entry = getattr(importlib.import_module(module), attr)
        _EXTRA_SECTIONS[name] = entry
    return entry


def _known_top() -> list[str]:
    return [*_STRINGS, "facts", "plant", *_CORE_SECTIONS, "trajectories", *_EXTRA_SECTIONS]


@dataclass
class Problem:
    """A loaded problem file.

    Attributes
    ----------
    name, title, description : str
        Identification.
    path : str
        The file it was read from.
    facts : dict
        The ``facts`` section with every ``{value, unit, source}`` replaced by its value.
    provenance : dict
        Dotted path (``"facts.workspace.x_max_m"``) -> source, for every sourced value.
    units : dict
        Dotted path -> unit, for every sourced value.
    plant_spec, frf, identify, tune, export : dict
        The sections, values unwrapped (``plant_spec`` is the ``plant`` section).
    trajectories : list of dict
        The trajectory specifications, values unwrapped.
    """

    name: str
    title: str
    path: str
    description: str = ""
    facts: dict[str, Any] = field(default_factory=dict)
    provenance: dict[str, str] = field(default_factory=dict)
    units: dict[str, str] = field(default_factory=dict)
    plant_spec: dict[str, Any] = field(default_factory=dict)
    frf: dict[str, Any] = field(default_factory=dict)
    identify: dict[str, Any] = field(default_factory=dict)
    tune: dict[str, Any] = field(default_factory=dict)
    trajectories: list[dict[str, Any]] = field(default_factory=list)
    export: dict[str, Any] = field(default_factory=dict)
    sections: dict[str, Any] = field(default_factory=dict)
    raw_sections: dict[str, dict[str, Any]] = field(default_factory=dict)

    def section(self, name: str) -> Any:
        """The checked section ``name`` (a dataclass instance), or None if the file has none.

        Built-in sections (``frf``, ``identify``, ``tune``, ``export``, ``plant``) are always
        there (defaults filled in); registered sections only when written.
        """
        return self.sections.get(name)

    @property
    def plant_type(self) -> PlantType:
        """The ``plant.type``."""
        return PlantType(self.plant_spec["type"])

    def fact(self, dotted: str) -> Any:
        """A value of ``facts`` by dotted path, e.g. ``problem.fact("workspace.x_max_m")``."""
        node: Any = self.facts
        for part in dotted.split("."):
            if not isinstance(node, dict) or part not in node:
                raise ModelError(f"{self.path}: no fact facts.{dotted}.")
            node = node[part]
        return node

    def system(self) -> Plant:
        """The full true system (a :class:`~optnano.plants.coupled.Coupled2DOF` for coupled2dof)."""
        if self.measured:
            self.plant()  # the measured plant's ModelError
        return built_for(self, "system")[0]

    @property
    def measured(self) -> bool:
        """The plant is measured data only (``plant.type: measured``): no true plant model."""
        return self.plant_type is PlantType.MEASURED

    def plants(self) -> list[Plant]:
        """Every true SISO plant the controller must hold on (axes, or Y operating points);
        none for a measured plant."""
        if self.measured:
            return []
        return built_for(self, "plants")[1]

    def plant_labels(self) -> list[str]:
        """Names of :meth:`plants`, in order (axes, or Y operating points)."""
        ptype = self.plant_type
        if ptype is PlantType.COUPLED2DOF:
            primary = self.plant_spec.get("primary_axis", "x")
            return [f"{a} axis" for a in (primary, "y" if primary == "x" else "x")]
        if ptype is PlantType.XY_LUMPED:
            ys = self.plant_spec.get("y_ms_m", [0.0])
            ys = ys if isinstance(ys, list) else [ys]
            return [f"5-DOF y={1e3 * float(y):g} mm" for y in ys]
        if ptype is PlantType.MEASURED:
            return []
        return ["plant"]

    def plant(self) -> Plant:
        """The primary SISO plant: what the pipeline measures, identifies and tunes.

        Raises
        ------
        ModelError
            A measured plant (``plant.type: measured``) has no model.
        """
        if self.measured:
            raise ModelError(f"{self.path}: plant.type is measured: the plant has no model "
                             "(its data are in frf.estimate / frf.file; the run identifies one).")
        return self.plants()[0]


def _check_estimate(spec: Any, path: str) -> dict[str, Any]:
    """``frf.estimate`` checked as ``optnano frf estimate`` would take it (keys, types, the
    settings, every file present), its files made absolute."""
    from optnano.problem_sections import ESTIMATE_KEYS

    w = field_where(path, "frf.estimate")
    if not isinstance(spec, dict):
        raise ModelError(f"{w} must be a mapping (received {type(spec).__name__}).")
    unknown = sorted(set(spec) - set(ESTIMATE_KEYS))
    if unknown:
        raise ModelError(f"{w}: unknown key(s) {', '.join(unknown)}; known keys: "
                         f"{', '.join(ESTIMATE_KEYS)}.")
    for key in ("files", "input", "output"):
        if key not in spec:
            raise ModelError(f"{w}: required field {key} is missing.")
    files = spec["files"] if isinstance(spec["files"], list) else [spec["files"]]
    if not files or not all(isinstance(f, str) for f in files):
        raise ModelError(f"{w}.files must be a file or a list of files (received {spec['files']!r}).")
    out = dict(spec)
    out["files"] = [str((Path(path).parent / f).resolve()) for f in files]
    for given, full in zip(files, out["files"]):
        if not Path(full).is_file():
            raise ModelError(f"{w}.files: {given} not found (looked for {full}; the data files "
                             "are relative to the problem file).")
    try:
        estimate_settings(out, w)
    except InputError as exc:
        raise ModelError(str(exc)) from None
    return out


def estimate_settings(spec: Mapping[str, Any], where: str) -> Any:
    """The :class:`~optnano.estimate.EstimateSettings` of a checked ``frf.estimate``."""
    from optnano.estimate import EstimateSettings

    kw: dict[str, Any] = {}
    for key in ("method", "period", "transient_periods", "fs_hz", "fmin_hz", "fmax_hz",
                "quantity", "sampled", "nperseg", "overlap", "window", "lines_from", "leftover"):
        if key in spec:
            kw[key] = spec[key]
    if "units" in spec:
        text = str(spec["units"])
        parts = text.split(" per ")
        if len(parts) != 2 or not all(p.strip() for p in parts):
            raise InputError(f"{where}.units is {text!r}; expected 'OUT per IN', e.g. 'rad per A'.")
        kw["units"] = (parts[0].strip(), parts[1].strip())
    for key in ("input", "output"):
        v = spec[key]
        if not (isinstance(v, str) or (isinstance(v, list) and v and all(isinstance(x, str) for x in v))):
            raise InputError(f"{where}.{key} must be a signal name or a list of them "
                             f"(received {v!r}).")
    try:
        return EstimateSettings(**kw)
    except (TypeError, InputError) as exc:
        raise InputError(f"{where}: {exc}") from None


def _check_synth(synth: dict[str, Any], path: str) -> None:
    from optnano.frf.settings import SynthSettings

    try:  # the keys and types the generator takes, from the generator itself
        SynthSettings.from_dict(synth, where=f"{path}: field frf.synth")
    except InputError as exc:
        raise ModelError(str(exc)) from None
    lo, hi = synth.get("fmin_hz", 1.0), synth.get("fmax_hz", 2.0)
    if not (is_number(lo) and is_number(hi) and 0 < lo < hi):
        raise ModelError(f"{field_where(path, 'frf.synth')}: expected numbers 0 < fmin_hz < fmax_hz "
                         f"(received {lo!r}, {hi!r}).")
    pts = synth.get("points", 2)
    if not isinstance(pts, int) or isinstance(pts, bool) or pts < 2:
        raise ModelError(f"{field_where(path, 'frf.synth.points')} must be an integer >= 2 "
                         f"(received {pts!r}).")


def _check_trajectories(raw: Any, ctx: Context, ts_s: float | None) -> list[dict[str, Any]]:
    """Every entry read (units converted) and built now, so a bad field fails before any work;
    periodic paths checked against the Nyquist frequency of ``ts_s`` (the pipeline's period)."""
    from optnano.trajectory.spec import check_spec

    if not isinstance(raw, list):
        raise ModelError(f"{ctx.where('trajectories')} must be a list (received "
                         f"{type(raw).__name__}).")
    out = []
    for i, entry in enumerate(raw):
        where = f"trajectories[{i}]"
        if not isinstance(entry, dict) or not isinstance(entry.get("kind"), str):
            raise ModelError(f"{ctx.where(where)} must be a mapping with a string 'kind' "
                             "(poly, circle, lissajous, ruckig).")
        spec = schema.free_mapping(entry, where, ctx)
        try:
            check_spec(spec, ts_s, where=f"{ctx.file}: {where}")
        except InputError as exc:
            raise ModelError(str(exc)) from None
        out.append(spec)
    return out


def _check_plant(raw: Any, ctx: Context) -> tuple[Any, dict[str, Any]]:
    if not isinstance(raw, dict):
        raise ModelError(f"{ctx.where('plant')} must be a mapping (received {type(raw).__name__}).")
    known_types = [t.value for t in PlantType]
    ptype = raw.get("type")
    if ptype not in known_types:
        raise ModelError(f"{ctx.where('plant.type')} is {ptype!r}; expected one of "
                         f"{', '.join(known_types)}.")
    ctx.sourcing = Sourcing.NUMBERS
    try:
        section: Any = schema.build(PLANT_SECTIONS[PlantType(ptype)], raw, "plant", ctx)
    finally:
        ctx.sourcing = Sourcing.NONE
    return section, schema.given(section, raw)


def _check_top(doc: dict[str, Any], path: str) -> None:
    known = _known_top()
    unknown = sorted(str(k) for k in set(doc) - set(known))
    if unknown:
        raise ModelError(f"{path}: unknown key(s) {', '.join(unknown)} at the top level; known "
                         f"keys: {', '.join(known)}.")
    for key, required in _STRINGS.items():
        if key not in doc:
            if required:
                raise ModelError(f"{path}: required field {key} is missing.")
        elif not isinstance(doc[key], str):
            raise ModelError(f"{field_where(path, key)} must be a string (received "
                             f"{type(doc[key]).__name__}).")
    if "plant" not in doc:
        raise ModelError(f"{path}: required field plant is missing.")
    if doc["schema"] != SCHEMA:
        raise ModelError(f"{field_where(path, 'schema')} is {doc['schema']!r}; expected {SCHEMA!r}.")


def _parse(doc: Any, path: str) -> Problem:
    """Check the whole document by the schema (nothing is built or run before it passes)."""
    if not isinstance(doc, dict):
        raise ModelError(f"{path}: a problem file must be a YAML mapping at the top level.")
    _check_top(doc, path)
    ctx = Context(file=path)
    ctx.sourcing = Sourcing.ALL
    facts = schema.free_mapping(doc.get("facts", {}), "facts", ctx)
    ctx.sourcing = Sourcing.NONE
    plant_section, plant = _check_plant(doc["plant"], ctx)
    sections: dict[str, Any] = {"plant": plant_section}
    raw_sections: dict[str, dict[str, Any]] = {"plant": plant}
    for name in [*_CORE_SECTIONS, *_EXTRA_SECTIONS]:
        if name not in doc and name not in _CORE_SECTIONS:
            continue
        raw = doc.get(name, {})
        section: Any = schema.build(_section_class(name), raw, name, ctx)
        sections[name], raw_sections[name] = section, schema.given(section, raw)
    trajectories = _check_trajectories(doc.get("trajectories", []), ctx,
                                       raw_sections["tune"].get("ts_s", 1e-4))
    frf = raw_sections["frf"]
    if "synth" in frf:
        _check_synth(frf["synth"], path)
    if "file" in frf:
        frf["file"] = str((Path(path).parent / frf["file"]).resolve())
    if "estimate" in frf:
        frf["estimate"] = _check_estimate(frf["estimate"], path)
    if plant.get("type") == PlantType.MEASURED.value and (trajectories or "stage" in doc
                                                          or "mpc" in doc):
        raise ModelError(f"{path}: plant.type is measured: trajectories, stage and mpc need a "
                         "model of the stage, which a measured plant is not (tune on the data "
                         "and export the controller; simulate with a model of the plant).")
    if plant.get("type") == PlantType.MEASURED.value and not ({"file", "estimate"} & set(frf)):
        raise ModelError(f"{path}: plant.type is measured: give the data, frf.estimate (time "
                         "series) or frf.file (an FRF).")
    problem = Problem(name=doc["name"], title=doc["title"], path=path,
                      description=str(doc.get("description", "")).strip(), facts=facts,
                      provenance=ctx.provenance, units=ctx.units, plant_spec=plant, frf=frf,
                      identify=raw_sections["identify"], tune=raw_sections["tune"],
                      trajectories=trajectories, export=raw_sections["export"],
                      sections=sections, raw_sections=raw_sections)
    if plant.get("type") != PlantType.MEASURED.value:
        build_system(plant, path)  # fail now, at load time, on a plant that cannot be built
    return problem


def revise_problem(problem: Problem, doc: dict[str, Any], changed: set[str]) -> Problem:
    """``problem`` with the top-level sections ``changed`` re-read from ``doc`` (the file's
    mapping with some values replaced), checked as at load; the other sections are kept.

    A sweep's point changes a few values of one problem: checking only the sections it touched
    (the trajectories are a tenth of a second to check) gives the same Problem as
    :func:`load_problem` of the whole changed file.

    Raises
    ------
    ModelError
        As :func:`load_problem`, naming the file and field.
    """
    from dataclasses import replace

    path = problem.path
    if "schema" in changed or changed & set(_STRINGS):
        return _parse(doc, path)
    ctx = Context(file=path)
    facts, plant, frf = problem.facts, problem.plant_spec, problem.frf
    sections, raw = dict(problem.sections), dict(problem.raw_sections)
    if "facts" in changed:
        ctx.sourcing = Sourcing.ALL
        facts = schema.free_mapping(doc.get("facts", {}), "facts", ctx)
        ctx.sourcing = Sourcing.NONE
    if "plant" in changed:
        sections["plant"], plant = _check_plant(doc["plant"], ctx)
        raw["plant"] = plant
    for name in [*_CORE_SECTIONS, *_EXTRA_SECTIONS]:
        if name in changed and (name in doc or name in _CORE_SECTIONS):
            section: Any = schema.build(_section_class(name), doc.get(name, {}), name, ctx)
            sections[name], raw[name] = section, schema.given(section, doc.get(name, {}))
    trajectories = problem.trajectories
    if "trajectories" in changed or "tune" in changed:
        trajectories = _check_trajectories(doc.get("trajectories", []), ctx,
                                           raw["tune"].get("ts_s", 1e-4))
    if "frf" in changed:
        frf = raw["frf"]
        if "synth" in frf:
            _check_synth(frf["synth"], path)
        if "file" in frf:
            frf["file"] = str((Path(path).parent / frf["file"]).resolve())
    provenance = {**problem.provenance, **ctx.provenance}
    units = {**problem.units, **ctx.units}
    out = replace(problem, facts=facts, provenance=provenance, units=units, plant_spec=plant,
                  frf=frf, identify=raw["identify"], tune=raw["tune"], trajectories=trajectories,
                  export=raw["export"], sections=sections, raw_sections=raw)
    if "plant" in changed:
        build_system(plant, path)
    return out


def _bundled() -> dict[str, Any]:
    root = resources.files("optnano_problems")
    return {entry.name.rsplit(".", 1)[0]: entry for entry in root.iterdir()
            if entry.name.endswith(".yaml")}


def bundled_problem_path(name: str) -> Path | None:
    """The file of a bundled problem's name, when it is one on disk."""
    entry = _bundled().get(name.replace("-", "_"))
    try:
        return Path(str(entry)) if entry is not None and Path(str(entry)).is_file() else None
    except (TypeError, ValueError):
        return None


def list_problems() -> list[str]:
    """Names of the bundled problems (``load_problem`` accepts each)."""
    return sorted(_bundled())


def load_problem(path_or_name: str | Path) -> Problem:
    """Load a problem file by path, or a bundled problem by name (``"piezo_2dof"``, ``"xy-stage"``).

    Raises
    ------
    ModelError
        The file is missing or not YAML; a field is unknown, missing or of the wrong type; a
        physical value has no source; or the plant cannot be built.  The message names the file
        and the field.
    """
    text_path = str(path_or_name)
    p = Path(text_path)
    is_path = p.suffix in (".yaml", ".yml") or p.exists() or "/" in text_path or "\\" in text_path
    if is_path:
        if not p.is_file():
            raise ModelError(f"{p}: no such problem file; bundled problems: "
                             f"{', '.join(list_problems())}.")
        source, read = str(p), p.read_text
    else:
        bundled = _bundled()
        key = text_path.replace("-", "_")
        if key not in bundled:
            raise ModelError(f"{text_path!r} is neither a file nor a bundled problem; bundled "
                             f"problems: {', '.join(sorted(bundled))}.")
        entry = bundled[key]
        source, read = str(entry), entry.read_text
    try:
        text = read(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise ModelError(f"{source}: not a UTF-8 text file ({exc.reason}).") from None
    return _parse(read_yaml(text, source), source)


def default_problem() -> Problem:
    """The bundled default problem (the piezo 2-DOF stage)."""
    return load_problem(DEFAULT_PROBLEM)

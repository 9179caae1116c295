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

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import Enum
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from optnano.errors import ModelError
from optnano.plants.base import Plant

__all__ = [
    "DEFAULT_PROBLEM",
    "SCHEMA",
    "PlantType",
    "Problem",
    "TunePlant",
    "default_problem",
    "list_problems",
    "load_problem",
]

SCHEMA = "optnano.problem/1"
DEFAULT_PROBLEM = "piezo_2dof"


class PlantType(str, Enum):
    """How the ``plant`` section builds the true plant."""

    COUPLED2DOF = "coupled2dof"
    MBK = "mbk"
    XY_LUMPED = "xy-lumped"
    TF = "tf"


class TunePlant(str, Enum):
    """Entries of ``tune.plants``: the identified model, or every true plant of :meth:`Problem.plants`."""

    IDENTIFIED = "identified"
    PHYSICAL = "physical"


# top-level key -> (required, expected type, description for messages)
_TOP: dict[str, tuple[bool, type, str]] = {
    "schema": (True, str, "a string"), "name": (True, str, "a string"),
    "title": (True, str, "a string"), "description": (False, str, "a string"),
    "facts": (False, dict, "a mapping"), "plant": (True, dict, "a mapping"),
    "frf": (False, dict, "a mapping"), "identify": (False, dict, "a mapping"),
    "tune": (False, dict, "a mapping"), "trajectories": (False, list, "a list"),
    "export": (False, dict, "a mapping"), "stage": (False, dict, "a mapping"),
}
_SECTION_KEYS: dict[str, set[str]] = {
    "frf": {"synth", "file", "quantity"},
    "identify": {"model", "quantity", "fmin_hz", "fmax_hz", "method"},
    "tune": {"structure", "gm_db", "pm_deg", "ms_db", "ts_s", "objective", "plants", "bandwidth_hz"},
    "export": {"formats", "name"},
}
_EXPORT_FORMATS = ("c", "json", "toml", "csv")
_LEAF_KEYS = {"value", "unit", "source", "note"}
_PLANT_KEYS: dict[PlantType, set[str]] = {
    PlantType.COUPLED2DOF: {"type", "primary_axis", "x", "y", "c_xy", "c_yx"},
    PlantType.MBK: {"type", "m", "b", "k", "first_resonance_hz", "damping_ratio",
                    "static_gain_m_per_v", "delay_s"},
    PlantType.XY_LUMPED: {"type", "input", "y_ms_m", "mass_stage_kg", "mass_voice_coil_kg",
                          "mass_motion_stage_kg", "beam_length_m", "beam_thickness_m",
                          "beam_height_m", "youngs_modulus_pa", "actuator_constant_n_per_a",
                          "zeta_rigid", "zeta_flex", "include_axial_load"},
    PlantType.TF: {"type", "num", "den", "delay_s"},
}


class _Loader(yaml.SafeLoader):
    """SafeLoader that reads YAML 1.2 floats (``1e-3``, ``70.0e9``) as numbers, not strings."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?(?:[eE][-+]?[0-9]+)$
                   |^[-+]?(?:[0-9][0-9_]*)\.[0-9_]*$|^[-+]?\.[0-9_]+(?:[eE][-+]?[0-9]+)?$
                   |^[-+]?\.(?:inf|Inf|INF)$|^\.(?:nan|NaN|NAN)$""", re.VERBOSE),
    list("-+0123456789."),
)


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _has_number(v: Any) -> bool:
    return any(_has_number(x) for x in v) if isinstance(v, list) else _is_number(v)


def _is_leaf(v: Any) -> bool:
    return isinstance(v, dict) and "value" in v and set(v) <= _LEAF_KEYS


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
    stage: dict[str, Any] = field(default_factory=dict)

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
        return _build_system(self.plant_spec, self.path)[0]

    def plants(self) -> list[Plant]:
        """Every true SISO plant the controller must hold on (axes, or Y operating points)."""
        return _build_system(self.plant_spec, self.path)[1]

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
        return ["plant"]

    def plant(self) -> Plant:
        """The primary SISO plant: what the pipeline measures, identifies and tunes."""
        return self.plants()[0]


def _where(path: str, field_name: str) -> str:
    return f"{path}: field {field_name}"


def _unwrap(node: Any, dotted: str, path: str, need: str, prov: dict[str, str],
            units: dict[str, str]) -> Any:
    """Replace ``{value, unit, source}`` leaves by their value; record sources and units.

    ``need`` says which plain leaves are refused: ``"all"`` (facts), ``"numbers"`` (plant) or
    ``"none"`` (pipeline sections).
    """
    if _is_leaf(node):
        src, unit = node.get("source"), node.get("unit", "")
        if not isinstance(src, str) or not src.strip():
            raise ModelError(f"{_where(path, dotted)} needs a non-empty source "
                             "(a seed section or equation, or 'assumed: <why>').")
        if not isinstance(unit, str):
            raise ModelError(f"{_where(path, dotted)}.unit must be a string (received {unit!r}).")
        value = node["value"]
        if isinstance(value, float) and not math.isfinite(value):
            raise ModelError(f"{_where(path, dotted)}.value must be finite (received {value!r}).")
        prov[dotted], units[dotted] = src.strip(), unit
        return value
    if isinstance(node, dict):
        if "value" in node:
            extra = sorted(set(node) - _LEAF_KEYS)
            raise ModelError(f"{_where(path, dotted)} has unknown keys {extra}; a sourced value "
                             f"takes only {sorted(_LEAF_KEYS)}.")
        return {str(k): _unwrap(v, f"{dotted}.{k}", path, need, prov, units)
                for k, v in node.items()}
    if isinstance(node, list) and any(isinstance(x, dict) for x in node):
        return [_unwrap(v, f"{dotted}[{i}]", path, need, prov, units) for i, v in enumerate(node)]
    if need == "all" or (need == "numbers" and _has_number(node)):
        raise ModelError(f"{_where(path, dotted)} is a plain value ({node!r}); a physical value "
                         "must be written {value: ..., unit: ..., source: ...}.")
    return node


def _check_keys(section: Mapping[str, Any], known: set[str], where: str, path: str) -> None:
    unknown = sorted(set(section) - known)
    if unknown:
        raise ModelError(f"{path}: {where} has unknown key(s) {', '.join(unknown)}; "
                         f"known keys: {', '.join(sorted(known))}.")


def _validate_pipeline(p: Problem) -> None:
    path = p.path
    if p.stage:
        from optnano.errors import InputError
        from optnano.simulate.settings import StageSettings

        try:  # the keys and types the simulator takes, from its own settings
            StageSettings.from_dict(p.stage, where=f"{path}: stage")
        except InputError as exc:
            raise ModelError(str(exc)) from None
    for name in ("frf", "identify", "tune", "export"):
        _check_keys(getattr(p, name), _SECTION_KEYS[name], name, path)
    if "synth" in p.frf:
        synth = p.frf["synth"]
        if not isinstance(synth, dict):
            raise ModelError(f"{_where(path, 'frf.synth')} must be a mapping.")
        from optnano.errors import InputError
        from optnano.frf.settings import SynthSettings

        try:  # the keys and types the generator takes, from the generator itself
            SynthSettings.from_dict(synth, where=f"{path}: frf.synth")
        except InputError as exc:
            raise ModelError(str(exc)) from None
        lo, hi = synth.get("fmin_hz", 1.0), synth.get("fmax_hz", 2.0)
        if not (_is_number(lo) and _is_number(hi) and 0 < lo < hi):
            raise ModelError(f"{_where(path, 'frf.synth')}: expected numbers 0 < fmin_hz < fmax_hz "
                             f"(received {lo!r}, {hi!r}).")
        pts = synth.get("points", 2)
        if not isinstance(pts, int) or isinstance(pts, bool) or pts < 2:
            raise ModelError(f"{_where(path, 'frf.synth.points')} must be an integer >= 2 "
                             f"(received {pts!r}).")
    if "file" in p.frf:
        if not isinstance(p.frf["file"], str):
            raise ModelError(f"{_where(path, 'frf.file')} must be a path string.")
        p.frf["file"] = str((Path(path).parent / p.frf["file"]).resolve())
    if "model" in p.identify and not isinstance(p.identify["model"], str):
        raise ModelError(f"{_where(path, 'identify.model')} must be a string such as 'mbk'.")
    if "plants" in p.tune:
        plants = p.tune["plants"]
        known = [t.value for t in TunePlant]
        if not isinstance(plants, list) or not plants or any(x not in known for x in plants):
            raise ModelError(f"{_where(path, 'tune.plants')} must be a non-empty list of "
                             f"{', '.join(known)} (received {plants!r}).")
    for i, tr in enumerate(p.trajectories):
        if not isinstance(tr, dict) or not isinstance(tr.get("kind"), str):
            raise ModelError(f"{_where(path, f'trajectories[{i}]')} must be a mapping with a "
                             "string 'kind' (poly, circle, ruckig).")
    formats = p.export.get("formats", [])
    if not isinstance(formats, list) or any(f not in _EXPORT_FORMATS for f in formats):
        raise ModelError(f"{_where(path, 'export.formats')} must be a list of "
                         f"{', '.join(_EXPORT_FORMATS)} (received {formats!r}).")
    name = p.export.get("name", "optnano_ctrl")
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name):
        raise ModelError(f"{_where(path, 'export.name')} must be a C identifier (received {name!r}).")


def _num(spec: Mapping[str, Any], key: str, where: str, path: str, default: Any = None) -> float:
    v = spec.get(key, default)
    if v is None:
        raise ModelError(f"{_where(path, f'{where}.{key}')} is missing.")
    if not _is_number(v) or not math.isfinite(v):
        raise ModelError(f"{_where(path, f'{where}.{key}')} must be a number (received {v!r}).")
    return float(v)


def _mbk(spec: Any, where: str, path: str) -> Any:
    from optnano.plants.mbk import MBK, mbk_from_resonance

    if not isinstance(spec, dict):
        raise ModelError(f"{_where(path, where)} must be a mapping.")
    if "first_resonance_hz" in spec:
        args = [_num(spec, k, where, path)
                for k in ("first_resonance_hz", "damping_ratio", "static_gain_m_per_v")]
        build, names = (lambda: mbk_from_resonance(*args)), "first_resonance_hz, damping_ratio, ..."
    else:
        m, b, k = (_num(spec, n, where, path) for n in ("m", "b", "k"))
        build, names = (lambda: MBK(m=m, b=b, k=k)), "m, b, k"
    try:
        return build()
    except ModelError as exc:
        raise ModelError(f"{_where(path, where)} ({names}): {exc}") from None


def _xy_plants(spec: Mapping[str, Any], path: str) -> list[Plant]:
    from dataclasses import replace

    from optnano.plants.flexure import SEED_XY_DPFM, Material
    from optnano.plants.lumped import XYSeedParameters, xy_seed_mechanism, xy_seed_plant

    d = XYSeedParameters()
    w = "plant"
    mat = Material(SEED_XY_DPFM.beam.material.name,
                   _num(spec, "youngs_modulus_pa", w, path, d.dpfm.beam.material.youngs_modulus_pa),
                   SEED_XY_DPFM.beam.material.density_kg_m3)
    dpfm = SEED_XY_DPFM.with_beam(
        length_m=_num(spec, "beam_length_m", w, path, d.dpfm.beam.length_m),
        thickness_m=_num(spec, "beam_thickness_m", w, path, d.dpfm.beam.thickness_m),
        height_m=_num(spec, "beam_height_m", w, path, d.dpfm.beam.height_m), material=mat)
    params = replace(d, dpfm=dpfm, **{k: _num(spec, k, w, path, getattr(d, k)) for k in (
        "mass_stage_kg", "mass_voice_coil_kg", "mass_motion_stage_kg",
        "actuator_constant_n_per_a", "zeta_rigid", "zeta_flex")},
        include_axial_load=bool(spec.get("include_axial_load", True)))
    ys = spec.get("y_ms_m", [0.0])
    ys = ys if isinstance(ys, list) else [ys]
    if not ys or not all(_is_number(y) for y in ys):
        raise ModelError(f"{_where(path, 'plant.y_ms_m')} must be a number or a non-empty list "
                         f"of numbers, m (received {spec.get('y_ms_m')!r}).")
    kind = spec.get("input", "current")
    builders = {"current": xy_seed_plant, "force": xy_seed_mechanism}
    if kind not in builders:
        raise ModelError(f"{_where(path, 'plant.input')} is {kind!r}; expected current or force.")
    return [builders[kind](float(y), params) for y in ys]


def _build_system(spec: Mapping[str, Any], path: str) -> tuple[Plant, list[Plant]]:
    from optnano.plants.coupled import Coupled2DOF
    from optnano.plants.transfer import TransferFunction

    ptype = PlantType(spec["type"])
    try:
        if ptype is PlantType.COUPLED2DOF:
            sysm = Coupled2DOF(x=_mbk(spec.get("x"), "plant.x", path),
                               y=_mbk(spec.get("y"), "plant.y", path),
                               c_xy=_num(spec, "c_xy", "plant", path, 0.0),
                               c_yx=_num(spec, "c_yx", "plant", path, 0.0))
            primary = spec.get("primary_axis", "x")
            if primary not in ("x", "y"):
                raise ModelError(f"{_where(path, 'plant.primary_axis')} must be x or y.")
            order = [primary, "y" if primary == "x" else "x"]
            return sysm, [sysm.axis(a) for a in order]
        if ptype is PlantType.XY_LUMPED:
            plants = _xy_plants(spec, path)
            return plants[0], plants
        if ptype is PlantType.MBK:
            plant = _mbk(spec, "plant", path)
        else:
            num, den = spec.get("num"), spec.get("den")
            if not (isinstance(num, list) and isinstance(den, list)):
                raise ModelError(f"{_where(path, 'plant.num/den')} must be lists of numbers.")
            plant = TransferFunction(num=num, den=den)
        plant.delay_s = _num(spec, "delay_s", "plant", path, 0.0)
        return plant, [plant]
    except ModelError as exc:
        msg = str(exc)
        raise ModelError(msg if msg.startswith(path) else f"{path}: plant: {msg}") from None


def _parse(doc: Any, path: str) -> Problem:
    if not isinstance(doc, dict):
        raise ModelError(f"{path}: a problem file must be a YAML mapping at the top level.")
    _check_keys(doc, set(_TOP), "the top level", path)
    for key, (required, typ, what) in _TOP.items():
        if key not in doc:
            if required:
                raise ModelError(f"{path}: required field {key} is missing.")
            continue
        if not isinstance(doc[key], typ):
            raise ModelError(f"{_where(path, key)} must be {what} (received {type(doc[key]).__name__}).")
    if doc["schema"] != SCHEMA:
        raise ModelError(f"{_where(path, 'schema')} is {doc['schema']!r}; expected {SCHEMA!r}.")
    known_types = [t.value for t in PlantType]
    ptype = doc["plant"].get("type")
    if ptype not in known_types:
        raise ModelError(f"{_where(path, 'plant.type')} is {ptype!r}; expected one of "
                         f"{', '.join(known_types)}.")
    _check_keys(doc["plant"], _PLANT_KEYS[PlantType(ptype)], f"plant (type {ptype})", path)
    prov: dict[str, str] = {}
    units: dict[str, str] = {}
    sections = {k: _unwrap(doc.get(k, [] if k == "trajectories" else {}), k, path,
                           {"facts": "all", "plant": "numbers", "stage": "numbers"}.get(k, "none"),
                           prov, units)
                for k in ("facts", "plant", "frf", "identify", "tune", "trajectories", "export",
                          "stage")}
    plant = sections["plant"]
    problem = Problem(name=doc["name"], title=doc["title"], path=path,
                      description=str(doc.get("description", "")).strip(), facts=sections["facts"],
                      provenance=prov, units=units, plant_spec=plant, frf=sections["frf"],
                      identify=sections["identify"], tune=sections["tune"],
                      trajectories=sections["trajectories"], export=sections["export"],
                      stage=sections["stage"])
    _validate_pipeline(problem)
    _build_system(plant, path)  # fail now, at load time, on a plant that cannot be built
    return problem


def _bundled() -> dict[str, Any]:
    root = resources.files("optnano_problems")
    return {entry.name.rsplit(".", 1)[0]: entry for entry in root.iterdir()
            if entry.name.endswith(".yaml")}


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
        doc = yaml.load(read(encoding="utf-8"), Loader=_Loader)
    except UnicodeDecodeError as exc:
        raise ModelError(f"{source}: not a UTF-8 text file ({exc.reason}).") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise ModelError(f"{source}: not valid YAML{where} "
                         f"({getattr(exc, 'problem', None) or exc}).") from None
    return _parse(doc, source)


def default_problem() -> Problem:
    """The bundled default problem (the piezo 2-DOF stage)."""
    return load_problem(DEFAULT_PROBLEM)

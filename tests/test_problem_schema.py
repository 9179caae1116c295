"""Problem files are checked whole, at load, by one schema: types, units, duplicates, nesting."""

from __future__ import annotations

import dataclasses
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
import yaml

from optnano import problem as problem_module
from optnano.errors import ModelError
from optnano.problem import load_problem, register_section
from optnano.schema import quantity


def _raw(name: str) -> dict:
    text = resources.files("optnano_problems").joinpath(f"{name}.yaml").read_text(encoding="utf-8")
    return yaml.safe_load(text)


def _write(tmp_path: Path, doc: dict, name: str = "p.yaml") -> Path:
    p = tmp_path / name
    p.write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
    return p


def _error(tmp_path: Path, mutate, name: str = "piezo_2dof") -> str:
    doc = _raw(name)
    mutate(doc)
    path = _write(tmp_path, doc)
    with pytest.raises(ModelError) as exc:
        load_problem(path)
    assert str(path) in str(exc.value)
    return str(exc.value)


def _set(section_path: str, value, unit: str | None = None):
    """A mutation writing ``value`` (in ``unit``) at a dotted path of the raw document."""
    def mutate(doc):
        node = doc
        parts = section_path.replace("]", "").replace("[", ".").split(".")
        for p in parts[:-1]:
            node = node[int(p)] if isinstance(node, list) else node[p]
        key = parts[-1]
        if unit is None:
            node[key] = value
        else:
            node[key] = {"value": value, "unit": unit, "source": "test"}
    return mutate


# -- units ------------------------------------------------------------------------------------

@pytest.mark.parametrize("name, path, value, unit, si_value, read", [
    ("piezo_2dof", "plant.x.first_resonance_hz", 0.35, "kHz", 350.0,
     lambda p: p.plant_spec["x"]["first_resonance_hz"]),
    ("piezo_2dof", "plant.x.static_gain_m_per_v", 8.4848, "um/V", 8.4848e-6,
     lambda p: p.plant_spec["x"]["static_gain_m_per_v"]),
    ("piezo_2dof", "facts.workspace.x_max_m", 84.0, "µm", 84e-6,
     lambda p: p.fact("workspace.x_max_m")),
    ("piezo_2dof", "facts.actuator.resolution_open_loop_m", 0.9, "nm", 0.9e-9,
     lambda p: p.fact("actuator.resolution_open_loop_m")),
    ("piezo_2dof", "tune.ts_s", 100.0, "us", 1e-4, lambda p: p.tune["ts_s"]),
    ("piezo_2dof", "tune.pm_deg", np.pi / 4, "rad", 45.0, lambda p: p.tune["pm_deg"]),
    ("piezo_2dof", "trajectories[0].amplitude_m", 20.0, "um", 20e-6,
     lambda p: p.trajectories[0]["amplitude_m"]),
    ("piezo_2dof", "trajectories[0].move_time_s", 100.0, "ms", 0.1,
     lambda p: p.trajectories[0]["move_time_s"]),
    ("piezo_2dof", "trajectories[2].frequency_hz", 2 * np.pi * 5.0, "rad/s", 5.0,
     lambda p: p.trajectories[2]["frequency_hz"]),
    ("xy_stage", "plant.beam_length_m", 47.5, "mm", 47.5e-3, lambda p: p.plant_spec["beam_length_m"]),
    ("xy_stage", "plant.youngs_modulus_pa", 68.9, "GPa", 68.9e9,
     lambda p: p.plant_spec["youngs_modulus_pa"]),
    ("xy_stage", "plant.mass_stage_kg", 177.0, "g", 0.177, lambda p: p.plant_spec["mass_stage_kg"]),
    ("xy_stage", "plant.actuator_constant_n_per_a", 11120.0, "mN/A", 11.12,
     lambda p: p.plant_spec["actuator_constant_n_per_a"]),
    ("xy_stage", "plant.y_ms_m", [0.0, 5.0], "mm", [0.0, 5e-3], lambda p: p.plant_spec["y_ms_m"]),
])
def test_known_units_are_converted_to_the_fields_si_unit(tmp_path, name, path, value, unit,
                                                         si_value, read):
    doc = _raw(name)
    _set(path, value, unit)(doc)
    p = load_problem(_write(tmp_path, doc))
    np.testing.assert_allclose(read(p), si_value, rtol=1e-12)


def test_a_plant_in_khz_is_the_plant_in_hz(tmp_path):
    """{value: 0.35, unit: kHz} builds the 350 Hz plant, not a 0.35 Hz one (the issue's case)."""
    doc = _raw("piezo_2dof")
    _set("plant.x.first_resonance_hz", 0.35, "kHz")(doc)
    khz = load_problem(_write(tmp_path, doc)).plant()
    hz = load_problem("piezo_2dof").plant()
    f = np.array([10.0, 350.0, 1000.0])
    np.testing.assert_allclose(khz.freqresp(f), hz.freqresp(f), rtol=1e-12)


def test_ruckig_limits_in_other_units(tmp_path):
    doc = _raw("piezo_2dof")
    doc["trajectories"] = [{"kind": "ruckig", "to_m": {"value": 2.0, "unit": "um", "source": "t"},
                            "vmax": {"value": 1.0, "unit": "mm/s", "source": "t"},
                            "amax": {"value": 1.0, "unit": "m/s2", "source": "t"},
                            "jmax": {"value": 1e4, "unit": "m/s^3", "source": "t"}}]
    p = load_problem(_write(tmp_path, doc))
    tr = p.trajectories[0]
    assert tr["to_m"] == pytest.approx(2e-6) and tr["vmax"] == pytest.approx(1e-3)
    assert tr["amax"] == 1.0 and tr["jmax"] == 1e4


@pytest.mark.parametrize("path, unit", [
    ("plant.x.first_resonance_hz", "furlong"),
    ("plant.x.first_resonance_hz", "m"),          # a unit of another kind
    ("facts.workspace.x_max_m", "Hz"),
    ("tune.gm_db", "dB/decade"),
    ("trajectories[0].amplitude_m", "inch"),
    ("frf.synth.fmin_hz", "s"),
])
def test_unknown_units_are_refused(tmp_path, path, unit):
    msg = _error(tmp_path, _set(path, 1.0, unit))
    assert f"field {path}.unit" in msg and repr(unit) in msg and "known units" in msg


def test_units_of_fields_without_an_si_unit_are_kept_as_written(tmp_path):
    p = load_problem("xy_stage")
    assert p.units["facts.printed_controller.zeros"] == "rad/s"
    assert p.fact("printed_controller.zeros") == [-30.0, -71.0]
    assert p.units["plant.beam_length_m"] == "m"


# -- types, at load, with the field's path --------------------------------------------------

@pytest.mark.parametrize("path, value, expect", [
    ("tune.gm_db", "6", "field tune.gm_db must be a number (received '6')"),
    ("tune.ts_s", [1e-4], "field tune.ts_s must be a number"),
    ("identify.fmin_hz", "10", "field identify.fmin_hz must be a number"),
    ("identify.fmax_hz", -5.0, "field identify.fmax_hz must be > 0"),
    ("identify.model", 3, "field identify.model must be a string"),
    ("tune.structure", "magic", "field tune.structure is 'magic'"),
    ("tune.objective", "fastest", "field tune.objective is 'fastest'"),
    ("tune.ts_s", 0.0, "field tune.ts_s must be > 0"),
    ("tune.plants", "identified", "field tune.plants must be a list"),
    ("export.formats", "c", "field export.formats must be a list"),
    ("frf.synth.points", "many", "frf.synth.points"),
    ("frf", [1, 2], "field frf must be a mapping"),
    ("plant.x", 350.0, "field plant.x"),
    ("plant.include_axial_load", "yes", "field plant.include_axial_load must be true or false"),
    ("trajectories[0].cycles", "two", "trajectories[0]: cycles"),
    ("trajectories[0].order", 9, "trajectories[0]: order"),
    ("trajectories[1].amplitude_m", "20 um", "trajectories[1]: amplitude_m"),
    ("trajectories[2].revolutions", -1, "trajectories[2]: revolutions"),
    ("trajectories[3].colour", "red", "colour"),
])
def test_bad_fields_are_refused_at_load_with_their_path(tmp_path, path, value, expect):
    name = "xy_stage" if path.startswith("plant.include") else "piezo_2dof"
    assert expect in _error(tmp_path, _set(path, value), name)


def test_a_plant_value_written_as_a_string_is_refused(tmp_path):
    msg = _error(tmp_path, lambda d: d["plant"]["x"]["first_resonance_hz"].update(value="350"))
    assert "field plant.x.first_resonance_hz must be a number (received '350')" in msg


def test_nan_and_infinity_are_refused(tmp_path):
    assert "finite" in _error(tmp_path, _set("tune.gm_db", float("nan")))
    assert "finite" in _error(tmp_path, _set("facts.workspace.x_max_m", float("inf"), "m"))


# -- YAML: duplicate keys, deep nesting --------------------------------------------------------

def _text(name: str) -> str:
    return resources.files("optnano_problems").joinpath(f"{name}.yaml").read_text(encoding="utf-8")


def test_duplicate_keys_are_refused_with_their_line(tmp_path):
    top = tmp_path / "top.yaml"
    top.write_text(_text("piezo_2dof") + "\nname: again\n", encoding="utf-8")
    with pytest.raises(ModelError, match=r"not valid YAML at line \d+.*duplicate key 'name'"):
        load_problem(top)
    nested = tmp_path / "nested.yaml"
    nested.write_text(_text("piezo_2dof").replace(
        "  structure: smc\n", "  structure: smc\n  structure: lag-lead\n"), encoding="utf-8")
    with pytest.raises(ModelError, match="duplicate key 'structure'"):
        load_problem(nested)
    flow = tmp_path / "flow.yaml"
    flow.write_text(_text("piezo_2dof").replace("{formats: [c, json, toml, csv], name: piezo_x}",
                                                "{formats: [c], name: a, name: b}"), encoding="utf-8")
    with pytest.raises(ModelError, match="duplicate key 'name'"):
        load_problem(flow)


@pytest.mark.parametrize("opening", ["[", "{a: "])
def test_deep_nesting_is_refused_cleanly(tmp_path, opening):
    closing = "]" if opening == "[" else "}"
    deep = tmp_path / "deep.yaml"
    deep.write_text(_text("piezo_2dof") + "\nextra: " + opening * 5000 + "1" + closing * 5000 + "\n",
                    encoding="utf-8")
    with pytest.raises(ModelError, match="nested more than 64 levels"):
        load_problem(deep)


def test_cli_refuses_a_bad_problem_before_any_work(tmp_path, cli):
    doc = _raw("piezo_2dof")
    doc["tune"]["gm_db"] = "six"
    path = _write(tmp_path, doc)
    out = tmp_path / "out"
    r = cli("run", path, "--out", out)
    assert r.code == 2, r
    assert "field tune.gm_db must be a number" in r.err and "Traceback" not in r.err
    assert "] measure" not in r.err and not out.exists()  # no step started


# -- sections defined in other modules ----------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class _StageSection:
    """A stand-in for a section another module defines."""

    noise_rms_m: float = 0.0
    creep_time_s: float = quantity("s", 1.0)
    bits: int = 16

    def __post_init__(self) -> None:
        if self.bits < 1:
            raise ValueError(f"bits must be >= 1 (received {self.bits}).")


def test_a_registered_section_is_checked_like_the_others(tmp_path, monkeypatch):
    monkeypatch.setattr(problem_module, "_EXTRA_SECTIONS", dict(problem_module._EXTRA_SECTIONS))
    # a test-only section name: the real registrations (mpc, stage) stay, untouched
    register_section("probe", f"{__name__}:_StageSection")
    assert load_problem("piezo_2dof").section("probe") is None
    doc = _raw("piezo_2dof")
    doc["probe"] = {"noise_rms_m": {"value": 2.0, "unit": "nm", "source": "test"},
                    "creep_time_s": {"value": 50.0, "unit": "ms", "source": "test"}}
    p = load_problem(_write(tmp_path, doc))
    stage = p.section("probe")
    assert isinstance(stage, _StageSection)
    assert stage.noise_rms_m == pytest.approx(2e-9) and stage.creep_time_s == pytest.approx(0.05)
    assert p.raw_sections["probe"] == {"noise_rms_m": stage.noise_rms_m, "creep_time_s": 0.05}
    assert p.provenance["probe.noise_rms_m"] == "test"
    doc["probe"]["bits"] = 0
    assert "field probe.bits must be >= 1" in _error(tmp_path, lambda d: d.update(probe=doc["probe"]))
    doc["probe"] = {"noise": 1.0}
    msg = _error(tmp_path, lambda d: d.update(probe=doc["probe"]))
    assert "unknown key(s) noise" in msg and "noise_rms_m" in msg
    with pytest.raises(ValueError, match="built-in"):
        register_section("tune", _StageSection)


# -- the tune section takes what optnano tune takes -------------------------------------------

@pytest.mark.parametrize("structure, objective", [
    ("integrator+lead+notch+lowpass", "max-crossover"),
    ("integrator+lead+lowpass+peak@50[zeta_p=0.01..1]", "max-rejection@50"),
    ("lag-lead", "max-rejection@3.46"),
])
def test_a_composition_and_max_rejection_in_a_problem_file(tmp_path, structure, objective):
    """Found by a new user: the tune section refused compositions and max-rejection@HZ, and
    its messages sent them in a circle ('expected one of ... composition', then 'give the
    blocks')."""
    doc = _raw("piezo_2dof")
    doc["tune"]["structure"], doc["tune"]["objective"] = structure, objective
    p = load_problem(_write(tmp_path, doc))
    assert p.tune["structure"] == structure and p.tune["objective"] == objective


@pytest.mark.parametrize("field, value, words", [
    ("structure", "lead+wobble", "nor a composition of blocks"),
    ("structure", "composition", "nor a composition of blocks"),
    ("objective", "max-rejection", "max-rejection@HZ"),
    ("objective", "max-rejection@x", "max-rejection@HZ"),
])
def test_a_bad_structure_or_objective_says_what_the_file_may_hold(tmp_path, field, value, words):
    msg = _error(tmp_path, _set(f"tune.{field}", value))
    assert words in msg and "--objective" not in msg and "--structure" not in msg.split("(")[0]

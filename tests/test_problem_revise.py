"""The field-by-field re-check of a sweep's point against the whole sections re-read.

:func:`optnano.problem_revise.revise_fields` must give the problem that
:func:`optnano.problem.revise_problem` (every touched section through the schema) gives, and
leave a bad point to it (so that its message is the one loading gives).
"""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from optnano.errors import ModelError
from optnano.problem import load_problem, revise_problem
from optnano.problem_revise import revise_fields
from optnano.sweep.points import apply_point
from optnano.sweep.spec import VarySpec
from optnano.yaml_reader import read_yaml

ROOT = Path(__file__).resolve().parents[1]
PIEZO = ROOT / "problems" / "piezo_2dof.yaml"
BASE = load_problem(PIEZO)
DOC = read_yaml(PIEZO.read_text(), str(PIEZO))
REL = VarySpec(uniform=[0.5, 1.5], relative=True)
VARY = {"plant.x.m": REL, "plant.y.k": REL, "plant.c_xy": REL,
        "stage.hysteresis.alpha": REL, "stage.sensor_noise_rms": REL, "stage.creep.gamma": REL,
        "stage.amplifier.gain": REL}


def _both(params: dict[str, float]) -> tuple[object, object]:
    doc, changed = apply_point(DOC, params, VARY, str(PIEZO))
    return revise_fields(BASE, doc, params), revise_problem(BASE, doc, changed)


def _same(fast: object, whole: object) -> None:
    assert fast is not None
    for name in ("plant_spec", "identify", "tune", "export", "trajectories", "provenance",
                 "units", "raw_sections"):
        assert getattr(fast, name) == getattr(whole, name), name
    assert fast.sections == whole.sections  # type: ignore[attr-defined]
    assert fast.section("stage").settings() == whole.section("stage").settings()  # type: ignore[attr-defined]
    assert fast.plant() == whole.plant()  # type: ignore[attr-defined]


@settings(max_examples=15, deadline=None)
@given(st.lists(st.sampled_from(sorted(VARY)), min_size=1, max_size=5, unique=True),
       st.floats(0.5, 1.5))
def test_field_check_gives_the_problem_of_the_whole_sections(paths, factor):
    """Any subset of the varied paths (an axis written by its resonance rewritten as m, b, k;
    a section's own field; a sub-section's field), any factor: the same problem."""
    _same(*_both({p: factor for p in paths}))


def test_a_changed_value_reaches_the_problem():
    fast, _ = _both({"plant.x.m": 1.25, "stage.hysteresis.alpha": 0.5})
    assert fast.plant().m == pytest.approx(1.25 * BASE.plant().m, rel=1e-12)  # type: ignore[attr-defined]
    assert fast.section("stage").hysteresis.alpha == pytest.approx(  # type: ignore[attr-defined]
        0.5 * BASE.section("stage").hysteresis.alpha, rel=1e-15)
    assert fast.section("stage").settings().hysteresis.alpha == fast.section("stage").hysteresis.alpha  # type: ignore[attr-defined]


def test_a_bad_point_is_left_to_the_whole_sections_and_its_message_is_unchanged():
    """A negative damping and a negative noise level: the field check returns None, and the
    sweep's point fails with the words loading gives."""
    from optnano.sweep.evaluate import Evaluator
    from optnano.sweep.points import Point
    from optnano.sweep.spec import SweepSpec

    ev = Evaluator(SweepSpec(base="x", vary={}, run=["simulate"]), VARY, BASE, DOC, None, [],
                   str(PIEZO))
    for params in ({"plant.x.m": -1.0}, {"stage.sensor_noise_rms": -1.0}):
        doc, changed = apply_point(DOC, params, VARY, str(PIEZO))
        assert revise_fields(BASE, doc, params) is None
        with pytest.raises(ModelError) as whole:
            revise_problem(BASE, doc, changed)
        with pytest.raises(ModelError) as point:
            ev.problem_at(Point(0, params, "id"))
        assert str(point.value) == str(whole.value)
        assert str(PIEZO) in str(point.value)


def test_paths_outside_the_typed_sections_are_left_to_the_whole_sections():
    vary = {"tune.gm_db": VarySpec(list=[5.0, 7.0])}
    doc, _ = apply_point(DOC, {"tune.gm_db": 7.0}, vary, str(PIEZO))
    assert revise_fields(BASE, doc, ["tune.gm_db"]) is None  # the trajectories depend on tune


@settings(max_examples=20, deadline=None)
@given(st.floats(-0.5, 2.0), st.floats(-0.5, 2.0), st.sampled_from([None, "drop"]))
def test_a_stage_section_revised_is_the_section_replaced(alpha, gamma, creep):
    """``StageSection.revised`` (the settings re-converted for the changed field only) gives
    the settings of ``dataclasses.replace`` (every field converted again), and refuses what it
    refuses with the same message."""
    import dataclasses

    from optnano.errors import InputError

    section = BASE.section("stage")
    hy = dataclasses.replace(section.hysteresis, alpha=alpha)
    changes = {"hysteresis": hy, "creep": None if creep else dataclasses.replace(
        section.creep, gamma=gamma)}
    try:
        whole = dataclasses.replace(section, **changes)
    except InputError as exc:
        with pytest.raises(InputError) as got:
            section.revised(**changes)
        assert str(got.value) == str(exc)
        return
    fast = section.revised(**changes)
    assert fast == whole
    assert fast.settings() == whole.settings()
    assert section.settings().hysteresis.alpha == BASE.section("stage").hysteresis.alpha


def test_a_point_s_plant_built_for_its_check_is_given_once():
    """The plant ``revise_fields`` builds to check a point serves the first ``system()`` and
    the first ``plants()``; later calls build afresh (a caller may change what it is given)."""
    fast, whole = _both({"plant.x.m": 1.25})
    first, again = fast.system(), fast.system()  # type: ignore[attr-defined]
    assert first is not again and first == again == whole.system()  # type: ignore[attr-defined]
    p1, p2 = fast.plants(), fast.plants()  # type: ignore[attr-defined]
    assert p1 is not p2 and p1 == p2 == whole.plants()  # type: ignore[attr-defined]

"""A problem with a few values changed, re-checked field by field (a sweep's points).

:func:`optnano.problem.revise_problem` re-reads every top-level section a point touched
through the schema: thousands of leaves for the one or two a point varies.  Here only the
innermost typed sub-section that holds a varied value (``plant.x`` for ``plant.x.m``,
``stage.hysteresis`` for ``stage.hysteresis.alpha``) is built again by the same
:func:`optnano.schema.build` (its leaves' types, units, sources; its own ``__post_init__``),
and every enclosing section is rebuilt from it by :func:`dataclasses.replace`, which runs the
enclosing ``__post_init__`` checks (the relations between fields, the stage's settings) as
loading does.  The plant is built as at load (:func:`~optnano.problem_plants.build_system`).

Where a point is refused, or a path is not one this covers (``facts``, ``frf``, ``tune`` and
its trajectories, a changed ``schema``), :func:`revise_fields` returns None and the caller
re-checks whole sections: a bad point's message is then the one loading gives, word for word.
``tests/test_problem_revise.py`` checks that both give the same problem.
"""

from __future__ import annotations

import dataclasses
import functools
import types
import typing
from typing import Any, Iterable, Union

from optnano import schema
from optnano.problem_plants import build_system, keep_built
from optnano.schema import Context, Sourcing

__all__ = ["revise_fields", "FIELD_SECTIONS"]

#: the top-level sections whose values :func:`revise_fields` re-checks field by field
#: (typed sections whose check has no side effect on another section)
FIELD_SECTIONS = frozenset({"plant", "identify", "export", "mpc", "stage", "seeds"})


def _dataclass_of(hint: Any) -> type | None:
    """The dataclass type a field holds (``X`` or ``X | None``), else None."""
    if typing.get_origin(hint) in (Union, types.UnionType):
        options = [o for o in typing.get_args(hint) if o is not type(None)]
        hint = options[0] if len(options) == 1 else None
    return hint if isinstance(hint, type) and dataclasses.is_dataclass(hint) else None


@functools.lru_cache(maxsize=None)
def _prefix(cls: type, parts: tuple[str, ...]) -> tuple[str, ...]:
    """The path (below the section) of the innermost typed sub-section holding ``parts``
    (resolved once per class and varied field)."""
    out: list[str] = []
    for part in parts[:-1]:
        hint = schema._hints(cls).get(part)
        sub = _dataclass_of(hint)
        if sub is None:
            break
        out.append(part)
        cls = sub
    return tuple(out)


def _prefixes(cls: type, paths: list[tuple[str, ...]]) -> list[tuple[str, ...]]:
    """The sub-sections to rebuild: one per varied field, those inside another dropped."""
    found = sorted({_prefix(cls, p) for p in paths}, key=len)
    kept: list[tuple[str, ...]] = []
    for p in found:
        if not any(p[:len(k)] == k for k in kept):
            kept.append(p)
    return kept


def _rebuild(section: Any, raw: dict[str, Any], node: Any, prefix: tuple[str, ...], path: str,
             ctx: Context) -> tuple[Any, dict[str, Any]]:
    """``section`` (and its checked values ``raw``) with the sub-section at ``prefix`` built
    again from the YAML ``node``; the enclosing levels rebuilt by ``replace``."""
    if not prefix:
        new = schema.build(type(section), node, path, ctx)
        return new, schema.given(new, node)
    name = prefix[0]
    child = getattr(section, name)
    if not (dataclasses.is_dataclass(child) and isinstance(node, dict) and name in node
            and isinstance(raw.get(name), dict)):
        raise LookupError(name)  # not the shape the base had: the whole section is re-read
    sub, sub_raw = _rebuild(child, raw[name], node[name], prefix[1:], f"{path}.{name}", ctx)
    revised = getattr(section, "revised", None)  # a section that re-checks only the change
    new = revised(**{name: sub}) if callable(revised) else dataclasses.replace(section, **{name: sub})
    return new, {**raw, name: sub_raw}


def revise_fields(problem: Any, doc: dict[str, Any], paths: Iterable[str]) -> Any:
    """``problem`` with the values at the dotted ``paths`` re-read from ``doc``, checked field
    by field; None when :func:`optnano.problem.revise_problem` must check it instead.

    Parameters
    ----------
    problem : Problem
        The base problem (checked at load).
    doc : dict
        The base file's mapping with the point's values written in
        (:func:`optnano.sweep.points.apply_point`).
    paths : iterable of str
        The varied values' dotted paths (``plant.x.m``, ``stage.hysteresis.alpha``).

    Returns
    -------
    Problem or None
        The problem :func:`~optnano.problem.revise_problem` gives for the same ``doc``, or
        None when a path is outside :data:`FIELD_SECTIONS` or any check refuses the point.
    """
    split = [tuple(p.split(".")) for p in paths]
    tops = {p[0] for p in split}
    if not split or not tops <= FIELD_SECTIONS:
        return None
    if any(t not in doc or problem.sections.get(t) is None for t in tops):
        return None
    ctx = Context(file=problem.path)
    sections, raw = dict(problem.sections), dict(problem.raw_sections)
    try:
        for top in sorted(tops):
            ctx.sourcing = Sourcing.NUMBERS if top == "plant" else Sourcing.NONE
            section, checked = sections[top], raw[top]
            for prefix in _prefixes(type(section), [p[1:] for p in split if p[0] == top]):
                section, checked = _rebuild(section, checked, doc[top], prefix, top, ctx)
            sections[top], raw[top] = section, checked
        built = build_system(raw["plant"], problem.path) if "plant" in tops else None
    except Exception:  # noqa: BLE001 - refused here: the whole sections say why, as at load
        return None
    out = dataclasses.replace(
        problem, provenance={**problem.provenance, **ctx.provenance},
        units={**problem.units, **ctx.units}, plant_spec=raw["plant"], identify=raw["identify"],
        export=raw["export"], sections=sections, raw_sections=raw)
    if built is not None:  # the plant built for the check serves the point's first use
        keep_built(out, built)
    return out

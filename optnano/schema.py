"""One schema for problem files: typed sections read from YAML, units converted, paths named.

A section is a frozen dataclass whose fields have plain type hints (``float``, ``int``, ``str``,
``bool``, an ``Enum``, ``list[...]``, ``X | None``, another such dataclass, or ``dict[str, Any]``
for a free mapping).  :func:`build` checks a mapping from a YAML file against it and returns
the instance:

- unknown keys are refused with the list of known ones; fields without a default are required;
- a string where a number belongs, a list where a mapping belongs, NaN or infinity are refused;
- a physical value may be written ``{value, unit, source}``: the value is converted from
  ``unit`` into the field's SI unit (:func:`quantity` declares it; else the field's name ending,
  :func:`optnano.units.si_unit_of_name`), an unknown unit is refused, and the source is kept;
- every message starts with the file and the field's path (``p.yaml: field tune.gm_db``).

A dataclass may check relations between its fields in ``__post_init__`` by raising
``ValueError`` or :class:`~optnano.errors.InputError`: the message is prefixed with the
section's path (with the field's path when the message starts with a field name:
``"ts_s must be > 0"`` becomes ``"p.yaml: field tune.ts_s must be > 0"``).  This is the one checker of problem files (:mod:`optnano.problem` uses it for
every section); sections defined in other modules are registered with
:func:`optnano.problem.register_section`.
"""

from __future__ import annotations

import dataclasses
import functools
import enum
import math
import types
import typing
from dataclasses import dataclass, field
from decimal import Decimal
from typing import Any, TypeVar, Union

from optnano.errors import InputError, ModelError
from optnano.units import si_unit_of_name, to_si_factor

__all__ = ["Context", "Sourcing", "build", "check_value", "free_mapping", "free_value", "given",
           "is_leaf", "quantity"]

T = TypeVar("T")

LEAF_KEYS = frozenset({"value", "unit", "source", "note"})


class Sourcing(str, enum.Enum):
    """Which plain (unsourced) values a section refuses."""

    ALL = "all"            # every leaf must be {value, unit, source} (facts)
    NUMBERS = "numbers"    # every number must (plant)
    NONE = "none"          # plain values are fine (pipeline sections)


@dataclass
class Context:
    """What a check collects and where it is.

    Attributes
    ----------
    file : str
        The file, first word of every message.
    provenance, units : dict
        Dotted path -> source, and -> unit of the loaded value (the SI unit when converted).
    sourcing : Sourcing
        Plain values refused in the current section.
    """

    file: str
    provenance: dict[str, str] = field(default_factory=dict)
    units: dict[str, str] = field(default_factory=dict)
    sourcing: Sourcing = Sourcing.NONE

    def where(self, path: str) -> str:
        """``"file: field path"``."""
        return f"{self.file}: field {path}" if path else self.file


def quantity(si: str | None, default: Any = dataclasses.MISSING, doc: str = "") -> Any:
    """A dataclass field holding a value in the SI unit ``si`` (None: no unit).

    Use as ``gm_db: float = quantity("dB", 6.0)``; a field whose name ends in a unit
    (``_hz``, ``_m``, ``_s``, ...) needs no declaration.
    """
    meta = {"si": si, "doc": doc}
    if default is dataclasses.MISSING:
        return field(metadata=meta)
    return field(default=default, metadata=meta)


def is_leaf(node: Any) -> bool:
    """True for a ``{value, unit, source}`` mapping."""
    return isinstance(node, dict) and "value" in node and set(node) <= LEAF_KEYS


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _has_number(v: Any) -> bool:
    return any(_has_number(x) for x in v) if isinstance(v, list) else _is_number(v)


def _unwrap(node: Any, path: str, si: str | None, ctx: Context) -> tuple[Any, float]:
    """The value of a leaf (or ``node`` itself) and the factor into the SI unit ``si``."""
    if not is_leaf(node):
        if isinstance(node, dict) and "value" in node:
            extra = sorted(set(node) - LEAF_KEYS)
            raise ModelError(f"{ctx.where(path)} has unknown keys {extra}; a sourced value "
                             f"takes only {sorted(LEAF_KEYS)}.")
        plain = not isinstance(node, (dict, list)) or (isinstance(node, list) and
                                                       not any(isinstance(x, dict) for x in node))
        if plain and (ctx.sourcing is Sourcing.ALL or
                      (ctx.sourcing is Sourcing.NUMBERS and _has_number(node))):
            raise ModelError(f"{ctx.where(path)} is a plain value ({node!r}); a physical value "
                             "must be written {value: ..., unit: ..., source: ...}.")
        return node, 1.0
    src, unit = node.get("source"), node.get("unit", "")
    if not isinstance(src, str) or not src.strip():
        raise ModelError(f"{ctx.where(path)} needs a non-empty source "
                         "(a seed section or equation, or 'assumed: <why>').")
    if not isinstance(unit, str):
        raise ModelError(f"{ctx.where(path)}.unit must be a string (received {unit!r}).")
    factor = 1.0
    if si is not None and _has_number(node["value"]):
        factor = to_si_factor(unit, si, ctx.where(path))
    ctx.provenance[path] = src.strip()
    ctx.units[path] = si if si is not None and factor != 1.0 else unit
    return node["value"], factor


def _number(value: Any, path: str, ctx: Context, factor: float) -> float:
    if not _is_number(value):
        raise ModelError(f"{ctx.where(path)} must be a number (received {value!r}).")
    if not math.isfinite(value):
        raise ModelError(f"{ctx.where(path)} must be finite (received {value!r}).")
    return _mul(value, factor)


def _mul(value: float, factor: float) -> float:
    """``value * factor`` in decimal, so that ``100 us`` is exactly ``1e-4`` s."""
    if factor == 1.0:
        return float(value)
    return float(Decimal(repr(float(value))) * Decimal(repr(factor)))


def _whole(value: Any, path: str, ctx: Context) -> int:
    if isinstance(value, float) and value.is_integer():
        return int(value)
    if not isinstance(value, int) or isinstance(value, bool):
        raise ModelError(f"{ctx.where(path)} must be a whole number (received {value!r}).")
    return value


def _describe(hint: Any) -> str:
    if hint is float:
        return "a number"
    if hint is int:
        return "a whole number"
    if hint is str:
        return "a string"
    if hint is bool:
        return "true or false"
    origin = typing.get_origin(hint)
    if origin is list:
        return f"a list of {_describe(typing.get_args(hint)[0]).removeprefix('a ')}s"
    if isinstance(hint, type) and issubclass(hint, enum.Enum):
        return "one of " + ", ".join(str(m.value) for m in hint)
    return "a mapping"


def check_value(value: Any, hint: Any, path: str, ctx: Context, si: str | None = None) -> Any:
    """``value`` (raw YAML) checked against the type ``hint``; leaves unwrapped, units converted."""
    leaf = is_leaf(value)
    value, factor = _unwrap(value, path, si, ctx)
    origin = typing.get_origin(hint)
    if origin in (Union, types.UnionType):
        options = typing.get_args(hint)
        if value is None and type(None) in options:
            return None
        errors = []
        for option in (o for o in options if o is not type(None)):
            try:
                return _scaled(value, option, path, ctx, factor, leaf)
            except ModelError as exc:
                errors.append(exc)
        if len(errors) == 1:
            raise errors[0]
        expected = " or ".join(_describe(o) for o in options if o is not type(None))
        raise ModelError(f"{ctx.where(path)} must be {expected} (received {value!r}).")
    return _scaled(value, hint, path, ctx, factor, leaf)


def _scaled(value: Any, hint: Any, path: str, ctx: Context, factor: float, leaf: bool) -> Any:
    """``value`` (unwrapped) as ``hint``, numbers multiplied by ``factor``.

    ``leaf``: ``value`` came out of a ``{value, unit, source}`` leaf (its items are plain).
    """
    origin = typing.get_origin(hint)
    if hint is float:
        return _number(value, path, ctx, factor)
    if hint is int:
        return _whole(value, path, ctx)
    if hint in (str, bool):
        if not isinstance(value, hint):
            raise ModelError(f"{ctx.where(path)} must be {_describe(hint)} (received {value!r}).")
        return value
    if hint is Any:
        return free_value(value, path, ctx)
    if isinstance(hint, type) and issubclass(hint, enum.Enum):
        try:
            return hint(str(value).lower()) if isinstance(value, str) else hint(value)
        except ValueError:
            raise ModelError(f"{ctx.where(path)} is {value!r}; expected {_describe(hint)}.") from None
    if origin is list:
        if not isinstance(value, list):
            raise ModelError(f"{ctx.where(path)} must be {_describe(hint)} (received {value!r}).")
        (item,) = typing.get_args(hint)
        return [_scaled(v, item, f"{path}[{i}]", ctx, factor, leaf) if leaf
                else check_value(v, item, f"{path}[{i}]", ctx) for i, v in enumerate(value)]
    if origin is dict:
        return free_mapping(value, path, ctx)
    if dataclasses.is_dataclass(hint) and isinstance(hint, type):
        return build(hint, value, path, ctx)
    raise TypeError(f"schema: unsupported type {hint!r} at {path}")  # a programming error


def free_value(node: Any, path: str, ctx: Context) -> Any:
    """Any YAML value: mappings and lists walked, leaves unwrapped with units by field name."""
    if isinstance(node, dict) and not is_leaf(node) and "value" not in node:
        return free_mapping(node, path, ctx)
    if isinstance(node, list) and any(isinstance(x, dict) for x in node):
        return [free_value(v, f"{path}[{i}]", ctx) for i, v in enumerate(node)]
    name = path.rsplit(".", 1)[-1].split("[", 1)[0]
    value, factor = _unwrap(node, path, si_unit_of_name(name), ctx)
    if isinstance(value, float) and not math.isfinite(value):
        raise ModelError(f"{ctx.where(path)}.value must be finite (received {value!r}).")
    return _times(value, factor) if factor != 1.0 else value


def _times(value: Any, factor: float) -> Any:
    if isinstance(value, list):
        return [_times(v, factor) for v in value]
    return _mul(value, factor) if _is_number(value) else value


def free_mapping(node: Any, path: str, ctx: Context) -> dict[str, Any]:
    """A mapping of any keys (``facts``, a trajectory entry), leaves unwrapped and converted."""
    if not isinstance(node, dict):
        raise ModelError(f"{ctx.where(path)} must be a mapping (received {type(node).__name__}).")
    return {str(k): free_value(v, f"{path}.{k}" if path else str(k), ctx) for k, v in node.items()}


@functools.lru_cache(maxsize=None)
def _hints(cls: type) -> dict[str, Any]:
    """The field types of a section class (evaluated once per class: a sweep checks a section
    thousands of times, and evaluating the annotations is most of a check's time)."""
    return typing.get_type_hints(cls)


@functools.lru_cache(maxsize=None)
def _fields(cls: type) -> dict[str, dataclasses.Field[Any]]:
    """A section class's fields by name (read once per class; do not change the result)."""
    return {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]


def build(cls: type[T], node: Any, path: str, ctx: Context) -> T:
    """An instance of the dataclass ``cls`` from the YAML mapping ``node`` at ``path``.

    Raises
    ------
    ModelError
        Unknown or missing keys, values of the wrong type or unit, or a relation between
        fields that ``cls.__post_init__`` refuses; the message names the file and field.
    """
    if not isinstance(node, dict):
        raise ModelError(f"{ctx.where(path)} must be a mapping (received {type(node).__name__}).")
    fields = _fields(cls)  # type: ignore[arg-type]  # a dataclass type: hashable
    unknown = sorted(str(k) for k in set(node) - set(fields))
    if unknown:
        raise ModelError(f"{ctx.where(path) if path else ctx.file}: unknown key(s) "
                         f"{', '.join(unknown)}; known keys: {', '.join(fields)}.")
    hints = _hints(cls)  # type: ignore[arg-type]  # a dataclass type: hashable
    values: dict[str, Any] = {}
    for name, f in fields.items():
        sub = f"{path}.{name}" if path else name
        if name not in node:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ModelError(f"{ctx.where(sub)} is missing (required).")
            continue
        si = f.metadata["si"] if "si" in f.metadata else si_unit_of_name(name)
        values[name] = check_value(node[name], hints[name], sub, ctx, si)
    try:
        return cls(**values)
    except (InputError, ValueError) as exc:
        msg = str(exc)
        first = msg.split(" ", 1)[0]
        name = first.strip("`")  # a parameter may be written `name` (see optnano_cli.flags)
        if name in fields:  # "name must be ...": the field's full path
            raise ModelError(f"{ctx.where(f'{path}.{name}' if path else name)}"
                             f"{msg[len(first):]}") from None
        raise ModelError(f"{ctx.where(path) if path else ctx.file}: {msg}") from None


def given(instance: Any, node: Any) -> Any:
    """The fields of ``instance`` that the YAML ``node`` gave, as plain values (enums by value).

    A plain-dictionary view of a checked section: checked and converted values, only the keys
    the file wrote (defaults stay with the dataclass).
    """
    if dataclasses.is_dataclass(instance) and not isinstance(instance, type):
        return {str(k): given(getattr(instance, str(k)), node[k]) for k in node}
    if isinstance(instance, enum.Enum):
        return instance.value
    if isinstance(instance, list):
        raw = node if isinstance(node, list) else [None] * len(instance)
        return [given(v, r) for v, r in zip(instance, raw)]
    return instance

"""Reading YAML strictly: duplicate keys refused, nesting bounded, YAML 1.2 floats as numbers."""

from __future__ import annotations

import re
from typing import Any

import yaml
from yaml.constructor import ConstructorError
from yaml.nodes import MappingNode, Node

from optnano.errors import ModelError

__all__ = ["MAX_DEPTH", "read_yaml"]

#: deepest nesting of mappings and lists a file may have (problem files need about 6)
MAX_DEPTH = 64


class _Loader(yaml.SafeLoader):
    """SafeLoader reading YAML 1.2 floats (``1e-3``), refusing duplicate keys and deep nesting."""

    _depth = 0

    def compose_node(self, parent: Node | None, index: Any) -> Node | None:
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                mark = self.peek_event().start_mark
                raise ConstructorError(None, None, f"nested more than {MAX_DEPTH} levels deep", mark)
            return super().compose_node(parent, index)  # type: ignore[no-any-return]
        finally:
            self._depth -= 1

    def construct_mapping(self, node: MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: set[Any] = set()
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":
                continue
            key = self.construct_object(key_node, deep=True)  # type: ignore[no-untyped-call]
            try:
                duplicate = key in seen
                seen.add(key)
            except TypeError:  # an unhashable key: SafeLoader reports it
                break
            if duplicate:
                raise ConstructorError("while reading a mapping", node.start_mark,
                                       f"duplicate key {key!r} (each key may appear once)",
                                       key_node.start_mark)
        return super().construct_mapping(node, deep=deep)


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?(?:[eE][-+]?[0-9]+)$
                   |^[-+]?(?:[0-9][0-9_]*)\.[0-9_]*$|^[-+]?\.[0-9_]+(?:[eE][-+]?[0-9]+)?$
                   |^[-+]?\.(?:inf|Inf|INF)$|^\.(?:nan|NaN|NAN)$""", re.VERBOSE),
    list("-+0123456789."),
)


def read_yaml(text: str, source: str) -> Any:
    """The document in ``text``; ``source`` names the file in messages.

    Raises
    ------
    ModelError
        Not YAML, a duplicate key, or nesting deeper than :data:`MAX_DEPTH` (with the line).
    """
    try:
        return yaml.load(text, Loader=_Loader)  # noqa: S506 (a SafeLoader subclass)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise ModelError(f"{source}: not valid YAML{where} "
                         f"({getattr(exc, 'problem', None) or exc}).") from None
    except RecursionError:
        raise ModelError(f"{source}: nested too deeply (at most {MAX_DEPTH} levels).") from None

"""The one check behind every settings section's ``from_dict``: unknown keys refused with the
list of known ones, values converted field by field with the field's path in the message."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from typing import Any

from optnano.errors import InputError

__all__ = ["refuse_unknown_keys", "convert_values"]


def refuse_unknown_keys(values: Mapping[str, Any], known: Iterable[str], where: str) -> None:
    """Raise InputError naming the unknown keys of ``values`` and listing the ``known`` ones.

    Parameters
    ----------
    values : mapping
        The section as read (field name -> value).
    known : iterable of str
        The field names the section has, in order.
    where : str
        The section's name or path, for the message.
    """
    known = list(known)
    unknown = sorted(set(values) - set(known))
    if unknown:
        raise InputError(f"{where}: unknown setting(s) {', '.join(map(str, unknown))}; known "
                         f"settings: {', '.join(known)}.")


def convert_values(values: Mapping[str, Any], convert: Callable[[str, Any], Any],
                   where: str, bare: Callable[[str, Exception], str]) -> dict[str, Any]:
    """``{key: convert(key, value)}`` for every value given (None means not given).

    Parameters
    ----------
    values : mapping
        Field name -> value as read.
    convert : callable
        ``convert(key, value)``, raising TypeError or ValueError for a value of the wrong kind.
    where : str
        The section's name or path; the message names ``where.key``.
    bare : callable
        The message when ``where`` is empty (command-line options name themselves).

    Raises
    ------
    InputError
        A value ``convert`` refused, with its field's path.
    """
    out: dict[str, Any] = {}
    for key, value in values.items():
        if value is None:
            continue
        try:
            out[key] = convert(key, value)
        except (TypeError, ValueError) as exc:
            raise InputError(f"{where}.{key}: {exc}" if where else bare(key, exc)) from None
    return out

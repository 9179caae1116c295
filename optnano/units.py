"""Units of physical values in problem files: the SI unit of a field and conversion into it.

A problem file writes a physical value as ``{value: 0.35, unit: kHz, source: ...}``.  The field
it fills has one SI unit (declared by the schema, or read from the field's name: ``fn_hz`` is
in Hz, ``stroke_m`` in m, ``vmax`` in m/s).  :func:`to_si_factor` gives the factor that turns a
value written in ``unit`` into that SI unit, and refuses a unit it does not know for the field
(``{value: 3, unit: furlong}`` for a length) instead of using the number as it stands.

Only multiplicative units are listed; every spelling is case-sensitive (``mHz`` is not ``MHz``)
and ``µ``/``μ`` may be written ``u``.
"""

from __future__ import annotations

import functools
import math
import re
from typing import Any, Callable

from optnano.errors import ModelError

__all__ = ["SI_UNITS", "si_unit_of_name", "to_si_factor", "normalise_unit", "value_text"]

_PREFIX = {"p": 1e-12, "n": 1e-9, "u": 1e-6, "m": 1e-3, "c": 1e-2, "": 1.0, "k": 1e3,
           "M": 1e6, "G": 1e9}


def _prefixed(base: str, prefixes: str, scale: float = 1.0) -> dict[str, float]:
    """``{prefix + base: factor}`` for the given prefixes ("" is the base unit itself)."""
    keys = [""] + list(prefixes)
    return {f"{p}{base}": _PREFIX[p] * scale for p in keys}


#: SI unit of a field -> accepted spellings of the written unit -> factor into the SI unit
SI_UNITS: dict[str, dict[str, float]] = {
    "m": _prefixed("m", "pnumck"),
    "s": {**_prefixed("s", "pnum"), "min": 60.0},
    "Hz": {**_prefixed("Hz", "mkMG"), "rad/s": 1.0 / (2.0 * math.pi), "rpm": 1.0 / 60.0},
    "rad/s": {"rad/s": 1.0, **{k: 2.0 * math.pi * v for k, v in _prefixed("Hz", "mkM").items()}},
    "deg": {"deg": 1.0, "°": 1.0, "rad": 180.0 / math.pi, "mrad": 0.18 / math.pi,
            "urad": 1.8e-4 / math.pi},
    "rad": {"rad": 1.0, "mrad": 1e-3, "urad": 1e-6, "deg": math.pi / 180.0},
    "dB": {"dB": 1.0},
    "kg": {"kg": 1.0, "g": 1e-3, "mg": 1e-6},
    "N": _prefixed("N", "umk"),
    "Pa": _prefixed("Pa", "kMG"),
    "V": _prefixed("V", "umk"),
    "A": _prefixed("A", "um"),
    "m/s": {f"{k}/s": v for k, v in _prefixed("m", "numc").items()},
    "m/s^2": {f"{k}/s^2": v for k, v in _prefixed("m", "numc").items()},
    "m/s^3": {f"{k}/s^3": v for k, v in _prefixed("m", "numc").items()},
    "m/V": {f"{k}/V": v for k, v in _prefixed("m", "num").items()},
    "m/A": {f"{k}/A": v for k, v in _prefixed("m", "num").items()},
    "N/A": {"N/A": 1.0, "mN/A": 1e-3},
    "N/m": {"N/m": 1.0, "N/mm": 1e3, "N/um": 1e6, "kN/m": 1e3, "MN/m": 1e6},
    "N*s/m": {"N*s/m": 1.0, "Ns/m": 1.0, "kg/s": 1.0, "N*s/mm": 1e3},
    "kg/m^3": {"kg/m^3": 1.0, "g/cm^3": 1e3},
    "1": {"1": 1.0, "": 1.0, "%": 1e-2, "ppm": 1e-6},
}

# field-name endings -> SI unit, longest first (a name ends in "_" + suffix)
_SUFFIXES: tuple[tuple[str, str], ...] = (
    ("m_per_v", "m/V"), ("m_per_a", "m/A"), ("n_per_a", "N/A"), ("n_per_m", "N/m"),
    ("m_per_s", "m/s"), ("kg_m3", "kg/m^3"), ("rad_s", "rad/s"), ("hz", "Hz"), ("deg", "deg"),
    ("rad", "rad"), ("db", "dB"), ("pa", "Pa"), ("kg", "kg"), ("m", "m"), ("s", "s"),
    ("n", "N"), ("v", "V"),
)
_NAMED = {"vmax": "m/s", "amax": "m/s^2", "jmax": "m/s^3"}


@functools.lru_cache(maxsize=4096)
def si_unit_of_name(name: str) -> str | None:
    """The SI unit a field named ``name`` holds, from its ending (``x_max_m`` -> ``"m"``).

    Returns None for names that carry no unit (``gain``, ``zeros``, ``m`` alone).
    """
    key = name.lower()
    if key in _NAMED:
        return _NAMED[key]
    for suffix, unit in _SUFFIXES:
        if key.endswith("_" + suffix):
            return unit
    return None


@functools.lru_cache(maxsize=4096)
def normalise_unit(unit: str) -> str:
    """One spelling of ``unit``: micro as ``u``, no spaces, powers as ``^`` (``m/s2`` -> ``m/s^2``)."""
    u = unit.strip().replace("µ", "u").replace("μ", "u").replace("**", "^").replace(" ", "")
    u = u.replace("·", "*")
    return re.sub(r"(?<=[A-Za-z])([23])$", r"^\1", u)


def to_si_factor(unit: str, si: str, where: str) -> float:
    """The factor turning a value written in ``unit`` into the SI unit ``si``.

    Parameters
    ----------
    unit : str
        The unit as written in the file (``"kHz"``, ``"um"``, ``"deg"``).
    si : str
        The field's SI unit, a key of :data:`SI_UNITS`.
    where : str
        The file and field, for the message.

    Raises
    ------
    ModelError
        ``unit`` is not a known spelling of a unit of the same kind as ``si``.
    """
    table = SI_UNITS.get(si, {si: 1.0})
    written = normalise_unit(unit)
    if written in table:
        return table[written]
    if written == normalise_unit(si):
        return 1.0
    known = ", ".join(k if k else '""' for k in table)
    raise ModelError(f"{where}.unit is {unit!r}, which is not a unit of this field (SI unit "
                     f"{si}); known units: {known}.")


def value_text(v: Any, unit: str, number: Callable[[float], str], *,
               ratio: Callable[[float], str] | None = None,
               other: Callable[[float], str] | None = None, micro: str = "um",
               times: str = "x", missing: str = "-") -> str:
    """A value in words in its display unit: lengths (``m``) in nm below 1 um, else in um;
    fractions (``1``) in %; ratios (``x``) with a times sign; any other unit after the number.

    Parameters
    ----------
    v : float or None
        The value, in ``unit`` (SI: m for lengths); anything not a number is ``missing``.
    unit : str
        ``m``, ``1``, ``x`` or the unit to write after the number.
    number : callable
        Formats the number of a length or a fraction (``lambda x: f"{x:.4g}"``).
    ratio, other : callable, optional
        Format a ratio's number and another unit's (default: ``number``).
    micro, times, missing : str
        The micrometre's symbol (``um`` or ``µm``), the times sign, the text of no value.
    """
    if not isinstance(v, (int, float)):
        return missing
    if unit == "m":
        return f"{number(v * 1e9)} nm" if abs(v) < 1e-6 else f"{number(v * 1e6)} {micro}"
    if unit == "1":
        return f"{number(100 * v)} %"
    if unit == "x":
        return f"{(ratio or number)(v)}{times}"
    return f"{(other or number)(v)} {unit}"

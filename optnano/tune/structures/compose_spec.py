"""A composition of loop-shaping blocks as data: parsed from ``--structure`` or a block list.

Text form (``--structure``): blocks joined by ``+``, each ``TYPE[:N][@HZ][[NAME=V,NAME=LO..HI]]``:
``:N`` repeats the block, ``@HZ`` fixes its frequency (integrator, low-pass, notch and peak),
``[NAME=V]`` fixes a parameter, ``[NAME=LO..HI]`` bounds it, ``[fp_hz=free]`` unties a notch's
or peak's pole frequency from its zero frequency (tied by default: a symmetric filter).
Frequencies in Hz, damping ratios as they are.  Example:
``lead-lag+notch:2+lowpass+peak@3.46[zeta_p=0.002..1]``.

Block-list form (JSON, the gains document's ``blocks``): a list of objects
``{"type": "peak", "fz_hz": 3.46, "zeta_z": 0.5, "fp_hz": 3.46, "zeta_p": 0.01,
"fixed": ["fz_hz", "fp_hz"], "bounds": {"zeta_p": [0.002, 1]}}``, one ``{"type": "gain",
"k": ...}`` for the overall gain.  Values given are the starting point of a tuning (or the
controller checked); names listed in ``fixed`` stay as given.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field, replace
from enum import Enum
from typing import Any, Mapping, Sequence

import numpy as np

from optnano.errors import InputError
from optnano.tune.structures.blocks import BLOCK_PARAMS, BlockType, ParamKind

__all__ = ["ParamState", "ParamSpec", "BlockSpec", "parse_composition", "parse_block_list",
           "is_composition", "MAX_REPEAT"]

#: the most repeats of one block (``notch:N``)
MAX_REPEAT = 8
_TOKEN = re.compile(r"^(?P<type>[a-z0-9-]+?)(?::(?P<n>\d+))?(?:@(?P<hz>[^\[\]]+))?"
                    r"(?:\[(?P<opts>[^\[\]]*)\])?$")


class ParamState(str, Enum):
    """Whether the tuner moves a parameter."""

    FREE = "free"
    FIXED = "fixed"
    TIED = "tied"  # equal to the block's zero frequency (a notch's or peak's fp_hz)


@dataclass(frozen=True)
class ParamSpec:
    """One block parameter: its state, value (fixed, or the start), and bounds (Hz or ratio).

    ``lo``/``hi`` None: the tuner's default bounds for the parameter's kind.
    """

    name: str
    kind: ParamKind
    state: ParamState = ParamState.FREE
    value: float | None = None
    lo: float | None = None
    hi: float | None = None


@dataclass(frozen=True)
class BlockSpec:
    """One block: its type, label (``notch2``) and parameters."""

    type: BlockType
    label: str
    params: tuple[ParamSpec, ...] = field(default_factory=tuple)

    def param(self, name: str) -> ParamSpec:
        for p in self.params:
            if p.name == name:
                return p
        raise InputError(f"block {self.label}: no parameter {name!r} (it has "
                         f"{', '.join(p.name for p in self.params)}).")

    def with_param(self, new: ParamSpec) -> "BlockSpec":
        return replace(self, params=tuple(new if p.name == new.name else p for p in self.params))


def is_composition(text: str) -> bool:
    """Whether ``--structure`` text names a composition (not one of the fixed structures)."""
    first = text.split("+")[0].split(":")[0].split("@")[0].split("[")[0]
    return text not in ("lag-lead", "pid", "lag-lead+notch", "smc") and first in {
        b.value for b in BlockType}


def _number(text: str, what: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise InputError(f"{what}: expected a number (received {text!r}).") from None
    if not np.isfinite(v) or v <= 0:
        raise InputError(f"{what}: expected a positive finite number (received {text!r}).")
    return v


def _new_block(kind: BlockType, label: str) -> BlockSpec:
    params = [ParamSpec(n, k) for n, k in BLOCK_PARAMS[kind]]
    if kind in (BlockType.NOTCH, BlockType.PEAK):
        params[2] = replace(params[2], state=ParamState.TIED)
    return BlockSpec(kind, label, tuple(params))


def _fix_frequency(b: BlockSpec, hz: float, token: str) -> BlockSpec:
    names = {BlockType.INTEGRATOR: ("f_hz",), BlockType.LOWPASS: ("fp_hz",),
             BlockType.LOWPASS2: ("fp_hz",), BlockType.NOTCH: ("fz_hz", "fp_hz"),
             BlockType.PEAK: ("fz_hz", "fp_hz")}.get(b.type)
    if names is None:
        raise InputError(f"--structure {token!r}: @HZ fixes the frequency of an integrator, "
                         f"low-pass, notch or peak; a {b.type.value} has two corners "
                         "(fix one with [fz_hz=HZ] or [fp_hz=HZ]).")
    for n in names:
        b = b.with_param(replace(b.param(n), state=ParamState.FIXED, value=hz))
    return b


def _apply_option(b: BlockSpec, opt: str, token: str) -> BlockSpec:
    name, sep, val = (s.strip() for s in opt.partition("="))
    if not sep:
        raise InputError(f"--structure {token!r}: expected NAME=VALUE or NAME=LO..HI in "
                         f"[...] (received {opt!r}).")
    p = b.param(name)
    what = f"--structure {token!r} {name}"
    if p.kind is ParamKind.GAIN:
        raise InputError(f"{what}: the gain is what the tuner sets; fix a block's shape instead.")
    if val == "free":
        return b.with_param(replace(p, state=ParamState.FREE))
    if ".." in val:
        lo_s, hi_s = val.split("..", 1)
        lo, hi = _number(lo_s, what), _number(hi_s, what)
        if not lo < hi:
            raise InputError(f"{what}: the lower bound {lo:g} must be below the upper {hi:g}.")
        state = ParamState.FREE if p.state is ParamState.TIED else p.state
        return b.with_param(replace(p, lo=lo, hi=hi, state=state))
    return b.with_param(replace(p, state=ParamState.FIXED, value=_number(val, what)))


def parse_composition(text: str) -> list[BlockSpec]:
    """The blocks of a ``--structure`` composition (InputError naming the bad token)."""
    blocks: list[BlockSpec] = []
    counts: dict[BlockType, int] = {}
    for token in (t.strip() for t in str(text).split("+")):
        m = _TOKEN.match(token)
        if not token or m is None:
            raise InputError(f"--structure {text!r}: cannot read block {token!r}; expected "
                             "TYPE[:N][@HZ][[NAME=V,...]] joined by '+'.")
        kind = BlockType.parse(m.group("type"))
        n = int(m.group("n") or 1)
        if not 1 <= n <= MAX_REPEAT:
            raise InputError(f"--structure {token!r}: repeat count must be 1..{MAX_REPEAT} "
                             f"(received {n}).")
        for _ in range(n):
            counts[kind] = counts.get(kind, 0) + 1
            b = _new_block(kind, f"{kind.value}{counts[kind]}")
            if m.group("hz") is not None:
                b = _fix_frequency(b, _number(m.group("hz"), f"--structure {token!r} @HZ"), token)
            for opt in (m.group("opts") or "").split(","):
                if opt.strip():
                    b = _apply_option(b, opt.strip(), token)
            blocks.append(b)
    return _checked(blocks, str(text))


def _checked(blocks: list[BlockSpec], where: str) -> list[BlockSpec]:
    gains = [b for b in blocks if b.type is BlockType.GAIN]
    if len(gains) > 1:
        raise InputError(f"{where}: at most one gain block (received {len(gains)}).")
    if not gains:
        blocks = [_new_block(BlockType.GAIN, "gain1")] + blocks
    else:
        blocks = gains + [b for b in blocks if b.type is not BlockType.GAIN]
    if len(blocks) == 1:
        raise InputError(f"{where}: a composition needs a block besides the gain.")
    return blocks


def _block_from_dict(d: Any, i: int, where: str, counts: dict[BlockType, int]) -> BlockSpec:
    w = f"{where}: blocks[{i}]"
    if not isinstance(d, Mapping) or "type" not in d:
        raise InputError(f"{w}: expected an object with a \"type\" (received {d!r}).")
    try:
        kind = BlockType.parse(str(d["type"]))
    except InputError as exc:
        raise InputError(f"{w}: {exc}") from None
    counts[kind] = counts.get(kind, 0) + 1
    b = _new_block(kind, f"{kind.value}{counts[kind]}")
    names = [n for n, _ in BLOCK_PARAMS[kind]]
    known = set(names) | {"type", "fixed", "bounds", "label"}
    unknown = sorted(set(d) - known)
    if unknown:
        raise InputError(f"{w} ({kind.value}): unknown field(s) {', '.join(unknown)}; "
                         f"known: {', '.join(sorted(known))}.")
    fixed = d.get("fixed", [])
    bounds = d.get("bounds", {})
    if not isinstance(fixed, list) or not isinstance(bounds, Mapping):
        raise InputError(f"{w}: \"fixed\" must be a list of names and \"bounds\" an object.")
    for n in names:
        p = b.param(n)
        if n in d:
            v = d[n]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v) or v <= 0:
                raise InputError(f"{w} ({kind.value}) {n}: expected a positive number "
                                 f"(received {v!r}).")
            p = replace(p, value=float(v))
        if n in fixed:
            if p.value is None:
                raise InputError(f"{w} ({kind.value}): {n} is listed as fixed but has no value.")
            p = replace(p, state=ParamState.FIXED)
        if n in bounds:
            pair = bounds[n]
            if not isinstance(pair, Sequence) or isinstance(pair, str) or len(pair) != 2:
                raise InputError(f"{w} ({kind.value}) bounds.{n}: expected [low, high] "
                                 f"(received {pair!r}).")
            lo, hi = (_number(str(x), f"{w} bounds.{n}") for x in pair)
            if not lo < hi:
                raise InputError(f"{w} ({kind.value}) bounds.{n}: the lower bound {lo:g} must "
                                 f"be below the upper {hi:g}.")
            if p.value is not None and not lo <= p.value <= hi:
                raise InputError(f"{w} ({kind.value}) {n}: the value {p.value:g} is outside its "
                                 f"own bounds [{lo:g}, {hi:g}].")
            p = replace(p, lo=lo, hi=hi)
        b = b.with_param(p)
    if kind in (BlockType.NOTCH, BlockType.PEAK):
        fz, fp = b.param("fz_hz"), b.param("fp_hz")
        untied = (fp.value is not None and fz.value is not None and fp.value != fz.value) or \
            "fp_hz" in fixed or "fp_hz" in bounds
        if untied and fp.state is ParamState.TIED:
            b = b.with_param(replace(fp, state=ParamState.FREE))
    for n in fixed:
        if n not in names:
            raise InputError(f"{w} ({kind.value}): fixed names unknown parameter {n!r}.")
    return b


def parse_block_list(doc: Any, where: str) -> list[BlockSpec]:
    """Blocks from a JSON block list (a list, or an object with ``blocks``)."""
    items = doc.get("blocks") if isinstance(doc, Mapping) else doc
    if not isinstance(items, Sequence) or isinstance(items, str) or not items:
        raise InputError(f"{where}: expected a non-empty list of blocks (or an object with "
                         "\"blocks\").")
    counts: dict[BlockType, int] = {}
    return _checked([_block_from_dict(d, i, where, counts) for i, d in enumerate(items)], where)

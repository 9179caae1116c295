"""The points of a sweep: draws and grids of the varied parameters, their ids, and the problem
at each point (the base file with the point's values written in, checked as at load).

A point's parameters are the values written into the problem file at their dotted paths, in
the unit that path's leaf is written in (or the ``unit`` of its ``vary`` entry).  Its id is a
hash of the base problem's file and of those values, so that the same point of the same base
has the same id in every sweep, on every machine.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from dataclasses import dataclass
from typing import Any, Iterator

import numpy as np

from optnano.errors import InputError, ModelError
from optnano.schema import is_leaf
from optnano.sweep.spec import Distribution, VarySpec

__all__ = ["Point", "make_points", "point_id", "apply_point", "converted_base", "base_hash", "SOURCE"]

#: the ``source`` of every value a sweep writes into a problem
SOURCE = "optnano sweep: the point's value"

_MBK = ("m", "b", "k")
_RESONANCE = ("first_resonance_hz", "damping_ratio", "static_gain_m_per_v")


@dataclass(frozen=True)
class Point:
    """One point: ``index`` (its place in the sweep) and ``params`` (column -> value)."""

    index: int
    params: dict[str, float]
    id: str


def base_hash(doc: Any) -> str:
    """The hash of a base problem's mapping (its content, not its file name)."""
    return hashlib.sha256(json.dumps(doc, sort_keys=True, default=str).encode()).hexdigest()


def point_id(base: str, params: dict[str, float]) -> str:
    """The id of a point: the base problem's hash and the parameters' exact values (repr)."""
    text = base + "|" + "|".join(f"{k}={float(v)!r}" for k, v in sorted(params.items()))
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def _stream(seed: int, name: str) -> np.random.Generator:
    """One random stream per parameter (so that more points keep the earlier ones)."""
    tag = int.from_bytes(hashlib.sha256(name.encode()).digest()[:8], "little")
    return np.random.default_rng([int(seed), tag])


def _model_draws(path: str, spec: VarySpec, count: int, seed: int,
                 where: str) -> dict[str, np.ndarray]:
    """m, b, k of ``path`` drawn from the fit's normal law (a model document's stderr or
    covariance)."""
    from pathlib import Path

    from optnano.jsonable import read_json

    file = Path(where).parent / str(spec.from_model_covariance)
    doc = read_json(file, "a model document")
    if not isinstance(doc, dict) or doc.get("kind") != "mbk":
        raise InputError(f"{file}: from_model_covariance needs a model document of kind mbk "
                         f"(received kind {doc.get('kind') if isinstance(doc, dict) else None!r}).")
    params, se = doc.get("parameters", {}), doc.get("stderr", {})
    try:
        mean = np.array([float(params[n]) for n in _MBK])
    except (KeyError, TypeError, ValueError):
        raise InputError(f"{file}: parameters must hold numbers m, b, k.") from None
    cov = doc.get("covariance")
    if isinstance(cov, list):
        C = np.asarray(cov, dtype=float)
    else:
        try:
            C = np.diag([float(se[n]) ** 2 for n in _MBK])
        except (KeyError, TypeError, ValueError):
            raise InputError(f"{file}: stderr must hold numbers m, b, k (the fit's standard "
                             "errors), or the document a 3 x 3 covariance.") from None
    if C.shape != (3, 3) or not np.all(np.isfinite(C)):
        raise InputError(f"{file}: the covariance must be a finite 3 x 3 matrix (m, b, k).")
    draws = _stream(seed, path).multivariate_normal(mean, C, size=count, method="cholesky")
    return {f"{path}.{n}": draws[:, i] for i, n in enumerate(_MBK)}


def _values(path: str, spec: VarySpec, count: int, seed: int, where: str) -> dict[str, np.ndarray]:
    kind = spec.kind
    if kind is Distribution.GRID:
        lo, hi = spec.grid  # type: ignore[misc]
        return {path: np.linspace(lo, hi, int(spec.points))}  # type: ignore[arg-type]
    if kind is Distribution.LIST:
        return {path: np.array([float(v) for v in spec.list])}  # type: ignore[union-attr]
    if kind is Distribution.UNIFORM:
        lo, hi = spec.uniform  # type: ignore[misc]
        return {path: _stream(seed, path).uniform(lo, hi, size=count)}
    if kind is Distribution.NORMAL:
        mu, sd = spec.normal  # type: ignore[misc]
        return {path: _stream(seed, path).normal(mu, sd, size=count)}
    return _model_draws(path, spec, count, seed, where)


def make_points(vary: dict[str, VarySpec], count: int | None, seed: int, base: str,
                where: str) -> list[Point]:
    """Every point: the product of the grids and lists, times ``count`` draws of the random
    parameters (the draws differ from point to point, grids included)."""
    for path, spec in vary.items():
        if spec.kind is Distribution.LIST and not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) for v in spec.list):  # type: ignore[union-attr]
            raise ModelError(f"{where}: field vary.{path}.list must hold numbers.")
    grids = [_values(p, s, 0, seed, where) for p, s in vary.items() if not s.is_random]
    combos = list(itertools.product(*[list(zip(*[[(k, float(x)) for x in v]
                                                 for k, v in g.items()])) for g in grids]))
    n_draw = count or 1
    total = len(combos) * n_draw
    drawn: dict[str, np.ndarray] = {}
    for p, s in vary.items():
        if s.is_random:
            drawn.update(_values(p, s, total, seed, where))
    points = []
    for i in range(total):
        params: dict[str, float] = {}
        for group in combos[i // n_draw]:
            params.update(dict(group))
        params.update({k: float(v[i]) for k, v in drawn.items()})
        points.append(Point(i, params, point_id(base, params)))
    return points


# -- the problem at a point -----------------------------------------------------------------

def _as_mbk(axis: dict[str, Any], where: str, path: str) -> dict[str, Any]:
    """An axis written by its resonance (first_resonance_hz, damping_ratio, static gain) as the
    same m, b, k (eq. 8), so that m, b or k can vary."""
    from optnano.plants.mbk import mbk_from_resonance

    vals = []
    for name in _RESONANCE:
        node: Any = axis.get(name)
        v = node["value"] if is_leaf(node) else node
        if not isinstance(v, (int, float)):
            raise ModelError(f"{where}: field {path}.{name} must be a number to derive m, b, k.")
        vals.append(float(v))
    written = [str(axis[n].get("unit", "")) if is_leaf(axis[n]) else "" for n in _RESONANCE]
    if written[0] not in ("Hz", "") or written[2] not in ("m/V", ""):
        raise ModelError(f"{where}: field {path}: m, b, k are derived from first_resonance_hz in "
                         f"Hz and static_gain_m_per_v in m/V (received {written[0]!r}, "
                         f"{written[2]!r}).")
    plant = mbk_from_resonance(*vals)
    src = "optnano sweep: derived from first_resonance_hz, damping_ratio, static_gain_m_per_v (eq. 8)"
    out = {k: v for k, v in axis.items() if k not in _RESONANCE}
    units = {"m": "kg", "b": "N*s/m", "k": "N/m"}  # the plant section's units of m, b, k
    out.update({n: {"value": float(getattr(plant, n)), "unit": units[n], "source": src}
                for n in _MBK})
    return out


def _child(node: Any, part: str, where: str, path: str) -> Any:
    if is_leaf(node):
        node = node["value"]
    if isinstance(node, list):
        try:
            return node[int(part)]
        except (ValueError, IndexError):
            raise ModelError(f"{where}: vary {path}: {part!r} is not an index of a list of "
                             f"{len(node)}.") from None
    if isinstance(node, dict) and part in node:
        return node[part]
    known = ", ".join(map(str, node)) if isinstance(node, dict) else type(node).__name__
    raise ModelError(f"{where}: vary {path}: the base problem has no {part!r} there (it has "
                     f"{known}).")


def _parent(doc: dict[str, Any], parts: list[str], where: str, path: str) -> Any:
    """The container of the last part (mapping, list, or a leaf's list value), converting a
    resonance-written axis to m, b, k on the way when m, b or k is asked for."""
    node: Any = doc
    for i, part in enumerate(parts[:-1]):
        nxt = _child(node, part, where, path)
        last = parts[i + 1]
        if (isinstance(nxt, dict) and last in _MBK and last not in nxt
                and "first_resonance_hz" in nxt):
            nxt = _as_mbk(nxt, where, ".".join(parts[:i + 1]))
            container = node["value"] if is_leaf(node) else node
            container[int(part) if isinstance(container, list) else part] = nxt
        node = nxt
    return node


def _write(doc: dict[str, Any], path: str, value: float, spec: VarySpec | None,
           where: str) -> float:
    """Write ``value`` at ``path`` (relative: times the base value); returns what was written."""
    parts = path.split(".")
    node = _parent(doc, parts, where, path)
    leaf_list = is_leaf(node)
    container = node["value"] if leaf_list else node
    key: Any = parts[-1]
    if isinstance(container, list):
        try:
            key = int(key)
            old = container[key]
        except (ValueError, IndexError):
            raise ModelError(f"{where}: vary {path}: {parts[-1]!r} is not an index of a list "
                             f"of {len(container)}.") from None
        if spec is not None and spec.unit and leaf_list and spec.unit != node.get("unit"):
            raise ModelError(f"{where}: vary {path}: unit {spec.unit!r} differs from the list's "
                             f"{node.get('unit')!r}; give the values in {node.get('unit')!r}.")
    elif isinstance(container, dict):
        if key not in container:
            raise ModelError(f"{where}: vary {path}: the base problem has no {key!r} there (it "
                             f"has {', '.join(map(str, container))}); a varied parameter must be "
                             "written in the base problem.")
        old = container[key]
    else:
        raise ModelError(f"{where}: vary {path}: the base problem has no mapping or list there.")
    base = old["value"] if is_leaf(old) else old
    relative = spec is not None and spec.relative
    if relative:
        if not isinstance(base, (int, float)) or isinstance(base, bool):
            raise ModelError(f"{where}: vary {path}: relative needs a number in the base problem "
                             f"(it has {base!r}).")
        value = value * float(base)
    if not math.isfinite(value):
        raise ModelError(f"{where}: vary {path}: the value {value!r} is not finite.")
    unit = spec.unit if spec is not None else None
    if isinstance(container, list):
        container[key] = value
    elif is_leaf(old) or unit:
        leaf = {"value": value, "unit": unit if unit else (old.get("unit", "") if is_leaf(old) else ""),
                "source": SOURCE}
        container[key] = leaf
    else:
        container[key] = value
    return value


def _copy_path(doc: dict[str, Any], parts: list[str]) -> None:
    """Replace every container on the way to ``parts`` by a shallow copy of itself (a
    resonance-written axis is rewritten whole: its mapping is one of them)."""
    node: Any = doc
    for part in parts:
        key: Any = int(part) if isinstance(node, list) and part.isdigit() else part
        try:
            child = node[key]
        except (KeyError, IndexError, TypeError):
            return
        if isinstance(child, dict):
            child = dict(child)
            if is_leaf(child) and isinstance(child.get("value"), list):
                child["value"] = list(child["value"])
        elif isinstance(child, list):
            child = list(child)
        else:
            return
        node[key] = child
        node = child["value"] if is_leaf(child) and isinstance(child.get("value"), list) else child


def converted_base(doc: dict[str, Any], paths: list[str], where: str) -> dict[str, Any]:
    """The base mapping with every resonance-written axis that a varied ``m``, ``b`` or ``k``
    passes through rewritten as m, b, k (:func:`_as_mbk`), once for the whole sweep: what
    :func:`apply_point` would rewrite the same way at every point (the others stay shared).
    ``doc`` itself where a path does not resolve or the rewriting refuses (each point then
    says why, as before)."""
    split = [p.split(".") for p in paths]
    axes = {tuple(q[:-1]) for q in split if q[-1] in _MBK}
    if any(tuple(q[:-1]) in axes and q[-1] not in _MBK for q in split):
        return doc  # a resonance value varied beside m, b or k: rewritten per point, in order
    out = dict(doc)
    try:
        for p in paths:
            parts = p.split(".")
            _copy_path(out, parts)
            _parent(out, parts, where, p)
    except (ModelError, KeyError, IndexError, TypeError, ValueError):
        return doc
    return out


def apply_point(doc: dict[str, Any], params: dict[str, float], vary: dict[str, VarySpec],
                where: str) -> tuple[dict[str, Any], set[str]]:
    """The base mapping with the point's values written in (the touched top-level sections
    copied; the others shared with ``doc``), and the names of those sections."""
    tops = {p.split(".", 1)[0] for p in params}
    unknown = sorted(t for t in tops if t not in doc)
    if unknown:
        raise ModelError(f"{where}: vary {unknown[0]}...: the base problem has no section "
                         f"{unknown[0]!r} (it has {', '.join(doc)}).")
    out = dict(doc)
    for p in params:  # a copy of each container along the path (the rest stays shared)
        _copy_path(out, p.split("."))
    for p, v in params.items():
        spec = vary.get(p)
        if spec is None:  # one of a from_model_covariance group: SI values
            _write(out, p, v, None, where)
        else:
            _write(out, p, v, spec, where)
    return out, tops


def iter_batches(points: list[Point], size: int) -> Iterator[list[Point]]:
    """``points`` in consecutive batches of ``size``."""
    for i in range(0, len(points), size):
        yield points[i:i + size]

"""A composition of loop-shaping blocks as a controller structure: C(s) = k * prod C_block(s).

The decision variables are the gain ``k`` and every free block parameter (frequencies in rad/s
inside the tuner, Hz in documents; damping ratios), as logarithms like every structure.  Fixed
parameters are constants of the response; a notch's or peak's tied pole frequency follows its
zero frequency.  The global stage's shape grid is the product of each block's candidate
placements (the main shaping blocks first, within :data:`GRID_BUDGET` shapes; the others at
their neutral setting), and :meth:`Composition.expand` then moves one block at a time over
all its placements around the best shapes.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any, Sequence

import numpy as np

from optnano.errors import InputError
from optnano.linsys.controller import Controller
from optnano.plants import symbolic as sym
from optnano.tune.structures.base import (ControllerStructure, ParamVector, Structure,
                                          StructureContext, corner_values, freq_bounds)
from optnano.tune.structures.blocks import (BLOCK_PARAMS, DAMPING_BOUNDS, ORDER, BlockType,
                                            ParamKind, block_logpolar, block_zpk)
from optnano.tune.structures.compose_spec import BlockSpec, ParamState, parse_composition
from optnano.tune.structures.grouped import grouped_logmag, grouped_logpolar, grouped_polar

__all__ = ["Composition", "GRID_BUDGET", "PEAK_SHAPES", "TWO_PI"]

TWO_PI = 2.0 * np.pi
#: shapes of the first coarse grid at most (the lag-lead's own grid has 8281)
GRID_BUDGET = 6000
#: corner spacings (per decade) tried for the first grid, finest first
GRID_CORNERS_PER_DECADE = (2.0, 1.5, 1.25, 1.0)
#: blocks given their full placements in the first grid first (the others start neutral)
_PRIORITY = (BlockType.LEAD_LAG, BlockType.LEAD, BlockType.LAG, BlockType.INTEGRATOR,
             BlockType.NOTCH, BlockType.LOWPASS, BlockType.LOWPASS2, BlockType.PEAK)
#: (zeta_z, zeta_p) of a notch at a mode (narrow, wide, zero pair over a double pole), and
#: anywhere (shallow and wide: a roll-off)
NOTCH_AT_MODE = ((0.02, 0.3), (0.1, 0.7), (0.03, 1.0))
NOTCH_ANYWHERE = ((0.34, 0.62), (0.4, 0.95))
#: (zeta_z, zeta_p) of a peak filter: from off to high and narrow
PEAK_SHAPES = ((0.5, 0.5), (0.2, 0.02), (0.5, 0.02), (0.5, 0.005), (1.0, 0.01), (0.3, 0.003),
               (1.0, 0.002), (0.1, 0.002))
#: dampings of a second-order low-pass on the grid
LOWPASS2_DAMPING = (0.3, 0.7)


def _internal(kind: ParamKind, v: float) -> float:
    """A document value (Hz or ratio) in the tuner's units (rad/s or ratio)."""
    return v * TWO_PI if kind in (ParamKind.ZERO_HZ, ParamKind.POLE_HZ) else v


class Composition(ControllerStructure):
    """k times a product of loop-shaping blocks (:mod:`optnano.tune.structures.blocks`).

    Parameters
    ----------
    blocks : sequence of BlockSpec or str
        The blocks (the gain first), or ``--structure`` text.
    text : str, optional
        How the composition was written (the gains document's ``structure``).
    poles_beyond_nyquist : bool
        Allow pole frequencies above the Nyquist frequency of a digital loop (by default a
        pole's upper bound is the Nyquist frequency: a pole beyond it leaves the controller's
        high-frequency gain, and the command noise, high up to Nyquist).
    """

    structure = Structure.COMPOSITION
    #: the global stage moves one block at a time over its placements twice (two blocks
    #: placed well together are then found from a grid that held only one of them)
    expand_rounds = 2
    #: the best verified design is polished by a pattern search on verified figures (the
    #: NLP's smooth margin region is conservative where two margins bind together)
    verified_polish = True
    #: the global stage ends with a pattern search to convergence on the design grid's exact
    #: levels (:mod:`optnano.tune.grid_climb`), and the local NLP is left out: the climb
    #: reaches the independent global references (bench/tune_reference_compose.py) at a
    #: tenth of the NLP's CPU time
    grid_climb = True

    def __init__(self, blocks: "Sequence[BlockSpec] | str", text: str | None = None,
                 poles_beyond_nyquist: bool = False) -> None:
        if isinstance(blocks, str):
            text = blocks if text is None else text
            blocks = parse_composition(blocks)
        self.blocks = list(blocks)
        self.text = text or "+".join(b.type.value for b in self.blocks[1:])
        self.poles_beyond_nyquist = bool(poles_beyond_nyquist)
        if self.blocks[0].param("k").state is not ParamState.FREE:
            raise InputError(f"composition {self.text}: the gain must be free when tuning.")
        self._slots: list[list[tuple[str, Any]]] = []
        names: list[str] = []
        for b in self.blocks:
            slots: list[tuple[str, Any]] = []
            for p in b.params:
                if p.state is ParamState.FREE:
                    slots.append(("x", len(names)))
                    names.append(f"{b.label}.{p.name}")
                elif p.state is ParamState.FIXED:
                    assert p.value is not None
                    slots.append(("c", _internal(p.kind, p.value)))
                else:
                    slots.append(("tie", 0))  # the block's first parameter (its zero frequency)
            self._slots.append(slots)
        self._names = tuple(names)
        self.n_integrators = sum(b.type is BlockType.INTEGRATOR for b in self.blocks)

    # -- the response ---------------------------------------------------------------------------
    @property
    def names(self) -> tuple[str, ...]:
        return self._names

    @property
    def cache_key(self) -> tuple[Any, ...]:
        return (type(self).__name__, tuple(tuple(s) for s in self._slots),
                tuple(b.type.value for b in self.blocks))

    def _values(self, x: ParamVector, lx: ParamVector) -> list[tuple[list[Any], list[Any]]]:
        out = []
        for slots in self._slots:
            v: list[Any] = []
            lv: list[Any] = []
            for kind, ref in slots:
                if kind == "x":
                    v.append(x[ref])
                    lv.append(lx[ref])
                elif kind == "c":
                    v.append(ref)
                    lv.append(float(np.log(ref)))
                else:
                    v.append(v[ref])
                    lv.append(lv[ref])
            out.append((v, lv))
        return out

    def logpolar(self, w: Any, x: ParamVector, lx: ParamVector) -> tuple[Any, Any]:
        if not sym.is_symbolic(w, *x):  # NumPy: the factors multiplied in groups
            return grouped_logpolar([b.type for b in self.blocks], self._values(x, lx), w)
        lm: Any = 0.0
        ph: Any = 0.0
        for b, (v, lv) in zip(self.blocks, self._values(x, lx)):
            a, p = block_logpolar(b.type, w, v, lv)
            lm, ph = lm + a, ph + p
        return lm, ph

    def logmag(self, w: np.ndarray, x: ParamVector, lx: ParamVector) -> np.ndarray:
        """log |C(j w)| at unit gain parameters on NumPy arrays, equal to the bit to the
        magnitude :meth:`logpolar` gives (:func:`~optnano.tune.structures.grouped.grouped_logmag`;
        CasADi inputs: the block sums' magnitude)."""
        if sym.is_symbolic(w, *x):
            return self.logpolar(w, x, lx)[0]
        return grouped_logmag([b.type for b in self.blocks], self._values(x, lx), w)

    def polar(self, w: np.ndarray, x: ParamVector, lx: ParamVector
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return grouped_polar([b.type for b in self.blocks], self._values(x, lx), w)

    def controller(self, x: ParamVector) -> Controller:
        xs = [float(v) for v in x]
        zeros: list[complex] = []
        poles: list[complex] = []
        gain = 1.0
        for b, (v, _) in zip(self.blocks, self._values(xs, [0.0] * len(xs))):
            z, p, g = block_zpk(b.type, [float(u) for u in v])
            zeros += z
            poles += p
            gain *= g
        return Controller(np.array(zeros, dtype=complex), np.array(poles, dtype=complex), gain)

    def block_values(self, x: ParamVector) -> list[dict[str, float]]:
        """Each block's parameters in document units (Hz, ratios), in block order."""
        out = []
        for b, (v, _) in zip(self.blocks, self._values(list(x), [0.0] * len(x))):
            d = {}
            for (name, kind), val in zip(BLOCK_PARAMS[b.type], v):
                d[name] = float(val) / (TWO_PI if kind in (ParamKind.ZERO_HZ, ParamKind.POLE_HZ)
                                        else 1.0)
            out.append(d)
        return out

    def blocks_document(self, x: ParamVector) -> list[dict[str, Any]]:
        """The gains document's ``blocks``: type, label, parameters (Hz), fixed names, bounds
        given (readable again by :func:`~optnano.tune.structures.compose_spec.parse_block_list`)."""
        out = []
        for b, vals in zip(self.blocks, self.block_values(x)):
            d: dict[str, Any] = {"type": b.type.value, "label": b.label, **vals}
            fixed = [p.name for p in b.params if p.state is ParamState.FIXED]
            if fixed:
                d["fixed"] = fixed
            bounds = {p.name: [p.lo, p.hi] for p in b.params if p.lo is not None}
            if bounds:
                d["bounds"] = bounds
            out.append(d)
        return out

    def params_dict(self, x: ParamVector) -> dict[str, float]:
        out = {}
        for b, vals in zip(self.blocks, self.block_values(x)):
            for name, v in vals.items():
                out[f"{b.label}.{name}"] = v
        return out

    def x_from_values(self, values: Sequence[dict[str, float]]) -> np.ndarray:
        """The parameter vector of per-block document values (e.g. an imported block list)."""
        x = np.zeros(len(self._names))
        for b, slots, vals in zip(self.blocks, self._slots, values):
            for (name, kind), (s, ref) in zip(BLOCK_PARAMS[b.type], slots):
                if s == "x":
                    x[ref] = _internal(kind, float(vals[name]))
        return x

    def grid_points(self) -> np.ndarray:
        # +-30 % around each fixed notch/peak/low-pass frequency, geometric steps from 1e-4
        # (a peak of damping 1e-3 is resolved by the grid like a plant mode)
        u = np.geomspace(1e-4, 0.3, 24)
        out = []
        for b, slots in zip(self.blocks, self._slots):
            if b.type not in (BlockType.NOTCH, BlockType.PEAK, BlockType.LOWPASS2):
                continue
            for (_, kind), (s, ref) in zip(BLOCK_PARAMS[b.type], slots):
                if s == "c" and kind in (ParamKind.ZERO_HZ, ParamKind.POLE_HZ):
                    out += [ref * (1 - u), np.array([ref]), ref * (1 + u)]
        return np.unique(np.concatenate(out)) if out else np.zeros(0)

    # -- bounds and constraints -----------------------------------------------------------------
    def _param_log_bounds(self, b: BlockSpec, name: str, kind: ParamKind,
                          ctx: StructureContext) -> tuple[float, float]:
        p = b.param(name)
        _, fhi = freq_bounds(ctx)
        # down to the design grid's lowest frequency (the loop is checked from there; the
        # fixed structures keep twice that)
        flo = float(np.log(ctx.w_min_rad_s))
        if kind is ParamKind.POLE_HZ and ctx.ts_s and not self.poles_beyond_nyquist:
            fhi = float(np.log(ctx.w_max_rad_s))
        if kind is ParamKind.DAMPING:
            lo, hi = DAMPING_BOUNDS.get((b.type, name), (0.05, 1.0))
            flo, fhi = float(np.log(lo)), float(np.log(hi))
        if p.lo is not None and p.hi is not None:
            flo, fhi = np.log(_internal(kind, p.lo)), np.log(_internal(kind, p.hi))
        return float(flo), float(fhi)

    def given_bound(self, index: int) -> bool:
        for b, slots in zip(self.blocks, self._slots):
            for (name, _), (s, i) in zip(BLOCK_PARAMS[b.type], slots):
                if s == "x" and i == index:
                    p = b.param(name)
                    return p.lo is not None and p.hi is not None
        return False

    def log_bounds(self, ctx: StructureContext, ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = super().log_bounds(ctx, ref)
        for b, slots in zip(self.blocks, self._slots):
            for (name, kind), (s, i) in zip(BLOCK_PARAMS[b.type], slots):
                if s == "x" and kind is not ParamKind.GAIN:
                    lo[i], hi[i] = self._param_log_bounds(b, name, kind, ctx)
            order = ORDER.get(b.type)
            if order is None:
                continue
            (s1, r1), (s2, r2) = (slots[[n for n, _ in BLOCK_PARAMS[b.type]].index(n)]
                                  for n in order)
            if s1 == "x" and s2 == "c":  # small <= a fixed value
                hi[r1] = min(hi[r1], float(np.log(r2)))
            elif s1 == "c" and s2 == "x":
                lo[r2] = max(lo[r2], float(np.log(r1)))
        return lo, hi

    def linear_constraints(self) -> list[tuple[np.ndarray, float, float]]:
        rows = []
        n = len(self._names)
        for b, slots in zip(self.blocks, self._slots):
            order = ORDER.get(b.type)
            if order is None:
                continue
            (s1, r1), (s2, r2) = (slots[[nm for nm, _ in BLOCK_PARAMS[b.type]].index(nm)]
                                  for nm in order)
            if s1 == "x" and s2 == "x":
                a = np.zeros(n)
                a[r1], a[r2] = -1.0, 1.0
                rows.append((a, 0.0, np.inf))
        return rows

    # -- gain, integral gain, frequency scaling -------------------------------------------------
    def scale_gain(self, x: np.ndarray, factor: float) -> np.ndarray:
        y = np.array(x, dtype=float)
        y[0] *= factor
        return y

    def scale_frequency(self, x: np.ndarray, c: float) -> np.ndarray | None:
        # k prod C_b(s / c): the free frequencies times c; an integrator's (s/c + wi)/(s/c) keeps
        # its unit high-frequency gain and every other block its unit static gain
        if any(s == "c" and BLOCK_PARAMS[b.type][j][1] in (ParamKind.ZERO_HZ, ParamKind.POLE_HZ)
               for b, slots in zip(self.blocks, self._slots) for j, (s, _) in enumerate(slots)):
            return None  # a fixed frequency must stay where it was put
        y = np.array(x, dtype=float)
        for b, slots in zip(self.blocks, self._slots):
            for (_, kind), (s, i) in zip(BLOCK_PARAMS[b.type], slots):
                if s == "x" and kind in (ParamKind.ZERO_HZ, ParamKind.POLE_HZ):
                    y[i] *= c
        return y

    def log_integral_gain(self, lx: ParamVector) -> Any:
        ints = [i for i, b in enumerate(self.blocks) if b.type is BlockType.INTEGRATOR]
        if len(ints) != 1:
            raise InputError(f"composition {self.text} has {len(ints)} integrators; "
                             "max-integral-gain needs exactly one integrator block.")
        s, ref = self._slots[ints[0]][0]
        return lx[0] + (lx[ref] if s == "x" else float(np.log(ref)))

    # -- the global stage's shapes --------------------------------------------------------------
    def _block_rows(self, b: BlockSpec, ctx: StructureContext, c: np.ndarray) -> np.ndarray:
        """Candidate full parameter rows (tuner units) of block ``b``; the first is neutral."""
        modes = [float(m) for m in ctx.resonances_rad_s][:4]
        mid = float(np.sqrt(c[0] * c[-1]))
        top = float(np.exp(self._param_log_bounds(b, "fp_hz", ParamKind.POLE_HZ, ctx)[1])) \
            if b.type in (BlockType.LOWPASS, BlockType.LOWPASS2) else mid
        t = b.type
        if t is BlockType.INTEGRATOR:
            return np.array([[c[0]]] + [[v] for v in c])
        if t in (BlockType.LEAD, BlockType.LAG, BlockType.LEAD_LAG):
            rows = [[mid, mid]] + [[a, q] for a in c for q in c
                                   if t is BlockType.LEAD_LAG or (a <= q) == (t is BlockType.LEAD)]
            return np.array(rows)
        if t is BlockType.NOTCH:
            # the first row: notch j of the composition on the j-th lightly damped plant pole
            # (a resonance left alone makes most shapes of a flexible plant unstable), or off
            j = [x for x in self.blocks if x.type is BlockType.NOTCH].index(b)
            poles = sorted(float(wn) for wn, _ in ctx.poles)
            m0 = modes[0] if modes else mid
            first = ([poles[j], *NOTCH_AT_MODE[0][:1], poles[j], NOTCH_AT_MODE[0][1]]
                     if j < len(poles) else [m0, 0.5, m0, 0.5])
            rows = [first, [m0, 0.5, m0, 0.5]] + [[m, zz, m, zp] for m in modes
                                                  for zz, zp in NOTCH_AT_MODE]
            rows += [[v, zz, v, zp] for v in c for zz, zp in NOTCH_ANYWHERE]
            return np.array(rows)
        if t is BlockType.PEAK:
            rows = [[mid, 0.5, mid, 0.5]] + [[v, zz, v, zp] for v in list(c) + modes
                                             for zz, zp in PEAK_SHAPES[1:]]
            return np.array(rows)
        if t is BlockType.LOWPASS:
            return np.array([[top]] + [[v] for v in c if v < top])
        if t is BlockType.LOWPASS2:
            return np.array([[top, 0.7]] + [[v, z] for v in c if v < top for z in LOWPASS2_DAMPING])
        return np.zeros((1, 0))

    def _free_rows(self, i: int, ctx: StructureContext, c: np.ndarray) -> np.ndarray:
        """Block ``i``'s candidates restricted to its free parameters (neutral first, unique)."""
        b, slots = self.blocks[i], self._slots[i]
        full = self._block_rows(b, ctx, c)
        cols = [j for j, (s, _) in enumerate(slots) if s == "x"]
        rows = full[:, cols] if full.size else np.zeros((1, len(cols)))
        _, idx = np.unique(np.round(np.log(rows), 9), axis=0, return_index=True)
        keep = sorted(set(idx.tolist()) | {0})
        return rows[keep]

    def _free_index(self, i: int) -> list[int]:
        return [ref for s, ref in self._slots[i] if s == "x"]

    def _candidates(self, ctx: StructureContext, per_decade: float = 2.0) -> list[np.ndarray]:
        c = corner_values(ctx, per_decade)
        return [self._free_rows(i, ctx, c) if i else np.zeros((1, 0))
                for i in range(len(self.blocks))]

    def shape_grid(self, ctx: StructureContext) -> np.ndarray:
        # every block's placements on corners at the finest spacing whose product fits the
        # budget; if none does, the coarsest, the blocks added by priority while they fit
        for per_decade in GRID_CORNERS_PER_DECADE:
            cands = self._candidates(ctx, per_decade)
            if int(np.prod([len(v) for v in cands])) <= GRID_BUDGET:
                break
        order = sorted(range(1, len(self.blocks)),
                       key=lambda i: _PRIORITY.index(self.blocks[i].type))
        use = {i: cands[i][:1] for i in order}
        size = 1
        for i in order:
            if size * len(cands[i]) <= GRID_BUDGET:
                use[i] = cands[i]
                size *= len(cands[i])
        grids = [np.arange(len(use[i])) for i in order]
        mesh = [g.ravel() for g in np.meshgrid(*grids, indexing="ij")] if grids else []
        out = np.ones((mesh[0].size if mesh else 1, len(self._names)))
        for i, idx in zip(order, mesh):
            out[:, self._free_index(i)] = use[i][idx]
        return self.project(out)

    def _ordered_pairs(self) -> list[tuple[int, int]]:
        """(small, large) indices of free parameters a block orders (lead fz <= fp ...)."""
        out = []
        for b, slots in zip(self.blocks, self._slots):
            order = ORDER.get(b.type)
            if order is None:
                continue
            names = [n for n, _ in BLOCK_PARAMS[b.type]]
            (s1, r1), (s2, r2) = (slots[names.index(n)] for n in order)
            if s1 == "x" and s2 == "x":
                out.append((r1, r2))
        return out

    def project(self, rows: np.ndarray) -> np.ndarray:
        """``rows`` (shapes) with each ordered pair swapped into its order (inside the family:
        a lead whose zero lies above its pole is a lag, which the block is not)."""
        out = np.array(rows, dtype=float, copy=True)
        for i, j in self._ordered_pairs():
            a, b = np.minimum(out[..., i], out[..., j]), np.maximum(out[..., i], out[..., j])
            out[..., i], out[..., j] = a, b
        return out

    def valid(self, x: np.ndarray) -> bool:
        return all(x[i] <= x[j] * (1 + 1e-12) for i, j in self._ordered_pairs())

    def neighbours(self, x: np.ndarray, factor: float) -> np.ndarray:
        return np.unique(self.project(super().neighbours(x, factor)), axis=0)

    def expand(self, shapes: np.ndarray, ctx: StructureContext) -> np.ndarray:
        # one block at a time over all its placements, the others as in each shape given
        cands = self._candidates(ctx)
        rows = []
        for x in np.atleast_2d(shapes):
            for i in range(1, len(self.blocks)):
                if len(cands[i]) < 2:
                    continue
                y = np.repeat(np.asarray(x, float)[None], len(cands[i]), axis=0)
                y[:, self._free_index(i)] = cands[i]
                rows.append(y)
        return self.project(np.concatenate(rows)) if rows else np.zeros((0, len(self._names)))

    def starts(self, wc_rad_s: float, ctx: StructureContext) -> list[np.ndarray]:
        c = np.geomspace(wc_rad_s / 10.0, wc_rad_s * 10.0, 5)
        x = np.ones(len(self._names))
        for i in range(1, len(self.blocks)):
            rows = self._free_rows(i, ctx, c)
            idx = self._free_index(i)
            if idx:
                x[idx] = rows[0]
        lo, hi = self.log_bounds(ctx, x)
        free = np.arange(1, x.size)
        x[free] = np.exp(np.clip(np.log(x[free]), lo[free], hi[free]))
        return [x]

    def with_blocks(self, blocks: Sequence[BlockSpec]) -> "Composition":
        """The same composition with other block specifications (e.g. fixed values)."""
        return Composition(list(blocks), self.text, self.poles_beyond_nyquist)


def fixed_copy(block: BlockSpec, values: dict[str, float]) -> BlockSpec:
    """``block`` with every parameter fixed at ``values`` (Hz, ratios)."""
    return replace(block, params=tuple(replace(p, state=ParamState.FIXED, value=values[p.name])
                                       for p in block.params))

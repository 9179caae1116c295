"""A composition's log-magnitude and phase on NumPy arrays, its factors multiplied in groups.

:func:`~optnano.tune.structures.blocks.block_logpolar` writes each block as a sum of
first- and second-order factors, one logarithm and one arctangent per factor: the form the
CasADi NLP needs.  On NumPy arrays (the global stage scores thousands of shapes on the design
grid, and these transcendental calls were half of its CPU time) the factors are multiplied
as complex numbers in groups instead: each group costs one arctangent, and the magnitude one
logarithm of the product of every factor's squared magnitude (zeros over poles).

The phase stays exact and unwrapped: every factor's phase lies in a known range (a
first-order zero's arg (j w + a) in [0, pi/2], a pole's in [-pi/2, 0], a second-order
zero's in [0, pi], a pole's in [-pi, 0]; a notch's or peak's zero and pole pair at one
frequency in [-pi/2, pi/2], as both share the real part wn^2 - w^2), so a group whose
ranges add up to at most :data:`MAX_GROUP_WIDTH` has its phase in an interval of that width
around its centre c, and c + atan2 of the product rotated by -c is that phase (the rotated
value stays at least pi/4 inside atan2's branch cut at +-pi).
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from optnano.tune.structures.blocks import BlockType

__all__ = ["grouped_logpolar", "grouped_logmag", "grouped_polar", "MAX_GROUP_WIDTH"]

#: the widest phase range (rad) of one group of factors
MAX_GROUP_WIDTH = 1.5 * np.pi
_HALF_PI = 0.5 * np.pi
#: factors multiplied between two rescalings of the direction's product (each factor's
#: magnitude is below ~1e12 for frequencies below 1e6 rad/s: four stay far from overflow)
_RESCALE_EVERY = 4

# a factor: (kind, parameters, phase range lo, hi); kinds: "z1"/"p1" first-order zero/pole
# (a), "z2"/"p2" second-order zero/pole (wn, zeta), "pair" a notch's or peak's zero over
# pole at one frequency (wn, zeta_z, zeta_p)
_Factor = tuple[str, tuple[Any, ...], float, float]


def _factors(kind: BlockType, v: Sequence[Any], lv: Sequence[Any]
             ) -> tuple[list[_Factor], Any, float, bool]:
    """One block's factors, its log-magnitude offset, phase offset (rad) and whether it has
    the integrator's 1/s (its -log w)."""
    if kind is BlockType.GAIN:
        return [], lv[0], 0.0, False
    if kind is BlockType.INTEGRATOR:
        return [("z1", (v[0],), 0.0, _HALF_PI)], 0.0, -_HALF_PI, True
    if kind in (BlockType.LEAD, BlockType.LAG, BlockType.LEAD_LAG):
        return ([("z1", (v[0],), 0.0, _HALF_PI), ("p1", (v[1],), -_HALF_PI, 0.0)],
                lv[1] - lv[0], 0.0, False)
    if kind in (BlockType.NOTCH, BlockType.PEAK):
        wz, zz, wp, zp = v
        off = 2.0 * (lv[2] - lv[0])
        if wp is wz or (isinstance(wp, float) and wp == wz):  # one frequency (tied, or fixed)
            return [("pair", (wz, zz, zp), -_HALF_PI, _HALF_PI)], off, 0.0, False
        return [("z2", (wz, zz), 0.0, np.pi), ("p2", (wp, zp), -np.pi, 0.0)], off, 0.0, False
    if kind is BlockType.LOWPASS:
        return [("p1", (v[0],), -_HALF_PI, 0.0)], lv[0], 0.0, False
    if kind is BlockType.LOWPASS2:
        return [("p2", (v[0], v[1]), -np.pi, 0.0)], 2.0 * lv[0], 0.0, False
    raise ValueError(f"unknown block {kind!r}")


def _factor_value(f: _Factor, w: np.ndarray, w2: np.ndarray) -> tuple[Any, Any, Any]:
    """(re, im, |.|^2 ratio) of one factor: a zero's value, a pole's conjugate (its phase
    negated) with its |.|^2 as a divisor (the ratio's exponent: +1 zero, -1 pole)."""
    kind, p = f[0], f[1]
    if kind in ("z1", "p1"):
        a = p[0]
        return a, (w if kind == "z1" else -w), a * a + w2
    if kind in ("z2", "p2"):
        wn, zeta = p
        re = wn * wn - w2
        im = 2.0 * zeta * wn * w
        return re, (im if kind == "z2" else -im), re * re + im * im
    wn, zz, zp = p  # pair: (re + j im_z)(re - j im_p), |num|^2 / |den|^2
    re = wn * wn - w2
    iz, ip = 2.0 * zz * wn * w, 2.0 * zp * wn * w
    re2 = re * re
    return re2 + iz * ip, re * (iz - ip), (re2 + iz * iz) / (re2 + ip * ip)


def _groups(factors: list[_Factor]) -> list[list[_Factor]]:
    """Consecutive factors packed into groups of phase width <= :data:`MAX_GROUP_WIDTH`."""
    out: list[list[_Factor]] = []
    width = np.inf
    for f in factors:
        fw = f[3] - f[2]
        if width + fw > MAX_GROUP_WIDTH + 1e-12:
            out.append([])
            width = 0.0
        out[-1].append(f)
        width += fw
    return out


def _group_polar(group: list[_Factor], w: np.ndarray, w2: np.ndarray) -> tuple[Any, Any]:
    """(|product|^2 as a ratio, its phase) of one group: one atan2 of the product."""
    ratio: Any = 1.0
    re: Any = None
    im: Any = None
    for f in group:
        fr, fi, m2 = _factor_value(f, w, w2)
        ratio = ratio * m2 if f[0] in ("z1", "z2", "pair") else ratio / m2
        re, im = (fr, fi) if re is None else (re * fr - im * fi, re * fi + im * fr)
    c = 0.5 * (sum(f[2] for f in group) + sum(f[3] for f in group))
    cc, sc = np.cos(c), np.sin(c)
    rot_re, rot_im = re * cc + im * sc, im * cc - re * sc  # the product times e^{-jc}
    return ratio, c + np.arctan2(rot_im, rot_re)


def _offsets(blocks: Sequence[BlockType], values: Sequence[tuple[list[Any], list[Any]]],
             w: np.ndarray) -> tuple[list[_Factor], Any, float]:
    """Every block's factors, and the log-magnitude (with each integrator's -log w) and phase
    offsets (rad) of the blocks."""
    factors: list[_Factor] = []
    lm: Any = 0.0 * w
    ph = 0.0
    for kind, (v, lv) in zip(blocks, values):
        fs, lm_off, ph_off, integ = _factors(kind, v, lv)
        factors += fs
        lm = lm + lm_off
        ph += ph_off
        if integ:
            lm = lm - np.log(w)
    return factors, lm, ph


def grouped_polar(blocks: Sequence[BlockType], values: Sequence[tuple[list[Any], list[Any]]],
                  w: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(log |C(j w)|, cos arg C, sin arg C) of a composition, NumPy only: every factor
    multiplied into one complex number (rescaled after each factor), whose direction is the
    response's without its phase branch; one log, one square root and no arctangent.
    Arguments as :func:`grouped_logpolar`.  The running products are updated in place once
    they have their full shape (the same operations in the same order: equal to the bit)."""
    w = np.asarray(w, float)
    factors, lm, ph = _offsets(blocks, values, w)
    w2 = w * w
    ratio: Any = 1.0
    re: Any = np.cos(ph) + 0.0 * w
    im: Any = np.sin(ph) + 0.0 * w
    for i, f in enumerate(factors):
        fr, fi, m2 = _factor_value(f, w, w2)
        zero = f[0] in ("z1", "z2", "pair")
        if isinstance(ratio, np.ndarray) and np.shape(m2) == ratio.shape:
            (np.multiply if zero else np.divide)(ratio, m2, out=ratio)
        else:
            ratio = ratio * m2 if zero else ratio / m2
        if re.shape == np.broadcast_shapes(re.shape, np.shape(fr), np.shape(fi)):
            t = re * fi
            np.multiply(re, fr, out=re)
            re -= im * fi  # re fr - im fi
            np.multiply(im, fr, out=im)
            im += t  # re fi + im fr (a sum is the same in either order)
        else:
            re, im = re * fr - im * fi, re * fi + im * fr
        if i % _RESCALE_EVERY == _RESCALE_EVERY - 1:  # the product kept near 1: no overflow
            scale = 1.0 / (np.abs(re) + np.abs(im))
            re *= scale
            im *= scale
    norm = 1.0 / np.sqrt(re * re + im * im)
    return lm + 0.5 * np.log(ratio), re * norm, im * norm


def grouped_logpolar(blocks: Sequence[BlockType], values: Sequence[tuple[list[Any], list[Any]]],
                     w: Any) -> tuple[Any, Any]:
    """(log |C(j w)|, arg C(j w)) of a composition at unit gain parameters, NumPy only.

    Parameters
    ----------
    blocks : sequence of BlockType
        The composition's blocks, in order.
    values : sequence of (list, list)
        Per block its parameters (rad/s, ratios; arrays that broadcast with ``w``) and their
        logarithms, as :meth:`Composition._values` gives them.
    w : numpy.ndarray
        Frequencies, rad/s (> 0).

    Returns
    -------
    (lm, ph) : numpy.ndarray
        The log-magnitude (natural log) and the unwrapped phase (rad), equal to the sum of
        :func:`~optnano.tune.structures.blocks.block_logpolar` over the blocks to rounding.
    """
    w = np.asarray(w, float)
    factors, lm, ph0 = _offsets(blocks, values, w)
    ph: Any = ph0 + 0.0 * w
    w2 = w * w
    ratio: Any = 1.0
    for group in _groups(factors):
        r, p = _group_polar(group, w, w2)
        ratio, ph = ratio * r, ph + p
    return lm + 0.5 * np.log(ratio), ph  # one log of every factor's |.|^2 ratio


def grouped_logmag(blocks: Sequence[BlockType], values: Sequence[tuple[list[Any], list[Any]]],
                   w: Any) -> Any:
    """log |C(j w)| of :func:`grouped_logpolar` alone (no phase: no arctangent), the same
    operations in the same order, so equal to its magnitude to the bit; for the integral gain
    read at one frequency far below the grid on every scored shape.  Arguments as
    :func:`grouped_logpolar`."""
    w = np.asarray(w, float)
    factors, lm, _ = _offsets(blocks, values, w)
    w2 = w * w
    ratio: Any = 1.0
    for group in _groups(factors):
        r: Any = 1.0
        for f in group:
            m2 = _factor_value(f, w, w2)[2]
            r = r * m2 if f[0] in ("z1", "z2", "pair") else r / m2
        ratio = ratio * r
    return lm + 0.5 * np.log(ratio)

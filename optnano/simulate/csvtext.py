"""Fast CSV text of a numeric table: sim.csv and the run's sim_*.csv files (compiled, numba).

``numpy.savetxt`` formats row by row in Python (about 0.3 s for 12,000 x 11 numbers here);
``optnano run`` writes a dozen such files.  This writer formats every number with 12
significant digits (relative rounding error below 5e-12, far under any measured quantity the
files carry: nanometres on micrometre paths need 4 digits) with trailing zeros dropped, in a
compiled loop.
"""

from __future__ import annotations

import math

import numpy as np

from optnano.errors import InputError
from optnano.jit import njit

__all__ = ["table_csv", "parsed_back", "DIGITS"]

#: significant digits of every number written
DIGITS = 12


@njit(cache=True)
def _decimal(v: float, digits: int) -> tuple[int, int]:
    """``v`` (> 0, finite) as ``q * 10**(e - digits + 1)``: the rounded integer ``q`` of
    ``digits`` significant digits and the decimal exponent ``e`` of its first digit."""
    top = 10 ** digits
    low = 10 ** (digits - 1)
    e = int(math.floor(math.log10(v)))
    q = int(round(v * 10.0 ** (digits - 1 - e))) if digits - 1 - e <= 300 else int(
        round(v * 1e300 * 10.0 ** (digits - 1 - e - 300)))
    if q >= top:
        q = (q + 5) // 10
        e += 1
    elif q < low:
        q = int(round(v * 10.0 ** (digits - e)))
        e -= 1
    return q, e


@njit(cache=True)
def _put_mantissa(out: np.ndarray, pos: int, q: int, digits: int, buf: np.ndarray) -> int:
    """Write the ``digits`` digits of ``q`` as ``d.ddd``, trailing zeros dropped (no point for
    one digit), into the byte buffer ``out`` at ``pos`` (``buf``: room for ``digits`` bytes);
    the position after."""
    nd = digits
    while nd > 1 and q % 10 == 0:
        q //= 10
        nd -= 1
    for d in range(nd - 1, -1, -1):
        buf[d] = 48 + q % 10
        q //= 10
    out[pos] = buf[0]
    pos += 1
    if nd > 1:
        out[pos] = 46  # '.'
        pos += 1
        for d in range(1, nd):
            out[pos] = buf[d]
            pos += 1
    return pos


@njit(cache=True)
def _put_exponent(out: np.ndarray, pos: int, e: int) -> int:
    """Write ``e<exponent>`` (nothing for 0; at most three digits) at ``pos``; the position
    after."""
    if e != 0:
        out[pos] = 101  # 'e'
        pos += 1
        if e < 0:
            out[pos] = 45
            pos += 1
            e = -e
        if e >= 100:
            out[pos] = 48 + e // 100
            pos += 1
        if e >= 10:
            out[pos] = 48 + (e // 10) % 10
            pos += 1
        out[pos] = 48 + e % 10
        pos += 1
    return pos


@njit(cache=True, nogil=True)  # the interpreter lock released while formatting
def _format(table: np.ndarray, digits: int) -> np.ndarray:
    """The CSV bytes (ASCII) of ``table``'s rows, each finite number with ``digits``
    significant digits, trailing zeros dropped."""
    n, m = table.shape
    out = np.empty(n * m * (digits + 9) + n + 1, dtype=np.uint8)
    pos = 0
    buf = np.empty(digits, dtype=np.uint8)
    for i in range(n):
        for j in range(m):
            v = table[i, j]
            if j:
                out[pos] = 44  # ','
                pos += 1
            if v == 0.0:
                out[pos] = 48
                pos += 1
                continue
            if v < 0.0:
                out[pos] = 45  # '-'
                pos += 1
                v = -v
            q, e = _decimal(v, digits)
            pos = _put_mantissa(out, pos, q, digits, buf)
            pos = _put_exponent(out, pos, e)
        out[pos] = 10  # '\n'
        pos += 1
    return out[:pos]


def table_csv(names: list[str], table: np.ndarray) -> str:
    """CSV text: one header row of ``names``, then one row per row of ``table`` (finite)."""
    data = np.ascontiguousarray(table, dtype=float)
    if data.ndim != 2 or data.shape[1] != len(names):
        raise InputError(f"a table of {len(names)} columns was expected (received {data.shape}).")
    if not np.all(np.isfinite(data)):
        raise InputError("a simulation table holds a non-finite value; nothing was written.")
    return ",".join(names) + "\n" + _format(data, DIGITS).tobytes().decode("ascii")


#: the powers of ten that are exact doubles (10**22 is the largest)
_POW10 = np.array([10.0 ** k for k in range(23)])


@njit(cache=True, nogil=True)
def _parse_back(table: np.ndarray, digits: int, pow10: np.ndarray) -> tuple[np.ndarray, ...]:
    """What reading :func:`_format`'s text gives for each number, where one exact operation
    gives it: the written decimal q * 10**s (q its digits without trailing zeros) is
    q * 10**s or q / 10**-s with q and 10**|s| exact doubles (|s| <= 22), one correctly rounded
    operation, as a correctly rounded reader's result.  The others are flagged, with their
    q and s."""
    n, m = table.shape
    out = np.zeros((n, m))
    todo = np.zeros((n, m), dtype=np.bool_)
    qs = np.zeros((n, m), dtype=np.int64)
    ss = np.zeros((n, m), dtype=np.int64)
    for i in range(n):
        for j in range(m):
            v = table[i, j]
            if v == 0.0:
                continue  # written "0"
            a = -v if v < 0.0 else v
            q, e = _decimal(a, digits)
            s = e - digits + 1
            while q % 10 == 0:
                q //= 10
                s += 1
            if 0 <= s <= 22:
                r = float(q) * pow10[s]
            elif -22 <= s < 0:
                r = float(q) / pow10[-s]
            else:
                todo[i, j] = True
                qs[i, j], ss[i, j] = q, s
                continue
            out[i, j] = -r if v < 0.0 else r
    return out, todo, qs, ss


def parsed_back(table: np.ndarray) -> np.ndarray:
    """The numbers of :func:`table_csv`'s text of ``table`` (finite) as a reader parses them
    (``numpy.loadtxt``: correctly rounded), without writing or reading the text: the table a
    report reading the file back gets."""
    data = np.ascontiguousarray(table, dtype=float)
    out, todo, qs, ss = _parse_back(data, DIGITS, _POW10)
    for i, j in np.argwhere(todo):  # beyond one exact operation: the decimal text parsed
        sign = "-" if data[i, j] < 0.0 else ""
        out[i, j] = float(f"{sign}{qs[i, j]}e{ss[i, j]}")
    return out

"""Read frequency-response data from CSV or MATLAB ``.mat`` files, with validation.

CSV (``CONTRACT.md``, "Frequency-response data"): one header row naming the columns; lines
starting with ``#`` are comments (before or after the header) and blank lines are skipped.
Columns: ``freq_hz``; the response as ``re``/``im``, ``mag_db``/``phase_deg`` (or
``phase_rad``), or ``mag``/``phase_deg``/``phase_rad``; optionally ``coherence`` and ``std``
(or ``var``), the uncertainty of H.  Comments ``# sampled: true`` (measured from the loop's
D/A to its A/D) and ``# units: OUT per IN`` are read into the FRF.  A MIMO folder's channel
is named ``FOLDER:y1/u1`` (:mod:`optnano.frf.mimo`).  Header names
are matched without regard to case or surrounding spaces; cells may be double-quoted.  A comment
``# quantity: acceleration`` says what the file measures, when the caller does not.

Every problem raises :class:`optnano.errors.DataError` naming the file, the row (the 1-based
line number in the file, comments and header counted) and what was expected.  The cells are
converted by numpy's C parser in one pass; only when that fails are the rows walked in Python to
name the bad one.  A 1,500-row file reads in about 1.3 ms (``python bench/frf_read.py``).
"""

from __future__ import annotations

import enum
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from optnano.errors import DataError, InputError
from optnano.frf.columns import COHERENCE, FREQ, KNOWN_COLUMNS, STD, VAR, ColumnSet
from optnano.frf.data import FRF, Quantity
from optnano.frf.matfile import parse_mat
from optnano.frf.validate import Locator, check_response, check_values

__all__ = ["FileFormat", "FrfFile", "load_frf", "parse_frf_csv", "read_frf", "read_frf_file"]

_QUANTITY_COMMENT = re.compile(r"^quantity\s*[:=]\s*(\S+)", re.IGNORECASE)
#: ``# units: m per V; ...`` (the writer's comment): the output and input units
_UNITS_COMMENT = re.compile(r"^\s*units:\s*([^\s;]+)\s+per\s+([^\s;]+)", re.IGNORECASE)
#: ``# sampled: true``: measured from the loop's D/A to its A/D (hold and delay in the data)
_SAMPLED_COMMENT = re.compile(r"^\s*sampled\s*[:=]\s*(\S+)\s*$", re.IGNORECASE)
_EXAMPLE = "e.g. freq_hz,re,im or freq_hz,mag_db,phase_deg"


class FileFormat(enum.Enum):
    """The format of an FRF file."""

    CSV = "csv"
    MAT = "mat"


@dataclass(frozen=True)
class FrfFile:
    """An FRF file as read: the data and what the file said about itself.

    Attributes
    ----------
    frf : FRF
        The data (``frf.quantity`` as asked, or as the file's comment says).
    format : FileFormat
        CSV or MAT.
    columns : tuple of str
        The CSV header's column names (normalised), or the MAT variables used.
    comments : tuple of str
        The CSV comment lines, without the leading ``#``.
    file_quantity : Quantity or None
        The quantity the file itself declares (``# quantity: ...`` or a MAT ``quantity``).
    """

    frf: FRF
    format: FileFormat
    columns: tuple[str, ...]
    comments: tuple[str, ...] = ()
    file_quantity: Quantity | None = None


#: header names of a time column (a time series given where an FRF is expected)
_TIME_COLUMNS = ("t", "time", "time_s", "t_s")

def _read_bytes(p: Path) -> bytes:
    if p.is_dir():
        raise DataError(f"{p}: is a folder; expected a CSV or .mat file of frequency-response data.")
    try:
        return p.read_bytes()
    except FileNotFoundError:
        raise DataError(f"{p}: no such file; expected a CSV or .mat file of frequency-response "
                        "data.") from None
    except PermissionError:
        raise DataError(f"{p}: cannot be read (permission denied).") from None
    except OSError as exc:
        raise DataError(f"{p}: cannot be read ({exc.strerror or exc}).") from None


def _decode(raw: bytes, source: str) -> str:
    if not raw.strip():
        raise DataError(f"{source}: the file is empty; expected a header row ({_EXAMPLE}) and data "
                        "rows.")
    if raw.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise DataError(f"{source}: UTF-16 text; save it as a UTF-8 (plain) CSV file.")
    nul = raw.find(b"\x00")
    if nul >= 0:
        row = raw.count(b"\n", 0, nul) + 1
        raise DataError(f"{source}, row {row}: a NUL byte: this is a binary file, not CSV text "
                        "(expected a CSV file, or a MATLAB file named *.mat).")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        row = raw.count(b"\n", 0, exc.start) + 1
        raise DataError(f"{source}, row {row}: byte 0x{raw[exc.start]:02x} is not UTF-8 text; "
                        "expected a UTF-8 CSV file.") from None
    return text.removeprefix("\ufeff")


def _is_number(cell: str) -> bool:
    """Whether numpy's parser reads ``cell`` as a float (Python's float also takes 1_000)."""
    if not cell.isascii() or "_" in cell:
        return False
    try:
        float(cell)
    except ValueError:
        return False
    return True


def _header(line: str, row: int, source: str) -> tuple[list[str], ColumnSet]:
    where = f"{source}, row {row} (header)"
    cells = line.split(",")
    if len(cells) == 1:
        for sep, name in (("\t", "tabs"), (";", "semicolons")):
            if sep in line:
                raise DataError(f"{where}: the columns are separated by {name}; expected commas "
                                f"({_EXAMPLE}).")
    names = [c.strip().strip('"').strip().lower() for c in cells]
    if all(_is_number(c) for c in names):
        raise DataError(f"{where}: {line.strip()!r} looks like data; the first line that is not a "
                        f"comment must be a header naming the columns ({_EXAMPLE}).")
    for j, name in enumerate(names):
        if not name:
            raise DataError(f"{where}: header cell {j + 1} is empty; every column needs a name "
                            f"({_EXAMPLE}).")
        if name not in KNOWN_COLUMNS:
            hint = (" A time column: this is a time series, not frequency-response data; "
                    "estimate the FRF from it first (optnano frf estimate)."
                    if name in _TIME_COLUMNS else "")
            raise DataError(f"{where}: unknown column {name!r}; known columns: "
                            f"{', '.join(KNOWN_COLUMNS)}.{hint}")
        if names.index(name) != j:
            raise DataError(f"{where}: column {name!r} appears twice (header cells "
                            f"{names.index(name) + 1} and {j + 1}); each column may appear once.")
    have = set(names)
    if STD in have and VAR in have:
        raise DataError(f"{where}: both std and var columns; give the uncertainty of H once "
                        "(std, or its square var).")
    if FREQ not in have:
        raise DataError(f"{where}: no column freq_hz; expected the frequencies in Hz ({_EXAMPLE}).")
    return names, _form(have, where)


def _form(have: set[str], where: str) -> ColumnSet:
    cart = have & {"re", "im"}
    mags = sorted(have & {"mag_db", "mag"})
    phases = sorted(have & {"phase_deg", "phase_rad"})
    if cart and (mags or phases):
        raise DataError(f"{where}: both re/im and magnitude/phase columns; give the response in "
                        "one form only.")
    if cart:
        if len(cart) == 1:
            (one,) = cart
            other = "im" if one == "re" else "re"
            raise DataError(f"{where}: column {one} without column {other}; the complex response "
                            "needs both re and im.")
        return ColumnSet.RE_IM
    if len(mags) > 1:
        raise DataError(f"{where}: both mag and mag_db; give the magnitude once (linear or dB).")
    if len(phases) > 1:
        raise DataError(f"{where}: both phase_deg and phase_rad; give the phase once.")
    if mags and not phases:
        raise DataError(f"{where}: column {mags[0]} without a phase column; expected phase_deg or "
                        "phase_rad as well.")
    if phases and not mags:
        raise DataError(f"{where}: column {phases[0]} without a magnitude column; expected mag_db "
                        "or mag as well.")
    if not mags:
        raise DataError(f"{where}: no response columns; expected re,im or mag_db,phase_deg or "
                        "mag,phase_deg (or phase_rad).")
    return ColumnSet.from_names(mags[0], phases[0])


def _locate_bad_cell(data: list[str], rows: Sequence[int], names: list[str], source: str) -> DataError:
    for k, line in enumerate(data):
        for j, cell in enumerate(line.split(",")):
            if not _is_number(cell):
                where = f"{source}, row {rows[k]}, column {names[j]}"
                if not cell.strip():
                    return DataError(f"{where}: the cell is empty; expected a number.")
                return DataError(f"{where}: {cell.strip()!r} is not a number; expected a number.")
    return DataError(f"{source}: a cell could not be read as a number.")  # pragma: no cover


def parse_frf_csv(text: str, source: str = "<csv>") -> tuple[dict[str, np.ndarray], list[str],
                                                              ColumnSet, list[str], Locator]:
    """Parse and validate FRF CSV text.

    Parameters
    ----------
    text : str
        The file's content.
    source : str
        File name, for messages.

    Returns
    -------
    columns : dict
        Column name -> float array (validated).
    names : list of str
        The header's column names, in file order.
    form : ColumnSet
        Which columns hold the response.
    comments : list of str
        The comment lines without ``#``.
    where : Locator
        The line number of each data point.

    Raises
    ------
    DataError
        Header-only or comment-only text, a bad header, short rows, extra cells, text or
        non-finite cells, bad frequencies or coherence; the message names the row.
    """
    lines = text.split("\n")
    head, comments = _header_line(lines, source)
    names, form = _header(lines[head], head + 1, source)
    data, rows, later = _data_lines(lines, head)
    comments += later
    if not data:
        raise DataError(f"{source}: a header row but no data rows; expected one row per "
                        "frequency after the header.")
    if '"' in text:
        data = [s.replace('"', "") for s in data]
    table = _read_table(data, rows, names, source)
    columns = {name: table[:, j] for j, name in enumerate(names)}
    where = Locator(source, rows)
    check_values(columns, where)
    return columns, names, form, comments, where


def _header_line(lines: list[str], source: str) -> tuple[int, list[str]]:
    """The index of the header (the first line neither blank nor a comment) and the comment
    lines before it, without ``#``.

    Raises
    ------
    DataError
        If there is no such line.
    """
    comments: list[str] = []
    for k, line in enumerate(lines):
        s = line.strip()
        if not s:
            continue
        if s.startswith("#"):
            comments.append(s[1:].strip())
            continue
        return k, comments
    raise DataError(f"{source}: only comments, no header row; expected a header ({_EXAMPLE}) "
                    "and data rows.")


def _data_lines(lines: list[str], head: int) -> tuple[list[str], Sequence[int], list[str]]:
    """The data rows after the header line ``head`` (stripped; blank and comment lines
    skipped), their 1-based line numbers, and the comment lines among them without ``#``."""
    stripped = [line.strip() for line in lines[head + 1:]]
    first = head + 2
    data = [s for s in stripped if s and s[0] != "#"]
    if len(data) == len(stripped):  # no blank or comment line after the header: the usual case
        return data, range(first, first + len(data)), []
    rows = [first + k for k, s in enumerate(stripped) if s and s[0] != "#"]
    return data, rows, [s[1:].strip() for s in stripped if s.startswith("#")]


def _read_table(data: list[str], rows: Sequence[int], names: list[str],
                source: str) -> np.ndarray:
    """The data rows as a float table, one column per name (numpy's C parser).

    Raises
    ------
    DataError
        Naming the first row of the wrong length, else the first cell that is not a number.
    """
    ncols = len(names)
    try:  # numpy's C parser; on any failure, find and name the bad row below
        table = np.loadtxt(data, delimiter=",", dtype=float, comments=None, ndmin=2)
        if table.shape != (len(data), ncols):
            raise ValueError("shape")
    except ValueError:
        counts = np.array([s.count(",") for s in data]) + 1
        bad = np.flatnonzero(counts != ncols)
        if bad.size:
            k = int(bad[0])
            what = "a short row" if counts[k] < ncols else "extra cells"
            raise DataError(f"{source}, row {rows[k]}: {what}: {counts[k]} cells; expected "
                            f"{ncols} ({', '.join(names)}).") from None
        raise _locate_bad_cell(data, rows, names, source) from None
    return table


def _file_quantity(comments: list[str], source: str) -> Quantity | None:
    for c in comments:
        m = _QUANTITY_COMMENT.match(c)
        if m:
            try:
                return Quantity.parse(m.group(1))
            except InputError as exc:
                raise DataError(f"{source}: comment 'quantity: {m.group(1)}': {exc}") from None
    return None


def _file_units(comments: list[str], quantity: Quantity) -> dict[str, str]:
    """The ``{input, output}`` units a ``# units:`` comment declares (output as a displacement
    unit: ``m/s^2`` of an accelerance is ``m``), else V and m."""
    for c in comments:
        m = _UNITS_COMMENT.match(c)
        if m:
            out = m.group(1)
            if quantity is not Quantity.DISPLACEMENT and "/" in out:
                out = out.split("/")[0]
            return {"input": m.group(2), "output": out}
    return {"input": "V", "output": "m"}


def _file_sampled(comments: list[str], source: str) -> bool:
    """Whether a ``# sampled: true`` comment says the data hold the loop's hold and delay."""
    for c in comments:
        m = _SAMPLED_COMMENT.match(c)
        if m:
            value = m.group(1).lower()
            if value in ("true", "yes", "1"):
                return True
            if value in ("false", "no", "0"):
                return False
            raise DataError(f"{source}: comment 'sampled: {m.group(1)}'; expected true or false.")
    return False


def _std_column(columns: dict[str, np.ndarray]) -> np.ndarray | None:
    if STD in columns:
        return columns[STD]
    if VAR in columns:
        return np.sqrt(columns[VAR])
    return None


def read_frf_file(path: str | os.PathLike[str],
                  quantity: str | Quantity | None = None) -> FrfFile:
    """Read and validate an FRF file (CSV, or MATLAB ``.mat`` by suffix or content).

    Parameters
    ----------
    path : path-like
        The file.
    quantity : str or Quantity, optional
        What the response measures (displacement, velocity or acceleration per input unit).
        None: what the file declares (``# quantity: ...``), else displacement.

    Returns
    -------
    FrfFile
        The data and what the file said about itself.

    Raises
    ------
    DataError
        Missing file, folder, binary junk, not UTF-8, empty, bad header or cells; the message
        names the file and row.
    """
    from optnano.frf.mimo import resolve_channel

    p, channel = resolve_channel(path)
    source = str(p) if channel is None else f"{channel[0]}:{channel[1]}"
    asked = None if quantity is None else Quantity.parse(quantity)
    raw = _read_bytes(p)
    if p.suffix.lower() == ".mat" or raw[:6] == b"MATLAB":
        columns, q_text = parse_mat(raw, source)
        check_values(columns, Locator(source))
        file_q = None
        if q_text is not None:
            try:
                file_q = Quantity.parse(q_text)
            except InputError as exc:
                raise DataError(f"{source}: variable quantity: {exc}") from None
        frf = FRF(columns[FREQ], columns["H"], columns.get(COHERENCE),
                  asked or file_q or Quantity.DISPLACEMENT, source, std=_std_column(columns))
        return FrfFile(frf, FileFormat.MAT, tuple(columns), (), file_q)
    text = _decode(raw, source)
    columns, names, form, comments, where = parse_frf_csv(text, source)
    a, b = form.names
    H = form.to_complex(columns[a], columns[b])
    check_response(H, where, form.names)
    file_q = _file_quantity(comments, source)
    q = asked or file_q or Quantity.DISPLACEMENT
    frf = FRF(columns[FREQ], H, columns.get(COHERENCE), q, source,
              _file_units(comments, file_q or q), _std_column(columns),
              _file_sampled(comments, source))
    return FrfFile(frf, FileFormat.CSV, tuple(names), tuple(comments), file_q)


def read_frf(path: str | os.PathLike[str], quantity: str | Quantity | None = None) -> FRF:
    """Read and validate an FRF file; see :func:`read_frf_file`.

    Parameters
    ----------
    path : path-like
        A CSV or ``.mat`` file.
    quantity : str or Quantity, optional
        What the response measures; None: the file's own declaration, else displacement.

    Returns
    -------
    FRF
        The data as measured (convert with :meth:`FRF.to_receptance`).
    """
    return read_frf_file(path, quantity).frf


def load_frf(data: FRF | str | os.PathLike[str],
             quantity: str | Quantity | None = None) -> FRF:
    """An FRF from a path or an FRF object (for functions that accept either).

    Parameters
    ----------
    data : FRF or path-like
        An FRF object is returned as it is; a path is read with :func:`read_frf`.
    quantity : str or Quantity, optional
        For a path: what the file measures.  For an FRF: must match its ``quantity`` if given.

    Raises
    ------
    DataError
        Unreadable file, or an FRF whose quantity differs from ``quantity``.
    InputError
        ``data`` is neither an FRF nor a path.
    """
    if isinstance(data, FRF):
        if quantity is not None and Quantity.parse(quantity) is not data.quantity:
            q = Quantity.parse(quantity)
            raise DataError(f"{data.source}: the data is a {data.quantity.value} response but "
                            f"quantity {q.value} was asked; convert it with "
                            f"FRF.as_quantity({q.value!r}) or leave quantity unset.")
        return data
    if isinstance(data, (str, os.PathLike)):
        return read_frf(data, quantity)
    raise InputError(f"expected an FRF object or a path to a CSV/.mat file (received "
                     f"{type(data).__name__}).")

"""The export formats and the one function that writes any of them atomically.

``c`` is a C99 header (:mod:`optnano.export.c_header`); ``json`` and ``toml`` hold the same
coefficient document (:func:`optnano.export.document.coefficient_document`; TOML written by
tomli-w); ``csv`` has one
row per section under a header row, after ``#`` comment lines with the sample time, units and
margins.
"""

from __future__ import annotations

import enum
import json
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import tomli_w

from optnano.atomic import atomic_write, check_writable
from optnano.errors import InputError
from optnano.export.c_header import DEFAULT_NAME, render_c_header, validate_c_name
from optnano.export.c_smc import render_smc_header
from optnano.export.document import coefficient_document, describe_lines
from optnano.export.recheck import ExportCheck, check_gains
from optnano.gains import GainsDocument, gains_from_dict, load_gains

__all__ = ["ExportFormat", "ExportResult", "CSV_COLUMNS", "render", "export_gains",
           "export_many", "format_from_suffix", "dumps_toml"]

#: the header row of the CSV coefficient file
CSV_COLUMNS = ("section", "b0", "b1", "b2", "a0", "a1", "a2")


class ExportFormat(enum.Enum):
    """An export format; the value is the ``--format`` string."""

    C = "c"
    JSON = "json"
    TOML = "toml"
    CSV = "csv"

    @classmethod
    def parse(cls, text: str) -> ExportFormat:
        """The format named ``text`` (case-insensitive).

        Raises
        ------
        InputError
            For an unknown name, listing the known ones.
        """
        try:
            return cls(str(text).lower())
        except ValueError:
            known = ", ".join(f.value for f in cls)
            raise InputError(f"`format` {text!r} is not a known format; expected one of "
                             f"{known}.") from None


_SUFFIXES = {".h": ExportFormat.C, ".json": ExportFormat.JSON, ".toml": ExportFormat.TOML,
             ".csv": ExportFormat.CSV}


def format_from_suffix(path: str | os.PathLike[str]) -> ExportFormat:
    """The format an output file's suffix implies (``.h``, ``.json``, ``.toml``, ``.csv``).

    Raises
    ------
    InputError
        If the suffix names no format.
    """
    suffix = Path(path).suffix.lower()
    if suffix not in _SUFFIXES:
        raise InputError(f"{path}: cannot tell the format from the suffix {suffix or '(none)'!r}; "
                         "give `format` c|json|toml|csv (or name the file .h, .json, .toml, .csv).")
    return _SUFFIXES[suffix]


def refuse_other_suffix(path: str | os.PathLike[str], fmt: ExportFormat) -> None:
    """InputError when ``path``'s suffix names another export format than ``fmt`` (C written
    into ``x.toml``); a suffix that names no format (``.hpp``, ``.txt``) is accepted."""
    implied = _SUFFIXES.get(Path(path).suffix.lower())
    if implied is not None and implied is not fmt:
        raise InputError(f"{path}: the suffix {Path(path).suffix} is that of a {implied.value} "
                         f"file, but the format asked is {fmt.value}; name the output "
                         f"{Path(path).with_suffix(_SUFFIX_OF[fmt]).name} or ask for "
                         f"{implied.value} (without a format, it is taken from the suffix).")


_SUFFIX_OF = {fmt: suffix for suffix, fmt in _SUFFIXES.items()}


def _csv(gains: GainsDocument, name: str, check: ExportCheck | None = None) -> str:
    lines = [f"# {ln}" for ln in describe_lines(gains, name, check)]
    lines += [f"# ts_s = {gains.ts_s!r}", f"# fs_hz = {gains.fs_hz!r}",
              f"# error_unit = {gains.units['error']}",
              f"# command_unit = {gains.units['command']}",
              "# each row: b0 + b1 z^-1 + b2 z^-2 over a0 + a1 z^-1 + a2 z^-2, sections in cascade"]
    lines = ["".join(ch if ch >= " " else " " for ch in ln) for ln in lines]
    lines.append(",".join(CSV_COLUMNS))
    for i, row in enumerate(gains.sos):
        lines.append(",".join([str(i)] + [format(v, ".17g") for v in row]))
    return "\n".join(lines) + "\n"


def _json_text(value: object, indent: str = "") -> str:
    """Indented JSON with each list of numbers (a section row) on one line."""
    inner = indent + "  "
    if isinstance(value, dict) and value:
        items = [f"{inner}{json.dumps(k)}: {_json_text(v, inner)}" for k, v in value.items()]
        return "{\n" + ",\n".join(items) + f"\n{indent}}}"
    if isinstance(value, list) and value and any(isinstance(v, (dict, list)) for v in value):
        items = [f"{inner}{_json_text(v, inner)}" for v in value]
        return "[\n" + ",\n".join(items) + f"\n{indent}]"
    return json.dumps(value, allow_nan=False)


def _comment_text(text: str) -> str:
    """TOML comments may hold tabs but no other control character."""
    return "".join(ch if ch == "\t" or (ord(ch) >= 0x20 and ord(ch) != 0x7F) else " "
                   for ch in text)


def _no_none(value: object, path: str = "") -> None:
    if value is None:
        raise ValueError(f"TOML has no null value ({path or 'the document'}); drop None entries "
                         "before writing.")
    if isinstance(value, dict):
        for k, v in value.items():
            _no_none(v, f"{path}.{k}" if path else str(k))
    elif isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            _no_none(v, f"{path}[{i}]")


def dumps_toml(doc: Mapping[str, Any], header: list[str] | None = None) -> str:
    """A JSON-like tree as a TOML document, by tomli-w, after ``# `` comment lines ``header``.

    Floats are written so that they read back to the same double (``inf`` and ``nan``
    included); ``None`` has no TOML form and is refused (``ValueError``).
    """
    _no_none(doc)
    lines = [("# " + _comment_text(ln)).rstrip() for ln in header or []]
    text = tomli_w.dumps(dict(doc), indent=4)
    return ("\n".join(lines) + "\n\n" if lines else "") + text


def render(gains: GainsDocument, fmt: ExportFormat, name: str = DEFAULT_NAME,
           check: ExportCheck | None = None, smc_linear: bool = False) -> str:
    """The text of one export of the gains document.

    Parameters
    ----------
    gains : GainsDocument
        A validated gains document (:func:`optnano.export.load_gains`).
    fmt : ExportFormat
        The format.
    name : str
        The controller's name: the C identifiers' prefix, and ``name`` in the other formats.
    check : ExportCheck, optional
        What export re-verified (stated in the C header, CSV and TOML comments, and under
        ``checked`` in JSON/TOML).
    smc_linear : bool
        For an ``smc`` document in C: the linear equivalent's sections (True) instead of the
        sliding-mode law (:mod:`optnano.export.c_smc`, the default).

    Raises
    ------
    InputError
        If ``name`` is not a valid C identifier.
    """
    validate_c_name(name)
    if fmt is ExportFormat.C:
        if gains.structure == "smc" and not smc_linear:
            return render_smc_header(gains, name, check)
        return render_c_header(gains, name, check)
    if fmt is ExportFormat.CSV:
        return _csv(gains, name, check)
    doc = coefficient_document(gains, name)
    if check is not None:
        doc["checked"] = {"sections": check.sections,
                          "sections_match": check.sections_match is not False,
                          "margins_reverified": [m.plant for m in check.margins],
                          "margins_not_checked": list(check.missing),
                          "warnings": list(check.warnings)}
    if fmt is ExportFormat.JSON:
        return _json_text(doc) + "\n"
    if fmt is ExportFormat.TOML:
        return dumps_toml(doc, header=describe_lines(gains, name, check))
    raise InputError(f"unknown export format {fmt!r}.")  # pragma: no cover - enum is closed


@dataclass(frozen=True)
class ExportResult:
    """What :func:`export_gains` wrote.

    Attributes
    ----------
    path : Path
        The output file.
    format : ExportFormat
    name : str
    n_sections : int
    ts_s : float
        Sample time, s.
    check : ExportCheck or None
        What was re-verified before writing.
    law : str
        What a C header runs: ``sections`` (the discrete sections) or ``smc`` (the
        sliding-mode law itself).
    """

    path: Path
    format: ExportFormat
    name: str
    n_sections: int
    ts_s: float
    check: ExportCheck | None = None
    law: str = "sections"

    @property
    def warnings(self) -> tuple[str, ...]:
        """What the user must know about the exported controller (empty: nothing)."""
        return self.check.warnings if self.check is not None else ()

    def to_dict(self) -> dict[str, object]:
        """A plain summary (for ``--json``)."""
        out: dict[str, object] = {"out": str(self.path), "format": self.format.value,
                                  "name": self.name, "n_sections": self.n_sections,
                                  "ts_s": self.ts_s}
        if self.format is ExportFormat.C:
            out["law"] = self.law
        if self.check is not None:
            out["checked"] = {"sections": self.check.sections,
                              "margins_reverified": [m.plant for m in self.check.margins],
                              "margins_not_checked": list(self.check.missing),
                              "warnings": list(self.check.warnings)}
        return out


def export_gains(gains_path: str | os.PathLike[str], out: str | os.PathLike[str],
                 fmt: ExportFormat | None = None, name: str = DEFAULT_NAME,
                 plants: Mapping[str, Any] | None = None,
                 smc_linear: bool = False) -> ExportResult:
    """Read a gains document and write one export of it atomically.

    Parameters
    ----------
    gains_path : path-like
        The gains document (``optnano.gains/1``).
    out : path-like
        The output file; replaced atomically, left untouched on any error.
    fmt : ExportFormat, optional
        The format; by default from the suffix of ``out``.
    name : str
        The controller's name (a C identifier).
    plants : mapping, optional
        Plant name (as the gains document's margins record it) -> plant model, to re-check
        the margins on; names not given are looked up as model documents beside the gains.
    smc_linear : bool
        An ``smc`` document's C header runs its linear equivalent's sections, not the
        sliding-mode law (refused for another structure).

    Raises
    ------
    InputError
        Bad name, unknown format, output not writable or the same file as the input.
    ModelError
        An invalid gains document (a subclass of :class:`InputError`).
    """
    return export_many(gains_path, [(out, fmt)], name, plants, smc_linear)[0]


def export_many(gains_path: str | os.PathLike[str] | Mapping[str, Any],
                targets: Sequence[tuple[str | os.PathLike[str], ExportFormat | None]],
                name: str = DEFAULT_NAME,
                plants: Mapping[str, Any] | None = None,
                smc_linear: bool = False,
                verified: Sequence[Any] | None = None) -> list[ExportResult]:
    """Read a gains document once, re-verify it once, and write every export of it.

    Parameters
    ----------
    gains_path : path-like or mapping
        The gains document (``optnano.gains/1``): its file, or the document itself (what
        ``optnano run``'s tune step hands on, named ``gains.json`` in messages).
    targets : sequence of (path-like, ExportFormat or None)
        The output files and their formats (None: from the file's suffix), written in this
        order, each atomically.  Every path is checked writable before anything is written.
    name, plants, smc_linear
        As for :func:`export_gains`.
    verified : sequence of LoopMargins, optional
        The margins of the document's controller on ``plants`` as the tuner verified them in
        this process (``optnano run`` hands on its tune step's): taken as the re-verification
        (:func:`optnano.export.recheck.check_gains`).

    Raises
    ------
    InputError, ModelError
        As for :func:`export_gains`; no file is written then.
    """
    validate_c_name(name)
    doc = gains_path if isinstance(gains_path, Mapping) else None
    src = Path("gains.json") if doc is not None else Path(gains_path)  # type: ignore[arg-type]
    outs: list[tuple[Path, ExportFormat]] = []
    for out, fmt in targets:
        fmt = fmt if fmt is not None else format_from_suffix(out)
        refuse_other_suffix(out, fmt)
        out_path = check_writable(out)
        if doc is None and out_path.exists() and src.exists() and os.path.samefile(out_path, src):
            raise InputError(f"{out_path}: is the gains document itself; choose another output "
                             "path.")
        outs.append((out_path, fmt))
    gains = (gains_from_dict(doc, source=str(src), need_discrete=True) if doc is not None
             else load_gains(src, need_discrete=True))
    if smc_linear and gains.structure != "smc":
        raise InputError(f"{src}: smc_linear asks for an smc document's linear equivalent; this "
                         f"document's structure is {gains.structure!r}.")
    check = check_gains(gains, plants, verified)  # once: every format documents the same re-verification
    texts = [render(gains, fmt, name, check, smc_linear) for _, fmt in outs]
    law = "smc" if gains.structure == "smc" and not smc_linear else "sections"
    results = []
    for (out_path, fmt), text in zip(outs, texts):
        atomic_write(out_path, text)
        results.append(ExportResult(path=out_path, format=fmt, name=name,
                                    n_sections=gains.n_sections, ts_s=gains.ts_s, check=check,
                                    law=law))
    return results

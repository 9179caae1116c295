"""optnano.export: a gains document to a C99 header, or to JSON, TOML and CSV coefficient files.

>>> from optnano.export import load_gains, render, ExportFormat
>>> gains = load_gains("gains.json")                       # doctest: +SKIP
>>> header = render(gains, ExportFormat.C, "xy_ctrl")      # doctest: +SKIP

or, reading and writing in one call, ``export_gains("gains.json", "ctrl.h")``.
"""

from optnano.export.c_header import DEFAULT_NAME, c_double, render_c_header, validate_c_name
from optnano.export.document import COEFFICIENTS_SCHEMA, coefficient_document, describe_lines
from optnano.export.formats import (
    CSV_COLUMNS,
    ExportFormat,
    ExportResult,
    dumps_toml,
    export_gains,
    export_many,
    format_from_suffix,
    render,
)
from optnano.gains import GainsDocument, Margin, gains_from_dict, load_gains
from optnano.linsys.sos import check_section_stable, section_poles, validate_sos

__all__ = [
    "DEFAULT_NAME", "COEFFICIENTS_SCHEMA", "CSV_COLUMNS", "ExportFormat", "ExportResult",
    "GainsDocument", "Margin", "load_gains", "gains_from_dict", "render", "export_gains",
    "export_many",
    "format_from_suffix", "render_c_header", "validate_c_name", "c_double",
    "coefficient_document", "describe_lines", "validate_sos", "section_poles",
    "check_section_stable", "dumps_toml",
]

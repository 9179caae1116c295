"""Helpers shared by the command modules: output, JSON summaries, progress."""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

from optnano.jsonable import to_jsonable

__all__ = ["add_common_options", "emit_json", "progress", "to_jsonable", "Formatter",
           "positive_int", "positive_float"]


class Formatter(argparse.RawDescriptionHelpFormatter, argparse.ArgumentDefaultsHelpFormatter):
    """Help text that keeps the examples' line breaks and shows defaults."""


def positive_int(text: str) -> int:
    """An argparse type: a whole number >= 1, also written ``1e3`` (``--starts 0`` is refused)."""
    try:
        number = float(text)
        value = int(number)
        if value != number:
            raise ValueError(text)
    except (ValueError, OverflowError):
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1 (received {text!r})") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1 (received {text!r})")
    return value


def positive_float(text: str) -> float:
    """An argparse type: a finite number > 0 (``--fmin -5`` is refused with exit 2)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number > 0 (received {text!r})") from None
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"expected a finite number > 0 (received {text!r})")
    return value


def add_common_options(parser: argparse.ArgumentParser, out_help: str | None = None) -> None:
    """Add ``-o/--out``, ``--json`` and ``--debug`` to a command's parser."""
    if out_help is not None:
        parser.add_argument("-o", "--out", metavar="PATH", help=out_help)
    parser.add_argument("--json", action="store_true",
                        help="print a machine-readable summary on stdout")
    parser.add_argument("--debug", action="store_true",
                        help="show a Python traceback on errors")


def emit_json(summary: dict[str, Any]) -> None:
    """Print ``summary`` as JSON on stdout."""
    sys.stdout.write(json.dumps(to_jsonable(summary), indent=2) + "\n")


def progress(message: str) -> None:
    """Show a progress line on stderr when it is a terminal."""
    if sys.stderr.isatty():
        sys.stderr.write(message + "\n")
        sys.stderr.flush()

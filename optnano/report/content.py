"""The report's content as plain data: sections of paragraphs, tables, figures and code.

The HTML and the PDF are two renderings of the same :class:`Report`: what one shows, the other
shows.  Figures are kept as a drawing function and a size, so each renderer draws them where it
wants (inline SVG; a region of an A4 page).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, Union

__all__ = ["Para", "TableBlock", "FigureBlock", "Code", "Section", "Report", "Block", "fmt"]


@dataclass
class Para:
    """A paragraph; ``kind`` is ``""``, ``"note"`` (smaller, grey) or ``"warn"``."""

    text: str
    kind: str = ""


@dataclass
class TableBlock:
    """A table: header cells, rows of cells; ``flagged`` rows are highlighted (assumed values,
    unstable loops), ``flag_label`` says what the highlight means."""

    header: list[str]
    rows: list[list[str]]
    caption: str = ""
    flagged: list[bool] = field(default_factory=list)
    flag_label: str = ""
    key: str = ""


@dataclass
class FigureBlock:
    """A figure: ``draw(fig=None | figure | sub-figure) -> figure`` and its natural size in
    inches."""

    key: str
    caption: str
    draw: Callable[..., Any]
    width_in: float
    height_in: float
    number: int = 0


@dataclass
class Code:
    """Preformatted text (an exported file)."""

    text: str
    caption: str = ""


Block = Union[Para, TableBlock, FigureBlock, Code]


@dataclass
class Section:
    """A titled section of blocks."""

    key: str
    title: str
    blocks: list[Block] = field(default_factory=list)


@dataclass
class Report:
    """The whole report."""

    title: str
    subtitle: str
    sections: list[Section]

    def figures(self) -> list[FigureBlock]:
        """Every figure, in order."""
        return [b for s in self.sections for b in s.blocks if isinstance(b, FigureBlock)]

    def number_figures(self) -> None:
        """Number the figures 1, 2, ... in reading order."""
        for i, f in enumerate(self.figures(), 1):
            f.number = i


def fmt(v: Any, digits: int = 4, unit: str = "") -> str:
    """A number as the report prints it (``digits`` significant digits), or a dash."""
    if v is None or isinstance(v, bool):
        return "—" if v is None else ("yes" if v else "no")
    if isinstance(v, (int, float)):
        x = float(v)
        if math.isnan(x):
            return "—"
        if math.isinf(x) or abs(x) >= 1e300:
            return "∞" if x > 0 else "−∞"
        s = f"{x:.{digits}g}"
        return f"{s} {unit}" if unit else s
    return str(v)

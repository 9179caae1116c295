"""The report as a paginated A4 PDF: pages drawn by matplotlib (``PdfPages``), figures put in.

Why matplotlib and not HTML-to-PDF: the figures are matplotlib figures already, vector
graphics in both reports; no browser is needed (a wheel installed anywhere writes the PDF), and
it is fast.  Text and tables are laid out here: headings keep with what follows, tables split
between pages with their header repeated, figures never split.  A figure's region is left
empty on its page and the figure, drawn once for both reports
(:mod:`optnano.report.figrender`), is put into it afterwards (:mod:`optnano.report.pdfplace`);
the sections are the PDF's bookmarks.
"""

from __future__ import annotations

import io
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Mapping

from optnano.report.content import Code, FigureBlock, Para, Report, TableBlock
from optnano.report.corefonts import PDF_RC, core_text, quiet_font_log
from optnano.report.figbase import rc
from optnano.report.pdfplace import Placement, place_figures
from optnano.report.textwrap import min_width as _min_width
from optnano.report.textwrap import wrap as _wrap

if TYPE_CHECKING:
    from optnano.report.figrender import RenderedFigure

__all__ = ["render_pdf", "render_pages", "PAGE_W_IN", "PAGE_H_IN"]

PAGE_W_IN, PAGE_H_IN = 8.27, 11.69
MARGIN_IN = 0.6
TEXT_W_IN = PAGE_W_IN - 2 * MARGIN_IN
_CHAR_EM = 0.54  # mean advance of a Helvetica character (digits 0.556), in em, for wrapping
_FLAG = "#fff3c4"


def _chars(width_in: float, size_pt: float, mono: bool = False) -> int:
    return max(int(width_in * 72 / (size_pt * (0.61 if mono else _CHAR_EM))), 8)


#: line step in font sizes: every line of page text is drawn this far below the previous one
#: (:meth:`_Pager.text`), the line height the layout reserves
_LINESPACING = 1.32


#: a line's baseline below its top, in font sizes (Helvetica's ascender, AFM: 718/1000 em)
_ASCENT_EM = 0.718


def _line_h(size_pt: float) -> float:
    return size_pt * _LINESPACING / 72


@dataclass
class _Pager:
    pdf: Any
    footer: str
    page: Any = None
    y: float = 0.0  # inches from the top of the page
    n: int = 0
    outline: list[tuple[str, int]] = field(default_factory=list)  # (title, 0-based page)
    placements: list[Placement] = field(default_factory=list)

    def new_page(self) -> None:
        from matplotlib.figure import Figure

        self.flush()
        self.page = Figure(figsize=(PAGE_W_IN, PAGE_H_IN), dpi=100)
        self.n += 1
        self.y = MARGIN_IN
        self.text(MARGIN_IN, PAGE_H_IN - 0.35, f"{self.footer} · page {self.n}", 6.5, color="0.45")

    def flush(self) -> None:
        if self.page is not None:
            self.pdf.savefig(self.page)
            self.page = None

    def room(self) -> float:
        return PAGE_H_IN - MARGIN_IN - self.y

    def need(self, h: float) -> None:
        if self.page is None or self.room() < h:
            self.new_page()

    def text(self, x_in: float, y_top_in: float, s: str, size: float, **kw: Any) -> None:
        """Page text (not figure text) at inches from the top-left: one artist per line, the
        lines a layout line height (:func:`_line_h`) apart, each on its baseline.

        Not one multi-line artist: matplotlib steps the lines of a core-font text by each
        line's own glyph extents, unevenly (a contents line "7. The seed's figures beside
        this run's" came 3 pt lower and ran into the next), and aligning each line's top
        would shift lines by their tallest glyph."""
        mono = kw.pop("family", None) is not None
        kw.pop("linespacing", None)
        kw.setdefault("weight", "medium")  # the core fonts' regular weight is called medium
        h = _line_h(size)
        for i, line in enumerate(s.split("\n")):
            if not line.strip():
                continue
            base = y_top_in + i * h + _ASCENT_EM * size / 72
            self.page.text(x_in / PAGE_W_IN, 1 - base / PAGE_H_IN, core_text(line),
                           fontsize=size, va="baseline", ha="left",
                           family="monospace" if mono else "sans-serif", **kw)

    def lines(self, lines: list[str], size: float, x_in: float = MARGIN_IN, **kw: Any) -> None:
        """Lines of text from the cursor on, across pages."""
        h = _line_h(size)
        while lines:
            self.need(h)
            fit = max(int(self.room() / h), 1)
            chunk, lines = lines[:fit], lines[fit:]
            self.text(x_in, self.y, "\n".join(chunk), size, **kw)
            self.y += h * len(chunk)


def _table_widths(t: TableBlock) -> tuple[float, list[int]]:
    """The font size (6.8 pt, smaller down to 5.6 pt when a wide table needs it) and the
    columns' widths in characters: the widest column is narrowed first, but none below its
    longest unbreakable word, so that names are not cut in the middle."""
    ncol = len(t.header)
    col = [[t.header[j]] + [r[j] for r in t.rows if j < len(r)] for j in range(ncol)]
    natural = [max(len(c) for c in cells) for cells in col]
    floor = [min(_min_width(cells), natural[j]) for j, cells in enumerate(col)]
    for size in (6.8, 6.4, 6.0, 5.6):
        if sum(floor) <= _chars(TEXT_W_IN, size) - 2 * ncol:
            break
    total_chars = _chars(TEXT_W_IN, size) - 2 * ncol
    widths = list(natural)
    while sum(widths) > total_chars:  # narrow the widest column that can still give
        free = [j for j in range(ncol) if widths[j] > max(floor[j], 6)]
        if not free:
            break
        j = max(free, key=lambda k: widths[k])
        widths[j] -= 1
    return size, widths


def _table(p: _Pager, t: TableBlock) -> None:
    size, widths = _table_widths(t)
    ncol = len(t.header)
    scale = TEXT_W_IN / max(sum(widths) + 2 * ncol, 1)
    xs = [MARGIN_IN]
    for w in widths[:-1]:
        xs.append(xs[-1] + (w + 2) * scale)
    lh = _line_h(size)
    cap = _wrap(t.caption + (f" (highlighted: {t.flag_label})" if t.flag_label and any(t.flagged) else ""),
                _chars(TEXT_W_IN, 7.5))

    def header() -> None:
        cells = [_wrap(h, widths[j]) for j, h in enumerate(t.header)]
        h = max(len(c) for c in cells) * lh + 0.04
        for j, c in enumerate(cells):
            p.text(xs[j], p.y, "\n".join(c), size, weight="bold")
        p.y += h
        p.page.add_artist(_rule(p.y - 0.02))

    head_n = max(len(_wrap(h, widths[j])) for j, h in enumerate(t.header))
    first_n = max([len(_wrap(v, widths[j])) for j, v in enumerate(t.rows[0][:ncol])] or [1]) if t.rows else 1
    # the caption, the header and at least the first row on one page: no header left alone
    p.need(len(cap) * _line_h(7.5) + 0.03 + (head_n + first_n) * lh + 0.1)
    p.lines(cap, 7.5, color="0.35")
    p.y += 0.03
    header()
    for i, row in enumerate(t.rows):
        cells = [_wrap(row[j] if j < len(row) else "", widths[j]) for j in range(ncol)]
        n = max(len(c) for c in cells)
        if p.room() < n * lh:
            p.new_page()
            header()
        if i < len(t.flagged) and t.flagged[i]:
            p.page.add_artist(_band(p.y - 0.01, n * lh))
        for j, c in enumerate(cells):
            if any(c):
                p.text(xs[j], p.y, "\n".join(c), size)
        p.y += n * lh
    p.y += 0.15


def _rule(y_in: float) -> Any:
    from matplotlib.lines import Line2D

    y = 1 - y_in / PAGE_H_IN
    return Line2D([MARGIN_IN / PAGE_W_IN, 1 - MARGIN_IN / PAGE_W_IN], [y, y], lw=0.5, color="0.6")


def _band(y_in: float, h_in: float) -> Any:
    from matplotlib.patches import Rectangle

    return Rectangle((MARGIN_IN / PAGE_W_IN, 1 - (y_in + h_in) / PAGE_H_IN), TEXT_W_IN / PAGE_W_IN,
                     h_in / PAGE_H_IN, color=_FLAG, lw=0, zorder=-1)


def _figure(p: _Pager, f: FigureBlock) -> None:
    """Room for the figure (scaled to the text width if wider), its caption below; the figure
    itself is put in afterwards (:func:`optnano.report.pdfplace.place_figures`)."""
    cap = _wrap(f"Figure {f.number}. {f.caption}", _chars(TEXT_W_IN, 7.5))
    w = min(f.width_in, TEXT_W_IN)
    h = f.height_in * w / f.width_in
    p.need(h + len(cap) * _line_h(7.5) + 0.1)
    p.placements.append(Placement(f.key, p.n - 1, MARGIN_IN + (TEXT_W_IN - w) / 2, p.y, w, h))
    p.y += h + 0.05
    p.lines(cap, 7.5, color="0.3")
    p.y += 0.15


def _block(p: _Pager, b: Any) -> None:
    if isinstance(b, Para):
        size = 7.8 if b.kind == "note" else 8.5
        color = "0.35" if b.kind == "note" else ("#8b1a1a" if b.kind == "warn" else "0.1")
        p.lines(_wrap(b.text, _chars(TEXT_W_IN, size)), size, color=color)
        p.y += 0.08
    elif isinstance(b, TableBlock):
        _table(p, b)
    elif isinstance(b, FigureBlock):
        _figure(p, b)
    elif isinstance(b, Code):
        if b.caption:
            p.lines(_wrap(b.caption, _chars(TEXT_W_IN, 7.8)), 7.8, color="0.35")
        # code: 5.6 pt monospace, long lines broken at whitespace (continuations indented)
        lines = [seg for ln in b.text.expandtabs(4).splitlines()
                 for seg in _wrap(ln, _chars(TEXT_W_IN, 5.6, True), indent="    ")]
        p.lines(lines, 5.6, family="DejaVu Sans Mono")
        p.y += 0.15
    else:
        raise TypeError(f"unknown report block {type(b).__name__}")


def render_pdf(report: Report, figures: Mapping[str, RenderedFigure] | None = None) -> bytes:
    """The whole report as PDF bytes (A4 portrait).

    Parameters
    ----------
    report : Report
        The report.
    figures : mapping, optional
        Its figures already drawn (figure key -> :class:`RenderedFigure`); the others are
        drawn here.
    """
    from optnano.report.figrender import render_figures

    pages, placements, outline = render_pages(report)
    drawn = render_figures(report.figures(), figures)
    return place_figures(pages, placements, {k: v.pdf for k, v in drawn.items()}, PAGE_H_IN,
                         outline)


def render_pages(report: Report) -> tuple[bytes, list[Placement], list[tuple[str, int]]]:
    """The report's pages with the figures' regions left empty: the PDF, where each figure
    goes, and the sections' first pages (0-based) for the outline."""
    params = rc()
    params.update(PDF_RC)
    with quiet_font_log():
        return _render(report, params)


def _render(report: Report, params: Any) -> tuple[bytes, list[Placement], list[tuple[str, int]]]:
    import matplotlib
    from matplotlib.backends.backend_pdf import PdfPages

    buf = io.BytesIO()
    with matplotlib.rc_context(params), PdfPages(buf, metadata={"Title": report.title,
                                                               "Creator": "optnano"}) as pdf:
        p = _Pager(pdf, report.title)
        p.new_page()
        p.lines(_wrap(report.title, _chars(TEXT_W_IN, 15)), 15, weight="bold")
        p.lines(_wrap(report.subtitle, _chars(TEXT_W_IN, 8.5)), 8.5, color="0.35")
        p.y += 0.1
        p.lines([f"{i}. {s.title}" for i, s in enumerate(report.sections, 1)], 8.5)
        p.y += 0.2
        for i, s in enumerate(report.sections, 1):
            p.need(0.45 + 1.2)
            p.outline.append((f"{i}. {s.title}", p.n - 1))
            p.text(MARGIN_IN, p.y, f"{i}. {s.title}", 12.5, weight="bold")
            p.y += 0.3
            p.page.add_artist(_rule(p.y - 0.04))
            p.y += 0.06
            for b in s.blocks:
                _block(p, b)
        p.flush()
    return buf.getvalue(), p.placements, p.outline

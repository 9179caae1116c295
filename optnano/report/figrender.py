"""Each report figure drawn once, for both reports: SVG for the HTML, PDF for the PDF.

A figure is built once (its axes, ticks and texts: most of its cost) and saved twice, first as
SVG in the report's settings, then, its texts spelled in the PDF core fonts' encoding, as a
one-page PDF that :mod:`optnano.report.pdfplace` puts into its region of a page.  Building it
once instead of once per report takes about a third less time, and a :class:`RenderedFigure` is
plain text and bytes: it can be drawn in any process, as soon as its data exist (``optnano run``
draws the design and trajectory figures while the simulations run) and sent where the reports
are written.
"""

from __future__ import annotations

import io
import re
from dataclasses import dataclass
from typing import Iterable, Mapping

from optnano.report.content import FigureBlock
from optnano.report.corefonts import PDF_RC, core_texts, quiet_font_log
from optnano.report.figreplay import svg_and_pdf

__all__ = ["RenderedFigure", "render_figure", "render_figures", "compact_svg"]


@dataclass(frozen=True)
class RenderedFigure:
    """One figure in both forms.

    Attributes
    ----------
    key : str
        The figure's key (:attr:`FigureBlock.key`).
    svg : str
        An inline ``<svg>`` element (no XML prolog), coordinates rounded to 1/100 pt.
    pdf : bytes
        A one-page PDF of the figure at its natural size (core fonts, not embedded).
    width_in, height_in : float
        Its natural size, inches.
    png : bytes or None
        The figure as PNG, when asked for (``optnano run``'s ``fit.png`` and ``loop.png``).
    """

    key: str
    svg: str
    pdf: bytes
    width_in: float
    height_in: float
    png: bytes | None = None


def render_figure(block: FigureBlock, png_dpi: float | None = None) -> RenderedFigure:
    """Draw ``block`` once and save it as SVG and as PDF (and as PNG at ``png_dpi`` dots per
    inch if given)."""
    import matplotlib

    from optnano.report.figbase import rc

    svg_rc = rc()
    svg_rc["svg.hashsalt"] = f"optnano-fig-{block.key}"  # ids unique to each inline figure
    pdf_rc = rc()
    pdf_rc.update(PDF_RC)
    with quiet_font_log():
        with matplotlib.rc_context(svg_rc):
            fig = block.draw(fig=None)
        svg, pdf = svg_and_pdf(fig, svg_rc, pdf_rc)  # one drawing for both, where it can
        png = None
        if png_dpi is not None:
            with matplotlib.rc_context(svg_rc):
                raster = io.BytesIO()
                fig.savefig(raster, format="png", dpi=png_dpi)
                png = raster.getvalue()
        if pdf is None:  # the same artists, drawn again by the PDF writer
            with matplotlib.rc_context(pdf_rc):
                core_texts(fig)
                data = io.BytesIO()
                fig.savefig(data, format="pdf", metadata={"CreationDate": None})
                pdf = data.getvalue()
    width, height = (float(v) for v in fig.get_size_inches())
    return RenderedFigure(block.key, compact_svg(svg), pdf, width, height, png)


def render_figures(blocks: Iterable[FigureBlock],
                   done: Mapping[str, RenderedFigure] | None = None,
                   png: Mapping[str, float] | None = None) -> dict[str, RenderedFigure]:
    """Every figure of ``blocks`` not already in ``done`` (by key), drawn now; with those of
    ``done`` that ``blocks`` name.  ``png``: figure key -> dots per inch of the figures also
    wanted as PNG."""
    have = dict(done or {})
    dpi = dict(png or {})
    out: dict[str, RenderedFigure] = {}
    for b in blocks:
        out[b.key] = have[b.key] if b.key in have else render_figure(b, dpi.get(b.key))
    return out


_NUMBER = re.compile(r"(-?\d+\.\d{2})\d+")


def compact_svg(text: str) -> str:
    """matplotlib's SVG without its XML prolog and metadata, path coordinates rounded to
    1/100 pt (a third of the bytes; 1/7200 inch is far below what a screen or printer
    shows)."""
    text = text[text.index("<svg"):]
    text = re.sub(r"\s*<metadata>.*?</metadata>", "", text, count=1, flags=re.S)

    def path(m: "re.Match[str]") -> str:
        return ' d="' + _NUMBER.sub(r"\1", m.group(1)).replace("\n", " ") + '"'

    text = re.sub(r' d="([^"]*)"', path, text)
    return re.sub(r' (x|y)="(-?\d+\.\d{2})\d+"', r' \1="\2"', text)

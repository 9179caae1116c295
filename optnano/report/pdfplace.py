"""Figures put into the regions of the report's pages that were left for them (pypdf).

The report's pages are drawn by matplotlib without their figures; each figure is a one-page
PDF of its own (:class:`optnano.report.figrender.RenderedFigure`).  Here each figure's page
becomes a form XObject (its content stream and resources copied as they are: nothing is
decoded or parsed), drawn on its page scaled into its region; the sections become the PDF's
outline (bookmarks).  pypdf's ``merge_transformed_page`` does the same by parsing and rewriting
every content stream: 40 times slower for a report's eight figures.
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from typing import Any, Mapping, Sequence, cast

from optnano.errors import ModelError

__all__ = ["Placement", "place_figures"]

_PT = 72.0  # points per inch


@dataclass(frozen=True)
class Placement:
    """Where one figure goes: ``page`` (0-based), its region's left edge and top edge from the
    page's top-left corner, its width and height, inches.  A figure is scaled to fit inside
    its region (centred across it): one drawn taller than its block declared would otherwise
    cover the caption under it."""

    key: str
    page: int
    left_in: float
    top_in: float
    width_in: float
    height_in: float


def _form(writer: Any, figure_pdf: bytes, key: str) -> tuple[Any, float, float]:
    """The figure's page as a form XObject of ``writer``: its reference, width and height, pt."""
    from pypdf import PdfReader
    from pypdf.generic import ArrayObject, DictionaryObject, FloatObject, IndirectObject, NameObject

    page = PdfReader(io.BytesIO(figure_pdf)).pages[0]
    contents = page.raw_get("/Contents")
    if not isinstance(contents, IndirectObject):  # matplotlib writes one stream, by reference
        raise ModelError(f"figure {key}: its PDF page has no single content stream.")
    ref = contents.clone(writer)  # type: ignore[arg-type]
    form = cast(DictionaryObject, ref.get_object())
    width, height = float(page.mediabox.width), float(page.mediabox.height)
    form[NameObject("/Type")] = NameObject("/XObject")
    form[NameObject("/Subtype")] = NameObject("/Form")
    form[NameObject("/BBox")] = ArrayObject([FloatObject(0), FloatObject(0), FloatObject(width),
                                             FloatObject(height)])
    form[NameObject("/Resources")] = page["/Resources"].clone(writer)  # type: ignore[arg-type]
    return ref, width, height


def place_figures(pages_pdf: bytes, placements: Sequence[Placement],
                  figures: Mapping[str, bytes], page_height_in: float,
                  outline: Sequence[tuple[str, int]] = ()) -> bytes:
    """``pages_pdf`` with every figure of ``placements`` drawn into its region.

    Parameters
    ----------
    pages_pdf : bytes
        The report's pages, regions left empty.
    placements : sequence of Placement
        Where each figure goes.
    figures : mapping
        Figure key -> that figure's one-page PDF.
    page_height_in : float
        The pages' height, inches (PDF coordinates start at the bottom).
    outline : sequence of (title, page)
        Bookmarks: a title and its 0-based page.
    """
    from pypdf import PdfReader, PdfWriter
    from pypdf.generic import ContentStream, DictionaryObject, NameObject

    writer = PdfWriter(clone_from=PdfReader(io.BytesIO(pages_pdf)))
    by_page: dict[int, list[Placement]] = {}
    for pl in placements:
        by_page.setdefault(pl.page, []).append(pl)
    for n, items in by_page.items():
        page = writer.pages[n]
        resources = cast(DictionaryObject, page["/Resources"].get_object())
        if "/XObject" not in resources:
            resources[NameObject("/XObject")] = DictionaryObject()
        xobjects = cast(DictionaryObject, resources["/XObject"].get_object())
        old = page.get_contents()
        ops = [old.get_data() if old is not None else b""]
        for i, pl in enumerate(items):
            ref, width, height = _form(writer, figures[pl.key], pl.key)
            name = f"/OptnanoFigure{n}x{i}"
            xobjects[NameObject(name)] = ref
            s = min(pl.width_in * _PT / width, pl.height_in * _PT / height)
            left = pl.left_in * _PT + (pl.width_in * _PT - width * s) / 2
            bottom = (page_height_in - pl.top_in) * _PT - height * s
            ops.append(f"\nq {s:.6f} 0 0 {s:.6f} {left:.3f} {bottom:.3f} cm "
                       f"{name} Do Q\n".encode("ascii"))
        stream = ContentStream(None, writer)
        stream.set_data(b"".join(ops))
        page.replace_contents(stream)
        page.compress_content_streams()
    for title, n in outline:
        writer.add_outline_item(title=title, page_number=n)
    if outline:  # a viewer opens with the bookmarks shown (else they sit in a closed panel)
        writer.page_mode = "/UseOutlines"
    out = io.BytesIO()
    writer.write(out)
    return out.getvalue()

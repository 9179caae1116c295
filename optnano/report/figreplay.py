"""A figure drawn once for both reports: the SVG writer's drawing recorded, replayed into PDF.

Drawing a matplotlib figure walks every artist (axes, ticks, texts, lines): most of a report
figure's cost, the same for every output format.  :func:`svg_and_pdf` draws the figure once,
into matplotlib's SVG writer through :class:`_Recorder`, a renderer that passes every call on
and keeps the drawing calls (paths, markers, path collections, texts) with a copy of their
graphics state; the PDF is then written from those calls by matplotlib's PDF renderer, without
walking the artists again.

Only the texts depend on the writer: the SVG's are laid out with its font (DejaVu Sans), the
PDF's in the core fonts (Helvetica, :mod:`optnano.report.corefonts`).  Each text is placed in
the PDF as matplotlib's PDF writer would place it, from the text artist itself
(:func:`_pdf_text_position`: its anchor, alignment and rotation, laid out in the PDF's font,
its characters spelled in the core fonts' encoding).  What the SVG pass sized from its
font's metrics (legend frames, the distance of an axis label from its tick labels) keeps the
SVG's sizes, a few tenths of a point from what the PDF writer alone would give.

A figure the recorder does not cover (images, rasterised or shaded parts, TeX) is drawn again
by the PDF writer, as before.  The renderer is given a text of several lines line by line,
without its artist: those artists (titles, notes) are marked while the SVG is drawn.
"""

from __future__ import annotations

import io
from typing import Any, Callable

__all__ = ["svg_and_pdf"]

Call = tuple[str, Any, tuple[Any, ...], dict[str, Any]]


class _Unsupported(Exception):
    """A drawing call the replay does not cover (the figure is drawn again instead)."""


class _Recorder:
    """A renderer that passes every call on to ``inner`` and records the drawing calls."""

    def __init__(self, inner: Any) -> None:
        self._inner = inner
        self.calls: list[Call] = []
        self.unsupported: str | None = None
        #: the text of several lines being drawn (see :func:`_marked`), and its next line
        self.current: Any = None
        self.line = 0
        #: the legend being drawn (see :func:`_live`): its calls are not kept
        self.live: Any = None

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)

    def _keep(self, name: str, gc: Any, args: tuple[Any, ...],
              kwargs: dict[str, Any] | None = None) -> None:
        from matplotlib.backend_bases import GraphicsContextBase

        if self.live is not None:
            return
        state = GraphicsContextBase()
        state.copy_properties(gc)
        self.calls.append((name, state, args, kwargs or {}))

    def draw_path(self, gc: Any, path: Any, transform: Any, rgbFace: Any = None) -> None:
        self._keep("draw_path", gc, (path, transform, rgbFace))
        self._inner.draw_path(gc, path, transform, rgbFace)

    def draw_markers(self, gc: Any, marker_path: Any, marker_trans: Any, path: Any, trans: Any,
                     rgbFace: Any = None) -> None:
        self._keep("draw_markers", gc, (marker_path, marker_trans, path, trans, rgbFace))
        self._inner.draw_markers(gc, marker_path, marker_trans, path, trans, rgbFace)

    def draw_path_collection(self, gc: Any, *args: Any, **kwargs: Any) -> None:
        self._keep("draw_path_collection", gc, args, kwargs)
        self._inner.draw_path_collection(gc, *args, **kwargs)

    def draw_text(self, gc: Any, x: float, y: float, s: str, prop: Any, angle: float,
                  ismath: Any = False, mtext: Any = None) -> None:
        artist, line = mtext, 0
        if mtext is None and self.live is None:  # a line of a text of several lines: its artist
            artist, line = self.current, self.line
            self.line += 1
            if artist is None:
                self.unsupported = self.unsupported or "a text of several lines"
        self._keep("draw_text", gc, (s, prop, angle, ismath, mtext, artist, line))
        self._inner.draw_text(gc, x, y, s, prop, angle, ismath=ismath, mtext=mtext)

    def _refuse(self, what: str) -> Callable[..., Any]:
        inner = getattr(self._inner, what)

        def call(*args: Any, **kwargs: Any) -> Any:
            self.unsupported = self.unsupported or what
            return inner(*args, **kwargs)
        return call

    def draw_image(self, *args: Any, **kwargs: Any) -> Any:
        return self._refuse("draw_image")(*args, **kwargs)

    def draw_gouraud_triangles(self, *args: Any, **kwargs: Any) -> Any:
        return self._refuse("draw_gouraud_triangles")(*args, **kwargs)

    def draw_quad_mesh(self, *args: Any, **kwargs: Any) -> Any:
        return self._refuse("draw_quad_mesh")(*args, **kwargs)

    def draw_tex(self, *args: Any, **kwargs: Any) -> Any:
        return self._refuse("draw_tex")(*args, **kwargs)


def _marked(rec: _Recorder, text: Any) -> Callable[[Any], None]:
    """``text.draw`` telling ``rec`` which artist the lines it draws belong to (the renderer
    is given a text of several lines line by line, without its artist)."""
    draw = type(text).draw

    def marked(renderer: Any) -> None:
        rec.current, rec.line = text, 0
        try:
            draw(text, renderer)
        finally:
            rec.current = None
    return marked


def _live(rec: _Recorder, artist: Any) -> Callable[[Any], None]:
    """``artist.draw`` keeping one call, "draw the artist", in ``rec`` instead of the artist's
    own calls: the replay draws it itself, laid out in the PDF's font (a legend's frame, a
    text's box are sized from their texts)."""
    draw = type(artist).draw

    def live(renderer: Any) -> None:
        rec.calls.append(("live", None, (artist,), {}))
        rec.live = artist
        try:
            draw(artist, renderer)
        finally:
            rec.live = None
    return live


def _legends(fig: Any) -> list[Any]:
    from optnano.report.corefonts import _all_axes

    found = list(getattr(fig, "legends", []))
    for sub in getattr(fig, "subfigs", []):
        found += _legends(sub)
    return found + [a.get_legend() for a in _all_axes(fig) if a.get_legend() is not None]


def _record_svg(fig: Any, metadata: dict[str, Any]) -> tuple[str, _Recorder]:
    """The figure as SVG text (what ``fig.savefig(format="svg")`` writes) and the recorder of
    its drawing calls."""
    from matplotlib.backends.backend_mixed import MixedModeRenderer
    from matplotlib.backends.backend_svg import FigureCanvasSVG, RendererSVG

    from optnano.report.corefonts import _figure_texts

    canvas: Any = FigureCanvasSVG(fig)  # the figure's canvas, as savefig switches to it
    canvas._is_saving = True  # as savefig sets it (animated artists are drawn)
    out = io.StringIO()
    dpi = fig.dpi
    fig.dpi = 72  # the SVG's unit is the point
    try:
        width, height = fig.get_size_inches()
        rec = _Recorder(RendererSVG(width * 72, height * 72, out, image_dpi=dpi,
                                    metadata=metadata))
        renderer = MixedModeRenderer(fig, width, height, dpi, rec)
        texts = _figure_texts(fig)
        boxed = [t for t in texts if t.get_bbox_patch() is not None]
        several = [t for t in texts if "\n" in t.get_text() and t not in boxed]
        live = _legends(fig) + boxed
        for t in several:
            t.draw = _marked(rec, t)  # on these artists only, for this drawing
        for a in live:
            a.draw = _live(rec, a)
        try:
            fig.draw(renderer)
        finally:
            for a in several + live:
                del a.draw
        renderer.finalize()
    finally:
        fig.dpi = dpi
    return out.getvalue(), rec


def _pdf_text_position(mtext: Any, renderer: Any,
                       index: int = 0) -> tuple[float, float, str, Any]:
    """Where the PDF writer puts line ``index`` of text artist ``mtext`` (points), its string
    in the core fonts' encoding and whether it is mathtext: ``Text.draw``'s placement, laid
    out with ``renderer``'s fonts."""
    from optnano.report.corefonts import core_text

    text = mtext._text
    core = core_text(text) if not text.isascii() else text
    mtext._text = core  # laid out as written (the PDF's characters), then restored
    try:
        _, info, _ = mtext._get_layout(renderer)
    finally:
        mtext._text = text
    line, _, (dx, dy) = info[index]
    posx = float(mtext.convert_xunits(mtext._x))
    posy = float(mtext.convert_yunits(mtext._y))
    posx, posy = mtext.get_transform().transform((posx, posy))
    clean, ismath = mtext._preprocess_math(line)
    return dx + posx, dy + posy, clean, ismath


def _draw_live(artist: Any, renderer: Any) -> None:
    """``artist`` (a legend, a text with a box) drawn by ``renderer`` itself, its texts in the
    core fonts' encoding."""
    from matplotlib.text import Text

    from optnano.report.corefonts import core_text

    texts: list[Any] = ([artist] if isinstance(artist, Text)
                        else [*artist.get_texts(), artist.get_title()])
    kept = [t._text for t in texts]
    for t in texts:
        t._text = core_text(t._text)
    try:
        type(artist).draw(artist, renderer)
    finally:
        for t, text in zip(texts, kept):
            t._text = text


def _place_axis_labels(fig: Any, renderer: Any) -> None:
    """Each axis label where the PDF writer puts it: beside the tick labels as laid out in the
    PDF's font (the SVG's are wider)."""
    from optnano.report.corefonts import _all_axes

    for ax in _all_axes(fig):
        for axis in (ax.xaxis, ax.yaxis):
            if axis.get_visible() and axis.label.get_visible():
                axis._update_label_position(renderer)


def _replay(renderer: Any, calls: list[Call]) -> None:
    """The recorded calls, in their order, on ``renderer`` (each with its graphics state)."""
    for name, state, args, kwargs in calls:
        if name == "live":
            _draw_live(args[0], renderer)
            continue
        gc = renderer.new_gc()
        gc.copy_properties(state)
        if name == "draw_text":
            _, prop, angle, _, mtext, artist, line = args
            x, y, s, ismath = _pdf_text_position(artist, renderer, line)
            renderer.draw_text(gc, x, y, s, prop, angle, ismath=ismath, mtext=mtext)
        else:
            getattr(renderer, name)(gc, *args, **kwargs)
        gc.restore()


def _replay_pdf(fig: Any, calls: list[Call], metadata: dict[str, Any]) -> bytes:
    """A one-page PDF of the figure from the recorded calls (what ``fig.savefig(format="pdf")``
    writes, but for the texts' placement: see the module's docstring)."""
    from matplotlib.backends.backend_mixed import MixedModeRenderer
    from matplotlib.backends.backend_pdf import PdfFile, RendererPdf

    out = io.BytesIO()
    dpi = fig.dpi
    fig.dpi = 72  # as when the calls were recorded: the transforms they hold are live
    try:
        width, height = fig.get_size_inches()
        file = PdfFile(out, metadata=metadata)
        try:
            file.newPage(width, height)
            pdf = RendererPdf(file, dpi, height, width)
            renderer = MixedModeRenderer(fig, width, height, dpi, pdf)
            _place_axis_labels(fig, renderer)
            _replay(renderer, calls)
            renderer.finalize()
            file.finalize()
        finally:
            file.close()
    finally:
        fig.dpi = dpi
    return out.getvalue()


def svg_and_pdf(fig: Any, svg_rc: Any, pdf_rc: Any) -> tuple[str, bytes | None]:
    """``fig`` as SVG text (drawn in ``svg_rc``) and as a one-page PDF (in ``pdf_rc``) from the
    same drawing (see the module's docstring); None for the PDF when the figure holds what the
    replay does not cover (then draw it again for the PDF)."""
    import matplotlib

    with matplotlib.rc_context(svg_rc):
        svg, rec = _record_svg(fig, {"Date": None})
    if rec.unsupported is not None:
        return svg, None
    with matplotlib.rc_context(pdf_rc):
        return svg, _replay_pdf(fig, rec.calls, {"CreationDate": None})

"""A report figure drawn once for both reports (optnano/report/figreplay.py, issue 17): the SVG
is matplotlib's own, byte for byte; the PDF replayed from the same drawing is, byte for byte,
what matplotlib's PDF writer writes for the figure (``fig.savefig(format="pdf")`` after the
SVG, the reports' way before the replay): every path, mark and colour, every text the same
string at the same place, laid out in the core fonts, legends and text boxes sized in them."""

from __future__ import annotations

import io
import re
from typing import Any

import matplotlib
import numpy as np
import pypdf
import pytest
from matplotlib.figure import Figure

from optnano.report.corefonts import PDF_RC, core_texts, quiet_font_log
from optnano.report.figbase import rc
from optnano.report.figreplay import svg_and_pdf

_TEXT = re.compile(rb"BT\b.*?\bET", re.S)
_PLACED = re.compile(rb"BT /F\d+ ([\d.]+) Tf\s+(?:([-\d.]+) ([-\d.]+) Td|"
                     rb"([-\d. ]+) Tm\s+0 0 Td)\s+\((.*?)\) Tj ET", re.S)


def _figure(legend: bool = False, image: bool = False) -> Any:
    fig = Figure(figsize=(5.0, 3.5), dpi=100)
    ax1, ax2 = fig.subplots(1, 2)
    f = np.geomspace(1.0, 2000.0, 400)
    ax1.semilogx(f, 20 * np.log10(1 / np.abs(1 - (f / 300) ** 2 + 0.05j * f / 300)), label="|P|")
    ax1.plot(f[::40], np.zeros(10), "o", mfc="none", label="marks")
    ax1.set_title("loop\nζ ≥ 0.02 (two lines)")
    ax1.set_xlabel("frequency [Hz]")
    ax1.set_ylabel("gain [dB]")
    ax2.scatter(np.arange(8.0), np.arange(8.0) ** 2, c=np.arange(8.0), s=12)
    ax2.text(1.0, 40.0, "rotated −5 nm", rotation=30, ha="center", va="bottom")
    ax2.text(5.0, 10.0, "boxed\nnote", ha="right", bbox=dict(fc="w", ec="0.5"))
    ax2.axhline(20.0, ls="--", color="k")
    if legend:
        ax1.legend()
    if image:
        ax2.imshow(np.eye(4), extent=(0, 4, 0, 4))
    return fig


def _rcs() -> tuple[dict[str, Any], dict[str, Any]]:
    return {**rc(), "svg.hashsalt": "test"}, {**rc(), **PDF_RC}


def _reference(fig_of: Any) -> tuple[str, bytes]:
    """The figure saved twice by matplotlib itself, as the reports did before the replay."""
    svg_rc, pdf_rc = _rcs()
    with quiet_font_log():
        with matplotlib.rc_context(svg_rc):
            fig = fig_of()
            text = io.StringIO()
            fig.savefig(text, format="svg", metadata={"Date": None})
        with matplotlib.rc_context(pdf_rc):
            core_texts(fig)
            data = io.BytesIO()
            fig.savefig(data, format="pdf", metadata={"CreationDate": None})
    return text.getvalue(), data.getvalue()


def _replayed(fig_of: Any) -> tuple[str, bytes | None]:
    svg_rc, pdf_rc = _rcs()
    with quiet_font_log():
        with matplotlib.rc_context(svg_rc):
            fig = fig_of()
        return svg_and_pdf(fig, svg_rc, pdf_rc)


def _content(pdf: bytes) -> bytes:
    page = pypdf.PdfReader(io.BytesIO(pdf)).pages[0]
    return page.get_contents().get_data()  # type: ignore[union-attr]


def _texts(stream: bytes) -> dict[bytes, list[tuple[float, ...]]]:
    out: dict[bytes, list[tuple[float, ...]]] = {}
    for m in _PLACED.finditer(stream):
        where = m.group(4).split() if m.group(4) else m.group(2, 3)
        out.setdefault(m.group(5), []).append(tuple(float(v) for v in (m.group(1), *where)))
    return out


def test_the_svg_is_matplotlibs_and_the_pdf_draws_the_same_paths() -> None:
    svg0, pdf0 = _reference(_figure)
    svg, pdf = _replayed(_figure)
    assert svg == svg0  # the SVG pass is matplotlib's own, recorded on the way
    assert pdf is not None and pdf.startswith(b"%PDF")
    c0, c1 = _content(pdf0), _content(pdf)
    assert _TEXT.sub(b"", c1) == _TEXT.sub(b"", c0)  # every path, mark, colour and state
    assert pdf == pdf0  # and the texts: the whole file


def test_every_text_is_written_and_placed_as_the_pdf_writer_places_it() -> None:
    _, pdf0 = _reference(_figure)
    _, pdf = _replayed(_figure)
    assert pdf is not None
    t0, t1 = _texts(_content(pdf0)), _texts(_content(pdf))
    assert set(t1) == set(t0) and b"loop" in t1
    assert b"zeta >= 0.02 \\(two lines\\)" in t1 and b"rotated -5 nm" in t1
    for s in t0:  # the axis labels too: beside the tick labels as laid out in the PDF's font
        assert np.allclose(sorted(t1[s]), sorted(t0[s]), atol=1e-4), s


def test_a_legend_is_drawn_as_the_pdf_writer_draws_it_and_an_image_again() -> None:
    _, pdf0 = _reference(lambda: _figure(legend=True))
    _, pdf = _replayed(lambda: _figure(legend=True))
    assert pdf is not None
    c0, c1 = _content(pdf0), _content(pdf)
    assert _TEXT.sub(b"", c1) == _TEXT.sub(b"", c0)  # its frame and handles sized in the PDF's font
    t0, t1 = _texts(c0), _texts(c1)
    assert set(t1) == set(t0) and b"marks" in t1
    assert all(np.allclose(sorted(t1[s]), sorted(t0[s]), atol=1e-4) for s in t0)
    assert pdf == pdf0
    svg, none = _replayed(lambda: _figure(image=True))
    assert none is None and svg.lstrip().startswith("<?xml")  # the caller draws the PDF again


@pytest.mark.parametrize("legend", [False, True])
def test_the_report_renders_both_forms_from_one_drawing(legend: bool) -> None:
    from optnano.report.content import FigureBlock
    from optnano.report.figrender import render_figure

    block = FigureBlock("t", "caption", lambda fig=None: _figure(legend=legend), 5.0, 3.5)
    out = render_figure(block, png_dpi=50)
    assert out.svg.startswith("<svg") and out.pdf.startswith(b"%PDF")
    assert out.png is not None and out.png.startswith(b"\x89PNG")

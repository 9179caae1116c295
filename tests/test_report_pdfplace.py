"""Figures put into the PDF report's pages (optnano.report.pdfplace): read back by poppler
(pdftoppm rasterises the pages, pdftotext reads the text), not by the code that wrote them.

A figure filled with black, with a white margin of known size, is placed on a page after some
text; the dark pixels of the rasterised page must fill exactly the region the layout left for
it, scaled to the text width, and the figure's own text must be readable on that page."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from optnano.report.content import FigureBlock, Para, Report, Section
from optnano.report.pdf import MARGIN_IN, PAGE_H_IN, PAGE_W_IN, TEXT_W_IN, render_pages, render_pdf

pytestmark = pytest.mark.skipif(shutil.which("pdftoppm") is None or shutil.which("pdftotext") is None,
                                reason="poppler-utils not installed; .ci/run installs it")

WIDTH_IN, HEIGHT_IN = 8.0, 3.0  # wider than the text: placed scaled by TEXT_W_IN / 8
DPI = 50


def _black_box(fig: Any = None) -> Any:
    """A figure whose middle (0.1 .. 0.9 of each side) is black, with a label in the corner."""
    from matplotlib.figure import Figure
    from matplotlib.patches import Rectangle

    fig = fig or Figure(figsize=(WIDTH_IN, HEIGHT_IN), dpi=100)
    fig.add_artist(Rectangle((0.1, 0.1), 0.8, 0.8, transform=fig.transFigure, color="black",
                             lw=0))
    fig.text(0.01, 0.01, "placedfigurelabel", fontsize=8)
    return fig


def _report() -> Report:
    paras = [Para("Some text above the figure. " * 8) for _ in range(3)]
    return Report("placement test", "a figure after text",
                  [Section("one", "One", [*paras, FigureBlock("box", "a black box", _black_box,
                                                               WIDTH_IN, HEIGHT_IN)])])


def test_a_figure_fills_the_region_left_for_it(tmp_path: Path) -> None:
    report = _report()
    report.number_figures()
    _, placements, _ = render_pages(report)
    (pl,) = placements
    assert pl.page == 0 and pl.width_in == pytest.approx(TEXT_W_IN)
    assert pl.left_in == pytest.approx(MARGIN_IN)
    pdf = tmp_path / "r.pdf"
    pdf.write_bytes(render_pdf(report))
    subprocess.run(["pdftoppm", "-r", str(DPI), "-gray", "-f", "1", "-l", "1", str(pdf),
                    str(tmp_path / "p")], check=True)
    (png,) = tmp_path.glob("p*.pgm")
    img = _read_pgm(png)
    assert abs(img.shape[0] - PAGE_H_IN * DPI) <= 1 and abs(img.shape[1] - PAGE_W_IN * DPI) <= 1
    dark = img < 60
    # the page's dark pixels outside the text lines: the box, rows and columns where it is
    s = pl.width_in / WIDTH_IN
    top, left = pl.top_in + 0.1 * HEIGHT_IN * s, pl.left_in + 0.1 * WIDTH_IN * s
    bottom, right = pl.top_in + 0.9 * HEIGHT_IN * s, pl.left_in + 0.9 * WIDTH_IN * s
    rows = np.flatnonzero(dark.mean(axis=1) > 0.5) / DPI
    cols = np.flatnonzero(dark[int(round((top + bottom) / 2 * DPI))]) / DPI
    tol = 2.5 / DPI
    assert rows.min() == pytest.approx(top, abs=tol) and rows.max() == pytest.approx(bottom, abs=tol)
    assert cols.min() == pytest.approx(left, abs=tol) and cols.max() == pytest.approx(right, abs=tol)
    text = subprocess.run(["pdftotext", "-f", "1", "-l", "1", str(pdf), "-"], capture_output=True,
                          text=True, check=True).stdout
    assert "placedfigurelabel" in text and "Figure 1. a black box" in text


def _read_pgm(path: Path) -> np.ndarray:
    """A binary PGM (P5) as a 2-D array."""
    data = path.read_bytes()
    parts = data.split(maxsplit=4)
    assert parts[0] == b"P5"
    w, h, maxval = int(parts[1]), int(parts[2]), int(parts[3])
    assert maxval == 255
    return np.frombuffer(parts[4][: w * h], dtype=np.uint8).reshape(h, w)

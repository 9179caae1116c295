"""The report's text layout and its agreement with the run's documents: PDF lines break at
spaces or after ``_ + / , ; = -`` (never inside a name when avoidable), table columns are no
narrower than their longest unbreakable word, and the seed table (Section 7) quotes the
simulate step's seed comparison, not a recomputation over other runs."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, strategies as st

from optnano.report.content import Code, Para, Report, Section, TableBlock
from optnano.report.pdf import render_pdf
from optnano.report.rundir import RunFolder, SimRun
from optnano.report.seedfigs import seed_section
from optnano.report.textwrap import BREAK_AFTER, wrap


def test_long_names_break_after_underscore_or_plus_not_inside_words():
    assert wrap("trajectory_03_circle.csv", 16) == ["trajectory_03_", "circle.csv"]
    assert wrap("open-loop+compensation", 15) == ["open-loop+", "compensation"]
    assert wrap("the smc loop, open-loop+compensation", 20) == ["the smc loop,", "open-loop+", "compensation"]
    # a word that fits on a line of its own moves there whole
    assert wrap("files: trajectory_03_circle.csv", 26) == ["files:", "trajectory_03_circle.csv"]


def test_code_lines_break_at_whitespace_with_an_indent():
    line = "    static const double c[2] = {1032446.6688894094, -2017493.8430601936};"
    got = wrap(line, 40, indent="    ")
    assert got == ["    static const double c[2] =", "        {1032446.6688894094,",
                   "        -2017493.8430601936};"]


words = st.lists(st.text(alphabet="abcxyz_+.0", min_size=1, max_size=30), min_size=1, max_size=12)


@given(words, st.integers(min_value=4, max_value=40))
def test_wrap_keeps_every_character_and_the_width(ws, width):
    text = " ".join(ws)
    lines = wrap(text, width)
    assert all(len(ln) <= width for ln in lines)
    assert "".join(lines).replace(" ", "") == text.replace(" ", "")
    # no line starts inside a word unless the word had no break point within the width
    for a, b in zip(lines, lines[1:]):
        if a and b and f"{a} {b}" not in text and f"{a}{b}" in text and not a.endswith(("_", "+")):
            assert len(a) == width  # a hard cut happens only at a full line


def _pdf_text(tmp_path: Path, blocks: list) -> str:
    path = tmp_path / "t.pdf"
    path.write_bytes(render_pdf(Report("layout", "test", [Section("s", "Section", blocks)])))
    return subprocess.run(["pdftotext", str(path), "-"], capture_output=True, text=True,
                          check=True).stdout


@pytest.mark.skipif(shutil.which("pdftotext") is None,
                    reason="poppler-utils (pdftotext) not installed; .ci/run installs it")
def test_a_wide_tables_names_are_cut_only_after_their_break_characters(tmp_path):
    """In the PDF as pdftotext reads it back: every piece of every cell between break points
    (``_ + / , ; = -``) is on one line, so no name is cut in the middle of a word."""
    # eleven columns of controller names: wider than the page, so every column is narrowed,
    # down to its longest piece ("compensation") and no further
    row = ["open-loop+compensation"] * 10 + ["trajectory_01_poly7.csv"]
    t = TableBlock([f"column {j}" for j in range(11)], [row, row], "sims")
    text = _pdf_text(tmp_path, [t])
    lines = text.splitlines()
    for cell in row + t.header:
        for word in cell.split():
            for piece in BREAK_AFTER.split(word):
                assert any(piece in ln for ln in lines), (piece, cell)


@pytest.mark.skipif(shutil.which("pdftotext") is None,
                    reason="poppler-utils (pdftotext) not installed; .ci/run installs it")
def test_paragraphs_and_code_keep_every_character(tmp_path):
    para = " ".join(f"trajectory_{i:02d}_circle.csv" for i in range(1, 25))
    code = "    static const double c[2] = {1032446.6688894094, -2017493.8430601936};" * 2
    text = _pdf_text(tmp_path, [Para(para), Code(code, "code")])
    flat = "".join(text.split())
    assert "".join(para.split()) in flat and "".join(code.split()) in flat


def _word_boxes(path: Path) -> list[tuple[str, float, float]]:
    """(word, yMin, yMax) of every word on the first page, points from the top, by
    ``pdftotext -bbox`` (the boxes are the font's ascent and descent about each baseline)."""
    html = subprocess.run(["pdftotext", "-bbox", "-f", "1", "-l", "1", str(path), "-"],
                          capture_output=True, text=True, check=True).stdout
    pattern = r'<word xMin="[^"]+" yMin="([^"]+)" xMax="[^"]+" yMax="([^"]+)">([^<]*)</word>'
    return [(m[3], float(m[1]), float(m[2])) for m in re.finditer(pattern, html)]


@pytest.mark.skipif(shutil.which("pdftotext") is None,
                    reason="poppler-utils (pdftotext) not installed; .ci/run installs it")
def test_contents_lines_are_evenly_spaced_whatever_their_glyphs(tmp_path):
    """The contents on page 1, as pdftotext reads it back: one line per section, each a
    layout line (8.5 pt x 1.32) below the previous, to 0.1 pt.  Drawn as one multi-line text,
    matplotlib stepped the core-font lines by their own glyphs: "7. The seed's figures beside
    this run's" came 3 pt low, onto "8. The problem" (the default run's report)."""
    titles = ["Results", "The data and the fit", "The simulations",
              "The seed's figures beside this run's", "The problem", "Provenance"]
    path = tmp_path / "t.pdf"
    path.write_bytes(render_pdf(Report("contents", "test", [
        Section(f"s{i}", t, [Para("text")]) for i, t in enumerate(titles)])))
    words = _word_boxes(path)
    tops = []
    for i, t in enumerate(titles, 1):
        first = [w for w in words if w[0] == f"{i}."]
        assert first, (i, t)
        tops.append(first[0][2])  # the contents line comes before the section's heading
    steps = np.diff(tops)
    np.testing.assert_allclose(steps, 8.5 * 1.32, atol=0.1)


def _axes(x: float, y: float) -> dict:
    return {"axes": {a: {"max_error_m": v, "rms_error_m": v / 3, "steady_error_m": v / 9}
                     for a, v in (("x", x), ("y", y))}}


def test_seed_table_quotes_the_simulate_steps_comparison():
    """poly6 is made worse than poly7: the old table took the worst of the two (30.83 nm
    against the comparison's 26.61 nm); it must quote the comparison."""
    p7, p6 = "trajectory_01_poly7.csv", "trajectory_02_poly6.csv"
    sims = [SimRun(p7, "open-loop", _axes(2.814e-6, 181.1e-9)),
            SimRun(p6, "open-loop", _axes(2.9e-6, 190e-9)),
            SimRun(p7, "open-loop+compensation", _axes(2.815e-6, 25.18e-9)),
            SimRun(p6, "open-loop+compensation", _axes(2.9e-6, 25.44e-9)),
            SimRun(p7, "smc", _axes(27e-9, 3.974e-9)),
            SimRun(p6, "smc", _axes(29e-9, 4.5e-9)),
            SimRun(p7, "smc", _axes(26.61e-9, 1e-6), variant="other axis free"),
            SimRun(p6, "smc", _axes(30.83e-9, 1e-6), variant="other axis free")]
    comparison = [
        ("open loop, eq. (9): X tracking error", 2.814e-6),
        ("open loop: Y cross-coupling while X moves", 181.1e-9),
        ("open loop with eq. (10) compensation: Y cross-coupling", 25.18e-9),
        ("closed loop, Y free: X tracking error", 26.61e-9),
        ("closed loop on both axes: Y cross-coupling error", 3.974e-9),
        ("closed loop: circle r = 10 um, dynamic error", 19.03e-9),
        ("closed loop: circle r = 1 um, dynamic error", 3.913e-9),
        ("closed loop: circle r = 250 nm, dynamic error", 2.521e-9),
        ("closed loop: circle r = 250 nm, steady error", 2.043e-9)]
    summary = {"steps": {"simulate": {"seed_comparison": [
        {"experiment": e, "simulated_m": v, "seed_m": 1e-8, "seed_says": "below",
         "verdict": "reproduced", "note": ""} for e, v in comparison]}}}
    run = RunFolder(Path("."), summary, sims=sims)
    sec = seed_section(run, "000", {"tracking": 7, "circles": 8})
    ours = {r[0]: r[4] for r in sec.blocks[0].rows}
    assert ours["seed 000 Fig. 5(b)"] == "open-loop Y coupling 181.1 nm"
    assert ours["seed 000 Fig. 7"] == "X max error (open loop, eq. 9) 2814 nm; Y coupling 25.18 nm"
    assert ours["seed 000 Fig. 8"] == "X max error (Y free) 26.61 nm"
    assert ours["seed 000 Fig. 9"] == "Y coupling 3.974 nm"
    assert ours["seed 000 Fig. 10"] == "r = 10 µm dynamic 19.03 nm; r = 1 µm dynamic 3.913 nm (worst axis)"
    assert ours["seed 000 Fig. 11"] == "r = 0.25 µm dynamic 2.521 nm; r = 0.25 µm steady 2.043 nm (worst axis)"
    # without a comparison row the table still says something, from the simulations
    bare = seed_section(RunFolder(Path("."), {}, sims=sims), "000", {})
    assert {r[0]: r[4] for r in bare.blocks[0].rows}["seed 000 Fig. 8"] == "X max error (Y free) 30.83 nm"


def test_a_legend_over_noisy_steps_has_a_white_ground():
    """Fig. 10's panels (the XY seed's steps): the traces run under the legends (``optnano run
    xy_stage``'s report, page 9), so each legend sits on a white ground, not on the data."""
    from optnano.report.fig_seeds import plot_steps

    t = np.arange(0.0, 0.05, 2e-4)
    run = {"t": t.tolist(), "r": np.full(t.size, 2e-8).tolist(),
           "ym": (2e-8 + 1e-8 * np.sin(900 * t)).tolist(), "e": (1e-8 * np.sin(900 * t)).tolist(),
           "settle_s": 0.01}
    fig = plot_steps({"bound_m": 4e-9, "ts_s": 2e-4, "steps": [
        {"size_m": 2e-8, "label": "20 nm", "runs": {"optnano": run, "paper": run}}]})
    legends = [a.get_legend() for a in fig.axes if a.get_legend() is not None]
    assert len(legends) == 2
    for lg in legends:
        assert lg.get_frame_on() and lg.get_frame().get_facecolor()[:3] == (1.0, 1.0, 1.0)
        assert lg.get_frame().get_alpha() >= 0.8


def test_a_long_error_panel_title_stays_inside_the_figure():
    """The piezo seed's Fig. 7 panel title ("open-loop Y coupling, with and without eq. (10)
    (paper: 225, 65 nm)") ran off the page's right edge; a title longer than a half-width
    panel holds breaks before the paper's figure, and every title lies inside the figure."""
    import matplotlib

    matplotlib.use("agg")
    from optnano.report.fig_seeds import plot_errors

    t = np.linspace(0, 1, 200)
    tr = {"t": t.tolist(), "e": (1e-7 * np.sin(9 * t)).tolist()}
    panels = [{"title": "Fig. 8: closed loop, Y free, X error", "bound_m": 50e-9,
               "runs": {"smc": tr}},
              {"title": "Fig. 7: open-loop Y coupling, with and without eq. (10)",  # right
               "bound_m": [225e-9, 65e-9], "runs": {"without": tr, "with eq. (10)": tr}}]
    fig = plot_errors({"panels": panels})
    fig.canvas.draw()
    width = fig.bbox.width
    titles = [a.title for a in fig.axes if a.title.get_text()]
    for ttl in titles:
        box = ttl.get_window_extent()
        assert 0 <= box.x0 and box.x1 <= width, (ttl.get_text(), box.x1, width)
    texts = sorted(ttl.get_text() for ttl in titles)
    assert texts == ["Fig. 7: open-loop Y coupling, with and without eq. (10)\n(paper: 225, 65 nm)",
                     "Fig. 8: closed loop, Y free, X error (paper: 50 nm)"]

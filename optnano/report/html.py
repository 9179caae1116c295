"""The report as one self-contained HTML file: figures inline as SVG, styles inline, no script,
no reference to any other file or server; print CSS for paper."""

from __future__ import annotations

import html
from typing import TYPE_CHECKING, Any, Mapping

from optnano.report.content import Code, FigureBlock, Para, Report, TableBlock

if TYPE_CHECKING:
    from optnano.report.figrender import RenderedFigure

__all__ = ["render_html", "figure_svg"]

_CSS = """
:root { --ink:#1d232b; --muted:#5b6570; --rule:#d5dae0; --flag:#fff3c4; --accent:#1f5fa8; }
* { box-sizing: border-box; }
body { font: 15px/1.5 -apple-system, "Segoe UI", "DejaVu Sans", Helvetica, Arial, sans-serif;
       color: var(--ink); margin: 0 auto; max-width: 58rem; padding: 1.5rem 1.25rem 4rem; }
header h1 { font-size: 1.6rem; margin: 0 0 .2rem; }
header p { color: var(--muted); margin: 0 0 1rem; }
nav ol { columns: 2; margin: .5rem 0 1.5rem; padding-left: 1.4rem; }
nav a, a { color: var(--accent); text-decoration: none; }
h2 { font-size: 1.25rem; border-bottom: 2px solid var(--rule); padding-bottom: .2rem;
     margin-top: 2.2rem; }
p.note { color: var(--muted); font-size: .9rem; }
p.warn { background: #fdecea; border-left: 4px solid #b22222; padding: .4rem .7rem; }
.table-wrap { overflow-x: auto; margin: .8rem 0 1.2rem; }
table { border-collapse: collapse; font-size: .82rem; width: 100%; }
caption { caption-side: top; text-align: left; color: var(--muted); font-size: .85rem;
          padding-bottom: .3rem; }
th, td { border-bottom: 1px solid var(--rule); padding: .22rem .45rem; text-align: left;
         vertical-align: top; }
th { background: #f3f5f7; font-weight: 600; }
td.num { font-variant-numeric: tabular-nums; white-space: nowrap; }
tr.flag td { background: var(--flag); }
span.flagkey { background: var(--flag); padding: 0 .3rem; }
figure { margin: 1rem 0 1.6rem; }
figure svg { width: 100%; height: auto; display: block; }
figcaption { font-size: .85rem; color: var(--muted); margin-top: .3rem; }
pre { background: #f6f8fa; border: 1px solid var(--rule); padding: .6rem; font-size: .72rem;
      overflow-x: auto; line-height: 1.35; }
footer { margin-top: 3rem; color: var(--muted); font-size: .8rem; }
@media print {
  @page { size: A4; margin: 14mm 12mm; }
  body { font-size: 10pt; max-width: none; padding: 0; }
  nav { display: none; }
  h2 { break-after: avoid; page-break-after: avoid; }
  figure, tr, pre { break-inside: avoid; page-break-inside: avoid; }
  .table-wrap { overflow: visible; }
  table { font-size: 7.5pt; }
  pre { white-space: pre-wrap; font-size: 6.5pt; }
  a { color: inherit; }
}
"""


def figure_svg(block: FigureBlock) -> str:
    """The figure drawn at its natural size, as an inline ``<svg>`` element (no XML prolog)."""
    from optnano.report.figrender import render_figure

    return render_figure(block).svg


def _is_num(cell: str) -> bool:
    c = cell.replace("−", "-").replace("∞", "inf")
    try:
        float(c)
        return True
    except ValueError:
        return False


def _table(t: TableBlock) -> str:
    out = ['<div class="table-wrap"><table' + (f' id="tab-{t.key}"' if t.key else "") + ">"]
    cap = html.escape(t.caption)
    if t.flag_label and any(t.flagged):
        cap += f' <span class="flagkey">highlighted: {html.escape(t.flag_label)}</span>'
    if cap:
        out.append(f"<caption>{cap}</caption>")
    out.append("<thead><tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in t.header) + "</tr></thead><tbody>")
    for i, row in enumerate(t.rows):
        flag = i < len(t.flagged) and t.flagged[i]
        cells = "".join(f'<td class="num">{html.escape(c)}</td>' if _is_num(c)
                        else f"<td>{html.escape(c)}</td>" for c in row)
        out.append(f'<tr class="flag">{cells}</tr>' if flag else f"<tr>{cells}</tr>")
    out.append("</tbody></table></div>")
    return "\n".join(out)


def _block(b: Any, svg: Mapping[str, str]) -> str:
    if isinstance(b, Para):
        cls = f' class="{b.kind}"' if b.kind else ""
        return f"<p{cls}>{html.escape(b.text)}</p>"
    if isinstance(b, TableBlock):
        return _table(b)
    if isinstance(b, FigureBlock):
        return (f'<figure id="fig-{b.number}">{svg[b.key]}<figcaption><b>Figure {b.number}.</b> '
                f"{html.escape(b.caption)}</figcaption></figure>")
    if isinstance(b, Code):
        cap = f'<p class="note">{html.escape(b.caption)}</p>' if b.caption else ""
        return f"{cap}<pre>{html.escape(b.text)}</pre>"
    raise TypeError(f"unknown report block {type(b).__name__}")


def render_html(report: Report, figures: Mapping[str, RenderedFigure] | None = None) -> str:
    """The whole report as one HTML document (UTF-8 text).

    Parameters
    ----------
    report : Report
        The report.
    figures : mapping, optional
        Its figures already drawn (figure key -> :class:`RenderedFigure`); the others are
        drawn here.
    """
    from optnano.report.figrender import render_figures

    svg = {k: v.svg for k, v in render_figures(report.figures(), figures).items()}
    parts = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
             '<meta name="viewport" content="width=device-width, initial-scale=1">',
             f"<title>{html.escape(report.title)}</title><style>{_CSS}</style></head><body>",
             f"<header><h1>{html.escape(report.title)}</h1><p>{html.escape(report.subtitle)}</p></header>",
             "<nav><ol>" + "".join(f'<li><a href="#sec-{s.key}">{html.escape(s.title)}</a></li>'
                                   for s in report.sections) + "</ol></nav>"]
    for i, s in enumerate(report.sections, 1):
        parts.append(f'<section id="sec-{s.key}"><h2>{i}. {html.escape(s.title)}</h2>')
        parts.extend(_block(b, svg) for b in s.blocks)
        parts.append("</section>")
    parts.append("<footer>Written by optnano from the documents of the run folder; every "
                 "figure is drawn from them.</footer></body></html>")
    return "\n".join(parts) + "\n"

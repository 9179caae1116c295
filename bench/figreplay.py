"""Benchmark: the report's figures drawn for both reports, the old way (matplotlib saves the SVG,
then draws the figure again for the PDF) against the replay (optnano/report/figreplay.py).

    python bench/figreplay.py [RUN_DIR] [-n 3]

RUN_DIR is a folder ``optnano run`` wrote (default: the bundled problem run into a temporary
folder first).  For each figure of its report: the calls recorded, the CPU time of the SVG
pass, of the replayed PDF and of a second ``savefig(format="pdf")`` (medians of N rounds), and
whether the replayed PDF is byte-identical to savefig's.  CPU time (``time.process_time``): on
a shared machine the wall time follows the load.
"""

from __future__ import annotations

import argparse
import io
import os
import statistics
import tempfile
import time
from typing import Any

import matplotlib

matplotlib.use("Agg")


def _round(block: Any) -> tuple[int, str | None, float, float, float, bool]:
    from optnano.report import figreplay as R
    from optnano.report.corefonts import PDF_RC, core_texts, quiet_font_log
    from optnano.report.figbase import rc

    svg_rc, pdf_rc = rc(), {**rc(), **PDF_RC}
    with quiet_font_log():
        with matplotlib.rc_context(svg_rc):
            fig = block.draw(fig=None)
        t0 = time.process_time()
        with matplotlib.rc_context(svg_rc):
            _, rec = R._record_svg(fig, {"Date": None})
        t1 = time.process_time()
        replayed = b""
        if rec.unsupported is None:
            with matplotlib.rc_context(pdf_rc):
                replayed = R._replay_pdf(fig, rec.calls, {"CreationDate": None})
        t2 = time.process_time()
        with matplotlib.rc_context(pdf_rc):
            core_texts(fig)
            data = io.BytesIO()
            fig.savefig(data, format="pdf", metadata={"CreationDate": None})
        t3 = time.process_time()
    return (len(rec.calls), rec.unsupported, t1 - t0, t2 - t1, t3 - t2,
            replayed == data.getvalue())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_dir", nargs="?", default=None)
    ap.add_argument("-n", type=int, default=3)
    args = ap.parse_args()
    from optnano.report.build import build_report

    folder = args.run_dir
    if folder is None:
        from optnano.problem import default_problem
        from optnano.run import run_pipeline

        folder = os.path.join(tempfile.mkdtemp(), "run")
        run_pipeline(default_problem(), folder)
    report = build_report(folder)
    print(f"report figures of {folder}: CPU s, median of {args.n}; load "
          f"{', '.join(f'{v:.1f}' for v in os.getloadavg())}")
    print(f"{'figure':14s} {'calls':>6s} {'svg':>7s} {'replay':>7s} {'savefig':>8s} "
          f"{'ratio':>6s}  identical")
    tot = [0.0, 0.0]
    for block in report.figures():
        runs = [_round(block) for _ in range(args.n)]
        calls, unsupported = runs[0][0], runs[0][1]
        svg, rep, pdf = (statistics.median(r[i] for r in runs) for i in (2, 3, 4))
        tot[0] += rep if unsupported is None else pdf
        tot[1] += pdf
        same = "drawn again: " + unsupported if unsupported else str(all(r[5] for r in runs))
        print(f"{block.key:14s} {calls:6d} {svg:7.3f} {rep:7.3f} {pdf:8.3f} "
              f"{rep / pdf if pdf else 0:6.2f}  {same}")
    print(f"PDF of every figure: replay {tot[0]:.3f} s, savefig {tot[1]:.3f} s "
          f"({tot[0] / tot[1]:.2f})")


if __name__ == "__main__":
    main()

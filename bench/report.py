"""Benchmark: the report step of the default run (not a test; run ``python bench/report.py``).

Runs the bundled default problem once (``optnano run``), then rebuilds its reports five times
from the folder (``optnano.report.write_report``) and times the parts: reading the documents
and rebuilding the loop (build), the HTML with inline SVG, the PDF.  Target (issue 10): the
report step adds under 3 s to the default run.  Prints one table of medians; the ratio column
is each part's share of the run without its report step (the baseline).
"""

from __future__ import annotations

import json
import statistics
import sys
import tempfile
import time
from pathlib import Path


def main() -> int:
    from optnano.pipeline import run_pipeline
    from optnano.problem import default_problem
    from optnano.report.build import build_report, write_report
    from optnano.report.html import render_html
    from optnano.report.pdf import render_pdf

    out = Path(tempfile.mkdtemp(prefix="optnano-bench-report-")) / "result"
    t0 = time.perf_counter()
    run_pipeline(default_problem(), out)
    t_run = time.perf_counter() - t0
    steps = json.loads((out / "summary.json").read_text())["steps"]
    t_step = float(steps["report"]["time_s"])
    baseline = t_run - t_step
    parts: dict[str, list[float]] = {"build": [], "html": [], "pdf": [], "write_report": []}
    for _ in range(5):
        t0 = time.perf_counter()
        rep = build_report(out)
        t1 = time.perf_counter()
        render_html(rep)
        t2 = time.perf_counter()
        render_pdf(rep)
        t3 = time.perf_counter()
        files = write_report(out)
        t4 = time.perf_counter()
        parts["build"].append(t1 - t0)
        parts["html"].append(t2 - t1)
        parts["pdf"].append(t3 - t2)
        parts["write_report"].append(t4 - t3)
    rows = [("optnano run, default problem, without the report step (baseline)", baseline),
            ("  report step inside that run (one call, imports warm)", t_step)]
    rows += [(f"  {k}, median of 5", statistics.median(v)) for k, v in parts.items()]
    print(f"{'what':<66} {'time [s]':>9} {'/ baseline':>11}")
    for name, t in rows:
        print(f"{name:<66} {t:9.3f} {t / baseline:11.3f}")
    print(f"report.html {files.html_bytes / 1e3:.0f} kB, report.pdf {files.pdf_bytes / 1e3:.0f} kB, "
          f"{files.figures} figures; target: report step < 3 s "
          f"({'met' if statistics.median(parts['write_report']) < 3.0 else 'NOT met'})")
    return 0


if __name__ == "__main__":
    sys.exit(main())

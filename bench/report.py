"""Benchmark: the report step of the default run (not a test; run ``python bench/report.py``).

Runs the bundled default problem once (``optnano run``), then rebuilds its reports five times
from the folder (``optnano.report.write_report``) and times the parts: reading the documents
and rebuilding the loop (build), the HTML with inline SVG, the PDF.  Target (issue 10): the
report step adds under 3 s to the default run.  Prints one table of medians, wall and CPU time
(on a shared machine the wall time follows the load; the CPU time is what the step costs); the
ratio column is each part's share of the run without its report step (the baseline).
"""

from __future__ import annotations

import json
import os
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
    wall: dict[str, list[float]] = {"build": [], "html": [], "pdf": [], "write_report": []}
    cpu: dict[str, list[float]] = {k: [] for k in wall}
    for _ in range(5):
        c0, t0 = time.process_time(), time.perf_counter()
        rep = build_report(out)
        c1, t1 = time.process_time(), time.perf_counter()
        render_html(rep)
        c2, t2 = time.process_time(), time.perf_counter()
        render_pdf(rep)
        c3, t3 = time.process_time(), time.perf_counter()
        files = write_report(out)
        c4, t4 = time.process_time(), time.perf_counter()
        for k, (a, b, ca, cb) in {"build": (t0, t1, c0, c1), "html": (t1, t2, c1, c2),
                                  "pdf": (t2, t3, c2, c3), "write_report": (t3, t4, c3, c4)}.items():
            wall[k].append(b - a)
            cpu[k].append(cb - ca)
    rows = [("optnano run, default problem, without the report step (baseline)", baseline, None),
            ("  report step inside that run (one call, imports warm)", t_step, None)]
    rows += [(f"  {k}, median of 5", statistics.median(wall[k]), statistics.median(cpu[k]))
             for k in wall]
    print(f"{'what':<66} {'wall [s]':>9} {'cpu [s]':>8} {'wall / baseline':>16}")
    for name, t, c in rows:
        ctext = f"{c:8.3f}" if c is not None else f"{'':>8}"
        print(f"{name:<66} {t:9.3f} {ctext} {t / baseline:16.3f}")
    total_cpu = statistics.median(cpu["write_report"])
    print(f"report.html {files.html_bytes / 1e3:.0f} kB, report.pdf {files.pdf_bytes / 1e3:.0f} kB, "
          f"{files.figures} figures; target report step < 3 s: "
          f"{'met' if total_cpu < 3.0 else 'NOT met'} in CPU time ({total_cpu:.2f} s; wall time "
          f"depends on the machine's load, os.getloadavg() = "
          f"{', '.join(f'{x:.1f}' for x in os.getloadavg())})")
    return 0


if __name__ == "__main__":
    sys.exit(main())

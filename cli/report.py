"""``optnano report DIR``: rebuild report.html and report.pdf from a run folder's documents."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from optnano.report import write_report
from optnano_cli.common import Formatter, add_common_options, emit_json

__all__ = ["register", "run"]

EXAMPLE = """examples:
  optnano run --out result/          # a run writes result/report.html and result/report.pdf
  optnano report result/             # rebuild both from result/'s documents
  optnano report result/ --json      # and print what was written
  optnano report my_results/         # a folder of your own identify/tune/simulate outputs
  optnano report mc/                 # a sweep's folder (optnano sweep ... --out mc)
"""


def register(sub: Any) -> None:
    p = sub.add_parser(
        "report", help="write report.html and report.pdf of a run folder or any folder of optnano "
        "documents",
        description="Read what optnano run left in DIR (summary.json, model.json, gains.json, "
        "frf.csv, the trajectory and simulation CSVs, the exported files, problem.yaml, "
        "provenance.json), or, in any other folder, every optnano document it holds (model, "
        "gains and MPC documents by their schema, FRF, trajectory and simulation CSVs by their "
        "header; what cannot be shown is named; a sweep's folder, its summary.json and "
        "results.parquet: the sweep section), and write DIR/report.html (one self-contained file: figures inline "
        "as SVG, no request to any other file or server) and DIR/report.pdf (the same "
        "content on A4 pages). Sections a folder has no documents for say so.",
        epilog=EXAMPLE, formatter_class=Formatter)
    p.add_argument("dir", metavar="DIR", help="a run folder written by optnano run, or any "
                   "folder of optnano documents")
    add_common_options(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    files = write_report(args.dir)
    if args.json:
        emit_json({"schema": "optnano.report/1", "dir": str(args.dir), **files.to_dict()})
    else:
        sys.stdout.write(f"wrote {files.html} ({files.html_bytes / 1e3:.0f} kB, "
                         f"{files.figures} figures) and {files.pdf} "
                         f"({files.pdf_bytes / 1e3:.0f} kB) in {files.time_s:.2f} s\n")
        if "sweep" in files.sections:
            sys.stdout.write("  a sweep's folder: the report is its sweep section (percentiles, "
                             "worst cases and their parameters, histograms, the Pareto front "
                             "of a co-design)\n")
    return 0

"""``optnano sweep SPEC --out DIR``: a sweep or Monte-Carlo of a problem on a Dask cluster.

A thin shell over :func:`optnano.sweep.api.run_sweep`: the options, a progress bar on stderr
(tqdm, on a terminal), and a short account of the distributions on stdout (``--json``: the
summary document).
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from optnano_cli.common import Formatter, add_common_options, emit_json

__all__ = ["register", "run"]

EPILOG = """examples:
  optnano sweep problems/sweeps/piezo_monte_carlo.yaml --out mc          # LocalCluster, all cores
  optnano sweep problems/sweeps/xy_codesign.yaml --out co --workers 2
  optnano sweep mc.yaml --out mc --workers 0                             # in this process
  optnano sweep mc.yaml --out mc --scheduler tcp://10.0.0.5:8786         # an existing cluster
  optnano sweep mc.yaml --out mc      # again: computes only the points not yet in mc/
"""


def register(sub: Any) -> None:
    p = sub.add_parser(
        "sweep", help="sweep or Monte-Carlo a problem's parameters (Dask)",
        description="Run a sweep file: a base problem, the parameters that vary (grid, uniform, "
        "normal, list, from_model_covariance), what runs at each point (tune, check, simulate, "
        "mpc) and the metrics kept. Writes DIR/results.parquet (one row per point), "
        "DIR/summary.json (optnano.sweep/1: percentiles, worst points, Pareto front), "
        "DIR/report.html and DIR/report.pdf. A rerun into the same DIR computes only the "
        "points not yet there; a failed point is a row with status failed, it never stops the "
        "others.", epilog=EPILOG, formatter_class=Formatter)
    p.add_argument("spec", metavar="SPEC", help="the sweep file (YAML)")
    p.add_argument("--out", required=True, metavar="DIR", help="the results folder")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT", default=None,
                   help="a running Dask scheduler (default: a LocalCluster on 127.0.0.1)")
    p.add_argument("--workers", type=_workers, default=None, metavar="N",
                   help="LocalCluster worker processes (default: one per core); 0 runs every "
                   "point in this process")
    p.add_argument("--no-report", action="store_true", help="skip report.html and report.pdf")
    add_common_options(p)
    p.set_defaults(func=run)


def _workers(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 0 (received {text!r})") from None
    if n < 0:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 0 (received {text!r})")
    return n


class _Bar:
    """A tqdm bar on stderr (drawn on a terminal only), fed with (done, total)."""

    def __init__(self) -> None:
        self.bar: Any = None

    def __call__(self, done: int, total: int) -> None:
        if self.bar is None:
            from tqdm import tqdm

            self.bar = tqdm(total=total, initial=0, unit="pt", file=sys.stderr,
                            disable=not sys.stderr.isatty(), desc="sweep", leave=True)
        if self.bar.total != total:
            self.bar.reset(total=total)
        self.bar.n = done
        self.bar.refresh()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


def _text(summary: dict[str, Any], out: str) -> str:
    eng = summary.get("engine", {})
    if eng.get("computed", 0):
        how = (f"{eng.get('backend')} backend, {eng.get('workers')} workers, "
               f"{eng.get('tasks', 0)} tasks of {eng.get('batch')} points")
    else:  # a rerun with every point in the folder: no engine was started
        how = "nothing to compute, no engine started"
    lines = [f"sweep of {summary.get('base')}: {summary['points']} points, {summary['ok']} ok, "
             f"{summary['failed']} failed ({eng.get('computed', 0)} computed, "
             f"{eng.get('skipped', 0)} already in {out}); {how}, {eng.get('time_s', 0.0):.1f} s"]
    for name, m in summary.get("metrics", {}).items():
        if not m.get("count") or m.get("size_metric"):  # a signed margin: its size is shown
            continue
        p = m["percentiles"]
        lines.append(f"  {name}: p50 {p['p50']:.4g}  p95 {p['p95']:.4g}  p99 {p['p99']:.4g}  "
                     f"min {m['min']:.4g}  max {m['max']:.4g}")
    if "robust" in summary:
        lines.append(f"robust re-tune on the {len(summary['robust']['tuned_on'])} worst points "
                     f"of {summary['robust']['metric']}: see {out}/robust/")
    if "pareto" in summary:
        lines.append(f"Pareto front: {len(summary['pareto']['points'])} points")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from optnano.sweep.api import run_sweep

    bar = _Bar()
    try:
        result = run_sweep(args.spec, args.out, scheduler=args.scheduler, workers=args.workers,
                           progress=bar, report=not args.no_report)
    finally:
        bar.close()
    if args.json:
        emit_json(result.summary)
    else:
        sys.stdout.write(_text(result.summary, args.out) + "\n")
        sys.stdout.write(f"  wrote {args.out}/: {', '.join(result.files)}\n")
    return 0

"""The result of a simulation: its columns (as in sim.csv) and its metrics (optnano.sim/1),
written as CSV or a ``.npy`` table; and the error of a loop that diverged."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from optnano.atomic import atomic_write
from optnano.errors import InputError, SolveError
from optnano.simulate import SCHEMA
from optnano.simulate.metrics import (axis_metrics, circle_window, contour_metrics, fit_ellipse,
                                      reference_masks, timing_metrics)
from optnano.simulate.plausible import outside_workspace
from optnano.simulate.stage import Stage
from optnano.simulate.summary import SimSummary
from optnano.trajectory.reference import Reference

__all__ = ["SimResult", "DivergedError", "sim_result"]


class DivergedError(SolveError):
    """The loop is unstable: the simulation diverged (or its linear loop has a pole outside the
    unit circle).  ``t_s`` is when it left the bound (None when found from the poles)."""

    def __init__(self, message: str, t_s: float | None = None) -> None:
        super().__init__(message)
        self.t_s = t_s


@dataclass
class SimResult:
    """A simulation: ``columns`` (name -> array, as in sim.csv) and ``metrics`` (the summary)."""

    columns: dict[str, np.ndarray]
    metrics: dict[str, Any]
    axes: tuple[str, ...] = ()
    info: dict[str, Any] = field(default_factory=dict)

    def csv_text(self) -> str:
        """sim.csv: one header row, one row per sample (12 significant digits)."""
        from optnano.simulate.csvtext import table_csv

        names = list(self.columns)
        return table_csv(names, np.column_stack([self.columns[n] for n in names]))

    def to_csv(self, path: str | os.PathLike[str]) -> None:
        """Write sim.csv atomically; what reading it back gives is kept while the file is
        unchanged (:data:`~optnano.simulate.filecache.TABLE_KIND`: a report of the folder
        reads it without parsing it)."""
        from optnano.simulate.csvtext import parsed_back, table_csv
        from optnano.simulate.filecache import TABLE_KIND, put

        names = list(self.columns)
        table = np.column_stack([self.columns[n] for n in names])
        written = atomic_write(path, table_csv(names, table))
        back = parsed_back(table)
        put(TABLE_KIND, written, {n: back[:, i] for i, n in enumerate(names)})

    def write(self, path: str | os.PathLike[str]) -> Path:
        """Write the simulation atomically: a ``.npy`` table (:mod:`optnano.npytable`) when
        ``path`` ends in ``.npy`` or the run has more than
        :data:`optnano.trajectory.sampling.CSV_MAX_SAMPLES` samples (then beside ``path``,
        its suffix ``.npy``), else sim.csv.  Returns the file written."""
        from optnano.npytable import NPY_SUFFIX, is_npy, write_table_npy
        from optnano.trajectory.sampling import CSV_MAX_SAMPLES

        out = Path(path)
        if not is_npy(out) and self.columns["t"].size > CSV_MAX_SAMPLES:
            out = out.with_suffix(NPY_SUFFIX)
        if is_npy(out):
            write_table_npy(out, list(self.columns), list(self.columns.values()))
        else:
            self.to_csv(out)
        return out

    @property
    def summary(self) -> SimSummary:
        """The summary with typed attributes: ``summary.axes["x"].max_error_m`` (m),
        ``summary.contour.rms_error_m`` ..., the same numbers as :attr:`metrics`."""
        return SimSummary.from_dict(self.metrics)

    def plot(self) -> Any:
        """A figure of the run: per axis the reference and the position (top) and the error
        (bottom), against time.  Returns the matplotlib figure (``fig.savefig(...)``)."""
        from optnano.simulate.figure import plot_simulation

        return plot_simulation(self.columns, self.axes)


def sim_result(stage: Stage, ref: Reference, refs: tuple[np.ndarray, ...],
            outs: tuple[np.ndarray, ...], sat: np.ndarray, secs: np.ndarray,
            settle_s: float, ref_memo: dict[str, Any] | None = None,
            columns: bool = True) -> SimResult:
    """Columns (absolute: the deviations the loop ran in plus the start point) and metrics.

    ``refs`` = (r, rv, ra, r0), ``outs`` = (y, ym, u, u0): deviations and start values.
    ``ref_memo``: what depends on the references alone (the steady and moving masks, the
    circle's window), kept across the points of a batch that share them.  ``columns=False``:
    only ``t`` and the errors ``e_*`` are kept (a sweep reads the metrics alone; they are the
    same numbers either way).
    """
    memo: dict[str, Any] = {} if ref_memo is None else ref_memo
    r, rv, ra, r0 = refs
    y, ym, u, u0 = outs
    st = stage.settings
    noisy = st.sensor_noise_rms > 0 or st.adc.lsb > 0
    cols: dict[str, np.ndarray] = {"t": ref.t}
    axes_m: dict[str, Any] = {}
    if "masks" not in memo:
        memo["masks"] = reference_masks(rv, ra, ref.ts_s, settle_s)
    steady, moving = memo["masks"]
    for j, a in enumerate(stage.axes):
        e, ua = r[:, j] - y[:, j], u[:, j] + u0[j]
        ya = y[:, j] + r0[j] if columns or a in st.workspace else None
        if ya is not None and columns:
            cols[f"r_{a}"], cols[f"y_{a}"], cols[f"u_{a}"] = r[:, j] + r0[j], ya, ua
        cols[f"e_{a}"] = e
        if columns and noisy:
            cols[f"ym_{a}"] = ym[:, j] + r0[j]
        axes_m[a] = axis_metrics(e, ua, int(sat[j]), steady, moving)
        off = None if ya is None else outside_workspace(stage, a, ya)
        if off is not None:
            axes_m[a]["outside_workspace_samples"] = off
    metrics: dict[str, Any] = {"schema": SCHEMA, "axes": axes_m}
    if len(ref.axes) == 2:
        ax, ay = ref.axes
        metrics["contour"] = contour_metrics(cols[f"e_{ax}"], cols[f"e_{ay}"])
        ix, iy = stage.axes.index(ax), stage.axes.index(ay)
        if "circle" not in memo:
            memo["circle"] = _circle(r[:, ix] + r0[ix], r[:, iy] + r0[iy], rv[:, ix], rv[:, iy])
        circle = memo["circle"]
        if circle is not None:
            keep, center, radius = circle
            try:
                fit = fit_ellipse(ym[keep, ix] + r0[ix], ym[keep, iy] + r0[iy], center, radius)
                metrics["ellipse"] = {**fit.to_dict(), "reference_radius_m": radius,
                                      "fitted": "measured path, second half of the steady-speed "
                                                "revolutions"}
            except InputError as exc:  # a path that does not go round (axes left free)
                metrics["ellipse_not_fitted"] = str(exc)
    metrics["controller_time_us"] = timing_metrics(secs)
    metrics["samples"] = int(ref.n)
    return SimResult(cols, metrics, stage.axes)


def _circle(x: np.ndarray, y: np.ndarray, vx: np.ndarray, vy: np.ndarray) -> tuple[np.ndarray, tuple[float, float], float] | None:
    """(samples to fit, centre, radius) when the two-axis reference is a circle."""
    return circle_window(x, y, vx, vy)

"""Time-domain figures: trajectories (position to jerk), tracking errors, circles with the
contour error magnified, and open loop against closed loop against MPC."""

from __future__ import annotations

from typing import Any, Mapping, Sequence

import numpy as np

from optnano.report.figbase import axes_grid, minmax_thin, new_figure, style_axes
from optnano.report.rundir import SimRun

__all__ = ["si_scale", "plot_trajectory", "plot_tracking", "plot_contour", "plot_comparison",
           "contour_error"]

_PREFIX = [(1e-9, "n"), (1e-6, "µ"), (1e-3, "m"), (1.0, "")]


def si_scale(peak: float) -> tuple[float, str]:
    """(factor, prefix) so that ``peak * factor`` reads between 1 and 1000 (n, µ, m or none)."""
    peak = abs(float(peak))
    for unit, pre in _PREFIX:
        if peak < 1000 * unit:
            return 1.0 / unit, pre
    return 1.0, ""


def plot_trajectory(cols: Mapping[str, np.ndarray], fig: Any = None, max_points: int = 500) -> Any:
    """Position, velocity, acceleration and jerk of a trajectory file, every axis."""
    fig = new_figure(fig, 4.6)
    ax = axes_grid(fig, 2, 2, sharex=True, hspace_in=0.3, wspace_in=0.75, top_in=0.15)
    t = cols["t"]
    rows = [("", "position", "m"), ("v", "velocity", "m/s"), ("a", "acceleration", "m/s²"),
            ("j", "jerk", "m/s³")]
    for k, (pre, label, unit) in enumerate(rows):
        a = ax.flat[k]
        names = [f"{pre}{axis}" for axis in ("x", "y") if f"{pre}{axis}" in cols]
        peak = max([float(np.max(np.abs(cols[n]))) for n in names] + [1e-300])
        fac, p = si_scale(peak)
        for i, n in enumerate(names):
            tt, yy = minmax_thin(t, cols[n], max_points)
            a.plot(tt, fac * yy, color=f"C{i}", label=n)
        a.set_ylabel(f"{label} [{p}{unit}]")
        if k == 0:
            a.legend(loc="upper right", frameon=False)
        style_axes(a)
    for a in ax[-1]:
        a.set_xlabel("time [s]")
    return fig


def plot_tracking(runs: Sequence[SimRun], fig: Any = None, max_points: int = 700) -> Any:
    """Tracking error r - y against time, per axis, of every simulation of one trajectory."""
    axes_all = sorted({a for r in runs for a in r.axes})
    fig = new_figure(fig, 1.0 + 1.5 * len(axes_all))
    ax = axes_grid(fig, len(axes_all), 1, sharex=True, hspace_in=0.2, top_in=0.15)[:, 0]
    for j, axis in enumerate(axes_all):
        peak = max([float(np.max(np.abs(r.columns[f"e_{axis}"]))) for r in runs
                    if r.columns is not None and f"e_{axis}" in r.columns] + [1e-300])
        fac, p = si_scale(peak)
        for i, r in enumerate(runs):
            if r.columns is None or f"e_{axis}" not in r.columns:
                continue
            tt, ee = minmax_thin(r.columns["t"], r.columns[f"e_{axis}"], max_points)
            ax[j].plot(tt, fac * ee, color=f"C{i % 10}", lw=0.7, label=r.controller)
        ax[j].set_ylabel(f"e_{axis} [{p}m]")
        style_axes(ax[j])
    ax[0].legend(loc="upper right", frameon=False, ncol=3)
    ax[-1].set_xlabel("time [s]")
    return fig


def contour_error(cols: Mapping[str, np.ndarray]) -> np.ndarray:
    """Distance from the reference point to the stage position, m (the contract's contour)."""
    return np.hypot(cols["r_x"] - cols["y_x"], cols["r_y"] - cols["y_y"])


def plot_contour(runs: Sequence[SimRun], fig: Any = None, max_points: int = 1500) -> Any:
    """The circle: reference path and the stage's path with its deviation magnified (the same
    factor for every controller, stated in the legend), and the contour error against time."""
    fig = new_figure(fig, 3.4)
    a_xy, a_e = axes_grid(fig, 1, 2, wspace_in=0.8, top_in=0.25, left_in=0.7)[0]
    runs = [r for r in runs if r.columns is not None and "r_y" in r.columns]
    if not runs:
        return fig
    c0 = runs[0].columns
    assert c0 is not None
    radius = float(np.max(np.hypot(c0["r_x"], c0["r_y"]) if np.any(c0["r_y"]) else np.abs(c0["r_x"])))
    cx, cy = 0.5 * (np.max(c0["r_x"]) + np.min(c0["r_x"])), 0.5 * (np.max(c0["r_y"]) + np.min(c0["r_y"]))
    radius = 0.5 * (np.max(c0["r_x"]) - np.min(c0["r_x"])) or radius
    worst = max(float(np.max(contour_error(r.columns))) for r in runs if r.columns is not None)
    mag = 10 ** np.floor(np.log10(max(0.15 * radius / max(worst, 1e-300), 1.0)))
    fac, p = si_scale(radius)
    k = np.unique(np.linspace(0, c0["t"].size - 1, min(max_points, c0["t"].size)).astype(int))
    a_xy.plot(fac * c0["r_x"][k], fac * c0["r_y"][k], color="k", lw=0.6, ls="--", label="reference")
    for i, r in enumerate(runs):
        c = r.columns
        assert c is not None
        x = c["r_x"] + mag * (c["y_x"] - c["r_x"])
        y = c["r_y"] + mag * (c["y_y"] - c["r_y"])
        a_xy.plot(fac * x[k], fac * y[k], color=f"C{i % 10}", lw=0.8, label=r.controller)
        tt, ee = minmax_thin(c["t"], contour_error(c), 700)
        fe, pe = si_scale(worst)
        a_e.plot(tt, fe * ee, color=f"C{i % 10}", lw=0.7, label=r.controller)
        a_e.set_ylabel(f"contour error [{pe}m]")
    a_xy.set_title(f"deviation × {mag:g}", fontsize=7.5)
    a_xy.set_aspect("equal", adjustable="datalim")
    a_xy.set_xlabel(f"x [{p}m]")
    a_xy.set_ylabel(f"y [{p}m]")
    a_xy.legend(loc="center", frameon=False, fontsize=6.5)
    a_e.set_xlabel("time [s]")
    del cx, cy
    for a in (a_xy, a_e):
        style_axes(a)
    return fig


def plot_comparison(runs: Sequence[SimRun], fig: Any = None) -> Any:
    """RMS and maximum tracking error (worst axis) of every simulation, by trajectory and
    controller, on a log scale: open loop against closed loop against MPC."""
    trajs = list(dict.fromkeys(r.trajectory for r in runs))
    ctrls = list(dict.fromkeys(r.controller for r in runs))
    fig = new_figure(fig, 3.0)
    a_rms, a_max = axes_grid(fig, 1, 2, wspace_in=0.7, top_in=0.25, bottom_in=1.0)[0]
    width = 0.8 / max(len(ctrls), 1)
    for j, ctrl in enumerate(ctrls):
        for key, a in (("rms_error_m", a_rms), ("max_error_m", a_max)):
            vals = []
            for tr in trajs:
                v = [max(float(m.get(key) or 0.0) for m in (r.metrics.get("axes") or {}).values())
                     for r in runs if r.trajectory == tr and r.controller == ctrl
                     and r.metrics.get("axes")]
                vals.append(v[0] if v else np.nan)
            x = np.arange(len(trajs)) + (j - (len(ctrls) - 1) / 2) * width
            a.bar(x, np.asarray(vals) * 1e9, width * 0.95, color=f"C{j % 10}", label=ctrl)
    for a, title in ((a_rms, "RMS error, worst axis [nm]"), (a_max, "max error, worst axis [nm]")):
        a.set_yscale("log")
        a.set_xticks(np.arange(len(trajs)))
        a.set_xticklabels([t.replace("trajectory_", "").replace(".csv", "") for t in trajs],
                          rotation=30, ha="right")
        a.set_title(title, fontsize=7.5)
        style_axes(a)
    a_rms.legend(loc="upper left", frameon=False, fontsize=6.5)
    return fig

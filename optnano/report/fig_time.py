"""Time-domain figures: trajectories (position to jerk), tracking errors, circles with the
contour error magnified, and every controller of the run side by side."""

from __future__ import annotations

from typing import Any, Mapping, Sequence

import numpy as np

from optnano.report.figbase import axes_grid, minmax_thin, new_figure, style_axes
from optnano.report.rundir import SimRun

__all__ = ["si_scale", "TRAJECTORIES_HEIGHT_IN", "circles_height_in", "plot_trajectories", "plot_tracking", "plot_circles", "plot_comparison",
           "contour_error"]

_PREFIX = [(1e-9, "n"), (1e-6, "µ"), (1e-3, "m"), (1.0, "")]


def si_scale(peak: float) -> tuple[float, str]:
    """(factor, prefix) so that ``peak * factor`` reads between 1 and 1000 (n, µ, m or none)."""
    peak = abs(float(peak))
    for unit, pre in _PREFIX:
        if peak < 1000 * unit:
            return 1.0 / unit, pre
    return 1.0, ""


def _label(name: str) -> str:
    return name.replace("trajectory_", "").replace("sim_", "").replace(".csv", "")


#: height of the trajectories figure, inches (its report block declares the same: the PDF
#: leaves that much room above the caption)
TRAJECTORIES_HEIGHT_IN = 4.6


def plot_trajectories(trajs: Mapping[str, Mapping[str, np.ndarray]], fig: Any = None,
                      max_points: int = 200) -> Any:
    """Position, velocity, acceleration and jerk of every trajectory file, each curve divided
    by its own peak (the report's table gives the peaks): x solid, y dashed.

    The panels share the time axis, labelled on the bottom row only; the legend stands above
    the panels (inside the position panel it covered the curves)."""
    fig = new_figure(fig, TRAJECTORIES_HEIGHT_IN)
    n_leg_rows = -(-max(len(trajs), 1) // 5)
    top_in = 0.3 + 0.17 * n_leg_rows
    ax = axes_grid(fig, 2, 2, hspace_in=0.3, wspace_in=0.55, top_in=top_in, left_in=0.6,
                   sharex=True)
    rows = [("", "position"), ("v", "velocity"), ("a", "acceleration"), ("j", "jerk")]
    for k, (pre, label) in enumerate(rows):
        a = ax.flat[k]
        for i, (name, cols) in enumerate(trajs.items()):
            t = cols["t"]
            idx = np.unique(np.linspace(0, t.size - 1, min(max_points, t.size)).astype(int))
            for axis, ls in (("x", "-"), ("y", "--")):
                col = f"{pre}{axis}"
                if col not in cols:
                    continue
                peak = float(np.max(np.abs(cols[col]))) or 1.0
                a.plot(t[idx], cols[col][idx] / peak, color=f"C{i % 10}", ls=ls, lw=0.8,
                       label=_label(name) if axis == "x" else None)
        a.set_title(f"{label} / its peak", fontsize=7.5)
        a.set_ylim(-1.08, 1.08)
        if k >= 2:
            a.set_xlabel("time [s]")
        else:
            a.tick_params(labelbottom=False)
        style_axes(a)
    handles, labels = ax.flat[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, 1.0), frameon=False,
               fontsize=6.2, ncol=min(len(labels), 5) or 1)
    return fig


def plot_tracking(runs: Sequence[SimRun], fig: Any = None, max_points: int = 200) -> Any:
    """|r - y| against time on a log scale, one panel per trajectory, every controller (its
    colour; x solid, y dashed)."""
    trajs = list(dict.fromkeys(r.trajectory for r in runs if r.columns is not None))
    ctrls = list(dict.fromkeys(r.label for r in runs))
    fig = new_figure(fig, 0.55 + 1.25 * max(len(trajs), 1))
    ax = axes_grid(fig, max(len(trajs), 1), 1, hspace_in=0.4, top_in=0.2)[:, 0]
    for j, tr in enumerate(trajs):
        mine = [r for r in runs if r.trajectory == tr and r.columns is not None]
        top = max([float(np.max(np.abs(r.columns[f"e_{a}"]))) for r in mine for a in ("x", "y")
                   if r.columns is not None and f"e_{a}" in r.columns] + [1e-300])
        floor = top * 1e-5  # five decades below the panel's largest error
        for r in mine:
            assert r.columns is not None
            i = ctrls.index(r.label)
            for axis, ls in (("x", "-"), ("y", "--")):
                if f"e_{axis}" not in r.columns:
                    continue
                e = np.abs(r.columns[f"e_{axis}"])
                tt, ee = minmax_thin(r.columns["t"], e, max_points)
                ax[j].semilogy(tt, np.maximum(ee, floor), color=f"C{i % 10}", ls=ls, lw=0.7,
                               label=r.label if axis == "x" else None)
        ax[j].set_ylim(floor, top * 2)
        ax[j].set_title(_label(tr), fontsize=7.5, loc="left")
        ax[j].set_ylabel("|e| [m]")
        style_axes(ax[j])
    ax[0].legend(loc="lower right", bbox_to_anchor=(1.0, 1.0), frameon=False, ncol=len(ctrls))
    ax[-1].set_xlabel("time [s]")
    return fig


def contour_error(cols: Mapping[str, np.ndarray]) -> np.ndarray:
    """Distance from the reference point to the stage position, m (the contract's contour)."""
    return np.hypot(cols["r_x"] - cols["y_x"], cols["r_y"] - cols["y_y"])


def _circle_groups(runs: Sequence[SimRun]) -> dict[str, list[SimRun]]:
    by: dict[str, list[SimRun]] = {}
    for r in runs:
        if r.columns is not None and "r_y" in r.columns:
            by.setdefault(r.trajectory, []).append(r)
    return by


#: the circles figure without its legends, and a legend line, inches
_CIRCLES_BASE_IN, _LEGEND_LINE_IN = 2.9, 0.115


def circles_height_in(runs: Sequence[SimRun]) -> float:
    """Height of :func:`plot_circles`'s figure, inches: the panels and, under each, its legend
    (one line per controller of the panel with the most)."""
    lines = max((len(rs) for rs in _circle_groups(runs).values()), default=0)
    return _CIRCLES_BASE_IN + _LEGEND_LINE_IN * lines


def plot_circles(runs: Sequence[SimRun], fig: Any = None, max_points: int = 400) -> Any:
    """Each circle trajectory: the reference (dashed) and every controller's path with its
    deviation from the reference magnified by a power of ten (each controller its own, given
    in the legend under the panel: inside the circle, it covered the paths), so that a 10 nm
    error on a 10 um circle shows its shape."""
    by = _circle_groups(runs)
    n = max(len(by), 1)
    fig = new_figure(fig, circles_height_in(runs))
    legend_in = circles_height_in(runs) - _CIRCLES_BASE_IN
    ax = axes_grid(fig, 1, n, wspace_in=0.55, top_in=0.35, left_in=0.55,
                   bottom_in=0.45 + legend_in + 0.05)[0]
    ctrls = list(dict.fromkeys(r.label for r in runs))
    for a, (tr, rs) in zip(ax, by.items()):
        c0 = rs[0].columns
        assert c0 is not None
        radius = 0.5 * float(np.ptp(c0["r_x"])) or 1.0
        fac, p = si_scale(radius)
        k = np.unique(np.linspace(0, c0["t"].size - 1, min(max_points, c0["t"].size)).astype(int))
        a.plot(fac * c0["r_x"][k], fac * c0["r_y"][k], color="k", lw=0.6, ls="--")
        mags = []
        for r in rs:
            assert r.columns is not None
            # each controller's deviation magnified to about a quarter of the radius
            worst = float(np.max(contour_error(r.columns)))
            mags.append(10 ** np.floor(np.log10(max(0.25 * radius / max(worst, 1e-300), 1.0))))
        # the most magnified first, so that a path shown nearly as it is stays on top
        for mag, r in sorted(zip(mags, rs), key=lambda mr: -mr[0]):
            c = r.columns
            assert c is not None
            x = c["r_x"] + mag * (c["y_x"] - c["r_x"])
            y = c["r_y"] + mag * (c["y_y"] - c["r_y"])
            # each run its own samples: runs of one trajectory may differ in length (a hold)
            kr = np.unique(np.linspace(0, c["t"].size - 1, min(max_points, c["t"].size)).astype(int))
            a.plot(fac * x[kr], fac * y[kr], color=f"C{ctrls.index(r.label) % 10}", lw=0.8,
                   label=f"{r.label} × {mag:g}")
        a.set_title(f"{_label(tr)}: deviation magnified", fontsize=7.0)
        a.legend(loc="upper center", bbox_to_anchor=(0.5, -0.2), frameon=False, fontsize=6.0,
                 handlelength=1.5, labelspacing=0.25, borderaxespad=0.0)
        a.set_aspect("equal", adjustable="datalim")
        a.set_xlabel(f"x [{p}m]")
        a.set_ylabel(f"y [{p}m]")
        style_axes(a)
    return fig


def plot_comparison(runs: Sequence[SimRun], fig: Any = None) -> Any:
    """RMS and maximum tracking error (worst axis) of every simulation, by trajectory and
    controller, on a log scale: every controller of the run side by side."""
    trajs = list(dict.fromkeys(r.trajectory for r in runs))
    ctrls = list(dict.fromkeys(r.label for r in runs))
    fig = new_figure(fig, 3.0)
    a_rms, a_max = axes_grid(fig, 1, 2, wspace_in=0.7, top_in=0.45, bottom_in=0.8)[0]
    width = 0.8 / max(len(ctrls), 1)
    for j, ctrl in enumerate(ctrls):
        for key, a in (("rms_error_m", a_rms), ("max_error_m", a_max)):
            vals = []
            for tr in trajs:
                v = [max(float(m.get(key) or 0.0) for m in (r.metrics.get("axes") or {}).values())
                     for r in runs if r.trajectory == tr and r.label == ctrl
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
    handles, labels = a_rms.get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", ncol=len(ctrls), frameon=False, fontsize=6.5)
    return fig

"""Shared pieces of the report's figures: a figure (or a region of a PDF page), axes with fixed
margins, and thinning of long curves.

Every plot function takes ``fig=None`` (then it makes a :class:`matplotlib.figure.Figure` of its
natural size) or a figure/sub-figure to draw into, and returns it: the HTML report saves the
figure as SVG, the PDF report draws the same function into a region of an A4 page.
Layout uses fixed margins in inches (no constrained layout: it draws every figure twice).
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["FIG_WIDTH_IN", "preload_drawing", "new_figure", "axes_grid", "thin", "minmax_thin",
           "style_axes"]

#: width of every report figure, inches (the A4 text width of the PDF)
FIG_WIDTH_IN = 7.0

_RC = {"font.size": 8.0, "axes.titlesize": 8.5, "axes.labelsize": 8.0, "legend.fontsize": 7.0,
       "xtick.labelsize": 7.0, "ytick.labelsize": 7.0, "lines.linewidth": 1.0,
       "axes.grid": False, "svg.fonttype": "none", "pdf.fonttype": 3,
       "axes.prop_cycle": None,
       # titles just above their axes (no tick labels go on top): matplotlib's automatic
       # title position measures every axis's tick labels first, an eighth of a figure's time
       "axes.titley": 1.0, "axes.titlepad": 4.0}


def preload_drawing() -> None:
    """Import the drawing modules the figures and both reports use (matplotlib's figure, its
    Agg, SVG and PDF writers): about a second, spent ahead of the first figure where a
    process can (``optnano run``'s figures worker)."""
    import matplotlib.backends.backend_agg  # noqa: F401
    import matplotlib.backends.backend_pdf  # noqa: F401
    import matplotlib.backends.backend_svg  # noqa: F401
    import matplotlib.figure  # noqa: F401


def rc() -> Any:
    """The matplotlib settings the report draws with (``matplotlib.rc_context(rc())``)."""
    from cycler import cycler

    out = dict(_RC)
    out["axes.prop_cycle"] = cycler(color=["#1f5fa8", "#d2691e", "#2e8b57", "#b22222",
                                           "#6a3d9a", "#8c564b", "#e377c2", "#555555",
                                           "#bcbd22", "#17becf"])
    return out


def new_figure(fig: Any, height_in: float, width_in: float = FIG_WIDTH_IN) -> Any:
    """``fig`` if given, else a new Agg figure of ``width_in`` x ``height_in`` inches."""
    if fig is not None:
        return fig
    from matplotlib.figure import Figure

    return Figure(figsize=(width_in, height_in), dpi=100)


def _size_in(fig: Any) -> tuple[float, float]:
    dpi = fig.get_figure(root=True).dpi if hasattr(fig, "get_figure") else fig.dpi
    bb = fig.bbox
    return bb.width / dpi, bb.height / dpi


def axes_grid(fig: Any, rows: int, cols: int = 1, left_in: float = 0.75, right_in: float = 0.15,
              top_in: float = 0.3, bottom_in: float = 0.45, hspace_in: float = 0.35,
              wspace_in: float = 0.7, sharex: bool | str = False, **kw: Any) -> np.ndarray:
    """A rows x cols array of axes with margins fixed in inches (whatever the figure's size)."""
    w, h = _size_in(fig)
    ah = max((h - top_in - bottom_in - hspace_in * (rows - 1)) / rows, 0.2)
    aw = max((w - left_in - right_in - wspace_in * (cols - 1)) / cols, 0.2)
    gs = dict(left=left_in / w, right=1 - right_in / w, top=1 - top_in / h, bottom=bottom_in / h,
              hspace=hspace_in / ah, wspace=wspace_in / aw)
    axes = fig.subplots(rows, cols, squeeze=False, sharex=sharex, gridspec_kw=gs, **kw)
    return np.asarray(axes)


def _decade_label(v: float, _pos: Any = None) -> str:
    """A decade as plain text: 0.01 ... 1000 as decimals, beyond that 1e-5, 1e6
    (matplotlib's default labels go through mathtext, which costs more than the rest of a
    figure; plain ASCII also reads the same in the PDF's core fonts)."""
    if v <= 0:
        return ""
    e = int(np.round(np.log10(v)))
    if -2 <= e <= 3:
        return f"{10.0 ** e:g}"
    return f"1e{e}"


def _FixedLocator() -> type:
    from matplotlib.ticker import FixedLocator

    return FixedLocator


def style_axes(ax: Any, log_x: bool = False) -> None:
    """Light major grid, no minor ticks, plain-text decade labels on log axes spanning a
    decade or more.

    Minor ticks and mathtext labels are most of matplotlib's drawing time; a report draws every
    figure twice (SVG and PDF), so they are left out.
    """
    from matplotlib.ticker import FuncFormatter, LogLocator, MaxNLocator, NullLocator

    del log_x  # the scale is read from the axes
    ax.grid(True, which="major", lw=0.35, color="0.85")
    for axis, scale, lim in ((ax.xaxis, ax.get_xscale(), ax.get_xlim()),
                             (ax.yaxis, ax.get_yscale(), ax.get_ylim())):
        if scale == "log":
            lo, hi = sorted(lim)
            if lo > 0 and hi / lo < 10:  # less than a decade: label the minor ticks too
                plain = FuncFormatter(lambda v, _pos: f"{v:.3g}")
                axis.set_major_formatter(plain)
                axis.set_minor_formatter(plain)
                continue
            axis.set_major_locator(LogLocator(base=10.0, numticks=7))
            axis.set_major_formatter(FuncFormatter(_decade_label))
        elif scale == "linear" and not isinstance(axis.get_major_locator(), _FixedLocator()):
            axis.set_major_locator(MaxNLocator(nbins=6, steps=[1, 2, 2.5, 5, 10]))
        axis.set_minor_locator(NullLocator())
    for s in ("top", "right"):
        ax.spines[s].set_visible(False)


def thin(n: int, max_points: int) -> np.ndarray:
    """Indices of at most ``max_points`` evenly spread samples of ``n``."""
    if n <= max_points:
        return np.arange(n)
    return np.unique(np.linspace(0, n - 1, max_points).round().astype(int))


def minmax_thin(t: np.ndarray, y: np.ndarray, max_points: int = 800) -> tuple[np.ndarray, np.ndarray]:
    """Thin a long signal keeping each bucket's minimum and maximum (peaks stay visible)."""
    n = t.size
    if n <= max_points:
        return t, y
    buckets = max_points // 2
    edges = np.linspace(0, n, buckets + 1).astype(int)
    idx = []
    for a, b in zip(edges[:-1], edges[1:]):
        if b <= a:
            continue
        seg = y[a:b]
        i, j = a + int(np.argmin(seg)), a + int(np.argmax(seg))
        idx.extend(sorted({i, j}))
    ii = np.asarray(idx)
    return t[ii], y[ii]

"""The seed papers' experiments drawn as the papers drew them, each with the paper's figure or
bound: the traces of ``seed_figures.json`` (written by the simulate step,
:mod:`optnano.seedrepro.compare`).

XY seed (001): the modes against the Y offset (Fig. 4b), the positioning noise at rest open and
closed loop and its distribution (Fig. 9), the steps and their error at steady state (Fig. 10),
the 5 mm circle about its fitted ellipse and the ellipse against the reference circle (Fig. 11).
Piezo seed (000): the open-loop coupling with and without eq. (10)'s compensation (Fig. 7), the
closed-loop circles' error (Fig. 10/11).
"""

from __future__ import annotations

from functools import partial
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from optnano.errors import ModelError
from optnano.report.content import FigureBlock
from optnano.report.figbase import axes_grid, new_figure, style_axes

__all__ = ["FIGURES_FILE", "load_seed_figures", "seed_figure_blocks"]

FIGURES_FILE = "seed_figures.json"
_SCHEMA = "optnano.seed-figures/1"
_PAPER = dict(color="#b22222", lw=0.9, ls="--")
#: characters of a 7 pt title over a half-width panel
_TITLE_CHARS = 60
#: a legend over noisy traces: on a white ground, readable where the data run under it
_OVER_DATA = dict(frameon=True, framealpha=0.85, facecolor="white", edgecolor="none")


def load_seed_figures(folder: Path) -> dict[str, Any] | None:
    """``folder/seed_figures.json``'s figures (None when absent).

    Raises
    ------
    ModelError
        The file is not such a document.
    """
    from optnano.jsonable import read_json

    path = Path(folder) / FIGURES_FILE
    if not path.exists():
        return None
    doc = read_json(path, "the seed figures' traces (seed_figures.json)")
    if not isinstance(doc, dict) or doc.get("schema") != _SCHEMA or not isinstance(
            doc.get("figures"), dict):
        raise ModelError(f"{path}: expected a document of schema {_SCHEMA} with a 'figures' "
                         f"object (received schema {doc.get('schema') if isinstance(doc, dict) else doc!r}).")
    return dict(doc["figures"])


def _arr(v: Any) -> np.ndarray:
    return np.asarray([np.nan if x is None else x for x in (v or [])], dtype=float)


def plot_modes(m: Mapping[str, Any], fig: Any = None) -> Any:
    """Fig. 4(b): the model's first two modes against the Y offset, the paper's points."""
    fig = new_figure(fig, 2.6)
    ax = axes_grid(fig, 1, 1, left_in=0.75, bottom_in=0.45)[0, 0]
    y = _arr(m["y_m"]) * 1e3
    ax.semilogy(y, _arr(m["f1_hz"]), color="C0", label="5-DOF model: rigid-body mode")
    ax.semilogy(y, _arr(m["f2_hz"]), color="C1", label="5-DOF model: second mode")
    p = m.get("paper") or {}
    py = _arr(p.get("y_m")) * 1e3
    ax.plot(py, _arr(p.get("f2_hz")), "o", color=_PAPER["color"], ms=5,
            label="paper: 1315 Hz (y = 0), 150 Hz (y = 5 mm)")
    ax.plot(py, _arr(p.get("f1_hz")), "s", color=_PAPER["color"], ms=4, mfc="none",
            label="paper: 18 Hz")
    ax.errorbar([5.0], [150.0], yerr=[[150 - 150 / 1.25], [150 * 0.25]], color=_PAPER["color"],
                capsize=3, lw=0.8)
    ax.set_xlabel("Y offset of the motion stage y_ms [mm]")
    ax.set_ylabel("natural frequency [Hz]")
    ax.legend(loc="upper right", fontsize=6.5, frameon=False)
    style_axes(ax)
    return fig


def plot_rest(r: Mapping[str, Any], fig: Any = None) -> Any:
    """Fig. 9: the encoder reading at rest, open and closed loop, and its distribution, with the
    paper's < 4 nm RMS (a normal distribution of 4 nm RMS)."""
    fig = new_figure(fig, 2.8)
    ax = axes_grid(fig, 1, 2, left_in=0.7, wspace_in=0.7, bottom_in=0.45, top_in=0.35)
    ts = float(r.get("ts_s") or 2e-4)
    series = [("open loop", (r.get("open") or {}).get("trace"), (r.get("open") or {}).get("rms_m"))]
    series += [(f"closed, {k}", v.get("trace"), v.get("rms_m"))
               for k, v in (r.get("closed") or {}).items()]
    bound = float(r.get("bound_m") or 4e-9)
    edges = np.linspace(-60, 60, 61)
    for i, (name, tr, rms) in enumerate(series):
        v = _arr(tr)
        if not v.size:
            continue
        v = (v - np.mean(v)) * 1e9
        t = np.arange(v.size) * ts * 1e3
        lab = f"{name} ({rms * 1e9:.3g} nm RMS)" if isinstance(rms, (int, float)) else name
        ax[0, 0].step(t, v, where="post", lw=0.6, color=f"C{i}", label=lab)
        ax[0, 1].hist(v, bins=edges, density=True, histtype="step", color=f"C{i}", lw=0.9)
    for s in (-bound, bound):
        ax[0, 0].axhline(s * 1e9, **_PAPER)
    ax[0, 0].plot([], [], **_PAPER, label=f"paper: < {bound * 1e9:g} nm RMS closed loop")
    x = np.linspace(-60, 60, 400)
    sd = bound * 1e9
    ax[0, 1].plot(x, np.exp(-0.5 * (x / sd) ** 2) / (sd * np.sqrt(2 * np.pi)), **_PAPER)
    ax[0, 0].set_xlabel("time [ms]")
    ax[0, 0].set_ylabel("encoder reading about its mean [nm]")
    ax[0, 1].set_xlabel("encoder reading about its mean [nm]")
    ax[0, 1].set_ylabel("probability density [1/nm]")
    ax[0, 0].legend(loc="upper center", bbox_to_anchor=(1.0, 1.17), ncol=2, fontsize=6.3,
                    frameon=False)
    for a in ax.flat:
        style_axes(a)
    return fig


def plot_steps(st: Mapping[str, Any], fig: Any = None) -> Any:
    """Fig. 10: each step (position against time) and its error at steady state, with the
    paper's < 4 nm RMS."""
    steps = list(st.get("steps") or [])
    fig = new_figure(fig, 2.3 * max(len(steps), 1) + 0.3)
    ax = axes_grid(fig, max(len(steps), 1), 2, left_in=0.75, wspace_in=0.75, hspace_in=0.55,
                   top_in=0.35)
    bound = float(st.get("bound_m") or 4e-9)
    for k, s in enumerate(steps):
        size = float(s["size_m"])
        sc, unit = (1e6, "µm") if size >= 1e-6 else (1e9, "nm")
        for i, (name, tr) in enumerate((s.get("runs") or {}).items()):
            if not tr:
                continue
            t = _arr(tr["t"])
            if i == 0:
                ax[k, 0].plot(t, _arr(tr["r"]) * sc, color="0.4", lw=0.8, ls=":", label="reference")
            ax[k, 0].step(t, _arr(tr["ym"]) * sc, where="post", color=f"C{i}", lw=0.7, label=name)
            settle = tr.get("settle_s")
            if isinstance(settle, (int, float)):
                keep = t >= float(settle) + 4 * float(st.get("ts_s") or 2e-4)  # after the move
                ax[k, 1].step(t[keep], _arr(tr["e"])[keep] * 1e9, where="post", color=f"C{i}",
                              lw=0.6, label=f"{name}: settled after {settle * 1e3:.0f} ms")
        for sg in (-bound, bound):
            ax[k, 1].axhline(sg * 1e9, **_PAPER)
        ax[k, 0].set_title(f"{s.get('label', '')} step", fontsize=7.5)
        ax[k, 0].set_ylabel(f"encoder reading [{unit}]")
        ax[k, 1].set_ylabel("error r − reading [nm]")
        ax[k, 1].set_title(f"at steady state (dashed: paper < {bound * 1e9:g} nm RMS)", fontsize=7.5)
        ax[k, 0].set_xlabel("time [s]")
        ax[k, 1].set_xlabel("time [s]")
        ax[k, 0].legend(fontsize=6.2, loc="lower right", **_OVER_DATA)
        ax[k, 1].legend(fontsize=6.2, loc="upper right", **_OVER_DATA)
        for a in ax[k]:
            style_axes(a)
    return fig


def _gaps(angle_deg: np.ndarray, gap_deg: float = 3.0) -> np.ndarray:
    """The angles with NaN where the fitted window leaves a gap (no line drawn across it)."""
    a = angle_deg.copy()
    if a.size > 1:
        a[1:][np.diff(angle_deg) > gap_deg] = np.nan
    return a


def plot_circle(c: Mapping[str, Any], fig: Any = None) -> Any:
    """Fig. 11: the path about its fitted ellipse (the paper's < 12 nm RMS) and the ellipse
    against the reference circle (the paper's approximately 2.25 um), by angle."""
    fig = new_figure(fig, 2.7)
    ax = axes_grid(fig, 1, 2, left_in=0.7, wspace_in=0.7, bottom_in=0.45, top_in=0.35)
    noise = float(c.get("noise_rms_m") or 12e-9)
    dev = float(c.get("deviation_m") or 2.25e-6)
    for i, (name, tr) in enumerate((c.get("runs") or {}).items()):
        if not tr:
            continue
        ang = _gaps(_arr(tr["angle_deg"]))
        rms = tr.get("rms_m")
        lab = f"{name} ({rms * 1e9:.3g} nm RMS)" if isinstance(rms, (int, float)) else name
        if tr.get("only") != "deviation":
            ax[0, 0].plot(ang, _arr(tr["about_ellipse_m"]) * 1e9, color=f"C{i}", lw=0.6, label=lab)
        mx = tr.get("max_deviation_m")
        lab2 = f"{name} (max {mx * 1e6:.3g} µm)" if isinstance(mx, (int, float)) else name
        ax[0, 1].plot(ang, _arr(tr["ellipse_minus_circle_m"]) * 1e6, color=f"C{i}", lw=0.9,
                      label=lab2)
    for s in (-noise, noise):
        ax[0, 0].axhline(s * 1e9, **_PAPER)
    for s in (-dev, dev):
        ax[0, 1].axhline(s * 1e6, **_PAPER)
    ax[0, 0].set_title(f"path about the fitted ellipse (dashed: paper < {noise * 1e9:g} nm RMS)",
                       fontsize=7.5)
    ax[0, 1].set_title(f"ellipse − reference circle (dashed: paper ~{dev * 1e6:g} µm)",
                       fontsize=7.5)
    ax[0, 0].set_ylabel("distance [nm]")
    ax[0, 1].set_ylabel("radial difference [µm]")
    for a in ax.flat:
        a.set_xlabel("angle about the centre [deg]")
        a.legend(fontsize=6.2, loc="lower right", **_OVER_DATA)
        style_axes(a)
    return fig


def plot_errors(e: Mapping[str, Any], fig: Any = None) -> Any:
    """Piezo seed: each experiment's error as the interferometer reads it against time, the
    paper's figure dashed (one panel per experiment)."""
    panels = list(e.get("panels") or [])
    rows = -(-max(len(panels), 1) // 2)
    fig = new_figure(fig, 2.1 * rows + 0.42)
    ax = axes_grid(fig, rows, 2, left_in=0.75, wspace_in=0.75, hspace_in=0.72, top_in=0.42)
    for k, p in enumerate(panels):
        a = ax.flat[k]
        for i, (name, tr) in enumerate((p.get("runs") or {}).items()):
            if tr:
                a.plot(_arr(tr["t"]), _arr(tr["e"]) * 1e9, color=f"C{i}", lw=0.6, label=name)
        b = p.get("bound_m")
        bounds = [float(x) for x in (b if isinstance(b, list) else [b]) if isinstance(x, (int, float))]
        sc, unit = (1e6, "µm") if bounds and max(bounds) >= 1e-6 else (1e9, "nm")
        for line in a.get_lines():
            line.set_ydata(np.asarray(line.get_ydata(), float) * sc / 1e9)
        for k2, bd in enumerate(bounds):
            for sg in (-bd, bd):
                a.axhline(sg * sc, **{**_PAPER, "ls": ("--", ":")[k2 % 2]})
        a.relim()
        a.autoscale_view()
        paper = "(paper: " + ", ".join(f"{bd * sc:g}" for bd in bounds) + f" {unit})"
        title = str(p.get("title", ""))
        # a half-width panel holds about 60 characters at 7 pt: a longer title breaks before
        # the paper's figure instead of running off the page
        a.set_title(title + ("\n" if len(title) + len(paper) > _TITLE_CHARS else " ") + paper,
                    fontsize=7.0)
        a.set_xlabel("time [s]")
        a.set_ylabel(f"error [{unit}]")
        a.legend(fontsize=6.0, loc="lower right", **_OVER_DATA)
        style_axes(a)
    for a in ax.flat[len(panels):]:
        a.set_visible(False)
    return fig


_XY: list[tuple[str, str, Callable[..., Any] | None, float, str]] = [
    ("modes", "seed-modes", plot_modes, 2.6,
     "Seed 001 Fig. 4(b): the 5-DOF model's first two modes against the motion stage's Y offset "
     "(eq. (2) lowering the DPFMs' axial stiffness), and the paper's values (red; the bar: the "
     "factor 1.25 its wording allows)."),
    ("rest", "seed-rest", plot_rest, 2.8,
     "Seed 001 Fig. 9: the encoder reading at rest, open loop (zero command) and closed loop, "
     "the first 0.4 s and the distribution of the whole record, at the stage's own amplifier "
     "(±10 A; dashed: the paper's < 4 nm RMS, and a normal distribution of 4 nm RMS)."),
    ("steps", "seed-steps", None, 0.0,
     "Seed 001 Fig. 10: the steps along X (left) and the error as the encoder reads it at "
     "steady state, from when the loop's linear transient is within one 5 nm count (right; "
     "dashed: the paper's < 4 nm RMS), at the stage's own amplifier (±10 A)."),
    ("circle", "seed-circle", plot_circle, 2.7,
     "Seed 001 Fig. 11: the 5 mm circle at 1 Hz, the encoder readings of the second half of the "
     "steady revolutions about their least-squares ellipse (left, identical axes) and that "
     "ellipse against the reference circle (right; with the plant varying along the path at "
     "the axes' mismatch whose out-of-round is closest to the paper's), the paper's figures "
     "dashed."),
]


def seed_figure_blocks(figures: Mapping[str, Any] | None) -> list[FigureBlock]:
    """The seed figures the traces give, in the paper's order."""
    if not figures:
        return []
    blocks = []
    for name, key, draw, height, caption in _XY:
        data = figures.get(name)
        if not data:
            continue
        if name == "steps":
            n = len(data.get("steps") or [])
            blocks.append(FigureBlock(key, caption, partial(plot_steps, data), 7.0, 2.3 * n + 0.3))
            continue
        assert draw is not None
        blocks.append(FigureBlock(key, caption, partial(draw, data), 7.0, height))
    e = figures.get("errors")
    if e and e.get("panels"):
        rows = -(-len(e["panels"]) // 2)
        blocks.append(FigureBlock("seed-errors", str(e.get("caption") or "Seed 000: the errors as "
                                  "the interferometer reads them, the paper's figures dashed."),
                                  partial(plot_errors, e), 7.0, 2.0 * rows + 0.3))
    return blocks

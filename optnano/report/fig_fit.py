"""The identification figure: data against the fitted model, phase on one branch."""

from __future__ import annotations

from typing import Any

import numpy as np

from optnano.frf import FRF
from optnano.plants import Plant
from optnano.report.figbase import axes_grid, new_figure, style_axes, thin
from optnano.report.plots import phases_on_one_branch

__all__ = ["plot_fit_panels"]


def plot_fit_panels(frf: FRF, plant: Plant, reference: Plant | None = None,
                    reference_label: str = "eq. (8) estimate", fig: Any = None,
                    max_points: int = 500) -> Any:
    """Magnitude, phase (one branch), coherence and residual of a fit.

    Parameters
    ----------
    frf : FRF
        The data (shown as receptance, output per input unit).
    plant : Plant
        The fitted model.
    reference : Plant, optional
        A second model drawn dashed (the seed's eq. (8) estimate from the first resonance).
    fig : Figure or SubFigure, optional
        Where to draw; default a new 7 x 6.4 in figure.
    max_points : int
        Data points drawn (evenly thinned; the residual uses every point).
    """
    fig = new_figure(fig, 6.0)
    rec = frf.to_receptance()
    f, H = rec.freq_hz, rec.H
    fd = np.geomspace(f[0], f[-1], 600)
    Hd, Hf = plant.freqresp(fd), plant.freqresp(f)
    ax = axes_grid(fig, 4, 1, sharex=True, hspace_in=0.12, top_in=0.12)[:, 0]
    a_mag, a_ph, a_coh, a_res = ax
    rel = np.abs(Hf / H - 1.0)
    worst = np.argsort(rel)[-3:]  # the outliers, drawn whatever the thinning
    k = np.union1d(thin(f.size, max_points), worst)
    units = f"{plant.units.get('output', 'm')}/{plant.units.get('input', 'V')}"
    a_mag.loglog(f[k], np.abs(H[k]), "-", lw=0.6, color="0.55", label="data")
    a_mag.loglog(fd, np.abs(Hd), "-", color="C0", label="fitted model")
    ph_d, ph_m = phases_on_one_branch(f, H, fd, Hd, Hf)  # the same branch for both
    shift = 360.0 * np.round(ph_m[0] / 360.0)  # ... starting within +-180 deg
    ph_d, ph_m = ph_d - shift, ph_m - shift
    a_ph.semilogx(f[k], ph_d[k], "-", lw=0.6, color="0.55")
    a_ph.semilogx(fd, ph_m, "-", color="C0")
    if reference is not None:
        Hr = reference.freqresp(fd)
        a_mag.loglog(fd, np.abs(Hr), "--", color="C1", label=reference_label)
        ph_r = np.degrees(np.unwrap(np.angle(Hr)))
        ph_r += 360 * np.round((ph_m[0] - ph_r[0]) / 360)
        a_ph.semilogx(fd, ph_r, "--", color="C1")
    a_mag.set_ylabel(f"|H| [{units}]")
    a_mag.legend(loc="lower left", frameon=False)
    a_ph.set_ylabel("phase [deg]")
    lo, hi = np.floor(min(ph_m.min(), np.min(ph_d)) / 90) * 90, np.ceil(max(ph_m.max(), np.max(ph_d)) / 90) * 90
    a_ph.set_yticks(np.arange(lo, hi + 1, 90 if hi - lo <= 540 else 180))
    if rec.coherence is not None:
        a_coh.semilogx(f[k], rec.coherence[k], "-", color="C2")
        a_coh.set_ylim(min(0.9, float(np.min(rec.coherence)) - 0.02), 1.005)
    else:
        a_coh.text(0.5, 0.5, "no coherence in the data", transform=a_coh.transAxes,
                   ha="center", va="center", color="0.4")
    a_coh.set_ylabel("coherence")
    a_res.loglog(f[k], np.maximum(rel[k], 1e-6), ".", ms=2.0, color="C3")
    a_res.loglog(f[worst], rel[worst], "o", ms=3.5, mfc="none", color="C3")
    a_res.set_ylabel("|model/data − 1|")
    a_res.set_xlabel("frequency [Hz]")
    for a in ax:
        style_axes(a, log_x=True)
    return fig

"""The identification figure: data against the fitted model, phase on one branch."""

from __future__ import annotations

from typing import Any

import numpy as np

from optnano.frf import FRF
from optnano.plants import Plant
from optnano.report.figbase import axes_grid, new_figure, style_axes, thin

__all__ = ["one_branch_phase_deg", "plot_fit_panels"]


def one_branch_phase_deg(model_dense: np.ndarray, f_dense: np.ndarray, model_at_data: np.ndarray,
                         data: np.ndarray, f_data: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Model and data phase (deg) on the same branch.

    The model's phase is unwrapped along the dense grid, starting in (-180, 180]; each data
    point is placed at the model's branch plus its own phase difference wrapped to
    (-180, 180], so data and model are never 360 deg apart (and noise cannot make the data's
    own unwrapping jump a branch).
    """
    ph_m = np.unwrap(np.angle(model_dense))
    ph_m -= 2 * np.pi * np.round(ph_m[0] / (2 * np.pi))
    branch = np.interp(f_data, f_dense, ph_m)  # the model's branch at the data frequencies
    # the model's exact phase at the data, moved onto that branch
    exact = np.angle(model_at_data)
    exact += 2 * np.pi * np.round((branch - exact) / (2 * np.pi))
    diff = np.angle(data / model_at_data)
    return np.degrees(ph_m), np.degrees(exact + diff)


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
    fig = new_figure(fig, 6.4)
    rec = frf.to_receptance()
    f, H = rec.freq_hz, rec.H
    fd = np.geomspace(f[0], f[-1], 600)
    Hd, Hf = plant.freqresp(fd), plant.freqresp(f)
    ax = axes_grid(fig, 4, 1, sharex=True, hspace_in=0.12, top_in=0.12)[:, 0]
    a_mag, a_ph, a_coh, a_res = ax
    k = thin(f.size, max_points)
    units = f"{plant.units.get('output', 'm')}/{plant.units.get('input', 'V')}"
    a_mag.loglog(f[k], np.abs(H[k]), ".", ms=2.0, color="0.5", label="data")
    a_mag.loglog(fd, np.abs(Hd), "-", color="C0", label="fitted model")
    ph_m, ph_d = one_branch_phase_deg(Hd, fd, Hf, H, f)
    a_ph.semilogx(f[k], ph_d[k], ".", ms=2.0, color="0.5")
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
    rel = np.abs(Hf / H - 1.0)
    a_res.loglog(f[k], np.maximum(rel[k], 1e-6), ".", ms=2.0, color="C3")
    worst = np.argsort(rel)[-3:]  # the outliers, whatever the thinning
    a_res.loglog(f[worst], rel[worst], "o", ms=3.5, mfc="none", color="C3")
    a_res.set_ylabel("|model/data − 1|")
    a_res.set_xlabel("frequency [Hz]")
    for a in ax:
        style_axes(a, log_x=True)
    return fig

"""Bode plots of an identification (data against model) and of tuned loops.

Figures are drawn with matplotlib's non-interactive Agg canvas (no display needed) and written
atomically as PNG.
"""

from __future__ import annotations

import io
import os
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from optnano.atomic import atomic_write
from optnano.frf import FRF
from optnano.gains import GainsDocument, gains_from_dict
from optnano.linsys.loop import LoopSpec
from optnano.linsys.loop import loop_response as linsys_loop_response
from optnano.plants import Plant
from optnano.report.figbase import style_axes

__all__ = ["plot_fit", "plot_loops", "loop_response", "phases_on_one_branch"]


def _figure(rows: int) -> Any:
    """An 8 in wide figure of ``rows`` stacked axes sharing x, with margins fixed in inches
    (room for the title, the tick labels and the axis labels; matplotlib's constrained layout
    would find about the same margins by drawing the figure twice, a third of its time)."""
    from matplotlib.figure import Figure

    width, height = 8.0, 2.6 * rows + 0.6
    left, right, top, bottom, gap = 0.8, 0.12, 0.32, 0.5, 0.15  # inches
    axes_h = (height - top - bottom - gap * (rows - 1)) / rows
    fig = Figure(figsize=(width, height), dpi=110)
    fig.subplots_adjust(left=left / width, right=1 - right / width, top=1 - top / height,
                        bottom=bottom / height, hspace=gap / axes_h)
    axes = fig.subplots(rows, 1, sharex=True)
    return fig, np.atleast_1d(axes)


def _save(fig: Any, path: str | os.PathLike[str]) -> Path:
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return atomic_write(path, buf.getvalue())


def plot_fit(frf: FRF, plant: Plant, path: str | os.PathLike[str], title: str = "") -> Path:
    """Bode plot of the data (receptance) and the fitted model, with the relative error.

    Parameters
    ----------
    frf : FRF
        The data (any quantity; shown as receptance, m per input unit).
    plant : Plant
        The fitted model.
    path : path-like
        PNG file to write.
    title : str
        Figure title.
    """
    rec = frf.to_receptance()
    f = rec.freq_hz
    dense = np.geomspace(f[0], f[-1], 2000)
    Hm = plant.freqresp(dense)
    fig, (a1, a2, a3) = _figure(3)
    a1.loglog(f, np.abs(rec.H), ".", ms=2, color="0.55", label="data")
    a1.loglog(dense, np.abs(Hm), "-", lw=1.2, color="C0", label="model")
    a1.set_ylabel(f"|H| [{plant.units.get('output', 'm')}/{plant.units.get('input', 'V')}]")
    a1.legend(loc="best", fontsize=8)
    ph_data, ph = phases_on_one_branch(f, rec.H, dense, Hm, plant.freqresp(f))
    a2.semilogx(f, ph_data, ".", ms=2, color="0.55")
    a2.semilogx(dense, ph, "-", lw=1.2, color="C0")
    a2.set_ylabel("phase [deg]")
    rel = np.abs(plant.freqresp(f) / rec.H - 1)
    a3.loglog(f, np.maximum(rel, 1e-6), ".", ms=2, color="C3")
    a3.set_ylabel("|model/data - 1|")
    a3.set_xlabel("frequency [Hz]")
    for a in (a1, a2, a3):
        style_axes(a)
    fig.suptitle(title or f"identification: {frf.source}", fontsize=10)
    return _save(fig, path)


def phases_on_one_branch(f_hz: np.ndarray, H_data: np.ndarray, dense_hz: np.ndarray,
                         H_dense: np.ndarray, H_model: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unwrapped phases, deg, of the data and of the model, on the same branch.

    The model's phase is unwrapped on its dense grid (where consecutive points are close); the
    data's phase is the model's at each data frequency plus the wrapped phase of data/model
    (within +-180 deg).  Unwrapping the data on its own grid instead follows noise or a coarse
    grid onto branches 360 deg away from the model's.

    Parameters
    ----------
    f_hz, H_data : numpy.ndarray
        The data's frequencies, Hz, and complex response.
    dense_hz, H_dense : numpy.ndarray
        The model on a dense grid covering ``f_hz``.
    H_model : numpy.ndarray
        The model at ``f_hz``.
    """
    ph_dense = np.unwrap(np.angle(H_dense))
    approx = np.interp(np.log(f_hz), np.log(dense_hz), ph_dense)
    ph_model = approx + np.angle(H_model * np.exp(-1j * approx))
    ph_data = ph_model + np.angle(H_data / H_model)
    return np.degrees(ph_data), np.degrees(ph_dense)


def loop_response(gains: Mapping[str, Any] | GainsDocument, plant: Plant, f_hz: np.ndarray,
                  compute_delay_samples: float | None = None) -> np.ndarray:
    """The loop gain L(j 2 pi f) of a gains document on a plant, as the tuner verified it.

    With a discrete controller: its sections on the unit circle times the exactly sampled plant
    (zero-order hold, computation delay of ``compute_delay_samples`` samples, default the
    document's ``loop.compute_delay_samples``, and the plant's own delay); otherwise the
    continuous C(s) from its zeros, poles and gain.  Evaluated by
    :func:`optnano.linsys.loop.loop_response`, the verifier's own loop.
    """
    doc = gains if isinstance(gains, GainsDocument) else gains_from_dict(gains)
    delay = doc.compute_delay_samples if compute_delay_samples is None else compute_delay_samples
    ts = doc.discrete.ts_s if doc.discrete is not None else None
    loop = LoopSpec(ts, delay)
    w = 2 * np.pi * np.asarray(f_hz, dtype=float)
    return linsys_loop_response(plant, w, loop, controller=doc.controller, discrete=doc.discrete)


def plot_loops(gains: Mapping[str, Any], plants: Sequence[Plant], names: Sequence[str],
               path: str | os.PathLike[str], fmin_hz: float = 1.0, fmax_hz: float | None = None,
               title: str = "") -> Path:
    """Bode plot of the loop gain on every plant, with the 0 dB and -180 deg lines.

    Parameters
    ----------
    gains : mapping
        A gains document (``optnano.gains/1``).
    plants, names : sequences
        The plants and their labels.
    path : path-like
        PNG file to write.
    fmin_hz, fmax_hz : float
        Frequency range (``fmax_hz`` defaults to the Nyquist frequency of a digital
        controller, else 10 kHz).
    """
    doc = gains_from_dict(gains)
    if fmax_hz is None:
        fmax_hz = 0.5 / doc.discrete.ts_s * 0.999 if doc.discrete is not None else 1e4
    f = np.geomspace(fmin_hz, fmax_hz, 3000)
    fig, (a1, a2) = _figure(2)
    for i, (p, n) in enumerate(zip(plants, names)):
        L = loop_response(doc, p, f)
        a1.semilogx(f, 20 * np.log10(np.abs(L)), lw=1.0, color=f"C{i % 10}", label=n)
        a2.semilogx(f, np.degrees(np.unwrap(np.angle(L))), lw=1.0, color=f"C{i % 10}")
    a1.axhline(0.0, color="k", lw=0.6)
    for k in (-1, -3, 1):
        a2.axhline(180.0 * k, color="k", lw=0.6, ls=":")
    a1.set_ylabel("|L| [dB]")
    a2.set_ylabel("phase of L [deg]")
    a2.set_xlabel("frequency [Hz]")
    a1.legend(loc="best", fontsize=7, ncol=2)
    for a in (a1, a2):
        style_axes(a)
    cons = gains.get("constraints", {})
    head = f"{gains.get('structure', '')} loop" + (
        f", GM >= {cons.get('gm_db')} dB, PM >= {cons.get('pm_deg')} deg" if cons else "")
    fig.suptitle(title or head, fontsize=10)
    return _save(fig, path)

"""Plant features: transmission zeros, natural frequencies and damping, the design grid."""

from __future__ import annotations

from typing import Sequence

import numpy as np

from optnano.linsys.loop import LoopSpec
from optnano.linsys.statespace import transmission_zeros
from optnano.plants.base import Plant

__all__ = ["transmission_zeros", "plant_features", "design_grid", "lightly_damped_modes",
           "lightly_damped_poles"]

#: phase lag (rad) of the plants' delay at the top of a continuous loop's grid
DELAY_PHASE_RAD = 20.0
#: damping ratio below which a pole or zero counts as lightly damped (a notch candidate)
LIGHT_DAMPING = 0.1


def plant_features(plant: Plant) -> tuple[np.ndarray, np.ndarray]:
    """(natural frequencies rad/s, damping ratios) of the plant's poles and zeros, s != 0."""
    ss = plant.state_space()
    A, B, C, D = (np.atleast_2d(np.asarray(v, dtype=float)) for v in (ss.A, ss.B, ss.C, ss.D))
    poles = np.linalg.eigvals(A) if A.size else np.zeros(0)
    try:
        zeros = transmission_zeros(A, B, C, D)
    except (ValueError, np.linalg.LinAlgError):
        zeros = np.zeros(0, dtype=complex)
    roots = np.concatenate([np.asarray(poles, complex), np.asarray(zeros, complex)])
    wn = np.abs(roots)
    keep = wn > 1e-9
    wn, roots = wn[keep], roots[keep]
    zeta = -roots.real / wn
    return wn, zeta


#: points of a digital loop's grid closing in on the Nyquist frequency (at 1 - 2^-k of it,
#: k = 3, 4, ...)
NYQUIST_POINTS = 6


def design_grid(plants: Sequence[Plant], loop: LoopSpec, per_decade: int = 100,
                w_min_rad_s: float | None = None, w_max_rad_s: float | None = None,
                cluster_points: int = 21) -> np.ndarray:
    """A log-spaced grid, rad/s, densified around every lightly damped pole and zero.

    ``cluster_points`` points span +-5 damping ratios around each mode (rad/s, relative).
    The range runs from a fiftieth of the lowest plant feature (at most 0.5 Hz) to the Nyquist
    frequency (digital) or a hundred times the highest feature (continuous; at least where a
    plant's delay alone lags by ``DELAY_PHASE_RAD``).
    """
    feats = [plant_features(p) for p in plants]
    wn_all = np.concatenate([f[0] for f in feats]) if feats else np.zeros(0)
    lo = w_min_rad_s or min(2 * np.pi * 0.5, (wn_all.min() / 50.0) if wn_all.size else 2 * np.pi * 0.1)
    if w_max_rad_s is not None:
        hi = w_max_rad_s
    elif loop.digital:
        hi = loop.nyquist_rad_s
    else:
        hi = max(100.0 * wn_all.max() if wn_all.size else 2 * np.pi * 1e4, 200.0 * lo)
        tau = max((float(p.delay_s) for p in plants), default=0.0)
        if tau > 0:  # up to where the delay alone has turned the phase by DELAY_PHASE_RAD
            hi = max(hi, DELAY_PHASE_RAD / tau)
    n = max(int(np.ceil(np.log10(hi / lo) * per_decade)), 50)
    grid = [np.geomspace(lo, hi, n)]
    u = np.linspace(-5.0, 5.0, max(int(cluster_points), 3))
    for wn, zeta in feats:
        for w0, z0 in zip(wn, zeta):
            if 0 <= z0 < 0.3 and lo < w0 < hi:
                pts = w0 * (1.0 + max(z0, 1e-4) * u)
                grid.append(pts[(pts > lo) & (pts < hi)])
    g = np.unique(np.concatenate(grid))
    # drop points closer than 1e-6 relative (duplicates after clustering)
    keep = np.concatenate([[True], np.diff(np.log(g)) > 1e-6])
    out = g[keep]
    if loop.digital:
        # the curve must be checked up to the Nyquist frequency itself (where a digital loop is
        # real): a hole below it lets the optimiser move the curve through -1 unseen; a
        # controller pole near z = -1 (a corner far above the Nyquist frequency) makes a
        # feature narrower than the log spacing there, hence the points closing in on it
        top = loop.nyquist_rad_s * (1 - 1e-6)
        near = top * (1.0 - 0.5 ** np.arange(3, 3 + NYQUIST_POINTS))
        out = np.unique(np.concatenate([out[out < top * (1 - 1e-6)], near]))
        keep = np.concatenate([[True], np.diff(np.log(out)) > 2e-3])
        out = np.append(out[keep], top)
    return out


def lightly_damped_modes(plants: Sequence[Plant], w_min_rad_s: float, w_max_rad_s: float,
                         zeta_max: float = LIGHT_DAMPING) -> tuple[float, ...]:
    """Natural frequencies (rad/s, sorted, unique) of the plants' lightly damped poles and
    zeros (damping ratio below ``zeta_max``) strictly inside (``w_min_rad_s``, ``w_max_rad_s``)."""
    out: set[float] = set()
    for p in plants:
        wn, zeta = plant_features(p)
        out |= {float(v) for v, z in zip(wn, zeta) if 0 <= z < zeta_max and w_min_rad_s < v < w_max_rad_s}
    return tuple(sorted(out))


def lightly_damped_poles(plants: Sequence[Plant], w_min_rad_s: float, w_max_rad_s: float,
                         zeta_max: float = LIGHT_DAMPING) -> tuple[tuple[float, float], ...]:
    """(natural frequency rad/s, damping ratio) of the plants' lightly damped poles (damping
    below ``zeta_max``) strictly inside (``w_min_rad_s``, ``w_max_rad_s``), sorted, each pair
    once (to 1e-9 relative)."""
    out: list[tuple[float, float]] = []
    for p in plants:
        A = np.atleast_2d(np.asarray(p.state_space().A, dtype=float))
        ev = np.linalg.eigvals(A) if A.size else np.zeros(0, complex)
        ev = ev[(ev.imag > 0) & (np.abs(ev) > w_min_rad_s) & (np.abs(ev) < w_max_rad_s)]
        for r in ev:
            wn, zeta = float(abs(r)), float(-r.real / abs(r))
            if 0 <= zeta < zeta_max and not any(abs(wn - w) <= 1e-9 * wn and abs(zeta - z) <= 1e-9
                                                for w, z in out):
                out.append((wn, zeta))
    return tuple(sorted(out))

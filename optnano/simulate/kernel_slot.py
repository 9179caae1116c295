"""The Python controller slot's compiled stretch: the MPC's unconstrained shortcut and the stage,
sample after sample, in one compiled call (numba, the interpreter lock released).

An :class:`~optnano.mpc.MpcController` whose QP's unconstrained optimum meets every bound
applies it as one product ``g = G [z; 1]`` (:mod:`optnano.mpc.shortcut`); that is all its step
does then.  :func:`shortcut_stretch` runs those steps here, each followed by the stage's sample
(:func:`~optnano.simulate.kernel.stage_step`, the same function the Python slot calls), and
stops at the first sample whose product does not meet every bound: the slot then runs that
sample's step in Python (the QP solver's path), as it does for every sample without this.

The product is ``np.dot``, which numba hands to the same BLAS routine (``dgemv``, transposed,
on a C-ordered matrix) as NumPy's ``G @ z`` in the controller's Python step; the copies, the
check and the stage are the same operations in the same order, so the commands, states and
outputs are those of the Python step (``tests/test_simulate_slot_shortcut.py`` compares them).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from optnano.jit import njit
from optnano.simulate.kernel import cycle_counter, stage_step

__all__ = ["shortcut_stretch"]


@njit(cache=True, nogil=True)
def shortcut_stretch(k0: int, G: np.ndarray, zc: np.ndarray, zy: int, zr: int, zu: int,
                     n_state: int, c0: int, c1: int, margin: float, padded: np.ndarray,
                     horizon: int, tick_s: float, secs: np.ndarray, raw: np.ndarray,
                     W: np.ndarray, noise_u: np.ndarray, eff: np.ndarray, hyst: np.ndarray,
                     w: np.ndarray, cmd: np.ndarray, u_out: np.ndarray, sat: np.ndarray,
                     z: np.ndarray, zn: np.ndarray, step_m: Any, out_c: Any, d: int, lag: int,
                     ring: np.ndarray, D: np.ndarray, noise_y: np.ndarray, sens: np.ndarray,
                     y_out: np.ndarray, ym_out: np.ndarray,
                     div_bound: float) -> tuple[int, int, int]:
    """Samples ``k0``, ``k0 + 1``, ... of the loop while the controller's shortcut applies.

    Per sample k: the controller's ``[z; 1]`` (``zc``) takes the measured outputs ``ym_out[k]``
    at ``zy`` and the preview ``padded[k + 1 : k + 1 + horizon]`` (time-major) at ``zr``;
    ``g = G zc``; when every check row ``g[c0:c1]`` is at most ``-margin`` the controller's
    next state ``g[nu : nu + n_state]`` goes to ``zc[:n_state]``, its command ``g[:nu]`` to
    ``zc[zu:]`` and to the stage (:func:`~optnano.simulate.kernel.stage_step` with the
    remaining arguments, as the Python slot calls it).  ``secs[k]`` is the controller's time,
    s (cycle counter, ``tick_s`` seconds per tick).

    Returns
    -------
    (k, steps, code) : (int, int, int)
        The first sample not done (the shortcut does not apply there, or the end), the
        controller steps taken, and the stage's code of the last sample (0; 1 a command not
        finite; 2 an output of sample k left ``div_bound``).
    """
    n, ny, nu = ym_out.shape[0], ym_out.shape[1], raw.size
    g = np.empty(G.shape[0])
    for k in range(k0, n):
        t0 = cycle_counter()
        for j in range(ny):
            zc[zy + j] = ym_out[k, j]
        for i in range(horizon):
            for j in range(ny):
                zc[zr + i * ny + j] = padded[k + 1 + i, j]
        np.dot(G, zc, g)
        for i in range(c0, c1):
            if not g[i] <= -margin:  # a bound would bind, or not finite: the solver's path
                return k, k - k0, 0
        for i in range(n_state):
            zc[i] = g[nu + i]
        for j in range(nu):
            zc[zu + j] = g[j]
            raw[j] = g[j]
        secs[k] = (cycle_counter() - t0) * tick_s
        code = stage_step(k, raw, W, noise_u, eff, hyst, w, cmd, u_out, sat, z, zn, step_m,
                          out_c, d, lag, ring, D, noise_y, sens, y_out, ym_out, div_bound)
        if code != 0:
            return k + 1, k - k0 + 1, code
    return n, n - k0, 0

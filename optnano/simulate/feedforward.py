"""Model feedforward: the low-frequency inverse of a plant channel, added to a feedback loop.

A reference known in advance (a trajectory) can be fed forward through an inverse of the plant,
u = C(s) (r - y) + F(s) r, so that the feedback only corrects what the model misses.  For a
trajectory slow against the plant's modes the inverse that matters is its expansion about
s = 0: F(s) = k + b s + m s^2 with the exact Taylor coefficients of 1 / (G(s) e^(-s tau)), tau
the delay from the command to the plant (the plant's own delay, the computation delay and half
a sample of zero-order hold).  For an m-b-k plant without delay this is m s^2 + b s + k exactly,
the seed 000 eq. (9) inverse; for a many-mode plant it is that of its low-frequency behaviour.
The controller then adds m a_r + b v_r + k r, from the trajectory's exact velocity and
acceleration.
"""

from __future__ import annotations

import numpy as np

from optnano.errors import InputError
from optnano.linsys.mimo import MimoSystem

__all__ = ["low_frequency_inverse", "loop_lag_s"]


def loop_lag_s(system: MimoSystem, ts_s: float, compute_delay_samples: float) -> float:
    """Delay from a command computed at t_k to its effect on the plant, on average, s: the
    plant's delay, the computation delay and half a sample of zero-order hold."""
    return float(system.delay_s + (compute_delay_samples + 0.5) * ts_s)


def low_frequency_inverse(system: MimoSystem, axis: str, lag_s: float) -> tuple[float, float, float]:
    """(m, b, k): 1 / (G(s) e^(-s lag_s)) = k + b s + m s^2 + O(s^3) for the channel ``axis``.

    Parameters
    ----------
    system : MimoSystem
        The plant (its delay is replaced by ``lag_s``, which should include it).
    axis : str
        The channel axis -> axis.
    lag_s : float
        Delay from command to plant, s.

    Returns
    -------
    tuple of float
        m (command units s^2/m), b (command units s/m), k (command units/m).

    Raises
    ------
    InputError
        The channel has no static gain (an integrator) or a zero one.
    """
    ch = system.channel(axis, axis)
    A, B, C, D = ch.A, ch.B, ch.C, ch.D
    try:
        x1 = np.linalg.solve(A, B)  # A^-1 B
        x2 = np.linalg.solve(A, x1)
        x3 = np.linalg.solve(A, x2)
    except np.linalg.LinAlgError as exc:
        raise InputError(f"axis {axis}: the plant has no static gain (an integrator), so it has no "
                         "low-frequency inverse to feed forward.") from exc
    # G(s) = D + C (sI - A)^-1 B = (D - C A^-1 B) - C A^-2 B s - C A^-3 B s^2 - ...
    g0 = float((D - C @ x1)[0, 0])
    g1 = float(-(C @ x2)[0, 0])
    g2 = float(-(C @ x3)[0, 0])
    if not (np.isfinite(g0) and abs(g0) > 0 and np.isfinite(g1) and np.isfinite(g2)):
        raise InputError(f"axis {axis}: the plant's static gain is {g0:.3g}; it has no "
                         "low-frequency inverse to feed forward.")
    k = 1.0 / g0
    b = -g1 / g0 ** 2
    m = (g1 ** 2 - g0 * g2) / g0 ** 3
    # times e^(s lag) = 1 + lag s + lag^2 s^2 / 2
    return m + b * lag_s + 0.5 * k * lag_s ** 2, b + k * lag_s, k

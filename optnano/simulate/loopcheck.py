"""Is the simulated loop stable?  The closed-loop poles of its linear part, before running it.

The sampled plant (delay states and creep included) and the controllers' discrete sections (an
smc document's linear equivalent inside the boundary layer) close one linear loop; a pole outside
the unit circle means the simulation would diverge, which is reported instead of simulated.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np
from scipy.linalg import block_diag

from optnano.lti import ZohHold
from optnano.lti.delay import check_delay_states
from optnano.linsys.sos import sos_state_space
from optnano.simulate.controllers import AxisController, ControllerKind

__all__ = ["closed_loop_radius", "closed_loop_radii"]


def closed_loop_radius(sampled: ZohHold, ctrls: Sequence[AxisController],
                       W: np.ndarray) -> tuple[float, float]:
    """(largest |z| of the closed-loop poles, its frequency in Hz); (0, 0) without feedback."""
    feedback = [c.kind in (ControllerKind.SOS, ControllerKind.SMC) and c.sos is not None for c in ctrls]
    if not any(feedback):
        return 0.0, 0.0
    plant = sampled.system()
    blocks = _controller_blocks(ctrls, feedback)
    lam = np.linalg.eigvals(_closed_loop(plant.A, plant.B, plant.C, W, blocks))
    return _largest(lam, sampled.ts)


def closed_loop_radii(sampled: Sequence[ZohHold], ctrls: Sequence[AxisController],
                      W: np.ndarray) -> list[tuple[float, float]]:
    """:func:`closed_loop_radius` of each sampled plant (of one shape; the same controllers
    and ``W``), the closed-loop matrices stacked into one eigenvalue call (each matrix is the
    one :func:`closed_loop_radius` builds; LAPACK solves each alone).

    Raises
    ------
    InputError
        A plant's delay is too long to hold as states (as :meth:`ZohHold.system`).
    """
    feedback = [c.kind in (ControllerKind.SOS, ControllerKind.SMC) and c.sos is not None for c in ctrls]
    if not any(feedback):
        return [(0.0, 0.0)] * len(sampled)
    blocks = _controller_blocks(ctrls, feedback)
    mats = []
    for sp in sampled:
        check_delay_states(sp.d * sp.ts + sp.frac_s, sp.ts, "the sampled plant")
        Ad, Bd, Cd, _ = sp.state_matrices()
        mats.append(_closed_loop(Ad, Bd, Cd, W, blocks))
    lams = np.linalg.eigvals(np.stack(mats))
    return [_largest(lam, sp.ts) for lam, sp in zip(lams, sampled)]


def _closed_loop(Ad: np.ndarray, B: np.ndarray, Cd: np.ndarray, W: np.ndarray,
                 blocks: tuple[np.ndarray, ...]) -> np.ndarray:
    """The closed loop's state matrix: the sampled plant (A, B W, C) and the controllers."""
    Ac, Bc, Cc, Dc = blocks
    Bd = B @ W
    return np.block([[Ad - Bd @ Dc @ Cd, Bd @ Cc], [-Bc @ Cd, Ac]])


def _largest(lam: np.ndarray, ts: float) -> tuple[float, float]:
    """(the largest |z| of ``lam``, its frequency in Hz)."""
    i = int(np.argmax(np.abs(lam)))
    return float(np.abs(lam[i])), float(abs(np.angle(lam[i])) / (2 * np.pi * ts))


_BLOCKS: dict[tuple[Any, ...], tuple[np.ndarray, ...]] = {}


def _controller_blocks(ctrls: Sequence[AxisController],
                       feedback: list[bool]) -> tuple[np.ndarray, ...]:
    """The controllers' sections as one state space (Ac, Bc, Cc, Dc), kept per controllers
    (a sweep's points share them)."""
    key = tuple((fb, None if c.sos is None else c.sos.tobytes()) for c, fb in zip(ctrls, feedback))
    if key not in _BLOCKS:
        if len(_BLOCKS) > 64:
            _BLOCKS.clear()
        _BLOCKS[key] = _controller_state_space(ctrls, feedback)
    return _BLOCKS[key]


def _controller_state_space(ctrls: Sequence[AxisController],
                            feedback: list[bool]) -> tuple[np.ndarray, ...]:
    blocks = []
    for ctrl, fb in zip(ctrls, feedback):
        if fb and ctrl.sos is not None:
            blocks.append(sos_state_space(ctrl.sos))
        else:
            blocks.append((np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.zeros((1, 1))))
    Ac = block_diag(*[b[0] for b in blocks]) if any(b[0].size for b in blocks) else np.zeros((0, 0))
    nc = Ac.shape[0]
    Bc = np.zeros((nc, len(ctrls)))
    Cc = np.zeros((len(ctrls), nc))
    Dc = np.zeros((len(ctrls), len(ctrls)))
    off = 0
    for i, (a, b, c, d) in enumerate(blocks):
        n = a.shape[0]
        Bc[off:off + n, i:i + 1], Cc[i:i + 1, off:off + n], Dc[i, i] = b, c, d[0, 0]
        off += n
    return Ac, Bc, Cc, Dc

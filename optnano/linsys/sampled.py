"""Sampled plants: the exact zero-order-hold discretisation of a continuous plant with delay.

The plant is discretised *exactly* (ZOH with the fractional part of the total delay, Franklin &
Powell's modified z-transform), so the frequency response and the closed-loop poles computed
from it are those of the real sampled-data loop, aliasing included.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from optnano.errors import ModelError
from optnano.linsys.mimo import mimo_from_plant
from optnano.plants.base import Plant, StateSpaceData

__all__ = ["SampledPlant", "ModalSampled", "sample_plant", "MODAL_COND_MAX"]


@dataclass(frozen=True)
class ModalSampled:
    """The sampled plant in the eigenbasis of its ZOH transition matrix Phi, for fast
    frequency responses:

    P_d(z) = sum_i c_i (g0_i z^-d + g1_i z^-(d+1)) / (z - mu_i) + D z^-idx.
    """

    mu: np.ndarray
    c: np.ndarray
    g0: np.ndarray
    g1: np.ndarray
    d: int
    direct: float
    idx: int

    def freqresp_z(self, z: np.ndarray) -> np.ndarray:
        """P_d(z) at the points ``z`` (complex)."""
        inv = 1.0 / (z[:, None] - self.mu[None, :])
        zd = z ** (-self.d)
        out = zd * (inv @ (self.c * self.g0)) + zd / z * (inv @ (self.c * self.g1))
        if self.direct != 0.0:
            out = out + self.direct * z ** (-self.idx)
        return out


#: the eigenbasis is used when its condition number is below this (else a batched solve)
MODAL_COND_MAX = 1e6


@dataclass(frozen=True)
class SampledPlant:
    """A discrete-time state-space plant: x[k+1] = A x[k] + B u[k], y[k] = C x[k] + D u[k].

    ``modal`` (when the transition matrix has a well-conditioned eigenbasis) gives the same
    frequency response in O(n) per frequency instead of a linear solve.
    """

    ss: StateSpaceData
    ts_s: float
    modal: ModalSampled | None = None

    def freqresp_w(self, w_rad_s: np.ndarray) -> np.ndarray:
        """P_d(exp(j w ts)) at angular frequencies ``w_rad_s`` (rad/s), complex."""
        w = np.asarray(w_rad_s, dtype=float).ravel()
        z = np.exp(1j * w * self.ts_s)
        if self.modal is not None:
            return self.modal.freqresp_z(z)
        return self.freqresp_solve(w)

    def freqresp_solve(self, w_rad_s: np.ndarray) -> np.ndarray:
        """P_d(exp(j w ts)) by a batched linear solve of the full state space (the reference)."""
        w = np.asarray(w_rad_s, dtype=float).ravel()
        z = np.exp(1j * w * self.ts_s)
        A, B, C, D = self.ss.A, self.ss.B, self.ss.C, self.ss.D
        n = A.shape[0]
        M = z[:, None, None] * np.eye(n)[None] - A[None]
        X = np.linalg.solve(M, np.broadcast_to(B.astype(complex), (w.size,) + B.shape))
        return (np.einsum("on,wni->woi", C, X) + D[None])[:, 0, 0]


def sample_plant(plant: Plant, ts_s: float, extra_delay_s: float = 0.0) -> SampledPlant:
    """Exact ZOH discretisation of ``plant`` with its delay plus ``extra_delay_s``.

    The total delay tau = d ts + tau' (0 <= tau' < ts) becomes d + 1 input-delay states; the
    fractional part splits the held input between two samples (Gamma_1, Gamma_0).  The
    sampling is :meth:`optnano.linsys.mimo.MimoSystem.sample` (one implementation for the
    tuner, the simulator and the MPC); this adds the SISO eigenbasis form for fast responses.

    Parameters
    ----------
    plant : Plant
        Continuous plant (its ``delay_s`` is included).
    ts_s : float
        Sample time, s.
    extra_delay_s : float
        Further delay, s (the computation delay).

    Raises
    ------
    InputError
        The total delay is longer than :data:`optnano.linsys.delay.MAX_DELAY_SAMPLES` samples.
    ModelError
        The plant is not single-input single-output.
    """
    sysm = mimo_from_plant(plant)
    if sysm.n_inputs != 1 or sysm.n_outputs != 1:
        raise ModelError("the tuner needs a single-input single-output plant "
                         f"(received {sysm.n_outputs} outputs, {sysm.n_inputs} inputs).")
    sm = sysm.sample(ts_s, float(extra_delay_s) / ts_s)
    ss = sm.augmented()
    return SampledPlant(ss, float(ts_s), _modal(sm.Phi, sm.G0, sm.G1, sm.C,
                                                float(sm.D[0, 0]), sm.d, sm.feedthrough_lag))


def _modal(Phi: np.ndarray, G0: np.ndarray, G1: np.ndarray, C: np.ndarray, direct: float,
           d: int, idx: int) -> ModalSampled | None:
    """The eigenbasis form of the sampled plant, or None if Phi's is ill-conditioned."""
    if Phi.shape[0] == 0:
        return None
    mu, V = np.linalg.eig(Phi)
    cond = np.linalg.cond(V)
    if not (np.isfinite(cond) and cond < MODAL_COND_MAX):
        return None
    Vi = np.linalg.inv(V)
    return ModalSampled(mu, (C.astype(complex) @ V).ravel(), (Vi @ G0).ravel(),
                        (Vi @ G1).ravel(), d, direct, idx)

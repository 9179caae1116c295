"""The coupled plant an MPC is built on, and its exact discrete model with the computation delay.

A coupled plant is a :class:`~optnano.linsys.mimo.MimoSystem` with two or more axes (the
contract's "Coupled plants": input i drives axis i, output j is the position of axis j), read
from a coupled model document (``optnano plant PROBLEM --coupled``) or a problem file whose
plant is coupled.  :func:`discretise` samples it exactly (zero-order hold, computation and
transport delay folded into a buffer of past commands) with
:meth:`~optnano.linsys.mimo.MimoSystem.sample`.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from optnano.errors import ModelError
from optnano.linsys.mimo import MimoSystem, load_mimo, mimo_from_plant

__all__ = ["DiscreteModel", "load_coupled_plant", "check_coupled", "discretise"]


def check_coupled(sysm: MimoSystem, source: str) -> MimoSystem:
    """``sysm`` if it has two or more axes, else a ModelError (no coupling information)."""
    if sysm.n_inputs < 2:
        raise ModelError(f"{source}: a single-axis plant has no coupling information; an MPC "
                         "needs a coupled plant (a coupled ss document with axes, from optnano "
                         "plant PROBLEM --coupled, or a problem file with a coupled plant).")
    return sysm


def load_coupled_plant(path: str | os.PathLike[str]) -> MimoSystem:
    """A coupled plant from a model document (``.json``) or a problem file / bundled name.

    Raises
    ------
    ModelError
        Unreadable file, or a plant without coupling information (single axis).
    """
    p = Path(path)
    if p.suffix.lower() == ".json":
        return check_coupled(load_mimo(p), str(p))
    from optnano.problem import load_problem

    problem = load_problem(str(path))
    return check_coupled(mimo_from_plant(problem.system()), str(problem.path))


@dataclass(frozen=True)
class DiscreteModel:
    """``xi_(k+1) = A xi_k + B u_k``, ``y_k = C xi_k + D u_k``; xi = [plant states; past commands].

    Attributes
    ----------
    A, B, C, D : numpy.ndarray
        Discrete matrices, the delay included.
    n_plant : int
        Number of plant states (the first entries of xi); the rest are the buffer
        u_(k-1), ..., u_(k-M) (M = ``n_buffer``).
    n_buffer : int
        Number of buffered commands.
    held : numpy.ndarray
        ``n_plant x nu``: the plant-state response to a constant input over one sample (for an
        input disturbance and the steady state).
    ts_s, delay_s : float
        Sample time and the whole delay tau = transport delay + compute delay (s).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    n_plant: int
    n_buffer: int
    held: np.ndarray
    ts_s: float
    delay_s: float


def discretise(plant: MimoSystem, ts_s: float, compute_delay: float = 1.0) -> DiscreteModel:
    """Exact ZOH model of ``plant`` at ``ts_s`` with ``compute_delay`` samples of delay.

    The command u_k is held from t_k + tau to t_(k+1) + tau, tau = plant.delay_s +
    compute_delay ts_s (see :meth:`optnano.linsys.mimo.MimoSystem.sample`).  A buffer block
    that the model never reads (the split-hold block when the delay is a whole number of
    samples) is dropped.
    """
    sm = plant.sample(ts_s, compute_delay)
    aug = sm.augmented()
    n, nu = plant.n_states, plant.n_inputs
    A, B, C, D = aug.A, aug.B, aug.C, aug.D
    M = (A.shape[0] - n) // nu
    used = M
    while used > 0:  # drop trailing blocks nothing reads
        cols = slice(n + (used - 1) * nu, n + used * nu)
        if np.any(A[:, cols] != 0) or np.any(C[:, cols] != 0):
            break
        used -= 1
    keep = n + used * nu
    return DiscreteModel(A[:keep, :keep], B[:keep], C[:, :keep], D, n, used, sm.G0 + sm.G1,
                         float(ts_s), plant.delay_s + compute_delay * ts_s)

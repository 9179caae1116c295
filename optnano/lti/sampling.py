"""Exact zero-order-hold sampling of a continuous :class:`~optnano.lti.system.System`.

A controller running at ``ts`` computes u_k at t_k; the plant receives it from t_k + tau to
t_(k+1) + tau, tau = delay_s + compute_delay * ts.  With tau = d ts + f (0 <= f < ts) the state
at the sample instants obeys (Franklin & Powell's modified z-transform)::

    x[k+1] = Phi x[k] + Gamma0 u[k-d] + Gamma1 u[k-d-1]
    Phi = e^(A ts),  Gamma0 = int_0^(ts-f) e^(A s) ds B,  Gamma1 = e^(A (ts-f)) int_0^f e^(A s) ds B

exact at t_k whatever the input.  :class:`ZohHold` is that form (the simulator runs it with a
ring buffer of past commands, so a long delay costs no states); :meth:`ZohHold.system` folds the
delay line into d + 1 blocks of input states, a plain sampled :class:`System` (what
:meth:`System.sample` returns).  The same hold gives fast frequency responses in the eigenbasis
of Phi (:class:`ModalForm`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
from scipy.linalg import expm

from optnano.errors import InputError, ModelError
from optnano.lti.delay import check_delay_states
from optnano.lti.system import System

__all__ = ["ZohHold", "ModalForm", "zoh_hold", "zoh_many", "zoh_integral", "zoh_integrals",
           "split_delay", "MODAL_COND_MAX"]

#: the eigenbasis form is used when its condition number is below this (else a batched solve)
MODAL_COND_MAX = 1e6


def zoh_integral(A: np.ndarray, B: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """(e^(A h), int_0^h e^(A s) ds B) from one augmented matrix exponential."""
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n], M[:n, n:] = A * h, B * h
    E = expm(M)
    return E[:n, :n], E[:n, n:]


def split_delay(tau_s: float, ts: float) -> tuple[int, float]:
    """(d, f): tau = d ts + f with 0 <= f < ts (a fraction below 1e-12 ts is 0)."""
    d = int(np.floor(tau_s / ts + 1e-12))
    frac = max(tau_s - d * ts, 0.0)
    return d, (0.0 if frac < 1e-12 * ts else frac)


@dataclass(frozen=True)
class ModalForm:
    """A sampled hold in the eigenbasis of Phi, for fast frequency responses::

        P_ij(z) = sum_m c_im (g0_mj z^-d + g1_mj z^-(d+1)) / (z - mu_m) + D_ij z^-lag
    """

    mu: np.ndarray
    c: np.ndarray
    g0: np.ndarray
    g1: np.ndarray
    d: int
    D: np.ndarray
    lag: int

    def freqresp_z(self, z: np.ndarray) -> np.ndarray:
        """P(z) at the points ``z`` (complex), shape ``(n_z, ny, nu)``."""
        inv = 1.0 / (z[:, None] - self.mu[None, :])
        zd = z ** (-self.d)
        ny, nu = self.D.shape
        out = np.empty((z.size, ny, nu), dtype=complex)
        for i in range(ny):
            for j in range(nu):
                g = zd * (inv @ (self.c[i] * self.g0[:, j])) + zd / z * (inv @ (self.c[i] * self.g1[:, j]))
                if self.D[i, j] != 0.0:
                    g = g + self.D[i, j] * z ** (-self.lag)
                out[:, i, j] = g
        return out


@dataclass(frozen=True)
class ZohHold:
    """The plant at the sample instants of a controller running at ``ts``, delay not yet states.

    x[k+1] = Phi x[k] + G0 u[k-d] + G1 u[k-d-1]; y[k] = C x[k] + D u(t_k - tau), where the input
    in force at t_k is u[k-d] when f = 0 and u[k-d-1] otherwise (:attr:`feedthrough_lag`).

    Attributes
    ----------
    Phi, G0, G1, C, D : numpy.ndarray
        Transition, the two input matrices of the split hold, the plant's output matrices.
    ts : float
        Sample time, s.
    d : int
        Whole samples of the total delay.
    frac_s : float
        Fractional part of the total delay, s (0 <= frac_s < ts).
    tau_s : float
        The total delay, s (transport plus computation).
    axes : tuple of str
        The channels' names.
    units : dict
        The channels' units.
    """

    Phi: np.ndarray
    G0: np.ndarray
    G1: np.ndarray
    C: np.ndarray
    D: np.ndarray
    ts: float
    d: int
    frac_s: float
    tau_s: float
    axes: tuple[str, ...] = ()
    units: dict[str, str] = field(default_factory=dict)

    @property
    def feedthrough_lag(self) -> int:
        """Samples between u[k] and the input in force at t_k (d, or d + 1 with a fraction)."""
        return self.d if self.frac_s == 0.0 else self.d + 1

    @property
    def held(self) -> np.ndarray:
        """Plant-state response to a command held over one whole sample, G0 + G1."""
        return self.G0 + self.G1

    def system(self) -> System:
        """The plain sampled System with the delay line as states [x, u[k-1] .. u[k-d-1]].

        Raises InputError for a delay longer than :data:`optnano.lti.delay.MAX_DELAY_SAMPLES`
        samples (one state per input and sample).
        """
        check_delay_states(self.d * self.ts + self.frac_s, self.ts, "the sampled plant")
        Ad, Bd, Cd, Dd = self.state_matrices()
        return System(Ad, Bd, Cd, Dd, self.ts, 0.0, self.axes, dict(self.units), hold=self)

    def state_matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(A, B, C, D) of :meth:`system`, unchecked (the delay's length is not checked)."""
        nx, nu = self.Phi.shape[0], self.G0.shape[1]
        ny, nd = self.C.shape[0], self.d + 1
        n = nx + nd * nu
        Ad, Bd = np.zeros((n, n)), np.zeros((n, nu))
        Cd, Dd = np.zeros((ny, n)), np.zeros((ny, nu))
        Ad[:nx, :nx] = self.Phi

        def blk(i: int) -> slice:  # state block holding u[k-1-i]
            return slice(nx + i * nu, nx + (i + 1) * nu)

        if self.d == 0:
            Bd[:nx] = self.G0
        else:
            Ad[:nx, blk(self.d - 1)] = self.G0
        Ad[:nx, blk(self.d)] = self.G1
        Bd[blk(0)] = np.eye(nu)
        for i in range(1, nd):
            Ad[blk(i), blk(i - 1)] = np.eye(nu)
        Cd[:, :nx] = self.C
        lag = self.feedthrough_lag
        if np.any(self.D != 0.0):
            if lag == 0:
                Dd[:] = self.D
            else:
                Cd[:, blk(lag - 1)] += self.D
        return Ad, Bd, Cd, Dd

    def modal(self) -> ModalForm | None:
        """The eigenbasis form, or None if Phi's eigenbasis is ill-conditioned (or empty)."""
        if self.Phi.shape[0] == 0:
            return None
        mu, V = np.linalg.eig(self.Phi)
        cond = np.linalg.cond(V)
        if not (np.isfinite(cond) and cond < MODAL_COND_MAX):
            return None
        Vi = np.linalg.inv(V)
        return ModalForm(mu, self.C.astype(complex) @ V, Vi @ self.G0, Vi @ self.G1, self.d,
                         self.D, self.feedthrough_lag)

    @classmethod
    def from_states(cls, sysd: System, n_plant: int, tau_s: float) -> "ZohHold":
        """The hold of a sampled system whose states are [x (n_plant); u[k-1]; ...] (the form
        :meth:`system` builds, trailing unread blocks dropped), read back from its blocks.

        Raises
        ------
        ModelError
            A continuous system, or a state count that is not the plant's plus whole blocks.
        """
        if sysd.ts is None:
            raise ModelError("the hold of a continuous system: sample it first.")
        n, nu, ts = int(n_plant), sysd.n_inputs, float(sysd.ts)
        if n < 0 or n > sysd.n_states or (sysd.n_states - n) % max(nu, 1):
            raise ModelError(f"`n_plant` {n} and the {sysd.n_states} states do not leave whole "
                             f"blocks of {nu} buffered commands.")
        d, frac = split_delay(tau_s, ts)
        lag = d if frac == 0.0 else d + 1
        A, B, C = sysd.A, sysd.B, sysd.C

        def block(i: int, M: np.ndarray) -> np.ndarray:  # columns of u[k-1-i], zero if dropped
            cols = slice(n + i * nu, n + (i + 1) * nu)
            return M[:, cols] if n + (i + 1) * nu <= sysd.n_states else np.zeros((M.shape[0], nu))

        G0 = B[:n] if d == 0 else block(d - 1, A[:n])
        G1 = block(d, A[:n])
        D = sysd.D if lag == 0 else block(lag - 1, C)
        return cls(A[:n, :n], G0.copy(), G1.copy(), C[:, :n].copy(), D.copy(), ts, d, frac,
                   float(tau_s), sysd.axes, dict(sysd.units))


def _checked_delay(system: System, ts: float, compute_delay: float) -> tuple[float, int, float]:
    """(tau, d, f) of the loop's total delay, the plant's and the computation's; InputError for
    a sampled system, a sample time or a delay out of range."""
    if system.ts is not None:
        raise InputError(f"the system is already sampled (ts {system.ts:g} s); sample the "
                         "continuous system.")
    if isinstance(ts, bool) or not (np.isfinite(ts) and ts > 0):
        raise InputError(f"the sample time must be > 0 s (received {ts!r}).")
    if not (np.isfinite(compute_delay) and compute_delay >= 0):
        raise InputError("the computation delay must be >= 0 samples "
                         f"(received {compute_delay!r}).")
    tau = system.delay_s + compute_delay * ts
    d, frac = split_delay(tau, ts)
    return tau, d, frac


def zoh_hold(system: System, ts: float, compute_delay: float = 1.0) -> ZohHold:
    """The exact ZOH hold of the continuous ``system`` at ``ts`` (s) with ``compute_delay``
    samples of computation delay added to its own ``delay_s`` (see the module text).

    Raises
    ------
    InputError
        ``ts`` not > 0, ``compute_delay`` not >= 0, or ``system`` already sampled.
    """
    tau, d, frac = _checked_delay(system, ts, compute_delay)
    A, B = system.A, system.B
    Phi, _ = zoh_integral(A, B, ts)
    E0, G0 = zoh_integral(A, B, ts - frac)
    G1 = E0 @ zoh_integral(A, B, frac)[1] if frac > 0 else np.zeros_like(B)
    c = np.ascontiguousarray
    return ZohHold(c(Phi), c(G0), c(G1), c(system.C), c(system.D), float(ts), d, frac, tau,
                   system.axes, dict(system.units))


def zoh_integrals(A: np.ndarray, B: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """:func:`zoh_integral` of a stack of plants (P x n x n, P x n x m) in one ``expm`` call;
    each slice is exactly the plant's own."""
    P, n, m = B.shape
    M = np.zeros((P, n + m, n + m))
    M[:, :n, :n], M[:, :n, n:] = A * h, B * h
    E = expm(M)
    return E[:, :n, :n], E[:, :n, n:]


def zoh_many(systems: Sequence[System], ts: float, compute_delay: float = 1.0) -> list[ZohHold]:
    """:func:`zoh_hold` of many systems of one shape and delay, the matrix exponentials
    stacked (one :func:`scipy.linalg.expm` call for all): each result is exactly (bit for bit)
    the system's own :func:`zoh_hold`.

    Raises
    ------
    InputError
        As :func:`zoh_hold`; ValueError when the systems differ in shape or delay.
    """
    if not systems:
        return []
    first = systems[0]
    if any(s.A.shape != first.A.shape or s.B.shape != first.B.shape or s.delay_s != first.delay_s
           for s in systems):
        raise ValueError("zoh_many needs systems of one shape and one delay.")
    if len(systems) == 1:
        return [zoh_hold(first, ts, compute_delay)]
    tau, d, frac = _checked_delay(first, ts, compute_delay)
    As = np.stack([s.A for s in systems])
    Bs = np.stack([s.B for s in systems])
    Phi, _ = zoh_integrals(As, Bs, ts)
    E0, G0 = zoh_integrals(As, Bs, ts - frac)
    G1s = zoh_integrals(As, Bs, frac)[1] if frac > 0 else None
    c = np.ascontiguousarray
    out = []
    for i, s in enumerate(systems):
        # one 2-D product per system, as zoh_hold does (a stacked matmul may round differently)
        G1 = E0[i] @ G1s[i] if G1s is not None else np.zeros_like(s.B)
        out.append(ZohHold(c(Phi[i]), c(G0[i]), c(G1), c(s.C), c(s.D), float(ts), d, frac, tau,
                           s.axes, dict(s.units)))
    return out

"""State-space utilities shared by the linear-systems core: zeros and unity feedback."""

from __future__ import annotations

import numpy as np
from scipy.linalg import eigvals

__all__ = ["transmission_zeros", "feedback_a"]


def transmission_zeros(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray) -> np.ndarray:
    """Zeros of a SISO state-space system: the finite generalised eigenvalues of the Rosenbrock
    pencil ([A B; C D], [I 0; 0 0]) (no polynomial form: scipy's ss2zpk warns BadCoefficients)."""
    A, B, C, D = (np.atleast_2d(np.asarray(v, dtype=float)) for v in (A, B, C, D))
    n = A.shape[0]
    if n == 0:
        return np.zeros(0, dtype=complex)
    M = np.block([[A, B], [C, D]])
    E = np.zeros_like(M)
    E[:n, :n] = np.eye(n)
    z = eigvals(M, E)
    return z[np.isfinite(z) & (np.abs(z) < 1e12)]


def feedback_a(Ap: np.ndarray, Bp: np.ndarray, Cp: np.ndarray, Dp: np.ndarray,
                Ac: np.ndarray, Bc: np.ndarray, Cc: np.ndarray, Dc: np.ndarray) -> np.ndarray:
    """State matrix of the loop u = C(e), e = -y, y = P(u) (unity negative feedback)."""
    Ap, Bp, Cp, Dp, Ac, Bc, Cc, Dc = (np.atleast_2d(np.asarray(v, dtype=float))
                                      for v in (Ap, Bp, Cp, Dp, Ac, Bc, Cc, Dc))
    if Ac.size == 0:
        Ac, Bc, Cc = np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0))
    dd = 1.0 + float((Dc @ Dp)[0, 0])
    if abs(dd) < 1e-14:
        return np.full((1, 1), np.inf)
    # u = (Cc xc - Dc Cp xp) / dd
    Ku_p = -(Dc @ Cp) / dd
    Ku_c = Cc / dd
    n_p, n_c = Ap.shape[0], Ac.shape[0]
    A = np.zeros((n_p + n_c, n_p + n_c))
    A[:n_p, :n_p] = Ap + Bp @ Ku_p
    A[:n_p, n_p:] = Bp @ Ku_c
    # e = -(Cp xp + Dp u)
    e_p = -(Cp + Dp @ Ku_p)
    e_c = -(Dp @ Ku_c)
    A[n_p:, :n_p] = Bc @ e_p
    A[n_p:, n_p:] = Ac + Bc @ e_c
    return A

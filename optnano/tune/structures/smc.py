"""The piezo seed's robust sliding-mode tracking controller (Bhagat et al. 2014, eqs. 4-7).

The seed's text of eqs. 4-7 did not survive extraction; this is the standard form of the
Shirinzadeh group's robust motion tracking controller that the surviving fragments match
(e = x_d - x, per axis):

* switching function (eq. 4):     s = de/dt + alpha
* dynamic compensator (eq. 5):    d(alpha)/dt = -lambda alpha + kp e + kv de/dt,  lambda > 0
* gains (eq. 6a):                 kp = k_d / m_d, kv = b_d / m_d (the target error dynamics)
* control law (eq. 6b):           u = m^ (xdd_d + d(alpha)/dt) + b^ xd + k^ x + K_s sat(s / Phi),
  K_s >= |dm| |xdd_d + d(alpha)/dt| + |db| |xd| + |dk| |x| + d_max (the parameter bounds of
  eq. 3 and the disturbance bound)
* boundary layer (eq. 7):         |e_ss| <= lambda Phi / kp = m_d lambda Phi / k_d

With the exact model the error obeys m ds/dt = -K_s sat(s / Phi); on the sliding surface
e'' + (lambda + kv) e' + kp e = 0.  Inside the boundary layer sat(s / Phi) = s / Phi, so the
controller is linear with k_phi = K_s / Phi.  Its feedback part, from e to u (the terms in x_d
are feed-forward and do not affect the margins), with velocities from a first-order filtered
derivative D(s) = wf s / (s + wf) (the real-time loop has no exact velocity):

    C(s) = m^ (kp + kv D - lambda A) - b^ D - k^ + k_phi (D + A),  A = (kp + kv D) / (s + lambda)

a biproper second-order controller with poles -wf and -lambda.  Assumption, stated: the
steady-state switching gain is K_s = dm m^ a_max + db b^ v_max + dk k^ x_max + d_max (by default
a_max = v_max = 0, i.e. the steady state at x_max), so the error bound of eq. 7 becomes
lambda K_s / (k_phi kp) <= e_ss target, a linear constraint on the log-parameters.

Tuning parametrisation.  The five gains (lambda, kp, kv, k_phi, wf) enter C(s) bilinearly and
span many decades (kp ~ 1e6 1/s^2 beside lambda ~ 10 1/s), which leaves the NLP badly scaled.
The tuner therefore works on the linear equivalent's own zeros, poles and gain,

    C(s) = g (s^2 + 2 zeta_z wz s + wz^2) / ((s + lambda)(s + wf)),

(a filtered PID with a leaky integrator: lag pole lambda, velocity-filter pole wf; its zeros are
real for zeta_z >= 1 and a lightly damped pair near the plant's resonance for small zeta_z, the
model-based inversion of the -k^ and m^ terms), and maps the
answer back to the sliding-mode gains exactly (:meth:`SMC.smc_gains`: a cubic in k_phi, the
root giving kp, kv > 0); the named gains reproduce C(s) to rounding, which is checked.  The
error bound of eq. 7 is lambda K_s / (k_phi kp) = lambda K_s / (C(0) lambda + k^ lambda), so
``e_ss <= target`` is ``C(0) >= K_s / target - k^``, linear in the log-parameters.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import product
from typing import Any, Sequence

import numpy as np

from optnano.errors import InputError, ModelError
from optnano.plants.base import Plant
from optnano.plants.mbk import MBK
from optnano.linsys.controller import Controller
from optnano.tune.structures.base import (RATIOS, ControllerStructure, ParamVector, Structure,
                                          StructureContext, corner_values, freq_bounds)
from optnano.tune.structures.factors import lm_first, lm_second, ph_first, ph_second

__all__ = ["SmcSpec", "SMC", "smc_plants", "SMC_ZETAS", "SMC_LAMBDA_STEPS", "SMC_CORNERS_PER_DECADE"]

#: the global stage's grid: zero-pair damping ratios, lambda above its bound, corners per decade
SMC_ZETAS = (0.05, 0.3, 1.0, 2.0)
SMC_LAMBDA_STEPS = (1.0, 10.0, 100.0)
SMC_CORNERS_PER_DECADE = 1.5


def _nonneg(name: str, v: float) -> float:
    v = float(v)
    if not (np.isfinite(v) and v >= 0):
        raise InputError(f"smc {name} must be a finite number >= 0 (received {v!r}).")
    return v


@dataclass(frozen=True)
class SmcSpec:
    """Estimated parameters, their bounds and the targets of the sliding-mode controller.

    Attributes
    ----------
    m_hat, b_hat, k_hat : float
        Estimated mass (V s^2/m), damping (V s/m) and stiffness (V/m), e.g. from eq. 8.
    dm, db, dk : float
        Relative parameter bounds (eq. 3): |m - m^| <= dm m^, and so on (fractions).
    x_max_m, v_max_m_s, a_max_m_s2 : float
        Motion bounds used in the switching gain (m, m/s, m/s^2).
    d_max_v : float
        Bound on the lumped disturbance (hysteresis, drift, coupling), V.
    e_ss_target_m : float
        Target of the boundary-layer steady-state error bound (the seed reports 8 nm), m.
    """

    m_hat: float
    b_hat: float
    k_hat: float
    dm: float = 0.2
    db: float = 0.5
    dk: float = 0.2
    x_max_m: float = 20e-6
    v_max_m_s: float = 0.0
    a_max_m_s2: float = 0.0
    d_max_v: float = 0.0
    e_ss_target_m: float = 8e-9

    def __post_init__(self) -> None:
        for name in ("m_hat", "k_hat", "e_ss_target_m"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise InputError(f"smc {name} must be > 0 (received {v!r}).")
        _nonneg("b_hat", self.b_hat)
        for name in ("dm", "db", "dk"):
            if _nonneg(name, getattr(self, name)) >= 1.0:
                raise InputError(f"smc bound {name} must be a fraction below 1 (received "
                                 f"{getattr(self, name)!r}).")
        for name in ("x_max_m", "v_max_m_s", "a_max_m_s2", "d_max_v"):
            _nonneg(name, getattr(self, name))

    @classmethod
    def from_plant(cls, plant: Plant, **kw: Any) -> "SmcSpec":
        """From an ``mbk`` plant's parameters (the estimates)."""
        if not isinstance(plant, MBK):
            raise InputError(f"structure smc needs an mbk plant (estimated m, b, k); the first "
                             f"`plants` is of kind {plant.kind!r}.")
        return cls(m_hat=plant.m, b_hat=plant.b, k_hat=plant.k, **kw)

    @property
    def k_s(self) -> float:
        """Switching gain K_s (V), eq. 6b at the motion bounds."""
        return (self.dm * self.m_hat * self.a_max_m_s2 + self.db * self.b_hat * self.v_max_m_s
                + self.dk * self.k_hat * self.x_max_m + self.d_max_v)


def smc_plants(spec: SmcSpec, delay_s: float = 0.0) -> list[tuple[str, MBK]]:
    """The nominal plant and the 8 corners of the m, b, k bound box, named."""
    out = [("nominal", MBK(m=spec.m_hat, b=spec.b_hat, k=spec.k_hat, delay_s=delay_s))]
    for sm, sb, sk in product((-1, 1), repeat=3):
        m = spec.m_hat * (1 + sm * spec.dm)
        b = spec.b_hat * (1 + sb * spec.db)
        k = spec.k_hat * (1 + sk * spec.dk)
        name = f"m{'+-'[sm < 0]}b{'+-'[sb < 0]}k{'+-'[sk < 0]}"
        out.append((name, MBK(m=m, b=b, k=k, delay_s=delay_s)))
    return out


class SMC(ControllerStructure):
    """The linear equivalent of the sliding-mode controller inside its boundary layer.

    Tuned as g (s^2 + 2 zeta_z wz s + wz^2) / ((s + lambda)(s + wf)) (all > 0, rad/s); the
    sliding-mode gains ``lambda`` (1/s), ``kp`` (1/s^2), ``kv`` (1/s), ``k_phi`` = K_s / Phi
    (V s/m) and ``wf`` (rad/s) follow exactly (:meth:`smc_gains`).
    """

    structure = Structure.SMC

    def __init__(self, spec: SmcSpec) -> None:
        self.spec = spec

    @property
    def cache_key(self) -> tuple[Any, ...]:
        return (type(self).__name__, self.spec)

    @property
    def names(self) -> tuple[str, ...]:
        return ("g", "wz", "zeta_z", "lambda", "wf")

    # -- the sliding-mode gains <-> the linear equivalent ---------------------------------
    def _coeffs(self, gains: Sequence[Any]) -> tuple[Any, Any, Any, Any, Any]:
        """(n2, n1, n0, d1, d0) of C(s) from the sliding-mode gains (lambda, kp, kv, k_phi, wf)."""
        lam, kp, kv, kphi, wf = gains
        m, b, k = self.spec.m_hat, self.spec.b_hat, self.spec.k_hat
        b1, b0 = b * wf + k, k * wf
        n2 = m * (kp + kv * wf) + kphi * wf - b1
        n1 = m * kp * wf + kphi * (wf * lam + kp + kv * wf) - b0 - lam * b1
        n0 = kphi * kp * wf - lam * b0
        return n2, n1, n0, wf + lam, wf * lam

    def smc_gains(self, x: ParamVector) -> tuple[float, float, float, float, float]:
        """(lambda, kp, kv, k_phi, wf) whose linear equivalent is C(s) of ``x``.

        n0 gives P = k_phi kp; n2 gives u = kp + kv wf as a function of k_phi; n1 is then a cubic
        in k_phi (positive at 0, negative at infinity, so it always has a positive root).  The
        root with kp, kv > 0 that reproduces C(s) best is taken.

        Raises
        ------
        ModelError
            If no root gives positive gains (no sliding-mode controller has this C(s)).
        """
        g, wz, zz, lam, wf = (float(v) for v in x)
        m, b, k = self.spec.m_hat, self.spec.b_hat, self.spec.k_hat
        n2, n1, n0 = g, 2.0 * g * zz * wz, g * wz * wz
        P = (n0 + lam * k * wf) / wf
        Q = n2 + b * wf + k
        R = n1 + k * wf + lam * (b * wf + k)
        roots = np.roots([-wf / m, wf * lam + Q / m, -R, m * wf * P])
        best, best_err = None, np.inf
        for r in roots:
            if abs(r.imag) > 1e-9 * abs(r) or r.real <= 0:
                continue
            kphi = float(r.real)
            kp = P / kphi
            kv = ((Q - kphi * wf) / m - kp) / wf
            if kp <= 0 or kv <= 0:
                continue
            c = np.array(self._coeffs([lam, kp, kv, kphi, wf])[:3], dtype=float)
            err = float(np.max(np.abs(c - [n2, n1, n0]) / np.maximum(np.abs([n2, n1, n0]), 1e-300)))
            if err < best_err:
                best, best_err = (lam, kp, kv, kphi, wf), err
        if best is None or best_err > 1e-6:
            raise ModelError(f"the controller {g:.6g} (s^2 + 2 {zz:.6g} {wz:.6g} s + {wz:.6g}^2) / "
                             f"((s + {lam:.6g})(s + {wf:.6g})) has no sliding-mode gains with "
                             "kp, kv, k_phi > 0.")
        return best

    # -- the structure interface ---------------------------------------------------------
    def logpolar(self, w: Any, x: ParamVector, lx: ParamVector) -> tuple[Any, Any]:
        _, wz, zz, lam, wf = x
        lm = lx[0] + lm_second(w, wz, zz) - lm_first(w, lam) - lm_first(w, wf)
        ph = ph_second(w, wz, zz) - ph_first(w, lam) - ph_first(w, wf)
        return lm, ph

    def controller(self, x: ParamVector) -> Controller:
        g, wz, zz, lam, wf = (float(v) for v in x)
        return Controller(np.roots([1.0, 2.0 * zz * wz, wz * wz]), np.array([-lam, -wf]), g)

    def _dc_min(self) -> float:
        """The least C(0) (V/m) that meets the error bound of eq. 7 (0 if none is needed)."""
        ks = self.spec.k_s
        return max(ks / self.spec.e_ss_target_m - self.spec.k_hat, 0.0) if ks > 0 else 0.0

    def starts(self, wc_rad_s: float, ctx: StructureContext) -> list[np.ndarray]:
        # filtered PID shapes (zeros at wc * {1/10 .. 10}, real or lightly damped) and the
        # model-inverting shapes (a zero pair at each plant resonance); filter pole wf above;
        # lambda from the error bound once the gain is set (scale_gain)
        top = ctx.w_max_rad_s * (0.9 if ctx.ts_s else 2.5)
        lam = 1.01 * ctx.w_min_rad_s / 5.0
        wzs = [r * wc_rad_s for r in RATIOS] + list(ctx.resonances_rad_s)
        out = []
        for wz in wzs:
            for zz in (0.05, 1.5):
                for rd in (5.0, 30.0):
                    wf = min(max(rd * wc_rad_s, 1.5 * wz), top)
                    out.append(np.array([1.0, wz, zz, max(lam, 1e-3 * wc_rad_s), wf]))
        return out

    def shape_grid(self, ctx: StructureContext) -> np.ndarray:
        # zero pairs anywhere (real for zeta_z >= 1, lightly damped at and around each mode),
        # the lag pole lambda near its bound or higher, the velocity filter pole anywhere
        c = corner_values(ctx, SMC_CORNERS_PER_DECADE)
        lo, hi = np.exp(self.log_bounds(ctx, np.ones(5))[0]), np.exp(self.log_bounds(ctx, np.ones(5))[1])
        lams = [lo[3] * 1.01 * f for f in SMC_LAMBDA_STEPS if lo[3] * 1.01 * f < hi[3]]
        wfs = c[c < hi[4]]
        grids = np.meshgrid(c, np.array(SMC_ZETAS), np.array(lams), wfs, indexing="ij")
        wz, zz, lam, wf = (g.ravel() for g in grids)
        return np.column_stack([np.ones(wz.size), wz, zz, lam, wf])

    def min_gain_factors(self, shapes: np.ndarray) -> np.ndarray:
        return np.array([self.min_gain_factor(x) for x in shapes], dtype=float)

    def min_gain_factor(self, x: np.ndarray) -> float:
        dc = self._dc_min()
        if dc <= 0:
            return 0.0
        g, wz, _, lam, wf = (float(v) for v in x)
        return dc * lam * wf / (g * wz * wz) * (1.0 + 1e-6)

    def with_gain(self, x: np.ndarray, factor: float) -> np.ndarray:
        y = np.array(x, dtype=float)
        y[0] *= factor
        return y

    def valid(self, x: np.ndarray) -> bool:
        try:
            self.smc_gains(x)
        except ModelError:
            return False
        return True

    def scale_gain(self, x: np.ndarray, factor: float) -> np.ndarray:
        y = np.array(x, dtype=float)
        y[0] *= factor
        dc = self._dc_min()
        if dc > 0:  # move lambda (a lag pole) so that the error bound holds with margin
            c0 = y[0] * y[1] ** 2 / y[4]
            y[3] = min(y[3], c0 / (1.5 * dc))
        return y

    def log_bounds(self, ctx: StructureContext, ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = super().log_bounds(ctx, ref)
        flo, fhi = freq_bounds(ctx)
        lo[1], hi[1] = flo, fhi
        lo[2], hi[2] = np.log(1e-3), np.log(20.0)
        lo[3], hi[3] = np.log(ctx.w_min_rad_s / 5.0), fhi
        lo[4], hi[4] = flo, np.log(ctx.w_max_rad_s * (0.95 if ctx.ts_s else 3.0))
        return lo, hi

    def linear_constraints(self) -> list[tuple[np.ndarray, float, float]]:
        rows: list[tuple[np.ndarray, float, float]] = []
        dc = self._dc_min()
        if dc > 0:  # log g + 2 log wz - log lambda - log wf >= log C(0)_min  (eq. 7)
            rows.append((np.array([1.0, 2.0, 0.0, -1.0, -1.0]), float(np.log(dc)), np.inf))
        return rows

    def named_gains(self, x: ParamVector) -> dict[str, float]:
        """Every named gain of eqs. 4-7 for the gains document (and the tuned zeros/poles)."""
        lam, kp, kv, kphi, wf = self.smc_gains(x)
        ks = self.spec.k_s
        phi = ks / kphi
        g, wz, zz = (float(v) for v in x[:3])
        return {
            "lambda": lam, "kp": kp, "kv": kv, "k_phi": kphi, "wf": wf,
            "k_s": ks, "phi": phi, "e_ss_bound_m": lam * phi / kp,
            "m_hat": self.spec.m_hat, "b_hat": self.spec.b_hat, "k_hat": self.spec.k_hat,
            "dm": self.spec.dm, "db": self.spec.db, "dk": self.spec.dk,
            "g": g, "wz": wz, "zeta_z": zz,
        }

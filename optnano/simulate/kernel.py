"""The compiled closed loop: stage, converters and controllers, one sample at a time (numba).

Why numba and not CasADi-generated code: the loop is branchy scalar code (saturation,
quantisation, the sign cases of the exact Bouc-Wen step, the boundary layer of the sliding-mode
law), which numba compiles from the same Python, with ``cache=True`` keeping the machine code
across processes; CasADi would need a symbolic if-else per branch and a C compiler at run time.

Per sample k (contract: the loop tuning assumes)::

    y_k  = C x_k + D w_(k - lag)              true position (lag: the delay in whole samples)
    ym_k = ADC(y_k + sensor noise)            what the controller reads
    u_k  = W controller(ym_k, r_k, v_k, a_k)  command (W: the eq. (10) decoupling or identity)
    w_k  = hysteresis(amp(DAC(u_k + op)))     what reaches the linear plant
    x_(k+1) = Phi x_k + G0 w_(k-d) + G1 w_(k-d-1)   (exact ZOH with the fractional delay)

Packed per-input effects (``eff`` columns) and per-output sensor settings (``sens`` columns) are
listed by the ``E_*`` and ``S_*`` indices below.  Controller kinds are the ``K_*`` codes.
"""

from __future__ import annotations

import math

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

from optnano.simulate.hysteresis import bouc_wen_step

__all__ = ["E_COLS", "S_COLS", "K_SOS", "K_SMC", "K_INVERSE", "K_ZERO", "run_loop",
           "stage_sense", "stage_actuate", "stage_advance", "stage_observe", "stage_step", "csr",
           "cycle_counter", "ticks_per_second"]

# per-input effects: operating point, D/A range and step, amplifier gain/range, Bouc-Wen,
# secant scale 1 / (1 - kappa), h and v at the operating point
E_OP, E_DAC_LO, E_DAC_HI, E_DAC_LSB, E_GAIN, E_AMP_LO, E_AMP_HI = range(7)
E_ALPHA, E_BETA, E_GAMMA, E_SCALE, E_H_OP, E_V_OP = range(7, 13)
E_COLS = 13
# per-output sensing: A/D range and step
S_ADC_LO, S_ADC_HI, S_ADC_LSB, S_OFFSET = range(4)
S_COLS = 4
# controller kinds
K_SOS, K_SMC, K_INVERSE, K_ZERO = 0, 1, 2, 3
# sliding-mode parameters (columns of ``smc``)
M_C, M_WF, M_LAM, M_KP, M_KV, M_M, M_B, M_K, M_KS, M_PHI = range(10)
# derived (smc_parameters fills them): c - wf, 1 / (c + wf), c - lambda, 1 / (c + lambda), 1 / phi
M_CWF, M_ICWF, M_CLAM, M_ICLAM, M_IPHI = range(10, 15)
SMC_COLS = 15


@intrinsic
def _readcyclecounter(typingctx):  # type: ignore[no-untyped-def]
    sig = types.int64()

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        fnty = ir.FunctionType(ir.IntType(64), [])
        fn = cgutils.get_or_insert_function(builder.module, fnty, "llvm.readcyclecounter")
        return builder.call(fn, [])

    return sig, codegen


@njit(cache=True)
def cycle_counter() -> int:
    """The processor's cycle counter (for controller timing inside compiled loops)."""
    return _readcyclecounter()  # type: ignore[call-arg, no-any-return]


_TICKS: list[float] = []


def ticks_per_second() -> float:
    """Cycle-counter ticks per second, measured once per process against perf_counter."""
    if not _TICKS:
        import time

        cycle_counter()
        t0, c0 = time.perf_counter(), cycle_counter()
        while time.perf_counter() - t0 < 0.005:
            pass
        t1, c1 = time.perf_counter(), cycle_counter()
        _TICKS.append(max((c1 - c0) / (t1 - t0), 1.0))
    return _TICKS[0]


@njit(cache=True, inline="always")
def _quantise(v: float, lo: float, hi: float, lsb: float) -> float:
    if v < lo:
        v = lo
    elif v > hi:
        v = hi
    if lsb > 0.0:
        v = lo + lsb * math.floor((v - lo) * (1.0 / lsb) + 0.5)
        if v > hi:
            v -= lsb
    return v


@njit(cache=True, inline="always")
def stage_sense(x: np.ndarray, C: np.ndarray, D: np.ndarray, ring: np.ndarray, lag_slot: int,
                noise: np.ndarray, k: int, sens: np.ndarray, y: np.ndarray, ym: np.ndarray) -> None:
    """True and measured outputs at sample ``k`` (writes ``y`` and ``ym``).

    ``ring[lag_slot]`` is the plant input in force at t_k (``lag_slot < 0``: none yet);
    ``noise[k]`` the sensor noise.  Rows are indexed, not sliced: no array views in the loop.
    """
    for j in range(C.shape[0]):
        acc = 0.0
        for i in range(x.size):
            acc += C[j, i] * x[i]
        if lag_slot >= 0:
            for i in range(ring.shape[1]):
                acc += D[j, i] * ring[lag_slot, i]
        y[j] = acc
        off = sens[j, S_OFFSET]  # the start position: the A/D reads absolute positions
        ym[j] = _quantise(acc + off + noise[k, j], sens[j, S_ADC_LO], sens[j, S_ADC_HI],
                          sens[j, S_ADC_LSB]) - off


@njit(cache=True, inline="always")
def stage_actuate(cmd: np.ndarray, noise: np.ndarray, k: int, eff: np.ndarray, hyst: np.ndarray,
                  w: np.ndarray, u_rec: np.ndarray, sat: np.ndarray) -> None:
    """D/A, amplifier and hysteresis for one sample: ``cmd`` -> plant input ``w`` (deviation).

    ``noise[k]`` is the amplifier noise; ``hyst[i] = (h, v_prev)`` is updated; ``u_rec[k]`` gets
    the D/A output less the operating point; ``sat[i]`` is incremented when the D/A or the
    amplifier clips.
    """
    for i in range(cmd.size):
        op = eff[i, E_OP]
        total = cmd[i] + op
        lo, hi = eff[i, E_DAC_LO], eff[i, E_DAC_HI]
        clipped = total < lo or total > hi
        q = _quantise(total, lo, hi, eff[i, E_DAC_LSB])
        u_rec[k, i] = q - op
        g = eff[i, E_GAIN]
        a_lo, a_hi = eff[i, E_AMP_LO], eff[i, E_AMP_HI]
        a_clean = min(max(g * q, a_lo), a_hi)
        a = g * q + noise[k, i]
        if a < a_lo or a > a_hi:
            a = min(max(a, a_lo), a_hi)
            clipped = True
        if clipped:
            sat[i] += 1
        # the hysteresis follows the noise-free drive; the (sub-mV) noise moves the stack on its
        # small-signal slope (Bouc-Wen's minor loops do not close: white noise fed through it
        # would relax h towards zero, a drift no stack shows)
        v = a_clean / g
        h = bouc_wen_step(hyst[i, 0], v - hyst[i, 1], eff[i, E_ALPHA], eff[i, E_BETA], eff[i, E_GAMMA])
        hyst[i, 0] = h
        hyst[i, 1] = v
        w[i] = ((v - h) - (eff[i, E_V_OP] - eff[i, E_H_OP])) * eff[i, E_SCALE] + (a - a_clean) / g


@njit(cache=True, inline="always")
def _controllers(ym: np.ndarray, r: np.ndarray, rv: np.ndarray, ra: np.ndarray, k: int, kind: np.ndarray,
                 sos: np.ndarray, nsec: np.ndarray, zst: np.ndarray, smc: np.ndarray,
                 sst: np.ndarray, inv: np.ndarray, W: np.ndarray, raw: np.ndarray,
                 cmd: np.ndarray) -> None:
    """Every axis's controller, then the decoupling W (raw -> cmd)."""
    for a in range(kind.size):
        kd = kind[a]
        if kd == K_SOS:  # transposed direct form II, as the exported C header runs it
            x = r[k, a] - ym[a]
            for i in range(nsec[a]):
                yv = sos[a, i, 0] * x + zst[a, i, 0]
                zst[a, i, 0] = sos[a, i, 1] * x - sos[a, i, 4] * yv + zst[a, i, 1]
                zst[a, i, 1] = sos[a, i, 2] * x - sos[a, i, 5] * yv
                x = yv
            raw[a] = x
        elif kd == K_SMC:
            raw[a] = _smc_step(ym[a], r[k, a], rv[k, a], ra[k, a], smc, sst, a)
        elif kd == K_INVERSE:  # seed 000 eq. (9)
            raw[a] = inv[a, 0] * ra[k, a] + inv[a, 1] * rv[k, a] + inv[a, 2] * r[k, a]
        else:
            raw[a] = 0.0
    for i in range(cmd.size):
        acc = 0.0
        for a in range(kind.size):
            acc += W[i, a] * raw[a]
        cmd[i] = acc


@njit(cache=True, inline="always")
def _smc_step(y: float, r: float, rv: float, ra: float, pp: np.ndarray, sst: np.ndarray,
              a: int) -> float:
    """The piezo seed's sliding-mode law (eqs. 4-7), one sample of axis ``a``; ``sst[a]`` =
    (z, y_prev, alpha, drive_prev) holds the velocity filter and the dynamic compensator
    (bilinear rule)."""
    wf, lam = pp[a, M_WF], pp[a, M_LAM]
    # velocity filter D(s) = wf s / (s + wf), bilinear: z_k = ((c - wf) z + wf (y + y_prev)) / (c + wf)
    z = (pp[a, M_CWF] * sst[a, 0] + wf * (y + sst[a, 1])) * pp[a, M_ICWF]
    vel = wf * (y - z)
    e = r - y
    edot = rv - vel
    drive = pp[a, M_KP] * e + pp[a, M_KV] * edot
    # d(alpha)/dt = -lambda alpha + drive, bilinear
    alpha = (pp[a, M_CLAM] * sst[a, 2] + (drive + sst[a, 3])) * pp[a, M_ICLAM]
    alpha_dot = -lam * alpha + drive
    s = edot + alpha
    sat = s * pp[a, M_IPHI]
    if sat > 1.0:
        sat = 1.0
    elif sat < -1.0:
        sat = -1.0
    sst[a, 0], sst[a, 1], sst[a, 2], sst[a, 3] = z, y, alpha, drive
    return pp[a, M_M] * (ra + alpha_dot) + pp[a, M_B] * vel + pp[a, M_K] * y + pp[a, M_KS] * sat


def csr(M: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(row pointers, column indices, values) of the exact non-zeros of ``M``.

    The sampled stage is sparse (the axes' blocks and the creep elements are decoupled, and the
    matrix exponential keeps those zeros exactly), so the loop multiplies only the non-zeros.
    """
    M = np.asarray(M, dtype=float)
    rows, cols = np.nonzero(M)
    ptr = np.zeros(M.shape[0] + 1, dtype=np.int64)
    np.add.at(ptr, rows + 1, 1)
    return np.cumsum(ptr), cols.astype(np.int64), M[rows, cols].copy()


@njit(cache=True, inline="always")
def _spmv_add(ptr: np.ndarray, idx: np.ndarray, val: np.ndarray, v: np.ndarray, row: int,
              out: np.ndarray) -> None:
    """out += M v[row] for M in csr form (v 2-D, one row used: no array view)."""
    for a in range(out.size):
        acc = 0.0
        for j in range(ptr[a], ptr[a + 1]):
            acc += val[j] * v[row, idx[j]]
        out[a] += acc


@njit(cache=True)
def run_loop(phi: tuple, g0: tuple, g1: tuple, C: np.ndarray, D: np.ndarray,  # type: ignore[type-arg]
             d: int, lag: int, eff: np.ndarray, sens: np.ndarray, noise_u: np.ndarray,
             noise_y: np.ndarray, kind: np.ndarray, sos: np.ndarray, nsec: np.ndarray,
             smc: np.ndarray, inv: np.ndarray, W: np.ndarray, r: np.ndarray, rv: np.ndarray,
             ra: np.ndarray, div_bound: float, y_out: np.ndarray, ym_out: np.ndarray,
             u_out: np.ndarray, sat: np.ndarray, ticks: np.ndarray) -> int:
    """Run the whole loop; returns the number of samples done (fewer: diverged there).

    ``phi``, ``g0`` and ``g1`` are Phi, G0 and G1 in :func:`csr` form.
    """
    n_steps, nu, ny, nx = r.shape[0], eff.shape[0], C.shape[0], phi[0].size - 1
    x = np.zeros((1, nx))
    xn = np.zeros(nx)
    m = d + 2
    ring = np.zeros((m, nu))  # w_j at ring[j % m]
    hyst = np.zeros((nu, 2))
    for i in range(nu):
        hyst[i, 0] = eff[i, E_H_OP]
        hyst[i, 1] = eff[i, E_V_OP]
    zst = np.zeros((kind.size, sos.shape[1], 2))
    sst = np.zeros((kind.size, 4))
    raw = np.zeros(kind.size)
    cmd = np.zeros(nu)
    w = np.zeros(nu)
    y = np.zeros(ny)
    ym = np.zeros(ny)
    slot = 0  # k % m
    for k in range(n_steps):
        lag_slot = -1 if k < lag else (slot - lag if slot >= lag else slot - lag + m)
        stage_sense(x[0], C, D, ring, lag_slot, noise_y, k, sens, y, ym)
        for j in range(ny):
            y_out[k, j] = y[j]
            ym_out[k, j] = ym[j]
            if not (abs(y[j]) <= div_bound):
                return k
        t0: int = _readcyclecounter()  # type: ignore[call-arg]
        _controllers(ym, r, rv, ra, k, kind, sos, nsec, zst, smc, sst, inv, W, raw, cmd)
        ticks[k] = _readcyclecounter() - t0  # type: ignore[call-arg]
        stage_actuate(cmd, noise_u, k, eff, hyst, w, u_out, sat)
        for i in range(nu):
            ring[slot, i] = w[i]
        for a in range(nx):
            xn[a] = 0.0
        _spmv_add(phi[0], phi[1], phi[2], x, 0, xn)
        if k >= d:
            s0 = slot - d if slot >= d else slot - d + m
            _spmv_add(g0[0], g0[1], g0[2], ring, s0, xn)
            if k >= d + 1:
                s1 = s0 - 1 if s0 >= 1 else m - 1
                _spmv_add(g1[0], g1[1], g1[2], ring, s1, xn)
        for a in range(nx):
            x[0, a] = xn[a]
        slot = slot + 1 if slot + 1 < m else 0
    return n_steps


@njit(cache=True)
def stage_advance(k: int, x: np.ndarray, Phi: np.ndarray, G0: np.ndarray, G1: np.ndarray, d: int,
                  ring: np.ndarray, w: np.ndarray) -> None:
    """Store w_k in the delay ring and move the state to x_(k+1) (in place)."""
    m = ring.shape[0]
    for i in range(w.size):
        ring[k % m, i] = w[i]
    xn = Phi @ x
    if k - d >= 0:
        xn += G0 @ ring[(k - d) % m]
    if k - d - 1 >= 0:
        xn += G1 @ ring[(k - d - 1) % m]
    x[:] = xn


@njit(cache=True)
def stage_observe(k: int, x: np.ndarray, C: np.ndarray, D: np.ndarray, ring: np.ndarray, lag: int,
                  noise_y: np.ndarray, sens: np.ndarray, y_out: np.ndarray, ym_out: np.ndarray,
                  div_bound: float) -> bool:
    """Sense sample ``k`` from the state ``x`` (1 x nx) into ``y_out[k]``, ``ym_out[k]``;
    False when an output left ``div_bound`` (m)."""
    m = ring.shape[0]
    lag_slot = -1 if k < lag else (k - lag) % m
    stage_sense(x[0], C, D, ring, lag_slot, noise_y, k, sens, y_out[k], ym_out[k])
    for j in range(C.shape[0]):
        if not (abs(y_out[k, j]) <= div_bound):
            return False
    return True


@njit(cache=True)
def stage_step(k: int, raw: np.ndarray, W: np.ndarray, noise_u: np.ndarray, eff: np.ndarray,
               hyst: np.ndarray, w: np.ndarray, cmd: np.ndarray, u_out: np.ndarray,
               sat: np.ndarray, x: np.ndarray, xn: np.ndarray, phi: tuple, g0: tuple,  # type: ignore[type-arg]
               g1: tuple, d: int, lag: int, ring: np.ndarray, C: np.ndarray,  # type: ignore[type-arg]
               D: np.ndarray, noise_y: np.ndarray, sens: np.ndarray, y_out: np.ndarray,
               ym_out: np.ndarray, div_bound: float) -> int:
    """One sample of the stage around a controller run outside the kernel (the Python slot):
    the controller's commands ``raw`` of sample ``k`` through the decoupling W, the converters
    and the stage (as :func:`run_loop`), then the outputs of sample ``k + 1`` sensed.

    Returns 0, 1 when ``raw`` is not finite (nothing done), 2 when an output of sample
    ``k + 1`` left ``div_bound``.  ``x`` is the state (1 x nx), ``xn`` scratch (nx).
    """
    for a in range(raw.size):
        if not math.isfinite(raw[a]):
            return 1
    for i in range(cmd.size):
        acc = 0.0
        for a in range(raw.size):
            acc += W[i, a] * raw[a]
        cmd[i] = acc
    stage_actuate(cmd, noise_u, k, eff, hyst, w, u_out, sat)
    m = ring.shape[0]
    slot = k % m
    for i in range(w.size):
        ring[slot, i] = w[i]
    for a in range(xn.size):
        xn[a] = 0.0
    _spmv_add(phi[0], phi[1], phi[2], x, 0, xn)
    if k >= d:
        s0 = (k - d) % m
        _spmv_add(g0[0], g0[1], g0[2], ring, s0, xn)
        if k >= d + 1:
            _spmv_add(g1[0], g1[1], g1[2], ring, (k - d - 1) % m, xn)
    for a in range(xn.size):
        x[0, a] = xn[a]
    if k + 1 < y_out.shape[0] and not stage_observe(k + 1, x, C, D, ring, lag, noise_y, sens,
                                                     y_out, ym_out, div_bound):
        return 2
    return 0

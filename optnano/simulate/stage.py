"""The stage in time: a linear (possibly coupled) plant with the non-ideal effects around it.

A :class:`Stage` is a :class:`~optnano.lti.System` (the linear plant, SISO or coupled)
plus :class:`~optnano.simulate.settings.StageSettings` (operating point, D/A, amplifier,
hysteresis, creep, A/D, sensor noise), the seed's eq. (10) decoupling matrix and the axis models
the open-loop inverse controller (eq. 9) uses: the true plant's m, b, k (the seed's eq. (9) uses
estimated ones; with the true ones its open-loop error is the non-linear effects' alone).  It packs itself into the plain
arrays the compiled loop takes (:mod:`optnano.simulate.kernel`).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from scipy.linalg import block_diag

from optnano.errors import InputError
from optnano.linsys.mimo import siso_plant
from optnano.lti import System, ZohHold, zoh_many
from optnano.simulate import kernel as K
from optnano.simulate.creep import fit_creep_bank
from optnano.simulate.hysteresis import secant_slope, settled_h
from optnano.simulate.settings import StageSettings

__all__ = ["Stage", "stage_from_problem", "stage_from_system", "decoupling_matrix",
           "sample_stages"]


def decoupling_matrix(dc_gain: np.ndarray) -> np.ndarray:
    """The seed's eq. (10) for two axes: unit diagonal, minus the coupling ratios off it.

    c_xy = G[0, 1] / G[1, 1] (x per unit of primary y), c_yx = G[1, 0] / G[0, 0].
    """
    G = np.asarray(dc_gain, dtype=float)
    n = G.shape[0]
    W = np.eye(n)
    for i in range(n):
        for j in range(n):
            if i != j:
                W[i, j] = -G[i, j] / G[j, j]
    return W


@dataclass
class Stage:
    """A plant in time with its non-ideal effects.

    Attributes
    ----------
    system : System
        The linear plant (input: the command's unit; output: m).
    settings : StageSettings
        The effects (ideal by default).
    compensation : numpy.ndarray
        The eq. (10) decoupling, nu x nu (identity for one axis).
    inverse_models : dict
        Axis -> (m, b, k) the open-loop inverse (eq. 9) uses: the true plant's axis models.
    name : str
        What the stage is, for summaries.
    memo : dict
        Results derived from the stage (sampled plants, packed effects, stability), kept per
        key; a changed stage is a new Stage (``dataclasses.replace(..., memo={})``).
    """

    system: System
    settings: StageSettings = field(default_factory=StageSettings)
    compensation: np.ndarray | None = None
    inverse_models: dict[str, tuple[float, float, float]] = field(default_factory=dict)
    name: str = ""
    memo: dict[Any, Any] = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.compensation is None:
            n = self.system.n_inputs
            self.compensation = decoupling_matrix(self.system.dc_gain()) if n > 1 and _invertible(
                self.system) else np.eye(n)

    @property
    def axes(self) -> tuple[str, ...]:
        """The axis names (inputs and outputs)."""
        return self.system.axes

    def ideal(self) -> "Stage":
        """The same plant with every non-ideal effect off (operating point kept); kept in the
        memo, so that its own memo serves repeated runs."""
        if "ideal" not in self.memo:
            self.memo["ideal"] = replace(self, settings=self.settings.ideal(), memo={})
        return self.memo["ideal"]  # type: ignore[no-any-return]

    # -- the linear part, creep included -------------------------------------------------
    def augmented_system(self) -> System:
        """The plant with one creep bank per input in front of it (states appended)."""
        cs = self.settings.creep
        s = self.system
        banks = _creep_blocks(cs.gamma, cs.t0_s, cs.decades, s.n_inputs)
        if banks is None:
            return s
        Acr, Bcr, Ccr = banks  # p = w + Ccr c
        nx, nc = s.n_states, Acr.shape[0]
        A = np.zeros((nx + nc, nx + nc))
        A[:nx, :nx], A[:nx, nx:], A[nx:, nx:] = s.A, s.B @ Ccr, Acr
        B = np.vstack([s.B, Bcr])
        C = np.hstack([s.C, s.D @ Ccr])
        return System(A, B, C, s.D, None, s.delay_s, s.axes, dict(s.units))

    def sampled(self, ts_s: float, compute_delay_samples: float) -> ZohHold:
        """The augmented plant's exact ZOH hold at ``ts_s`` (cached per sample time and delay;
        the delay stays a buffer of past commands, not states)."""
        key = ("sampled", float(ts_s), float(compute_delay_samples))
        if key not in self.memo:
            self.memo[key] = self.augmented_system().zoh(ts_s, compute_delay_samples)
        return self.memo[key]

    # -- the packed effects ----------------------------------------------------------------
    def effects(self, command_range: np.ndarray | None = None,
                start_command: np.ndarray | None = None) -> np.ndarray:
        """Per-input effect parameters for the kernel, shape (nu, E_COLS).

        ``command_range`` (nu x 2, the run's static commands about the operating point, plant
        input unit) sets the hysteresis's initial state: before a run the actuator is cycled
        twice over that range (as one settles a piezo before a measurement), so that the run
        starts on the loop it will follow; an axis that hardly moves is settled by one cycle of
        the major loop instead.  ``start_command`` (nu) is the static command that holds the
        run's first point: the loop runs in deviations from it, so it joins the operating point.
        """
        rng = None if command_range is None else np.round(np.asarray(command_range, float), 12)
        u0 = (np.zeros(self.system.n_inputs) if start_command is None
              else np.asarray(start_command, dtype=float).ravel())
        key = ("effects", None if rng is None else rng.tobytes(), u0.tobytes())
        if key in self.memo:
            return self.memo[key]
        st = self.settings
        hy = st.hysteresis
        eff = np.zeros((self.system.n_inputs, K.E_COLS))
        op = st.operating_point
        eff[:, K.E_OP] = op + u0
        eff[:, K.E_DAC_LO], eff[:, K.E_DAC_HI] = st.dac.range
        eff[:, K.E_DAC_LSB] = st.dac.lsb
        eff[:, K.E_GAIN] = st.amplifier.gain
        eff[:, K.E_AMP_LO], eff[:, K.E_AMP_HI] = st.amplifier.range
        eff[:, K.E_SCALE] = 1.0
        eff[:, K.E_V_OP] = op + u0
        if hy.alpha > 0:
            lo, hi = hy.major_loop
            if "kappa" not in self.memo:
                self.memo["kappa"] = secant_slope(hy.alpha, hy.beta_per_v, hy.gamma_per_v, lo, hi)
            kappa = self.memo["kappa"]
            eff[:, K.E_ALPHA], eff[:, K.E_BETA], eff[:, K.E_GAMMA] = hy.alpha, hy.beta_per_v, hy.gamma_per_v
            eff[:, K.E_SCALE] = 1.0 / (1.0 - kappa)
            for i in range(eff.shape[0]):
                a, b = (lo - op, hi - op) if rng is None or rng[i, 1] - rng[i, 0] < 1e-3 else rng[i]
                # cycled twice over the range: start -> b -> a -> b -> a -> start (settled_h)
                eff[i, K.E_H_OP] = settled_h(op + u0[i], op + a, op + b, hy.alpha,
                                             hy.beta_per_v, hy.gamma_per_v)
        self.memo[key] = eff
        return eff

    def sensing(self, start_position: np.ndarray | None = None) -> np.ndarray:
        """Per-output A/D parameters for the kernel, shape (ny, S_COLS); ``start_position`` (m,
        the run's first point) is where the deviations the loop runs in start."""
        sens = np.zeros((self.system.n_outputs, K.S_COLS))
        if start_position is not None:
            sens[:, K.S_OFFSET] = np.asarray(start_position, dtype=float).ravel()
        sens[:, K.S_ADC_LO], sens[:, K.S_ADC_HI] = self.settings.adc.range
        sens[:, K.S_ADC_LSB] = self.settings.adc.lsb
        return sens

    def noise(self, n_steps: int, seed: int | None) -> tuple[np.ndarray, np.ndarray]:
        """(amplifier noise, n x nu, output unit; sensor noise, n x ny, m), seeded."""
        st = self.settings
        rng = np.random.default_rng(seed)
        nu, ny = self.system.n_inputs, self.system.n_outputs
        out = []
        for n, rms in ((nu, st.amplifier.noise_rms), (ny, st.sensor_noise_rms)):
            if rms > 0:
                draw = rng.standard_normal((n_steps, n))
                draw *= rms
                out.append(draw)
            else:
                out.append(np.zeros((n_steps, n)))
        return out[0], out[1]

    def replicated(self, axes: tuple[str, ...]) -> "Stage":
        """Identical, independent copies of a one-axis stage, one per axis (seed 001 sec. 4:
        'identical but independent control schemes for each axis')."""
        s = self.system
        if s.n_inputs != 1:
            raise InputError(f"a stage with axes {', '.join(s.axes)} cannot be replicated.")
        key = ("replicated", tuple(axes))
        if key not in self.memo:
            self.memo[key] = self._replicate(axes)
        return self.memo[key]  # type: ignore[no-any-return]

    def _replicate(self, axes: tuple[str, ...]) -> "Stage":
        s = self.system
        n = len(axes)
        sysm = System(block_diag(*[s.A] * n), block_diag(*[s.B] * n), block_diag(*[s.C] * n),
                      block_diag(*[s.D] * n), None, s.delay_s, axes, dict(s.units))
        inv = {a: self.inverse_models[s.axes[0]] for a in axes if s.axes[0] in self.inverse_models}
        return Stage(sysm, self.settings, np.eye(n), inv, self.name)


_CREEP_BLOCKS: dict[tuple[float, float, float, int], Any] = {}


def _creep_blocks(gamma: float, t0_s: float, decades: float,
                  nu: int) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """One creep bank per input, block-diagonal (A, B, C): kept per settings (read-only),
    as a sweep's points share them."""
    key = (float(gamma), float(t0_s), float(decades), int(nu))
    if key not in _CREEP_BLOCKS:
        bank = fit_creep_bank(gamma, t0_s, decades)
        if bank is None:
            _CREEP_BLOCKS[key] = None
        else:
            Ac, Bc, Cc, _ = bank.state_space()
            blocks = tuple(block_diag(*[M] * nu) for M in (Ac, Bc, Cc))
            for M in blocks:
                M.flags.writeable = False
            if len(_CREEP_BLOCKS) > 256:
                _CREEP_BLOCKS.clear()
            _CREEP_BLOCKS[key] = blocks
    return _CREEP_BLOCKS[key]  # type: ignore[no-any-return]


def sample_stages(stages: list[Stage], ts_s: float, compute_delay_samples: float) -> None:
    """Sample every stage not yet sampled at (``ts_s``, delay), the plants of one shape and
    delay in one stacked matrix exponential (:func:`~optnano.lti.zoh_many`); the
    result is each stage's own :meth:`Stage.sampled`, kept in its memo."""
    key = ("sampled", float(ts_s), float(compute_delay_samples))
    groups: dict[tuple[Any, ...], list[tuple[Stage, System]]] = {}
    for st in stages:
        if key not in st.memo:
            aug = st.augmented_system()
            groups.setdefault((aug.A.shape, aug.B.shape, aug.delay_s), []).append((st, aug))
    for members in groups.values():
        for (st, _), sp in zip(members, zoh_many([a for _, a in members], ts_s,
                                                    compute_delay_samples)):
            st.memo[key] = sp


def _invertible(s: System) -> bool:
    try:
        G = s.dc_gain()
    except np.linalg.LinAlgError:
        return False
    return bool(np.all(np.isfinite(G)) and np.all(np.abs(np.diag(G)) > 0))


def _inverse_models(system: System) -> dict[str, tuple[float, float, float]]:
    """(m, b, k) of every axis whose own channel is an mbk model (eq. 9 needs them)."""
    from optnano.plants.mbk import MBK

    out = {}
    for a in system.axes:
        p = siso_plant(system, a)
        if isinstance(p, MBK):
            out[a] = (p.m, p.b, p.k)
    return out


def stage_from_system(system: System, settings: StageSettings | None = None,
                      name: str = "") -> Stage:
    """An (ideal by default) stage of a linear plant; eq. (9) models from its mbk channels."""
    return Stage(system, settings or StageSettings(), None, _inverse_models(system), name)


def stage_from_problem(problem: Any, inverse_models: bool = True) -> Stage:
    """The stage a problem file describes: its system (coupled or not) and ``stage`` section.

    ``inverse_models``: derive the eq. (9) axis models the open-loop controller needs (a
    minimal realisation per axis); False for a stage run with gains or MPC controllers only.
    """
    system_obj = problem.system()
    coupled = getattr(system_obj, "axes", None) is not None
    sysm = (system_obj if coupled else problem.plant()).system()
    section = problem.section("stage") if callable(getattr(problem, "section", None)) else None
    settings = section.settings() if section is not None else StageSettings()
    comp = None
    if callable(getattr(system_obj, "compensation_matrix", None)):
        comp = np.asarray(system_obj.compensation_matrix(), dtype=float)
    return Stage(sysm, settings, comp, _inverse_models(sysm) if inverse_models else {},
                 problem.name)

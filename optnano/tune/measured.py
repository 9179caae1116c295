"""A measured plant in the tuner: data-based loop shaping on an FRF.

A :class:`MeasuredPlant` puts a :class:`~optnano.linsys.dataloop.DataPlant` (an FRF file, one
channel of a MIMO folder) among the tuner's plants, alone or beside models, as one multi-model
problem.  What the tuner's stages read of it:

- **on the design grid**, its response as the controller sees it: the data interpolated
  between lines (log |P| and phase linear in log frequency, :class:`DataPlant`), with the
  zero-order hold and the computation delay of a digital loop unless the data were measured
  through the loop (``# sampled: true``).  The grid of a problem with only measured plants
  spans the data's band (nothing extrapolated); beside models it spans theirs as well, and
  outside its band the plant's stand-in model (``--model``) or, without one, the straight
  continuation of its first and last fifth of a decade (never rising above the top) stand in
  for the design grid only;
- **stability**, the Nyquist count on the data (:func:`~optnano.linsys.dataloop.data_stability`,
  given the plant's poles at s = 0 and right of the axis) in place of closed-loop poles;
- **verification**, the margins at every crossing on the data points, Ms and the count
  (:func:`~optnano.linsys.dataloop.data_margins`): the figures ``tune --check`` computes.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from optnano.errors import InputError
from optnano.linsys.controller import Controller
from optnano.linsys.dataloop import DataPlant, data_margins, data_stability
from optnano.linsys.discretise import DiscreteController
from optnano.linsys.loop import LoopSpec
from optnano.lti import System
from optnano.plants.base import Plant

__all__ = ["MeasuredPlant", "measured_grid", "measured_sign", "measured_modes", "context_floor",
           "above_grid", "held_model_plant", "is_measured"]

#: the log-frequency span (decades) whose straight continuation stands in beyond the data
_END_SPAN_DEC = 0.2
#: an analogue loop on data (no stand-in) is held to |L| < 1 up to this multiple of their top
_ABOVE_SPAN = 100.0
#: points per decade above the data's top on the design grid, and in :meth:`above_data`
_ABOVE_PER_DECADE, _ABOVE_POINTS = 12, 1500
#: points of the count's grid per candidate in the search (the final figures use the full grid)
STABILITY_POINTS = 3000
#: measured lines kept on each side of a peak of |P| on the design grid
_PEAK_LINES = 6
#: measured lines on the design grid, at most (every k-th line beyond)
_MAX_LINES = 400
#: prominence of a peak of |P| (log units, about 3 dB) for its lines to join the design grid
_PEAK_PROMINENCE = 0.35


@dataclass
class MeasuredPlant(Plant):
    """Measured data as one of the tuner's plants.

    Attributes
    ----------
    data : DataPlant
        The measured response and its poles on and right of the imaginary axis.
    stand_in : Plant or None
        A model of the same plant: completes the Nyquist count below and above the data and
        stands in for the data outside their band on the design grid.
    sign : int
        +1, or -1 for the negated data (:meth:`negated`).
    held_model : bool
        The plant is such a model (:func:`held_model_plant`), not data.
    model_band : tuple of float or None
        For a model identified from data measured through the loop
        (:func:`held_model_plant`): its fitted band, Hz, above which the loop must be
        gain-stabilised on it (:mod:`optnano.tune.beyond`).
    """

    kind = "measured"
    data: DataPlant = field(default=None)  # type: ignore[assignment]
    stand_in: Plant | None = None
    sign: int = 1
    model_band: tuple[float, float] | None = None
    held_model: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.data, DataPlant):
            raise InputError("a measured plant needs its data (a DataPlant).")
        self.units = dict(self.data.frf.units)

    @property
    def name(self) -> str:
        return self.data.label

    @property
    def parameter_names(self) -> tuple[str, ...]:
        return ()

    def theta(self) -> np.ndarray:
        return np.zeros(0)

    def response(self, w: Any, theta: Any) -> tuple[Any, Any]:
        h = self.freqresp(np.asarray(w, float) / (2 * np.pi))
        return h.real, h.imag

    def freqresp(self, f_hz: np.ndarray | float) -> np.ndarray:
        """The data at ``f_hz`` (Hz): interpolated inside the band; outside it the stand-in
        model, else the straight continuation (log |P| and phase in log f) of the band's ends."""
        f = np.atleast_1d(np.asarray(f_hz, dtype=float))
        lo, hi = self.data.band_hz
        inside = (f >= lo * (1 - 1e-12)) & (f <= hi * (1 + 1e-12))
        out = np.empty(f.shape, complex)
        out[inside] = self.data.response(f[inside])
        if (~inside).any():
            out[~inside] = self._outside(f[~inside])
        out = self.sign * out
        return out if np.ndim(f_hz) else out[:1].reshape(())

    def _outside(self, f: np.ndarray) -> np.ndarray:
        """Outside the band (the design grid, and :meth:`above_data`): the stand-in model;
        else the straight continuation (log |P| and phase in log f) of the band's lowest or
        highest :data:`_END_SPAN_DEC` decades, never rising above the top (|P| held when the
        data rise there): the plant assumed to go on as measured at the data's ends."""
        if self.stand_in is not None:
            return self.stand_in.freqresp(f)  # the sign is applied by the caller
        d = self.data
        lf, la, ph = d._logf, d._loga, d._phase
        out = np.empty(f.shape, complex)
        for sel, end in ((f < d.band_hz[0], 0), (f > d.band_hz[1], -1)):
            if not sel.any():
                continue
            near = np.abs(lf - lf[end]) <= _END_SPAN_DEC * np.log(10.0)
            if near.sum() < 2:
                near = np.zeros(lf.size, bool)
                near[[0, 1] if end == 0 else [-2, -1]] = True
            ca = np.polyfit(lf[near] - lf[end], la[near], 1)
            cp = np.polyfit(lf[near] - lf[end], ph[near], 1)
            if end == -1:
                ca[0] = min(ca[0], 0.0)
            x = np.log(f[sel]) - lf[end]
            out[sel] = np.exp(np.polyval(ca, x) + 1j * np.polyval(cp, x))
        return out

    def loop_freqresp_w(self, w: np.ndarray, loop: LoopSpec) -> np.ndarray:
        """The plant as the controller sees it at ``w`` (rad/s): with the hold and the
        computation delay of a digital loop unless the data were measured through it."""
        p = self.freqresp(w / (2 * np.pi))
        if loop.digital and not self.data.sampled:
            assert loop.ts_s is not None
            x = w * loop.ts_s
            zoh = np.where(x > 0, (1.0 - np.exp(-1j * x)) / (1j * np.where(x > 0, x, 1.0)), 1.0)
            p = p * zoh * np.exp(-1j * x * loop.compute_delay_samples)
        return p

    def state_space(self) -> System:
        raise InputError(f"{self.name}: measured data have no state-space realisation (the "
                         "loop on data is checked by the Nyquist count).")

    def parameters_dict(self) -> dict[str, Any]:
        raise InputError(f"{self.name}: measured data are not a model document.")

    def negated(self) -> "MeasuredPlant":
        """-P (the data and the stand-in negated)."""
        return MeasuredPlant(data=self.data, stand_in=self.stand_in, sign=-self.sign,
                             model_band=self.model_band, held_model=self.held_model)

    def _signed(self, controller: Controller | None,
                discrete: DiscreteController | None) -> tuple[Controller | None,
                                                              DiscreteController | None]:
        """The controller with this plant's sign folded in (the data's loop is C (sign P))."""
        if self.sign > 0:
            return controller, discrete
        from optnano.tune.sign import negate_controller, negate_discrete

        return (negate_controller(controller) if controller is not None else None,
                negate_discrete(discrete) if discrete is not None else None)

    def above_data(self, loop: LoopSpec, controller: Controller | None,
                   discrete: DiscreteController | None) -> tuple[float, float] | None:
        """Without a stand-in, for data that stop below Nyquist: the peak of |L| (hold
        included) from the data's top to Nyquist (digital) or 100 times the top (analogue) on
        the plant continued beyond the data (:meth:`_outside`), and where (Hz); None when the
        data reach Nyquist or a model stands in.

        The Nyquist count on the data assumes |L| < 1 beyond them; the tuner requires it of
        the controller on the plant continued at the slope of its top fifth of a decade (a
        resonance above the data, never measured, is known to no rule: give a model or data
        that cover it)."""
        lo, hi = self.data.band_hz
        if self.stand_in is not None or (loop.digital and hi >= loop.nyquist_rad_s / (2 * np.pi)
                                         * (1 - 1e-9)):
            return None
        w = above_grid(hi, loop, int(_ABOVE_POINTS / 3))
        p = self.loop_freqresp_w(w, loop)
        c = discrete.freqresp_w(w) if loop.digital and discrete is not None else (
            controller.freqresp_w(w) if controller is not None else np.ones_like(p))
        mag = np.abs(c * p)
        j = int(np.argmax(mag))
        return float(mag[j]), float(w[j] / (2 * np.pi))

    def stable(self, loop: LoopSpec, controller: Controller | None,
               discrete: DiscreteController | None) -> bool:
        """The Nyquist count on the data (:data:`STABILITY_POINTS` points plus the lines) and
        |L| < 1 above them (:meth:`above_data`)."""
        c, d = self._signed(controller, discrete)
        top = self.above_data(loop, c, d)
        if top is not None and top[0] >= 1.0:
            return False
        try:
            ok, _ = data_stability(self.data, loop, c, d, True, STABILITY_POINTS,
                                   self.stand_in)  # the controller carries the sign
        except (InputError, ValueError):
            return False
        return ok

    def signed_stand_in(self) -> Plant | None:
        """The stand-in model with this plant's sign."""
        return self._stand_in_signed()

    def _stand_in_signed(self) -> Plant | None:
        if self.stand_in is None or self.sign > 0:
            return self.stand_in
        from optnano.tune.sign import negated

        return negated(self.stand_in)

    def margins(self, loop: LoopSpec, controller: Controller | None,
                discrete: DiscreteController | None, name: str) -> Any:
        """The verified figures on the data (:func:`~optnano.linsys.dataloop.data_margins`)."""
        c, d = self._signed(controller, discrete)
        m = data_margins(self.data, loop, c, d, True, model=self.stand_in)  # sign in c, d
        m.plant = name
        if self.held_model:
            from optnano.linsys.held_model import as_held

            return as_held(m)
        top = self.above_data(loop, c, d)
        if top is not None:
            held = (f"; above the data, on the plant continued at its top's slope, |L| peaks at "
                    f"{top[0]:.3g} at {top[1]:.4g} Hz")
            if top[0] >= 1.0:
                m.stable, m.ms_db = False, float("inf")
                m.stability_method += held + " (>= 1: the loop beyond the data is not known to be below 1)"
            else:
                m.stability_method += held
        return m


def above_grid(top_hz: float, loop: LoopSpec, per_decade: int) -> np.ndarray:
    """rad/s from ``top_hz`` to Nyquist (digital; with points closing in on it, where a
    controller pole near z = -1 peaks) or :data:`_ABOVE_SPAN` times it (analogue)."""
    w0 = 2 * np.pi * top_hz
    w1 = loop.nyquist_rad_s if loop.digital else _ABOVE_SPAN * w0
    n = max(int(np.ceil(np.log10(w1 / w0) * per_decade)), 8)
    w = np.geomspace(w0, w1, n)
    if loop.digital:
        near = w1 * (1.0 - 0.5 ** np.arange(3, 12))
        w = np.unique(np.concatenate([w, near[near > w0]]))
    return w


def measured_modes(plants: Sequence[Plant], w_min_rad_s: float,
                   w_max_rad_s: float) -> tuple[tuple[float, ...], tuple[tuple[float, float], ...]]:
    """The lightly damped features the measured plants show, for the structures' starts: the
    frequencies (rad/s) of the peaks and dips of |P| (prominence about 3 dB), and the peaks as
    (natural frequency rad/s, damping ratio) pairs, the damping from the half-power width
    (zeta = (f2 - f1) / (2 fn)), below :data:`~optnano.linsys.features.LIGHT_DAMPING`."""
    from optnano.frf.peaks import find_peaks  # numpy, as scipy.signal's (no 1 s import)

    from optnano.linsys.features import LIGHT_DAMPING

    modes: set[float] = set()
    poles: list[tuple[float, float]] = []
    for p in plants:
        if not isinstance(p, MeasuredPlant):
            continue
        f, la = p.data.frf.freq_hz, p.data._loga
        for sgn in (1.0, -1.0):
            for k in find_peaks(sgn * la, prominence=_PEAK_PROMINENCE)[0]:
                wn = 2 * np.pi * float(f[k])
                if not w_min_rad_s < wn < w_max_rad_s:
                    continue
                modes.add(wn)
                if sgn > 0:
                    zeta = _half_power_damping(f, la, int(k))
                    if zeta < LIGHT_DAMPING:
                        poles.append((wn, zeta))
    return tuple(sorted(modes)), tuple(sorted(poles))


def _half_power_damping(f: np.ndarray, la: np.ndarray, k: int) -> float:
    """(f2 - f1) / (2 f_k) from where log |P| falls 3 dB below the peak at line ``k`` (1: not
    found on both sides)."""
    half = la[k] - 0.5 * np.log(2.0)
    lo = np.nonzero(la[:k] < half)[0]
    hi = np.nonzero(la[k:] < half)[0]
    if not lo.size or not hi.size:
        return 1.0
    return float((f[k + hi[0]] - f[lo[-1]]) / (2 * f[k]))


def context_floor(plants: Sequence[Plant], w0: float) -> float:
    """The lowest frequency (rad/s) the structures place corners from: the grid's bottom, and
    for measured data a twentieth of their lowest line (at most 0.5 Hz), since an integrator
    zero sits below a crossover that data starting at 11 Hz already hold."""
    lows = [2 * np.pi * min(0.5, p.data.band_hz[0] / 20.0) for p in plants
            if isinstance(p, MeasuredPlant)]
    return float(min([w0] + lows))


def held_model_plant(model: Plant, name: str, loop: LoopSpec,
                     band_hz: tuple[float, float] | None = None) -> MeasuredPlant:
    """A model identified from data measured through the loop's D/A and A/D (``fit.sampled``)
    as the controller sees it (:func:`optnano.linsys.held_model.held_model_data`: its response
    itself, no hold and no delay added), the model itself standing in below the grid.

    Raises
    ------
    InputError
        An analogue loop: such a model describes the digital loop at its sample rate only.
    """
    from optnano.linsys.held_model import held_model_data

    return MeasuredPlant(data=held_model_data(model, name, loop), stand_in=model,
                         model_band=band_hz, held_model=True)


def is_measured(plant: Plant) -> bool:
    """Whether ``plant`` is measured data (:class:`MeasuredPlant`)."""
    return isinstance(plant, MeasuredPlant)


def measured_sign(plant: MeasuredPlant) -> int:
    """+1 or -1: the sign of the data's low-frequency asymptote, Re of P (j w)^n at the lowest
    line (n the plant's poles at s = 0), or the stand-in model's sign when given."""
    if plant.stand_in is not None:
        from optnano.tune.sign import plant_sign

        return plant.sign * plant_sign(plant.stand_in)
    d = plant.data
    f0 = d.band_hz[0]
    h = complex(d.frf.H[0]) * (2j * np.pi * f0) ** d.poles_at_zero
    return plant.sign * (-1 if h.real < 0 else 1)


def measured_grid(plants: Sequence[Plant], loop: LoopSpec, per_decade: int) -> np.ndarray:
    """The design-grid points of the measured plants, rad/s: ``per_decade`` log points over each
    band (cut at Nyquist) and the measured lines around each peak of |P|."""
    from optnano.frf.peaks import find_peaks  # numpy, as scipy.signal's (no 1 s import)

    out = []
    for p in plants:
        if not isinstance(p, MeasuredPlant):
            continue
        lo, hi = p.data.band_hz
        nyq = loop.nyquist_rad_s / (2 * np.pi) if loop.digital else np.inf
        hi = min(hi, nyq)
        n = max(int(np.ceil(np.log10(hi / lo) * per_decade)), 20)
        out.append(2 * np.pi * np.geomspace(lo, hi, n))
        if p.stand_in is None and hi < nyq * (1 - 1e-9):  # |L| < 1 held above the data
            out.append(above_grid(hi, loop, _ABOVE_PER_DECADE)[1:])
        la = p.data._loga
        peaks, _ = find_peaks(la, prominence=_PEAK_PROMINENCE)
        f = p.data.frf.freq_hz
        step = max(1, int(np.ceil(f.size / _MAX_LINES)))
        out.append(2 * np.pi * f[::step][(f[::step] >= lo) & (f[::step] <= hi)])
        for k in peaks:
            sel = f[max(k - _PEAK_LINES, 0):k + _PEAK_LINES + 1]
            out.append(2 * np.pi * sel[(sel >= lo) & (sel <= hi)])
    return np.unique(np.concatenate(out)) if out else np.zeros(0)

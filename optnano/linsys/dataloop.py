"""The loop on measured data: margins, Ms and a Nyquist stability count from FRF points.

A :class:`DataPlant` is a plant known only at its measured lines.  Between two lines it is
interpolated the way a loop-shaping engineer reads a Bode plot of measured data: log |P| and
the unwrapped phase linear in log frequency (straight segments on the Bode axes); the
controller is known exactly and evaluated at every frequency.  Nothing is extrapolated: the
margins hold on the data's band, which every result states (``band_hz``).

The digital loop on data measured from the plant's input (not through the loop's D/A and A/D):
P_d(e^(j w ts)) = P(j w) (1 - e^(-j w ts)) / (j w ts) e^(-j w d ts), the hold's response and the
computation delay d (samples) applied to the measured response (aliasing of the plant's
response above Nyquist neglected, as in every FRF-based digital design).  With ``sampled``
data (``# sampled: true``: measured from the D/A value to the A/D value at the loop's rate) the
data already hold both, and nothing is added.

Stability is the Nyquist criterion counted on the data: the winding of 1 + L about 0 along the
measured band, closed below by the indentation around the loop's integrators and above,
when |L| < 1 at the top of the band, by the disc |L| < 1 (which cannot hold -1), must equal the
number of open-loop poles right of the imaginary axis (outside the unit circle).  The poles of
the plant on or right of the axis cannot be seen in data: they are given
(``poles_at_zero``, ``unstable_poles``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from optnano.errors import DataError, InputError
from optnano.frf.data import FRF
from optnano.linsys.controller import Controller
from optnano.linsys.discretise import DiscreteController
from optnano.linsys.loop import LoopSpec
from optnano.linsys.margins import LoopMargins, loop_margins, nyquist_stable
from optnano.plants.base import Plant

__all__ = ["DataPlant", "DataLoopMargins", "data_loop_response", "data_margins",
           "data_stability", "controller_boundary_poles"]

#: points of the dense log grid the data's band is searched on (the data's lines are added)
N_DENSE = 20000
#: points of the closure from L at the band's top to 0 (|L| < 1 there)
_N_CLOSE = 64
#: |L| the count's grid below the data reaches down to when integrators close it
_LOW_GAIN = 10.0


@dataclass(frozen=True)
class DataPlant:
    """A plant known at measured lines.

    Attributes
    ----------
    frf : FRF
        The measured response (output per input, the plant's own units).
    name : str
        How the plant is named in results (its file, or ``FOLDER:y/u``).
    sampled : bool
        The data were measured from the loop's D/A to its A/D at the loop's rate: the hold and
        the loop's delay are in the data (``# sampled: true``).
    poles_at_zero : int
        The plant's poles at s = 0 (a free rotor: 1 or 2), counted by the Nyquist indentation.
    unstable_poles : int
        The plant's poles right of the imaginary axis.
    """

    frf: FRF
    name: str = ""
    sampled: bool = False
    poles_at_zero: int = 0
    unstable_poles: int = 0
    _logf: np.ndarray = field(init=False, repr=False, compare=False)
    _loga: np.ndarray = field(init=False, repr=False, compare=False)
    _phase: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if len(self.frf) < 2:
            raise DataError(f"{self.label}: {len(self.frf)} line(s); the loop on data needs at "
                            "least two measured lines.")
        if np.any(self.frf.H == 0):
            raise DataError(f"{self.label}: a response of exactly 0 at "
                            f"{self.frf.freq_hz[self.frf.H == 0][0]:g} Hz; the loop on data "
                            "interpolates log |H| and needs H != 0 at every line.")
        for name in ("poles_at_zero", "unstable_poles"):
            v = getattr(self, name)
            if int(v) != v or v < 0:
                raise InputError(f"{self.label}: {name} must be a whole number >= 0 "
                                 f"(received {v!r}).")
        object.__setattr__(self, "_logf", np.log(self.frf.freq_hz))
        object.__setattr__(self, "_loga", np.log(np.abs(self.frf.H)))
        object.__setattr__(self, "_phase", np.unwrap(np.angle(self.frf.H)))

    @property
    def label(self) -> str:
        """The plant's name, or its file."""
        return self.name or self.frf.source

    @property
    def band_hz(self) -> tuple[float, float]:
        """The measured band, Hz (first and last line)."""
        return float(self.frf.freq_hz[0]), float(self.frf.freq_hz[-1])

    def response(self, f_hz: np.ndarray) -> np.ndarray:
        """P at ``f_hz`` (Hz, inside the band): the data at their lines, log |P| and the
        unwrapped phase interpolated linearly in log frequency between them.

        Raises
        ------
        InputError
            A frequency outside the measured band (nothing is extrapolated).
        """
        f = np.asarray(f_hz, dtype=float)
        lo, hi = self.band_hz
        if f.size and (np.min(f) < lo * (1 - 1e-12) or np.max(f) > hi * (1 + 1e-12)):
            raise InputError(f"{self.label}: the data cover {lo:g} to {hi:g} Hz; asked for "
                             f"{np.min(f):g} to {np.max(f):g} Hz (nothing is extrapolated).")
        lf = np.log(np.clip(f, lo, hi))
        a = np.interp(lf, self._logf, self._loga)
        ph = np.interp(lf, self._logf, self._phase)
        return np.exp(a + 1j * ph)


@dataclass
class DataLoopMargins(LoopMargins):
    """:class:`~optnano.linsys.margins.LoopMargins` of a loop on measured data.

    Attributes
    ----------
    band_hz : tuple of float
        The band the margins and the stability count hold on, Hz.
    sampled : bool
        The data held the hold and the loop's delay (none added).
    held_model : bool
        A model identified from data measured through the loop, evaluated as such data.
    """

    band_hz: tuple[float, float] = (float("nan"), float("nan"))
    sampled: bool = False
    held_model: bool = False

    def to_dict(self) -> dict[str, Any]:
        """The margins entry, plus ``band_hz`` and ``on_data: true`` (a model identified
        through the loop, evaluated the same way: ``held_model: true`` instead)."""
        out = super().to_dict()
        if self.held_model:
            out["held_model"] = True
            out["sampled"] = True
            return out
        out["band_hz"] = [float(self.band_hz[0]), float(self.band_hz[1])]
        out["on_data"] = True
        out["sampled"] = bool(self.sampled)
        return out


def _hold_and_delay(w: np.ndarray, ts_s: float, delay_samples: float) -> np.ndarray:
    """The zero-order hold (1 - e^(-j w ts)) / (j w ts) times e^(-j w d ts)."""
    x = w * ts_s
    zoh = np.where(x > 0, (1.0 - np.exp(-1j * x)) / (1j * np.where(x > 0, x, 1.0)), 1.0)
    return zoh * np.exp(-1j * x * delay_samples)


def data_loop_response(plant: DataPlant, w_rad_s: np.ndarray, loop: LoopSpec,
                       controller: Controller | None = None,
                       discrete: DiscreteController | None = None,
                       zoh: bool = True) -> np.ndarray:
    """L(j w) = C P on the data at ``w_rad_s`` (rad/s, inside the data's band), complex.

    Parameters
    ----------
    plant : DataPlant
        The measured plant.
    w_rad_s : numpy.ndarray
        Angular frequencies, rad/s.
    loop : LoopSpec
        Sample time and computation delay (samples).
    controller, discrete : optional
        The continuous controller (analogue loop) or the discrete sections (digital loop).
    zoh : bool
        A digital loop on data not measured through it (``plant.sampled`` false) gets the hold
        (if true) and the computation delay.
    """
    w = np.asarray(w_rad_s, dtype=float)
    p = plant.response(w / (2 * np.pi))
    if loop.digital:
        if discrete is None:
            raise InputError("a digital loop needs the discrete controller.")
        assert loop.ts_s is not None
        if not plant.sampled:
            hold = _hold_and_delay(w, loop.ts_s, loop.compute_delay_samples)
            if not zoh:
                hold = np.exp(-1j * w * loop.ts_s * loop.compute_delay_samples)
            p = p * hold
        return discrete.freqresp_w(w) * p
    if controller is None:
        raise InputError("an analogue loop needs the continuous controller.")
    return controller.freqresp_w(w) * p


def controller_boundary_poles(controller: Controller | None,
                              discrete: DiscreteController | None) -> tuple[int, int]:
    """The controller's poles on the stability boundary (s = 0 / z = 1) and beyond it."""
    if discrete is not None:
        p = np.asarray(discrete.poles, dtype=complex)
        on = np.abs(p - 1.0) < 1e-9
        return int(np.sum(on)), int(np.sum((np.abs(p) > 1 + 1e-9) & ~on))
    if controller is None:
        return 0, 0
    p = np.asarray(controller.poles, dtype=complex)
    on = np.abs(p) < 1e-12
    return int(np.sum(on)), int(np.sum((p.real > 1e-12) & ~on))


def _low_end_unknown(h0: complex, n_int: int, f0_hz: float | None = None) -> str:
    """Why the indentation cannot close the curve below the data (empty when it can): with
    integrators, |L| > 1 at the lowest point and its phase within 90 deg of their -n 90 deg.
    ``f0_hz``: the lowest point is a stand-in model's, at that frequency (else the data's
    lowest line)."""
    if n_int == 0:
        return ""
    ph = float(np.degrees(np.angle(h0)))
    off = (ph + 90.0 * n_int + 180.0) % 360.0 - 180.0
    if abs(h0) > 1.0 and abs(off) < 90.0:
        return ""
    if f0_hz is not None:
        return (f"not determined: at {f0_hz:.3g} Hz, below every feature of the loop, the loop "
                f"on the stand-in model has |L| = {abs(h0):.3g} and a phase of {ph:.0f} deg, "
                f"not the {-90 * n_int} deg of {n_int} integrator(s) (the plant's declared "
                "poles at s = 0 and the controller's): the declared count does not match the "
                "model's")
    return (f"not determined: at the data's lowest line the loop has |L| = {abs(h0):.3g} and a "
            f"phase of {ph:.0f} deg, not the {-90 * n_int} deg of its {n_int} integrator(s) "
            "alone, so the curve below the data is unknown (give a model of the plant, --model, "
            "to complete the count)")


def _stability(h: np.ndarray, n_int: int, n_unst: int, reaches_nyquist: bool,
               f0_hz: float | None = None) -> tuple[bool, str]:
    """The Nyquist count on the data (``h``: L on the dense grid, increasing frequency;
    ``f0_hz``: its first point is a stand-in model's at that frequency)."""
    why = _low_end_unknown(complex(h[0]), n_int, f0_hz)
    if why:
        return False, why
    top = abs(h[-1])
    closure = ""
    if top < 1.0 and not reaches_nyquist:
        closure = ", |L| < 1 assumed beyond the data"
    if top < 1.0:
        # |L| < 1 beyond the band (the assumption stated): close the curve through the disc
        h = np.concatenate([h, h[-1] * np.linspace(1.0, 0.0, _N_CLOSE)[1:]])
    elif not reaches_nyquist:
        return False, (f"not determined: |L| = {top:.3g} at the top of the data (>= 1), so the "
                       "loop beyond the data is unknown")
    ok = nyquist_stable(h, n_int, n_unst)
    if ok is None:
        return False, "not determined: the Nyquist count on the data is not an integer"
    return ok, (f"Nyquist count on the data ({n_int} pole(s) on the boundary, {n_unst} "
                f"unstable{closure})")


def _controller_wn(controller: Controller | None,
                   discrete: DiscreteController | None) -> np.ndarray:
    """Natural frequencies (rad/s) of the controller's zeros and poles off s = 0 (z = 1):
    a PID's integral zero, say, which the count's grid below the data must reach under."""
    if discrete is not None:
        r = np.concatenate([np.asarray(discrete.zeros, complex),
                            np.asarray(discrete.poles, complex)])
        r = r[(np.abs(r) > 1e-12) & (np.abs(r - 1.0) > 1e-9)]
        wn = np.abs(np.log(r)) / discrete.ts_s
    elif controller is not None:
        wn = np.abs(np.concatenate([np.asarray(controller.zeros, complex),
                                    np.asarray(controller.poles, complex)]))
    else:
        return np.zeros(0)
    return wn[wn > 1e-12]


def _outside_grid(plant: DataPlant, model: Plant, loop: LoopSpec,
                  controller_wn: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Angular frequencies (rad/s) below and above the data's band where the model stands in
    for the data in the Nyquist count: from a fiftieth of the loop's lowest feature (the
    model's and the controller's poles and zeros; at most a hundredth of the band's bottom)
    up to the band, and from the band's top to Nyquist (digital) or a hundred times the band's
    top or the loop's highest feature (analogue)."""
    from optnano.linsys.features import plant_features

    lo, hi = 2 * np.pi * np.array(plant.band_hz)
    wn_model, _ = plant_features(model)
    wn = np.concatenate([wn_model, controller_wn])
    w0 = min(lo / 100.0, float(np.min(wn)) / 50.0) if wn.size else lo / 100.0
    w1 = loop.nyquist_rad_s if loop.digital else 100.0 * max(hi, float(np.max(wn)) if wn.size else hi)
    below = np.geomspace(w0, lo, max(2000, int(400 * np.log10(lo / w0))))[:-1]
    above = np.geomspace(hi, w1, 4000)[1:] if w1 > hi else np.zeros(0)
    if wn.size:
        near = np.concatenate([m * (1 + np.linspace(-0.02, 0.02, 81)) for m in wn])
        below = np.unique(np.concatenate([below, near[(near > w0) & (near < lo)]]))
        above = np.unique(np.concatenate([above, near[(near > hi) & (near < w1)]]))
    return below, above


def _reach_integrators(w: np.ndarray, h: np.ndarray, n_int: int,
                       L: Callable[[np.ndarray], np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """The grid below the data extended down until the loop's integrators alone lift |L| to
    :data:`_LOW_GAIN` (below every feature of the loop L ~ K / (j w)^n, so |L| rises as
    w^-n): the indentation closes the count only where they dominate."""
    if n_int == 0 or not h.size or abs(h[0]) >= _LOW_GAIN or abs(h[0]) == 0:
        return w, h
    w_ext = w[0] * (abs(h[0]) / _LOW_GAIN) ** (1.0 / n_int)
    w_new = np.geomspace(w_ext, w[0], 400)[:-1]
    return np.concatenate([w_new, w]), np.concatenate([L(w_new), h])


def _model_loop(model: Plant, w: np.ndarray, plant: DataPlant, loop: LoopSpec,
                controller: Controller | None, discrete: DiscreteController | None,
                zoh: bool) -> np.ndarray:
    """L with the model in place of the data (the same hold and delay as the data get)."""
    p = model.freqresp(w / (2 * np.pi))
    if loop.digital:
        assert loop.ts_s is not None and discrete is not None
        if not plant.sampled:
            p = p * (_hold_and_delay(w, loop.ts_s, loop.compute_delay_samples) if zoh
                     else np.exp(-1j * w * loop.ts_s * loop.compute_delay_samples))
        return discrete.freqresp_w(w) * p
    assert controller is not None
    return controller.freqresp_w(w) * p


def _band_rad_s(plant: DataPlant, loop: LoopSpec) -> tuple[float, float, bool]:
    """The data's band as the loop sees it, rad/s (cut at Nyquist), and whether it reaches
    the Nyquist frequency."""
    lo, hi = plant.band_hz
    w_lo, w_hi = 2 * np.pi * lo, 2 * np.pi * hi
    reaches_nyquist = False
    if loop.digital:
        w_top = loop.nyquist_rad_s
        reaches_nyquist = w_hi >= w_top * (1 - 1e-9)
        w_hi = min(w_hi, w_top)
    if w_hi <= w_lo:
        raise InputError(f"{plant.label}: the data start at {lo:g} Hz, above the loop's "
                         f"Nyquist frequency {w_hi / (2 * np.pi):g} Hz.")
    return w_lo, w_hi, reaches_nyquist


def data_stability(plant: DataPlant, loop: LoopSpec, controller: Controller | None = None,
                   discrete: DiscreteController | None = None, zoh: bool = True,
                   n_dense: int = N_DENSE, model: Plant | None = None) -> tuple[bool, str]:
    """The Nyquist count of the loop on the data alone (no margins): (stable, how).

    The count of :func:`data_margins` (same closure below and above the data, same stand-in
    ``model``) on a log grid of ``n_dense`` points plus every measured line; what the tuner's
    stages check each candidate by (a thousand points per decade resolve every encirclement a
    loop of a few dozen poles and zeros makes between lines).
    """
    w_lo, w_hi, reaches_nyquist = _band_rad_s(plant, loop)
    lines = 2 * np.pi * plant.frf.freq_hz
    grid = np.unique(np.concatenate([np.geomspace(w_lo, w_hi, n_dense),
                                     lines[(lines > w_lo) & (lines < w_hi)]]))
    c_int, c_unst = controller_boundary_poles(controller, discrete)
    n_int = c_int + plant.poles_at_zero
    h = data_loop_response(plant, grid, loop, controller, discrete, zoh)
    f0_hz = None
    if model is not None:
        below, above = _outside_grid(plant, model, loop, _controller_wn(controller, discrete))

        def model_loop(w: np.ndarray) -> np.ndarray:
            return _model_loop(model, w, plant, loop, controller, discrete, zoh)

        below, h_below = _reach_integrators(below, model_loop(below), n_int, model_loop)
        h = np.concatenate([h_below, h, model_loop(above)])
        reaches_nyquist = reaches_nyquist or (loop.digital and above.size > 0)
        f0_hz = float(below[0] / (2 * np.pi))
    stable, how = _stability(h, n_int, c_unst + plant.unstable_poles, reaches_nyquist, f0_hz)
    if model is not None:
        how += "; the model below and above the data"
    return stable, how


def data_margins(plant: DataPlant, loop: LoopSpec, controller: Controller | None = None,
                 discrete: DiscreteController | None = None, zoh: bool = True,
                 n_dense: int = N_DENSE, model: Plant | None = None) -> DataLoopMargins:
    """Every gain and phase crossover of the loop on the data, Ms and the Nyquist count.

    Parameters
    ----------
    plant : DataPlant
        The measured plant (its poles on or right of the axis given).
    loop : LoopSpec
        Sample time and computation delay.
    controller, discrete : optional
        The controller (continuous for an analogue loop, the sections for a digital one).
    zoh : bool
        Whether the digital loop holds its output (see :func:`data_loop_response`).
    n_dense : int
        Points of the dense log grid (the data's lines are added to it).
    model : Plant, optional
        A model of the plant: below and above the data's band it stands in for the data in the
        Nyquist count (the margins stay those on the data).  Without it the count closes the
        curve by the integrators' indentation below the band (exact when they dominate the
        loop there) and by |L| < 1 above it.

    Returns
    -------
    DataLoopMargins
        Margins at every crossing on the data's band; ``stable`` from the Nyquist count.
    """
    lo, hi = plant.band_hz
    w_lo, w_hi, reaches_nyquist = _band_rad_s(plant, loop)

    def L(w: np.ndarray) -> np.ndarray:
        return data_loop_response(plant, w, loop, controller, discrete, zoh)

    lines = 2 * np.pi * plant.frf.freq_hz
    m = loop_margins(L, w_lo, w_hi, plant=plant.label, extra_w=lines, n_dense=n_dense,
                     include_end=reaches_nyquist)
    stable, how = data_stability(plant, loop, controller, discrete, zoh, n_dense, model)
    out = DataLoopMargins(**{k: getattr(m, k) for k in m.__dataclass_fields__},
                          band_hz=(lo, hi if w_hi >= 2 * np.pi * hi else w_hi / (2 * np.pi)),
                          sampled=plant.sampled)
    out.stable, out.stability_method = stable, how
    if not stable:
        out.ms_db = float("inf")
    return out

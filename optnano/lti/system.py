"""One linear system type: :class:`System`, continuous or sampled, MIMO, with delay and names.

python-control's ``StateSpace`` idea, done once for optnano::

    continuous (ts None):  dx/dt = A x + B u(t - delay_s),   y = C x + D u(t - delay_s)
    sampled (ts seconds):  x[k+1] = A x[k] + B u[k - d],     y[k] = C x[k] + D u[k - d]

with d = ``delay_s / ts`` whole samples.  Channels are named (``axes``: input i drives axis i,
output i measures it) and carry units (``{"input": "V", "output": "m"}``).  Every check of the
matrices (shapes, finite values, the delay, the names) is here, with messages that name the
parameter.

:meth:`System.sample` gives the exact zero-order-hold system of a controller running at ``ts``
with its computation delay, the delay realised as states (:mod:`optnano.lti.sampling`, Franklin
& Powell's modified z-transform); :meth:`System.zoh` gives the same discretisation before the
delay becomes states (the simulator runs that form with a buffer of past commands).
:meth:`System.freqresp` returns ``(n_f, ny, nu)`` complex responses, delay included, for both.

Examples
--------
>>> import numpy as np
>>> from optnano.lti import System
>>> plant = System([[0.0, 1.0], [-4e6, -40.0]], [[0.0], [2e3]], [[1.0, 0.0]], [[0.0]], delay_s=1e-5)
>>> plant.freqresp([0.0]).shape
(1, 1, 1)
>>> round(float(plant.freqresp([0.0])[0, 0, 0].real), 6)
0.0005
>>> sampled = plant.sample(1e-4, compute_delay=1.0)
>>> sampled.ts, sampled.n_states, sampled.hold.d
(0.0001, 4, 1)
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np

from optnano.errors import InputError, ModelError

if TYPE_CHECKING:
    from optnano.lti.sampling import ModalForm, ZohHold

__all__ = ["System", "DEFAULT_UNITS", "DEFAULT_AXES", "check_matrices"]

DEFAULT_UNITS: dict[str, str] = {"input": "V", "output": "m"}
#: the names of up to three channels when none are given
DEFAULT_AXES = ("x", "y", "z")
#: a delay of a sampled system within this fraction of a sample is a whole number of samples
_WHOLE_RTOL = 1e-9


def _agreeing(A: Any, B: Any, C: Any, D: Any) -> bool:
    """True when (A, B, C, D) are 2-D float64 arrays of agreeing shapes with states: what
    :func:`check_matrices` would return them as, unchanged."""
    if not all(type(M) is np.ndarray and M.dtype == np.float64 and M.ndim == 2
               for M in (A, B, C, D)):
        return False
    n = A.shape[0]
    return (n > 0 and A.shape[1] == n and B.shape[0] == n and C.shape[1] == n
            and D.shape == (C.shape[0], B.shape[1]))


def check_matrices(A: Any, B: Any, C: Any, D: Any) -> tuple[np.ndarray, ...]:
    """(A, B, C, D) as 2-D float arrays of agreeing shapes, every entry finite.

    An empty ``A`` (no states) gives B n x nu and C ny x n with n = 0 from D's shape.

    Raises
    ------
    ModelError
        Not numbers, shapes that do not agree, or a non-finite entry (the matrix named).
    """
    if _agreeing(A, B, C, D):  # float matrices already (every realisation built in code)
        for name, M in (("A", A), ("B", B), ("C", C), ("D", D)):
            if not np.isfinite(M).all():
                raise ModelError(f"ss matrix {name} holds a non-finite value.")
        return A, B, C, D
    try:
        A, B, C, D = (np.atleast_2d(np.asarray(v, dtype=float)) for v in (A, B, C, D))
    except (TypeError, ValueError) as exc:
        raise ModelError(f"ss matrices must be nested lists of numbers ({exc}).") from None
    n = A.shape[0] if A.size else 0
    shapes = f"A {A.shape}, B {B.shape}, C {C.shape}, D {D.shape}"
    try:
        A = A.reshape(n, n) if A.size else np.zeros((0, 0))
        B = B.reshape(n, -1) if n else np.zeros((0, D.shape[1]))
        C = C.reshape(-1, n) if n else np.zeros((D.shape[0], 0))
    except ValueError:
        raise ModelError(f"ss matrix shapes do not agree: {shapes}.") from None
    if D.shape != (C.shape[0], B.shape[1]):
        raise ModelError(f"ss matrix shapes do not agree: A {A.shape}, B {B.shape}, "
                         f"C {C.shape}, D {D.shape}.")
    for name, M in (("A", A), ("B", B), ("C", C), ("D", D)):
        if not np.all(np.isfinite(M)):
            raise ModelError(f"ss matrix {name} holds a non-finite value.")
    return A, B, C, D


def _check_axes(axes: Any, nu: int, ny: int) -> tuple[str, ...]:
    """The channel names: given ones checked, else x, y, z for a square system of <= 3."""
    if not axes:
        return DEFAULT_AXES[:nu] if nu == ny and nu <= len(DEFAULT_AXES) else ()
    names = tuple(str(a) for a in axes)
    if len(names) != nu or len(names) != ny or len(set(names)) != len(names):
        raise ModelError(f"a plant with {nu} inputs and {ny} outputs needs as many distinct "
                         f"axes names (received {list(names)}).")
    return names


@dataclass(frozen=True)
class System:
    """A linear system, continuous (``ts`` None) or sampled (``ts`` in seconds).

    Attributes
    ----------
    A, B, C, D : numpy.ndarray
        n x n, n x nu, ny x n, ny x nu, in the SI units of the channels.
    ts : float or None
        Sample time, s; None for a continuous system.
    delay_s : float
        Input delay of every channel, s (>= 0); for a sampled system a whole number of samples
        (:attr:`delay_samples`).
    axes : tuple of str
        Channel names (input i drives axis i, output i measures it); empty (or None): x, y, z
        for a square system of up to three channels, none otherwise.
    units : dict
        ``{"input": "V", "output": "m"}``: the units of every channel.
    hold : ZohHold or None
        For a system made by :meth:`sample`: the zero-order-hold discretisation its states came
        from (plant states first, then the buffer of past commands).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    ts: float | None = None
    delay_s: float = 0.0
    axes: tuple[str, ...] = ()
    units: dict[str, str] = field(default_factory=lambda: dict(DEFAULT_UNITS))
    hold: ZohHold | None = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        A, B, C, D = check_matrices(self.A, self.B, self.C, self.D)
        ts = self.ts
        if ts is not None:
            if isinstance(ts, bool) or not (np.isfinite(ts) and ts > 0):
                raise ModelError(f"`ts` must be a sample time > 0 s, or None for a continuous "
                                 f"system (received {ts!r}).")
            ts = float(ts)
        tau = self.delay_s
        if isinstance(tau, bool) or not (np.isfinite(tau) and tau >= 0):
            raise ModelError(f"delay_s must be >= 0 s (received {tau!r}).")
        if ts is not None:
            k = round(tau / ts)
            if abs(tau / ts - k) > _WHOLE_RTOL * max(1.0, k):
                raise ModelError(f"`delay_s` {tau:.6g} s of a sampled system must be a whole "
                                 f"number of samples of {ts:.6g} s (received {tau / ts:.6g}).")
        units = dict(DEFAULT_UNITS) if self.units is None else dict(self.units)
        for name, value in (("A", A), ("B", B), ("C", C), ("D", D), ("ts", ts),
                            ("delay_s", float(tau)), ("units", units),
                            ("axes", _check_axes(self.axes, B.shape[1], C.shape[0]))):
            object.__setattr__(self, name, value)

    # -- sizes and names ---------------------------------------------------------------------
    @property
    def n_states(self) -> int:
        """Number of states."""
        return int(self.A.shape[0])

    @property
    def n_inputs(self) -> int:
        """Number of inputs."""
        return int(self.B.shape[1])

    @property
    def n_outputs(self) -> int:
        """Number of outputs."""
        return int(self.C.shape[0])

    @property
    def is_sampled(self) -> bool:
        """True for a sampled system (``ts`` set)."""
        return self.ts is not None

    @property
    def delay_samples(self) -> int:
        """The input delay of a sampled system in whole samples (InputError if continuous)."""
        if self.ts is None:
            raise InputError("a continuous system's delay is `delay_s` (s), not samples.")
        return int(round(self.delay_s / self.ts))

    @property
    def n_plant(self) -> int:
        """States of the plant: those before the command buffer of a :meth:`sample` result."""
        return self.n_states if self.hold is None else int(self.hold.Phi.shape[0])

    @property
    def n_buffer(self) -> int:
        """Past commands held as states after the plant's (0 without a hold)."""
        return (self.n_states - self.n_plant) // max(self.n_inputs, 1)

    @property
    def ts_s(self) -> float:
        """The sample time, s, of a sampled system (InputError for a continuous one)."""
        if self.ts is None:
            raise InputError("a continuous system has no sample time (`ts` is None).")
        return self.ts

    @property
    def tau_s(self) -> float:
        """The whole input delay, s: ``delay_s`` plus what :meth:`sample` realised as states."""
        return self.delay_s + (self.hold.tau_s if self.hold is not None else 0.0)

    @property
    def held(self) -> np.ndarray:
        """n_plant x nu: the plant states' response to a command held over one sample (a
        :meth:`sample` result; InputError without its hold)."""
        if self.hold is None:
            raise InputError("only a system made by `sample` knows its hold.")
        return self.hold.held

    def axis_index(self, name: str) -> int:
        """Index of the axis ``name``; InputError lists the known names."""
        if name not in self.axes:
            raise InputError(f"axis {name!r} is not one of the plant's axes ({', '.join(self.axes)}).")
        return self.axes.index(name)

    # -- responses -------------------------------------------------------------------------
    def freqresp(self, f_hz: Any) -> np.ndarray:
        """Complex response at ``f_hz`` (Hz), shape ``(n_f, ny, nu)``, delay included.

        Output units per input unit.  A sampled system is evaluated on the unit circle,
        z = exp(j 2 pi f ts) (periodic in f with period 1/ts).
        """
        f = np.atleast_1d(np.asarray(f_hz, dtype=float)).ravel()
        return self.freqresp_w(2.0 * np.pi * f)

    def freqresp_w(self, w_rad_s: Any, modal: bool = True) -> np.ndarray:
        """:meth:`freqresp` at angular frequencies ``w_rad_s`` (rad/s).

        ``modal`` (sampled systems from :meth:`sample`): use the eigenbasis form of the hold
        when it is well conditioned (O(n) per frequency); False: the batched linear solve of
        the full state space (the reference).
        """
        from optnano.lti import response

        w = np.atleast_1d(np.asarray(w_rad_s, dtype=float)).ravel()
        if self.ts is None:
            G = response.continuous(self.A, self.B, self.C, self.D, w)
            return G * np.exp(-1j * w * self.delay_s)[:, None, None]
        z = np.exp(1j * w * self.ts)
        form = self._modal if modal else None
        G = form.freqresp_z(z) if form is not None else response.sampled(
            self.A, self.B, self.C, self.D, z)
        d = self.delay_samples
        return G * (z ** (-d))[:, None, None] if d else G

    @cached_property
    def _modal(self) -> ModalForm | None:
        """The eigenbasis form of the hold (None without one, or when ill-conditioned)."""
        return None if self.hold is None else self.hold.modal()

    def dc_gain(self) -> np.ndarray:
        """Static gain matrix ny x nu (A, or I - A when sampled, must be invertible)."""
        if self.ts is None:
            return self.D - self.C @ np.linalg.solve(self.A, self.B)
        return self.D + self.C @ np.linalg.solve(np.eye(self.n_states) - self.A, self.B)

    def poles(self) -> np.ndarray:
        """Eigenvalues of A (rad/s when continuous, z when sampled)."""
        return np.linalg.eigvals(self.A) if self.n_states else np.zeros(0, dtype=complex)

    # -- derived systems -------------------------------------------------------------------
    def channel(self, output: str, input: str) -> "System":
        """The SISO channel output/input of a continuous system, reduced to its controllable
        and observable part."""
        from optnano.lti.reduce import minimal_channel

        i, j = self.axis_index(output), self.axis_index(input)
        A, B, C = minimal_channel(self.A, self.B[:, j:j + 1], self.C[i:i + 1, :])
        return System(A, B, C, self.D[i:i + 1, j:j + 1], self.ts, self.delay_s, (output,),
                      dict(self.units))

    def with_delay(self, delay_s: float) -> "System":
        """A copy with input delay ``delay_s`` (s)."""
        return System(self.A, self.B, self.C, self.D, self.ts, delay_s, self.axes,
                      dict(self.units))

    def zoh(self, ts: float, compute_delay: float = 1.0) -> ZohHold:
        """The exact zero-order-hold discretisation at ``ts`` before the delay becomes states
        (:func:`optnano.lti.sampling.zoh_hold`)."""
        from optnano.lti.sampling import zoh_hold

        return zoh_hold(self, ts, compute_delay)

    def sample(self, ts: float, compute_delay: float = 1.0) -> "System":
        """The sampled system of a controller running at ``ts`` (s), delay as states.

        The command u_k computed at t_k is held from t_k + tau to t_(k+1) + tau, tau =
        ``delay_s + compute_delay * ts`` (``compute_delay`` in samples).  The result has states
        [x, u[k-1], ..., u[k-d-1]] (:attr:`n_plant`, :attr:`n_buffer`) and its ``hold``.

        Raises
        ------
        InputError
            ``ts`` or ``compute_delay`` out of range, a sampled system, or a delay longer than
            :data:`optnano.lti.delay.MAX_DELAY_SAMPLES` samples.
        """
        return self.zoh(ts, compute_delay).system()

    def to_dict(self) -> dict[str, Any]:
        """The contract's model document (kind ``ss``, with ``axes`` for several channels)."""
        if self.ts is not None:
            raise InputError("a model document holds a continuous system; this one is sampled "
                             f"at {self.ts:g} s.")
        doc: dict[str, Any] = {
            "schema": "optnano.model/1", "kind": "ss",
            "parameters": {"A": self.A.tolist(), "B": self.B.tolist(), "C": self.C.tolist(),
                           "D": self.D.tolist()},
            "delay_s": self.delay_s, "units": dict(self.units)}
        if self.n_inputs > 1 or self.axes != ("x",):
            doc["axes"] = list(self.axes)
        return doc

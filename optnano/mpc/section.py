"""The ``mpc:`` section of a problem file: ``optnano run`` then builds, simulates and exports an
MPC beside the tuned loops."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from optnano.mpc.settings import MpcSettings
from optnano.schema import quantity

__all__ = ["MpcSection"]


@dataclass(frozen=True)
class MpcSection:
    """``mpc``: the settings of :class:`~optnano.mpc.settings.MpcSettings` (weights in SI: q in
    1/m^2, r and rd in 1/V^2), and the C name of the exported controller."""

    enabled: bool = True
    """Build the MPC in ``optnano run``."""
    ts_s: float | None = None
    """Sample time, s (default: the tune section's ts_s)."""
    horizon: int = 20
    """Prediction horizon, samples."""
    q: float | list[float] = quantity(None, 1.0e12)
    """Weight on the tracking error, 1/m^2 (one value or one per axis)."""
    r: float | list[float] = quantity(None, 0.0)
    """Weight on the input's distance from its steady value, 1/V^2."""
    rd: float | list[float] = quantity(None, 1.0e-2)
    """Weight on the input increments, 1/V^2."""
    umin: float | list[float] = quantity("V", -10.0)
    """Lower input bound, V."""
    umax: float | list[float] = quantity("V", 10.0)
    """Upper input bound, V."""
    dumax: float | list[float] | None = quantity("V", None)
    """Slew bound per sample, V (none by default)."""
    solver: str = "daqp"
    """QP backend: daqp, gi, osqp or osqp-condensed."""
    compute_delay: float = 1.0
    """Computation delay, samples."""
    disturbance: str = "input"
    """Where the observer's constant disturbance enters: input or output."""
    observer_bandwidth_hz: float = 200.0
    """Decay rate of the observer's slowest error mode, Hz."""
    name: str = "optnano_mpc"
    """C identifier of the exported controller."""

    def __post_init__(self) -> None:
        self.settings(1e-4)  # every value checked at load (raises InputError, a ValueError)

    def settings(self, default_ts_s: float) -> MpcSettings:
        """The MPC settings, the sample time defaulting to ``default_ts_s``."""
        values: dict[str, Any] = {
            "ts_s": self.ts_s or default_ts_s, "horizon": self.horizon, "q": self.q, "r": self.r,
            "rd": self.rd, "umin": self.umin, "umax": self.umax, "dumax": self.dumax,
            "solver": self.solver, "compute_delay": self.compute_delay,
            "disturbance": self.disturbance, "observer_bandwidth_hz": self.observer_bandwidth_hz}
        return MpcSettings.from_dict(values, where="")

"""The closed loop in time: plants sampled exactly, the non-ideal stage, controllers, metrics.

``simulate(plant, controller, trajectory, **options)`` (contract: ``optnano simulate``) returns a
:class:`~optnano.simulate.api.SimResult` with ``.columns`` (as in sim.csv) and ``.metrics``
(schema ``optnano.sim/1``).  The package imports its compiled kernel (numba) only when used, so
that ``import optnano`` stays fast.
"""

from __future__ import annotations

from typing import Any

__all__ = ["simulate", "SCHEMA"]

SCHEMA = "optnano.sim/1"


def simulate(plant: Any, controller: Any, trajectory: Any, **options: Any) -> Any:
    """Simulate the loop in time; see :func:`optnano.simulate.api.simulate`."""
    from optnano.simulate.api import simulate as _simulate

    return _simulate(plant, controller, trajectory, **options)

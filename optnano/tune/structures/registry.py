"""The registry of controller structures: one small module each, built by name."""

from __future__ import annotations

from typing import Any, Callable

from optnano.errors import InputError
from optnano.tune.structures.base import ControllerStructure, Structure
from optnano.tune.structures.laglead import LagLead
from optnano.tune.structures.notch import LagLeadNotch
from optnano.tune.structures.pid import PID
from optnano.tune.structures.smc import SMC, SmcSpec

__all__ = ["REGISTRY", "make_structure"]


def _smc(n_notches: int, smc: Any) -> ControllerStructure:
    if not isinstance(smc, SmcSpec):
        raise InputError("structure smc needs an SmcSpec (estimated m, b, k and their bounds).")
    return SMC(smc)


#: how each :class:`Structure` is built from ``(n_notches, smc_spec)``
REGISTRY: dict[Structure, Callable[[int, Any], ControllerStructure]] = {
    Structure.LAG_LEAD: lambda n, smc: LagLead(),
    Structure.PID: lambda n, smc: PID(),
    Structure.LAG_LEAD_NOTCH: lambda n, smc: LagLeadNotch(n),
    Structure.SMC: _smc,
}


def make_structure(structure: "Structure | str", n_notches: int = 1,
                   smc: Any = None) -> ControllerStructure:
    """The structure object for a :class:`Structure` (``smc`` needs an ``SmcSpec``)."""
    return REGISTRY[Structure.parse(structure)](int(n_notches), smc)

"""``check``: the verified margins of a given controller (``optnano tune --check``)."""

from __future__ import annotations

from typing import Any, Mapping, Sequence

from optnano.errors import InputError
from optnano.gains import GainsDocument, gains_from_dict
from optnano.linsys.controller import Controller
from optnano.linsys.discretise import DiscreteController, DiscreteMethod, discretise
from optnano.linsys.loop import LoopSpec
from optnano.linsys.margins import LoopMargins
from optnano.linsys.verify import verify_controller
from optnano.plants.base import Plant

__all__ = ["check"]


def check(controller: Controller | GainsDocument | Mapping[str, Any], plants: Sequence[Plant],
          plant_names: Sequence[str] | None = None, ts_s: float | None = None,
          compute_delay_samples: float = 1.0,
          method: DiscreteMethod | str = DiscreteMethod.TUSTIN) -> list[LoopMargins]:
    """Margins at every crossing, crossover, Ms and stability of a given controller.

    Parameters
    ----------
    controller : Controller, GainsDocument or gains document (mapping)
        A document with ``discrete`` is checked as the digital loop at its ``ts`` (the sections
        as written); with ``ts_s`` given and no sections, the continuous controller is first
        discretised by ``method`` (Tustin without prewarping).  Otherwise the analogue loop.
    plants, plant_names : sequences
        The plants and their names.
    ts_s : float, optional
        Sample time, s (must equal the document's ``discrete.ts`` when both are given).
    compute_delay_samples : float
        Computation delay of the digital loop, samples.
    method : DiscreteMethod or str
        Discretisation of a continuous-only controller when ``ts_s`` is given.
    """
    names = list(plant_names) if plant_names is not None else [f"plant{i + 1}" for i in range(len(plants))]
    if not plants:
        raise InputError("check needs at least one plant.")
    ctrl: Controller | None
    dc: DiscreteController | None
    if isinstance(controller, Controller):
        ctrl, dc = controller, None
    else:
        doc = controller if isinstance(controller, GainsDocument) else gains_from_dict(controller)
        ctrl, dc = doc.controller, doc.discrete
    if dc is not None and ts_s is not None and abs(dc.ts_s - ts_s) > 1e-12 * ts_s:
        raise InputError(f"the gains document's discrete.ts {dc.ts_s} s differs from the sample "
                         f"time {ts_s} s asked for.")
    if dc is None and ts_s is not None:
        if ctrl is None:
            raise InputError("the gains document has neither a continuous nor a discrete controller.")
        dc = discretise(ctrl, ts_s, method)
    if dc is None and ctrl is None:
        raise InputError("the gains document has no continuous controller to check without a "
                         "sample time.")
    loop = LoopSpec(dc.ts_s if dc is not None else None, compute_delay_samples)
    return verify_controller(ctrl, list(plants), names, loop, dc)

"""A model identified from data measured through the loop's D/A and A/D, as the loop sees it.

Data measured from the controller's D/A value to its A/D value (``# sampled: true``) hold the
loop's zero-order hold and its delay, and so does a model identified from them (the model
document says ``fit.sampled: true``).  Such a model is evaluated as such data: its response
itself on a dense grid up to the Nyquist frequency, no hold and no delay added, its poles at
s = 0 and right of the axis counted, the model standing in below the grid.  ``tune``, ``tune
--check`` and ``export``'s re-verification all evaluate it this way, by the functions here
(:func:`held_model_data`, :func:`held_model_margins`).  The time-domain simulator samples a
continuous plant with its own hold and delay, so it cannot run such a model: it refuses one
(:func:`is_held_document`).
"""

from __future__ import annotations

from typing import Any, Mapping

from optnano.errors import InputError
from optnano.linsys.controller import Controller
from optnano.linsys.dataloop import DataLoopMargins, DataPlant, data_margins
from optnano.linsys.discretise import DiscreteController
from optnano.linsys.loop import LoopSpec
from optnano.plants.base import Plant

__all__ = ["is_held_document", "held_model_data", "held_model_margins", "as_held",
           "HELD_METHOD"]

#: the stability method a held model's margins entry records
HELD_METHOD = "Nyquist count on the model as identified through the loop (no hold or delay added)"


def is_held_document(doc: Any) -> bool:
    """Whether a model document was identified from data measured through the loop
    (``fit.sampled: true``)."""
    fit = doc.get("fit") if isinstance(doc, Mapping) else None
    return isinstance(fit, Mapping) and fit.get("sampled") is True


def held_model_data(model: Plant, name: str, loop: LoopSpec) -> DataPlant:
    """The held model as data: its response on a dense grid up to the Nyquist frequency (200
    points per decade and 41 around each lightly damped pole and zero), measured through the
    loop, with the model's poles at s = 0 and right of the axis.

    Raises
    ------
    InputError
        An analogue loop: such a model describes the digital loop at its sample rate only.
    """
    import numpy as np

    from optnano.frf.data import FRF
    from optnano.linsys.features import design_grid
    from optnano.linsys.polecount import boundary_poles

    if not loop.digital:
        raise InputError(f"{name} was identified from data measured through the loop's D/A and "
                         "A/D (fit.sampled: true): it holds the digital loop's hold and delay, "
                         "and describes a digital loop only; give its sample time (`ts_s`).")
    w = design_grid([model], loop, per_decade=200, cluster_points=41)
    f = w / (2 * np.pi)
    n0, nu = boundary_poles(model)
    frf = FRF(f, model.freqresp(f), sampled=True, units=dict(model.units))
    frf.source = name
    return DataPlant(frf, name, True, n0, nu)


def held_model_margins(model: Plant, name: str, loop: LoopSpec, controller: Controller | None,
                       discrete: DiscreteController | None) -> DataLoopMargins:
    """The verified margins of a digital loop on a held model: every crossing on its dense
    grid, Ms and the Nyquist count, no hold or delay added (the margins entry says
    ``held_model: true``)."""
    m = data_margins(held_model_data(model, name, loop), loop, controller, discrete, True,
                     model=model)
    m.plant = name
    return as_held(m)


def as_held(m: DataLoopMargins) -> DataLoopMargins:
    """``m`` marked as a held model's margins (``held_model: true``, its stability method)."""
    m.held_model = True
    m.stability_method = HELD_METHOD
    return m

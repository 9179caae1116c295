"""An MPC's input box at the simulated run's operating point.

The simulator runs the loop in deviations from the equilibrium at the trajectory's first point
r0, whose static command u0 joins the operating point (:func:`optnano.simulate.simulate`).  An
MPC's input bounds are absolute: the commands the D/A may take, as ``optnano mpc`` checks them
against the reference's steady inputs and as the exported C applies them.  In deviations its
box is therefore ``[umin - u0, umax - u0]``; the slew bound is a difference and needs no
shift.  Before this shift, a 1 mm circle of a voice-coil stage that starts at x = R (u0 = 2.0 N
held) ran with commands from -1.0 to 5.0 N under bounds of +-3 N (found by a new user;
``tests/test_simulate_mpc_operating_point.py``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from optnano.errors import InputError

__all__ = ["mpc_at_operating_point", "carry_counts"]


def mpc_at_operating_point(ctrls: Any, u0: np.ndarray, source: str) -> Any:
    """``ctrls`` itself, or for an MPC with finite input bounds and a nonzero static start
    command ``u0`` (the plant's input units), a controller of the same design whose box is
    ``[umin - u0, umax - u0]``.

    Raises
    ------
    InputError
        ``u0`` outside the MPC's bounds: the run cannot even hold its first point.
    """
    design = getattr(ctrls, "design", None)
    bounds = getattr(design, "bounds", None)
    if isinstance(ctrls, list) or bounds is None or not np.any(u0):
        return ctrls
    from optnano.mpc.controller import MpcController

    if type(ctrls) is not MpcController:
        return ctrls
    lo, hi = np.asarray(bounds.umin, float), np.asarray(bounds.umax, float)
    if not (np.any(np.isfinite(lo)) or np.any(np.isfinite(hi))):
        return ctrls
    u0 = np.asarray(u0, float).reshape(lo.shape)
    bad = np.nonzero((u0 < lo) | (u0 > hi))[0]
    if bad.size:
        j = int(bad[0])
        unit = dict(getattr(design, "units", {}) or {}).get("input", "")
        axes = list(getattr(design, "axes", []) or [])
        name = axes[j] if j < len(axes) else str(j)
        raise InputError(f"{source}: the MPC's input bounds exclude the start: axis {name} needs "
                         f"{u0[j]:.6g} {unit} held at the first point, outside [{lo[j]:g}, "
                         f"{hi[j]:g}] {unit}; widen the bounds or start the trajectory nearer "
                         "the plant's rest position.")
    return ctrls.with_bounds(lo - u0, hi - u0)


def carry_counts(given: Any, used: Any) -> None:
    """The QP counts and last status of the run onto the MPC object the caller gave, when the
    run used its shifted copy (so that ``ctrl.stats`` after ``simulate(..., ctrl, ...)`` is
    this run's, as when no shift is needed)."""
    if used is given or not hasattr(used, "stats"):
        return
    given.stats = used.stats
    given.last_status = used.last_status

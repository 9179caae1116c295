"""What ``plant`` may be in :func:`optnano.simulate.simulate`: paths and objects, as a Stage."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Mapping, Sequence

from optnano.errors import InputError
from optnano.linsys.mimo import load_system
from optnano.lti import System
from optnano.simulate.controllers import (OPEN_LOOP, AxisController, StepController,
                                          gains_controller, open_loop_controller, zero_controller)
from optnano.simulate.filecache import by_file
from optnano.simulate.stage import Stage, stage_from_problem, stage_from_system

__all__ = ["resolve_stage", "resolve_controllers", "is_problem_path"]


def is_problem_path(path: str | os.PathLike[str]) -> bool:
    """True for a YAML problem file or a bundled problem's name; False for a model document."""
    p = Path(path)
    if p.suffix.lower() in (".yaml", ".yml"):
        return True
    if p.suffix.lower() == ".json":
        return False
    if p.is_file():
        try:
            head = p.read_text(encoding="utf-8", errors="replace").lstrip()[:1]
        except OSError:
            return False
        return head != "{"
    from optnano.problem import list_problems

    return str(path).replace("-", "_") in list_problems()


def _stage_of_path(path: str | os.PathLike[str]) -> Stage:
    if is_problem_path(path):
        from optnano.problem import load_problem

        return stage_from_problem(load_problem(str(path)))
    _refuse_held(path)
    return stage_from_system(load_system(path), name=Path(path).name)


def _refuse_held(path: str | os.PathLike[str]) -> None:
    """A model identified through the loop (``fit.sampled: true``) cannot be simulated: the
    simulator samples a continuous plant with its own hold and computation delay, which such a
    model already holds (:mod:`optnano.linsys.held_model`); run on it, the loop would count
    them twice and need not be the loop ``tune`` checked."""
    from optnano.jsonable import read_json
    from optnano.linsys.held_model import is_held_document

    try:
        doc = read_json(path, "a model document (model.json)")
    except (InputError, OSError):
        return  # load_system says what is wrong with the file
    if is_held_document(doc):
        raise InputError(
            f"{path} was identified from data measured through the loop's D/A and A/D "
            "(fit.sampled: true): it already holds the loop's zero-order hold and delay, and "
            "the simulator samples a continuous plant with its own hold and computation delay, "
            "so it would count them twice (the loop it ran would not be the one tune and tune "
            "--check evaluated). Simulate a model identified from data measured at the plant's "
            "input (optnano frf estimate without --sampled), or a problem file's stage.")


def resolve_stage(plant: Any) -> Stage:
    """A Stage from a path (problem file or model document), a Problem, a System or a Plant.

    A path's stage is kept while the file is unchanged (:mod:`optnano.simulate.filecache`), with
    what it derives (sampled plants, packed effects, stability checks).
    """
    if isinstance(plant, Stage):
        return plant
    if isinstance(plant, System):
        return stage_from_system(plant)
    if isinstance(plant, (str, os.PathLike)):
        return by_file("stage", plant, lambda: _stage_of_path(plant))
    if hasattr(plant, "plant_spec") and callable(getattr(plant, "system", None)):
        return stage_from_problem(plant)
    if callable(getattr(plant, "state_space", None)):
        return stage_from_system(plant.system())
    raise InputError("the plant must be a model document, a problem file, or a plant object "
                     f"(received {type(plant).__name__}).")


def _one_controller(spec: Any, axis: str, stage: Stage, smc_law: bool) -> AxisController:
    if isinstance(spec, AxisController):
        return spec
    if isinstance(spec, str) and spec == OPEN_LOOP:
        if axis not in stage.inverse_models:
            raise InputError(f"the open-loop inverse (eq. 9) needs an mbk model of axis {axis}; "
                             "the plant's channel is not one.")
        return open_loop_controller(*stage.inverse_models[axis])
    if isinstance(spec, str) and spec in ("free", "none", "zero"):
        return zero_controller()
    if isinstance(spec, (str, os.PathLike)):
        return by_file(f"gains smc_law={smc_law}", spec, lambda: gains_controller(spec, smc_law=smc_law))
    if isinstance(spec, Mapping):
        return gains_controller(spec, smc_law=smc_law)
    to_dict = getattr(spec, "to_dict", None)
    if callable(to_dict):  # a TuneResult (what tune returns): its gains document
        doc = to_dict()
        if isinstance(doc, Mapping) and doc.get("schema") == "optnano.gains/1":
            return gains_controller(doc, smc_law=smc_law)
    raise InputError(f"controller for axis {axis}: expected a TuneResult, a gains document, "
                     "'open-loop', an MpcDesign or an object with reset() and step() (received "
                     f"{type(spec).__name__}).")


def _is_mpc_document(spec: Any) -> bool:
    if not isinstance(spec, (str, os.PathLike)) or str(spec) == OPEN_LOOP:
        return False
    try:
        from optnano.jsonable import read_json

        doc = read_json(spec, "a controller document")
    except InputError:
        return False
    return isinstance(doc, dict) and doc.get("schema") == "optnano.mpc/1"


def resolve_controllers(controller: Any, stage: Stage, smc_law: bool,
                        free_axes: Sequence[str]) -> list[AxisController] | StepController:
    """What ``controller`` may be in :func:`optnano.simulate.simulate` (a gains document or
    its path, ``{"x": ..., "y": ...}``, ``"open-loop"``, an MPC document, an object with
    ``reset()`` and ``step()``), as one controller per axis of ``stage`` or a step controller;
    the ``free_axes`` get a zero command."""
    if _is_mpc_document(controller):
        from optnano import mpc

        return mpc.load(controller)  # type: ignore[no-any-return]
    from optnano.mpc.design import MpcDesign

    if isinstance(controller, MpcDesign):
        from optnano.mpc.controller import MpcController

        return MpcController(controller)
    if isinstance(controller, StepController) and not isinstance(controller, (str, Mapping)):
        return controller
    axes = stage.axes
    if isinstance(controller, Mapping) and not ("schema" in controller):
        unknown = [a for a in controller if a not in axes]
        if unknown:
            raise InputError(f"controller for axis {unknown[0]!r}: the plant's axes are "
                             f"{', '.join(axes)}.")
        specs = {a: controller.get(a, "free") for a in axes}
    else:
        specs = {a: controller for a in axes}
    for a in free_axes:
        if a not in axes:
            raise InputError(f"free axis {a!r}: the plant's axes are {', '.join(axes)}.")
        specs[a] = "free"
    return [_one_controller(specs[a], a, stage, smc_law) for a in axes]

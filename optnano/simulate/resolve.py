"""What ``plant`` may be in :func:`optnano.simulate.simulate`: paths and objects, as a Stage."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from optnano.errors import InputError
from optnano.linsys.mimo import MimoSystem, load_mimo, mimo_from_plant
from optnano.simulate.filecache import by_file
from optnano.simulate.stage import Stage, stage_from_problem, stage_from_system

__all__ = ["resolve_stage", "is_problem_path"]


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
    return stage_from_system(load_mimo(path), name=Path(path).name)


def resolve_stage(plant: Any) -> Stage:
    """A Stage from a path (problem file or model document), a Problem, a MimoSystem or a Plant.

    A path's stage is kept while the file is unchanged (:mod:`optnano.simulate.filecache`), with
    what it derives (sampled plants, packed effects, stability checks).
    """
    if isinstance(plant, Stage):
        return plant
    if isinstance(plant, MimoSystem):
        return stage_from_system(plant)
    if isinstance(plant, (str, os.PathLike)):
        return by_file("stage", plant, lambda: _stage_of_path(plant))
    if hasattr(plant, "plant_spec") and callable(getattr(plant, "system", None)):
        return stage_from_problem(plant)
    if callable(getattr(plant, "state_space", None)):
        return stage_from_system(mimo_from_plant(plant))
    raise InputError("the plant must be a model document, a problem file, or a plant object "
                     f"(received {type(plant).__name__}).")

"""What each step of ``optnano run`` gives (:class:`StepResult`) and the whole run
(:class:`RunResult`, the ``summary.json`` document)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

__all__ = ["StepResult", "RunResult"]


@dataclass
class StepResult:
    """What one step gave: a summary (JSON-able), the files it wrote and its time."""

    name: str
    summary: dict[str, Any]
    files: list[str] = field(default_factory=list)
    time_s: float = 0.0
    #: plant models by name, for later steps (tune: the plants its margins name); not in the summary
    models: dict[str, Any] = field(default_factory=dict)
    #: (name, plant) pairs the step's figure shows (tune: the loop figure's); not in the summary
    loops: list[tuple[str, Any]] = field(default_factory=list)
    #: tune: the margins the tuner verified for its controller on ``models`` (LoopMargins),
    #: which export takes as its re-verification (the document is the tuner's, not edited)
    verified: list[Any] = field(default_factory=list)


@dataclass
class RunResult:
    """The whole run."""

    problem: str
    title: str
    out_dir: str
    steps: list[StepResult]
    removed: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return {"schema": "optnano.run/1", "problem": self.problem, "title": self.title,
                "out_dir": self.out_dir,
                "steps": {s.name: {**s.summary, "files": s.files, "time_s": s.time_s}
                          for s in self.steps},
                "files": sorted({f for s in self.steps for f in s.files}),
                "removed": list(self.removed)}

"""``TuneResult.info`` is a typed :class:`TuneInfo` (issue 17 item 1); ``to_dict()`` is the
plain dict it was before, key for key, and the gains document reads its fields."""

from __future__ import annotations

import json

import pytest

from optnano.plants import Modal, Mode
from optnano.tune import Constraints, TuneInfo, tune
from optnano.tune.beyond import BeyondResult

POS = Modal(modes=[Mode(150.0, 0.03, 890.0)], delay_s=1e-4)
NEG = Modal(modes=[Mode(150.0, 0.03, -890.0)], delay_s=1e-4)
#: the keys of the dict ``info`` was, in its order (``plant_sign`` only for a negative plant)
KEYS = ["time_s", "iterations", "solves", "starts", "backoff_rounds", "stages_s",
        "stages_cpu_s", "at_bounds", "noise", "beyond_band"]


@pytest.fixture(scope="module")
def tuned() -> dict:
    cons = Constraints(6.0, 45.0)
    return {"pos": tune([POS], "pid", cons, plant_names=["pos"]),
            "neg": tune([NEG], "pid", cons, plant_names=["neg"])}


def test_info_is_typed_and_its_dict_is_the_old_one(tuned: dict) -> None:
    pos, neg = tuned["pos"], tuned["neg"]
    assert isinstance(pos.info, TuneInfo) and isinstance(neg.info, TuneInfo)
    assert list(pos.info.to_dict()) == KEYS
    assert list(neg.info.to_dict()) == KEYS + ["plant_sign"]
    assert neg.info.plant_sign == -1 and pos.info.plant_sign == 1
    json.dumps(pos.info.to_dict())  # plain JSON types only
    info = pos.info
    assert info.starts >= 1 and info.solves >= 0 and info.iterations >= info.solves
    assert sum(info.stages_s.values()) <= info.time_s + 1e-6
    assert set(info.stages_cpu_s) == set(info.stages_s)
    assert all(isinstance(r, BeyondResult) for r in info.beyond_band)


def test_the_gains_document_reads_the_typed_fields(tuned: dict) -> None:
    res = tuned["pos"]
    doc = res.to_dict()
    solver = doc["solver"]
    assert (solver["starts"], solver["solves"], solver["iterations"], solver["backoff_rounds"]) \
        == (res.info.starts, res.info.solves, res.info.iterations, res.info.backoff_rounds)
    assert solver["at_bounds"] == res.info.at_bounds
    assert doc["objective"]["noise_rms_worst"] == pytest.approx(res.info.noise["rms_worst"],
                                                                rel=1e-15)
    assert tuned["neg"].to_dict()["plant_sign"] == -1 and "plant_sign" not in doc

"""Controller tuning under margin constraints, verification and discretisation.

``tune(plants, structure, constraints, ts_s, objective)`` returns a verified
:class:`TuneResult`; ``check(controller_or_gains_doc, plants)`` evaluates a given controller;
``save_gains``/``load_gains`` write and read the contract's gains document
(:mod:`optnano.gains`).  The linear-systems pieces (controllers, discretisation, sampled plants,
margins, verification) live in :mod:`optnano.linsys` and are re-exported here.
"""

from optnano.gains import load_gains, save_gains
from optnano.linsys.controller import Controller
from optnano.linsys.discretise import DiscreteController, DiscreteMethod, discretise
from optnano.linsys.loop import LoopSpec
from optnano.linsys.margins import LoopMargins
from optnano.linsys.sampled import sample_plant
from optnano.tune.check import check
from optnano.tune.info import TuneInfo
from optnano.tune.pareto import ParetoPoint, pareto
from optnano.tune.result import TuneResult
from optnano.tune.solver import SolverStatus
from optnano.tune.spec import Constraints, Objective
from optnano.tune.structures import SmcSpec, Structure, smc_plants
from optnano.tune.tuner import Tuner, tune

__all__ = [
    "tune", "check", "pareto", "ParetoPoint", "Tuner", "TuneResult", "TuneInfo", "Constraints", "Objective",
    "Structure", "SmcSpec", "smc_plants", "Controller", "DiscreteController", "DiscreteMethod",
    "discretise", "LoopSpec", "LoopMargins", "sample_plant", "SolverStatus", "save_gains",
    "load_gains",
]

# ``optnano.tune(plants, ...)`` calls the function
from optnano.callable_module import make_callable  # noqa: E402

make_callable(__name__, tune)

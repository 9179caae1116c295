"""``check``: the verified margins of a given controller (``optnano tune --check``).

:func:`check` verifies a controller on model plants; :func:`check_loop` is what the command
runs: a gains document on model plants and on measured data (:mod:`optnano.linsys.dataloop`),
with the document's own loop (``loop.compute_delay_samples``, ``loop.zoh``) unless overridden,
the document's own bounds (``constraints``) unless overridden, and the rule that held above
each model's fitted band (:mod:`optnano.tune.beyond`).  A failed check names the bound that
failed and by how much (:meth:`CheckResult.misses`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np

from optnano.errors import InputError
from optnano.gains import GainsDocument, gains_from_dict
from optnano.linsys.controller import Controller
from optnano.linsys.dataloop import data_margins
from optnano.linsys.discretise import DiscreteController, DiscreteMethod, discretise
from optnano.linsys.loop import LoopSpec
from optnano.linsys.margins import LoopMargins
from optnano.linsys.polecount import PolesAtZeroCheck, poles_at_zero_check
from optnano.linsys.verify import verify_controller
from optnano.plants.base import Plant
from optnano.tune.beyond import BeyondResult, beyond_band, margin_dicts, summary_status
from optnano.tune.plant_args import PlantArg

__all__ = ["check", "check_loop", "CheckSettings", "CheckResult", "Miss", "Bounds"]


def _resolve(controller: Any, ts_s: float | None,
             method: DiscreteMethod | str) -> tuple[Controller | None, DiscreteController | None,
                                                    GainsDocument | None]:
    """The continuous and discrete controllers to check (the document's sections as written;
    a continuous-only document discretised at ``ts_s`` by ``method``)."""
    ctrl: Controller | None
    dc: DiscreteController | None
    doc: GainsDocument | None
    if isinstance(controller, Controller):
        ctrl, dc, doc = controller, None, None
    else:
        if not isinstance(controller, (GainsDocument, Mapping)) and callable(
                getattr(controller, "to_dict", None)):
            controller = controller.to_dict()  # a TuneResult: its gains document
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
    return ctrl, dc, doc


def check(controller: Any, plants: Sequence[Plant],
          plant_names: Sequence[str] | None = None, ts_s: float | None = None,
          compute_delay_samples: float | None = None,
          method: DiscreteMethod | str = DiscreteMethod.TUSTIN) -> list[LoopMargins]:
    """Margins at every crossing, crossover, Ms and stability of a given controller.

    Parameters
    ----------
    controller : Controller, TuneResult, GainsDocument or gains document (mapping)
        What :func:`~optnano.tune.tune` returns is checked as its gains document.  A document with ``discrete`` is checked as the digital loop at its ``ts`` (the sections
        as written); with ``ts_s`` given and no sections, the continuous controller is first
        discretised by ``method`` (Tustin without prewarping).  Otherwise the analogue loop.
    plants, plant_names : sequences
        The plants and their names.
    ts_s : float, optional
        Sample time, s (must equal the document's ``discrete.ts`` when both are given).
    compute_delay_samples : float, optional
        Computation delay of the digital loop, samples; default the document's
        ``loop.compute_delay_samples`` (1 for a bare controller).
    method : DiscreteMethod or str
        Discretisation of a continuous-only controller when ``ts_s`` is given.
    """
    names = list(plant_names) if plant_names is not None else [f"plant{i + 1}" for i in range(len(plants))]
    if not plants:
        raise InputError("check needs at least one plant.")
    ctrl, dc, doc = _resolve(controller, ts_s, method)
    if compute_delay_samples is None:
        compute_delay_samples = doc.compute_delay_samples if doc is not None else 1.0
    loop = LoopSpec(dc.ts_s if dc is not None else None, compute_delay_samples)
    return verify_controller(ctrl, list(plants), names, loop, dc)


@dataclass(frozen=True)
class CheckSettings:
    """How ``tune --check`` connects the controller (None: the gains document's own setting).

    Attributes
    ----------
    ts_s : float or None
        Sample time, s (a continuous-only document is discretised at it).
    compute_delay_samples : float or None
        Computation delay, samples (default ``loop.compute_delay_samples``, else 1).
    zoh : bool or None
        Whether the digital controller's output is held (default ``loop.zoh``, else true).
    method : DiscreteMethod
        Discretisation of a continuous-only document.
    trust_model_beyond_band : bool
        Trust a model above its fitted band (else the loop there must be gain-stabilised or
        covered by data).
    """

    ts_s: float | None = None
    compute_delay_samples: float | None = None
    zoh: bool | None = None
    method: DiscreteMethod = DiscreteMethod.TUSTIN
    trust_model_beyond_band: bool = False


@dataclass(frozen=True)
class Bounds:
    """The bounds a check holds the loop to, and where each came from.

    Attributes
    ----------
    gm_db, pm_deg, ms_db : float or None
        Lower bounds on the gain margin (dB) and phase margin (deg), upper bound on Ms (dB).
    source : dict of str to str
        Per bound: ``"asked"`` (an option) or ``"gains document"`` (its ``constraints``).
    """

    gm_db: float | None = None
    pm_deg: float | None = None
    ms_db: float | None = None
    source: dict[str, str] = field(default_factory=dict)

    @classmethod
    def resolve(cls, doc: GainsDocument | None, gm_db: float | None, pm_deg: float | None,
                ms_db: float | None) -> "Bounds":
        """The asked bounds, each missing one taken from the document's ``constraints``."""
        cons = doc.constraints if doc is not None else {}
        vals: dict[str, float | None] = {}
        src: dict[str, str] = {}
        for key, asked in (("gm_db", gm_db), ("pm_deg", pm_deg), ("ms_db", ms_db)):
            v = asked if asked is not None else cons.get(key)
            if v is not None and np.isfinite(v):
                vals[key] = float(v)
                src[key] = "asked" if asked is not None else "gains document"
        return cls(vals.get("gm_db"), vals.get("pm_deg"), vals.get("ms_db"), src)

    def to_dict(self) -> dict[str, Any]:
        return {k: getattr(self, k) for k in ("gm_db", "pm_deg", "ms_db")
                if getattr(self, k) is not None} | {"from": dict(self.source)}


@dataclass(frozen=True)
class Miss:
    """One bound a checked loop misses.

    Attributes
    ----------
    plant : str
        Where.
    bound : str
        ``stability``, ``gm_db``, ``pm_deg``, ``ms_db`` or ``beyond_band``.
    required, reached : float
        The bound and the loop's worst value (nan for stability).
    by : float
        How much it is missed (dB or deg; nan for stability).
    text : str
        The miss in words.
    """

    plant: str
    bound: str
    required: float
    reached: float
    by: float
    text: str

    def to_dict(self) -> dict[str, Any]:
        def f(x: float) -> float | None:
            return float(x) if np.isfinite(x) else None

        return {"plant": self.plant, "bound": self.bound, "required": f(self.required),
                "reached": f(self.reached), "by": f(self.by), "text": self.text}


def _margin_misses(m: LoopMargins, b: Bounds) -> list[Miss]:
    """The bounds ``m`` misses, each with its worst crossing and shortfall."""
    if not m.stable:
        what = ("the closed loop's stability is not established on"
                if m.stability_method.startswith("not determined") else
                "the closed loop is unstable on")
        return [Miss(m.plant, "stability", np.nan, np.nan, np.nan,
                     f"{what} {m.plant} ({m.stability_method})")]
    out = [x for x in (
        _crossing_miss(m.plant, "gm_db", "GM", "dB", b.gm_db, m.gain_margins_db,
                       m.phase_crossings_hz),
        _crossing_miss(m.plant, "pm_deg", "PM", "deg", b.pm_deg, m.phase_margins_deg,
                       m.gain_crossings_hz)) if x is not None]
    if b.ms_db is not None and m.ms_db > b.ms_db + 1e-6:
        out.append(Miss(m.plant, "ms_db", b.ms_db, m.ms_db, m.ms_db - b.ms_db,
                        f"{m.plant} misses Ms <= {b.ms_db:g} dB by {m.ms_db - b.ms_db:.2f} dB "
                        f"(Ms {m.ms_db:.2f} dB at {m.ms_hz:.4g} Hz)"))
    return out


def _crossing_miss(plant: str, bound: str, label: str, unit: str, required: float | None,
                   margins: Sequence[float], crossings_hz: Sequence[float]) -> Miss | None:
    """The miss of a margin bound at its worst crossing (the smallest |margin|), or None when
    the bound is met, not set, or the loop has no such crossing."""
    if required is None or not margins:
        return None
    i = int(np.argmin(np.abs(margins)))
    got = abs(margins[i])
    if got >= required - 1e-6:
        return None
    return Miss(plant, bound, required, got, required - got,
                f"{plant} misses {label} >= {required:g} {unit} by {required - got:.2f} {unit} "
                f"({label} {got:.2f} {unit} at {crossings_hz[i]:.4g} Hz)")


@dataclass
class CheckResult:
    """What ``tune --check`` found.

    Attributes
    ----------
    margins : list of LoopMargins
        Per plant (a :class:`~optnano.linsys.dataloop.DataLoopMargins` for measured data).
    beyond : list of BeyondResult
        Per model with a fitted band: the rule that held above it.
    bounds : Bounds
        The bounds checked.
    loop : LoopSpec
        The loop checked (sample time, computation delay).
    zoh : bool
        Whether the digital controller's output was held.
    poles_at_zero : list of PolesAtZeroCheck
        Per measured plant: its declared poles at s = 0 against its model's and its data's
        low-frequency slope (:mod:`optnano.linsys.polecount`).
    """

    margins: list[LoopMargins]
    beyond: list[BeyondResult]
    bounds: Bounds
    loop: LoopSpec
    zoh: bool
    poles_at_zero: list[PolesAtZeroCheck] = field(default_factory=list)

    @property
    def warnings(self) -> list[str]:
        """Every disagreement found beside the margins, in words (the declared poles at s = 0
        against the model and the data)."""
        return [w for c in self.poles_at_zero for w in c.warnings]

    def misses(self) -> list[Miss]:
        """Every bound missed, per plant (only those missed), and the models whose loop above
        their fitted band is not established."""
        out = [x for m in self.margins for x in _margin_misses(m, self.bounds)]
        for r in self.beyond:
            if not r.ok:
                out.append(Miss(r.plant, "beyond_band", r.limit_db, r.peak_db, r.shortfall_db,
                                r.message()))
        return out

    def to_dict(self) -> dict[str, Any]:
        """The ``--json`` summary (without the gains file's name)."""
        margins = margin_dicts(self.margins, self.beyond)
        misses = self.misses()
        return {"margins": margins, "meets": not misses,
                "misses": [x.to_dict() for x in misses], "bounds": self.bounds.to_dict(),
                "beyond_band": summary_status(self.beyond),
                "loop": {"ts": self.loop.ts_s,
                         "compute_delay_samples": self.loop.compute_delay_samples,
                         "zoh": bool(self.zoh and self.loop.digital)},
                "poles_at_zero": [c.to_dict() for c in self.poles_at_zero],
                "warnings": self.warnings}


def _loop_of(doc: GainsDocument | None, dc: DiscreteController | None,
             s: CheckSettings) -> tuple[LoopSpec, bool]:
    """The loop: the settings' overrides, else the document's ``loop``, else the defaults."""
    raw = doc.raw.get("loop") if doc is not None else None
    raw = raw if isinstance(raw, Mapping) else {}
    d = s.compute_delay_samples
    if d is None:
        d = doc.compute_delay_samples if doc is not None else 1.0
    zoh = s.zoh
    if zoh is None:
        z = raw.get("zoh", True)
        if not isinstance(z, bool):
            src = doc.source if doc is not None and doc.source else "the gains document"
            raise InputError(f"{src}: field loop.zoh must be true or false (received {z!r}).")
        zoh = z
    return LoopSpec(dc.ts_s if dc is not None else None, d), bool(zoh)


def _held(p: PlantArg, loop: LoopSpec) -> Any:
    """A model identified from data measured through the loop, as the loop sees it."""
    from optnano.tune.measured import held_model_plant

    assert p.model is not None
    return held_model_plant(p.model, p.name, loop, p.band_hz)


def check_loop(controller: Controller | GainsDocument | Mapping[str, Any],
               plants: Sequence[PlantArg], settings: CheckSettings = CheckSettings(),
               gm_db: float | None = None, pm_deg: float | None = None,
               ms_db: float | None = None) -> CheckResult:
    """A controller checked on model plants and measured data.

    Parameters
    ----------
    controller : Controller, GainsDocument or mapping
        What is checked.
    plants : sequence of PlantArg
        Models (each with its fitted band, if recorded) and measured data.
    settings : CheckSettings
        Overrides of the document's loop.
    gm_db, pm_deg, ms_db : float, optional
        Bounds; each one not given is the document's ``constraints`` value.

    Returns
    -------
    CheckResult
    """
    if not plants:
        raise InputError("check needs at least one plant.")
    ctrl, dc, doc = _resolve(controller, settings.ts_s, settings.method)
    loop, zoh = _loop_of(doc, dc, settings)
    models = [p for p in plants if p.model is not None and not (p.held and loop.digital)]
    held = {id(p): _held(p, loop) for p in plants if p.model is not None and p.held and loop.digital}
    if models and loop.digital and not zoh:
        raise InputError("loop.zoh is false (the controller's output is not held), which a "
                         "model plant's exact sampled loop cannot represent; check it on data "
                         "measured through the loop (# sampled: true), or with the hold.")
    margins: list[LoopMargins] = []
    if models:
        margins_m = verify_controller(ctrl, [p.model for p in models if p.model is not None],
                                      [p.name for p in models], loop, dc)
    data = [p.data for p in plants if p.data is not None]
    it = iter(margins_m) if models else iter(())
    for p in plants:
        if p.data is not None:
            margins.append(data_margins(p.data, loop, ctrl, dc, zoh, model=p.stand_in))
        elif id(p) in held:
            margins.append(held[id(p)].margins(loop, ctrl, dc, p.name))
        else:
            margins.append(next(it))
    bounds = Bounds.resolve(doc, gm_db, pm_deg, ms_db)
    beyond = []
    for p in plants:
        if p.band_hz is not None and p.model is not None:
            beyond.append(beyond_band(p.model, p.name, p.band_hz, loop,
                                      bounds.gm_db if bounds.gm_db is not None else 0.0,
                                      ctrl, dc, data, settings.trust_model_beyond_band,
                                      held=id(p) in held))
    poles = [poles_at_zero_check(p.data, p.stand_in) for p in plants if p.data is not None]
    return CheckResult(margins, beyond, bounds, loop, zoh, poles)

"""What export can verify in a gains document before it writes a controller for a real target.

A gains document may have been edited by hand after the tuner wrote it.  The exported files
run its discrete sections, and document its margins; :func:`check_gains` re-verifies what the
document itself allows:

- the sections against the continuous controller: the continuous part re-discretised with the
  document's method, sample time and prewarp frequency must have the same frequency response
  as the sections, to :data:`SECTION_RTOL`, from 1e-3 of the Nyquist frequency up to it;
- the margins, when the plants they name are model documents that can be found (the name as a
  path, relative to the gains file or the working folder; ``plant.json[x]`` for one axis of a
  coupled document, as ``optnano tune --axis x`` records it): the tuner's verifier
  (:func:`optnano.linsys.verify.verify_controller`) is run again on them and the recorded values
  compared, to :data:`MARGIN_TOL_DB` / :data:`MARGIN_TOL_DEG`; a model identified through the
  loop (``fit.sampled: true``) is evaluated as ``tune --check`` does, with no hold and no delay
  added (:mod:`optnano.linsys.held_model`).

What cannot be verified is said so: the exported text then states that the margins are as
recorded and were not re-checked.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from optnano.errors import InputError
from optnano.gains import GainsDocument
from optnano.linsys.discretise import discretise
from optnano.linsys.held_model import held_model_margins, is_held_document
from optnano.linsys.loop import LoopSpec
from optnano.linsys.margins import LoopMargins
from optnano.linsys.verify import verify_controller

__all__ = ["SECTION_RTOL", "MARGIN_TOL_DB", "MARGIN_TOL_DEG", "ExportCheck", "check_gains"]

#: largest relative difference between the sections and the re-discretised continuous part
SECTION_RTOL = 1e-6
#: largest difference between recorded and re-verified margins
MARGIN_TOL_DB = 0.05
MARGIN_TOL_DEG = 0.05


@dataclass(frozen=True)
class ExportCheck:
    """The outcome of :func:`check_gains`.

    Attributes
    ----------
    sections : str
        One sentence on the sections against the continuous controller.
    sections_match : bool or None
        True if they match, False if not, None if there was nothing to compare with.
    margins : tuple of LoopMargins
        The re-verified margins, per plant found (empty if none could be re-verified).
    missing : tuple of str
        The recorded plants that could not be found as model documents.
    warnings : tuple of str
        What the user must know (sections that differ, recorded margins that do not hold).
    """

    sections: str
    sections_match: bool | None
    margins: tuple[LoopMargins, ...] = ()
    missing: tuple[str, ...] = ()
    warnings: tuple[str, ...] = field(default_factory=tuple)


def _sections_check(gains: GainsDocument) -> tuple[str, bool | None]:
    dc, ctrl = gains.discrete, gains.controller
    if dc is None:
        return "no discrete sections.", None
    if ctrl is None:
        return ("the sections could not be compared with a continuous controller (the document "
                "has none).", None)
    try:
        redo = discretise(ctrl, dc.ts_s, dc.method, dc.prewarp_rad_s)
    except InputError as exc:
        return f"the continuous controller could not be re-discretised ({exc}).", False
    nyq = math.pi / dc.ts_s
    w = np.geomspace(1e-3 * nyq, 0.999 * nyq, 400)
    h_sos, h_redo = dc.freqresp_w(w), redo.freqresp_w(w)
    scale = np.maximum(np.abs(h_redo), 1e-300)
    rel = np.abs(h_sos - h_redo) / scale
    worst = int(np.argmax(rel))
    if rel[worst] <= SECTION_RTOL:
        return (f"the sections equal the continuous controller discretised by {dc.method.value} "
                f"at {dc.ts_s:g} s (largest relative difference {rel[worst]:.1e}).", True)
    return (f"the sections DIFFER from the continuous controller discretised by "
            f"{dc.method.value} at {dc.ts_s:g} s (relative difference {rel[worst]:.3g} at "
            f"{w[worst] / (2 * math.pi):.4g} Hz): one of them was edited; the header runs the "
            "sections.", False)


def _split_axis(name: str) -> tuple[str, str | None]:
    """``plant.json[x]`` (one axis of a coupled document, as ``tune --axis`` names it) ->
    (``plant.json``, ``x``); any other name -> (name, None)."""
    m = re.fullmatch(r"(.+\.json)\[([A-Za-z0-9_]+)\]", name)
    return (m.group(1), m.group(2)) if m else (name, None)


def _load(name: str, gains: GainsDocument) -> tuple[Any, bool]:
    """The plant a margins entry names, found beside the gains document, and whether it was
    identified through the loop (``fit.sampled: true``:
    :mod:`optnano.linsys.held_model`); None when it cannot be found or is a coupled document
    without an axis (nothing SISO to re-verify)."""
    from optnano.jsonable import read_json
    from optnano.linsys.mimo import load_axis_plant

    file, axis = _split_axis(name)
    path = _find_plant(file, gains)
    if path is None:
        return None, False
    try:
        plant = load_axis_plant(path, axis)
        held = is_held_document(read_json(path, "a model document (model.json)"))
    except (InputError, OSError):
        return None, False
    return plant, held


def _verified(gains: GainsDocument, models: list[Any], names: list[str],
              held: list[bool]) -> list[LoopMargins]:
    """The tuner's verifier on ``models`` (by name), a held model evaluated as ``tune
    --check`` does: no hold and no delay added (:func:`held_model_margins`)."""
    loop = LoopSpec(gains.discrete.ts_s if gains.discrete is not None else None,
                    gains.compute_delay_samples)
    as_held = [h and loop.digital for h in held]
    plain = [i for i, h in enumerate(as_held) if not h]
    out: dict[int, LoopMargins] = {}
    if plain:
        got = verify_controller(gains.controller, [models[i] for i in plain],
                                [names[i] for i in plain], loop, discrete=gains.discrete)
        out.update(zip(plain, got))
    for i, h in enumerate(as_held):
        if h:
            out[i] = held_model_margins(models[i], names[i], loop, gains.controller,
                                        gains.discrete)
    return [out[i] for i in range(len(models))]


def _find_plant(name: str, gains: GainsDocument) -> Path | None:
    if not name.endswith(".json"):
        return None
    base = Path(gains.source).parent if gains.source else Path(".")
    for candidate in (Path(name), base / name, base / Path(name).name):
        if candidate.is_file():
            return candidate
    return None


def _compare(recorded: dict[str, float], m: LoopMargins) -> list[str]:
    out = []
    for key, tol, unit in (("gm_db", MARGIN_TOL_DB, "dB"), ("pm_deg", MARGIN_TOL_DEG, "deg")):
        if key not in recorded:
            continue
        rec, now = recorded[key], float(getattr(m, key))
        same = (math.isinf(rec) and math.isinf(now)) or abs(rec - now) <= tol
        if not same:
            out.append(f"{key} recorded {rec:.4g} {unit}, re-verified {now:.4g} {unit}")
    return out


def check_gains(gains: GainsDocument, plants: Mapping[str, Any] | None = None,
                verified: Sequence[LoopMargins] | None = None) -> ExportCheck:
    """Re-verify the sections and, where the plants can be found, the margins of ``gains``.

    ``plants`` (optional) maps the plant names the margins record to the plant models the gains
    were tuned on (what :func:`optnano.run.run_pipeline` passes); other names are looked
    up as model documents beside the gains document.  ``verified`` (optional): the margins of
    the document's controller on ``plants``, by plant name, as the tuner's verifier computed
    them in this process (``optnano run``: the document is the tuner's own, not a file that
    could have been edited); when it names every plant found, they are the re-verification
    (the same verifier on the same controller and plants) instead of running it again.
    """
    given = dict(plants or {})
    text, match = _sections_check(gains)
    warnings = [f"{gains.source or 'the gains document'}: {text}"] if match is False else []
    found, models, missing, held = [], [], [], []
    for mg in gains.margins:
        plant, is_held = given.get(mg.plant), False
        if plant is None:
            plant, is_held = _load(mg.plant, gains)
        if plant is None:
            missing.append(mg.plant)
            continue
        found.append(mg)
        models.append(plant)
        held.append(is_held)
    margins: list[LoopMargins] = []
    known = {m.plant: m for m in verified or ()}
    if models and all(mg.plant in known for mg in found):
        margins = [known[mg.plant] for mg in found]
    elif models:
        margins = _verified(gains, models, [m.plant for m in found], held)
    if models:
        for mg, m in zip(found, margins):
            diffs = _compare(mg.values, m)
            if mg.stable is not None and mg.stable != m.stable:
                diffs.append(f"recorded {'stable' if mg.stable else 'unstable'}, re-verified "
                             f"{'stable' if m.stable else 'UNSTABLE'}")
            if diffs:
                warnings.append(f"{gains.source or 'the gains document'}: the recorded margins on "
                                f"{mg.plant} do not hold for its controller: {'; '.join(diffs)}.")
    return ExportCheck(text, match, tuple(margins), tuple(missing), tuple(warnings))

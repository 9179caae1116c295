"""A problem file's ``plant`` section built into plants: the m-b-k axes, the coupled 2-DOF
stage, the XY seed's lumped mechanism, a transfer function.  The section has been checked by
its schema (:data:`optnano.problem_sections.PLANT_SECTIONS`); what is checked here is what
only building the plant can tell (a resonance that gives no m, b, k ...), named by field."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from optnano.errors import ModelError
from optnano.plants.base import Plant
from optnano.problem_sections import PlantType

__all__ = ["build_system", "xy_params", "field_where", "is_number"]


def field_where(path: str, field_name: str) -> str:
    return f"{path}: field {field_name}"


def is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _num(spec: Mapping[str, Any], key: str, where: str, path: str, default: Any = None) -> float:
    v = spec.get(key, default)
    if v is None:
        raise ModelError(f"{field_where(path, f'{where}.{key}')} is missing.")
    if not is_number(v) or not math.isfinite(v):
        raise ModelError(f"{field_where(path, f'{where}.{key}')} must be a number (received {v!r}).")
    return float(v)


def _opt_num(spec: Mapping[str, Any], key: str, path: str) -> float | None:
    """``plant.KEY`` as a number, or None when the file does not give it."""
    return None if spec.get(key) is None else _num(spec, key, "plant", path)


def _mbk(spec: Any, where: str, path: str) -> Any:
    from optnano.plants.mbk import MBK, mbk_from_resonance

    if not isinstance(spec, dict):
        raise ModelError(f"{field_where(path, where)} must be a mapping.")
    if "first_resonance_hz" in spec:
        args = [_num(spec, k, where, path)
                for k in ("first_resonance_hz", "damping_ratio", "static_gain_m_per_v")]
        build, names = (lambda: mbk_from_resonance(*args)), "first_resonance_hz, damping_ratio, ..."
    else:
        m, b, k = (_num(spec, n, where, path) for n in ("m", "b", "k"))
        build, names = (lambda: MBK(m=m, b=b, k=k)), "m, b, k"
    try:
        return build()
    except ModelError as exc:
        raise ModelError(f"{field_where(path, where)} ({names}): {exc}") from None


def xy_params(spec: Mapping[str, Any], path: str) -> Any:
    """The XYSeedParameters of an xy-lumped ``plant`` section (the seed's where not given)."""
    from dataclasses import replace

    from optnano.plants.flexure import SEED_XY_DPFM, Material
    from optnano.plants.lumped import XYSeedParameters

    d = XYSeedParameters()
    w = "plant"
    mat = Material(SEED_XY_DPFM.beam.material.name,
                   _num(spec, "youngs_modulus_pa", w, path, d.dpfm.beam.material.youngs_modulus_pa),
                   SEED_XY_DPFM.beam.material.density_kg_m3)
    dpfm = SEED_XY_DPFM.with_beam(
        length_m=_num(spec, "beam_length_m", w, path, d.dpfm.beam.length_m),
        thickness_m=_num(spec, "beam_thickness_m", w, path, d.dpfm.beam.thickness_m),
        height_m=_num(spec, "beam_height_m", w, path, d.dpfm.beam.height_m), material=mat)
    params = replace(d, dpfm=dpfm, **{k: _num(spec, k, w, path, getattr(d, k)) for k in (
        "mass_stage_kg", "mass_voice_coil_kg", "mass_motion_stage_kg",
        "actuator_constant_n_per_a", "zeta_rigid", "zeta_flex")},
        include_axial_load=bool(spec.get("include_axial_load", True)))
    return params


def _xy_plants(spec: Mapping[str, Any], path: str) -> list[Plant]:
    from optnano.plants.lumped import xy_seed_mechanism, xy_seed_plant

    params = xy_params(spec, path)
    ys = spec.get("y_ms_m", [0.0])
    ys = ys if isinstance(ys, list) else [ys]
    if not ys or not all(is_number(y) for y in ys):
        raise ModelError(f"{field_where(path, 'plant.y_ms_m')} must be a number or a non-empty list "
                         f"of numbers, m (received {spec.get('y_ms_m')!r}).")
    kind = spec.get("input", "current")
    builders = {"current": xy_seed_plant, "force": xy_seed_mechanism}
    if kind not in builders:
        raise ModelError(f"{field_where(path, 'plant.input')} is {kind!r}; expected current or force.")
    return [builders[kind](float(y), params) for y in ys]


def build_system(spec: Mapping[str, Any], path: str) -> tuple[Plant, list[Plant]]:
    from optnano.plants.coupled import Coupled2DOF
    from optnano.plants.transfer import TransferFunction

    ptype = PlantType(spec["type"])
    try:
        if ptype is PlantType.COUPLED2DOF:
            sysm = Coupled2DOF(x=_mbk(spec.get("x"), "plant.x", path),
                               y=_mbk(spec.get("y"), "plant.y", path),
                               c_xy=_num(spec, "c_xy", "plant", path, 0.0),
                               c_yx=_num(spec, "c_yx", "plant", path, 0.0),
                               comp_c_xy=_opt_num(spec, "compensation_c_xy", path),
                               comp_c_yx=_opt_num(spec, "compensation_c_yx", path))
            primary = spec.get("primary_axis", "x")
            if primary not in ("x", "y"):
                raise ModelError(f"{field_where(path, 'plant.primary_axis')} must be x or y.")
            order = [primary, "y" if primary == "x" else "x"]
            return sysm, [sysm.axis(a) for a in order]
        if ptype is PlantType.XY_LUMPED:
            plants = _xy_plants(spec, path)
            return plants[0], plants
        if ptype is PlantType.MBK:
            plant = _mbk(spec, "plant", path)
        else:
            num, den = spec.get("num"), spec.get("den")
            if not (isinstance(num, list) and isinstance(den, list)):
                raise ModelError(f"{field_where(path, 'plant.num/den')} must be lists of numbers.")
            plant = TransferFunction(num=num, den=den)
        plant.delay_s = _num(spec, "delay_s", "plant", path, 0.0)
        return plant, [plant]
    except ModelError as exc:
        msg = str(exc)
        raise ModelError(msg if msg.startswith(path) else f"{path}: plant: {msg}") from None


def keep_built(problem: Any, built: tuple[Plant, list[Plant]]) -> None:
    """Keep what :func:`build_system` gave for ``problem.plant_spec`` (a sweep's point builds
    it to check it): the problem's first ``system()`` and first ``plants()`` return it, later
    calls build afresh (a caller may change the plants it is given)."""
    problem.__dict__["_built"] = (problem.plant_spec, built, {"system", "plants"})


def built_for(problem: Any, use: str) -> tuple[Plant, list[Plant]]:
    """``build_system(problem.plant_spec, problem.path)``, or what :func:`keep_built` kept for
    this ``use`` (``system`` or ``plants``), once."""
    kept = problem.__dict__.get("_built")
    if kept is not None and kept[0] is problem.plant_spec and use in kept[2]:
        kept[2].discard(use)
        return kept[1]  # type: ignore[no-any-return]
    return build_system(problem.plant_spec, problem.path)

"""Physical plausibility of a simulation: the references against the stage before the loop runs,
and what went wrong in it (saturation, leaving the workspace, an MPC's held steps) in words.

Before the loop (:func:`check_references`): every reference position inside the stage's declared
workspace (``stage.workspace``), and the static command that holds it inside what the D/A and
the amplifier pass.  A 1 m circle on an 84 um piezo stage is refused there, naming the
trajectory's extent and the limit, instead of being simulated into 6001 saturated samples.

After the loop (:func:`loop_warnings`): one sentence per thing the user must know, in the
summary's ``warnings`` (``optnano.sim/1``), which ``optnano simulate`` and ``optnano run`` also
print on stderr.
"""

from __future__ import annotations

from typing import Any, Mapping, Sequence

import numpy as np

from optnano.errors import InputError

__all__ = ["dc_inverse", "check_references", "outside_workspace", "loop_warnings"]


def dc_inverse(stage: Any) -> np.ndarray | None:
    """The inverse of the stage's static gain (None for a plant without one), kept in its memo."""
    if "dc_inverse" not in stage.memo:
        try:
            inv = np.linalg.inv(stage.system.dc_gain())
            stage.memo["dc_inverse"] = inv if np.all(np.isfinite(inv)) else None
        except np.linalg.LinAlgError:
            stage.memo["dc_inverse"] = None
    return stage.memo["dc_inverse"]  # type: ignore[no-any-return]


def _span(v: np.ndarray) -> tuple[float, float]:
    return float(np.min(v)), float(np.max(v))


def check_references(stage: Any, pos: np.ndarray, source: str) -> None:
    """Refuse references the stage cannot follow even at rest.

    Parameters
    ----------
    stage : Stage
        The stage (its ``settings.workspace`` and actuator range; its static gain).
    pos : numpy.ndarray
        (n, n_axes) absolute reference positions, m, one column per axis of the stage.
    source : str
        The trajectory, for messages.

    Raises
    ------
    InputError
        A position outside the workspace, or one whose static command lies outside the
        actuator's range; the message names the trajectory's extent and the limit.
    """
    st = stage.settings
    for j, a in enumerate(stage.axes):
        if a not in st.workspace:
            continue
        lo, hi = st.workspace[a]
        pmin, pmax = _span(pos[:, j])
        tol = 1e-9 * (hi - lo)
        if pmin < lo - tol or pmax > hi + tol:
            raise InputError(f"{source}: axis {a} spans {pmin:.4g} .. {pmax:.4g} m, outside the "
                             f"stage's workspace {lo:.4g} .. {hi:.4g} m (stage.workspace.{a}_m); "
                             "scale the trajectory into the workspace.")
    _check_static_commands(stage, pos, source)


def _check_static_commands(stage: Any, pos: np.ndarray, source: str) -> None:
    """The command that holds each reference point at rest, against the actuator's range."""
    st = stage.settings
    lo, hi = st.actuator_range()
    inv = dc_inverse(stage)
    if inv is None or not (np.isfinite(lo) or np.isfinite(hi)):
        return
    U = pos @ inv.T + st.operating_point  # one row per sample, one column per input
    tol = 1e-9 * max(hi - lo, 1.0) if np.isfinite(hi - lo) else 0.0
    for i, a in enumerate(stage.axes):
        umin, umax = _span(U[:, i])
        if umin >= lo - tol and umax <= hi + tol:
            continue
        k = int(np.argmax(U[:, i])) if umax > hi + tol else int(np.argmin(U[:, i]))
        unit = stage.system.units.get("input", "V") if isinstance(stage.system.units, Mapping) else "V"
        pmin, pmax = _span(pos[:, i])
        amp = st.amplifier
        raise InputError(
            f"{source}: holding axis {a} at {pos[k, i]:.4g} m needs {U[k, i]:.4g} {unit} at the "
            f"D/A (the operating point {st.operating_point:g} {unit} included), outside the "
            f"{lo:g} .. {hi:g} {unit} the actuator passes (D/A {st.dac.range[0]:g} .. "
            f"{st.dac.range[1]:g}, amplifier {amp.range[0]:g} .. {amp.range[1]:g} at gain "
            f"{amp.gain:g}); the trajectory's {a} spans {pmin:.4g} .. {pmax:.4g} m.")


def outside_workspace(stage: Any, axis: str, y: np.ndarray) -> int | None:
    """Samples of the true position ``y`` (m) of ``axis`` outside the stage's workspace (None
    when it declares none for that axis)."""
    ws = stage.settings.workspace.get(axis)
    if ws is None:
        return None
    return int(np.count_nonzero((y < ws[0]) | (y > ws[1])))


def loop_warnings(metrics: Mapping[str, Any], workspace: Mapping[str, Sequence[float]],
                  spans: Mapping[str, float] | None = None) -> list[str]:
    """What a simulation's summary must say in words: saturated samples, samples outside the
    workspace, an MPC's held or inexact steps, and a steady error larger than the reference's
    whole span (``spans``: per axis, m), where the loop does not settle (empty: nothing to
    say)."""
    out = []
    n = int(metrics.get("samples", 0)) or 1
    for a, m in (metrics.get("axes") or {}).items():
        span = float((spans or {}).get(a, 0.0))
        steady = float(m.get("steady_error_m", 0.0))
        if span > 0 and steady > span:
            out.append(f"axis {a}: the steady error is {steady:.4g} m, {steady / span:.3g} times "
                       f"the reference's whole span ({span:.4g} m): the loop does not settle "
                       "(an oscillation, a limit cycle under an input or slew bound, or too "
                       "little gain).")
        sat = int(m.get("saturated_samples", 0))
        if sat:
            out.append(f"axis {a}: the actuator saturated on {sat} of {n} samples "
                       f"({100.0 * sat / n:.3g} %): the D/A or the amplifier clipped the command, "
                       "so there the loop did not run as designed.")
        off = m.get("outside_workspace_samples")
        if off:
            lo, hi = workspace[a]
            out.append(f"axis {a}: the stage left its workspace {lo:.4g} .. {hi:.4g} m on {off} "
                       f"of {n} samples.")
    qp = metrics.get("qp") or {}
    held, inexact = int(qp.get("held", 0)), int(qp.get("inexact", 0))
    if held or inexact:
        out.append(f"the MPC's QP: {held} of {qp.get('steps', n)} steps held the last command "
                   f"(infeasible or failed), {inexact} stopped inexact.")
    return out

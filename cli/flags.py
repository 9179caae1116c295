"""The library's parameter names as the command's flags, in error messages.

The library writes a parameter in its messages as ```name``` (``"`gm_db` must be a gain margin >
0 dB"``), the name a Python caller passes.  The command shows its own flag instead
(``"--gm must be ..."``): :func:`to_flags` replaces each ```name``` by the flag of the command
that raised it, and drops the backticks of a name the command has no flag for.
"""

from __future__ import annotations

import re

__all__ = ["FLAGS", "COMMAND_FLAGS", "to_flags"]

#: parameter -> flag, for every command that has the option
FLAGS: dict[str, str] = {
    "ts_s": "--ts", "compute_delay_samples": "--compute-delay", "fmin_hz": "--fmin",
    "fmax_hz": "--fmax", "out_dir": "--out", "name": "--name", "format": "--format",
    "gm_db": "--gm", "pm_deg": "--pm", "ms_db": "--ms", "bandwidth_hz": "--bandwidth",
    "objective": "--objective", "structure": "--structure", "n_notches": "--notches",
    "n_points": "--pareto-points", "plants": "--plant", "points": "--points", "noise": "--noise",
    "coherence": "--coherence", "outliers": "--outliers", "averages": "--averages",
    "model": "--model", "axis": "--axis", "fs_hz": "--fs", "period": "--period",
    "transient_periods": "--transient-periods", "leftover": "--leftover", "lines_from": "--excitation",
    "min_integral_corner": "--integral-corner", "max_lf_sensitivity_db": "--lf-sensitivity",
    "max_command_noise": "--max-command-noise",
    "scheduler": "--scheduler", "samples_per_period": "--samples-per-period", "df_hz": "--df",
}

#: command -> the parameters whose flag differs there (or that only it has)
COMMAND_FLAGS: dict[str, dict[str, str]] = {
    "tune": {"method": "--discretise"},
    "identify": {"method": "--method"},
    "frf": {"method": "--method"},
    "sweep": {"out": "--out"},
}

_PARAMETER = re.compile(r"`([A-Za-z_][A-Za-z0-9_]*)`")


def to_flags(command: str | None, message: str) -> str:
    """``message`` with each ```parameter``` written as ``command``'s flag for it.

    >>> to_flags("tune", "`gm_db` must be a gain margin > 0 dB (received -1.0).")
    '--gm must be a gain margin > 0 dB (received -1.0).'
    >>> to_flags("tune", "unknown `method` 'bilinear'; expected one of tustin, zoh, matched.")
    "unknown --discretise 'bilinear'; expected one of tustin, zoh, matched."
    >>> to_flags("run", "`horizon` must be 1..500 samples")
    'horizon must be 1..500 samples'
    """
    own = COMMAND_FLAGS.get(command or "", {})

    def flag(match: re.Match[str]) -> str:
        name = match.group(1)
        return own.get(name) or FLAGS.get(name) or name

    return _PARAMETER.sub(flag, message)

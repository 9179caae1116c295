"""Simulation documents for report tests, written to the contract's column spec.

``add_simulations(folder)`` writes, for every trajectory CSV of a run folder, ``sim_*.csv``
files (``t``, then per axis ``r_, y_, u_, e_``) for an open loop, the tuned structure and an
MPC, and adds ``steps.simulate.runs`` to ``summary.json`` with metrics computed from those
columns.  The responses are made up (first-order lags of different bandwidths, a gain error
for the open loop): the report must show whatever the folder holds, so only the format matters.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np


def _lag(r: np.ndarray, ts: float, f_hz: float) -> np.ndarray:
    a = np.exp(-2 * np.pi * f_hz * ts)
    y = np.empty_like(r)
    acc = r[0]
    for k, v in enumerate(r):
        acc = a * acc + (1 - a) * v
        y[k] = acc
    return y


def _metrics(cols: dict[str, np.ndarray], axes: list[str]) -> dict[str, Any]:
    out: dict[str, Any] = {"schema": "optnano.sim/1", "axes": {}, "samples": int(cols["t"].size),
                           "time_s": 0.01,
                           "controller_time_us": {"median": 1.0, "p99": 2.0, "max": 3.0}}
    for a in axes:
        e = cols[f"e_{a}"]
        out["axes"][a] = {"rms_error_m": float(np.sqrt(np.mean(e ** 2))),
                          "max_error_m": float(np.max(np.abs(e))),
                          "steady_error_m": float(np.abs(e[-1])),
                          "max_abs_command": float(np.max(np.abs(cols[f"u_{a}"]))),
                          "saturated_samples": 0}
    if len(axes) == 2:
        d = np.hypot(cols["e_x"], cols["e_y"])
        out["contour"] = {"max_error_m": float(np.max(d)), "rms_error_m": float(np.sqrt(np.mean(d ** 2)))}
    return out


def add_simulations(folder: Path, controllers: tuple[str, ...] | None = None) -> list[dict[str, Any]]:
    """Write made-up simulations of every trajectory of ``folder`` and list them in its summary."""
    summary = json.loads((folder / "summary.json").read_text())
    structure = summary["steps"]["tune"]["structure"]
    ctrls = controllers or ("open-loop", structure, "mpc")
    bw = {"open-loop": None, structure: 150.0, "mpc": 400.0}
    runs = []
    for traj in sorted(folder.glob("trajectory_*.csv")):
        data = np.loadtxt(traj, delimiter=",", comments="#", skiprows=1)
        names = traj.read_text().splitlines()
        header = next(h for h in names if not h.startswith("#")).split(",")
        cols = {n: data[:, i] for i, n in enumerate(header)}
        t = cols["t"]
        ts = float(t[1] - t[0])
        axes = [a for a in ("x", "y") if a in cols]
        for ctrl in ctrls:
            out = {"t": t}
            for a in axes:
                r = cols[a]
                y = 0.97 * r if bw.get(ctrl) is None else _lag(r, ts, bw[ctrl])
                out.update({f"r_{a}": r, f"y_{a}": y, f"u_{a}": y / 8.5e-6, f"e_{a}": r - y})
            name = f"sim_{traj.stem.replace('trajectory_', '')}_{ctrl}.csv"
            keys = list(out)
            np.savetxt(folder / name, np.column_stack([out[k] for k in keys]), delimiter=",",
                       header=",".join(keys), comments="", fmt="%.17g")
            runs.append({"trajectory": traj.name, "controller": ctrl, "file": name,
                         "metrics": _metrics(out, axes)})
    summary["steps"]["simulate"] = {"runs": runs, "files": [r["file"] for r in runs]}
    (folder / "summary.json").write_text(json.dumps(summary, indent=2))
    return runs

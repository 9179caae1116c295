"""The default ``optnano tune`` on every plant: would an engineer put the design on the stage?

For each stage (the seeds' plants of ``problems/*.yaml`` and the models identified from the
measured sets of ``problems/measured/*.yaml``) this runs the command line as a new user would,
``optnano tune --plant model.json --ts TS -o gains.json`` (the loop's rate is the stage's; no
other option), and reads the written controller back: the crossover and margins of the gains
document, the integral corner f_i = K_i / |C(j 2 pi f_c)| (K_i = lim w |C(e^{j w Ts})|, read
from the written sections at 1e-5 f_c), |S| at f_c / 20 and at 1 Hz, the RMS command from the
stage's sensor (declared in the problem, or read from the measured data: the encoder's step,
the period-to-period spread) against the actuator's range, and every parameter on a bound
with whether a reason was printed.

    python bench/default_tune.py [--case NAME] [--before] [--as-run] [--opts "..."]

prints one row per plant (CPU seconds of the tune beside it; the load average at the end).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy import signal

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from optnano.linsys.loop import LoopSpec, plant_loop_response  # noqa: E402
from optnano.plants import plant_from_dict  # noqa: E402
from optnano.problem import load_problem  # noqa: E402
from optnano.run.sensor import stage_sensor  # noqa: E402

CASES = ["xy_stage", "piezo_2dof", "measured/motor_bench", "measured/fsm", "measured/lsb250"]


def model_of(name: str, folder: Path) -> tuple[Path, float]:
    """(model document path, sample time s) of a case: the seed's plant, or the model the
    problem's own measure and identify steps give from the measured data."""
    from optnano.run.steps import identify_step, measure_step

    problem = load_problem(str(ROOT / "problems" / f"{name}.yaml"))
    ts = float((problem.tune or {})["ts_s"])
    path = folder / f"{Path(name).name}.json"
    if problem.measured:
        frf, _ = measure_step(problem, folder)
        res, _ = identify_step(problem, frf, folder)
        (folder / "model.json").rename(path)
    else:
        path.write_text(json.dumps(problem.plants()[0].to_dict()))
    return path, ts


def figures(gains: dict, model: dict, ts: float) -> dict[str, float]:
    """The written controller's crossover, integral corner (K_i over the lowest |C| from
    f_c / 1000 to f_c), |S| (dB) at f_c / 20 and 1 Hz."""
    sos = np.asarray(gains["discrete"]["sos"], float)
    plant = plant_from_dict(model)
    loop = LoopSpec(ts, float(gains.get("loop", {}).get("compute_delay_samples", 1.0)))
    fc = min(float(m["crossover_hz"]) for m in gains["margins"])

    def C(f: np.ndarray) -> np.ndarray:
        return signal.sosfreqz(sos, worN=2 * np.pi * np.asarray(f) * ts)[1]

    def S(f: float) -> float:
        L = C(np.array([f]))[0] * plant_loop_response(plant, np.array([2 * np.pi * f]), loop)[0]
        return float(20 * np.log10(abs(1.0 / (1.0 + L))))

    f_lo = 1e-5 * fc
    ki = 2 * np.pi * f_lo * abs(C(np.array([f_lo]))[0])
    fi = ki / np.min(np.abs(C(np.geomspace(1e-3 * fc, fc, 2000)))) / (2 * np.pi)
    return {"fc": fc, "fi_ratio": fi / fc, "s_fc20": S(fc / 20), "s_1hz": S(1.0)}


def noise_per_unit(gains: dict, model: dict, ts: float) -> float:
    """RMS command per unit RMS of white sensor noise: sqrt(mean |C S|^2) over 0 .. Nyquist."""
    sos = np.asarray(gains["discrete"]["sos"], float)
    loop = LoopSpec(ts, float(gains.get("loop", {}).get("compute_delay_samples", 1.0)))
    w = (np.arange(8192) + 0.5) * (np.pi / ts / 8192)
    C = signal.sosfreqz(sos, worN=w * ts)[1]
    P = plant_loop_response(plant_from_dict(model), w, loop)
    return float(np.sqrt(np.mean(np.abs(C / (1.0 + C * P)) ** 2)))


def as_run(problem: object) -> list[str]:
    """The problem's own structure, objective and margins (what ``optnano run`` tunes)."""
    sec = problem.section("tune")  # type: ignore[attr-defined]
    out = ["--structure", sec.structure, "--objective", sec.objective, "--gm", repr(sec.gm_db),
           "--pm", repr(sec.pm_deg)]
    return out + (["--ms", repr(sec.ms_db)] if sec.ms_db is not None else [])


def run_case(name: str, folder: Path, opts: list[str], before: bool, run: bool) -> dict:
    model_path, ts = model_of(name, folder)
    problem = load_problem(str(ROOT / "problems" / f"{name}.yaml"))
    opts = opts + (as_run(problem) if run else [])
    sensor = stage_sensor(problem)
    out = folder / f"{Path(name).name}_gains.json"
    cmd = [sys.executable, "-m", "optnano_cli.main", "tune", "--plant", str(model_path),
           "--ts", repr(ts), "-o", str(out), *opts]
    if before:  # the code before the engineer's bounds: none of them
        cmd += ["--integral-corner", "off", "--lf-sensitivity", "off"]
    elif sensor.noise_rms and sensor.command_range:  # the stage's sensor and actuator
        cmd += ["--sensor-noise", repr(sensor.noise_rms), "--actuator-range",
                repr(sensor.command_range)]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True,
                          env={**os.environ, "OPTNANO_WORKERS": "0"})
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        return {"name": name, "error": proc.stderr.strip()[-400:]}
    gains = json.loads(out.read_text())
    model = json.loads(model_path.read_text())
    fig = figures(gains, model, ts)
    per_unit = gains["objective"].get("design", {}).get("command_noise_per_unit")
    if per_unit is None:  # no design bound: the same figure from the written sections
        per_unit = noise_per_unit(gains, model, ts)
    noise = per_unit * sensor.noise_rms if (per_unit is not None and sensor.noise_rms) else None
    bounds = [b["parameter"] for b in gains["solver"].get("at_bounds", [])]
    said = [b for b in bounds if b in proc.stderr]
    worst = {k: (min if k != "ms_db" else max)(float(m[k]) for m in gains["margins"])
             for k in ("gm_db", "pm_deg", "ms_db")}
    return {"name": name, "structure": gains["structure"], **fig, **worst, "noise": noise,
            "range": sensor.command_range, "bounds": bounds, "said": said, "wall_s": wall,
            "sensor": f"{sensor.noise_rms} rms, range {sensor.command_range} ({sensor.source})"}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--case", action="append", default=None, help="one of " + ", ".join(CASES))
    ap.add_argument("--opts", default="", help="extra options of optnano tune (quoted)")
    ap.add_argument("--before", action="store_true",
                    help="as before the engineer's default bounds (all of them off)")
    ap.add_argument("--as-run", action="store_true",
                    help="the problem's own structure, objective and margins (optnano run's "
                    "tune, here on the model alone)")
    ap.add_argument("--keep", default=None, metavar="DIR", help="keep the models and gains here")
    args = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(args.keep or tmp)
        folder.mkdir(parents=True, exist_ok=True)
        for name in args.case or CASES:
            rows.append(run_case(name, folder, args.opts.split(), args.before, args.as_run))
    head = (f"{'stage':>12} {'structure':>10} {'fc Hz':>8} {'GM dB':>6} {'PM deg':>6} {'Ms dB':>6} "
            f"{'fi/fc':>7} {'S@fc/20':>8} {'S@1Hz':>7} {'noise rms':>10} {'% range':>8}  bounds")
    print(head)
    for r in rows:
        if "error" in r:
            print(f"{Path(r['name']).name:>12} refused: {r['error']}")
            continue
        noise = f"{r['noise']:.3g}" if r["noise"] is not None else "-"
        share = (f"{100 * r['noise'] / r['range']:.3g}" if r["noise"] is not None and r["range"]
                 else "-")
        bounds = ", ".join(f"{b} ({'said' if b in r['said'] else 'SILENT'})" for b in r["bounds"])
        print(f"{Path(r['name']).name:>12} {r['structure']:>10} {r['fc']:8.2f} {r['gm_db']:6.2f} "
              f"{r['pm_deg']:6.2f} {r['ms_db']:6.2f} {r['fi_ratio']:7.4f} {r['s_fc20']:8.2f} "
              f"{r['s_1hz']:7.2f} {noise:>10} {share:>8}  {bounds or 'none'}")
    for r in rows:
        if "sensor" in r:
            print(f"  {Path(r['name']).name}: sensor {r['sensor']}")
    print(f"  load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")


if __name__ == "__main__":
    main()

"""The crossover-noise front of a composition, each point checked independently, and its figure.

    python bench/front.py [--stage xy_stage|piezo_2dof] [--structure S] [--points N]
                          [--csv front.csv] [--png docs/figures/front.png]

runs ``optnano tune --pareto`` on the seed's model (its stage's sensor noise, the default
bounds), then re-evaluates every point's written controller with ``tests/independent_model_loop``
(python-control's exact ZOH of the model, scipy's ``sosfreqz`` of the sections: no optnano
code): crossover, GM, PM, Ms, the command noise, stability.  Prints one row per point and
draws crossover against command noise (optnano's points and the independent ones).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

import independent_model_loop as iml  # noqa: E402
from optnano.problem import load_problem  # noqa: E402
from optnano.run.sensor import stage_sensor  # noqa: E402
from optnano.tune import Constraints, tune  # noqa: E402
from optnano.tune.design import DesignBounds, with_engineer_defaults, ENGINEER_DEFAULTS  # noqa: E402
from optnano.tune.front import front_csv, front_gaps, gaps_text, noise_front  # noqa: E402

TS = {"xy_stage": 2e-4, "piezo_2dof": 1e-4}


def crossover_hz(loop: iml.ModelLoop, sos: np.ndarray) -> float:
    """The lowest gain crossing, read between the dense grid's points."""
    from scipy import signal

    _, C = signal.sosfreqz(sos, worN=loop.w * loop.ts)
    a = np.log(np.abs(C * loop.P))
    i = int(np.argmax(a < 0))
    return float(np.exp(np.interp(0.0, [a[i], a[i - 1]], np.log(loop.w[[i, i - 1]]))) / (2 * np.pi))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--stage", default="xy_stage", choices=sorted(TS))
    ap.add_argument("--structure", default="integrator+lead+lowpass")
    ap.add_argument("--points", type=int, default=6)
    ap.add_argument("--csv", default=None)
    ap.add_argument("--png", default=None)
    args = ap.parse_args()
    problem = load_problem(args.stage)
    sensor = stage_sensor(problem)
    plant = problem.plants()[0]
    ts = TS[args.stage]
    d = ENGINEER_DEFAULTS
    design = with_engineer_defaults(
        DesignBounds(sensor_noise=sensor.noise_rms, min_integral_corner=d.integral_corner,
                     max_lf_sensitivity_db=d.lf_sensitivity_db), None, integral=False)

    def solve(b: DesignBounds):  # type: ignore[no-untyped-def]
        return tune([plant], args.structure, Constraints(6.0, 45.0), ts_s=ts, design=b)

    points = noise_front(solve, design, n_points=args.points)
    if args.csv:
        Path(args.csv).write_text(front_csv(points))
    loop = iml.ModelLoop(plant.to_dict(), ts)
    rows = []
    print(f"{args.structure} on {args.stage} (GM 6 dB, PM 45 deg, Ts {ts:g} s, sensor "
          f"{sensor.noise_rms:.3g} rms, actuator range {sensor.command_range:g})")
    print(f"{'bound':>10} {'fc Hz':>8} {'noise':>10} | independent: {'fc Hz':>8} {'GM dB':>6} "
          f"{'PM deg':>6} {'Ms dB':>6} {'noise':>10} stable")
    for p in points:
        cap = "none" if p.max_command_noise is None else f"{p.max_command_noise:.3g}"
        if not p.feasible or p.result is None or p.result.discrete is None:
            print(f"{cap:>10} infeasible")
            continue
        sos = np.array(p.result.discrete.sos)
        got = loop.figures(sos, 50.0)
        fc = crossover_hz(loop, sos)
        noise = got["noise"] * (sensor.noise_rms or 1.0)
        rows.append((p.command_noise_rms, p.crossover_hz, noise, fc))
        print(f"{cap:>10} {p.crossover_hz:8.2f} {p.command_noise_rms:10.4g} | {'':>13}{fc:8.2f} "
              f"{got['gm_db']:6.2f} {got['pm_deg']:6.2f} {got['ms_db']:6.2f} {noise:10.4g} "
              f"{bool(got['stable'])}")
    if args.png and rows:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        r = np.array(rows)
        fig, ax = plt.subplots(figsize=(6.4, 4.2))
        # the front drawn solid between its gaps, each gap dashed: no verified design there
        gaps = {id(b) for _, b in front_gaps(points)}
        ok = [p for p in points if p.feasible and p.result is not None
              and p.result.discrete is not None]
        pieces: list[list[int]] = [[]]
        for i, p in enumerate(ok):
            if id(p) in gaps:
                pieces.append([])
            pieces[-1].append(i)
        for k, idx in enumerate(pieces):
            ax.semilogx(r[idx, 0], r[idx, 1], "o-", color="C0",
                        label="optnano tune --pareto (verified)" if k == 0 else None)
        for k, (a, b) in enumerate(front_gaps(points)):
            ax.semilogx([b.command_noise_rms, a.command_noise_rms],
                        [b.crossover_hz, a.crossover_hz], ls=":", color="0.45",
                        label=(f"gap: no verified design between {a.crossover_hz:.3g} and "
                               f"{b.crossover_hz:.3g} Hz") if k == 0 else None)
        ax.semilogx(r[:, 2], r[:, 3], "x", ms=9, color="C1",
                    label="independent check (python-control, scipy)")
        if sensor.command_range:
            ax.axvline(0.01 * sensor.command_range, color="0.5", ls="--",
                       label="default bound: 1 % of the actuator's range")
        unit = plant.units.get("input", "")
        ax.set_xlabel(f"RMS command from the sensor's noise ({unit})")
        ax.set_ylabel("crossover (Hz)")
        ax.set_title(f"{args.structure} on the {args.stage} model: crossover against noise",
                     fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(args.png, dpi=110)
        print(f"wrote {args.png}")
    gaps = gaps_text(points)
    if gaps:
        print(gaps)
    print(json.dumps({"points": len(points), "feasible": sum(p.feasible for p in points),
                      "gaps": len(front_gaps(points))}))


if __name__ == "__main__":
    with tempfile.TemporaryDirectory():
        main()

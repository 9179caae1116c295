"""The independent global reference for the PID tuner: differential evolution, run once.

The PID of ``--structure pid`` is kp + ki / s + kd s / (1 + s / wd) with kp, ki, kd, wd > 0,
that is K (s^2 + 2 zeta wz s + wz^2) / (s (s + wd)): two zeros, real (zeta >= 1) or a complex
pair (zeta < 1: a pair that can sit on a lightly damped mode), a filter pole wd, and the
conditions kp > 0 and kd > 0 (2 zeta wz > wz^2 / wd and 2 zeta wz < wd + wz^2 / wd).  For the
plants of ``bench/tune_reference.py`` (the same seeded family of lightly damped axes, stages
with two and three modes and non-collocated stages with a right-half-plane zero, at 5 and
10 kHz), scipy's differential evolution searches (log wz, log zeta, log wd), the WHOLE family,
for the highest crossover that meets GM and PM at every crossing with a stable closed loop.
The gain K is not searched: it is exact per shape from the forbidden level intervals, as in the
lag-lead reference, by the same evaluator (python-control's ZOH plant with one sample of
delay, scipy's Tustin, margins on a dense grid, closed-loop characteristic roots): no optnano
code.  A shape that would become the best so far is re-evaluated on a 50,000-point grid first
(near a mode a zero pair leaves phase wiggles narrower than the search grid's spacing, which
the search otherwise learns to hide in).  The filter pole is bounded by 12 times the Nyquist
frequency, the tuner's own corner bound (stated: on most cases both optima sit on it, and
beyond it the crossover keeps rising as the discrete pole nears z = -1).  Two runs per case (best1bin with seed + i, randtobest1bin with seed + 1000 + i), the
better stored.

    python bench/tune_reference_pid.py            # writes tests/data/tune_reference_pid.json
    python bench/tune_reference_pid.py --quick    # a small budget, to try it out (not written)
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from scipy import signal
from scipy.optimize import differential_evolution

sys.path.insert(0, str(Path(__file__).resolve().parent))
import tune_reference as ref  # noqa: E402  (the family and the independent evaluator)

SEED = ref.SEED
OUT = Path(__file__).resolve().parents[1] / "tests" / "data" / "tune_reference_pid.json"
#: DE budget: population per parameter, generations
POPSIZE, MAXITER = 15, 100
#: points of the grid that every new best is re-evaluated on (a lightly damped zero pair near a
#: mode can leave two phase crossings between the search grid's points)
DENSE = 50000
#: the gate of a case re-run because its design failed the 200,000-point check (--redo)
REDO_GATE = 200000
#: points around each plant mode and the zero pair (+-8 damping ratios)
CLUSTER = 801
#: the filter pole's upper bound, times the Nyquist frequency (rad/s)
WD_TOP = 12.0 * 0.999
#: zeta of the zeros: from a pair almost on the imaginary axis to two real zeros far apart
ZETA_RANGE = (1e-3, 1e3)


class PidEvaluator(ref.Evaluator):
    """The lag-lead reference's evaluator with the PID's shape (wz, zeta, wd).

    A lightly damped zero pair (one placed on a plant mode) makes features as narrow as the
    plant's own: the grid gets a dense cluster of points around each plant mode and around the
    pair (+-8 zeta, :data:`CLUSTER` points) for each shape evaluated."""

    def __init__(self, model: dict[str, Any], ts: float, gm_db: float, pm_deg: float,
                 n: int = 4000) -> None:
        super().__init__(model, ts, gm_db, pm_deg, n)
        self.w0 = ref.mode_clustered_grid(self.w, model, ts, CLUSTER)

    def controller(self, corners: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        wz, zeta, wd = corners
        zeros = np.roots([1.0, 2 * zeta * wz, wz * wz])
        return signal.bilinear_zpk(zeros, [0.0, -wd], 1.0, 1.0 / self.ts)

    def best_gain(self, corners: np.ndarray, refine: int = 1) -> tuple[float, float, float]:
        wz, zeta, _ = corners
        w = self.w0
        if zeta < 0.3:
            pts = wz * (1 + max(zeta, 1e-4) * np.linspace(-8, 8, CLUSTER))
            w = np.unique(np.concatenate([w, pts[(pts > w[0]) & (pts < w[-1])]]))
        self.w = w
        self.z = np.exp(1j * w * self.ts)
        self.P = np.polyval(self.num_p, self.z) / np.polyval(self.den_p, self.z)
        return super().best_gain(corners, refine)


def pid_gains(wz: float, zeta: float, wd: float, k: float) -> dict[str, float]:
    """kp, ki, kd, wd of K (s^2 + 2 zeta wz s + wz^2) / (s (s + wd)) (continuous)."""
    s1, s0 = 2 * zeta * wz, wz * wz
    ki = k * s0 / wd
    kp = k * (s1 - s0 / wd) / wd
    return {"kp": kp, "ki": ki, "kd": (k - kp) / wd, "wd": wd}


def in_family(wz: float, zeta: float, wd: float) -> bool:
    """kp > 0 and kd > 0."""
    s1, s0 = 2 * zeta * wz, wz * wz
    return s1 > s0 / wd and s1 < wd + s0 / wd


def reference(case: dict[str, Any], popsize: int, maxiter: int, seed: int,
              strategy: str, gate: int = 0) -> dict[str, Any]:
    """DE over (log10 wz, log10 zeta, log10 wd) for one case."""
    ts = case["ts_s"]
    ev = PidEvaluator(case["model"], ts, case["gm_db"], case["pm_deg"])
    lo_w, hi_w = np.log10(2 * np.pi * 0.5), np.log10(40.0 / ts)
    # the filter pole up to 12 times the Nyquist frequency (rad/s), the tuner's documented
    # corner bound (a Tustin pole at z = -0.90): beyond it the optimum of most cases rises on
    # a pole ever closer to z = -1
    top_wd = np.log10(WD_TOP * np.pi / ts)
    bounds = [(lo_w, hi_w), tuple(np.log10(ZETA_RANGE)), (lo_w, top_wd)]

    dense = PidEvaluator(case["model"], ts, case["gm_db"], case["pm_deg"], n=gate or DENSE)
    best = [0.0]

    def cost(v: np.ndarray) -> float:
        wz, zeta, wd = 10.0 ** v
        if not in_family(wz, zeta, wd):
            return 20.0
        shape = np.array([wz, zeta, wd])
        _, fc, viol = ev.best_gain(shape)
        if fc > best[0]:  # a new best is re-evaluated on the dense grid before it counts
            _, fc, viol = dense.best_gain(shape)
            best[0] = max(best[0], fc)
        return -np.log(fc) if fc > 0 else 10.0 + viol

    t0 = time.perf_counter()
    res = differential_evolution(cost, bounds, popsize=popsize, maxiter=maxiter, seed=seed,
                                 tol=1e-8, polish=False, init="sobol", strategy=strategy,
                                 mutation=(0.5, 1.0), recombination=0.7)
    shape = 10.0 ** res.x
    log_k, fc, _ = dense.best_gain(shape)
    out = {"shape": {"wz_rad_s": float(shape[0]), "zeta": float(shape[1]), "wd_rad_s": float(shape[2])},
           "log_k_discrete": log_k, "seed": seed, "strategy": strategy, "crossover_hz_grid": fc,
           "time_s": time.perf_counter() - t0, "nfev": int(res.nfev)}
    if fc > 0:
        out["dense"] = dense_check(case["model"], ts, shape, log_k)
        out["gains"] = pid_gains(*(float(v) for v in shape), k=float(np.exp(log_k)))
    return out


def dense_check(model: dict[str, Any], ts: float, shape: np.ndarray, log_k: float,
                n: int = 200000) -> dict[str, Any]:
    """Every crossing of the reference design on a far denser grid (the stored figures)."""
    return ref.dense_check(model, ts, shape, log_k, n, evaluator=PidEvaluator)


def redo(name: str) -> int:
    """Re-run one stored case whose 200,000-point check failed, gating on that grid."""
    doc = json.loads(OUT.read_text())
    i, case = next((i, c) for i, c in enumerate(doc["cases"]) if c["name"] == name)
    runs = [reference(case, doc["popsize"], doc["maxiter"], SEED + i, "best1bin", REDO_GATE),
            reference(case, doc["popsize"], doc["maxiter"], SEED + 1000 + i, "randtobest1bin",
                      REDO_GATE)]
    best = max(runs, key=lambda r: r["crossover_hz_grid"])
    best["gate_points"] = REDO_GATE
    doc["cases"][i] = dict({k: v for k, v in case.items() if k not in ("reference", "runs_hz")},
                           reference=best, runs_hz=[r["crossover_hz_grid"] for r in runs],
                           first_reference=case["reference"])
    OUT.write_text(json.dumps(doc, indent=1) + "\n")
    sys.stderr.write(f"{name}: reference {best['crossover_hz_grid']:.2f} Hz "
                     f"(was {case['reference']['crossover_hz_grid']:.2f}); dense {best.get('dense')}\n")
    return 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small budget, not written")
    ap.add_argument("--only", default=None, help="run only the case of this name")
    ap.add_argument("--redo", default=None, help="re-run this stored case with the gate on "
                    "200,000 points (for a case whose stored design failed its dense check)")
    args = ap.parse_args()
    if args.redo:
        return redo(args.redo)
    pop, it = (8, 30) if args.quick else (POPSIZE, MAXITER)
    cases = ref.family()
    if args.only:
        cases = [c for c in cases if c["name"] == args.only]
    out = {"schema": "optnano.bench.tune_reference_pid/1", "seed": SEED, "popsize": pop,
           "maxiter": it, "method": "scipy differential_evolution over log10 (wz, zeta, wd) of "
           "K (s^2 + 2 zeta wz s + wz^2) / (s (s + wd)) with kp, kd > 0; gain exact from the "
           "forbidden-interval complement; python-control ZOH plant",
           "runs": "best of two DE runs per case: best1bin (seed + i) and randtobest1bin "
           "(seed + 1000 + i)", "cases": []}
    for i, case in enumerate(cases):
        runs = [reference(case, pop, it, SEED + i, "best1bin"),
                reference(case, pop, it, SEED + 1000 + i, "randtobest1bin")]
        best = max(runs, key=lambda r: r["crossover_hz_grid"])
        out["cases"].append(dict(case, reference=best, runs_hz=[r["crossover_hz_grid"] for r in runs]))
        sys.stderr.write(f"{case['name']:>18s} {case['split']:>8s}: reference "
                         f"{best['crossover_hz_grid']:8.2f} Hz (runs "
                         + ", ".join(f"{r['crossover_hz_grid']:.2f}" for r in runs)
                         + f"; {sum(r['time_s'] for r in runs):.0f} s); dense {best.get('dense')}\n")
        if not args.quick:
            OUT.parent.mkdir(parents=True, exist_ok=True)
            OUT.write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

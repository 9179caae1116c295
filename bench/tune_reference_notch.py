"""The independent global reference for the lag-lead+notch tuner: differential evolution, run once.

``--structure lag-lead+notch`` (one notch, the default ``--notches 1``) is the whole lag-lead
family times a notch,

    C(s) = k (s + z1)(s + z2) / (s (s + p1)(s + p2)) * (s^2 + 2 zeta_z wn s + wn^2)
                                                      / (s^2 + 2 zeta_p wn s + wn^2),

with the zeros and the poles in any order (z1 <= z2, p1 <= p2 remove the swap symmetry only)
and the notch's own ranges as optnano allows them: 1e-3 <= zeta_z <= zeta_p <= 1 (a notch, not
a peak; zeta_p >= 1e-2).  The tuner's starts place the notch at the plant's lightly damped modes;
this reference does NOT: wn ranges over the corners' whole range (0.5 Hz to 40 / ts rad/s, a
Tustin notch anywhere up to 0.97 of the Nyquist frequency), like every corner.  scipy's
differential evolution searches the 7 shape parameters (log10 z1, z2, p1, p2, wn, zeta_z,
zeta_p; the two dampings are sorted, so every pair in the ranges above is reachable) for the
highest crossover that meets GM and PM at every crossing with a stable closed loop, on the
same seeded family of plants as the lag-lead reference (``bench/tune_reference.py``: lightly
damped m-b-k axes 100 Hz - 3 kHz with 0.5-10 % damping, two- and three-mode stages,
non-collocated stages with a right-half-plane zero; 5 and 10 kHz).  The gain is exact per shape
(the forbidden level intervals) and the evaluator is that reference's (python-control's ZOH
plant with one sample of delay, scipy's Tustin, margins on a dense grid, closed-loop
characteristic roots): no optnano code.  A narrow notch makes features as narrow as its
damping: each shape's grid gets a cluster of points around wn, and a shape that would become the
best so far is re-evaluated on a 50,000-point grid first (as in the PID reference).  The initial
population holds, besides the Sobol points, the stored lag-lead reference's design with the
notch off (zeta_z = zeta_p) so that the search starts no worse than the plain family.

Two runs per case (best1bin with seed + i, randtobest1bin with seed + 1000 + i), the better
stored, both recorded (their agreement is the budget's check).

    python bench/tune_reference_notch.py            # writes tests/data/tune_reference_notch.json
    python bench/tune_reference_notch.py --quick    # a small budget, to try it out (not written)
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from multiprocessing import Pool
from pathlib import Path
from typing import Any

import numpy as np
from scipy import signal
from scipy.optimize import differential_evolution
from scipy.stats import qmc

sys.path.insert(0, str(Path(__file__).resolve().parent))
import tune_reference as ref  # noqa: E402  (the family and the independent evaluator)

SEED = ref.SEED
OUT = Path(__file__).resolve().parents[1] / "tests" / "data" / "tune_reference_notch.json"
LAG_LEAD = OUT.with_name("tune_reference.json")
#: DE budget: population per parameter, generations
POPSIZE, MAXITER = 15, 200
#: points of the grid that every new best is re-evaluated on
DENSE = 50000
#: points around each plant mode and around the notch (+-8 of its damping ratios)
CLUSTER = 401
#: the notch's damping ratios as optnano allows them (log10): zeta_z in [1e-3, 1], zeta_p in
#: [1e-2, 1], zeta_z <= zeta_p
ZETA_Z, ZETA_P = (-3.0, 0.0), (-2.0, 0.0)


class NotchEvaluator(ref.Evaluator):
    """The lag-lead reference's evaluator with a notch: shape (z1, z2, p1, p2, wn, zz, zp)."""

    def __init__(self, model: dict[str, Any], ts: float, gm_db: float, pm_deg: float,
                 n: int = 4000) -> None:
        super().__init__(model, ts, gm_db, pm_deg, n)
        self.w0 = ref.mode_clustered_grid(self.w, model, ts, CLUSTER)

    def controller(self, corners: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        z1, z2, p1, p2, wn, zz, zp = corners
        zeros = np.concatenate([[-z1, -z2], np.roots([1.0, 2 * zz * wn, wn * wn])])
        poles = np.concatenate([[0.0, -p1, -p2], np.roots([1.0, 2 * zp * wn, wn * wn])])
        return signal.bilinear_zpk(zeros, poles, 1.0, 1.0 / self.ts)

    def best_gain(self, corners: np.ndarray, refine: int = 1) -> tuple[float, float, float]:
        w = self.w0
        zd, pd, _ = self.controller(corners)
        # the notch's discrete frequency and damping (Tustin warps both): cluster around it
        pole = pd[np.argmax(np.abs(pd.imag))]
        if abs(pole.imag) > 0:
            s = np.log(pole) / self.ts
            w_d, z_d = abs(s), max(-s.real / abs(s), 1e-4)
            if z_d < 0.3:
                pts = w_d * (1 + z_d * np.linspace(-8, 8, CLUSTER))
                w = np.unique(np.concatenate([w, pts[(pts > w[0]) & (pts < w[-1])]]))
        self.w = w
        self.z = np.exp(1j * w * self.ts)
        self.P = np.polyval(self.num_p, self.z) / np.polyval(self.den_p, self.z)
        return super().best_gain(corners, refine)

    def stable(self, zd: np.ndarray, pd: np.ndarray, k: float) -> bool:
        """All roots of the characteristic polynomial inside the unit circle (companion
        matrix eigenvalues; the same test as the lag-lead reference's, without np.roots' trim)."""
        char = np.polyadd(np.polymul(np.real(np.poly(pd)), self.den_p),
                          np.polymul(k * np.real(np.poly(zd)), self.num_p))
        char = char[np.argmax(char != 0):]
        comp = np.diag(np.ones(len(char) - 2), -1).astype(float)
        comp[0] = -char[1:] / char[0]
        return bool(np.max(np.abs(np.linalg.eigvals(comp))) < 1 - 1e-9)


def shape_of(v: np.ndarray) -> np.ndarray:
    """(z1, z2, p1, p2, wn, zeta_z, zeta_p) from the DE vector (log10; pairs sorted)."""
    z = np.sort(10 ** v[:2])
    p = np.sort(10 ** v[2:4])
    zz, zp = np.sort(10 ** v[5:7])
    return np.concatenate([z, p, [10 ** v[4], zz, zp]])


def _stored(path: Path, case_name: str) -> dict[str, Any] | None:
    if not path.exists():
        return None
    return next((c for c in json.loads(path.read_text())["cases"] if c["name"] == case_name), None)


def pid_in_family(shape: dict[str, float], ts: float) -> np.ndarray:
    """The PID reference's K (s^2 + 2 zeta wz s + wz^2) / (s (s + wd)) as a member of this
    family (log10 DE vector): the notch's zeros are the PID's pair (zeta clipped to [1e-3, 1]),
    its poles a double real pole (zeta_p = 1) cancelled by z1 = z2 = wz, p1 = wd and p2 at the
    top corner (a pole far above the Nyquist frequency)."""
    wz, zeta, wd = shape["wz_rad_s"], shape["zeta"], shape["wd_rad_s"]
    return np.log10([wz, wz, min(wd, 40.0 / ts), 40.0 / ts, wz, float(np.clip(zeta, 1e-3, 1.0)), 1.0])


def initial(case_name: str, bounds: list[tuple[float, float]], n: int, seed: int,
            extra: list[np.ndarray] | None = None) -> np.ndarray:
    """Sobol points, the stored lag-lead reference's design with the notch off, and ``extra``
    (DE vectors) in the first rows."""
    lo, hi = np.array(bounds).T
    pts = lo + (hi - lo) * qmc.Sobol(len(bounds), seed=seed).random(n)
    rec = _stored(LAG_LEAD, case_name)
    rows = list(extra or [])
    if rec is not None:
        c = np.log10(rec["reference"]["corners_rad_s"])
        rows.append(np.concatenate([c, [c[3], -0.3, -0.3]]))
    for i, v in enumerate(rows[:n]):
        pts[i] = np.clip(v, lo, hi)
    return pts


def reference(case: dict[str, Any], popsize: int, maxiter: int, seed: int,
              strategy: str, extra: list[np.ndarray] | None = None) -> dict[str, Any]:
    """DE over the 7 shape parameters (log10) for one case."""
    ts = case["ts_s"]
    ev = NotchEvaluator(case["model"], ts, case["gm_db"], case["pm_deg"])
    dense = NotchEvaluator(case["model"], ts, case["gm_db"], case["pm_deg"], n=DENSE)
    lo_w, hi_w = np.log10(2 * np.pi * 0.5), np.log10(40.0 / ts)
    bounds = [(lo_w, hi_w)] * 5 + [ZETA_Z, ZETA_P]
    best = [0.0]

    def cost(v: np.ndarray) -> float:
        shape = shape_of(v)
        _, fc, viol = ev.best_gain(shape)
        if fc > best[0]:  # a new best is re-evaluated on the dense grid before it counts
            _, fc, viol = dense.best_gain(shape)
            best[0] = max(best[0], fc)
        return -np.log(fc) if fc > 0 else 10.0 + viol

    t0 = time.perf_counter()
    init = initial(case["name"], bounds, popsize * len(bounds), seed, extra)
    res = differential_evolution(cost, bounds, popsize=popsize, maxiter=maxiter, seed=seed,
                                 tol=1e-8, polish=False, init=init, strategy=strategy,
                                 mutation=(0.5, 1.0), recombination=0.7)
    shape = shape_of(res.x)
    log_k, fc, _ = dense.best_gain(shape)
    names = ("z1", "z2", "p1", "p2", "wn")
    out: dict[str, Any] = {
        "shape": dict({f"{k}_rad_s": float(v) for k, v in zip(names, shape[:5])},
                      zeta_z=float(shape[5]), zeta_p=float(shape[6])),
        "log_k_discrete": log_k, "seed": seed, "strategy": strategy, "crossover_hz_grid": fc,
        "time_s": time.perf_counter() - t0, "nfev": int(res.nfev)}
    if fc > 0:
        out["dense"] = ref.dense_check(case["model"], ts, shape, log_k, 200000,
                                       evaluator=NotchEvaluator)
        out["k_continuous"] = float(np.exp(log_k))
    return out


def _job(args: tuple[Any, ...]) -> dict[str, Any]:
    return reference(*args)


def to_vector(shape: dict[str, float]) -> np.ndarray:
    """The DE vector (log10) of a stored shape."""
    keys = ("z1_rad_s", "z2_rad_s", "p1_rad_s", "p2_rad_s", "wn_rad_s", "zeta_z", "zeta_p")
    return np.log10([shape[k] for k in keys])


def mode_shapes(case: dict[str, Any]) -> list[np.ndarray]:
    """Seeds placed by the plant alone: at each lightly damped pole or zero wm of the plant,
    the notch's zeros at wm (zeta_z 0.01 or 0.05) over a double real pole (zeta_p = 1), a
    double lead zero at wm / 2, wm or 2 wm and the poles at the top corner (DE vectors)."""
    top = 40.0 / case["ts_s"]
    out = []
    for wm, zm in ref.plant_modes(case["model"]):
        if not (0 <= zm < 0.3 and wm < np.pi / case["ts_s"]):
            continue
        for zz in (0.01, 0.05):
            for f in (0.5, 1.0, 2.0):
                out.append(np.log10([f * wm, f * wm, top, top, wm, zz, 1.0]))
    return out


def second_pass(jobs: int) -> int:
    """A third DE run per stored case (randtobest1bin, seed + 2000 + i) whose first rows are
    the stored best, the PID reference's design in this family and :func:`mode_shapes`; kept
    if better."""
    doc = json.loads(OUT.read_text())
    cases = doc["cases"]
    pid = [_stored(LAG_LEAD.with_name("tune_reference_pid.json"), c["name"]) for c in cases]
    args = []
    for i, c in enumerate(cases):
        extra = [to_vector(c["reference"]["shape"])]
        if pid[i] is not None:
            extra.append(pid_in_family(pid[i]["reference"]["shape"], c["ts_s"]))
        extra += mode_shapes(c)
        base = {k: v for k, v in c.items() if k not in ("reference", "runs_hz", "runs_time_s")}
        args.append((base, doc["popsize"], doc["maxiter"], SEED + 2000 + i, "randtobest1bin", extra))
    t0 = time.perf_counter()
    with Pool(jobs) as pool:
        results = pool.map(_job, args, chunksize=1)
    for c, r in zip(cases, results):
        c["third"] = {k: r[k] for k in ("crossover_hz_grid", "seed", "strategy", "time_s", "nfev")}
        if r["crossover_hz_grid"] > c["reference"]["crossover_hz_grid"]:
            c["reference"] = r
        sys.stderr.write(f"{c['name']:>18s}: third run {r['crossover_hz_grid']:8.2f} Hz (runs "
                         f"{c['runs_hz']}); stored {c['reference']['crossover_hz_grid']:.2f}\n")
    doc["runs"] += ("; then a third (randtobest1bin, seed + 2000 + i) seeded with the better "
                    "design, the PID reference's design in this family and notches at the plant's "
                    "lightly damped poles and zeros (mode_shapes), kept if better")
    doc["third_wall_s"] = time.perf_counter() - t0
    OUT.write_text(json.dumps(doc, indent=1) + "\n")
    return 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small budget, not written")
    ap.add_argument("--only", default=None, help="run only the cases of these names (comma-separated)")
    ap.add_argument("--jobs", type=int, default=2, help="worker processes")
    ap.add_argument("--third", action="store_true", help="a third run per stored case, "
                    "seeded with its best and the PID reference's design (see second_pass)")
    args = ap.parse_args()
    if args.third:
        return second_pass(args.jobs)
    pop, it = (6, 20) if args.quick else (POPSIZE, MAXITER)
    cases = ref.family()
    idx = [i for i, c in enumerate(cases) if not args.only or c["name"] in args.only.split(",")]
    jobs = [(cases[i], pop, it, SEED + i, "best1bin") for i in idx]
    jobs += [(cases[i], pop, it, SEED + 1000 + i, "randtobest1bin") for i in idx]
    out = {"schema": "optnano.bench.tune_reference_notch/1", "seed": SEED, "popsize": pop,
           "maxiter": it, "notches": 1,
           "method": "scipy differential_evolution over log10 (z1, z2, p1, p2, wn, zeta_z, "
           "zeta_p) of k (s + z1)(s + z2) / (s (s + p1)(s + p2)) (s^2 + 2 zeta_z wn s + wn^2) / "
           "(s^2 + 2 zeta_p wn s + wn^2), corners and wn in [0.5 Hz, 40/ts], 1e-3 <= zeta_z <= "
           "zeta_p <= 1, zeta_p >= 1e-2; gain exact from the forbidden-interval complement; "
           "python-control ZOH plant",
           "runs": "best of two DE runs per case: best1bin (seed + i) and randtobest1bin "
           "(seed + 1000 + i)", "cases": []}
    t0 = time.perf_counter()
    with Pool(args.jobs) as pool:
        results = pool.map(_job, jobs, chunksize=1)
    n = len(idx)
    for j, i in enumerate(idx):
        runs = [results[j], results[n + j]]
        best = max(runs, key=lambda r: r["crossover_hz_grid"])
        out["cases"].append(dict(cases[i], reference=best,
                                 runs_hz=[r["crossover_hz_grid"] for r in runs],
                                 runs_time_s=[r["time_s"] for r in runs]))
        sys.stderr.write(f"{cases[i]['name']:>18s} {cases[i]['split']:>8s}: reference "
                         f"{best['crossover_hz_grid']:8.2f} Hz (runs "
                         + ", ".join(f"{r['crossover_hz_grid']:.2f}" for r in runs)
                         + f"; {sum(r['time_s'] for r in runs):.0f} s); dense {best.get('dense')}\n")
    out["wall_s"] = time.perf_counter() - t0
    if not args.quick:
        OUT.parent.mkdir(parents=True, exist_ok=True)
        OUT.write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

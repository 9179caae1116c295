"""The independent global reference for the lag-lead tuner: differential evolution, run once.

For every case of a seeded family of lightly damped plants (m-b-k axes from 100 Hz to 3 kHz with
0.5-10 % damping, two- and three-mode stages, non-collocated stages with a right-half-plane
zero; 5 and 10 kHz sampling), scipy's differential evolution searches the WHOLE lag-lead family

    C(s) = k (s + z1)(s + z2) / (s (s + p1)(s + p2)),  z1 <= z2, p1 <= p2 (any other order),

for the highest crossover (the lowest 0 dB crossing, loop gain above 1 below it) that meets
GM and PM at every crossing with a stable closed loop.  Nothing here uses optnano's tuner, NLP
or verifier: the plant is python-control's transfer function sampled by
``control.sample_system`` (ZOH) with one sample of computation delay, the controller is
scipy's ``bilinear_zpk`` (Tustin: the discrete family does not depend on the prewarp, which
only rescales the corners), margins are read off a dense frequency grid, and stability comes
from the roots of the closed loop's characteristic polynomial in z.

For a given shape (corners z1, z2, p1, p2) the gain is not searched: with L = k L0, every
gain crossing where the phase is within PM of -180 deg and every phase crossing within GM of
0 dB forbids an interval of log k, so the largest stable feasible gain (the highest crossover)
follows from the complement of those intervals exactly, and DE searches the 4 corners only.

    python bench/tune_reference.py            # writes tests/data/tune_reference.json (minutes)
    python bench/tune_reference.py --quick    # a small budget, to try it out (not written)

The stored file records the seed, the budget, each case's plant (a model document), the
reference design and its figures, and the restricted tuner's result at the time
(``old_optnano_hz``, measured by ``optnano.tune`` before the search covered the full family).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import control
import numpy as np
from scipy import signal
from scipy.optimize import differential_evolution

SEED = 20261215
OUT = Path(__file__).resolve().parents[1] / "tests" / "data" / "tune_reference.json"
#: DE budget: population per parameter, generations
POPSIZE, MAXITER = 30, 250


# -- the family --------------------------------------------------------------------------------
def _mbk(rng: np.random.Generator) -> dict[str, Any]:
    fn = float(np.exp(rng.uniform(np.log(100.0), np.log(3000.0))))
    zeta = float(np.exp(rng.uniform(np.log(0.005), np.log(0.10))))
    m = float(np.exp(rng.uniform(np.log(0.05), np.log(0.5))))
    k = m * (2 * np.pi * fn) ** 2
    return {"schema": "optnano.model/1", "kind": "mbk", "parameters": {"m": m, "b": 2 * zeta * np.sqrt(k * m), "k": k},
            "delay_s": 0.0, "units": {"input": "V", "output": "m"}}


def _modes(rng: np.random.Generator, n: int, rhp: bool) -> dict[str, Any]:
    f1 = float(np.exp(rng.uniform(np.log(100.0), np.log(600.0))))
    fs = [f1]
    for _ in range(n - 1):
        fs.append(fs[-1] * float(np.exp(rng.uniform(np.log(2.5), np.log(8.0)))))
    modes = []
    for i, f in enumerate(fs):
        zeta = float(np.exp(rng.uniform(np.log(0.005), np.log(0.10))))
        w = 2 * np.pi * f
        # unit-ish static gain per mode: residue = a * w^2 * 1e-6 (m/V)
        a = 1.0 if i == 0 else float(rng.uniform(0.1, 0.8))
        res = a * w * w * 1e-6
        if rhp and i == 1:
            # opposite sign, and larger than the first mode's relative to the static gain of the
            # sum: a real zero in the right half plane (non-minimum phase), DC gain still > 0
            res = -float(rng.uniform(1.2, 2.0)) * (2 * np.pi * fs[0]) ** 2 * 1e-6
            dc = 1e-6 + res / (w * w)
            if dc <= 0:
                res = -0.5 * w * w * 1e-6
        modes.append({"fn_hz": f, "zeta": zeta, "residue": res})
    return {"schema": "optnano.model/1", "kind": "modes", "parameters": {"modes": modes},
            "delay_s": 0.0, "units": {"input": "V", "output": "m"}}


def family(seed: int = SEED) -> list[dict[str, Any]]:
    """The cases: ``{name, split, model, ts_s, gm_db, pm_deg}`` (split ``test`` or ``heldout``)."""
    rng = np.random.default_rng(seed)
    cases = [{"name": "issue7-mbk-520Hz", "model": {
        "schema": "optnano.model/1", "kind": "mbk",
        "parameters": {"m": 0.1115, "b": 36.4, "k": 1.19e6}, "delay_s": 0.0,
        "units": {"input": "V", "output": "m"}}, "ts_s": 2e-4, "gm_db": 12.9, "pm_deg": 37.2}]
    kinds = (["mbk"] * 7 + ["2modes"] * 3 + ["3modes"] * 2 + ["rhp"] * 3)
    for i, kind in enumerate(kinds):
        if kind == "mbk":
            model = _mbk(rng)
        elif kind == "2modes":
            model = _modes(rng, 2, False)
        elif kind == "3modes":
            model = _modes(rng, 3, False)
        else:
            model = _modes(rng, 2, True)
        ts = 2e-4 if i % 2 == 0 else 1e-4
        gm, pm = (12.9, 37.2) if i % 3 != 2 else (6.0, 45.0)
        cases.append({"name": f"{kind}-{i}", "model": model, "ts_s": ts, "gm_db": gm, "pm_deg": pm})
    for i, c in enumerate(cases):  # every third case is the test split, the rest held out
        c["split"] = "test" if i % 3 == 0 else "heldout"
    return cases


# -- the independent evaluator -----------------------------------------------------------------
def plant_tf(model: dict[str, Any]) -> control.TransferFunction:
    """python-control's continuous transfer function of a model document (mbk or modes)."""
    p = model["parameters"]
    if model["kind"] == "mbk":
        return control.tf([1.0], [p["m"], p["b"], p["k"]])
    total = None
    for md in p["modes"]:
        w = 2 * np.pi * md["fn_hz"]
        term = control.tf([md["residue"]], [1.0, 2 * md["zeta"] * w, w * w])
        total = term if total is None else total + term
    return total


def plant_modes(model: dict[str, Any]) -> list[tuple[float, float]]:
    """(natural frequency rad/s, damping) of the plant's poles and zeros."""
    tf = plant_tf(model)
    roots = np.concatenate([tf.poles(), tf.zeros()])
    roots = roots[np.abs(roots) > 1e-9]
    return [(float(abs(r)), float(-r.real / abs(r))) for r in roots]


class Evaluator:
    """Margins of k C0(z) Pd(z) on a dense grid, and closed-loop poles, without optnano."""

    def __init__(self, model: dict[str, Any], ts: float, gm_db: float, pm_deg: float,
                 n: int = 4000) -> None:
        self.ts = ts
        pd = control.sample_system(plant_tf(model), ts, method="zoh")
        pd = pd * control.tf([1.0], [1.0, 0.0], ts)  # one sample of computation delay
        self.num_p = np.atleast_1d(np.squeeze(pd.num[0][0]))
        self.den_p = np.atleast_1d(np.squeeze(pd.den[0][0]))
        wn = np.pi / ts
        w = [np.geomspace(2 * np.pi * 0.5, wn, n)]
        for w0, z0 in plant_modes(model):
            if 0 <= z0 < 0.3 and w0 < wn:
                w.append(w0 * (1 + max(z0, 1e-4) * np.linspace(-6, 6, 61)))
        w = np.unique(np.concatenate(w))
        self.w = w[(w > 0) & (w <= wn)]
        zz = np.exp(1j * self.w * ts)
        self.z = zz
        self.P = np.polyval(self.num_p, zz) / np.polyval(self.den_p, zz)
        self.G = gm_db * np.log(10) / 20
        self.pm = np.radians(pm_deg)

    def controller(self, corners: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        z1, z2, p1, p2 = corners
        return signal.bilinear_zpk([-z1, -z2], [0.0, -p1, -p2], 1.0, 1.0 / self.ts)

    def best_gain(self, corners: np.ndarray, refine: int = 1) -> tuple[float, float, float]:
        """(log k, crossover Hz, 0) of the best stable feasible gain; (nan, 0, violation) else."""
        zd, pd, kd = self.controller(corners)
        C0 = kd * np.prod(self.z[:, None] - zd[None], axis=1) / np.prod(self.z[:, None] - pd[None], axis=1)
        L0 = C0 * self.P
        a = np.log(np.abs(L0))
        psi = np.angle(-L0)  # distance from -180 deg, signed
        bad: list[tuple[float, float]] = []
        # gain crossings in a segment whose phase is within PM of -180 deg: forbidden levels
        seg_bad = (np.abs(psi[:-1]) < self.pm) | (np.abs(psi[1:]) < self.pm)
        lo_s = np.minimum(a[:-1], a[1:])[seg_bad]
        hi_s = np.maximum(a[:-1], a[1:])[seg_bad]
        bad += list(zip(lo_s, hi_s))
        # phase crossings: L0 on the negative real axis; |a - t| < G forbidden
        im = L0.imag
        pc = np.nonzero((np.sign(im[:-1]) != np.sign(im[1:])) & (L0.real[:-1] < 0) & (L0.real[1:] < 0))[0]
        for i in pc:
            f = im[i] / (im[i] - im[i + 1])
            apc = a[i] + f * (a[i + 1] - a[i])
            bad.append((apc - self.G, apc + self.G))
        if L0.real[-1] < 0:  # real at the Nyquist frequency
            bad.append((a[-1] - self.G, a[-1] + self.G))
        # levels t = -log k; the loop gain must exceed 1 at the lowest frequency: t < a[0]
        bad.append((a[0], np.inf))
        bad.sort()
        merged: list[list[float]] = []
        for lo, hi in bad:
            if merged and lo <= merged[-1][1]:
                merged[-1][1] = max(merged[-1][1], hi)
            else:
                merged.append([lo, hi])
        # feasible levels: the gaps; smallest t (largest k) first
        gaps = []
        prev = -np.inf
        for lo, hi in merged:
            if lo > prev:
                gaps.append((prev, lo))
            prev = max(prev, hi)
        if prev < np.inf:
            gaps.append((prev, np.inf))
        running_min = np.minimum.accumulate(a)
        checked = 0
        for lo, hi in gaps:
            if checked >= 6:
                break
            lo_eff = max(lo, float(running_min[-1]))  # below that no crossover inside the grid
            if lo_eff >= hi:
                continue
            width = hi - lo_eff
            t = lo_eff + min(1e-4, 0.01 * width) if np.isfinite(width) else lo_eff + 1e-4
            checked += 1
            if self.stable(zd, pd, kd * np.exp(-t)):
                i = int(np.argmax(a < t))
                if i == 0:
                    continue
                f = (a[i - 1] - t) / (a[i - 1] - a[i])
                wc = np.exp(np.log(self.w[i - 1]) + f * np.log(self.w[i] / self.w[i - 1]))
                return -t, float(wc / (2 * np.pi)), 0.0
        return float("nan"), 0.0, 1.0

    def stable(self, zd: np.ndarray, pd: np.ndarray, k: float) -> bool:
        num_c = k * np.real(np.poly(zd))
        den_c = np.real(np.poly(pd))
        char = np.polyadd(np.polymul(den_c, self.den_p), np.polymul(num_c, self.num_p))
        return bool(np.max(np.abs(np.roots(char))) < 1 - 1e-9)



def mode_clustered_grid(w: np.ndarray, model: dict[str, Any], ts: float,
                        cluster: int) -> np.ndarray:
    """``w`` (rad/s) with points closing in on the Nyquist frequency and ``cluster`` points
    within +-8 damping ratios of each lightly damped plant pole and zero below it.

    A filter pole far above the Nyquist frequency is a discrete pole near z = -1: a feature
    narrower than the log spacing just below the Nyquist frequency; a zero pair near a plant
    mode leaves phase wiggles a thousandth of the mode's frequency wide."""
    wn = np.pi / ts
    extra = [w, wn * (1.0 - np.geomspace(1e-4, 0.2, 200))]
    for w0, z0 in plant_modes(model):
        if 0 <= z0 < 0.3 and w0 < wn:
            extra.append(w0 * (1 + max(z0, 1e-4) * np.linspace(-8, 8, cluster)))
    out = np.unique(np.concatenate(extra))
    return out[(out > 0) & (out <= wn)]


def dense_check(model: dict[str, Any], ts: float, corners: np.ndarray, log_k: float,
                n: int = 200000, evaluator: type | None = None) -> dict[str, Any]:
    """Every crossing on a far denser grid (the stored figures); ``evaluator`` the family's
    (default this module's lag-lead :class:`Evaluator`)."""
    ev = (evaluator or Evaluator)(model, ts, 0.0, 0.0, n=n)
    zd, pd, kd = ev.controller(corners)
    k = kd * np.exp(log_k)
    L = k * np.prod(ev.z[:, None] - zd[None], axis=1) / np.prod(ev.z[:, None] - pd[None], axis=1) * ev.P
    a = np.log(np.abs(L))
    gc = np.nonzero(np.sign(a[:-1]) != np.sign(a[1:]))[0]
    pms = [float(np.degrees(abs(np.angle(-L[i])))) for i in gc]
    im = L.imag
    pc = np.nonzero((np.sign(im[:-1]) != np.sign(im[1:])) & (L.real[:-1] < 0))[0]
    gms = [float(-20 * np.log10(abs(L[i]))) for i in pc]
    if L.real[-1] < 0:
        gms.append(float(-20 * np.log10(abs(L[-1]))))
    return {"crossover_hz": float(ev.w[gc[0]] / (2 * np.pi)) if gc.size else None,
            "gm_db": min(gms, key=abs) if gms else None, "pm_deg": min(pms) if pms else None,
            "stable": ev.stable(zd, pd, k), "gain_crossings": int(gc.size)}


def reference(case: dict[str, Any], popsize: int, maxiter: int, seed: int,
              strategy: str = "best1bin") -> dict[str, Any]:
    """DE over log10 corners (z sorted, p sorted) for one case."""
    ts = case["ts_s"]
    ev = Evaluator(case["model"], ts, case["gm_db"], case["pm_deg"])
    lo, hi = np.log10(2 * np.pi * 0.5), np.log10(40.0 / ts)

    def corners(v: np.ndarray) -> np.ndarray:
        z = np.sort(10 ** v[:2])
        p = np.sort(10 ** v[2:])
        return np.concatenate([z, p])

    def cost(v: np.ndarray) -> float:
        _, fc, viol = ev.best_gain(corners(v))
        return -np.log(fc) if fc > 0 else 10.0 + viol

    t0 = time.perf_counter()
    res = differential_evolution(cost, [(lo, hi)] * 4, popsize=popsize, maxiter=maxiter,
                                 seed=seed, tol=1e-8, polish=False, init="sobol", strategy=strategy,
                                 mutation=(0.5, 1.0), recombination=0.7)
    c = corners(res.x)
    log_k, fc, _ = ev.best_gain(c)
    zd, pd, kd = ev.controller(c)
    out = {"corners_rad_s": [float(v) for v in c], "log_k_discrete": log_k, "seed": seed,
           "strategy": strategy,
           "crossover_hz_grid": fc, "time_s": time.perf_counter() - t0, "nfev": int(res.nfev)}
    if fc > 0:
        out["dense"] = dense_check(case["model"], ts, c, log_k)
        # the continuous gain of the same controller (Tustin at fs = 1/ts, no prewarp)
        out["k_continuous"] = float(np.exp(log_k))
    return out


def old_optnano(case: dict[str, Any]) -> float | None:
    """The crossover optnano's tuner gives (whatever version is installed), Hz."""
    from optnano.errors import SolveError
    from optnano.plants import plant_from_dict
    from optnano.tune import Constraints, tune

    plant = plant_from_dict(case["model"])
    try:
        r = tune([plant], "lag-lead", Constraints(case["gm_db"], case["pm_deg"]), ts_s=case["ts_s"])
    except SolveError:
        return None
    return float(r.objective_value)


def second_pass() -> int:
    """Another DE run per stored case (seed + 1000, strategy randtobest1bin), kept if better."""
    doc = json.loads(OUT.read_text())
    doc["runs"] = "best of two DE runs per case: best1bin (seed + i) and randtobest1bin (seed + 1000 + i)"
    for i, rec in enumerate(doc["cases"]):
        if "second" in rec:
            continue
        ref2 = reference(rec, doc["popsize"], doc["maxiter"], SEED + 1000 + i, "randtobest1bin")
        rec["second"] = ref2
        first = rec["reference"]
        if ref2["crossover_hz_grid"] > first["crossover_hz_grid"]:
            rec["first"], rec["reference"] = first, ref2
        sys.stderr.write(f"{rec['name']:>18s}: second run {ref2['crossover_hz_grid']:8.2f} Hz "
                         f"(first {first['crossover_hz_grid']:8.2f} Hz, {ref2['time_s']:.0f} s)\n")
        OUT.write_text(json.dumps(doc, indent=1) + "\n")
    return 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small budget, not written")
    ap.add_argument("--only", default=None, help="run only the case of this name")
    ap.add_argument("--second", action="store_true",
                    help="a second DE run per stored case (another seed and strategy); the "
                    "stored reference becomes the better of the runs")
    args = ap.parse_args()
    if args.second:
        return second_pass()
    pop, it = (8, 40) if args.quick else (POPSIZE, MAXITER)
    cases = family()
    if args.only:
        cases = [c for c in cases if c["name"] == args.only]
    out = {"schema": "optnano.bench.tune_reference/1", "seed": SEED, "popsize": pop,
           "maxiter": it, "method": "scipy differential_evolution over log10 corners; gain "
           "exact from the forbidden-interval complement; python-control ZOH plant", "cases": []}
    for i, case in enumerate(cases):
        ref = reference(case, pop, it, SEED + i)
        old = old_optnano(case)
        rec = dict(case, reference=ref, old_optnano_hz=old)
        out["cases"].append(rec)
        sys.stderr.write(f"{case['name']:>18s} {case['split']:>8s}: reference "
                         f"{ref['crossover_hz_grid']:8.2f} Hz ({ref['time_s']:.0f} s), old optnano "
                         f"{old if old is None else round(old, 2)} Hz; dense {ref.get('dense')}\n")
        if not args.quick:
            OUT.parent.mkdir(parents=True, exist_ok=True)
            OUT.write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

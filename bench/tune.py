"""Benchmark: the lag-lead tuner against the stored global reference over the full family.

The reference (``tests/data/tune_reference.json``, written once by ``bench/tune_reference.py``)
is scipy's differential evolution over the WHOLE lag-lead family on lightly damped m-b-k axes,
two- and three-mode stages and non-collocated stages with a right-half-plane zero, at 5 and
10 kHz, evaluated without any optnano code (python-control's ZOH plant, scipy's Tustin,
margins on a dense grid, closed-loop poles).  It also stores the crossover the restricted tuner
(z1 <= z2 <= p1 <= p2) gave before this search covered the full family.

For every case this runs ``optnano.tune`` (median wall and CPU time of ``--repeat`` runs in one
process; the first run pays the CasADi builds; on a machine shared with other work the CPU time
is the better measure of the tuner's own cost), re-checks its discrete controller independently (the sections
by ``scipy.signal.sosfreqz`` on the python-control plant, every crossing on a 200,000-point
grid, poles of the closed loop's characteristic polynomial), and prints the crossover beside
the reference's and the old one, their ratio, and the distribution (worst, median) per split.

    python bench/tune.py                 # every case (held-out and test splits)
    python bench/tune.py --split heldout
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np
from scipy import signal

sys.path.insert(0, str(Path(__file__).resolve().parent))
import tune_reference as ref  # noqa: E402  (the independent evaluator, no optnano code)

from optnano.plants import plant_from_dict  # noqa: E402
from optnano.tune import Constraints, tune  # noqa: E402

warnings.filterwarnings("ignore")
DATA = Path(__file__).resolve().parents[1] / "tests" / "data" / "tune_reference.json"


def independent_check(case: dict[str, Any], sos: np.ndarray) -> dict[str, Any]:
    """Margins at every crossing and stability of the written sections, without optnano."""
    ev = ref.Evaluator(case["model"], case["ts_s"], 0.0, 0.0, n=200000)
    _, C = signal.sosfreqz(sos, worN=ev.w * case["ts_s"])
    L = C * ev.P
    a = np.log(np.abs(L))
    gc = np.nonzero(np.sign(a[:-1]) != np.sign(a[1:]))[0]
    pms = [float(np.degrees(abs(np.angle(-L[i])))) for i in gc]
    im = L.imag
    pc = np.nonzero((np.sign(im[:-1]) != np.sign(im[1:])) & (L.real[:-1] < 0))[0]
    gms = [abs(float(-20 * np.log10(abs(L[i])))) for i in pc]
    if L.real[-1] < 0:
        gms.append(abs(float(-20 * np.log10(abs(L[-1])))))
    z, p, k = signal.sos2zpk(sos)
    char = np.polyadd(np.polymul(np.real(np.poly(p)), ev.den_p),
                      np.polymul(k * np.real(np.poly(z)), ev.num_p))
    stable = bool(np.max(np.abs(np.roots(char))) < 1 - 1e-9)
    ok = stable and min(gms, default=99) >= case["gm_db"] - 0.02 and min(pms, default=99) >= case["pm_deg"] - 0.05
    return {"crossover_hz": float(ev.w[gc[0]] / (2 * np.pi)) if gc.size else float("nan"),
            "gm_db": min(gms, default=float("inf")), "pm_deg": min(pms, default=float("inf")),
            "stable": stable, "ok": ok}


def run_case(case: dict[str, Any], repeat: int) -> dict[str, Any]:
    plant = plant_from_dict(case["model"])
    cons = Constraints(case["gm_db"], case["pm_deg"])
    times, cpu, r = [], [], None
    for _ in range(repeat):
        t, c = time.perf_counter(), time.process_time()
        r = tune([plant], "lag-lead", cons, ts_s=case["ts_s"])
        times.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    assert r is not None and r.discrete is not None
    chk = independent_check(case, r.discrete.sos)
    return {"hz": float(r.objective_value), "time_s": statistics.median(times),
            "first_s": times[0], "cpu_s": statistics.median(cpu), "check": chk, "at_bounds": r.info.get("at_bounds", [])}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--split", choices=["all", "heldout", "test"], default="all")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    data = json.loads(DATA.read_text())
    cases = [c for c in data["cases"] if args.split in ("all", c["split"])]
    print(f"reference: {data['method']}; seed {data['seed']}, popsize {data['popsize']}, "
          f"maxiter {data['maxiter']}")
    head = (f"{'case':>18s} {'split':>8s} {'ref Hz':>8s} {'old Hz':>8s} {'new Hz':>8s} "
            f"{'new/ref':>8s} {'old/ref':>8s} {'time s':>7s} {'cpu s':>6s} {'1st s':>6s} {'indep. check':>28s}")
    print(head)
    ratios: dict[str, list[float]] = {}
    for c in cases:
        res = run_case(c, args.repeat)
        rh = c["reference"]["crossover_hz_grid"]
        old = c["old_optnano_hz"] or 0.0
        ratio = res["hz"] / rh if rh > 0 else float("nan")
        ratios.setdefault(c["split"], []).append(ratio)
        ratios.setdefault("old " + c["split"], []).append(old / rh if rh > 0 else float("nan"))
        chk = res["check"]
        note = (f"{chk['crossover_hz']:7.2f} Hz GM {chk['gm_db']:5.2f} PM {chk['pm_deg']:5.2f}"
                + ("" if chk["ok"] else " FAIL"))
        print(f"{c['name']:>18s} {c['split']:>8s} {rh:8.2f} {old:8.2f} {res['hz']:8.2f} "
              f"{ratio:8.3f} {old / rh:8.3f} {res['time_s']:7.2f} {res['cpu_s']:6.2f} {res['first_s']:6.2f} {note:>28s}"
              + (f"  on bounds: {', '.join(b['parameter'] + ' ' + b['bound'] for b in res['at_bounds'])}"
                 if res["at_bounds"] else ""))
    print()
    for split, vals in ratios.items():
        print(f"{split:>14s}: crossover / reference  worst {min(vals):.3f}  median "
              f"{statistics.median(vals):.3f}  ({sum(v >= 0.97 for v in vals)} of {len(vals)} >= 0.97)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

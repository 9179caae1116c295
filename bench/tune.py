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

Then the PID tuner against its own stored reference (``tests/data/tune_reference_pid.json``,
written by ``bench/tune_reference_pid.py``: differential evolution over the whole PID family),
side by side, then the lag-lead+notch tuner (one notch) against its stored reference
(``tests/data/tune_reference_notch.json``, written by ``bench/tune_reference_notch.py``:
differential evolution over the whole lag-lead family times a notch anywhere), and the speed
targets (a single plant under 1 s, two plants under 2 s) over every
single-plant run, and the XY seed's model at y = 0 alone (max-crossover beside min-noise at 120 Hz) and with
y = 5 mm (two plants).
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
from optnano.tune.structures import make_structure  # noqa: E402

warnings.filterwarnings("ignore")
DATA = Path(__file__).resolve().parents[1] / "tests" / "data" / "tune_reference.json"
DATA_PID = DATA.with_name("tune_reference_pid.json")
DATA_NOTCH = DATA.with_name("tune_reference_notch.json")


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


def run_case(case: dict[str, Any], repeat: int, structure: str = "lag-lead") -> dict[str, Any]:
    plant = plant_from_dict(case["model"])
    cons = Constraints(case["gm_db"], case["pm_deg"])
    times, cpu, r = [], [], None
    for _ in range(repeat):
        t, c = time.perf_counter(), time.process_time()
        r = tune([plant], structure, cons, ts_s=case["ts_s"])
        times.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    assert r is not None and r.discrete is not None
    chk = independent_check(case, r.discrete.sos)
    return {"hz": float(r.objective_value), "time_s": statistics.median(times),
            "first_s": times[0], "cpu_s": statistics.median(cpu), "check": chk, "at_bounds": r.info.at_bounds}


def xy_cases(repeat: int) -> list[dict[str, Any]]:
    """The XY seed's 5-DOF model (``problems/xy_stage.yaml``) at GM 12.9 dB / PM 37.2 deg, 5 kHz:
    y = 0 alone (max-crossover, and min-noise at 120 Hz, whose verified crossover max-crossover
    must reach: issue 7's local optimum) and y = 0 with y = 5 mm (two plants)."""
    from optnano.problem import load_problem

    y0, y5 = (plant_from_dict(p.to_dict()) for p in load_problem("xy_stage").plants())
    runs = [("xy y=0", [y0], "max-crossover", None), ("xy y=0 min-noise", [y0], "min-noise", 120.0),
            ("xy y=0 + y=5mm", [y0, y5], "max-crossover", None)]
    out = []
    for name, plants, obj, bw in runs:
        times, cpu, r = [], [], None
        for _ in range(repeat):
            t, c = time.perf_counter(), time.process_time()
            r = tune(plants, "lag-lead", Constraints(12.9, 37.2, bandwidth_hz=bw), ts_s=2e-4,
                     objective=obj)
            times.append(time.perf_counter() - t)
            cpu.append(time.process_time() - c)
        assert r is not None
        out.append({"name": name, "plants": len(plants), "objective": obj,
                    "hz": min(m.crossover_hz for m in r.margins), "time_s": statistics.median(times),
                    "cpu_s": statistics.median(cpu), "first_s": times[0]})
    return out


def print_targets(single: list[dict[str, Any]], xy: list[dict[str, Any]]) -> None:
    """The speed targets (single plant < 1 s, two plants < 2 s) and the XY rows."""
    print()
    if xy:
        print(f"{'XY case':>18s} {'plants':>6s} {'objective':>14s} {'crossover':>10s} "
              f"{'time s':>7s} {'cpu s':>6s} {'1st s':>6s}")
    for r in xy:
        print(f"{r['name']:>18s} {r['plants']:6d} {r['objective']:>14s} {r['hz']:9.2f}  "
              f"{r['time_s']:7.2f} {r['cpu_s']:6.2f} {r['first_s']:6.2f}")
    ones = single + [r for r in xy if r["plants"] == 1]
    for key, label in (("cpu_s", "CPU"), ("time_s", "wall"), ("first_s", "first-call wall")):
        v = [r[key] for r in ones]
        if not v:
            break
        print(f"single plant, {label:>15s}: median {statistics.median(v):.2f} s, worst {max(v):.2f} s, "
              f"{sum(x < 1.0 for x in v)} of {len(v)} under 1 s")
    for r in (r for r in xy if r["plants"] == 2):
        print(f"two plants ({r['name']}): CPU {r['cpu_s']:.2f} s, wall {r['time_s']:.2f} s, "
              f"first call {r['first_s']:.2f} s (target < 2 s)")
    if not xy:
        return
    quiet = next(r for r in xy if r["objective"] == "min-noise")
    best = next(r for r in xy if r["name"] == "xy y=0")
    print(f"xy y=0: max-crossover {best['hz']:.2f} Hz against min-noise's verified "
          f"{quiet['hz']:.2f} Hz under the same margins (was 104.6 against 131.6 Hz)")


def family_table(repeat: int, split: str, path: Path, structure: str, label: str
                 ) -> list[dict[str, Any]]:
    """``structure`` against its stored reference ``path`` (differential evolution over the
    structure's whole family, no optnano code), side by side; ``label`` names the table."""
    if not path.exists():
        print(f"\n(no {path.name}: run python bench/{path.stem}.py)")
        return []
    data = json.loads(path.read_text())
    print(f"\n{label} reference: {data['method']}; seed {data['seed']}, popsize {data['popsize']}, "
          f"maxiter {data['maxiter']}; {data['runs']}")
    print(f"{'case':>18s} {'split':>8s} {'ref Hz':>8s} {'new Hz':>8s} {'new/ref':>8s} {'time s':>7s} "
          f"{'cpu s':>6s} {'1st s':>6s} {'indep. check':>28s}")
    ratios: dict[str, list[float]] = {}
    out = []
    for c in (c for c in data["cases"] if split in ("all", c["split"])):
        res = run_case(c, repeat, structure)
        out.append(res)
        rh = c["reference"]["crossover_hz_grid"]
        ratio = res["hz"] / rh
        ratios.setdefault(c["split"], []).append(ratio)
        chk = res["check"]
        note = (f"{chk['crossover_hz']:7.2f} Hz GM {chk['gm_db']:5.2f} PM {chk['pm_deg']:5.2f}"
                + ("" if chk["ok"] else " FAIL"))
        print(f"{c['name']:>18s} {c['split']:>8s} {rh:8.2f} {res['hz']:8.2f} {ratio:8.3f} "
              f"{res['time_s']:7.2f} {res['cpu_s']:6.2f} {res['first_s']:6.2f} {note:>28s}"
              + (f"  on bounds: {', '.join(b['parameter'] + ' ' + b['bound'] for b in res['at_bounds'])}"
                 if res["at_bounds"] else ""))
    for sp, vals in ratios.items():
        print(f"{label + ' ' + sp:>14s}: crossover / reference  worst {min(vals):.3f}  median "
              f"{statistics.median(vals):.3f}  ({sum(v >= 0.97 for v in vals)} of {len(vals)} >= 0.97)")
    cpu = [r["cpu_s"] for r in out]
    if cpu:
        print(f"{label:>14s}: CPU s per case  median {statistics.median(cpu):.2f}  worst {max(cpu):.2f}")
    return out


def lag_lead_table(repeat: int, split: str) -> list[dict[str, Any]]:
    """The lag-lead tuner against ``tests/data/tune_reference.json``, beside the old result."""
    data = json.loads(DATA.read_text())
    cases = [c for c in data["cases"] if split in ("all", c["split"])]
    print(f"reference: {data['method']}; seed {data['seed']}, popsize {data['popsize']}, "
          f"maxiter {data['maxiter']}")
    head = (f"{'case':>18s} {'split':>8s} {'ref Hz':>8s} {'old Hz':>8s} {'new Hz':>8s} "
            f"{'new/ref':>8s} {'old/ref':>8s} {'time s':>7s} {'cpu s':>6s} {'1st s':>6s} {'indep. check':>28s}")
    print(head)
    ratios: dict[str, list[float]] = {}
    single: list[dict[str, Any]] = []
    for c in cases:
        res = run_case(c, repeat)
        single.append(res)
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
    for sp, vals in ratios.items():
        print(f"{sp:>14s}: crossover / reference  worst {min(vals):.3f}  median "
              f"{statistics.median(vals):.3f}  ({sum(v >= 0.97 for v in vals)} of {len(vals)} >= 0.97)")
    return single


def pid_table(repeat: int, split: str) -> list[dict[str, Any]]:
    """The PID tuner against ``tests/data/tune_reference_pid.json`` (bench/tune_reference_pid.py:
    differential evolution over the whole PID family, no optnano code), side by side."""
    return family_table(repeat, split, DATA_PID, "pid", "pid")


def notch_table(repeat: int, split: str) -> list[dict[str, Any]]:
    """The lag-lead+notch tuner (one notch) against ``tests/data/tune_reference_notch.json``
    (bench/tune_reference_notch.py: differential evolution over the whole lag-lead family times
    a notch anywhere, no optnano code), side by side."""
    return family_table(repeat, split, DATA_NOTCH, "lag-lead+notch", "notch")


DATA_COMPOSE = DATA.with_name("tune_reference_compose.json")


def compose_table(repeat: int, defaults: bool = False) -> list[dict[str, Any]]:
    """Compositions against ``tests/data/tune_reference_compose.json``
    (bench/tune_reference_compose.py: differential evolution over the whole composition, no
    optnano code): crossover, ratio, CPU seconds per plant (``time.process_time``, the median of
    ``repeat`` runs in one process; the first run of the process also pays its imports, shown
    apart; and the fastest of them, the tuner's own cost when nothing else took the core), and
    the speed target: a single plant under 1 s of CPU for compositions of up to 8
    parameters.  The machine's load is printed beside them (wall time on a shared machine is
    contention, CPU time is the tuner's own cost).  ``defaults``: each case tuned with the
    command line's default engineer's bounds too (the integral corner and |S| at f_c / 20,
    docs/default-objective.md; the design-bound path: no local NLP), its crossover against
    the margin-only reference (the bounds' cost) and its CPU time."""
    import os

    from optnano.tune.design import ENGINEER_DEFAULTS, DesignBounds

    eng = DesignBounds(min_integral_corner=ENGINEER_DEFAULTS.integral_corner,
                       max_lf_sensitivity_db=ENGINEER_DEFAULTS.lf_sensitivity_db)

    data = json.loads(DATA_COMPOSE.read_text())
    print(f"compositions: {data['method']}")
    print(f"{'case':>18s} {'composition':>30s} {'params':>6s} {'ref Hz':>8s} {'optnano':>8s} "
          f"{'ratio':>6s} {'cpu s':>6s} {'1st cpu':>7s} {'wall s':>6s} {'indep. check':>28s}")
    rows = []
    for c, comp, rec, design in ((c, comp, rec, d) for c in data["cases"]
                                 for comp, rec in c["reference"].items()
                                 for d in ([None, eng] if defaults else [None])):
        times, cpu, r = [], [], None
        for _ in range(repeat):
            t, p0 = time.perf_counter(), time.process_time()
            r = tune([plant_from_dict(c["model"])], comp, Constraints(c["gm_db"], c["pm_deg"]),
                     ts_s=c["ts_s"], design=design)
            times.append(time.perf_counter() - t)
            cpu.append(time.process_time() - p0)
        assert r is not None and r.discrete is not None
        ratio = r.objective_value / rec["crossover_hz"]
        chk = independent_check(c, r.discrete.sos)
        note = (f"{chk['crossover_hz']:7.2f} Hz GM {chk['gm_db']:5.2f} PM {chk['pm_deg']:5.2f}"
                + ("" if chk["ok"] else " FAIL"))
        label = comp + (" [defaults]" if design is not None else "")
        rows.append({"ratio": ratio, "cpu_s": statistics.median(cpu), "cpu_min_s": min(cpu),
                     "ok": chk["ok"],
                     "case": f"{c['name']} {label}", "defaults": design is not None})
        print(f"{c['name']:>18s} {label:>30s} {len(make_structure(comp).names):6d} "
              f"{rec['crossover_hz']:8.2f} {r.objective_value:8.2f} {ratio:6.3f} "
              f"{statistics.median(cpu):6.2f} {cpu[0]:7.2f} {statistics.median(times):6.2f} {note:>28s}")
    plain = [x for x in rows if not x["defaults"]]
    vals = [x["ratio"] for x in plain]
    print(f"  compositions: crossover / reference worst {min(vals):.3f} median "
          f"{statistics.median(vals):.3f} ({sum(v >= 0.97 for v in vals)} of {len(vals)} >= 0.97; "
          f"{sum(x['ok'] for x in rows)} of {len(rows)} pass the independent check)")
    for what, sel in (("margins only", plain), ("the default bounds", [x for x in rows if x["defaults"]])):
        if not sel:
            continue
        cpus = [x["cpu_s"] for x in sel]
        worst = max(sel, key=lambda x: x["cpu_s"])
        print(f"  single plant, {what}, CPU per plant (process_time, median of {repeat} runs): "
              f"median over plants {statistics.median(cpus):.2f} s, worst {worst['cpu_s']:.2f} s "
              f"({worst['case']}), {sum(v < 1.0 for v in cpus)} of {len(cpus)} under 1 s")
        fastest = [x["cpu_min_s"] for x in sel]
        print(f"    the fastest of each plant's {repeat} runs (the tuner's own cost when nothing "
              f"else takes the core): worst {max(fastest):.2f} s, "
              f"{sum(v < 1.0 for v in fastest)} of {len(fastest)} under 1 s")
    print(f"  load average {', '.join(f'{v:.1f}' for v in os.getloadavg())} on {os.cpu_count()} cores")
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--split", choices=["all", "heldout", "test"], default="all")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--no-pid", dest="pid", action="store_false",
                    help="skip the PID table (against tests/data/tune_reference_pid.json)")
    ap.add_argument("--no-notch", dest="notch", action="store_false",
                    help="skip the lag-lead+notch table (against tests/data/tune_reference_notch.json)")
    ap.add_argument("--no-lag-lead", dest="lag_lead", action="store_false",
                    help="skip the lag-lead table (against tests/data/tune_reference.json)")
    ap.add_argument("--no-xy", dest="xy", action="store_false",
                    help="skip the XY seed's rows (y = 0 alone, y = 0 with y = 5 mm)")
    ap.add_argument("--compose", action="store_true",
                    help="only the compositions' table (against tests/data/tune_reference_compose.json)")
    ap.add_argument("--with-defaults", action="store_true",
                    help="with --compose: each case also tuned with the default engineer's bounds")
    args = ap.parse_args()
    if args.compose:
        compose_table(args.repeat, args.with_defaults)
        return 0
    single = lag_lead_table(args.repeat, args.split) if args.lag_lead else []
    pid = pid_table(args.repeat, args.split) if args.pid else []
    if args.notch:  # its own CPU line: it tunes the plain lag-lead first (not in the targets)
        notch_table(args.repeat, args.split)
    print_targets(single + pid, xy_cases(args.repeat) if args.xy else [])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

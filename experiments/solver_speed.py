"""Solver speed: medians of repeated solves, the ratios the issue targets, the warm-started season
and solve time against N.

    python experiments/solver_speed.py [--quick] [--out DIR]

From one run: medians over >= 5 repeats (after one untimed warm-up) at N = 120 on five
coil-bound days of the emulated season for the closed form, bisection, Ipopt (fixed and
shaping, cold and warm-started from the previous day), shaping bisection (fewer repeats),
sca and sqpmethod (shaping sqpmethod once, in a child process with a time cap); the ratios
bisection / Ipopt; the warm-started shaping season of July-August 2025; solve time against
N = 30 ... 1440 with the fitted exponent. Writes speed.json, speed.md, CSV tables and
figures/scaling.png into DIR (default results/solver_speed/). The logic lives in
:mod:`tescharge.studies.solver_benchmark`.
"""
from __future__ import annotations

import argparse
import logging
import math
from pathlib import Path

from tescharge.studies.solver_benchmark import TARGET_LABELS, run_speed


def _f(x, spec=".4g"):
    return "n/a" if x is None or math.isnan(x) else format(x, spec)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="two days, fewer repeats and N values (same code)")
    parser.add_argument("--out", type=Path, default=Path("results/solver_speed"), metavar="DIR",
                        help="output folder (default results/solver_speed/)")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    study = run_speed(args.out, quick=args.quick)
    s = study["summary"]
    print(f"days (N = 120): {', '.join(s['days'])}; medians over {s['repeats']} repeats after a warm-up "
          f"(shaping bisection: {s['slow_repeats']}); models: {s['models']}")
    print(f"\n{'mode':<8} {'variant':<26} {'wall [ms]':>10} {'solve_s [ms]':>12} {'iter':>5}  statuses")
    for _, r in study["variants"].iterrows():
        print(f"{r['mode']:<8} {r['variant']:<26} {_f(r['wall_s'] * 1e3, '.2f'):>10} {_f(r['solve_s'] * 1e3, '.2f'):>12} "
              f"{_f(r['iterations'], '.0f'):>5}  {r['statuses']}"
              + (f"  ({str(r['message'])[:90]})" if r["message"] else ""))
    print(f"\nseason ({s['season_days']} operating days of July-August, shaping, date order): "
          f"warm solve_s {s['season_warm_shaping_solve_s']:.3f} s, cold {s['season_cold_shaping_solve_s']:.3f} s, "
          f"warm from the latest optimal day {s['season_warm_last_optimal_shaping_solve_s']:.3f} s")
    print(f"\n{'mode':<8} {'N':>5} {'build [s]':>10} {'solve_s [s]':>12} {'iter':>5} {'rep':>4}  status")
    for _, r in study["scaling"].iterrows():
        print(f"{r['mode']:<8} {r['n_steps']:>5} {r['problem_build_s']:>10.3f} {_f(r['solve_s']):>12} "
              f"{_f(r['iterations'], '.0f'):>5} {r['repeats']:>4}  {r['status']}")
    print(f"\nexponent b (solve_s ~ N^b): fixed {_f(s['exponent_fixed'], '.3f')}, shaping "
          f"{_f(s['exponent_shaping'], '.3f')}")
    width = max(len(v) for v in TARGET_LABELS.values())
    print(f"\n{'figure':<{width}}  {'value':>8}  target")
    for k, label in TARGET_LABELS.items():
        met = s["meets_target"][k]
        verdict = "n/a" if met is None else ("met" if met else "MISSED")
        print(f"{label:<{width}}  {_f(s.get(k), '.3g'):>8}  {s['targets'][k]:<7} {verdict}")
    print(f"\nwrote {args.out}/speed.json, speed.md, CSV tables and figures/ in {s['wall_s']:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

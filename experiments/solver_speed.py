"""Solver speed: medians of repeated solves, the ratios the issue targets, the warm-started season
and solve time against N.

    python experiments/solver_speed.py [--quick] [--out DIR]

From one run: medians over >= 5 repeats (after one untimed warm-up) at N = 120 on five
coil-bound days of the emulated season for the closed form, bisection, Ipopt (fixed and
shaping, cold and warm-started from the previous day), shaping bisection (fewer repeats),
sca and sqpmethod (shaping sqpmethod once, in a child process with a time cap); the five days
at N = 40 and 120 (the horizon exponent); every mode's season of the 43 operating days of
July-August 2025, cold and warm, serial and on two forked workers; the answers of every way a
day was solved against its serial cold Ipopt answer; solve time against N = 30 ... 1440 with
the fitted exponent. Prints the table of the issue's targets (value, target, met) and writes
speed.json, speed.md, CSV tables and figures/scaling.png into DIR (default
results/solver_speed/). The compiled NLP functions are waited for before any clock starts
(``TESCHARGE_JIT=wait`` unless set). The logic lives in :mod:`tescharge.studies.solver_speed`.
"""
from __future__ import annotations

import argparse
import logging
import math
import os
from pathlib import Path

from tescharge.reporting import number
from tescharge.studies.solver_speed import run_speed, target_rows


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="two days, fewer repeats and N values (same code)")
    parser.add_argument("--out", type=Path, default=Path("results/solver_speed"), metavar="DIR",
                        help="output folder (default results/solver_speed/)")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    os.environ.setdefault("TESCHARGE_JIT", "wait")
    study = run_speed(args.out, quick=args.quick)
    s = study["summary"]
    print(f"days (N = 120): {', '.join(s['days'])}; medians over {s['repeats']} repeats after a warm-up "
          f"(shaping bisection: {s['slow_repeats']}); models: {s['models']}; compiled functions: {s['jit']}")
    print(f"\n{'mode':<8} {'variant':<26} {'wall [ms]':>10} {'solve_s [ms]':>12} {'iter':>5}  statuses")
    for _, r in study["variants"].iterrows():
        print(f"{r['mode']:<8} {r['variant']:<26} {number(r['wall_s'] * 1e3, '.2f'):>10} {number(r['solve_s'] * 1e3, '.2f'):>12} "
              f"{number(r['iterations'], '.0f'):>5}  {r['statuses']}"
              + (f"  ({str(r['message'])[:90]})" if r["message"] else ""))
    print(f"\nseasons ({len(s['season'])} operating days of July-August, date order, Ipopt; wall time of the solves)")
    print(f"{'mode':<8} {'start':<5} {'workers':>7} {'wall [s]':>9} {'solve_s [s]':>12} {'iter':>6}  "
          f"optimal/infeasible/failed")
    for _, r in study["seasons"].iterrows():
        print(f"{r['mode']:<8} {'warm' if r['warm'] else 'cold':<5} {r['workers']:>7} {number(r['wall_s'], '.3f'):>9} "
              f"{number(r['solve_s_sum'], '.3f'):>12} {r['iterations']:>6}  {r['optimal']}/{r['infeasible']}/{r['failed']}")
    print(f"\nhorizon N = 40 -> 120 (median over the days): shaping {number(s.get('shaping_N40_solve_s_median', math.nan) * 1e3, '.1f')}"
          f" -> {number(s.get('shaping_N120_solve_s_median', math.nan) * 1e3, '.1f')} ms "
          f"({number(s.get('shaping_N40_iterations_median'), '.0f')} -> {number(s.get('shaping_N120_iterations_median'), '.0f')} "
          f"iterations), fixed exponent {number(s.get('exponent_fixed_40_120'), '.3f')}")
    print(f"\n{'mode':<8} {'N':>5} {'build [s]':>10} {'solve_s [s]':>12} {'iter':>5} {'rep':>4}  status")
    for _, r in study["scaling"].iterrows():
        print(f"{r['mode']:<8} {r['n_steps']:>5} {r['problem_build_s']:>10.3f} {number(r['solve_s'], '.4g'):>12} "
              f"{number(r['iterations'], '.0f'):>5} {r['repeats']:>4}  {r['status']}")
    print(f"\nfitted exponent b (solve_s ~ N^b, N = 30 ...): fixed {number(s['exponent_fixed'], '.3f')}, shaping "
          f"{number(s['exponent_shaping'], '.3f')}")
    rows = target_rows(s)
    width = max(len(r[0]) for r in rows)
    print(f"\n{'figure':<{width}}  {'value':>9}  target")
    for label, value, target, verdict in rows:
        print(f"{label:<{width}}  {value:>9}  {target:<8} {verdict.upper() if verdict == 'missed' else verdict}")
    if s.get("answers_status_changes"):
        print(f"status changes: {', '.join(s['answers_status_changes'])}")
    print(f"\nwrote {args.out}/speed.json, speed.md, CSV tables and figures/ in {s['wall_s']:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

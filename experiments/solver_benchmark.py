"""Solver benchmark: every method on every operating day of July-August 2025 and every mode.

    python experiments/solver_benchmark.py [--quick] [--out DIR]

Failures first, then iterations and time, accuracy against the best answer per day and mode,
solver versions and options, Dolan-Moré performance profiles, warm against cold starts and
solve time against N. Writes CSV/Parquet tables, figures/, summary.json and summary.md into
DIR (default results/solver_benchmark/). The logic lives in
:mod:`tescharge.studies.solver_benchmark` (``run``).
"""
from __future__ import annotations

import argparse
import logging
from pathlib import Path

from tescharge.reporting import number
from tescharge.studies.solver_benchmark import run


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="four days, one repeat, fewer N values (same code)")
    parser.add_argument("--out", type=Path, default=Path("results/solver_benchmark"), metavar="DIR",
                        help="output folder (default results/solver_benchmark/)")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    s = run(args.out, quick=args.quick)
    print(f"{s['n_days']} days, models: {s['models']}")
    print(f"\nfailures (status != optimal, incl. certified infeasible): {s['failure_rows']} rows")
    for k, n in s["failures"].items():
        print(f"  {k:<22} {n}")
    print(f"\n{'mode/method':<22} {'opt':>4} {'inf':>4} {'fail':>4} {'correct':>8} {'iter':>5} {'wall [ms]':>10} "
          f"{'max|dT0| [K]':>13}")
    for k, m in s["methods"].items():
        wall = None if m["wall_s_median"] is None else m["wall_s_median"] * 1e3
        print(f"{k:<22} {m['optimal']:>4} {m['infeasible']:>4} {m['failed']:>4} "
              f"{m['correct']:>4}/{m['problems']:<3} {number(m['iterations_median'], '.0f'):>5} {number(wall, '.2f'):>10} "
              f"{number(m['abs_dt0_k_max'], '.2e'):>13}")
    print("\nwarm vs cold (Ipopt): " + "; ".join(f"{k} sum solve_s {v['solve_s_sum']:.3f} s"
                                              for k, v in s["warm_cold"].items()))
    print("exponent b (solve_s ~ N^b): " + ", ".join(f"{k} {number(v, '.3g')}" for k, v in s["scaling_exponent"].items()))
    print(f"\nwrote {args.out}/summary.json, summary.md, tables and figures/ in {s['wall_s']:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

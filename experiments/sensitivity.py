"""Sensitivity of tonight's charge: one-at-a-time sweeps (tornado), NLP derivatives against finite
differences, and Sobol indices.

    python experiments/sensitivity.py [--quick] [--out DIR] [--scheduler tcp://HOST:PORT] [--workers N]

Sweeps the Settings fields, the zone setpoint and the conventional setpoint one at a time over
representative July-August days (fixed and shaping mode, Ipopt), compares the NLP's parametric
derivatives with central finite differences, and computes first-order and total Sobol indices of
the fixed mode's charge with SALib. Writes oat.csv, oat_days.csv, derivatives.csv, sobol.csv,
sobol_samples.csv, tornado.png, sobol.png, summary.json and summary.md into DIR (default
results/sensitivity/). The evaluations run in this process, on a Dask scheduler
(--scheduler) or on a local cluster of N worker processes (--workers), with identical results.
The logic lives in :mod:`tescharge.studies.sensitivity`.
"""
from __future__ import annotations

import argparse
import logging
from pathlib import Path

from tescharge.studies.sensitivity import run


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="2 days at a 15-min step, Sobol N = 16")
    parser.add_argument("--out", type=Path, default=Path("results/sensitivity"), metavar="DIR",
                        help="output folder (default results/sensitivity/)")
    parser.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                        help="run the evaluations on this Dask scheduler")
    parser.add_argument("--workers", type=int, default=None, metavar="N",
                        help="run the evaluations on a local Dask cluster of N processes")
    args = parser.parse_args(argv)
    if args.scheduler and args.workers:
        parser.error("give --scheduler or --workers, not both")
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    doc = run(args.out, quick=args.quick, scheduler=args.scheduler, workers=args.workers)
    for mode, b in doc["base"].items():
        print(f"base {mode:<8} T0* {b['t0_mean_c']:.3f} °C, gain {b['gain_k']:+.3f} K")
    print("\none at a time (fixed mode): gain low .. high [K], dT0*/dθ NLP vs FD")
    for r in doc["derivatives"]:
        if r["mode"] == "fixed":
            d = "n/a" if r["derivative"] is None else f"{r['derivative']:.5g}"
            fd = "n/a" if r["fd_slope"] is None else f"{r['fd_slope']:.5g}"
            rel = "n/a" if r["rel_diff"] is None else f"{r['rel_diff']:.1e}"
            print(f"  {r['parameter']:<16} {r['gain_low_k']:+.3f} .. {r['gain_high_k']:+.3f}   {d:>10} {fd:>10} {rel}")
    print("\nSobol (mean fixed-mode T0*): S1 / ST")
    for r in sorted(doc["sobol"]["indices"], key=lambda r: -r["ST"]):
        print(f"  {r['parameter']:<16} {r['S1']:.3f} ± {r['S1_conf']:.3f}   {r['ST']:.3f} ± {r['ST_conf']:.3f}")
    print(f"\nwrote {args.out}/ ({', '.join(doc['files'])}) in {doc['wall_s']:.1f} s ({doc['executor']})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Benchmark: a 92-day cooling season (July-September) of the virtual building at its 1-min step.

    python benchmarks/bench_emulator.py [--repeats 3] [--days 92] [--weather seoul-tmyx]

Prints the median (and min/max) wall time over the repeats of each stage —
weather loading at 1 min, the emulation itself (time loop, hidden truths, BAS
preprocessing), writing Parquet — the time per simulated step, the speed against
real time, and the target (<= 60 s for the season on a 2-core machine).
"""
from __future__ import annotations

import argparse
import os
import platform
import statistics
import tempfile
import time
from pathlib import Path

import pandas as pd

from tescharge.emulator import emulate
from tescharge.weather import load_weather

TARGET_S = 60.0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=3, help="runs to take the median of (default 3)")
    ap.add_argument("--days", type=int, default=92, help="season length from July 1 (default 92)")
    ap.add_argument("--spinup-days", type=int, default=7, help="spin-up days before July 1 (default 7)")
    ap.add_argument("--weather", default="seoul-tmyx")
    args = ap.parse_args(argv)
    start = pd.Timestamp("2025-07-01") if args.weather != "seoul-2018" else pd.Timestamp("2018-07-01")
    end = start + pd.Timedelta(days=args.days - 1)
    first = start - pd.Timedelta(days=args.spinup_days)
    times = {"weather": [], "emulate": [], "parquet": [], "total": []}
    steps = None
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        w = load_weather(args.weather, step_min=1, start=first, end=end)
        t1 = time.perf_counter()
        r = emulate(w, 6.0, spinup_days=args.spinup_days)
        t2 = time.perf_counter()
        with tempfile.TemporaryDirectory() as tmp:
            r.to_parquet(Path(tmp) / "season.parquet")
        t3 = time.perf_counter()
        times["weather"].append(t1 - t0)
        times["emulate"].append(t2 - t1)
        times["parquet"].append(t3 - t2)
        times["total"].append(t3 - t0)
        steps = len(w)
    print(f"emulator benchmark: {args.days} days from {start.date()} + {args.spinup_days} spin-up days, "
          f"{steps} steps of 1 min, {args.repeats} repeats")
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()}")
    print(f"{'stage':<10} {'median [s]':>11} {'min [s]':>9} {'max [s]':>9}")
    for k, v in times.items():
        print(f"{k:<10} {statistics.median(v):>11.2f} {min(v):>9.2f} {max(v):>9.2f}")
    med = statistics.median(times["emulate"])
    print(f"per step: {1e6 * med / steps:.0f} us; {steps * 60.0 / med:.0f}x faster than real time")
    total = statistics.median(times["total"])
    verdict = "meets" if total <= TARGET_S else "MISSES"
    print(f"season total {total:.1f} s {verdict} the {TARGET_S:.0f} s target")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

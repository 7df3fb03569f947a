"""Realism report of the virtual building: one figure per subsystem and the season
figures next to the design's sizing targets (DESIGN.md §2).

    python experiments/emulator_report.py [--quick] [--out DIR] [--weather seoul-tmyx] [--seed 0]

Runs the emulator on July-August of the chosen weather (``--quick``: 1-7 July,
2 spin-up days) with the conventional 6 C charge and writes room.png,
ahu_coil.png, tank_layers.png, daily.png, potential_histogram.png,
season_figures.csv, summary.md and summary.json into DIR (default
results/emulator_report/).  The real tank's panel needs the shared data folder
(or $TESCHARGE_TES_PLANT_DIR); without it the panel is skipped and the summary
says so.  The logic lives in :mod:`tescharge.studies.emulator_report`.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from tescharge.studies.emulator_report import run_report


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="one week of July, 2 spin-up days (a smoke run)")
    parser.add_argument("--out", type=Path, default=Path("results/emulator_report"), metavar="DIR",
                        help="output folder (default results/emulator_report/)")
    parser.add_argument("--weather", default="seoul-tmyx",
                        help="seoul-tmyx (default), seoul-2018, a pvlib climate name, or an EPW path")
    parser.add_argument("--seed", type=int, default=0, help="emulator seed (default 0)")
    parser.add_argument("--progress", action="store_true", help="show the emulator's progress bar")
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    print(f"emulating {'one week' if args.quick else 'July-August'} on {args.weather} (seed {args.seed}) ...",
          flush=True)
    _, outputs = run_report(args.out, quick=args.quick, weather=args.weather, seed=args.seed,
                            progress=args.progress)
    print(outputs.table[["figure", "emulator", "target", "meets"]].to_string(index=False))
    for note in outputs.notes:
        print(f"note: {note}")
    print(f"wrote {len(outputs.files)} files to {outputs.out_dir} in {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())

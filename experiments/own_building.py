"""A new user's building end to end: the Seoul 2018 summer emulated and handed in as a BAS CSV, calibrated
with ``tescharge.calibrate``, every August day planned from a forecast file, the plans judged in closed loop
by the hidden truths.

    python experiments/own_building.py [--quick] [--out DIR]

Writes bas.csv, forecast.csv, models/, plans.csv, per_day.csv and summary.json into DIR (default
results/own_building/). The logic lives in :mod:`tescharge.studies.own_building`.
"""
from __future__ import annotations

import argparse
import logging
from pathlib import Path

from tescharge.studies.own_building import run, table_text


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="calibrate on 1 June-10 July, judge three days")
    parser.add_argument("--out", type=Path, default=Path("results/own_building"), metavar="DIR")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    doc = run(args.out, quick=args.quick)
    print(table_text(doc))
    print(f"\nwrote {args.out}/ in {doc['wall_s']:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

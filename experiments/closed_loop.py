"""Closed loop: each day's planned charge (and, for shaping, the planned room trajectory) applied
to the virtual building over July-August, judged against conventional charging (DESIGN.md §6,
study 3).

    python experiments/closed_loop.py [--quick] [--out DIR]

Cases: the typical year with the perfect and with the realistic (seeded) forecast, and the
Seoul 2018 heat-wave summer planned with the typical year's models; the oracle beside them
when tescharge.studies.oracle exists; the safety-saving frontier (robust margins scaled 0-2x)
for the perfect forecast. Writes per-day metrics, the comparison, figures (closed_loop.png,
frontier.png), frontier.csv, summary.json and summary.md into DIR (default results/closed_loop/).
``--quick``: four days, 15-min planning step, the perfect forecast only, a two-scale frontier.
The logic lives in :mod:`tescharge.studies.closed_loop_study`.
"""
from __future__ import annotations

import argparse
import logging
from pathlib import Path

from tescharge.studies.closed_loop_study import run, table_text


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="4 days, 15-min planning step, one case, two frontier scales")
    parser.add_argument("--out", type=Path, default=Path("results/closed_loop"), metavar="DIR",
                        help="output folder (default results/closed_loop/)")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    doc = run(args.out, quick=args.quick)
    print(table_text(doc))
    print(f"\nwrote {args.out}/ in {doc['wall_s']:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

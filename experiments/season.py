"""Season study: every operating day of July-August planned conventionally and in the fixed,
shaping and robust modes (DESIGN.md §6, study 2; the paper's Figs. 15 and 18).

    python experiments/season.py [--quick] [--out DIR] [--weather W]

Writes days.csv, records.csv, season_t0.png, potential.png, summary.json and summary.md into
DIR (default results/season/); per-day records under DIR/records/<digest>/ let a killed run
resume. ``--quick``: three operating days at a 15-min planning step. The logic lives in
:mod:`tescharge.studies.season`.
"""
from __future__ import annotations

import argparse
import logging
from pathlib import Path

from tescharge.studies.season import run, table_text


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="3 operating days at a 15-min step")
    parser.add_argument("--out", type=Path, default=Path("results/season"), metavar="DIR",
                        help="output folder (default results/season/)")
    parser.add_argument("--weather", default="seoul-tmyx", help="weather source (default seoul-tmyx)")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    doc = run(args.out, quick=args.quick, weather=args.weather)
    print(table_text(doc))
    print(f"\nwrote {args.out}/: days.csv, records.csv, {', '.join(doc['figures'])}, summary.json, summary.md "
          f"in {doc['wall_s']:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

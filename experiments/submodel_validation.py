"""Submodel validation: the paper's Tables 4-8 on the emulator's data, and each surrogate
against the emulator's hidden truths.

    python experiments/submodel_validation.py [--quick] [--out DIR]

Fits the four submodels (indoor RH, zone load, coil, TES) and the smooth coil-limit
surrogate on their calibration splits of the emulated July-September (BAS columns
only), scores them on their test splits and writes metrics.json, metrics.md,
figures/ and models/ into DIR (default results/submodel_validation/). The logic lives
in :mod:`tescharge.studies.submodel_validation`.
"""
from __future__ import annotations

import argparse
import logging
from pathlib import Path

from tescharge.studies.submodel_validation import LABELS, TARGETS, run


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="fewer figures (same fits and metrics)")
    parser.add_argument("--out", type=Path, default=Path("results/submodel_validation"), metavar="DIR",
                        help="output folder (default results/submodel_validation/)")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    doc = run(args.out, quick=args.quick)
    width = max(len(v) for v in LABELS.values())
    print(f"{'figure':<{width}}  {'tescharge':>10}  target")
    for key, label in LABELS.items():
        val = doc.get(key)
        lim = TARGETS.get(key)
        shown = "n/a" if val is None else f"{val:.3g}"
        verdict = "" if lim is None or val is None else ("meets" if val <= lim else "MISSES")
        print(f"{label:<{width}}  {shown:>10}  {'' if lim is None else f'<= {lim} {verdict}'}")
    print(f"\nwrote {args.out}/metrics.json, metrics.md, figures/ and models/ in {doc['wall_s']:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

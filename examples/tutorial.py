"""Tutorial: from a building's BAS export to tomorrow's charge, a parameter sweep and a method comparison.

    python examples/tutorial.py [--quick] [--out DIR]

Each step is what a researcher or an engineer does with their own building; the virtual building stands in
for it (its emulated summer written as a BAS CSV without the hidden truths). Read it top to bottom.

1. **A BAS export.** ``tescharge schema`` lists the points; here the emulator writes them.
2. **Calibrate** the four submodels (and the tank's load, the plate exchanger, the robust margins) from that
   file: ``tescharge.calibrate(file, building=..., out=DIR)``, or ``tescharge calibrate --bas FILE --out DIR``.
3. **Plan a day** from a day-ahead forecast file: ``tescharge.plan(date, models=DIR, forecast=FILE)``, or
   ``tescharge plan --models DIR --forecast FILE --date D --out PLAN``; the plan writes plan.json,
   trajectory.csv, setpoint.csv (for the BAS) and plan.png (for the operator).
4. **Sweep a parameter**: the same day with the forecast load scaled (``building.load_scale``), as a
   sensitivity study does.
5. **Compare methods** on the same day: the NLP (Ipopt), bisection on the forward simulation, the closed form
   and the convex twin (SCA, cvxpy + Clarabel): same charge to solver tolerance, different cost.

``--quick`` calibrates on six and a half weeks and sweeps three values (about a minute with a cold cache).
"""
from __future__ import annotations

import argparse
import logging
import time
from pathlib import Path

import pandas as pd

import tescharge
from tescharge.planning.datasets import emulated_season
from tescharge.planning.nameplate import EXAMPLE_FILE
from tescharge.planning.plan import write_plan
from tescharge.studies.own_building import write_forecast, write_user_bas

WEATHER = "seoul-tmyx"
DAY = "2026-07-15"  # a Wednesday: a typical year serves any year


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="shorter calibration, three sweep values")
    parser.add_argument("--out", type=Path, default=Path("results/tutorial"), metavar="DIR")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    out = args.out
    out.mkdir(parents=True, exist_ok=True)

    # 1. A BAS export: the emulated summer with its commissioning test of warm charges, truths dropped
    end = "2025-08-15" if args.quick else "2025-09-30"
    bas_csv = write_user_bas(emulated_season("2025-07-01", end, weather=WEATHER, commissioning=True),
                             out / "bas.csv")
    print(f"1. BAS export: {bas_csv} ({sum(1 for _ in open(bas_csv)) - 1} rows)")

    # 2. Calibrate from the file (the façade irradiance from the BAS's GHI at the nameplate's site)
    t = time.perf_counter()
    models = tescharge.calibrate(bas_csv, building=EXAMPLE_FILE, out=out / "models")
    chk = models.meta["checks"]
    print(f"2. calibrated in {time.perf_counter() - t:.1f} s on {chk['operating_days']} operating days; "
          f"robust margins {models.backoffs.outlet_k:.2f} K outlet, {models.backoffs.limit_k:.2f} K coil limit")

    # 3. Tomorrow's charge from a forecast file (here the typical year's hourly weather of that day)
    forecast = write_forecast(WEATHER, DAY, DAY, out / "forecast.csv")
    res = tescharge.plan(DAY, models=out / "models", forecast=forecast)
    paths = write_plan(res, out / "plan")
    print(f"3. {DAY}: charge tonight to {res.t0_c:.2f} °C ({res.status}, binding {res.binding}); wrote "
          + ", ".join(p.name for p in paths))

    # 4. A sweep: the forecast load scaled
    scales = (0.9, 1.0, 1.1) if args.quick else (0.8, 0.9, 1.0, 1.1, 1.2)
    rows = []
    for s in scales:
        r = tescharge.plan(DAY, models=models, forecast=forecast, overrides={"building.load_scale": s})
        rows.append({"load_scale": s, "t0_c": r.t0_c, "status": r.status, "binding": r.binding})
    sweep = pd.DataFrame(rows)
    sweep.to_csv(out / "sweep.csv", index=False)
    print("4. sweep of building.load_scale:\n" + sweep.to_string(index=False, float_format="%.3f"))

    # 5. Methods on the same day
    rows = []
    for method in ("ipopt", "bisection", "closed-form", "sca"):
        r = tescharge.plan(DAY, method=method, models=models, forecast=forecast)
        rows.append({"method": method, "t0_c": r.t0_c, "status": r.status, "iterations": r.iterations,
                     "solve_ms": 1e3 * r.solve_s})
    methods = pd.DataFrame(rows)
    methods.to_csv(out / "methods.csv", index=False)
    print("5. methods:\n" + methods.to_string(index=False, float_format="%.3f"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

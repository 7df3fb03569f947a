"""Benchmark: fitting the four submodels on six weeks of 5-min BAS data, and predicting one day.

    python benchmarks/bench_surrogates.py [--repeats 3] [--predict-repeats 20]

Fits each submodel (and the smooth coil-limit surrogate) on 1 July - 11 August of the
emulated summer (12,096 five-minute rows), then predicts one operating day of the test
period: the RH forecast, the zone model's room temperature and load, the coil limit
temperature at every step (hybrid and smooth), and the TES day. Prints medians (and
min/max) per stage and the totals against the targets (fit <= 60 s, one day <= 50 ms).
"""
from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

import numpy as np

from tescharge.planning.datasets import emulated_season
from tescharge.surrogates import coil as coil_mod
from tescharge.surrogates import humidity as hum_mod
from tescharge.surrogates import tes as tes_mod
from tescharge.surrogates import zone_load as zone_mod
from tescharge.surrogates.coil_limit import SmoothCoilLimit
from tescharge.surrogates.data import bas_view, select_days

FIT_TARGET_S = 60.0
DAY_TARGET_MS = 50.0


def _timed(fn, repeats):
    out, times = None, []
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return out, times


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=3, help="fits to take the median of (default 3)")
    ap.add_argument("--predict-repeats", type=int, default=20, help="day predictions (default 20)")
    args = ap.parse_args(argv)
    bas = bas_view(emulated_season())
    train = select_days(bas, "2025-07-01", "2025-08-11")
    day = select_days(bas, "2025-08-13", "2025-08-13")
    fit_t, models = {}, {}
    for name, make in (("humidity", hum_mod.IndoorHumidityModel), ("zone_load", zone_mod.ZoneLoadModel),
                       ("coil", coil_mod.HybridCoilModel), ("tes", tes_mod.TESModel)):
        models[name], fit_t[name] = _timed(lambda make=make: make().fit(train), args.repeats)
    models["smooth_coil"], fit_t["smooth_coil"] = _timed(
        lambda: SmoothCoilLimit().fit(coil=models["coil"]), args.repeats)

    on = day["fan_on"].to_numpy() == 1
    zone = models["zone_load"].predict(day)
    q_total = zone["q_req_kw"].to_numpy()[on] / models["coil"].shr
    t_ra = day["t_ra_c"].to_numpy()[on]
    rh = day["rh_ra_pct"].to_numpy()[on]
    tes_day = models["tes"].days(day)[0]
    stages = {
        "humidity forecast": lambda: models["humidity"].forecast(day),
        "zone predict": lambda: models["zone_load"].predict(day),
        "coil T_lim, hybrid": lambda: models["coil"].limit_temperature_c(q_total, t_ra, rh),
        "coil T_lim, smooth": lambda: models["smooth_coil"].limit_c(q_total, t_ra, rh),
        "tes day": lambda: models["tes"].simulate_day(tes_day["t0_c"], tes_day["q_kw"], tes_day["dt_s"]),
    }
    pred_t = {k: _timed(fn, args.predict_repeats)[1] for k, fn in stages.items()}

    print(f"submodel benchmark: fit on {len(train)} rows (6 weeks at 5 min), predict {int(on.sum())} operating "
          f"steps of 2025-08-13; {args.repeats} fits, {args.predict_repeats} predictions per stage")
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}")
    print(f"{'fit':<22} {'median [s]':>11} {'min [s]':>9} {'max [s]':>9}")
    for k, v in fit_t.items():
        print(f"{k:<22} {statistics.median(v):>11.2f} {min(v):>9.2f} {max(v):>9.2f}")
    fit_total = sum(statistics.median(v) for v in fit_t.values())
    print(f"{'total':<22} {fit_total:>11.2f}   target <= {FIT_TARGET_S:.0f} s: "
          f"{'meets' if fit_total <= FIT_TARGET_S else 'MISSES'}")
    print(f"{'predict one day':<22} {'median [ms]':>11} {'min [ms]':>9} {'max [ms]':>9}")
    for k, v in pred_t.items():
        print(f"{k:<22} {1e3 * statistics.median(v):>11.2f} {1e3 * min(v):>9.2f} {1e3 * max(v):>9.2f}")
    chain = ("humidity forecast", "zone predict", "coil T_lim, hybrid", "tes day")
    day_total = 1e3 * sum(statistics.median(pred_t[k]) for k in chain)
    smooth_total = 1e3 * sum(statistics.median(pred_t[k]) for k in chain if "hybrid" not in k) + \
        1e3 * statistics.median(pred_t["coil T_lim, smooth"])
    print(f"{'total (hybrid coil)':<22} {day_total:>11.2f}   target <= {DAY_TARGET_MS:.0f} ms: "
          f"{'meets' if day_total <= DAY_TARGET_MS else 'MISSES'}")
    print(f"{'total (smooth coil)':<22} {smooth_total:>11.2f}   target <= {DAY_TARGET_MS:.0f} ms: "
          f"{'meets' if smooth_total <= DAY_TARGET_MS else 'MISSES'}")
    assert np.isfinite(q_total).all()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""A new user's building, end to end: BAS export -> ``calibrate`` -> day-ahead plans -> judged by the truth.

The virtual building stands in for the user's: it is emulated over the Seoul 2018 summer (the record heat
wave) with a commissioning test of warm charges in June (:mod:`tescharge.planning.commissioning`), its hidden
``true_`` columns are dropped and the rest written as a user's CSV with the schema's names (no façade
irradiance: the calibration derives it from the BAS pyranometer's ``ghi_wm2``). The submodels are calibrated
from that file on June-July only (:func:`tescharge.planning.own_building.calibrate`, the shares of
:data:`~tescharge.surrogates.data.SPLIT_FRACTIONS` of those days), then every August operating day is
planned from the models folder and a day-ahead forecast file (the 2018 hourly weather, i.e. a perfect
forecast, written in the forecast schema) in the fixed and robust modes. The plans' charges are played on
the emulator over August (the same seed as conventional charging: common random numbers), and the closed
loop judges them against conventional charging by the hidden truths (:func:`tescharge.studies.closed_loop.compare`:
all-floor unmet minutes, minutes above the true coil limit, 5-min tolerance). Infeasible days are charged
conventionally; a weekend's night takes the following Monday's charge. No oracle is searched (it costs an
emulation per candidate charge and day); the saving is against conventional charging.

``quick``: calibration on 1 June - 10 July, three August days planned and judged.
"""
from __future__ import annotations

import json
import logging
import time
from pathlib import Path

import numpy as np
import pandas as pd

from ..emulator import CONVENTIONAL_CHARGE_C
from ..planning.datasets import emulated_season
from ..reporting import json_ready, number, text_table
from ..surrogates.data import TRUTH_PREFIX
from ..surrogates.zone_load import FACADE_COLUMNS
from .closed_loop import compare, day_metrics, run_strategy
from .closed_loop_study import applied_charges
from .season import operating_days

log = logging.getLogger("tescharge.studies")

WEATHER = "seoul-2018"
HISTORY = ("2018-06-01", "2018-07-31")
"""The BAS history the user hands in (calibration)."""
PLANNED = ("2018-08-01", "2018-08-31")
"""The days planned and judged."""
QUICK_HISTORY = ("2018-06-01", "2018-07-10")
QUICK_PLANNED = ("2018-08-21", "2018-08-23")
MODES = ("fixed", "robust")


def _iso(index: pd.DatetimeIndex) -> pd.Series:
    return pd.Series(index.strftime("%Y-%m-%dT%H:%M:%S%z")).str.replace(r"(\d\d)(\d\d)$", r"\1:\2", regex=True)


def write_user_bas(frame: pd.DataFrame, path: Path) -> Path:
    """The emulated frame as a user's BAS export: no truths, no façades, ``time`` in ISO 8601 with offset."""
    bas = frame.loc[:, [c for c in frame.columns if not c.startswith(TRUTH_PREFIX) and c not in FACADE_COLUMNS]]
    out = bas.reset_index()
    out["time"] = _iso(pd.DatetimeIndex(out["time"]))
    out.to_csv(path, index=False, float_format="%.4f")
    return path


def write_forecast(weather: str, first, last, path: Path) -> Path:
    """An hourly day-ahead forecast file (the weather itself) over ``first`` - 1 day .. ``last``."""
    from ..weather import load_weather

    w = load_weather(weather, step_min=60, start=pd.Timestamp(first) - pd.Timedelta(days=1), end=last)
    pd.DataFrame({"time": _iso(w.index), "t_oa_c": w["t_oa_c"].to_numpy(), "rh_oa_pct": w["rh_oa_pct"].to_numpy(),
                  "ghi_wm2": w["ghi_wm2"].to_numpy(), "p_oa_pa": w["p_oa_pa"].to_numpy()}).to_csv(path, index=False)
    return path


def run(out_dir="results/own_building", *, quick: bool = False, **_ignored) -> dict:
    """Run the study (module docstring); writes ``bas.csv``, ``forecast.csv``, ``models/``, ``plans.csv``,
    ``per_day.csv`` and ``summary.json`` into ``out_dir`` and returns the summary."""
    from ..planning.own_building import calibrate
    from ..planning.plan import plan

    t_wall = time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    history = QUICK_HISTORY if quick else HISTORY
    first, last = QUICK_PLANNED if quick else PLANNED
    log.info("emulating the user's building over %s..%s", *history)
    frame = emulated_season(*history, weather=WEATHER, commissioning=True)
    bas_csv = write_user_bas(frame, out / "bas.csv")
    t = time.perf_counter()
    models = calibrate(bas_csv, building=None, out=out / "models")
    calib_s = time.perf_counter() - t
    fc = write_forecast(WEATHER, first, last, out / "forecast.csv")

    days = [d.date() for d in pd.date_range(first, last)]
    ops = operating_days(days)
    rows = []
    for d in days:
        for mode in MODES:
            if not ops[d]:
                rows.append({"strategy": mode, "date": d, "operating": False, "status": "none", "t0_c": np.nan})
                continue
            r = plan(d, mode=mode, models=models, forecast=fc)
            rows.append({"strategy": mode, "date": d, "operating": True, "status": r.status, "t0_c": r.t0_c,
                         "binding": r.binding, "solve_s": r.solve_s})
    long = pd.DataFrame(rows)
    long.to_csv(out / "plans.csv", index=False)

    metrics = {}
    conv = run_strategy(WEATHER, first, last, CONVENTIONAL_CHARGE_C, keep_trace=True)
    metrics["conventional"] = day_metrics(conv)
    for mode in MODES:
        charges = applied_charges(long, mode, days, infeasible="conventional")
        res = run_strategy(WEATHER, first, last, charges, keep_trace=True)
        metrics[mode] = day_metrics(res, planned_charge_c=charges)
    per_day, summary = compare(metrics)
    per_day.to_csv(out / "per_day.csv")
    g = long[long["operating"]]
    doc = {"weather": WEATHER, "history": list(history), "planned": [first, last], "quick": quick,
           "calibration_s": calib_s, "checks": models.meta["checks"], "backoffs": models.backoffs.as_dict(),
           "tank_load_fit": models.meta["fit"].get("tank_load"),
           "plans": {m: {"days": int((g["strategy"] == m).sum()),
                         "optimal": int(((g["strategy"] == m) & (g["status"] == "optimal")).sum()),
                         "infeasible": int(((g["strategy"] == m) & (g["status"] == "infeasible")).sum()),
                         "mean_t0_optimal_c": float(g.loc[(g["strategy"] == m) & (g["status"] == "optimal"),
                                                          "t0_c"].mean())}
                     for m in MODES},
           "closed_loop": {k: v for k, v in summary.items() if k != "worse_days" and not k.startswith("worse_days_")},
           "worse_days": {m: summary.get(f"worse_days_{m}", []) for m in MODES},
           "wall_s": time.perf_counter() - t_wall}
    (out / "summary.json").write_text(json.dumps(json_ready(doc), indent=1))
    return doc


def table_text(doc: dict) -> str:
    """The study at a glance."""
    cl = doc["closed_loop"]
    lines = [f"own building: calibrated from {doc['history'][0]}..{doc['history'][1]} BAS CSV in "
             f"{doc['calibration_s']:.1f} s; planned {doc['planned'][0]}..{doc['planned'][1]} from a forecast file"]
    rows = []
    for s in ("conventional",) + MODES:
        p = doc["plans"].get(s, {})
        rows.append([s, number(p.get("mean_t0_optimal_c", CONVENTIONAL_CHARGE_C), ".2f"), p.get("optimal", "-"),
                     p.get("infeasible", "-"), f"{cl.get(f'days_no_worse_{s}', 0):>6}/{cl.get(f'days_{s}', 0):<3}",
                     number(cl.get(f"exceed_minutes_{s}"), ".0f"), number(cl.get(f"unmet_minutes_all_floors_{s}"), ".0f"),
                     number(cl.get(f"hp_saving_pct_{s}"), ".2f") + "%"])
    lines += text_table([("strategy", "<13"), ("mean T0", ">9"), ("optimal", ">9"), ("infeas.", ">9"),
                         ("no worse", ">10"), ("exceed min", ">12"), ("unmet min", ">11"), ("HP saving", ">11")], rows)
    return "\n".join(lines)

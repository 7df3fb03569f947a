r"""Closed-loop study: each day's planned charge applied to the virtual building (DESIGN.md §6, study 3).

The field test the paper could not do. For every case below, every day of July-August is planned
by the season study's strategies (:func:`tescharge.studies.season.plan_season`, records kept per
day so a killed run resumes), the plans are played on the emulator with
:func:`tescharge.studies.closed_loop.run_strategy` (same seed for every strategy: common random
numbers), judged per day with :func:`~tescharge.studies.closed_loop.day_metrics` and set against
conventional 6 °C charging with :func:`~tescharge.studies.closed_loop.compare`.

Cases (:data:`CASES`)
---------------------
* ``tmy_perfect``: the Seoul typical year (2025), perfect forecast — the unprefixed keys of
  ``summary.json``;
* ``tmy_realistic``: the same days planned with the seeded day-ahead forecast error
  (``forecast.error=realistic``, ``forecast.seed=0``; keys prefixed ``realistic_``); the building
  meets the true weather;
* ``heatwave_2018``: the Seoul 2018 record heat-wave summer (July-August 2018), planned with the
  submodels calibrated on the typical year (the building is the same; keys prefixed ``heatwave_``).

What is applied
---------------
* ``conventional``: 6 °C every night.
* ``fixed``, ``robust``: the planned T0 of each operating day; ``shaping`` the planned T0 and its
  planned room trajectory as the zone setpoint schedule during operating hours
  (:func:`~tescharge.studies.closed_loop.zone_setpoint_schedule`).
* A day planned *infeasible* (even 5 °C misses the limit) is charged to the tank's coldest
  setpoint, :attr:`TankConfig.min_charge_c` (5 °C): the plan's own advice. A *failed* plan falls
  back to the conventional 6 °C (``fallback``). Days without operation keep the conventional 6 °C.

The target (:data:`TARGET_SHARE_NO_WORSE`): each proposed strategy no worse than conventional in
unmet minutes (any extra minute counts) on at least 95 % of the operating days.
"""
from __future__ import annotations

import hashlib
import json
import logging
import os
import time
from concurrent.futures import ProcessPoolExecutor
from datetime import date
from pathlib import Path

import numpy as np
import pandas as pd

from ..emulator import CONVENTIONAL_CHARGE_C, BuildingConfig
from ..reporting import json_ready
from . import closed_loop as closed_loop_mod
from . import season as season_mod
from .closed_loop import BOOL_COLUMNS, TOLERANCE_MIN, compare, day_metrics, run_strategy
from .store import DayStore

log = logging.getLogger("tescharge.studies.closed_loop_study")

STRATEGIES = season_mod.STRATEGIES
PROPOSED = season_mod.OPTIMIZED
TARGET_SHARE_NO_WORSE = 0.95
"""Share of operating days on which a proposed strategy must be no worse than conventional [-]."""

CASES = (
    {"name": "tmy_perfect", "weather": "seoul-tmyx", "overrides": {}, "prefix": ""},
    {"name": "tmy_realistic", "weather": "seoul-tmyx",
     "overrides": {"forecast.error": "realistic", "forecast.seed": 0}, "prefix": "realistic_"},
    {"name": "heatwave_2018", "weather": "seoul-2018", "overrides": {}, "prefix": "heatwave_"},
)
"""The forecast/weather cases of the full study."""

QUICK_START, QUICK_END = "2025-07-29", "2025-08-01"
"""``--quick``: Tue 29 July - Fri 1 August 2025 (four operating days)."""
SPINUP_DAYS = 7
QUICK_SPINUP_DAYS = 2
SEED = 0


# ---------------------------------------------------------------------------------------------
# plans -> what the emulator is given
# ---------------------------------------------------------------------------------------------
def applied_charges(long: pd.DataFrame, strategy: str, days, *, config: BuildingConfig | None = None) -> dict:
    """The charge [°C] to apply per day for one strategy (see the module docstring): optimal -> T0,
    infeasible -> the tank's coldest setpoint, failed -> NaN (conventional fallback), no operation -> 6 °C."""
    cfg = config or BuildingConfig()
    g = long[long["strategy"] == strategy].set_index("date")
    out = {}
    for d in days:
        if strategy == "conventional" or d not in g.index or not bool(g.at[d, "operating"]):
            out[d] = CONVENTIONAL_CHARGE_C
            continue
        st = g.at[d, "status"]
        if st == "optimal":
            out[d] = float(np.clip(g.at[d, "t0_c"], cfg.tank.min_charge_c, cfg.tank.max_charge_c))
        elif st == "infeasible":
            out[d] = float(cfg.tank.min_charge_c)
        else:
            out[d] = float("nan")
    return out


def room_schedule(store: DayStore, days, strategy: str = "shaping") -> pd.Series | None:
    """The planned room trajectories of the strategy's optimal days as one tz-aware series [°C]."""
    parts = []
    for d in days:
        rec = store.get(strategy, d)
        if rec and rec.get("t_room_plan_c") and rec.get("plan_times"):
            parts.append(pd.Series(rec["t_room_plan_c"], index=pd.DatetimeIndex(rec["plan_times"]), dtype=float))
    if not parts:
        return None
    s = pd.concat(parts).sort_index()
    return s[~s.index.duplicated(keep="last")]


def _series_digest(s: pd.Series | None) -> str:
    if s is None:
        return "none"
    h = hashlib.sha256()
    h.update(np.asarray(s.index.asi8).tobytes())
    h.update(np.round(s.to_numpy(float), 9).tobytes())
    return h.hexdigest()[:16]


def _emulate_metrics(weather, start, end, charges, zone, spinup, seed) -> pd.DataFrame:
    """One strategy's run on the emulator, judged per day (a top-level function: runs in a worker)."""
    res = run_strategy(weather, start, end, charges, zone_setpoint_c=zone, seed=seed, spinup_days=spinup)
    return day_metrics(res)


def _read_metrics(path: Path) -> pd.DataFrame:
    m = pd.read_csv(path, index_col=0)
    m.index = pd.Index([date.fromisoformat(str(i)[:10]) for i in m.index], name="date")
    for c in BOOL_COLUMNS:
        m[c] = m[c].astype(str).str.lower().eq("true")
    return m


# ---------------------------------------------------------------------------------------------
# one case
# ---------------------------------------------------------------------------------------------
def run_case(case: dict, out: Path, *, quick: bool, workers: int = 1, progress: bool = True,
             emu_cache: Path | None = None, season_dir=None) -> dict:
    """Plan, emulate and compare one case; write ``out/<case>/``; return its summary (unprefixed)."""
    from ..planning.datasets import emulation_key, files_digest

    weather = case["weather"]
    year = season_mod.season_year(weather)
    if quick:
        days = season_mod.season_days(weather, start=QUICK_START.replace("2025", str(year)),
                                      end=QUICK_END.replace("2025", str(year)))
    else:
        days = season_mod.season_days(weather)
    cfg = season_mod.run_config(quick=quick, overrides=case["overrides"])
    folder = out / case["name"]
    folder.mkdir(parents=True, exist_ok=True)
    timings = {}
    t = time.perf_counter()
    inputs, digest = season_mod.run_digest(weather, cfg)
    shared = Path(season_dir) / "records" / digest if season_dir is not None else None
    if shared is not None and shared.is_dir():
        # the season study planned these very days with the same configuration and code: reuse its records
        log.info("%s: reusing the season study's plans in %s", case["name"], shared)
        store = DayStore(shared)
    else:
        store = DayStore(folder / "plans" / digest)
    (store.directory / "inputs.json").write_text(json.dumps(inputs, indent=1, default=str))
    counts = season_mod.plan_season(weather, days, cfg, store, progress=progress)
    long = season_mod.records_table(store, days)
    long.to_csv(folder / "plans.csv", index=False, float_format="%.6g")
    timings["plan_s"] = time.perf_counter() - t

    t = time.perf_counter()
    spinup = QUICK_SPINUP_DAYS if quick else SPINUP_DAYS
    # the emulator's sources and the judging code (day_metrics): a change in either re-runs the emulations
    src = emulation_key(weather=weather)[0]["src"] + files_digest([Path(closed_loop_mod.__file__)])
    emu_cache = emu_cache or (out / "emulations")
    emu_cache.mkdir(parents=True, exist_ok=True)
    jobs = {}
    for s in STRATEGIES:
        charges = applied_charges(long, s, days)
        zone = room_schedule(store, days) if s == "shaping" else None
        key_in = {"weather": weather, "start": str(days[0]), "end": str(days[-1]), "seed": SEED, "spinup": spinup,
                  "charges": {str(d): (None if np.isnan(v) else round(v, 9)) for d, v in charges.items()},
                  "zone": _series_digest(zone), "src": src}
        key = hashlib.sha256(json.dumps(key_in, sort_keys=True).encode()).hexdigest()[:20]
        jobs[s] = (key, (weather, str(days[0]), str(days[-1]), charges, zone, spinup, SEED))
    metrics, todo = {}, {}
    for s, (key, args) in jobs.items():
        path = emu_cache / f"metrics_{key}.csv"
        if path.exists():
            metrics[s] = _read_metrics(path)
        else:
            todo[s] = (path, args)
    log.info("%s: %d emulations to run (%d cached)", case["name"], len(todo), len(metrics))
    if todo:
        if workers > 1 and len(todo) > 1:
            with ProcessPoolExecutor(max_workers=min(workers, len(todo))) as pool:
                futs = {s: pool.submit(_emulate_metrics, *a) for s, (_, a) in todo.items()}
                done = {s: f.result() for s, f in futs.items()}
        else:
            done = {s: _emulate_metrics(*a) for s, (_, a) in todo.items()}
        for s, m in done.items():
            path = todo[s][0]
            tmp = path.with_suffix(f".{os.getpid()}.tmp")
            m.to_csv(tmp)
            tmp.replace(path)
            metrics[s] = _read_metrics(path)
    metrics = {s: metrics[s] for s in STRATEGIES}
    timings["emulate_s"] = time.perf_counter() - t

    for s, m in metrics.items():
        m.to_csv(folder / f"metrics_{s}.csv", float_format="%.6g")
    per_day, summ = compare(metrics, "conventional", tolerance_min=TOLERANCE_MIN)
    per_day.to_csv(folder / "per_day.csv", float_format="%.6g")
    fig = figure_case(per_day, metrics, case, folder / "closed_loop.png")
    for s in PROPOSED:
        share = summ.get(f"share_days_no_worse_{s}")
        summ[f"target_met_{s}"] = None if share is None or np.isnan(share) else bool(share >= TARGET_SHARE_NO_WORSE)
        summ[f"mean_t0_applied_{s}"] = float(np.nanmean(
            [v for d, v in applied_charges(long, s, days).items() if metrics[s].at[d, "operating"]]))
        summ[f"days_infeasible_planned_{s}"] = int(((long["strategy"] == s) & (long["status"] == "infeasible")).sum())
    summ.update(case=case["name"], weather=weather, first_day=str(days[0]), last_day=str(days[-1]),
                forecast_error=cfg["forecast.error"], step_min=cfg.step_min, plan_digest=digest,
                plans_computed=counts["computed"], plans_reused=counts["skipped"], timings_s=timings,
                figure=str(fig.relative_to(out)), days_operating=int(per_day["operating"].sum()))
    (folder / "summary.json").write_text(json.dumps(json_ready(summ), indent=1, allow_nan=False) + "\n")
    return summ


def figure_case(per_day: pd.DataFrame, metrics: dict, case: dict, path) -> Path:
    """Three panels per day: unmet minutes, heat-pump electricity, and the tank at the start of operation."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .season import COLORS

    path = Path(path)
    x = pd.to_datetime([str(d) for d in per_day.index])
    fig, axes = plt.subplots(3, 1, figsize=(12, 9), sharex=True, constrained_layout=True)
    w = 0.8 / len(metrics)
    for i, s in enumerate(metrics):
        off = pd.to_timedelta((i - (len(metrics) - 1) / 2) * w, unit="D")
        axes[0].bar(x + off, per_day[f"unmet_min_{s}"], width=w, color=COLORS[s], label=s)
        axes[1].plot(x, per_day[f"hp_kwh_{s}"], "o-", ms=3, lw=0.9, color=COLORS[s], label=s)
        axes[2].plot(x, per_day[f"t0_actual_c_{s}"], "o-", ms=3, lw=0.9, color=COLORS[s], label=s)
        worse = per_day[f"worse_{s}"].to_numpy(bool)
        if worse.any() and s != "conventional":
            axes[0].plot(x[worse] + off, per_day[f"unmet_min_{s}"][worse] + 2, "v", color="red", ms=5)
    axes[0].set_ylabel("unmet minutes, reference floor [min]")
    axes[0].set_title(f"Closed loop on the emulator: {case['name']} ({case['weather']}); red marks: worse than "
                      "conventional")
    axes[1].set_ylabel("heat-pump electricity of the night's charge [kWh]")
    axes[2].set_ylabel("tank mean at start of operation [°C]")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, ncol=4, loc="upper left")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# ---------------------------------------------------------------------------------------------
# the study
# ---------------------------------------------------------------------------------------------
KEYS = ("unmet_minutes", "days_worse_than_conventional", "hp_electricity_kwh", "hp_saving_pct",
        "share_days_no_worse", "exceed_minutes", "collapse_days", "mean_cop", "fallback_days",
        "target_met", "worse_days", "days_no_worse_strict", "mean_t0_applied")


def run(out_dir="results/closed_loop", *, quick: bool = False, workers: int | None = None,
        progress: bool = True, cases=None, season_dir="results/season", **_ignored) -> dict:
    """Run the closed-loop cases and write ``summary.json``, ``summary.md`` and one folder per case.

    ``summary.json``: per case prefix (``""`` for the perfect-forecast typical year, ``realistic_``,
    ``heatwave_``) and strategy ``s``: ``<p>unmet_minutes_<s>``, ``<p>days_worse_than_conventional_<s>``,
    ``<p>hp_electricity_kwh_<s>``, ``<p>hp_saving_pct_<s>``, ``<p>share_days_no_worse_<s>``,
    ``<p>target_met_<s>``, ``<p>worse_days_<s>`` (which days and their figures), and more; ``cases`` holds
    each case's full summary; ``wall_s``.

    The plans of a case are read from ``<season_dir>/records/<digest>/`` when the season study has
    planned the same days with the same configuration and code (:func:`tescharge.studies.season.run_digest`),
    else made and kept under ``<out>/<case>/plans/<digest>/``; each strategy's emulated per-day metrics are
    kept under ``<out>/emulations/`` keyed by its charges, room schedule, seed and the emulator's sources,
    so a rerun redoes only what changed.
    """
    t_wall = time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    workers = workers or min(2, os.cpu_count() or 1)
    chosen = cases or (CASES[:1] if quick else CASES)
    doc: dict = {"quick": bool(quick), "target_share_no_worse": TARGET_SHARE_NO_WORSE, "strategies": list(STRATEGIES),
                 "unmet_band_k": 0.5, "cases": {}}
    for case in chosen:
        log.info("closed-loop case %s", case["name"])
        summ = run_case(case, out, quick=quick, workers=workers, progress=progress,
                        season_dir=None if quick else season_dir)
        doc["cases"][case["name"]] = summ
        p = case["prefix"]
        for s in STRATEGIES:
            for k in KEYS:
                key = f"{k}_{s}"
                if key in summ:
                    doc[f"{p}{key}"] = summ[key]
        doc[f"{p}days_operating"] = summ["days_operating"]
    doc["wall_s"] = time.perf_counter() - t_wall
    doc = json_ready(doc)
    (out / "summary.json").write_text(json.dumps(doc, indent=1, allow_nan=False) + "\n")
    (out / "summary.md").write_text("# Closed loop on the emulator\n\n```\n" + table_text(doc) + "\n```\n")
    return doc


def _f(v, spec=".1f"):
    return "n/a" if v is None else format(v, spec)


def table_text(doc: dict) -> str:
    """Per case: each strategy's comfort, limit, energy figures and the target, then the worse days."""
    lines = []
    for name, s in doc["cases"].items():
        lines += [(f"{name}: {s['weather']} {s['first_day']}..{s['last_day']}, forecast {s['forecast_error']}, "
                  f"{s['step_min']}-min plans, {s['days_operating']} operating days"),
                  (f"{'strategy':<13}{'T0 applied':>11}{'unmet min':>11}{'worse d':>9}{'>5 min':>8}{'no worse':>10}"
                  f"{'limit>min':>11}{'collapse':>10}{'HP kWh':>10}{'saving %':>10}{'COP':>6}{'target':>8}"),
                  "-" * 117]
        for st in STRATEGIES:
            t0 = s.get(f"mean_t0_applied_{st}", 6.0 if st == "conventional" else None)
            tm = s.get(f"target_met_{st}")
            lines.append(
                f"{st:<13}{_f(t0, '.2f'):>11}{_f(s[f'unmet_minutes_{st}'], '.0f'):>11}"
                f"{s[f'days_worse_than_conventional_{st}']:>9}{s[f'days_no_worse_strict_{st}']:>8}"
                f"{_f(100 * s[f'share_days_no_worse_{st}'], '.0f') + '%':>10}"
                f"{_f(s[f'exceed_minutes_{st}'], '.0f'):>11}{s[f'collapse_days_{st}']:>10}"
                f"{_f(s[f'hp_electricity_kwh_{st}'], '.0f'):>10}{_f(s[f'hp_saving_pct_{st}']):>10}"
                f"{_f(s[f'mean_cop_{st}'], '.2f'):>6}{'-' if tm is None else ('met' if tm else 'MISSED'):>8}")
        for st in PROPOSED:
            worse = s.get(f"worse_days_{st}") or []
            if worse:
                more = f"; and {len(worse) - 6} more (summary.json worse_days_{st})" if len(worse) > 6 else ""
                lines.append(f"  {st} worse on {len(worse)} days: " + "; ".join(
                    f"{w['date']} unmet {_f(w['unmet_min'], '.0f')} vs {_f(w['unmet_min_baseline'], '.0f')} min, "
                    f"T0 {_f(w['charge_setpoint_c'], '.2f')} °C, max excess {_f(w['unmet_max_k'], '.2f')} K"
                    + (", collapse" if w["collapse"] else "") for w in worse[:6]) + more)
        lines += [f"  figure: {s['figure']}", ""]
    lines.append(f"target: proposed strategies no worse than conventional in unmet minutes on >= "
                 f"{100 * doc['target_share_no_worse']:.0f} % of operating days; wall time {doc['wall_s']:.0f} s")
    return "\n".join(lines)

r"""Closed-loop study: each day's planned charge applied to the virtual building (DESIGN.md §6, study 3).

The field test the paper could not do. For every case below, every day of July-August is planned
by the season study's strategies (:func:`tescharge.studies.season.plan_season`, records kept per
day so a killed run resumes), the plans are played on the emulator with
:func:`tescharge.studies.closed_loop.run_strategy` (same seed for every strategy: common random
numbers), judged per day with :func:`~tescharge.studies.closed_loop.day_metrics` and set against
conventional 6 °C charging - and the oracle, when :mod:`tescharge.studies.oracle` exists - with
:func:`~tescharge.studies.closed_loop.compare`.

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
* A day planned *infeasible* (even 5 °C misses the coil limit somewhere) has no stable charge.
  :data:`INFEASIBLE_CHARGE` ``"planned"`` (the default) charges it at the plan's own fallback
  (``t0_fallback_c``: with the default ``infeasible.charge = "reference"`` the reference 6 °C; with
  ``"keep_reference"`` the warmest charge, at most ``infeasible.max_warming_k`` warmer, that keeps every check
  the reference keeps, :func:`~tescharge.formulation.fixed.fallback_t0`; with ``"coldest"`` 5 °C; 6 °C when the
  record has none). ``"conventional"`` charges it as conventional operation does, 6 °C: the yardstick is
  conventional operation, and a colder charge buys comfort with energy the comparison does not ask
  for. ``"end_limit"`` charges it at the warmest charge that holds the end-of-day limit in the plan's view
  (the record's ``t0_end_limit_c``, :func:`~tescharge.formulation.fixed.end_limit_t0`), within 5-6 °C. A *failed*
  plan falls back to the conventional 6 °C (``fallback``). Days without operation that lead into an
  operating day (a weekend before its Monday) are charged like it, as the oracle charges them: the
  tank waits at the Monday's charge instead of being cooled to 6 °C for nothing; other days without
  operation keep the conventional 6 °C.
* ``oracle`` (when present): the warmest charge found on the emulator itself whose day is no worse
  than conventional (:func:`tescharge.studies.oracle.oracle_metrics`).

How a day is judged
-------------------
Unmet minutes are counted on every floor against the occupants' setpoint (26 °C + 0.5 K),
whatever zone schedule a strategy played, over occupied hours (not while an optimal start runs
the AHUs early); so are the minutes with the coil inlet above the true coil limit. A day is *no
worse* than conventional when both counts exceed conventional's by at most
:data:`~tescharge.studies.closed_loop.TOLERANCE_MIN` (5 min); the strict count (0 min) is reported
beside it, and Mondays and days after holidays apart.

The target (:data:`TARGET_SHARE_NO_WORSE`): each proposed strategy no worse than conventional (with
the 5-min tolerance) on at least 95 % of the operating days.

The safety-saving frontier (:func:`frontier`)
---------------------------------------------
The robust mode with its back-offs scaled by ``robust.margin_scale`` (:data:`FRONTIER_SCALES`; two
scales under ``--quick``), each planned, played and judged like the strategies: heat-pump saving
against exceedance and against all-floor unmet minutes (``frontier.csv``, ``frontier.png``), for
the perfect-forecast case.
"""
from __future__ import annotations

import hashlib
import json
import logging
import os
import time
from datetime import date
from pathlib import Path

import numpy as np
import pandas as pd

from ..emulator import CONVENTIONAL_CHARGE_C, BuildingConfig
from ..errors import InputError
from ..reporting import json_ready, number, text_table
from . import closed_loop as closed_loop_mod
from . import season as season_mod
from .closed_loop import BOOL_COLUMNS, DAY_COLUMNS, TOLERANCE_MIN, compare, day_metrics, run_strategy
from .store import DayStore, write_atomic
from .workers import Executor

log = logging.getLogger("tescharge.studies.closed_loop_study")

STRATEGIES = season_mod.STRATEGIES
PROPOSED = season_mod.OPTIMIZED
ORACLE = "oracle"
SUMMARY_STRATEGIES = (*STRATEGIES, ORACLE)
"""The strategies ``summary.json`` reports (the oracle's keys are null when it did not run)."""
TARGET_SHARE_NO_WORSE = 0.95
"""Share of operating days on which a proposed strategy must be no worse than conventional [-]."""

CASES = (
    {"name": "tmy_perfect", "weather": "seoul-tmyx", "overrides": {}, "prefix": ""},
    {"name": "tmy_realistic", "weather": "seoul-tmyx",
     "overrides": {"forecast.error": "realistic", "forecast.seed": 0}, "prefix": "realistic_"},
    {"name": "heatwave_2018", "weather": "seoul-2018", "overrides": {}, "prefix": "heatwave_"},
)
"""The forecast/weather cases of the full study."""

QUICK_START, QUICK_END = "2025-07-15", "2025-07-18"
"""``--quick``: Tue 15 - Fri 18 July 2025 (four operating days; on the emulated building the fixed plan is
optimal on all four, the robust one on the last two)."""
SPINUP_DAYS = 7
QUICK_SPINUP_DAYS = 2
SEED = 0

FRONTIER_SCALES = (0.0, 0.5, 1.0, 1.5, 2.0)
"""``robust.margin_scale`` values of the full study's frontier [-]."""
QUICK_FRONTIER_SCALES = (0.0, 1.0)
"""... and of ``--quick``'s [-]."""
FRONTIER_CASE = "tmy_perfect"
"""The case the frontier is drawn for."""
FRONTIER_COLUMNS = ("strategy", "margin_scale", "load_factor", "limit_k", "outlet_k", "mean_t0_applied_c",
                    "hp_electricity_kwh", "hp_saving_pct", "exceed_min", "unmet_min_all_floors", "days_operating",
                    "days_no_worse", "days_no_worse_strict", "collapse_days", "end_limit_violations",
                    "saving_vs_oracle")
"""Columns of ``frontier.csv``: one row per margin scale (``strategy`` = ``robust``), then conventional
and the oracle (``margin_scale`` and the margins empty)."""


# ---------------------------------------------------------------------------------------------
# plans -> what the emulator is given
# ---------------------------------------------------------------------------------------------
INFEASIBLE_CHARGES = ("planned", "end_limit", "conventional")
INFEASIBLE_CHARGE = "planned"
"""What a day planned infeasible is charged to (module docstring, "What is applied")."""


def applied_charges(long: pd.DataFrame, strategy: str, days, *, config: BuildingConfig | None = None,
                    infeasible: str = INFEASIBLE_CHARGE) -> dict:
    """The charge [°C] to apply per day for one strategy (see the module docstring): optimal -> T0,
    infeasible -> by ``infeasible`` (:data:`INFEASIBLE_CHARGES`), failed -> NaN (conventional fallback); a day
    without operation that leads into an operating day (a weekend before its Monday) gets that day's charge, as
    the oracle charges it; other days without operation 6 °C."""
    if infeasible not in INFEASIBLE_CHARGES:
        raise InputError(f"applied_charges: infeasible must be one of {INFEASIBLE_CHARGES}, got {infeasible!r}")
    cfg = config or BuildingConfig()
    g = long[long["strategy"] == strategy].set_index("date")
    out = {}
    for d in days:
        if strategy == "conventional" or d not in g.index or not bool(g.at[d, "operating"]):
            out[d] = CONVENTIONAL_CHARGE_C  # a break's charge is set from the day after it, below
            continue
        st = g.at[d, "status"]
        if st == "optimal":
            out[d] = float(np.clip(g.at[d, "t0_c"], cfg.tank.min_charge_c, cfg.tank.max_charge_c))
        elif st == "infeasible":
            out[d] = _infeasible_charge(g.loc[d], infeasible, cfg)
        else:
            out[d] = float("nan")
    if strategy != "conventional":
        nxt = None  # the charge of the next operating day, walking backwards
        for d in reversed(list(days)):
            if d in g.index and bool(g.at[d, "operating"]):
                nxt = out[d]
            elif nxt is not None and np.isfinite(nxt):
                out[d] = nxt
    return out


def _infeasible_charge(rec, policy: str, cfg) -> float:
    lo = float(cfg.tank.min_charge_c)
    if policy == "conventional":
        return CONVENTIONAL_CHARGE_C
    if policy == "planned":
        t_fb = rec.get("t0_fallback_c")
        return float(np.clip(float(t_fb), lo, cfg.tank.max_charge_c)) if t_fb is not None and np.isfinite(
            float(t_fb)) else CONVENTIONAL_CHARGE_C
    t_end = rec.get("t0_end_limit_c") if hasattr(rec, "get") else None
    if t_end is None or not np.isfinite(float(t_end)):
        return lo
    return float(min(max(float(t_end), lo), CONVENTIONAL_CHARGE_C))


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


def _plans(case: dict, cfg, days, folder: Path, season_dir, *, strategies=STRATEGIES, progress: bool = False):
    """Plan ``days`` (or reuse the season study's records); return (store, long table, digest, counts)."""
    weather = case["weather"]
    inputs, digest = season_mod.run_digest(weather, cfg)
    shared = Path(season_dir) / "records" / digest if season_dir is not None else None
    if shared is not None and shared.is_dir():
        # the season study planned these very days with the same configuration and code: reuse its records
        log.info("%s: reusing the season study's plans in %s", case["name"], shared)
        store = DayStore(shared)
    else:
        store = DayStore(folder / "plans" / digest)
    (store.directory / "inputs.json").write_text(json.dumps(json_ready(inputs), indent=1))
    counts = season_mod.plan_season(weather, days, cfg, store, strategies=strategies, progress=progress)
    return store, season_mod.records_table(store, days, strategies=strategies), digest, counts


def _emulate_all(runs: dict, weather: str, days, *, spinup: int, emu_cache: Path, workers: int,
                 label: str) -> dict:
    """Per name the judged run of ``runs[name] = (charges, zone schedule or None)``, from the cache of
    emulated metrics (keyed on the charges, the room schedule, the seed, the spin-up, the emulator's
    sources and the judging code) or emulated now (``workers`` processes)."""
    from ..planning.datasets import emulation_key, files_digest

    # the emulator's sources and the judging code (day_metrics): a change in either re-runs the emulations
    src = emulation_key(weather=weather)[0]["src"] + files_digest([Path(closed_loop_mod.__file__)])
    emu_cache.mkdir(parents=True, exist_ok=True)
    metrics, todo = {}, {}
    for name, (charges, zone) in runs.items():
        key_in = {"weather": weather, "start": str(days[0]), "end": str(days[-1]), "seed": SEED, "spinup": spinup,
                  "charges": {str(d): (None if np.isnan(v) else round(v, 9)) for d, v in charges.items()},
                  "zone": _series_digest(zone), "src": src}
        key = hashlib.sha256(json.dumps(key_in, sort_keys=True).encode()).hexdigest()[:20]
        path = emu_cache / f"metrics_{key}.csv"
        cached = None
        if path.exists():
            try:
                cached = _read_metrics(path)
                missing = sorted(set(DAY_COLUMNS) - set(cached.columns)) or sorted(set(days) - set(cached.index))
                if missing:
                    raise InputError(f"incomplete table, lacks {missing[:3]}")
            except Exception as exc:  # noqa: BLE001 - a truncated or corrupted file: emulate again
                log.warning("cached metrics %s are unreadable (%s: %s): emulating again", path.name,
                            type(exc).__name__, exc)
                cached = None
        if cached is not None:
            metrics[name] = cached
        else:
            todo[name] = (path, (weather, str(days[0]), str(days[-1]), charges, zone, spinup, SEED))
    log.info("%s: %d emulations to run (%d cached)", label, len(todo), len(metrics))

    def keep(name, m):  # each run is cached the moment it is done: an interrupt loses no finished run
        path = todo[name][0]
        write_atomic(path, m.to_csv().encode("utf-8"))
        metrics[name] = _read_metrics(path)

    names = list(todo)
    with Executor(max(1, min(workers, len(todo)))) as ex:
        ex.map(_emulate_metrics, [todo[s][1] for s in names], on_result=lambda i, m: keep(names[i], m))
    return {name: metrics[name] for name in runs}


def _oracle(weather, days, *, spinup: int, out: Path, progress: bool) -> pd.DataFrame:
    """The oracle's per-day metrics (:func:`tescharge.studies.oracle.oracle_metrics`), its finished days kept
    under ``out/oracle``."""
    from .oracle import oracle_metrics

    return oracle_metrics(weather, days, seed=SEED, spinup_days=spinup, store_dir=out / "oracle",
                          tolerance_min=TOLERANCE_MIN, progress=progress)


# ---------------------------------------------------------------------------------------------
# one case
# ---------------------------------------------------------------------------------------------
def case_days(case: dict, *, quick: bool) -> list[date]:
    """The judged days of a case: July-August of its weather's year, or the quick four days."""
    weather = case["weather"]
    year = season_mod.season_year(weather)
    if quick:
        return season_mod.season_days(weather, start=QUICK_START.replace("2025", str(year)),
                                      end=QUICK_END.replace("2025", str(year)))
    return season_mod.season_days(weather)


def run_case(case: dict, out: Path, *, quick: bool, workers: int = 1, progress: bool = True,
             emu_cache: Path | None = None, season_dir=None, frontier_scales=None, oracle: bool = True) -> dict:
    """Plan, emulate and compare one case; write ``out/<case>/``; return its summary (unprefixed).

    ``frontier_scales``: the margin scales of the case's :func:`frontier` (None: no frontier); ``oracle``: judge
    the strategies against the oracle too (False: its keys are null).
    """
    weather = case["weather"]
    days = case_days(case, quick=quick)
    cfg = season_mod.run_config(quick=quick, overrides=case["overrides"])
    folder = out / case["name"]
    folder.mkdir(parents=True, exist_ok=True)
    timings = {}
    t = time.perf_counter()
    store, long, digest, counts = _plans(case, cfg, days, folder, season_dir, progress=progress)
    long.to_csv(folder / "plans.csv", index=False, float_format="%.6g")
    timings["plan_s"] = time.perf_counter() - t

    t = time.perf_counter()
    spinup = QUICK_SPINUP_DAYS if quick else SPINUP_DAYS
    emu_cache = emu_cache or (out / "emulations")
    runs = {s: (applied_charges(long, s, days), room_schedule(store, days) if s == "shaping" else None)
            for s in STRATEGIES}
    metrics = _emulate_all(runs, weather, days, spinup=spinup, emu_cache=emu_cache, workers=workers,
                           label=case["name"])
    timings["emulate_s"] = time.perf_counter() - t

    t = time.perf_counter()
    orc = _oracle(weather, days, spinup=spinup, out=out, progress=progress) if oracle else None
    if orc is not None:
        metrics[ORACLE] = orc
        timings["oracle_s"] = time.perf_counter() - t

    for s, m in metrics.items():
        m.to_csv(folder / f"metrics_{s}.csv", float_format="%.6g")
    per_day, summ = compare(metrics, "conventional", tolerance_min=TOLERANCE_MIN, oracle=ORACLE)
    per_day.to_csv(folder / "per_day.csv", float_format="%.6g")
    fig = figure_case(per_day, metrics, case, folder / "closed_loop.png")
    for s in PROPOSED:
        share = summ.get(f"share_days_no_worse_{s}")
        summ[f"target_met_{s}"] = None if share is None or np.isnan(share) else bool(share >= TARGET_SHARE_NO_WORSE)
        summ[f"days_infeasible_planned_{s}"] = int(((long["strategy"] == s) & (long["status"] == "infeasible")).sum())
    if orc is not None:
        summ.update(oracle_edge(orc, TOLERANCE_MIN))
    for s, m in metrics.items():
        op = m["operating"].to_numpy(bool)
        summ[f"mean_t0_applied_{s}"] = float(np.nanmean(m["charge_setpoint_c"].to_numpy(float)[op])) if op.any() \
            else float("nan")
    if frontier_scales:
        t = time.perf_counter()
        front = frontier(case, out, scales=frontier_scales, quick=quick, metrics=metrics, workers=workers,
                         progress=progress, emu_cache=emu_cache, season_dir=season_dir)
        timings["frontier_s"] = time.perf_counter() - t
        summ["frontier"] = {"scales": [float(k) for k in frontier_scales], "csv": str((folder / "frontier.csv")
                                                                                    .relative_to(out)),
                            "figure": str((folder / "frontier.png").relative_to(out)),
                            "rows": front.to_dict(orient="records")}
    summ.update(case=case["name"], weather=weather, first_day=str(days[0]), last_day=str(days[-1]),
                forecast_error=cfg["forecast.error"], step_min=cfg.step_min, plan_digest=digest,
                plans_computed=counts["computed"], plans_reused=counts["skipped"], timings_s=timings,
                figure=str(fig.relative_to(out)), days_operating=int(per_day["operating"].sum()))
    write_atomic(folder / "summary.json", (json.dumps(json_ready(summ), indent=1, allow_nan=False) + "\n").encode())
    return summ


def oracle_edge(orc: pd.DataFrame, tolerance_min: float) -> dict:
    """How sharp the oracle's edge is, over the operating days with an edge slope
    (:func:`tescharge.studies.oracle.edge_slope`): ``oracle_edge_min_per_k`` the median slope and
    ``oracle_edge_q25_min_per_k``, ``oracle_edge_q75_min_per_k`` its quartiles [min/K];
    ``oracle_edge_tolerance_k`` the tolerance over the median slope, the overshoot of the oracle's charge a day
    absorbs before it counts as worse [K] (NaN without a slope)."""
    op = orc["operating"].to_numpy(bool)
    slope = orc["edge_exceed_min_per_k"].to_numpy(float)[op]
    slope = slope[np.isfinite(slope)]
    if not slope.size:
        nan = float("nan")
        return {"oracle_edge_min_per_k": nan, "oracle_edge_q25_min_per_k": nan, "oracle_edge_q75_min_per_k": nan,
                "oracle_edge_tolerance_k": nan, "oracle_edge_days": 0}
    q25, med, q75 = (float(v) for v in np.percentile(slope, [25, 50, 75]))
    return {"oracle_edge_min_per_k": med, "oracle_edge_q25_min_per_k": q25, "oracle_edge_q75_min_per_k": q75,
            "oracle_edge_tolerance_k": float(tolerance_min) / med if med > 0 else float("inf"),
            "oracle_edge_days": int(slope.size)}


def figure_case(per_day: pd.DataFrame, metrics: dict, case: dict, path) -> Path:
    """Three panels per day: unmet minutes on all floors, heat-pump electricity, and the tank at the
    start of occupancy."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    x = pd.to_datetime([str(d) for d in per_day.index])
    fig, axes = plt.subplots(3, 1, figsize=(12, 9), sharex=True, constrained_layout=True)
    w = 0.8 / len(metrics)
    for i, s in enumerate(metrics):
        off = pd.to_timedelta((i - (len(metrics) - 1) / 2) * w, unit="D")
        axes[0].bar(x + off, per_day[f"unmet_min_all_floors_{s}"], width=w, color=_color(s), label=s)
        axes[1].plot(x, per_day[f"hp_kwh_{s}"], "o-", ms=3, lw=0.9, color=_color(s), label=s)
        axes[2].plot(x, per_day[f"t0_actual_c_{s}"], "o-", ms=3, lw=0.9, color=_color(s), label=s)
        worse = per_day[f"worse_{s}"].to_numpy(bool)
        if worse.any() and s != "conventional":
            axes[0].plot(x[worse] + off, per_day[f"unmet_min_all_floors_{s}"][worse] + 2, "v", color="red", ms=5)
    axes[0].set_ylabel("unmet minutes, all floors [min]")
    axes[0].set_title(f"Closed loop on the emulator: {case['name']} ({case['weather']})\nred marks: worse than "
                      f"conventional (unmet minutes on all floors or minutes above the coil limit, "
                      f"> {TOLERANCE_MIN:g} min more)", fontsize=10)
    axes[1].set_ylabel("heat-pump electricity of the night's charge [kWh]")
    axes[2].set_ylabel("tank mean at start of occupancy [°C]")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, ncol=5, loc="lower left", bbox_to_anchor=(0.0, 1.0), frameon=False)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _color(s: str) -> str:
    from .season import COLORS

    return COLORS.get(s, {"oracle": "tab:purple"}.get(s, "tab:red"))


# ---------------------------------------------------------------------------------------------
# the safety-saving frontier
# ---------------------------------------------------------------------------------------------
def _frontier_row(strategy: str, scale, backoffs, summ: dict, name: str, m: pd.DataFrame) -> dict:
    op = m["operating"].to_numpy(bool)
    return {"strategy": strategy, "margin_scale": scale,
            "load_factor": None if backoffs is None else backoffs.load_factor,
            "limit_k": None if backoffs is None else backoffs.limit_k,
            "outlet_k": None if backoffs is None else backoffs.outlet_k,
            "mean_t0_applied_c": float(np.nanmean(m["charge_setpoint_c"].to_numpy(float)[op])) if op.any() else None,
            "hp_electricity_kwh": summ[f"hp_electricity_kwh_{name}"], "hp_saving_pct": summ[f"hp_saving_pct_{name}"],
            "exceed_min": summ[f"exceed_minutes_{name}"],
            "unmet_min_all_floors": summ[f"unmet_minutes_all_floors_{name}"],
            "days_operating": summ[f"days_{name}"], "days_no_worse": summ[f"days_no_worse_{name}"],
            "days_no_worse_strict": summ[f"days_no_worse_strict_{name}"],
            "collapse_days": summ[f"collapse_days_{name}"],
            "end_limit_violations": summ[f"end_limit_violations_{name}"],
            "saving_vs_oracle": summ[f"saving_vs_oracle_{name}"]}


def frontier(case: dict, out, *, scales=FRONTIER_SCALES, quick: bool = False, metrics: dict | None = None,
             workers: int = 1, progress: bool = False, emu_cache: Path | None = None,
             season_dir=None) -> pd.DataFrame:
    """Safety against saving: the robust mode with its back-offs scaled, each scale planned, played and judged.

    For each ``robust.margin_scale`` in ``scales`` the case's days are planned in the robust mode
    (the calibrated back-offs times the scale, :meth:`~tescharge.planning.config.PlanConfig.robust_backoffs`),
    played on the emulator and judged against conventional charging (and the oracle, when
    ``metrics`` has one) with :func:`~tescharge.studies.closed_loop.compare`.

    Parameters
    ----------
    case : dict
        One of :data:`CASES`.
    out : path
        The study folder; writes ``<out>/<case>/frontier.csv`` (:data:`FRONTIER_COLUMNS`) and
        ``frontier.png`` (saving [%] against exceedance minutes and against all-floor unmet
        minutes, conventional and the oracle as points).
    scales : sequence of float
        Margin scales [-], each within the configuration's 0-3.
    quick : bool
        The quick days and planning step (:func:`case_days`, :func:`tescharge.studies.season.run_config`).
    metrics : dict, optional
        The case's per-day metrics already judged: ``conventional`` (emulated here if absent) and
        ``oracle`` (optional).
    workers : int
        Processes for the emulations.
    progress : bool
        Show the planning progress.
    emu_cache : path, optional
        The cache of emulated metrics (default ``<out>/emulations``); scale 1 finds the robust
        strategy's run there.
    season_dir : path, optional
        A season study whose records to reuse where the configuration matches.

    Returns
    -------
    DataFrame
        :data:`FRONTIER_COLUMNS`, one row per scale, then conventional and the oracle.

    Raises
    ------
    ValueError
        No scales, or a scale the configuration refuses (``robust.margin_scale`` outside 0-3).
    """
    from ..planning.config import ConfigError

    if scales is None or not len(scales):
        raise InputError("frontier: no margin scales given")
    out = Path(out)
    folder = out / case["name"]
    folder.mkdir(parents=True, exist_ok=True)
    weather = case["weather"]
    days = case_days(case, quick=quick)
    spinup = QUICK_SPINUP_DAYS if quick else SPINUP_DAYS
    emu_cache = emu_cache or (out / "emulations")
    metrics = dict(metrics or {})
    models = season_mod.planning_models(weather)
    runs, margins = {}, {}
    for k in scales:
        try:
            cfg = season_mod.run_config(quick=quick, overrides={**case["overrides"], "robust.margin_scale": float(k)})
        except ConfigError as exc:
            raise InputError(f"frontier: scale {k!r}: {exc}") from None
        _, long, _, _ = _plans(case, cfg, days, folder, season_dir, strategies=("robust",), progress=progress)
        runs[f"robust_x{float(k):g}"] = (applied_charges(long, "robust", days), None)
        margins[f"robust_x{float(k):g}"] = (float(k), cfg.robust_backoffs(models))
    if "conventional" not in metrics:
        runs["conventional"] = ({d: CONVENTIONAL_CHARGE_C for d in days}, None)
    emulated = _emulate_all(runs, weather, days, spinup=spinup, emu_cache=emu_cache, workers=workers,
                            label=f"{case['name']} frontier")
    judged = {"conventional": emulated.get("conventional", metrics.get("conventional"))}
    judged.update({n: emulated[n] for n in margins})
    if ORACLE in metrics:
        judged[ORACLE] = metrics[ORACLE]
    _, summ = compare(judged, "conventional", tolerance_min=TOLERANCE_MIN, oracle=ORACLE)
    rows = [_frontier_row("robust", k, b, summ, n, judged[n]) for n, (k, b) in margins.items()]
    rows.append(_frontier_row("conventional", None, None, summ, "conventional", judged["conventional"]))
    if ORACLE in judged:
        rows.append(_frontier_row(ORACLE, None, None, summ, ORACLE, judged[ORACLE]))
    front = pd.DataFrame(rows, columns=list(FRONTIER_COLUMNS))
    front.to_csv(folder / "frontier.csv", index=False, float_format="%.6g")
    figure_frontier(front, case, folder / "frontier.png")
    return front


def figure_frontier(front: pd.DataFrame, case: dict, path) -> Path:
    """Two panels: heat-pump saving [%] against exceedance minutes and against all-floor unmet minutes;
    the robust mode's margin scales as a line, conventional and the oracle as points."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5), sharey=True, constrained_layout=True)
    rob = front[front["strategy"] == "robust"].sort_values("margin_scale")
    for ax, col, label in ((axes[0], "exceed_min", "minutes above the true coil limit (occupied) [min]"),
                           (axes[1], "unmet_min_all_floors", "unmet minutes, all floors (occupied) [min]")):
        ax.plot(rob[col], rob["hp_saving_pct"], "o-", color=_color("robust"), label="robust, margins × scale")
        for _, r in rob.iterrows():
            ax.annotate(f"×{r['margin_scale']:g}", (r[col], r["hp_saving_pct"]), textcoords="offset points",
                        xytext=(5, 4), fontsize=8)
        for s, marker in (("conventional", "s"), (ORACLE, "*")):
            p = front[front["strategy"] == s]
            if len(p):
                ax.plot(p[col], p["hp_saving_pct"], marker, ms=10 if marker == "*" else 7, color=_color(s), label=s)
        ax.set_xlabel(label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    axes[0].set_ylabel("heat-pump electricity saving vs conventional [%]")
    fig.suptitle(f"Safety-saving frontier: {case['name']} ({case['weather']})")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# ---------------------------------------------------------------------------------------------
# the study
# ---------------------------------------------------------------------------------------------
SUMMARY_KEYS = ("unmet_minutes_all_floors", "exceed_minutes", "days_no_worse", "days_no_worse_strict",
                "collapse_days", "end_limit_violations", "hp_electricity_kwh", "saving_vs_oracle",
                "median_abs_t0_gap_to_oracle_k", "days_above_oracle")
"""Per-strategy keys ``summary.json`` always holds for every strategy of :data:`SUMMARY_STRATEGIES`
(null where not computed, e.g. the oracle's figures while it does not run)."""
KEYS = SUMMARY_KEYS + (
    "unmet_minutes", "unmet_minutes_worst_floor", "days_worse_than_conventional", "hp_saving_pct",
    "share_days_no_worse", "share_days_no_worse_strict", "days_after_break", "days_no_worse_after_break",
    "days_no_worse_strict_after_break", "days_no_worse_other", "days_no_worse_strict_other", "mean_cop",
    "fallback_days", "mean_t0_gap_k", "max_t0_gap_k", "target_met", "worse_days", "mean_t0_applied",
    "days_infeasible_planned")
"""Per-strategy keys copied from each case's summary into ``summary.json`` when the case has them."""


def run(out_dir="results/closed_loop", *, quick: bool = False, workers: int | None = None,
        progress: bool = True, cases=None, season_dir="results/season", frontier_scales=None,
        oracle: bool = True, **_ignored) -> dict:
    """Run the closed-loop cases and write ``summary.json``, ``summary.md`` and one folder per case.

    ``summary.json``: per case prefix ``p`` (``""`` for the perfect-forecast typical year, ``realistic_``,
    ``heatwave_``) and strategy ``s`` of :data:`SUMMARY_STRATEGIES`: the :data:`SUMMARY_KEYS`
    ``<p>unmet_minutes_all_floors_<s>``, ``<p>exceed_minutes_<s>`` [min], ``<p>days_no_worse_<s>`` (5-min
    tolerance) and ``<p>days_no_worse_strict_<s>`` (counts), ``<p>collapse_days_<s>``,
    ``<p>end_limit_violations_<s>``, ``<p>hp_electricity_kwh_<s>`` [kWh], ``<p>saving_vs_oracle_<s>`` [-],
    ``<p>median_abs_t0_gap_to_oracle_k_<s>`` [K], ``<p>days_above_oracle_<s>``, and ``<p>mean_t0_oracle_c``
    [°C] (the oracle's keys null with ``oracle=False``); the further :data:`KEYS` (``hp_saving_pct``,
    ``target_met``, ``worse_days``, the after-break split, ...); ``<p>days_operating``; ``frontier`` (the
    frontier case's rows); ``cases`` holds each case's full summary; ``wall_s``.

    The plans of a case are read from ``<season_dir>/records/<digest>/`` when the season study has
    planned the same days with the same configuration and code (:func:`tescharge.studies.season.run_digest`),
    else made and kept under ``<out>/<case>/plans/<digest>/``; each strategy's emulated per-day metrics are
    kept under ``<out>/emulations/`` keyed by its charges, room schedule, seed, the emulator's sources and
    the judging code, so a rerun redoes only what changed. The frontier (:func:`frontier`) is drawn for
    :data:`FRONTIER_CASE` with ``frontier_scales`` (default :data:`FRONTIER_SCALES`, under ``quick``
    :data:`QUICK_FRONTIER_SCALES`; an empty sequence skips it).
    """
    from .store import exclusive_folder

    with exclusive_folder(out_dir):  # a second run into the same folder is refused, not mixed in
        return _run(out_dir, quick=quick, workers=workers, progress=progress, cases=cases, season_dir=season_dir,
                    frontier_scales=frontier_scales, oracle=oracle)


def _run(out_dir="results/closed_loop", *, quick: bool = False, workers: int | None = None,
         progress: bool = True, cases=None, season_dir="results/season", frontier_scales=None,
         oracle: bool = True) -> dict:
    """The body of :func:`run`, with the output folder held."""
    t_wall = time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    workers = workers or min(2, os.cpu_count() or 1)
    chosen = cases or (CASES[:1] if quick else CASES)
    if frontier_scales is None:
        frontier_scales = QUICK_FRONTIER_SCALES if quick else FRONTIER_SCALES
    doc: dict = {"quick": bool(quick), "target_share_no_worse": TARGET_SHARE_NO_WORSE,
                 "strategies": list(SUMMARY_STRATEGIES), "unmet_band_k": closed_loop_mod.UNMET_BAND_K,
                 "tolerance_min": TOLERANCE_MIN, "t0_above_oracle_k": closed_loop_mod.T0_ABOVE_ORACLE_K, "cases": {}}
    for case in chosen:
        log.info("closed-loop case %s", case["name"])
        summ = run_case(case, out, quick=quick, workers=workers, progress=progress,
                        season_dir=None if quick else season_dir,
                        frontier_scales=frontier_scales if case["name"] == FRONTIER_CASE else None,
                        oracle=oracle)
        doc["cases"][case["name"]] = summ
        p = case["prefix"]
        for s in SUMMARY_STRATEGIES:
            for k in SUMMARY_KEYS:
                doc[f"{p}{k}_{s}"] = summ.get(f"{k}_{s}")
            for k in KEYS[len(SUMMARY_KEYS):]:
                if f"{k}_{s}" in summ:
                    doc[f"{p}{k}_{s}"] = summ[f"{k}_{s}"]
        doc[f"{p}mean_t0_oracle_c"] = summ.get("mean_t0_oracle_c")
        doc[f"{p}days_operating"] = summ["days_operating"]
        if "frontier" in summ:
            doc["frontier"] = {"case": case["name"], **summ["frontier"]}
    doc["wall_s"] = time.perf_counter() - t_wall
    doc = json_ready(doc)
    write_atomic(out / "summary.json", (json.dumps(doc, indent=1, allow_nan=False) + "\n").encode())
    write_atomic(out / "summary.md", ("# Closed loop on the emulator\n\n```\n" + table_text(doc) + "\n```\n").encode())
    return doc


def saved_text(out_dir, *, quick: bool = False, cases=None, season_dir="results/season",
               frontier_scales=None) -> str:
    """What an interrupted :func:`run` (same arguments) has saved in ``out_dir`` and will reuse, as the line the
    command line prints: per case the days planned by every strategy and the oracle's days, the frontier's
    fully planned margin scales, and the emulated strategy runs. Reads only."""
    from .oracle import saved_days
    from .store import complete_days

    out = Path(out_dir)
    chosen = cases or (CASES[:1] if quick else CASES)
    if frontier_scales is None:
        frontier_scales = QUICK_FRONTIER_SCALES if quick else FRONTIER_SCALES
    spinup = QUICK_SPINUP_DAYS if quick else SPINUP_DAYS
    parts, total = [], 0

    def plans_dir(case, cfg):
        digest = season_mod.run_digest(case["weather"], cfg)[1]
        shared = Path(season_dir) / "records" / digest if season_dir is not None and not quick else None
        return shared if shared is not None and shared.is_dir() else out / case["name"] / "plans" / digest

    for case in chosen:
        days = case_days(case, quick=quick)
        cfg = season_mod.run_config(quick=quick, overrides=case["overrides"])
        n_plans = complete_days(plans_dir(case, cfg), STRATEGIES, days)
        n_oracle = saved_days(out / "oracle", case["weather"], days, seed=SEED, spinup_days=spinup,
                              tolerance_min=TOLERANCE_MIN)
        text = f"{case['name']}: plans of {n_plans} of {len(days)} days, oracle {n_oracle} of {len(days)} days"
        total += n_plans + n_oracle
        if case["name"] == FRONTIER_CASE and frontier_scales:
            n_front = sum(complete_days(plans_dir(case, season_mod.run_config(
                quick=quick, overrides={**case["overrides"], "robust.margin_scale": float(k)})), ("robust",), days)
                == len(days) for k in frontier_scales)
            if n_front:
                text += f", frontier plans of {n_front} of {len(frontier_scales)} margin scales"
            total += n_front
        parts.append(text)
    n_emu = len(list((out / "emulations").glob("metrics_*.csv")))
    total += n_emu
    if not total:
        return f"interrupted: nothing is saved in {out}/ yet; the same command starts it again"
    return (f"interrupted: saved in {out}/: {'; '.join(parts)}; {n_emu} emulated strategy run{'s' * (n_emu != 1)}; "
            "the same command resumes from them")


def _pct(v):
    return "n/a" if v is None else f"{100 * v:.0f}%"


def _strategy_columns(tol: float) -> list[tuple[str, str]]:
    return [("strategy", "<13"), ("T0 °C", ">7"), ("unmet all", ">10"), ("exceed", ">8"), (f"ok ≤{tol:g}", ">7"),
            ("strict", ">7"), ("ok brk", ">7"), ("collapse", ">9"), ("end>lim", ">8"), ("HP kWh", ">8"),
            ("saving", ">8"), ("vs orc", ">7"), ("T0-orc", ">7"), (">orc", ">5"), ("target", ">8")]


def _strategy_cells(s: dict, st: str) -> list:
    tm = s.get(f"target_met_{st}")
    sv = s.get(f"hp_saving_pct_{st}")
    above = s.get(f"days_above_oracle_{st}")
    return [st, number(s.get(f"mean_t0_applied_{st}"), ".2f"), number(s[f"unmet_minutes_all_floors_{st}"], ".0f"),
            number(s[f"exceed_minutes_{st}"], ".0f"), s[f"days_no_worse_{st}"], s[f"days_no_worse_strict_{st}"],
            f"{s[f'days_no_worse_after_break_{st}']}/{s[f'days_after_break_{st}']}", s[f"collapse_days_{st}"],
            s[f"end_limit_violations_{st}"], number(s[f"hp_electricity_kwh_{st}"], ".0f"),
            "n/a" if sv is None else number(sv, ".1f") + "%", _pct(s.get(f"saving_vs_oracle_{st}")),
            number(s.get(f"median_abs_t0_gap_to_oracle_k_{st}"), ".2f"), "n/a" if above is None else above,
            "-" if tm is None else ("met" if tm else "MISSED")]


def _worse_text(w: dict) -> str:
    return (f"{w['date']} unmet {number(w['unmet_min_all_floors'], '.0f')} vs "
            f"{number(w['unmet_min_all_floors_baseline'], '.0f')} min, exceed {number(w['limit_exceed_min'], '.0f')} vs "
            f"{number(w['limit_exceed_min_baseline'], '.0f')} min, T0 {number(w['charge_setpoint_c'], '.2f')} °C"
            + (", after a break" if w.get("after_break") else "") + (", collapse" if w["collapse"] else ""))


_FRONTIER_TABLE = [("", "<13"), ("scale", ">6"), ("T0 °C", ">7"), ("saving %", ">9"), ("exceed", ">8"),
                     ("unmet all", ">10"), ("ok", ">4"), ("strict", ">7"), ("vs orc", ">7")]


def _frontier_lines(fr: dict) -> list[str]:
    rows = [[r["strategy"], "" if r["margin_scale"] is None else number(r["margin_scale"], "g"),
             number(r["mean_t0_applied_c"], ".2f"), number(r["hp_saving_pct"], ".1f"), number(r["exceed_min"], ".0f"),
             number(r["unmet_min_all_floors"], ".0f"), r["days_no_worse"], r["days_no_worse_strict"],
             _pct(r["saving_vs_oracle"])] for r in fr["rows"]]
    return [f"  frontier ({fr['figure']}): robust margins scaled"] + text_table(_FRONTIER_TABLE, rows, indent="  ") + [""]


def table_text(doc: dict) -> str:
    """Per case: each strategy's charge, comfort (all floors), limit, no-worse days (5-min tolerance and
    strict, after breaks), collapse, end limit, energy and saving figures and the target, then the worse
    days and the frontier."""
    lines = []
    tol = doc.get("tolerance_min", TOLERANCE_MIN)
    for name, s in doc["cases"].items():
        lines += [f"{name}: {s['weather']} {s['first_day']}..{s['last_day']}, forecast {s['forecast_error']}, "
                  f"{s['step_min']}-min plans, {s['days_operating']} operating days "
                  f"({s.get('days_after_break_conventional', 0)} after a weekend or holiday)"]
        lines += text_table(_strategy_columns(tol), [_strategy_cells(s, st) for st in doc.get("strategies", STRATEGIES)
                                                     if f"days_no_worse_{st}" in s], rule="-")
        for st in PROPOSED:
            worse = s.get(f"worse_days_{st}") or []
            if worse:
                more = f"; and {len(worse) - 6} more (summary.json worse_days_{st})" if len(worse) > 6 else ""
                lines.append(f"  {st} worse on {len(worse)} days: " + "; ".join(map(_worse_text, worse[:6])) + more)
        if s.get("oracle_edge_days"):
            lines.append(f"  oracle's edge: above its charge the limit exceedance grows by a median "
                         f"{s['oracle_edge_min_per_k']:.0f} min/K (quartiles {s['oracle_edge_q25_min_per_k']:.0f}-"
                         f"{s['oracle_edge_q75_min_per_k']:.0f}, {s['oracle_edge_days']} days), so the {tol:g}-min "
                         f"tolerance is {s['oracle_edge_tolerance_k']:.2f} K of charge")
        lines += [f"  figure: {s['figure']}", ""]
        if s.get("frontier"):
            lines += _frontier_lines(s["frontier"])
    lines += [(f"columns: unmet all = occupied minutes above the occupants' setpoint + {doc.get('unmet_band_k', 0.5)}"
               " K, summed over floors; exceed = occupied minutes with the coil inlet above the true limit;"),
              (f"  ok ≤{tol:g} / strict = days no worse than conventional in both (within {tol:g} / 0 min); ok brk = "
               "the same among days after a weekend or holiday; end>lim = days the tank outlet ended above the"),
              ("  end limit (17 °C); saving = heat-pump electricity vs conventional; vs orc = saving / the oracle's "
               f"saving; T0-orc = median |T0 - T0 oracle| [K]; >orc = days > {doc.get('t0_above_oracle_k', 0.3)} K "
               "above the oracle"),
              (f"target: proposed strategies no worse than conventional (within {tol:g} min) on >= "
               f"{100 * doc['target_share_no_worse']:.0f} % of operating days; wall time {doc['wall_s']:.0f} s")]
    return "\n".join(lines)

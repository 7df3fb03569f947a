r"""Season study: every operating day of July-August planned by each strategy (DESIGN.md §6, study 2).

The paper's 62-day window (Oh, Kim & Kim 2026, Figs. 15 and 18): for every day of July and
August of the weather's summer (2025 for the typical year, 2018 for ``seoul-2018``) the
charge tonight is decided four ways,

* ``conventional``: :data:`~tescharge.emulator.config.CONVENTIONAL_CHARGE_C` (6 °C) every night,
  the building's current practice; its planned trajectory (the models' forward simulation at
  6 °C, :func:`tescharge.formulation.evaluate`) is recorded too;
* ``fixed``: the paper's problem, the warmest charge that keeps the tank outlet below the coil
  limit with the forecast load (Ipopt);
* ``shaping``: the discharge duty a decision, the room allowed into its comfort band (Ipopt);
* ``robust``: fixed mode with the calibrated back-offs (:attr:`Submodels.backoffs`) times
  ``robust.margin_scale`` (:meth:`~tescharge.planning.config.PlanConfig.robust_backoffs`).

Each day's profiles come from :func:`tescharge.planning.plan.plan_profiles` (the day's
forecast, perfect unless ``forecast.error=realistic``) with the submodels calibrated on the
emulated conventional summer (:func:`~tescharge.planning.calibration.calibrated_submodels`;
``seoul-2018`` is planned with the models calibrated on ``seoul-tmyx``: the building is the
same). Ipopt solves each strategy's day from its own start point (never warm-started from the day
before: the shaping mode's duty schedule is not unique, so a warm start made a day's plan depend on
what the process had planned before it, and a resumed run differ from an uninterrupted one; cold
starts also took fewer iterations), with ``fallback="bisection"``. An infeasible day is
recorded (status, shortfall, binding step) and the season goes on; days without operation
(weekends, Korean holidays) are recorded with status ``"no operation"``.

Resume
------
Records are kept per (strategy, day) in a :class:`~tescharge.studies.store.DayStore` under
``<out>/records/<digest>/``; ``digest`` (:func:`run_digest`) covers the weather, the complete
planning configuration, the calibration key of the planning models (which covers the emulator's
and the surrogates' sources) and the sources of the formulation, the solvers, the planning
pipeline and this module. A killed run, rerun with the same ``--out``, computes only the
missing days; a change of configuration or code starts a new folder (old ones are left, and
are never mixed in). "Warm" in the timings means the emulation and calibration caches are warm;
a rerun that finds its records reuses them and is faster still.

The potential (paper Fig. 15, mean 4.52 K)
-------------------------------------------
The coil limit minus the supply water actually reaching the coil, per operating step under
conventional 6 °C charging, two ways:

(a) **planned**: the planning models' view, ``t_lim_c - t_out_c`` of the conventional
    trajectory (the tank outlet by eq. 13 against the smoothed limit surrogate);
(b) **emulated** (the headline, ``mean_potential_k``): the emulator's truth in the cached
    conventional emulated season, ``true_t_lim_c - t_chws_c`` (the coil's water inlet, after the
    plate heat exchanger) at every 5-min BAS step with the AHU on — the quantity the paper
    computed from its measured data, and the one :mod:`tescharge.emulator.report` reports.
"""
from __future__ import annotations

import hashlib
import json
import logging
import math
import os
import time
from datetime import date, timedelta
from pathlib import Path

import numpy as np
import pandas as pd

from ..emulator.config import CONVENTIONAL_CHARGE_C
from ..errors import InputError
from ..planning.datasets import files_digest
from ..reporting import json_ready, number, text_table
from .store import DayStore, run_days, write_atomic
from .validation.paper import PAPER_SEASON

log = logging.getLogger("tescharge.studies.season")

STRATEGIES = ("conventional", "fixed", "shaping", "robust")
"""The charging strategies, conventional first (the baseline)."""
OPTIMIZED = ("fixed", "shaping", "robust")
"""The strategies that solve the day-ahead problem (each the :func:`tescharge.solvers.solve` mode of that name)."""

PLANNING_WEATHER = {"seoul-2018": "seoul-tmyx"}
"""Weather whose emulated summer the planning models are calibrated on, where it differs (the
2018 file is planned with the typical year's models: the building is the same)."""


def planning_weather(weather: str) -> str:
    """The weather whose emulated summer ``weather`` is planned with: :data:`PLANNING_WEATHER`'s for it, else its
    own."""
    return PLANNING_WEATHER.get(str(weather), str(weather))


def planning_models(weather: str = "seoul-tmyx"):
    """The calibrated submodels every study plans ``weather`` with (the one loader of the studies): those of
    :func:`planning_weather`'s emulated summer (:func:`~tescharge.planning.calibration.calibrated_submodels`,
    cached)."""
    from ..planning.calibration import calibrated_submodels

    return calibrated_submodels(planning_weather(weather))

QUICK_START, QUICK_END = "07-17", "07-21"
"""``--quick``: Thu 17 July - Mon 21 July (three operating days, a weekend between; on the emulated
building the fixed plan is optimal on the Thursday and Friday and infeasible on the Monday)."""
QUICK_STEP_MIN = 15
"""``--quick``: the planning step [min] (``horizon.step_min=15``)."""

RECORD_FIELDS = ("operating", "t0_c", "status", "binding", "binding_time", "shortfall_k", "iterations",
                 "solve_s", "build_s", "t_tank_end_c", "t_out_end_c", "load_kwh", "solver", "message",
                 "envelope_outside_steps", "binding_outside_envelope", "t0_end_limit_c", "t0_fallback_c")
"""Fields of every operating day's record, in the order of the per-day table."""

_PKG = Path(__file__).resolve().parents[1]


# ---------------------------------------------------------------------------------------------
# days, configuration, digest
# ---------------------------------------------------------------------------------------------
def season_year(weather: str) -> int:
    """The calendar year of ``weather``'s July-August: its calibration summer
    (:func:`~tescharge.planning.datasets.summer_period`; 2025 for a typical year, 2018 for ``seoul-2018``)."""
    from ..planning.datasets import summer_period

    return int(summer_period(weather)[0][:4])


def season_days(weather: str = "seoul-tmyx", *, quick: bool = False, start=None, end=None) -> list[date]:
    """The calendar days of the study: July-August of the weather's year (``quick``: 31 Jul - 4 Aug)."""
    year = season_year(weather)
    if start is None:
        start = f"{year}-{QUICK_START}" if quick else f"{year}-07-01"
    if end is None:
        end = f"{year}-{QUICK_END}" if quick else f"{year}-08-31"
    try:
        s, e = pd.Timestamp(start).date(), pd.Timestamp(end).date()
    except (ValueError, TypeError) as exc:
        raise InputError(f"season: bad date {start!r}..{end!r} ({exc})") from None
    if e < s:
        raise InputError(f"season: end {e} is before start {s}")
    return [s + timedelta(days=i) for i in range((e - s).days + 1)]


def operating_days(days) -> dict[date, bool]:
    """Whether the AHUs run on each day (Korean working day: :func:`tescharge.emulator.schedule.working_days`)."""
    from .. import TIMEZONE
    from ..emulator.schedule import working_days

    idx = pd.DatetimeIndex([pd.Timestamp(d) for d in days]).tz_localize(TIMEZONE)
    return dict(zip(days, (bool(v) for v in working_days(idx))))


def run_config(*, quick: bool = False, overrides=None):
    """The planning configuration of a run: defaults, ``overrides`` ({key: value} or ["key=value"]), and
    ``horizon.step_min=15`` for ``quick`` (unless overridden)."""
    from ..planning.config import load_config

    return load_config(None, overrides, presets={"horizon.step_min": QUICK_STEP_MIN} if quick else None)


def _sources_digest() -> str:
    # the code a season record goes through: the formulation, the Ipopt/bisection solvers and the Result
    # (sca.py, the convex-twin baseline, is not on the path), the planning pipeline and this module
    files = sorted((_PKG / "formulation").glob("*.py"))
    files += sorted(f for f in (_PKG / "solvers").glob("*.py") if f.name != "sca.py")
    files += [_PKG / "planning" / n for n in ("plan.py", "forecast.py", "config.py")]
    return files_digest(files + [Path(__file__)])


def run_digest(weather: str, cfg) -> tuple[dict, str]:
    """The inputs that decide a run's per-day records and their 16-hex-digit digest (the store folder)."""
    from ..planning.calibration import calibration_key

    mw = planning_weather(weather)
    inputs = {"weather": str(weather), "models_weather": mw, "config": dict(cfg.values),
              "calibration_key": calibration_key(mw)[1], "sources": _sources_digest(),
              "strategies": list(STRATEGIES)}
    return inputs, hashlib.sha256(json.dumps(json_ready(inputs), sort_keys=True).encode()).hexdigest()[:16]


# ---------------------------------------------------------------------------------------------
# one day
# ---------------------------------------------------------------------------------------------
def _float(v) -> float | None:
    if v is None:
        return None
    v = float(v)
    return v if math.isfinite(v) else None


def conventional_record(prof, settings) -> dict:
    """The conventional day: the models' forward simulation at 6 °C (:func:`tescharge.formulation.evaluate`).

    ``status`` is ``"conventional"``; ``feasible`` says whether 6 °C meets every check in the models'
    view (``violation_k`` <= 0), ``binding`` which check has the least slack; ``potential_planned_k``
    is the day's mean of ``t_lim_c - t_out_c`` [K] and ``potential_steps_k`` its steps.
    """
    from ..formulation import evaluate
    from ..solvers import FEASIBILITY_TOL_K

    t = time.perf_counter()
    ev = evaluate(prof, CONVENTIONAL_CHARGE_C, settings)
    slack = np.asarray(ev["coil_slack_k"], float)
    k = int(np.argmin(slack))
    inside = np.asarray(ev["derived"].coil_in_envelope, bool)
    q = np.asarray(ev["derived"].q_tes_kw, float)
    binding = "coil" if slack[k] <= ev["end_slack_k"] else "end"
    return {
        "operating": True, "t0_c": CONVENTIONAL_CHARGE_C, "status": "conventional",
        "feasible": bool(ev["violation_k"] <= FEASIBILITY_TOL_K), "violation_k": _float(ev["violation_k"]),
        "binding": binding, "binding_time": pd.Timestamp(prof.times[k]).isoformat() if binding == "coil" else None,
        "shortfall_k": _float(ev["violation_k"]) if ev["violation_k"] > FEASIBILITY_TOL_K else None,
        "iterations": 0, "solve_s": time.perf_counter() - t, "build_s": 0.0,
        "t_tank_end_c": _float(ev["t_avg_c"][-1]), "t_out_end_c": _float(ev["t_out_end_c"]),
        "load_kwh": float(q.sum() * prof.step_s / 3600.0), "solver": "forward simulation", "message": "",
        "potential_planned_k": float(slack.mean()), "potential_steps_k": slack.tolist(),
        "envelope_outside_steps": int((~inside).sum()),
        "binding_outside_envelope": bool(binding == "coil" and not inside[k]),
    }


def solved_record(res, prof) -> dict:
    """One optimized strategy's day from its :class:`~tescharge.solvers.Result`."""
    from ..solvers.verify import envelope_counts

    traj = res.trajectory
    n_out, _, binding_out = envelope_counts(traj, res.binding_step)
    rec = {
        "operating": True, "t0_c": _float(res.t0_c), "status": res.status, "binding": res.binding,
        "binding_time": res.binding_time.isoformat() if res.binding_time is not None else None,
        "shortfall_k": _float(res.shortfall_k), "t0_fallback_c": _float(res.fallback_t0_c),
        "iterations": int(res.iterations), "solve_s": float(res.solve_s),
        "build_s": float(res.build_s), "t_out_end_c": _float(res.t_out_end_c), "solver": res.solver,
        "message": res.message,
        "t_tank_end_c": _float(traj["t_avg_c"].iloc[-1]) if len(traj) else None,
        "load_kwh": float(traj["q_tes_kw"].sum() * prof.step_s / 3600.0) if len(traj) else None,
        "warm_start": bool(res.stats.get("warm_start", False)),
        "envelope_outside_steps": n_out, "binding_outside_envelope": binding_out,
    }
    if res.mode == "shaping" and len(traj) and res.status == "optimal":
        # the planned room trajectory, the zone setpoint schedule of the closed-loop study
        rec["t_room_plan_c"] = traj["t_room_c"].astype(float).tolist()
        rec["plan_times"] = [pd.Timestamp(t).isoformat() for t in traj["time"]]
    return rec


# ---------------------------------------------------------------------------------------------
# the season's records
# ---------------------------------------------------------------------------------------------
def _plan_chunk(weather, days, cfg_values, directory, strategies):
    """One worker's contiguous run of days (a top-level function for the process pool)."""
    from ..planning.config import PlanConfig

    return plan_season(weather, days, PlanConfig(dict(cfg_values)), DayStore(directory), strategies=strategies,
                       progress=False, workers=1)


def _plan_parallel(weather, days, cfg, store, strategies, workers, progress) -> dict:
    chunks = [list(c) for c in np.array_split(np.array(days, dtype=object), workers) if len(c)]
    total = len(days) * len(strategies)
    bar = None
    if progress:
        from ..progress import bar as progress_bar

        bar = progress_bar(len(days), f"season {weather} ({len(chunks)} workers)")
    counts = {"computed": 0, "skipped": 0, "failed": 0, "profile_s": 0.0, "solve_s": 0.0}
    from .workers import Executor

    def poll():  # the days every strategy has recorded so far
        bar.n = sum(1 for d in days if all((store.directory / s / f"{d.isoformat()}.json").exists()
                                         for s in strategies))
        bar.refresh()

    tasks = [(weather, c, dict(cfg.values), str(store.directory), tuple(strategies)) for c in chunks]
    # spawned workers: a forked one would inherit this process's open solvers and caches; an interrupt drops the
    # days in progress (not recorded) and keeps the finished ones
    with Executor(len(chunks), spawn=True) as ex:
        for part in ex.map(_plan_chunk, tasks, poll=poll if bar is not None else None):
            for k, v in part.items():
                counts[k] += v
    if bar is not None:
        bar.n = len(days)
        bar.close()
    log.info("planned %d of %d records in %d processes", counts["computed"], total, len(chunks))
    return counts


def plan_season(weather: str, days, cfg, store: DayStore, *, models=None, strategies=STRATEGIES,
                progress: bool = True, workers: int = 1) -> dict:
    """Plan every day of ``days`` for every strategy the store lacks, day by day; return counts.

    Each day's profiles are built once for all strategies (only when one of them is missing);
    each strategy's Ipopt solve starts cold, so a day's plan is the same whatever this process planned
    before it (a resumed run, or one split over other workers, equals an uninterrupted one).
    ``workers > 1`` splits the days into that many contiguous runs, one process each.

    Returns
    -------
    dict
        ``computed``, ``skipped``, ``failed`` (numbers of (strategy, day) records) and ``profile_s``,
        ``solve_s`` (wall times [s]).
    """
    from ..formulation.fixed import end_limit_t0
    from ..planning.plan import plan_day, plan_profiles

    todo_days = [d for d in days if any(not store.has(s, d) for s in strategies)]
    if workers > 1 and len(todo_days) >= 2 * workers:
        return _plan_parallel(weather, list(days), cfg, store, strategies, workers, progress)
    models = models or planning_models(weather)
    settings = cfg.settings()
    backoffs = cfg.robust_backoffs(models)  # the calibration's margins times robust.margin_scale
    op = operating_days(days)
    counts = {"computed": 0, "skipped": 0, "failed": 0, "profile_s": 0.0, "solve_s": 0.0}
    bar = None
    if progress:
        from ..progress import bar as progress_bar

        bar = progress_bar(len(days), f"season {weather}")
    try:
        for d in days:
            todo = [s for s in strategies if not store.has(s, d)]
            counts["skipped"] += len(strategies) - len(todo)
            if todo:
                if not op[d]:
                    for s in todo:
                        run_days(store, s, [d], lambda _d: {"operating": False, "status": "no operation"})
                        counts["computed"] += 1
                else:
                    t = time.perf_counter()
                    try:
                        prof = plan_profiles(d, weather, cfg, models)[0]
                        err = None
                    except Exception as exc:  # noqa: BLE001 - recorded as the day's failure
                        prof, err = None, exc
                    counts["profile_s"] += time.perf_counter() - t
                    for s in todo:
                        def fn(day, s=s, prof=prof, err=err):
                            if err is not None:
                                raise err
                            if s == "conventional":
                                return conventional_record(prof, settings)
                            res = plan_day(models, day, cfg, mode=s, method="ipopt", weather=weather, profiles=prof)
                            rec = solved_record(res, prof)
                            if res.status == "infeasible":
                                rec["t0_end_limit_c"] = _float(end_limit_t0(
                                    prof, settings, backoffs if s == "robust" else None))
                            return rec
                        t = time.perf_counter()
                        out = run_days(store, s, [d], fn)
                        counts["solve_s"] += time.perf_counter() - t
                        counts["computed"] += len(out["computed"])
                        counts["failed"] += len(out["failed"])
            if bar is not None:
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    return counts


def records_table(store: DayStore, days, strategies=STRATEGIES) -> pd.DataFrame:
    """The stored records of ``days`` as one long table (``date, strategy`` then :data:`RECORD_FIELDS` and
    ``potential_planned_k``, ``feasible`` for conventional)."""
    recs = store.records()
    recs = recs[recs["strategy"].isin(strategies) & recs["date"].isin(set(days))]
    for c in RECORD_FIELDS + ("potential_planned_k", "feasible", "violation_k"):
        if c not in recs.columns:
            recs[c] = np.nan
    cols = ["date", "strategy", *RECORD_FIELDS, "potential_planned_k", "feasible", "violation_k"]
    order = {s: i for i, s in enumerate(strategies)}
    recs = recs.assign(_o=recs["strategy"].map(order)).sort_values(["date", "_o"]).drop(columns="_o")
    recs["operating"] = recs["operating"].fillna(False).astype(bool)
    for c in ("t0_c", "shortfall_k", "solve_s", "build_s", "t_tank_end_c", "t_out_end_c", "load_kwh",
              "potential_planned_k", "violation_k", "t0_end_limit_c", "t0_fallback_c"):
        recs[c] = pd.to_numeric(recs[c], errors="coerce")
    return recs[cols].reset_index(drop=True)


def wide_table(long: pd.DataFrame, strategies=STRATEGIES) -> pd.DataFrame:
    """One row per day: ``operating``, then per strategy ``t0_c_<s>``, ``status_<s>``, ``shortfall_k_<s>``,
    ``t_tank_end_c_<s>``, ``load_kwh_<s>``, and the conventional ``potential_planned_k``."""
    days = sorted(long["date"].unique())
    out = pd.DataFrame(index=pd.Index(days, name="date"))
    conv = long[long["strategy"] == strategies[0]].set_index("date")
    out["weekday"] = [pd.Timestamp(d).day_name()[:3] for d in days]
    out["operating"] = long.groupby("date")["operating"].any().reindex(days).to_numpy()
    for s in strategies:
        g = long[long["strategy"] == s].set_index("date").reindex(days)
        for q in ("t0_c", "status", "binding", "shortfall_k", "t_tank_end_c", "t_out_end_c", "load_kwh",
                  "iterations", "solve_s", "binding_outside_envelope", "envelope_outside_steps"):
            out[f"{q}_{s}"] = g[q].to_numpy()
    out["potential_planned_k"] = conv["potential_planned_k"].reindex(days).to_numpy()
    return out


# ---------------------------------------------------------------------------------------------
# the emulator's conventional season: truth potential and collapse days
# ---------------------------------------------------------------------------------------------
def conventional_season(weather: str = "seoul-tmyx", days=None) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The cached conventional emulated July-September of ``weather``'s year: (BAS frame, daily table); when
    ``days`` fall outside it (a season of another period or year), the conventional emulation of those days.

    The BAS frame is :func:`tescharge.planning.datasets.emulated_season`'s (same key, same file); the
    emulator's daily table (:func:`tescharge.emulator.simulate.daily_summary`, with ``collapsed``) is
    kept beside it as ``emulation_<key>.daily.csv``. When either is missing the emulation runs once
    (tens of seconds) and writes both (the Parquet only if absent, exactly as ``emulated_season`` would).
    """
    from ..emulator import emulate_period
    from ..planning.datasets import cache_dir, emulated_season, emulation_key

    year = season_year(weather)
    start, end = f"{year}-07-01", f"{year}-09-30"
    if days and (str(min(days)) < start or str(max(days)) > end):
        start, end = str(min(days)), str(max(days))
    _, key = emulation_key(start, end, weather=weather)
    bas_path = cache_dir() / f"emulation_{key}.parquet"
    daily_path = cache_dir() / f"emulation_{key}.daily.csv"
    if not daily_path.exists():
        log.info("emulating the conventional season %s..%s on %s for its daily table", start, end, weather)
        res = emulate_period(weather, start, end, CONVENTIONAL_CHARGE_C, seed=0, spinup_days=7)
        daily_path.parent.mkdir(parents=True, exist_ok=True)
        tmp = daily_path.with_suffix(f".{os.getpid()}.tmp")
        res.daily.to_csv(tmp)
        tmp.replace(daily_path)
        if not bas_path.exists():
            tmp = bas_path.with_suffix(f".{os.getpid()}.tmp")
            res.bas.to_parquet(tmp)
            tmp.replace(bas_path)
        bas = res.bas
    else:
        bas = emulated_season(start, end, weather=weather)
    daily = pd.read_csv(daily_path, index_col=0)
    daily.index = [date.fromisoformat(str(i)[:10]) for i in daily.index]
    daily["operating"] = daily["operating"].astype(str).str.lower().eq("true")
    daily["collapsed"] = daily["collapsed"].astype(str).str.lower().eq("true")
    return bas, daily


def truth_potential(bas: pd.DataFrame, days) -> pd.Series:
    """``true_t_lim_c - t_chws_c`` [K] at every occupied BAS step of ``days`` (:func:`operating_mask`)."""
    from ..surrogates.data import operating_mask

    sel = bas.index.tz_localize(None).normalize()
    keep = np.isin(np.asarray(sel.date), list(days)) & operating_mask(bas)
    v = (bas["true_t_lim_c"] - bas["t_chws_c"])[keep]
    return v[np.isfinite(v.to_numpy(float))]


# ---------------------------------------------------------------------------------------------
# can the heat pump reach the plans?
# ---------------------------------------------------------------------------------------------
def realisability(long: pd.DataFrame, models, strategies=STRATEGIES[1:]) -> dict:
    """Per strategy, the optimal days whose charge the heat pump cannot reach in one night.

    The night before day D opens with the tank where D-1's plan left it (its planned end state, or the
    conventional day's when D-1 was not planned optimal; after a day without operation the tank is taken as
    recharged, unconstrained); the coldest charge it can reach is that less the most the heat pump delivered in
    one night of the calibration record (:class:`~tescharge.surrogates.charging.ChargingModel`). Without a
    charging model nothing is flagged.

    Returns
    -------
    dict
        ``days_unrealisable_<s>`` and ``unrealisable_<s>`` (``date``, planned ``t0_c``, reachable
        ``t0_reachable_c`` [°C], ``t_start_c`` the tank at the start of the night [°C]).
    """
    charging = getattr(models, "charging", None)
    out = {}
    cap = float(models.tes.capacity_kj_per_k_)
    op = long[long["operating"]]
    conv = op[op["strategy"] == "conventional"].set_index("date")["t_tank_end_c"]
    for s in strategies:
        g = op[op["strategy"] == s].set_index("date")
        rows = []
        if charging is not None:
            for d, r in g.iterrows():
                prev = d - timedelta(days=1)
                if r["status"] != "optimal" or prev not in conv.index:
                    continue
                end = g.at[prev, "t_tank_end_c"] if prev in g.index and g.at[prev, "status"] == "optimal" \
                    else conv.get(prev)
                if end is None or not np.isfinite(end):
                    continue
                reach = float(charging.coldest_start_c(float(end), cap))
                if r["t0_c"] < reach - 1e-9:
                    rows.append({"date": str(d), "t0_c": float(r["t0_c"]), "t0_reachable_c": reach,
                                 "t_start_c": float(end)})
        out[f"days_unrealisable_{s}"] = len(rows)
        out[f"unrealisable_{s}"] = rows
    return out


# ---------------------------------------------------------------------------------------------
# the summary
# ---------------------------------------------------------------------------------------------
def summarize(long: pd.DataFrame, *, potential_truth: pd.Series, daily: pd.DataFrame, days) -> dict:
    """The season's figures (see :func:`run` for the keys)."""
    op = long[long["operating"]]
    n_op = int(op["date"].nunique())
    out: dict = {"days": len(days), "days_operating": n_op,
                 "days_no_operation": int(len(days) - n_op)}
    base = CONVENTIONAL_CHARGE_C
    for s in STRATEGIES:
        g = op[op["strategy"] == s]
        ok = g[g["status"] == "optimal"] if s != "conventional" else g
        out[f"mean_t0_{s}_c"] = _float(ok["t0_c"].mean()) if len(ok) else None
        if s != "conventional":
            out[f"mean_gain_{s}_k"] = _float((ok["t0_c"] - base).mean()) if len(ok) else None
            out[f"days_optimal_{s}"] = len(ok)
            inf = g[g["status"] == "infeasible"]
            fail = g[~g["status"].isin(["optimal", "infeasible"])]
            out[f"days_infeasible_{s}"] = len(inf)
            out[f"days_failed_{s}"] = len(fail)
            out[f"infeasible_{s}"] = [{"date": str(r.date), "shortfall_k": _float(r.shortfall_k),
                                       "binding": r.binding, "binding_time": r.binding_time}
                                      for r in inf.itertuples()]
            out[f"failed_{s}"] = [{"date": str(r.date), "status": r.status, "message": r.message}
                                  for r in fail.itertuples()]
            outside = g[g["binding_outside_envelope"].fillna(False).astype(bool)]
            out[f"days_binding_outside_envelope_{s}"] = len(outside)
            out[f"binding_outside_envelope_{s}"] = [str(d) for d in outside["date"]]
            out[f"mean_iterations_{s}"] = _float(pd.to_numeric(g["iterations"], errors="coerce").mean())
            out[f"mean_solve_s_{s}"] = _float(g["solve_s"].mean())
            out[f"mean_t_tank_end_{s}_c"] = _float(ok["t_tank_end_c"].mean()) if len(ok) else None
        else:
            out["days_conventional_violates_plan"] = int((~g["feasible"].astype(bool)).sum())
            out["mean_t_tank_end_conventional_c"] = _float(g["t_tank_end_c"].mean())
    out["days_infeasible"] = out["days_infeasible_fixed"]
    out["infeasible_days"] = out["infeasible_fixed"]
    out["mean_daily_load_kwh"] = _float(op[op["strategy"] == "conventional"]["load_kwh"].mean())
    # shaping against fixed on the days both are optimal
    f = op[op["strategy"] == "fixed"].set_index("date")
    sh = op[op["strategy"] == "shaping"].set_index("date")
    both = f.index[(f["status"] == "optimal")].intersection(sh.index[sh["status"] == "optimal"])
    out["shaping_minus_fixed_min_k"] = _float((sh.loc[both, "t0_c"] - f.loc[both, "t0_c"]).min()) if len(both) else None
    # potential, both ways
    conv = op[op["strategy"] == "conventional"]
    steps = pd.to_numeric(conv["potential_planned_k"], errors="coerce")
    out["mean_potential_planned_k"] = _float(steps.mean())
    out["mean_potential_truth_k"] = _float(potential_truth.mean()) if len(potential_truth) else None
    out["mean_potential_k"] = out["mean_potential_truth_k"]
    out["potential_headline"] = "truth: emulated conventional season, true_t_lim_c - t_chws_c (AHU on)"
    # collapse days from the emulator's conventional daily table
    dd = daily.loc[[d for d in days if d in daily.index]]
    dd = dd[dd["operating"]]
    out["collapse_days"] = int(dd["collapsed"].sum())
    out["collapse_dates"] = [str(d) for d in dd.index[dd["collapsed"]]]
    out["emulated_operating_days"] = len(dd)
    out["paper"] = PAPER_SEASON
    return out


# ---------------------------------------------------------------------------------------------
# figures
# ---------------------------------------------------------------------------------------------
COLORS = {"conventional": "0.35", "fixed": "tab:blue", "shaping": "tab:green", "robust": "tab:orange"}


def figure_season(long: pd.DataFrame, path) -> Path:
    """Paper Fig. 18 analogue: T0 per day and strategy, end-of-day tank temperature, daily load."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    op = long[long["operating"]]
    fig, axes = plt.subplots(3, 1, figsize=(14, 9), sharex=True, constrained_layout=True)
    for s in STRATEGIES:
        g = op[op["strategy"] == s]
        x = pd.to_datetime(g["date"].astype(str))
        ok = g["status"].isin(["optimal", "conventional"]).to_numpy()
        axes[0].plot(x[ok], g["t0_c"][ok], "o-" if s != "conventional" else "-", ms=3.5, lw=1, color=COLORS[s],
                     label=s)
        bad = g["status"].eq("infeasible").to_numpy()
        if bad.any():
            axes[0].plot(x[bad], np.full(bad.sum(), 5.0), "x", color=COLORS[s], ms=7,
                         label=f"{s}: infeasible (5 °C)")
        failed = g["status"].eq("failed").to_numpy()
        if failed.any():  # no answer: marked on the upper edge, conventional charging applies
            axes[0].plot(x[failed], np.full(failed.sum(), 13.0), "v", mfc="none", color=COLORS[s], ms=8,
                         label=f"{s}: failed (no plan)")
        axes[1].plot(x[ok], g["t_tank_end_c"][ok], "o-", ms=3, lw=0.9, color=COLORS[s], label=s)
    conv = op[op["strategy"] == "conventional"]
    axes[2].bar(pd.to_datetime(conv["date"].astype(str)), conv["load_kwh"], width=0.8, color="tab:blue", alpha=0.7,
                label="forecast TES discharge (conventional plan)")
    axes[0].set_ylabel("charge T0 [°C]")
    axes[0].set_title("Charge per operating day (Fig. 18 analogue)")
    axes[1].set_ylabel("planned tank mean at end of day [°C]")
    axes[2].set_ylabel("daily TES load [kWh]")
    axes[2].set_xlabel("day")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def figure_potential(planned_steps: np.ndarray, truth: np.ndarray, path) -> Path:
    """Potential histograms (paper Fig. 15): planning models' view and the emulator's truth."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    fig, ax = plt.subplots(figsize=(8, 4.5), constrained_layout=True)
    bins = np.linspace(min(np.nanmin(planned_steps), np.nanmin(truth), 0.0),
                       max(np.nanmax(planned_steps), np.nanmax(truth)), 40)
    ax.hist(truth, bins=bins, alpha=0.55, density=True, color="tab:red",
            label=f"emulator truth: T_lim - coil inlet, mean {np.nanmean(truth):.2f} K")
    ax.hist(planned_steps, bins=bins, alpha=0.55, density=True, color="tab:blue",
            label=f"planning models: T_lim - tank outlet, mean {np.nanmean(planned_steps):.2f} K")
    paper_k = PAPER_SEASON["mean_potential_k"]
    ax.axvline(paper_k, color="k", ls="--", lw=1, label=f"paper mean {paper_k} K")
    ax.set_xlabel("potential under conventional 6 °C charging [K]")
    ax.set_ylabel("density [1/K]")
    ax.set_title("Potential per operating step (Fig. 15 analogue)")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.grid(alpha=0.3)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# ---------------------------------------------------------------------------------------------
# the study
# ---------------------------------------------------------------------------------------------
def run(out_dir="results/season", *, quick: bool = False, weather: str = "seoul-tmyx", overrides=None,
        start=None, end=None, progress: bool = True, workers: int | None = None, **_ignored) -> dict:
    """Plan the season for every strategy, write the tables, figures and summary; return the summary.

    Writes into ``out_dir``: ``days.csv`` (one row per day, each strategy's columns), ``records.csv``
    (one row per (day, strategy)), ``season_t0.png`` (Fig. 18 analogue), ``potential.png`` (Fig. 15
    analogue, both views), ``summary.json``, ``summary.md``; the per-day records under
    ``records/<digest>/``.

    ``summary.json`` keys: ``days_operating, days_infeasible`` (fixed mode; per strategy
    ``days_infeasible_<s>`` and ``infeasible_<s>`` with shortfalls), ``mean_t0_<s>_c`` (over the days the
    strategy is optimal), ``mean_gain_<s>_k`` (mean of T0 - 6 °C over those days), ``mean_potential_k``
    (the headline: emulator truth) and ``mean_potential_planned_k``, ``collapse_days`` (the emulator's
    conventional daily table), ``wall_s``, ``paper`` and the run's digest and timings.

    ``workers``: processes planning the days (default 2 for the season, 1 for ``quick``).
    """
    from .store import exclusive_folder

    with exclusive_folder(out_dir):  # a second run into the same folder is refused, not mixed in
        return _run(out_dir, quick=quick, weather=weather, overrides=overrides, start=start, end=end,
                    progress=progress, workers=workers)


def _run(out_dir="results/season", *, quick: bool = False, weather: str = "seoul-tmyx", overrides=None,
         start=None, end=None, progress: bool = True, workers: int | None = None) -> dict:
    """The body of :func:`run`, with the output folder held."""
    t_wall = time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    days = season_days(weather, quick=quick, start=start, end=end)
    cfg = run_config(quick=quick, overrides=overrides)
    from ..weather import load_weather

    load_weather(weather, step_min=60, start=str(days[0]), end=str(days[-1]))  # the reader's WeatherError
    timings = {}
    # the emulated conventional season first: on a fresh clone its one emulation gives both the BAS frame
    # the calibration fits on and the daily table (collapse days)
    t = time.perf_counter()
    bas, daily = conventional_season(weather, days)
    timings["emulation_s"] = time.perf_counter() - t
    t = time.perf_counter()
    mw = planning_weather(weather)
    models = planning_models(weather)
    timings["calibration_s"] = time.perf_counter() - t
    inputs, digest = run_digest(weather, cfg)
    store = DayStore(out / "records" / digest)
    (store.directory / "inputs.json").write_text(json.dumps(json_ready(inputs), indent=1))
    log.info("season %s %s..%s, %d days, records in %s", weather, days[0], days[-1], len(days), store.directory)
    t = time.perf_counter()
    workers = workers or (1 if quick else min(2, os.cpu_count() or 1))
    counts = plan_season(weather, days, cfg, store, models=models, progress=progress, workers=workers)
    timings["plan_s"] = time.perf_counter() - t
    long = records_table(store, days)
    truth = truth_potential(bas, [d for d in days if operating_days(days)[d]])
    summary = summarize(long, potential_truth=truth, daily=daily, days=days)
    summary.update(realisability(long, models))
    t = time.perf_counter()
    long.to_csv(out / "records.csv", index=False)
    wide = wide_table(long)
    wide.to_csv(out / "days.csv")
    conv_recs = [store.get("conventional", d) for d in days]
    steps = np.concatenate([np.asarray(r["potential_steps_k"], float) for r in conv_recs
                            if r and r.get("potential_steps_k")] or [np.array([np.nan])])
    figs = [figure_season(long, out / "season_t0.png"), figure_potential(steps, truth.to_numpy(float),
                                                                         out / "potential.png")]
    timings["figures_s"] = time.perf_counter() - t
    summary.update(weather=str(weather), models_weather=mw, quick=bool(quick), first_day=str(days[0]),
                   last_day=str(days[-1]), step_min=cfg.step_min, forecast_error=cfg["forecast.error"],
                   forecast_seed=cfg["forecast.seed"], digest=digest,
                   records_dir=str(store.directory), records_computed=counts["computed"],
                   records_reused=counts["skipped"], records_failed=counts["failed"],
                   workers=workers,
                   timings_s={**timings, "profiles_s": counts["profile_s"], "solves_s": counts["solve_s"]},
                   figures=[p.name for p in figs], tables=["days.csv", "records.csv"])
    summary["wall_s"] = time.perf_counter() - t_wall
    doc = json_ready(summary)
    write_atomic(out / "summary.json", (json.dumps(doc, indent=1, allow_nan=False) + "\n").encode())
    write_atomic(out / "summary.md", (markdown(doc) + "\n").encode())
    return doc


def table_text(s: dict) -> str:
    """The season at a glance: one line per strategy, then the potential and collapse next to the paper."""
    lines = [(f"Season {s['first_day']}..{s['last_day']} ({s['weather']}, models of {s['models_weather']}, "
             f"{s['step_min']}-min step, forecast {s['forecast_error']}): {s['days_operating']} operating days, "
             f"{s['days_no_operation']} without operation"), ""]
    rows = [["conventional", number(s["mean_t0_conventional_c"], ".2f"), "-", s["days_operating"], "-", "-",
             number(s["mean_t_tank_end_conventional_c"], ".2f"), "-"]]
    for st in OPTIMIZED:
        ms = s.get(f"mean_solve_s_{st}")
        rows.append([st, number(s[f"mean_t0_{st}_c"], ".2f"), number(s[f"mean_gain_{st}_k"], "+.2f"),
                     s[f"days_optimal_{st}"], s[f"days_infeasible_{st}"], s[f"days_failed_{st}"],
                     number(s[f"mean_t_tank_end_{st}_c"], ".2f"), number(None if ms is None else 1e3 * ms, ".0f")])
    lines += text_table([("strategy", "<13"), ("mean T0 [°C]", ">13"), ("gain [K]", ">10"), ("optimal", ">9"),
                         ("infeas.", ">9"), ("failed", ">8"), ("end tank [°C]", ">15"), ("solve [ms]", ">12")],
                        rows, rule="-")
    p = s["paper"]
    lines.append("")
    lines += text_table([("figure", "<58"), ("tescharge", ">12"), ("paper", ">9")], [
        ["mean gain over conventional, fixed [K]", number(s["mean_gain_fixed_k"], ".2f"), p["mean_gain_k"]],
        ["mean potential, emulator truth (headline) [K]", number(s["mean_potential_truth_k"], ".2f"),
         p["mean_potential_k"]],
        ["mean potential, planning models [K]", number(s["mean_potential_planned_k"], ".2f"), ""],
        ["collapse days (emulated conventional season)", f"{s['collapse_days']} of {s['emulated_operating_days']}",
         p["collapse_days"]],
        ["operating days", s["days_operating"], ""]], rule="-")
    if s["infeasible_fixed"]:
        lines += ["", "infeasible days (fixed): " + ", ".join(
            f"{r['date']} ({r['binding']}, short {number(r['shortfall_k'], '.2f')} K)" for r in s["infeasible_fixed"])]
    for st in STRATEGIES[1:]:
        if s.get(f"unrealisable_{st}"):
            lines.append(f"beyond the heat pump's night ({st}): " + ", ".join(
                f"{r['date']} (planned {number(r['t0_c'], '.2f')}, reachable {number(r['t0_reachable_c'], '.2f')} °C)"
                for r in s[f"unrealisable_{st}"]))
    for st in ("shaping", "robust"):
        if s[f"infeasible_{st}"]:
            lines.append(f"infeasible days ({st}): " + ", ".join(
                f"{r['date']} (short {number(r['shortfall_k'], '.2f')} K)" for r in s[f"infeasible_{st}"]))
    for st in OPTIMIZED:
        days = s.get(f"binding_outside_envelope_{st}") or []
        if days:
            lines.append(f"WARNING ({st}): on {len(days)} day(s) the binding step's coil inputs lie outside the "
                         "coil limit's fitted envelope (its limit is the envelope's boundary value): "
                         + ", ".join(days))
    for st in OPTIMIZED:
        for r in s[f"failed_{st}"]:
            lines.append(f"FAILED {st} {r['date']}: {r['status']} {r['message']}")
    return "\n".join(lines)


def markdown(s: dict) -> str:
    """``summary.md``: the table, where the figures are, and how the figures are defined."""
    return "\n".join([
        "# Season study: proposed charging against conventional", "", "```", table_text(s), "```", "",
        ("* Gains: mean of T0 - 6 °C over the days the strategy is optimal (infeasible days are listed, "
        "not averaged)."),
        ("* Potential: coil limit minus supply water under conventional operation, per operating step; "
        "headline = emulator truth (`true_t_lim_c - t_chws_c`, cached emulated season), the planning "
        "models' view = `t_lim_c - t_out_c` of the conventional trajectory."),
        ("* Collapse days: the emulator's conventional daily table (bottom sensor within 2 K of the top, "
        "top above 12 °C, at the end of operation)."),
        (f"* Figures: `{s['figures'][0]}` (Fig. 18 analogue), `{s['figures'][1]}` (Fig. 15 analogue); tables "
        f"`days.csv`, `records.csv`; per-day records in `records/{s['digest']}/`."),
        f"* Wall time {s['wall_s']:.1f} s ({s['records_computed']} records computed, {s['records_reused']} reused).",
    ])

r"""The oracle: the warmest charge the building itself could have taken, day by day.

The physical limit of this decision (DESIGN.md §6, study 3). For each judged day in order, from
the state the oracle's own previous days left, the oracle plays the day on the emulator
(:class:`tescharge.emulator.Building`) at trial charge setpoints and keeps the warmest whose day
is **no worse than conventional charging from the same state**:

* unmet minutes on all floors at most the conventional day's plus ``tolerance_min``,
* minutes with the coil inlet above the coil's true limit at most the conventional day's plus
  ``tolerance_min``,
* the tank outlet at the end of occupied operation at most the discharge limit (17 °C) - or, on a
  day whose conventional charge breaks that limit itself, at most the conventional day's outlet
  (no worse than conventional there too).

Both are judged with :func:`tescharge.studies.closed_loop.day_metrics`, the yardstick every
strategy is judged with. The conventional charge meets the rule by definition, so the search runs
by bisection on [6 °C, 13 °C]: first 13 °C, then halving the bracket until it is at most
``resolution_k`` wide (9 trials at 0.05 K); the answer is the bracket's feasible end. The search
assumes that a warmer charge never makes a day better; where the building is not monotone in the
charge the oracle may miss a warmer feasible charge, never report an infeasible one. Days without
occupancy that lead into an occupied day (a weekend before its Monday) are charged like that day: the
search runs over the block, each trial charging every night of it, and judges its occupied day; days
without occupancy after the last judged occupied day are charged conventionally.

Every finished day is stored at once (a :class:`~tescharge.studies.store.DayStore` record with its
trials, plus the plant's end state as bytes beside it), so a killed run resumes from the last
finished day and gives the same answers.
"""
from __future__ import annotations

import hashlib
import itertools
import json
import logging
import time
from datetime import date, timedelta
from pathlib import Path

import numpy as np
import pandas as pd

from ..emulator import CONVENTIONAL_CHARGE_C, Building, BuildingConfig, PlantState
from ..errors import InputError
from .closed_loop import DAY_COLUMNS, TOLERANCE_MIN, day_metrics
from .store import DayStore, write_atomic

log = logging.getLogger("tescharge.studies.oracle")

RESOLUTION_K = 0.05
"""Width of the final bisection bracket [K]."""
STRATEGY = "oracle"


def _as_date(d) -> date:
    return pd.Timestamp(d).date()


def oracle_key(weather, start, end, *, seed: int, spinup_days: int, config: BuildingConfig,
               tolerance_min: float, resolution_k: float) -> tuple[dict, str]:
    """The inputs that decide the oracle's days and their 16-hex-digit digest (its store folder)."""
    from ..planning.datasets import emulation_key, files_digest
    from . import closed_loop

    inputs = {"weather": str(weather), "start": str(start), "end": str(end), "seed": int(seed),
              "spinup_days": int(spinup_days), "config": repr(config), "tolerance_min": float(tolerance_min),
              "resolution_k": float(resolution_k), "src": emulation_key(weather=str(weather))[0]["src"],
              # the search and the yardstick it judges each trial with
              "oracle_src": files_digest([Path(__file__), Path(closed_loop.__file__)])}
    return inputs, hashlib.sha256(json.dumps(inputs, sort_keys=True).encode()).hexdigest()[:16]


def saved_days(store_dir, weather, days, *, seed: int = 0, spinup_days: int = 7, config: BuildingConfig | None = None,
               tolerance_min: float = TOLERANCE_MIN, resolution_k: float = RESOLUTION_K) -> int:
    """How many of ``days`` a rerun of :func:`oracle_metrics` (same arguments) would reuse from ``store_dir``: the
    leading run of days whose record and end state are both on disk. Reads only; creates nothing."""
    days = [_as_date(d) for d in days]
    if not days:
        return 0
    _, digest = oracle_key(weather, days[0], days[-1], seed=seed, spinup_days=spinup_days,
                           config=config or BuildingConfig(), tolerance_min=tolerance_min, resolution_k=resolution_k)
    folder = Path(store_dir) / digest
    if not folder.is_dir():
        return 0
    store = DayStore(folder)
    n = 0
    for d in days:
        if not (folder / "states" / f"{d.isoformat()}.npz").is_file() or store.get(STRATEGY, d) is None:
            break
        n += 1
    return n


def _judge(result, charge_c: float, day: date) -> pd.Series:
    """The closed loop's metrics of one emulated charge day."""
    result.meta.update(report_start=day.isoformat(), report_end=day.isoformat(),
                       charge_plan={day.isoformat(): {"planned_c": charge_c, "applied_c": charge_c, "fallback": False}})
    return day_metrics(result).loc[day]


def acceptable(trial: pd.Series, conventional: pd.Series, *, tolerance_min: float, end_limit_c: float) -> bool:
    """Whether a trial day is no worse than the conventional day from the same state (module docstring)."""
    end_limit = max(end_limit_c, float(conventional["t_tes_out_end_c"]))
    return bool(trial["unmet_min_all_floors"] <= conventional["unmet_min_all_floors"] + tolerance_min
                and trial["limit_exceed_min"] <= conventional["limit_exceed_min"] + tolerance_min
                and trial["t_tes_out_end_c"] <= end_limit + 1e-9)


EDGE_RANGE_K = (0.2, 2.0)
"""Trials this far above the oracle's charge [K] give its edge slope (:func:`edge_slope`): beyond the final
bisection bracket, within the range where the exceedance still grows about linearly."""


def edge_slope(trials, t0_c: float, exceed_min: float, range_k=EDGE_RANGE_K) -> float:
    """How fast the limit exceedance grows above the oracle's charge [min/K]: the least-squares slope through the
    oracle's own point of the trials ``range_k`` above it (NaN without one).

    The closed loop's "no worse" tolerance divided by this is how far above the oracle a plan may charge before the
    day counts as worse [K]: the precision a plan needs.

    Parameters
    ----------
    trials : list of dict
        The search's trials (:func:`search_day`): ``charge_setpoint_c`` [C] and ``limit_exceed_min`` [min].
    t0_c : float
        The oracle's charge [C].
    exceed_min : float
        The exceedance at it [min].
    range_k : (float, float)
        The trials used: ``low < charge - t0_c <= high`` [K].
    """
    lo, hi = (float(v) for v in range_k)
    pts = [(float(t["charge_setpoint_c"]) - float(t0_c), float(t["limit_exceed_min"]) - float(exceed_min))
           for t in trials if lo < float(t["charge_setpoint_c"]) - float(t0_c) <= hi]
    if not pts:
        return float("nan")
    dx, dy = (np.array(v, float) for v in zip(*pts))
    return float(np.dot(dx, dy) / np.dot(dx, dx))


def _run_block(building: Building, state: PlantState, charge: float, n_days: int):
    """``n_days`` charge days from ``state``, every night at ``charge``: (the days' metrics rows, their end states)."""
    rows, states = [], []
    for _ in range(n_days):
        day = building.day_of(state)
        res, state = building.run_day(state, charge)
        rows.append(_judge(res, charge, day))
        states.append(state)
    return rows, states


def search_day(building: Building, state: PlantState, *, tolerance_min: float = TOLERANCE_MIN,
               resolution_k: float = RESOLUTION_K, lead_days: int = 0):
    """The oracle's charge for the day ``state`` starts, or for the day after ``lead_days`` days without
    occupancy that are charged like it (module docstring).

    Returns
    -------
    (charge [C], the judged day's metrics row, the state after it, the trials, the block)
        Each trial: ``charge_setpoint_c``, ``unmet_min_all_floors``, ``limit_exceed_min``,
        ``t_tes_out_end_c``, ``acceptable``. ``block``: ``(metrics rows, end states, conventional metrics
        rows)`` of every day of the block at the chosen charge (the judged day last).
    """
    cfg = building.config
    n = int(lead_days) + 1
    conv_rows, conv_states = _run_block(building, state, CONVENTIONAL_CHARGE_C, n)
    conv, conv_state = conv_rows[-1], conv_states[-1]
    trials = []

    def record(t, m, ok):
        trials.append({"charge_setpoint_c": t, "unmet_min_all_floors": float(m["unmet_min_all_floors"]),
                       "limit_exceed_min": float(m["limit_exceed_min"]),
                       "t_tes_out_end_c": float(m["t_tes_out_end_c"]), "acceptable": ok})

    record(CONVENTIONAL_CHARGE_C, conv, True)
    if not bool(conv["operating"]):
        return CONVENTIONAL_CHARGE_C, conv, conv_state, trials, (conv_rows, conv_states, conv_rows)
    best = (CONVENTIONAL_CHARGE_C, (conv_rows, conv_states))
    lo, hi = CONVENTIONAL_CHARGE_C, float(cfg.tank.max_charge_c)
    probe = hi
    while True:
        rows, states = _run_block(building, state, probe, n)
        m = rows[-1]
        ok = acceptable(m, conv, tolerance_min=tolerance_min, end_limit_c=cfg.tank.discharge_limit_c)
        record(probe, m, ok)
        if ok:
            lo, best = probe, (probe, (rows, states))
        else:
            hi = probe
        if (ok and probe == cfg.tank.max_charge_c) or hi - lo <= resolution_k:
            break
        probe = round(0.5 * (lo + hi), 6)
    t0, block = best
    return t0, block[0][-1], block[1][-1], trials, (*block, conv_rows)


def oracle_metrics(weather, days, *, seed: int = 0, spinup_days: int = 7, config: BuildingConfig | None = None,
                   store_dir=None, tolerance_min: float = TOLERANCE_MIN, resolution_k: float = RESOLUTION_K,
                   progress: bool = False) -> pd.DataFrame:
    """The oracle over consecutive ``days``: per-day metrics of what the building did under it.

    Parameters
    ----------
    weather : str or path
        A :func:`tescharge.weather.load_weather` source.
    days : sequence of date-like
        The judged days (consecutive, in order).
    seed, spinup_days, config
        As for :func:`tescharge.studies.closed_loop.run_strategy` (the same seed gives the same
        occupancy and noise as the strategies judged beside it); the spin-up is charged
        conventionally.
    store_dir : path, optional
        Where finished days are kept (under a folder named by :func:`oracle_key`); a rerun
        resumes from the last finished day. None: nothing is kept.
    tolerance_min : float
        The "no worse" tolerance [min].
    resolution_k : float
        Width of the final bisection bracket [K].
    progress : bool
        Show a bar over the days.

    Returns
    -------
    DataFrame
        Index ``date``, the columns of :func:`~tescharge.studies.closed_loop.day_metrics` with
        ``charge_setpoint_c`` the oracle's charge, plus ``trials`` (emulated days tried),
        ``edge_exceed_min_per_k`` (:func:`edge_slope`; NaN on a block's earlier days) and
        ``conventional_unmet_min_all_floors``, ``conventional_limit_exceed_min``,
        ``conventional_t_tes_out_end_c`` (the same day charged conventionally from the same state).
        ``attrs``: ``wall_s``, ``days_computed``, ``days_reused``, ``store``.
    """
    from ..weather import load_weather

    t_wall = time.perf_counter()
    cfg = config or BuildingConfig()
    days = [_as_date(d) for d in days]
    if not days:
        raise InputError("oracle_metrics: no days to judge")
    if any(b - a != timedelta(days=1) for a, b in itertools.pairwise(days)):
        raise InputError("oracle_metrics: the days must be consecutive and in order (each starts from the "
                         "state the one before left)")
    if spinup_days < 1:
        raise InputError(f"spinup_days={spinup_days}: at least one spin-up day is needed")
    first_sim = days[0] - timedelta(days=spinup_days)
    step_min = int(cfg.step_s / 60)
    w = load_weather(weather, step_min=step_min, start=pd.Timestamp(first_sim), end=pd.Timestamp(days[-1]))
    building = Building(w, config=cfg, seed=seed)

    store = None
    if store_dir is not None:
        _, digest = oracle_key(weather, days[0], days[-1], seed=seed, spinup_days=spinup_days, config=cfg,
                               tolerance_min=tolerance_min, resolution_k=resolution_k)
        store = DayStore(Path(store_dir) / digest)
    # resume: the longest run of finished days whose record and end state are both readable
    state, records = None, {}
    if store is not None:
        for d in days:
            path = store.directory / "states" / f"{d.isoformat()}.npz"
            rec = store.get(STRATEGY, d)
            if rec is None or not path.exists():
                break
            try:
                state = PlantState.from_bytes(path.read_bytes())
            except (OSError, ValueError, KeyError) as exc:
                log.warning("oracle: unreadable state %s (%s); the day is redone", path, exc)
                break
            records[d] = rec
    done = len(records)
    if state is None:
        state = building.initial_state(CONVENTIONAL_CHARGE_C)
        while building.day_of(state) < days[0]:
            _, state = building.run_day(state, CONVENTIONAL_CHARGE_C, keep_trace=False)
    bar = None
    if progress:
        from ..progress import bar as progress_bar

        bar = progress_bar(len(days), "oracle", initial=done)
    occupied = set(pd.DatetimeIndex(building.index[building.occupied]).date)
    try:
        i = done
        while i < len(days):
            d = days[i]
            if building.day_of(state) != d:
                raise RuntimeError(f"oracle: the plant is at {building.day_of(state)}, expected {d}")
            # a break before an occupied day is charged like that day: one block, one search
            j = i
            while j < len(days) and days[j] not in occupied:
                j += 1
            lead = j - i if j < len(days) else 0
            block_days = days[i:i + lead + 1]
            t_day = time.perf_counter()
            t0, _, state, trials, (rows, states, conv_rows) = search_day(
                building, state, tolerance_min=tolerance_min, resolution_k=resolution_k, lead_days=lead)
            wall = time.perf_counter() - t_day
            # the judged day is stored first: a run killed part-way through a block finds the block's first day
            # missing and redoes the whole block
            for k in reversed(range(len(block_days))):
                bd = block_days[k]
                last = k == len(block_days) - 1
                own_conv = [{"charge_setpoint_c": CONVENTIONAL_CHARGE_C, "acceptable": True,
                             **{c: float(conv_rows[k][c]) for c in ("unmet_min_all_floors", "limit_exceed_min",
                                                                    "t_tes_out_end_c")}}]
                rec = {"t0_oracle_c": t0, "metrics": rows[k].to_dict(), "trials": trials if last else own_conv,
                       "block_of": str(block_days[-1]), "wall_s": wall if last else 0.0}
                if store is not None:
                    write_atomic(store.directory / "states" / f"{bd.isoformat()}.npz", states[k].to_bytes())
                    store.put(STRATEGY, bd, rec)
                records[bd] = rec
            i += len(block_days)
            if bar is not None:
                bar.update(len(block_days))
    finally:
        if bar is not None:
            bar.close()
    rows = []
    for d in days:
        rec = records[d]
        row = dict(rec["metrics"])
        conv = rec["trials"][0]
        row.update(date=d, trials=len(rec["trials"]) - 1,
                   edge_exceed_min_per_k=edge_slope(rec["trials"], rec["t0_oracle_c"], row["limit_exceed_min"]),
                   conventional_unmet_min_all_floors=conv["unmet_min_all_floors"],
                   conventional_limit_exceed_min=conv["limit_exceed_min"],
                   conventional_t_tes_out_end_c=conv["t_tes_out_end_c"])
        rows.append(row)
    extra = ["trials", "edge_exceed_min_per_k", "conventional_unmet_min_all_floors", "conventional_limit_exceed_min",
             "conventional_t_tes_out_end_c"]
    out = pd.DataFrame(rows).set_index("date")[[*DAY_COLUMNS, *extra]]
    for c in ("operating", "fallback", "end_limit_held", "collapse"):
        if c in out:
            out[c] = out[c].astype(bool)
    out.attrs.update(wall_s=time.perf_counter() - t_wall, days_computed=len(days) - done, days_reused=done,
                     store=None if store is None else str(store.directory))
    return out

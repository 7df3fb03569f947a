"""Closed loop: apply each day's planned charge (and room trajectory) to the emulator and judge it.

The field test the paper could not do (DESIGN.md §6, study 3). A strategy is a table of
charge setpoints, one per day (the charge for the night leading into that day), and
optionally a planned room-temperature trajectory; :func:`run_strategy` plays it on the
virtual building, :func:`day_metrics` turns the run into one row per day from the
emulator's hidden truths, and :func:`compare` sets strategies against conventional
charging day by day.

Conventions
-----------
* **Day D's charge** is the heat pump's run in the off-peak window that leads into D,
  from ``window_start_hour`` (22:00) on D-1 to ``window_end_hour`` (08:00) on D; that is
  the energy :func:`day_metrics` attributes to D (columns ``charge_kwh``, ``hp_kwh``, ``cop``).
  The heat pump starts at 22:00 on D-1 (at 480 kW, two hours before midnight are a quarter
  or more of a night's charge), so the evening of D-1 must be in the result: :func:`run_strategy`
  keeps the last spin-up day in it (``meta["report_start"]`` names the first judged day).
* **Fallback.** A day the plan leaves out, or gives as NaN (a failed plan), is charged to
  :data:`~tescharge.emulator.CONVENTIONAL_CHARGE_C` and marked ``fallback=True``.
* **Resolution.** With the emulator's 1-min trace (the default of :func:`run_strategy`)
  every minute counts; from the 5-min BAS frame alone each 5-min point counts 5 min.
* **The yardstick.** Comfort is judged against the *occupants'* setpoint
  (``control.setpoint_c``, or an explicit occupant schedule), never against the zone schedule
  a strategy played (a shaping plan's room trajectory), and, like the coil limit, over
  *occupied* minutes (:func:`occupied_mask`), not while an optimal start runs the AHUs
  early; on every floor. A day is *no worse* than conventional when its all-floor unmet
  minutes and its minutes above the coil limit are each within :data:`TOLERANCE_MIN` of
  conventional's (:func:`compare`, which reports the strict count beside it).
"""
from __future__ import annotations

import logging
import math
from collections.abc import Mapping
from datetime import date, timedelta

import numpy as np
import pandas as pd

from ..emulator import CONVENTIONAL_CHARGE_C, BuildingConfig, EmulationResult, emulate
from ..emulator.schedule import ahu_on, working_days
from ..errors import InputError

log = logging.getLogger("tescharge.studies.closed_loop")

UNMET_BAND_K = 0.5
"""A minute is unmet when the room air is more than this above the occupants' setpoint [K]."""

TOLERANCE_MIN = 5.0
"""A day is *no worse* than the baseline when its all-floor unmet minutes and its exceedance minutes
each exceed the baseline's by at most this [min]; the strict reading (0 min) is reported beside it."""

T0_ABOVE_ORACLE_K = 0.3
"""A charge warmer than the oracle's by more than this counts as a day above the oracle [K]."""

DAY_COLUMNS = (
    "operating", "charge_setpoint_c", "t0_planned_c", "fallback", "t0_actual_c", "t0_gap_k", "t0_outlet_c",
    "t_tank_end_c", "t_tes_out_end_c", "end_limit_held", "t_tes_out_max_c", "collapse",
    "unmet_min", "unmet_min_all_floors", "unmet_min_worst_floor", "unmet_any_floor_min", "unmet_max_k",
    "limit_exceed_min", "limit_margin_min_k", "charge_kwh", "hp_kwh", "cop", "coil_kwh",
)
"""Columns of :func:`day_metrics`, in order (the oracle's per-day frame has the same)."""

BOOL_COLUMNS = ("operating", "fallback", "end_limit_held", "collapse")
"""The boolean columns of :data:`DAY_COLUMNS` (for readers of a CSV copy)."""


# ---------------------------------------------------------------------------
# running a strategy
def _as_date(d) -> date:
    return pd.Timestamp(d).date()


def charge_plan(charge_c, days: list[date], *, config: BuildingConfig | None = None) -> pd.DataFrame:
    """The charge each day gets: the planned one, or the conventional fallback.

    Parameters
    ----------
    charge_c : float or mapping date -> float
        Planned charge setpoint [C] for the night leading into each day; one value for
        every day. Missing days and NaN values fall back to
        :data:`~tescharge.emulator.CONVENTIONAL_CHARGE_C`.
    days : list of date
        The days to plan.
    config : BuildingConfig, optional
        Gives the tank's charging range (default 5-13 C).

    Returns
    -------
    DataFrame
        Index ``date``; columns ``planned_c`` (NaN where nothing usable was planned),
        ``applied_c`` [C] and ``fallback`` (bool).

    Raises
    ------
    ValueError
        A planned charge outside the tank's charging range (the message names the day
        and the value).
    """
    cfg = config or BuildingConfig()
    lo, hi = cfg.tank.min_charge_c, cfg.tank.max_charge_c
    if isinstance(charge_c, (Mapping, pd.Series)):
        items = {_as_date(k): (np.nan if v is None else float(v)) for k, v in dict(charge_c).items()}
        outside = sorted(d for d in items if d not in set(days))
        if outside:
            log.warning("charge plan names %d day(s) outside the run, first %s; ignored",
                        len(outside), outside[0].isoformat())
    else:
        items = {d: float(charge_c) for d in days}
    rows = []
    for d in days:
        v = items.get(d, np.nan)
        if math.isnan(v):
            rows.append((d, np.nan, CONVENTIONAL_CHARGE_C, True))
            continue
        if not (lo <= v <= hi):
            raise InputError(f"planned charge {v!r} C for {d.isoformat()} is outside the tank's "
                             f"{lo:g}-{hi:g} C charging range")
        rows.append((d, v, v, False))
    plan = pd.DataFrame(rows, columns=["date", "planned_c", "applied_c", "fallback"]).set_index("date")
    return plan


def zone_setpoint_schedule(planned: pd.Series | None, index: pd.DatetimeIndex, *,
                           config: BuildingConfig | None = None) -> pd.Series:
    """The zone setpoint on the emulator's grid [C]: the planned trajectory during
    operating hours, the default setpoint elsewhere.

    Parameters
    ----------
    planned : Series or None
        Planned room temperature [C] on a tz-aware index (e.g. the 5-min trajectory of a
        shaping plan, each value labelled at the start of its interval). Each value
        holds until the next one of the same day; before a day's first value, on days it
        does not cover, where it is NaN, and outside the AHU's operating hours the
        default ``config.control.setpoint_c`` applies.
    index : DatetimeIndex
        The emulator's grid (tz-aware).
    config : BuildingConfig, optional
        Gives the default setpoint and the operating hours.

    Returns
    -------
    Series
        Setpoint [C] on ``index``, named ``t_set_c``.

    Notes
    -----
    The emulator's PI loop holds the *return air* (room air plus the plenum rise) at
    this setpoint, as the real BAS does.
    """
    cfg = config or BuildingConfig()
    default = float(cfg.control.setpoint_c)
    values = np.full(len(index), default)
    if planned is not None and len(planned):
        if not isinstance(planned.index, pd.DatetimeIndex) or planned.index.tz is None:
            raise InputError("zone setpoint schedule needs a tz-aware DatetimeIndex")
        s = planned.sort_index().astype(float)
        s = s[~s.index.duplicated(keep="last")]
        pos = s.index.searchsorted(index, side="right") - 1
        ok = pos >= 0
        src = s.index[np.maximum(pos, 0)].tz_convert(index.tz)
        ok &= np.asarray(src.date == index.date)
        vals = s.to_numpy()[np.maximum(pos, 0)]
        ok &= np.isfinite(vals)
        ok &= ahu_on(index, working_days(index), cfg.control.start_hour, cfg.control.stop_hour)
        values = np.where(ok, vals, default)
    return pd.Series(values, index=index, name="t_set_c")


def run_strategy(weather, start, end, charge_c=CONVENTIONAL_CHARGE_C, *,
                 zone_setpoint_c: pd.Series | None = None, seed: int = 0, spinup_days: int = 7,
                 config: BuildingConfig | None = None, keep_trace: bool = True,
                 progress: bool = False) -> EmulationResult:
    """Play a charging strategy (and optionally a room trajectory) on the virtual building.

    Parameters
    ----------
    weather : str or path
        A :func:`tescharge.weather.load_weather` source, e.g. ``"seoul-tmyx"``.
    start, end : date-like
        First and last judged day (inclusive).
    charge_c : float or mapping date -> float
        Planned charge setpoint [C] for the night leading into each day. Days the
        mapping leaves out, and NaN values (a failed plan), get the conventional
        :data:`~tescharge.emulator.CONVENTIONAL_CHARGE_C`; ``meta["charge_plan"]`` says so
        per day (``fallback``).
    zone_setpoint_c : Series, optional
        Planned room-temperature trajectory [C] (tz-aware index), applied during
        operating hours; see :func:`zone_setpoint_schedule`. Default: the fixed setpoint.
    seed : int
        Emulator seed (sensor noise, day-to-day occupancy). With the same ``start``,
        ``end``, ``spinup_days`` and seed every strategy meets the same occupancy and
        noise (common random numbers).
    spinup_days : int
        Days before ``start`` charged conventionally to settle the building (>= 1). The
        last of them stays in the result, because the charge into ``start`` begins on its
        evening.
    config : BuildingConfig, optional
        The building (default :class:`~tescharge.emulator.BuildingConfig`).
    keep_trace : bool
        Keep the emulator's 1-min trace (default), which :func:`day_metrics` uses for
        minute counts; without it they come from the 5-min BAS frame.
    progress : bool
        Show the emulator's progress bar.

    Returns
    -------
    EmulationResult
        Covering ``start - 1 day`` .. ``end``. ``meta`` adds ``report_start``,
        ``report_end`` (ISO dates), ``charge_plan`` ({ISO date: {planned_c, applied_c,
        fallback}}), ``fallback_days`` and ``zone_setpoint`` ("default" or "schedule").

    Raises
    ------
    ValueError
        A planned charge outside the tank's 5-13 C range (naming the day and the value),
        ``spinup_days < 1``, ``end`` before ``start``, or a zone setpoint outside the
        emulator's 18-32 C.
    """
    from ..weather import load_weather

    cfg = config or BuildingConfig()
    start_d, end_d = _as_date(start), _as_date(end)
    if end_d < start_d:
        raise InputError(f"end {end_d.isoformat()} is before start {start_d.isoformat()}")
    if spinup_days < 1:
        raise InputError(f"spinup_days={spinup_days}: at least one spin-up day is needed, whose "
                         "evening holds the start of the first planned charge")
    days = [start_d + timedelta(days=i) for i in range((end_d - start_d).days + 1)]
    plan = charge_plan(charge_c, days, config=cfg)
    first_sim = start_d - timedelta(days=spinup_days)
    schedule = {first_sim + timedelta(days=i): CONVENTIONAL_CHARGE_C for i in range(spinup_days)}
    schedule.update({d: float(v) for d, v in plan["applied_c"].items()})

    step_min = cfg.step_s / 60.0
    if step_min != int(step_min):
        raise InputError(f"step_s={cfg.step_s:g} is not a whole number of minutes")
    w = load_weather(weather, step_min=int(step_min), start=pd.Timestamp(first_sim), end=pd.Timestamp(end_d))
    t_set = None
    if zone_setpoint_c is not None:
        t_set = zone_setpoint_schedule(zone_setpoint_c, w.index, config=cfg)
    # The emulator reports from the last spin-up day on (its evening starts the first charge).
    result = emulate(w, schedule, config=cfg, zone_setpoint_c=t_set, seed=seed,
                     spinup_days=spinup_days - 1, keep_trace=keep_trace, progress=progress)
    result.meta.update(
        weather=str(weather), start=str(days[0] - timedelta(days=1)), end=end_d.isoformat(),
        report_start=start_d.isoformat(), report_end=end_d.isoformat(), spinup_days_total=spinup_days,
        charge_setpoint_c="per-day table",
        charge_plan={d.isoformat(): {"planned_c": None if math.isnan(r.planned_c) else float(r.planned_c),
                                     "applied_c": float(r.applied_c), "fallback": bool(r.fallback)}
                     for d, r in plan.iterrows()},
        fallback_days=int(plan["fallback"].sum()),
        zone_setpoint="default" if zone_setpoint_c is None else "schedule",
    )
    return result


# ---------------------------------------------------------------------------
# judging one run
def _day_number(index: pd.DatetimeIndex) -> np.ndarray:
    """Local calendar day of each sample as an integer (days since 1970-01-01) [-]."""
    return index.tz_localize(None).to_numpy().astype("datetime64[D]").astype(np.int64)


def _night_label(index: pd.DatetimeIndex, cfg: BuildingConfig) -> np.ndarray:
    """For each sample in the off-peak window, the day (as :func:`_day_number`) whose charge
    it belongs to; -1 outside the window."""
    hp = cfg.heat_pump
    h = index.hour + index.minute / 60.0 + index.second / 3600.0
    day = _day_number(index)
    if hp.window_start_hour > hp.window_end_hour:  # wraps past midnight: evening -> next day
        inside = (h >= hp.window_start_hour) | (h < hp.window_end_hour)
        label = np.where(h >= hp.window_start_hour, day + 1, day)
    else:
        inside = (h >= hp.window_start_hour) & (h < hp.window_end_hour)
        label = day
    return np.where(inside, label, -1)


def _window_covered(index: pd.DatetimeIndex, d: date, cfg: BuildingConfig, step: pd.Timedelta) -> bool:
    """Whether the samples cover the whole charging window leading into day ``d``."""
    hp = cfg.heat_pump
    day0 = pd.Timestamp(d).tz_localize(index.tz)
    opens = day0 + pd.Timedelta(hours=hp.window_start_hour)
    if hp.window_start_hour > hp.window_end_hour:
        opens -= pd.Timedelta(days=1)
    closes = day0 + pd.Timedelta(hours=hp.window_end_hour)
    return bool(index[0] <= opens and index[-1] >= closes - step)


def _planned_map(result: EmulationResult, planned_charge_c):
    """Per day: (planned [C] or NaN, applied [C] or NaN, fallback)."""
    meta_plan = result.meta.get("charge_plan") or {}
    applied = {_as_date(k): v["applied_c"] for k, v in meta_plan.items()}
    if planned_charge_c is None:
        planned = {_as_date(k): (np.nan if v["planned_c"] is None else v["planned_c"]) for k, v in meta_plan.items()}
        fallback = {_as_date(k): bool(v["fallback"]) for k, v in meta_plan.items()}
        if not meta_plan and isinstance(result.meta.get("charge_setpoint_c"), (int, float)):
            applied = {"*": float(result.meta["charge_setpoint_c"])}
        return planned, applied, fallback
    if isinstance(planned_charge_c, (Mapping, pd.Series)):
        planned = {_as_date(k): (np.nan if v is None else float(v)) for k, v in dict(planned_charge_c).items()}
    else:
        planned = {"*": float(planned_charge_c)}
    return planned, applied, None


def occupied_mask(index: pd.DatetimeIndex, config: BuildingConfig | None = None) -> np.ndarray:
    """Occupied samples: a working day and ``control.start_hour <= h < control.stop_hour``.

    Parameters
    ----------
    index : DatetimeIndex
        Tz-aware sample times (local clock).
    config : BuildingConfig, optional
        Gives the occupied hours (default 08-18 h).

    Returns
    -------
    ndarray of bool
        Whether the occupants are in at each sample. Not the fan status: an optimal start
        runs the AHUs before the occupants arrive, and those minutes are not occupied.
    """
    cfg = config or BuildingConfig()
    return np.asarray(ahu_on(index, working_days(index), cfg.control.start_hour, cfg.control.stop_hour), bool)


def occupant_setpoint(occupant_setpoint_c, index: pd.DatetimeIndex, *,
                      config: BuildingConfig | None = None) -> np.ndarray:
    """The occupants' setpoint on a grid [C], the yardstick of unmet minutes.

    Parameters
    ----------
    occupant_setpoint_c : None, float or Series
        None: ``config.control.setpoint_c`` (26 C). A float: that setpoint at every sample [C].
        A Series on a tz-aware index: each value [C] holds until the next one; before its
        first value the default applies.
    index : DatetimeIndex
        The grid (tz-aware).
    config : BuildingConfig, optional
        Gives the default setpoint.

    Returns
    -------
    ndarray
        Setpoint [C] per sample of ``index``.

    Raises
    ------
    ValueError
        A non-finite setpoint, or a schedule without a tz-aware DatetimeIndex.
    """
    cfg = config or BuildingConfig()
    default = float(cfg.control.setpoint_c)
    if occupant_setpoint_c is None:
        return np.full(len(index), default)
    if isinstance(occupant_setpoint_c, pd.Series):
        s = occupant_setpoint_c
        if not isinstance(s.index, pd.DatetimeIndex) or s.index.tz is None:
            raise InputError("occupant_setpoint_c: a schedule needs a tz-aware DatetimeIndex")
        s = s.sort_index().astype(float)
        if not np.isfinite(s.to_numpy()).all():
            raise InputError("occupant_setpoint_c: the schedule holds non-finite values")
        s = s[~s.index.duplicated(keep="last")]
        pos = s.index.searchsorted(index, side="right") - 1
        return np.where(pos >= 0, s.to_numpy()[np.maximum(pos, 0)], default)
    try:
        v = float(occupant_setpoint_c)
    except (TypeError, ValueError):
        raise InputError(f"occupant_setpoint_c must be a number [C] or a Series, got {occupant_setpoint_c!r}") from None
    if not math.isfinite(v):
        raise InputError(f"occupant_setpoint_c must be finite, got {v!r}")
    return np.full(len(index), v)


def day_metrics(result: EmulationResult, planned_charge_c=None, *, occupant_setpoint_c=None) -> pd.DataFrame:
    """One row per judged day of a run: comfort, coil limit, tank, heat pump.

    Comfort and the coil limit are judged in **occupied** minutes (:func:`occupied_mask`:
    working day, 08-18 h), not while the fans run (an optimal start runs them earlier), and
    comfort against the **occupants'** setpoint (:func:`occupant_setpoint`), not the zone
    setpoint a strategy gave the AHUs: a shaping plan that plays a warmer room trajectory as
    the zone setpoint is charged with the minutes its room spends above what the occupants asked for.

    Parameters
    ----------
    result : EmulationResult
        From :func:`run_strategy` (judged days ``meta["report_start"]`` ..
        ``meta["report_end"]``) or from the emulator directly (every day in
        ``result.daily``).
    planned_charge_c : float or mapping date -> float, optional
        The plan to record in ``t0_planned_c``; a day it leaves out or gives as NaN is
        ``fallback``. Default: the plan :func:`run_strategy` stored in ``meta``.
    occupant_setpoint_c : float or Series, optional
        The occupants' setpoint [C] (see :func:`occupant_setpoint`); default
        ``config.control.setpoint_c``.

    Returns
    -------
    DataFrame
        Index ``date`` (calendar days, tz-naive), columns :data:`DAY_COLUMNS`:

        ``operating``
            The day has occupied minutes (a working day).
        ``charge_setpoint_c``
            Charge setpoint applied for the night into the day [C] (NaN if unknown).
        ``t0_planned_c``, ``fallback``
            The plan's value [C] (NaN: none or failed) and whether the conventional
            charge replaced it.
        ``t0_actual_c``, ``t0_gap_k``, ``t0_outlet_c``
            Tank mean temperature at the first occupied minute [C] (``t_tes_avg_c`` of the
            trace, ``true_t_tes_avg_c`` of the BAS frame); its gap to the charge setpoint,
            ``t0_actual_c - charge_setpoint_c`` [K] (positive: the heat pump did not reach
            the setpoint, e.g. after a heavy day; negative: a tank still colder, e.g. from a
            weekend); the tank outlet (bottom) water then [C].
        ``t_tank_end_c``, ``t_tes_out_end_c``, ``end_limit_held``
            Tank mean and tank outlet at the last occupied minute [C], and whether that
            outlet met the end limit ``config.tank.discharge_limit_c`` (17 C; True on a day
            without operation).
        ``t_tes_out_max_c``
            The highest tank outlet in occupied minutes [C].
        ``collapse``
            Stratification collapsed by the end of operation (``daily.collapsed``: the
            bottom sensor within 2 K of the top one while the top is above 12 C).
        ``unmet_min``, ``unmet_min_all_floors``, ``unmet_min_worst_floor``, ``unmet_any_floor_min``
            Occupied minutes with a floor's *true room air* (trace ``t_room_c__<floor>``)
            more than :data:`UNMET_BAND_K` above the occupants' setpoint [min]: on the
            reference floor; summed over every floor; on the worst floor of the day; and
            the minutes in which at least one floor is unmet. From the BAS frame alone
            (reference floor ``true_t_room_c`` only) the last three are NaN. The emulator's
            ``daily.unmet_minutes_reference`` counts the *return* air against the zone
            setpoint instead.
        ``unmet_max_k``
            The reference floor's largest excess over the occupants' setpoint in occupied
            minutes [K] (0 if none).
        ``limit_exceed_min``, ``limit_margin_min_k``
            Occupied minutes with the coil's water inlet (the chilled-water supply leaving
            the plate heat exchanger, ``t_chws_c``) above the coil's true limit temperature
            ``true_t_lim_c`` [min]; the smallest ``true_t_lim_c - t_chws_c`` then [K]
            (negative: exceeded).
        ``charge_kwh``, ``hp_kwh``, ``cop``
            Heat removed from the tank [kWh_th], heat-pump electricity [kWh_el] and
            their ratio, the mean COP [-], of the charge *leading into* the day: the
            off-peak window from 22:00 the evening before to 08:00 of the day. NaN when
            the data do not cover that whole window (the first day of a plain
            emulator run).
        ``coil_kwh``
            Cooling delivered by all floors' coils that day [kWh] (``daily.coil_energy_kwh``).

    Raises
    ------
    ValueError
        A bad ``occupant_setpoint_c`` (see :func:`occupant_setpoint`).

    Notes
    -----
    Resolution: with ``result.trace`` the 1-min, noise-free trace (the coil inlet
    ``t_chws_c`` and room air at 1 min, ``true_t_lim_c`` - a 5-min mean in the BAS frame -
    held over its 5 minutes); without it the 5-min BAS frame, where the coil inlet is the
    BAS sensor (trimmed mean of noisy samples, about 0.05 K noise) and every point counts
    5 min. ``attrs["resolution"]`` says which.
    """
    cfg = result.config
    daily = result.daily
    bas = result.bas
    ref = cfg.reference_floor
    names = [f.name for f in cfg.floors]
    trace = result.trace
    tz = bas.index.tz
    if trace is not None:
        frame = trace
        step_min = cfg.step_s / 60.0
        rooms = np.stack([frame[f"t_room_c__{nm}"].to_numpy(float) for nm in names], axis=1)
        t_chws = frame["t_chws_c"].to_numpy()
        t_lim = bas["true_t_lim_c"].reindex(frame.index, method="ffill").to_numpy()
        t_avg, t_out = frame["t_tes_avg_c"].to_numpy(), frame["t_tes_out_c"].to_numpy()
        p_hp, q_hp = frame["p_hp_kw"].to_numpy(), frame["q_hp_kw"].to_numpy()
        resolution = f"{step_min:g} min (trace)"
    else:
        frame = bas
        step_min = float(cfg.bas.output_step_min)
        rooms = np.full((len(frame), len(names)), np.nan)
        rooms[:, names.index(ref)] = frame["true_t_room_c"].to_numpy(float)
        t_chws = frame["t_chws_c"].to_numpy()
        t_lim = frame["true_t_lim_c"].to_numpy()
        t_avg, t_out = frame["true_t_tes_avg_c"].to_numpy(), frame["true_t_tes_out_c"].to_numpy()
        p_hp, q_hp = frame["p_hp_kw"].to_numpy(), frame["q_hp_kw"].to_numpy()
        resolution = f"{step_min:g} min (BAS)"
    idx = frame.index
    # the occupied minutes the plant recorded (its schedule), else the schedule from the configuration
    recorded = "occupied" if trace is not None else "occupied_on"
    occ = frame[recorded].to_numpy().astype(bool) if recorded in frame else occupied_mask(idx, cfg)
    t_set = occupant_setpoint(occupant_setpoint_c, idx, config=cfg)
    step = pd.Timedelta(minutes=step_min)
    dt_h = step_min / 60.0
    ref_j = names.index(ref)
    excess = rooms - t_set[:, None]
    with np.errstate(invalid="ignore"):
        unmet_floor = (excess > UNMET_BAND_K) & occ[:, None]
        margin = t_lim - t_chws
        exceed = occ & np.isfinite(t_lim) & (margin < 0)
    all_floors = trace is not None
    night = _night_label(idx, cfg)
    day_of = _day_number(idx)
    end_limit = float(cfg.tank.discharge_limit_c)

    if "report_start" in result.meta:
        first, last = _as_date(result.meta["report_start"]), _as_date(result.meta["report_end"])
        days = [d for d in daily.index if first <= d <= last]
    else:
        days = list(daily.index)
    planned, applied, fallback = _planned_map(result, planned_charge_c)

    rows = []
    for d in days:
        code = np.datetime64(d, "D").astype(np.int64)
        sel = day_of == code
        dsel = sel & occ
        drow = daily.loc[d]
        row = {"date": d, "operating": bool(dsel.any())}
        row["charge_setpoint_c"] = float(applied.get(d, applied.get("*", np.nan)))
        p = planned.get(d, planned.get("*", np.nan))
        row["t0_planned_c"] = float(p)
        row["fallback"] = bool(fallback[d]) if fallback is not None and d in fallback else bool(
            planned and math.isnan(float(p)))
        if dsel.any():
            on_idx = np.flatnonzero(dsel)
            i0, i1 = on_idx[0], on_idx[-1]
            row["t0_actual_c"] = float(t_avg[i0])
            row["t0_outlet_c"] = float(t_out[i0])
            row["t_tank_end_c"] = float(t_avg[i1])
            row["t_tes_out_end_c"] = float(t_out[i1])
            row["end_limit_held"] = bool(t_out[i1] <= end_limit)
            row["t_tes_out_max_c"] = float(np.max(t_out[dsel]))
            row["unmet_max_k"] = float(max(np.max(excess[dsel, ref_j]), 0.0))
        else:
            row["t0_actual_c"] = row["t0_outlet_c"] = row["t_tank_end_c"] = np.nan
            row["t_tes_out_end_c"] = row["t_tes_out_max_c"] = np.nan
            row["end_limit_held"] = True
            row["unmet_max_k"] = 0.0
        row["t0_gap_k"] = row["t0_actual_c"] - row["charge_setpoint_c"]
        row["collapse"] = bool(drow["collapsed"])
        per_floor = unmet_floor[sel].sum(axis=0) * step_min
        row["unmet_min"] = float(per_floor[ref_j])
        if all_floors:
            row["unmet_min_all_floors"] = float(per_floor.sum())
            row["unmet_min_worst_floor"] = float(per_floor.max())
            row["unmet_any_floor_min"] = float(unmet_floor[sel].any(axis=1).sum() * step_min)
        else:
            row["unmet_min_all_floors"] = row["unmet_min_worst_floor"] = row["unmet_any_floor_min"] = np.nan
        row["limit_exceed_min"] = float(exceed[sel].sum() * step_min)
        m = margin[dsel]
        m = m[np.isfinite(m)]
        row["limit_margin_min_k"] = float(m.min()) if m.size else np.nan
        nsel = night == code
        if _window_covered(idx, d, cfg, step):
            row["charge_kwh"] = float(q_hp[nsel].sum() * dt_h)
            row["hp_kwh"] = float(p_hp[nsel].sum() * dt_h)
            row["cop"] = row["charge_kwh"] / row["hp_kwh"] if row["hp_kwh"] > 0 else np.nan
        else:
            row["charge_kwh"] = row["hp_kwh"] = row["cop"] = np.nan
        row["coil_kwh"] = float(drow["coil_energy_kwh"])
        rows.append(row)
    out = pd.DataFrame(rows, columns=["date", *DAY_COLUMNS]).set_index("date")
    for c in BOOL_COLUMNS:
        out[c] = out[c].astype(bool)
    out.attrs["resolution"] = resolution
    out.attrs["reference_floor"] = ref
    out.attrs["floors"] = names
    out.attrs["occupant_setpoint"] = ("default" if occupant_setpoint_c is None else
                                      "schedule" if isinstance(occupant_setpoint_c, pd.Series) else
                                      f"{float(occupant_setpoint_c):g} C")
    out.attrs["timezone"] = str(tz)
    return out


# ---------------------------------------------------------------------------
# comparing strategies
PER_DAY_QUANTITIES = ("unmet_min", "unmet_min_all_floors", "unmet_min_worst_floor", "limit_exceed_min", "hp_kwh",
                      "cop", "charge_setpoint_c", "t0_actual_c", "t0_gap_k", "t_tank_end_c", "t_tes_out_end_c",
                      "end_limit_held", "collapse", "fallback")
"""Day metrics that :func:`compare` puts side by side, one column per strategy."""


def after_break(days) -> np.ndarray:
    """Whether each day is the first working day after one or more non-working days (a
    Monday, or the day after a holiday) [-].

    Parameters
    ----------
    days : sequence of date
        Calendar days.

    Returns
    -------
    ndarray of bool
        True where the day is a working day and the day before is not
        (:func:`tescharge.emulator.schedule.working_days`, Korean calendar).
    """
    ds = [_as_date(d) for d in days]
    if not ds:
        return np.zeros(0, bool)
    today = pd.DatetimeIndex([pd.Timestamp(d) for d in ds])
    before = pd.DatetimeIndex([pd.Timestamp(d - timedelta(days=1)) for d in ds])
    return np.asarray(working_days(today), bool) & ~np.asarray(working_days(before), bool)


def _f(v):
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    v = float(v)
    return None if not math.isfinite(v) else v


def _check_frames(metrics_by_strategy: dict, baseline: str, tolerance_min: float) -> None:
    if baseline not in metrics_by_strategy:
        raise InputError(f"baseline {baseline!r} is not among the strategies {sorted(metrics_by_strategy)}")
    if not (isinstance(tolerance_min, (int, float)) and math.isfinite(tolerance_min) and tolerance_min >= 0):
        raise InputError(f"tolerance_min must be a finite number of minutes >= 0, got {tolerance_min!r}")
    for s, m in metrics_by_strategy.items():
        missing = [c for c in DAY_COLUMNS if c not in m.columns]
        if missing:
            raise InputError(f"compare: the metrics of strategy {s!r} lack column(s) {missing} "
                             "(expected the columns of day_metrics, DAY_COLUMNS)")
        op = m["operating"].to_numpy(bool)
        if op.any() and not np.isfinite(m["unmet_min_all_floors"].to_numpy(float)[op]).all():
            raise InputError(f"compare: strategy {s!r} has no all-floor unmet minutes on some operating day "
                             "(day_metrics needs the emulator's 1-min trace for them)")


def compare(metrics_by_strategy: dict[str, pd.DataFrame], baseline: str = "conventional", *,
            tolerance_min: float = TOLERANCE_MIN, oracle: str = "oracle") -> tuple[pd.DataFrame, dict]:
    """Strategies against the baseline (and the oracle, when present), day by day and over the period.

    A day is **no worse** than the baseline when the strategy's all-floor unmet minutes are at
    most the baseline's + ``tolerance_min`` *and* its minutes above the coil limit are at most
    the baseline's + ``tolerance_min``; **strictly** no worse with 0 min instead. Only
    operating days are judged; Mondays and days after holidays (:func:`after_break`), when the
    tank starts from a weekend's state, are reported apart as well as in the total.

    Parameters
    ----------
    metrics_by_strategy : dict name -> DataFrame
        Per-day metrics with the columns :data:`DAY_COLUMNS` (from :func:`day_metrics`, or the
        oracle's module), same days and seed for a fair comparison; must include ``baseline``.
    baseline : str
        The reference strategy (conventional charging).
    tolerance_min : float
        The tolerance of "no worse" [min] (default :data:`TOLERANCE_MIN`).
    oracle : str
        The name of the oracle strategy (the warmest charge found on the emulator itself whose
        day is no worse than conventional); its figures are the yardstick of the
        ``*_oracle_*`` keys, which are None when it is absent.

    Returns
    -------
    per_day : DataFrame
        Index ``date`` (the days all strategies have); ``operating`` (baseline's) and
        ``after_break``; per strategy ``s`` the columns ``<q>_<s>`` for ``q`` in
        :data:`PER_DAY_QUANTITIES`, ``no_worse_<s>``, ``no_worse_strict_<s>`` and
        ``worse_<s>`` (an operating day not no worse) (bool).
    summary : dict
        ``baseline``, ``strategies``, ``oracle`` (its name or None), ``tolerance_min`` [min],
        ``mean_t0_oracle_c`` [C] (the oracle's mean charge on operating days, or None), and per
        strategy ``s`` (the baseline included):

        * ``days_<s>``, ``days_after_break_<s>``: operating days compared, and how many of them
          follow a break; comfort and limit figures count over the operating days;
        * ``unmet_minutes_<s>`` (reference floor), ``unmet_minutes_all_floors_<s>``,
          ``unmet_minutes_worst_floor_<s>`` (sum of each day's worst floor), ``exceed_minutes_<s>``
          (coil inlet above the true limit) [min], totals;
        * ``days_no_worse_<s>``, ``days_no_worse_strict_<s>`` (counts), ``share_days_no_worse_<s>``,
          ``share_days_no_worse_strict_<s>`` (fractions of the operating days, 0-1), the same counts
          ``..._after_break_<s>`` and ``..._other_<s>``; ``days_worse_than_<baseline>_<s>`` the
          operating days not no worse;
        * ``hp_electricity_kwh_<s>`` [kWh_el], over every compared day whose charge is
          known for both (weekends' charges included), and ``hp_saving_pct_<s>`` [%],
          ``100 (1 - E_s / E_baseline)`` over those days; ``mean_cop_<s>`` [-]: total heat
          removed / total electricity;
        * ``collapse_days_<s>``, ``end_limit_violations_<s>`` (operating days whose end-of-day
          outlet exceeded the end limit), ``fallback_days_<s>``;
        * ``mean_t0_gap_k_<s>``, ``max_t0_gap_k_<s>`` [K]: realised start (tank mean at the first
          occupied minute) minus the charge setpoint, mean and largest over operating days;
        * with an oracle: ``saving_vs_oracle_<s>`` [-], ``(E_baseline - E_s) / (E_baseline -
          E_oracle)`` over the days all three charges are known (NaN when the oracle saves
          nothing); ``median_abs_t0_gap_to_oracle_k_<s>`` [K], the median of ``|T0_s -
          T0_oracle|`` of the applied charges on operating days; ``days_above_oracle_<s>``,
          operating days whose charge is warmer than the oracle's by more than
          :data:`T0_ABOVE_ORACLE_K`; all None without an oracle;
        * ``worse_days_<s>``: a list, one dict per worse day with its date, the strategy's
          and the baseline's unmet minutes (all floors and reference floor), largest excess,
          limit-exceed minutes, charge, start-of-operation and end-of-day tank temperatures,
          collapse and fallback, so that a report can say which days and why.

    Raises
    ------
    ValueError
        No ``baseline`` frame, a negative or non-finite tolerance, a frame without the
        columns of :data:`DAY_COLUMNS`, or one without all-floor unmet minutes on an
        operating day.
    """
    _check_frames(metrics_by_strategy, baseline, tolerance_min)
    base = metrics_by_strategy[baseline]
    days = base.index
    for m in metrics_by_strategy.values():
        days = days.intersection(m.index)
    days = days.sort_values()
    dropped = {s: len(m.index.difference(days)) for s, m in metrics_by_strategy.items()}
    if any(dropped.values()):
        log.warning("compare: days not common to all strategies left out: %s", dropped)
    b = base.loc[days]
    op = b["operating"].to_numpy().astype(bool)
    brk = after_break(list(days)) & op
    n_op = int(op.sum())
    cols: dict = {"operating": op, "after_break": brk}  # the per-day columns, made a frame at the end
    orc = metrics_by_strategy[oracle].loc[days] if oracle in metrics_by_strategy else None
    summary: dict = {"baseline": baseline, "strategies": list(metrics_by_strategy), "tolerance_min": tolerance_min,
                     "oracle": oracle if orc is not None else None, "t0_above_oracle_k": T0_ABOVE_ORACLE_K}
    b_hp = b["hp_kwh"].to_numpy(float)
    b_unmet = b["unmet_min_all_floors"].to_numpy(float)
    b_exceed = b["limit_exceed_min"].to_numpy(float)
    if orc is not None:
        o_hp = orc["hp_kwh"].to_numpy(float)
        o_t0 = orc["charge_setpoint_c"].to_numpy(float)
        summary["mean_t0_oracle_c"] = float(np.nanmean(o_t0[op])) if n_op else float("nan")
    else:
        summary["mean_t0_oracle_c"] = None

    def share(k):
        return float(k / n_op) if n_op else float("nan")

    for s, m in metrics_by_strategy.items():
        m = m.loc[days]
        for q in PER_DAY_QUANTITIES:
            cols[f"{q}_{s}"] = m[q].to_numpy()
        unmet = m["unmet_min_all_floors"].to_numpy(float)
        exceed = m["limit_exceed_min"].to_numpy(float)
        no_worse = op & (unmet <= b_unmet + tolerance_min) & (exceed <= b_exceed + tolerance_min)
        strict = op & (unmet <= b_unmet) & (exceed <= b_exceed)
        worse = op & ~no_worse
        cols[f"no_worse_{s}"] = no_worse
        cols[f"no_worse_strict_{s}"] = strict
        cols[f"worse_{s}"] = worse
        summary[f"days_{s}"] = n_op
        summary[f"days_after_break_{s}"] = int(brk.sum())
        summary[f"unmet_minutes_{s}"] = float(m["unmet_min"].to_numpy(float)[op].sum())
        summary[f"unmet_minutes_all_floors_{s}"] = float(unmet[op].sum())
        summary[f"unmet_minutes_worst_floor_{s}"] = float(m["unmet_min_worst_floor"].to_numpy(float)[op].sum())
        summary[f"exceed_minutes_{s}"] = float(exceed[op].sum())
        summary[f"days_no_worse_{s}"] = int(no_worse.sum())
        summary[f"days_no_worse_strict_{s}"] = int(strict.sum())
        summary[f"share_days_no_worse_{s}"] = share(no_worse.sum())
        summary[f"share_days_no_worse_strict_{s}"] = share(strict.sum())
        summary[f"days_no_worse_after_break_{s}"] = int((no_worse & brk).sum())
        summary[f"days_no_worse_strict_after_break_{s}"] = int((strict & brk).sum())
        summary[f"days_no_worse_other_{s}"] = int((no_worse & ~brk).sum())
        summary[f"days_no_worse_strict_other_{s}"] = int((strict & ~brk).sum())
        summary[f"days_worse_than_{baseline}_{s}"] = int(worse.sum())
        hp = m["hp_kwh"].to_numpy(float)
        known = np.isfinite(hp) & np.isfinite(b_hp)
        e_s, e_b = float(hp[known].sum()), float(b_hp[known].sum())
        summary[f"hp_electricity_kwh_{s}"] = e_s
        summary[f"hp_saving_pct_{s}"] = 100.0 * (1.0 - e_s / e_b) if e_b > 0 else float("nan")
        heat = float(m["charge_kwh"].to_numpy(float)[known].sum())
        summary[f"mean_cop_{s}"] = heat / e_s if e_s > 0 else float("nan")
        summary[f"collapse_days_{s}"] = int(m["collapse"].to_numpy(bool)[op].sum())
        summary[f"end_limit_violations_{s}"] = int((~m["end_limit_held"].to_numpy(bool))[op].sum())
        summary[f"fallback_days_{s}"] = int(m["fallback"].to_numpy(bool).sum())
        gap = m["t0_gap_k"].to_numpy(float)[op]
        gap = gap[np.isfinite(gap)]
        summary[f"mean_t0_gap_k_{s}"] = float(gap.mean()) if gap.size else float("nan")
        summary[f"max_t0_gap_k_{s}"] = float(gap.max()) if gap.size else float("nan")
        if orc is not None:
            k3 = known & np.isfinite(o_hp)
            e_b3, e_s3, e_o3 = float(b_hp[k3].sum()), float(hp[k3].sum()), float(o_hp[k3].sum())
            summary[f"saving_vs_oracle_{s}"] = (e_b3 - e_s3) / (e_b3 - e_o3) if e_b3 - e_o3 > 0 else float("nan")
            t0 = m["charge_setpoint_c"].to_numpy(float)
            ok = op & np.isfinite(t0) & np.isfinite(o_t0)
            summary[f"median_abs_t0_gap_to_oracle_k_{s}"] = (float(np.median(np.abs(t0[ok] - o_t0[ok])))
                                                             if ok.any() else float("nan"))
            summary[f"days_above_oracle_{s}"] = int((t0[ok] > o_t0[ok] + T0_ABOVE_ORACLE_K).sum())
        else:
            summary[f"saving_vs_oracle_{s}"] = None
            summary[f"median_abs_t0_gap_to_oracle_k_{s}"] = None
            summary[f"days_above_oracle_{s}"] = None
        summary[f"worse_days_{s}"] = [
            {"date": d.isoformat() if hasattr(d, "isoformat") else str(d), "after_break": bool(a),
             "unmet_min_all_floors": _f(m.at[d, "unmet_min_all_floors"]),
             "unmet_min_all_floors_baseline": _f(b.at[d, "unmet_min_all_floors"]),
             "unmet_min": _f(m.at[d, "unmet_min"]), "unmet_min_baseline": _f(b.at[d, "unmet_min"]),
             "unmet_max_k": _f(m.at[d, "unmet_max_k"]), "unmet_max_k_baseline": _f(b.at[d, "unmet_max_k"]),
             "limit_exceed_min": _f(m.at[d, "limit_exceed_min"]),
             "limit_exceed_min_baseline": _f(b.at[d, "limit_exceed_min"]),
             "limit_margin_min_k": _f(m.at[d, "limit_margin_min_k"]),
             "charge_setpoint_c": _f(m.at[d, "charge_setpoint_c"]),
             "t0_actual_c": _f(m.at[d, "t0_actual_c"]), "t0_actual_c_baseline": _f(b.at[d, "t0_actual_c"]),
             "t_tank_end_c": _f(m.at[d, "t_tank_end_c"]), "t_tes_out_end_c": _f(m.at[d, "t_tes_out_end_c"]),
             "collapse": bool(m.at[d, "collapse"]), "fallback": bool(m.at[d, "fallback"])}
            for d, w, a in zip(days, worse, brk) if w]
    return pd.DataFrame(cols, index=pd.Index(days, name="date")), summary

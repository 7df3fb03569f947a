"""Closed loop: planned charges and room trajectories played on the emulator, judged per day.

Three July weekdays of the Seoul typical year (Tue 15 - Thu 17 July 2025) after two
conventional spin-up days, 1-min trace; each run takes about 2 s.
"""
from __future__ import annotations

import dataclasses
import math
from datetime import date

import numpy as np
import pandas as pd
import pytest

from tescharge.emulator import CONVENTIONAL_CHARGE_C
from tescharge.emulator.schedule import working_days
from tescharge.emulator.simulate import daily_summary
from tescharge.studies.closed_loop import DAY_COLUMNS, TOLERANCE_MIN, charge_plan, compare, day_metrics, run_strategy

START, END = "2025-07-15", "2025-07-17"
D1, D2, D3 = date(2025, 7, 15), date(2025, 7, 16), date(2025, 7, 17)
KW = {"spinup_days": 2, "seed": 0}


@pytest.fixture(scope="module")
def runs():
    """Constant-charge strategies: the tank's lowest, conventional, warm and warmest charge."""
    return {c: run_strategy("seoul-tmyx", START, END, c, **KW) for c in (5.0, 6.0, 11.0, 13.0)}


@pytest.fixture(scope="module")
def metrics(runs):
    return {c: day_metrics(r) for c, r in runs.items()}


def test_day_metrics_shape_and_definitions(runs, metrics):
    m = metrics[6.0]
    assert list(m.index) == [D1, D2, D3] and tuple(m.columns) == DAY_COLUMNS
    assert m.attrs["resolution"] == "1 min (trace)"
    assert m["operating"].all() and not m["fallback"].any()
    assert (m["charge_setpoint_c"] == 6.0).all()
    # The tank starts operation within the heat pump's 0.3 K stop band of its charge setpoint.
    assert np.allclose(m["t0_actual_c"], 6.0, atol=0.3)
    daily = runs[6.0].daily.loc[m.index]
    assert np.allclose(m["t_tank_end_c"], daily["t_tes_end_c"])
    assert np.allclose(m["coil_kwh"], daily["coil_energy_kwh"])
    # Every charge is attributed (the lead-in evening is in the result) and its COP is in
    # the heat pump's summer-night range (plant.heat_pump_cop: about 4.5-5 at 6 C).
    assert (m["hp_kwh"] > 0).all() and m["cop"].between(4.0, 5.5).all()
    assert np.allclose(m["cop"], m["charge_kwh"] / m["hp_kwh"])
    # All charging happens in the 22-08 h window, so the judged nights plus the night after
    # the last day add up to the whole trace's charge from the lead day's evening on.
    tr = runs[6.0].trace
    hp = tr["q_hp_kw"].sum() / 60.0
    after = tr.loc[tr.index >= pd.Timestamp("2025-07-17 22:00", tz="Asia/Seoul"), "q_hp_kw"].sum() / 60.0
    before = tr.loc[tr.index < pd.Timestamp("2025-07-14 22:00", tz="Asia/Seoul"), "q_hp_kw"].sum() / 60.0
    assert m["charge_kwh"].sum() == pytest.approx(hp - after - before, rel=1e-12)


def test_plain_emulator_result_leaves_an_unrecorded_night_unattributed(runs):
    r = runs[6.0]
    meta = {k: v for k, v in r.meta.items() if k not in ("report_start", "report_end", "charge_plan")}
    m = day_metrics(dataclasses.replace(r, meta=meta))
    assert m.index[0] == date(2025, 7, 14)          # the lead day is reported now ...
    assert math.isnan(m["hp_kwh"].iloc[0])           # ... but its charge began before the data
    assert np.isfinite(m["hp_kwh"].iloc[1:]).all()


def test_bas_only_metrics_agree_with_the_trace(runs, metrics):
    r = runs[11.0]
    m5 = day_metrics(dataclasses.replace(r, trace=None))
    m1 = metrics[11.0]
    assert m5.attrs["resolution"] == "5 min (BAS)"
    # Heat-pump energies are 5-min block means of the 1-min values: the same energy.
    assert np.allclose(m5["hp_kwh"], m1["hp_kwh"], rtol=1e-9)
    # Minute counts differ by the 5-min grid and the BAS's noisy coil-inlet sensor.
    assert np.all(np.abs(m5["unmet_min"] - m1["unmet_min"]) <= 15)
    assert np.all(np.abs(m5["limit_exceed_min"] - m1["limit_exceed_min"]) <= 15)


def test_warmer_charge_needs_less_electricity_at_a_higher_cop(metrics):
    """COP = eta T_ev / (T_cd - T_ev) rises with the evaporating temperature, and a warmer
    charge removes no more heat: every charge at 11 C costs less electricity than at 6 C."""
    m6, m11 = metrics[6.0], metrics[11.0]
    assert (m11["cop"] > m6["cop"] + 0.5).all()
    assert (m11["hp_kwh"] <= m6["hp_kwh"]).all()
    assert (m11["charge_kwh"] <= m6["charge_kwh"] + 1.0).all()


def test_warmest_charge_exceeds_the_coil_limit_longer(metrics):
    m5, m13 = metrics[5.0], metrics[13.0]
    assert m13["limit_exceed_min"].sum() > m5["limit_exceed_min"].sum()
    assert m13["limit_exceed_min"].sum() > 60
    assert m13["limit_margin_min_k"].min() < 0 < m5["limit_margin_min_k"].min()
    assert m13["t_tank_end_c"].gt(m5["t_tank_end_c"]).all()


def test_compare_summary_and_worse_days(metrics):
    by = {"conventional": metrics[6.0], "warm": metrics[11.0], "warmest": metrics[13.0]}
    per_day, s = compare(by)
    assert list(per_day.index) == [D1, D2, D3]
    assert s["days_worse_than_conventional_conventional"] == 0
    assert s["hp_saving_pct_conventional"] == pytest.approx(0.0)
    for name in ("warm", "warmest"):
        # COP = eta T_ev / (T_cd - T_ev): an evaporator 5 K or more warmer raises it by about a fifth at these
        # temperatures, and a warmer charge removes no more heat, so the electricity falls by more than a tenth
        assert s[f"hp_saving_pct_{name}"] > 10.0
        assert s[f"mean_cop_{name}"] > s["mean_cop_conventional"]
        worse = per_day.index[per_day[f"worse_{name}"]]
        assert [w["date"] for w in s[f"worse_days_{name}"]] == [d.isoformat() for d in worse]
        assert s[f"days_worse_than_conventional_{name}"] == len(worse)
        assert s[f"share_days_no_worse_{name}"] == pytest.approx(1 - len(worse) / 3)
        for w in s[f"worse_days_{name}"]:  # worse: more than 5 extra minutes unmet or above the limit
            assert (w["unmet_min_all_floors"] > w["unmet_min_all_floors_baseline"] + TOLERANCE_MIN
                    or w["limit_exceed_min"] > w["limit_exceed_min_baseline"] + TOLERANCE_MIN)
    assert s["days_worse_than_conventional_warmest"] >= 1       # 13 C misses the limit for hours
    assert s["exceed_minutes_warmest"] == pytest.approx(per_day["limit_exceed_min_warmest"].sum())
    assert s["unmet_minutes_all_floors_warm"] == pytest.approx(per_day["unmet_min_all_floors_warm"].sum())
    assert s["hp_electricity_kwh_warm"] == pytest.approx(per_day["hp_kwh_warm"].sum())
    with pytest.raises(ValueError, match="baseline"):
        compare({"warm": metrics[11.0]})


def test_missing_and_failed_days_fall_back_to_conventional(runs, metrics):
    r = run_strategy("seoul-tmyx", START, END, {D1: 11.0, D2: float("nan")}, **KW)
    m = day_metrics(r)
    assert m["fallback"].tolist() == [False, True, True]
    assert m["charge_setpoint_c"].tolist() == [11.0, CONVENTIONAL_CHARGE_C, CONVENTIONAL_CHARGE_C]
    assert math.isnan(m.at[D2, "t0_planned_c"]) and r.meta["fallback_days"] == 2
    assert np.allclose(m.loc[[D2, D3], "t0_actual_c"], CONVENTIONAL_CHARGE_C, atol=0.3)
    # Day 1 ran exactly as in the 11 C strategy (same history, same seed) up to its evening.
    for col in ("unmet_min", "limit_exceed_min", "hp_kwh", "t_tank_end_c"):
        assert m.at[D1, col] == metrics[11.0].at[D1, col]


def test_planned_room_trajectory_is_followed(runs, metrics):
    """A setpoint raised by 1 K for the afternoon of the hottest test day: the PI loop holds
    the return air at it and the room air (0.4 K below, the plenum rise) follows."""
    tz = "Asia/Seoul"
    plan_idx = pd.date_range(f"{D1} 13:00", f"{D1} 17:55", freq="5min", tz=tz)
    raised = pd.Series(27.0, index=plan_idx)
    r = run_strategy("seoul-tmyx", START, END, 6.0, zone_setpoint_c=raised, **KW)
    tr, base = r.trace, runs[6.0].trace
    window = (tr.index >= pd.Timestamp(f"{D1} 13:00", tz=tz)) & (tr.index < pd.Timestamp(f"{D1} 18:00", tz=tz))
    assert (tr.loc[window, "t_set_c"] == 27.0).all()
    assert (tr.loc[~window, "t_set_c"] == 26.0).all()   # outside the plan: the default setpoint
    late = (tr.index >= pd.Timestamp(f"{D1} 14:00", tz=tz)) & window
    assert tr.loc[late, "t_ra_c__f3"].mean() == pytest.approx(27.0, abs=0.1)
    rise = (tr.loc[late, "t_room_c__f3"] - base.loc[late, "t_room_c__f3"]).mean()
    assert rise == pytest.approx(1.0, abs=0.15)         # the room follows the raised setpoint
    m = day_metrics(r)
    # judged against the occupants' 26 C, not the raised schedule: the warmer afternoon is unmet
    assert m.at[D1, "unmet_min"] > metrics[6.0].at[D1, "unmet_min"] + 60
    assert m.at[D1, "unmet_min_all_floors"] > metrics[6.0].at[D1, "unmet_min_all_floors"] + 60
    assert m.at[D1, "coil_kwh"] < metrics[6.0].at[D1, "coil_kwh"]
    assert m.at[D1, "t_tank_end_c"] < metrics[6.0].at[D1, "t_tank_end_c"]


@pytest.mark.parametrize("charge, shown", [({D2: 13.5}, "13.5"), (4.0, "4.0"), ({D1: float("inf")}, "inf")])
def test_charges_outside_the_tank_range_are_refused(charge, shown):
    with pytest.raises(ValueError, match=shown) as info:
        run_strategy("seoul-tmyx", START, END, charge, **KW)
    assert "2025-07-1" in str(info.value) and "5-13 C" in str(info.value)


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="spinup_days"):
        run_strategy("seoul-tmyx", START, END, 6.0, spinup_days=0)
    with pytest.raises(ValueError, match="tz-aware"):
        run_strategy("seoul-tmyx", START, END, 6.0, spinup_days=2,
                     zone_setpoint_c=pd.Series(27.0, index=pd.date_range(f"{D2} 13:00", periods=3, freq="5min")))
    plan = charge_plan({D1: 9.0}, [D1, D2])
    assert plan["fallback"].tolist() == [False, True] and plan["applied_c"].tolist() == [9.0, 6.0]


# ---------------------------------------------------------------------------
# the judging rules on a doctored trace: every minute's value is set by the test
TZ = "Asia/Seoul"


def _at(day, hhmm):
    return pd.Timestamp(f"{day} {hhmm}", tz=TZ)


@pytest.fixture(scope="module")
def doctored(runs):
    """The 6 C run with its trace rewritten so that every count is known in advance.

    Every floor sits at 25 C in occupied hours (08-18 h of a working day) and at 30 C outside
    them. D1: a shaping-style zone schedule of 27 C from 13:00 with every room at 26.8 C.
    D2: an optimal start, the AHUs on from 06:00 with the rooms at 29 C, the coil inlet at 30 C
    above a 10 C limit and the tank mean at 3 C before 08:00. D3: the first floor at 27 C for
    60 min, the third for 30 min (the reference floor, second in the list, comfortable), and the
    tank outlet at 17.5 C in the last occupied minute.
    """
    r = runs[6.0]
    cfg = r.config
    tr, bas = r.trace.copy(), r.bas.copy()
    names = [f.name for f in cfg.floors]
    assert names[1] == cfg.reference_floor
    idx = tr.index
    h = idx.hour + idx.minute / 60.0
    occupied = working_days(idx) & (h >= 8) & (h < 18)
    for nm in names:
        tr[f"t_room_c__{nm}"] = np.where(occupied, 25.0, 30.0)
    shaped = (idx >= _at(D1, "13:00")) & (idx < _at(D1, "18:00"))
    tr.loc[shaped, "t_set_c"] = 27.0
    for nm in names:
        tr.loc[shaped, f"t_room_c__{nm}"] = 26.8
    pre = (idx >= _at(D2, "06:00")) & (idx < _at(D2, "08:00"))
    tr.loc[pre, "fan_on"] = 1
    tr.loc[pre, "t_chws_c"] = 30.0
    tr.loc[pre, "t_tes_avg_c"] = 3.0
    for nm in names:
        tr.loc[pre, f"t_room_c__{nm}"] = 29.0
    bas.loc[(bas.index >= _at(D2, "06:00")) & (bas.index < _at(D2, "08:00")), "true_t_lim_c"] = 10.0
    tr.loc[(idx >= _at(D3, "10:00")) & (idx < _at(D3, "11:00")), f"t_room_c__{names[0]}"] = 27.0
    tr.loc[(idx >= _at(D3, "14:00")) & (idx < _at(D3, "14:30")), f"t_room_c__{names[2]}"] = 27.0
    tr.loc[_at(D3, "17:59"), "t_tes_out_c"] = 17.5
    return dataclasses.replace(r, trace=tr, bas=bas, daily=daily_summary(tr, cfg))


def test_unmet_is_judged_against_the_occupants_setpoint(doctored):
    """A zone schedule that follows the planned room must not hide the warmer room: 300 min
    at 26.8 C are unmet on every floor against the occupants' 26 C (+ 0.5 K)."""
    m = day_metrics(doctored)
    n_floors = len(doctored.config.floors)
    assert m.at[D1, "unmet_min"] == 300.0
    assert m.at[D1, "unmet_min_all_floors"] == 300.0 * n_floors
    assert m.at[D1, "unmet_min_worst_floor"] == 300.0
    assert m.at[D1, "unmet_max_k"] == pytest.approx(0.8)
    # an explicit occupant schedule is the rule instead: at 27 C nobody is unmet
    m27 = day_metrics(doctored, occupant_setpoint_c=27.0)
    assert m27.at[D1, "unmet_min_all_floors"] == 0.0 and m27.at[D3, "unmet_min_all_floors"] == 0.0
    sched = pd.Series(27.0, index=pd.DatetimeIndex([_at(D1, "00:00")]))
    mS = day_metrics(doctored, occupant_setpoint_c=sched)
    assert mS.at[D1, "unmet_min_all_floors"] == 0.0
    with pytest.raises(ValueError, match="occupant_setpoint_c"):
        day_metrics(doctored, occupant_setpoint_c=pd.Series(27.0, index=pd.date_range(f"{D1}", periods=2, freq="h")))
    with pytest.raises(ValueError, match="occupant_setpoint_c"):
        day_metrics(doctored, occupant_setpoint_c=float("nan"))


def test_pre_cooling_minutes_are_not_occupied(doctored, metrics):
    """AHUs on from 06:00 (optimal start): hot rooms and a coil inlet above the limit before
    08:00 count neither as unmet nor as exceedance, and the start temperature is read at 08:00."""
    m = day_metrics(doctored)
    assert doctored.trace.at[_at(D2, "06:00"), "fan_on"] == 1      # the AHUs run before the occupants come
    assert m.at[D2, "unmet_min_all_floors"] == 0.0 and m.at[D2, "unmet_min"] == 0.0
    assert m.at[D2, "limit_exceed_min"] == metrics[6.0].at[D2, "limit_exceed_min"]
    assert m.at[D2, "t0_actual_c"] == doctored.trace.at[_at(D2, "08:00"), "t_tes_avg_c"] != 3.0
    assert m.at[D2, "t0_gap_k"] == pytest.approx(m.at[D2, "t0_actual_c"] - m.at[D2, "charge_setpoint_c"])


def test_unmet_minutes_on_every_floor(doctored):
    m = day_metrics(doctored)
    assert m.at[D3, "unmet_min"] == 0.0                             # the reference floor was comfortable
    assert m.at[D3, "unmet_min_all_floors"] == 90.0
    assert m.at[D3, "unmet_min_worst_floor"] == 60.0
    assert m.at[D3, "unmet_any_floor_min"] == 90.0


def test_end_of_day_outlet_and_the_end_limit(doctored):
    m = day_metrics(doctored)
    tr = doctored.trace
    assert m.at[D3, "t_tes_out_end_c"] == 17.5 and not m.at[D3, "end_limit_held"]
    for d in (D1, D2):
        end = tr.at[_at(d, "17:59"), "t_tes_out_c"]
        assert m.at[d, "t_tes_out_end_c"] == end and m.at[d, "end_limit_held"] == bool(end <= 17.0)
        assert m.at[d, "t_tank_end_c"] == tr.at[_at(d, "17:59"), "t_tes_avg_c"]


# ---------------------------------------------------------------------------
# compare on synthetic per-day frames
def _frame(days, **cols) -> pd.DataFrame:
    """Per-day metrics with every column of :data:`DAY_COLUMNS`; ``cols`` override the defaults."""
    n = len(days)
    base = {c: np.zeros(n) for c in DAY_COLUMNS}
    base.update(operating=np.ones(n, bool), fallback=np.zeros(n, bool), collapse=np.zeros(n, bool),
                end_limit_held=np.ones(n, bool), charge_setpoint_c=np.full(n, 6.0), t0_planned_c=np.full(n, 6.0),
                hp_kwh=np.full(n, 100.0), charge_kwh=np.full(n, 480.0), cop=np.full(n, 4.8))
    for k, v in cols.items():
        base[k] = np.asarray(v) if np.ndim(v) else np.full(n, v)
    return pd.DataFrame(base, index=pd.Index(days, name="date"))[list(DAY_COLUMNS)]


def test_no_worse_needs_both_counts_within_the_tolerance():
    days = [date(2025, 7, 21 + i) for i in range(5)]  # Mon 21 - Fri 25 July
    conv = _frame(days, unmet_min_all_floors=[0, 10, 0, 0, 3], limit_exceed_min=[0, 0, 0, 0, 2])
    s = _frame(days, unmet_min_all_floors=[5, 16, 0, 6, 3], limit_exceed_min=[0, 0, 5, 0, 2])
    per_day, summ = compare({"conventional": conv, "s": s})
    assert TOLERANCE_MIN == 5.0 and summ["tolerance_min"] == TOLERANCE_MIN
    assert per_day["no_worse_s"].tolist() == [True, False, True, False, True]
    assert per_day["no_worse_strict_s"].tolist() == [False, False, False, False, True]
    assert summ["days_no_worse_s"] == 3 and summ["days_no_worse_strict_s"] == 1
    assert summ["days_no_worse_conventional"] == summ["days_no_worse_strict_conventional"] == 5
    assert summ["share_days_no_worse_s"] == pytest.approx(3 / 5)
    assert [w["date"] for w in summ["worse_days_s"]] == [days[1].isoformat(), days[3].isoformat()]
    assert summ["unmet_minutes_all_floors_s"] == 30.0 and summ["exceed_minutes_s"] == 7.0
    # an exceedance alone makes a day worse
    s2 = _frame(days, unmet_min_all_floors=[0, 10, 0, 0, 3], limit_exceed_min=[6, 0, 0, 0, 2])
    assert compare({"conventional": conv, "s2": s2})[1]["days_no_worse_s2"] == 4
    # a non-operating day is not judged
    conv_we = _frame(days, unmet_min_all_floors=[0, 10, 0, 0, 3], operating=[True, False, True, True, True])
    assert compare({"conventional": conv_we, "s": s})[1]["days_no_worse_s"] == 3
    assert compare({"conventional": conv_we, "s": s})[1]["days_s"] == 4
    with pytest.raises(ValueError, match="tolerance_min"):
        compare({"conventional": conv, "s": s}, tolerance_min=-1.0)


def test_days_after_a_break_are_reported_apart():
    """Mondays and the first working day after a holiday (Fri 10 Oct 2025 follows Hangul Day)."""
    days = [date(2025, 7, 28), date(2025, 7, 29), date(2025, 8, 14), date(2025, 8, 15), date(2025, 8, 18),
            date(2025, 10, 10)]
    op = [True, True, True, False, True, True]  # 15 August: Liberation Day
    conv = _frame(days, operating=op)
    s = _frame(days, operating=op, unmet_min_all_floors=[9, 3, 0, 50, 2, 8])
    per_day, summ = compare({"conventional": conv, "s": s})
    assert per_day["after_break"].tolist() == [True, False, False, False, True, True]
    assert summ["days_s"] == 5 and summ["days_after_break_s"] == 3
    assert summ["days_no_worse_s"] == 3 and summ["days_no_worse_after_break_s"] == 1
    assert summ["days_no_worse_other_s"] == 2
    assert summ["days_no_worse_strict_s"] == 1 and summ["days_no_worse_strict_after_break_s"] == 0
    assert summ["days_no_worse_strict_other_s"] == 1


def test_oracle_relative_figures():
    days = [date(2025, 7, 21 + i) for i in range(4)]
    op = [True, True, True, False]
    conv = _frame(days, operating=op, hp_kwh=[100, 100, 100, 90])
    oracle = _frame(days, operating=op, hp_kwh=[60, 60, 60, 90], charge_setpoint_c=[10.0, 10.0, 11.0, 6.0])
    s = _frame(days, operating=op, hp_kwh=[80, 80, 80, 90], charge_setpoint_c=[10.2, 10.5, 10.0, 6.0])
    _, summ = compare({"conventional": conv, "s": s, "oracle": oracle})
    assert summ["saving_vs_oracle_s"] == pytest.approx((300 - 240) / (300 - 180))
    assert summ["saving_vs_oracle_oracle"] == pytest.approx(1.0)
    assert summ["saving_vs_oracle_conventional"] == pytest.approx(0.0)
    assert summ["median_abs_t0_gap_to_oracle_k_s"] == pytest.approx(0.5)
    assert summ["days_above_oracle_s"] == 1                       # 10.5 vs 10.0; 10.2 is within 0.3 K
    assert summ["days_above_oracle_oracle"] == 0
    assert summ["mean_t0_oracle_c"] == pytest.approx(31.0 / 3)
    # without an oracle the oracle-relative figures are null
    _, no = compare({"conventional": conv, "s": s})
    assert no["saving_vs_oracle_s"] is None and no["mean_t0_oracle_c"] is None
    assert no["median_abs_t0_gap_to_oracle_k_s"] is None and no["days_above_oracle_s"] is None


def test_compare_refuses_frames_without_the_day_columns():
    days = [date(2025, 7, 21)]
    conv = _frame(days)
    with pytest.raises(ValueError, match="unmet_min_all_floors"):
        compare({"conventional": conv, "s": conv.drop(columns=["unmet_min_all_floors"])})

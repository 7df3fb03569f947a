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
from tescharge.studies.closed_loop import (
    DAY_COLUMNS,
    charge_plan,
    compare,
    day_metrics,
    run_strategy,
)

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
        assert s[f"hp_saving_pct_{name}"] > 10.0
        assert s[f"mean_cop_{name}"] > s["mean_cop_conventional"]
        worse = per_day.index[per_day[f"worse_{name}"]]
        assert [w["date"] for w in s[f"worse_days_{name}"]] == [d.isoformat() for d in worse]
        assert s[f"days_worse_than_conventional_{name}"] == len(worse)
        assert s[f"share_days_no_worse_{name}"] == pytest.approx(1 - len(worse) / 3)
        for w in s[f"worse_days_{name}"]:
            assert w["unmet_min"] > w["unmet_min_baseline"]
    assert s["limit_exceed_minutes_warmest"] == pytest.approx(per_day["limit_exceed_min_warmest"].sum())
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
    assert m.at[D1, "unmet_min"] <= metrics[6.0].at[D1, "unmet_min"] + 5  # judged against the plan's setpoint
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

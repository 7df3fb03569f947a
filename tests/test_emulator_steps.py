"""The virtual building as a steppable plant: a day at a time from a saved state, and the
optimal start after a weekend."""
from __future__ import annotations

import io
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest

from tescharge.emulator import Building, BuildingConfig, EmulatorError, PlantState, emulate


@pytest.fixture(scope="module")
def days_weather(week_weather):
    """Sun 20 - Wed 23 July 2025 (Monday 21 follows a weekend)."""
    return week_weather.loc[:"2025-07-23 23:59"]


def _bytes(frame: pd.DataFrame) -> bytes:
    """The frame's Parquet bytes, without its free-form ``attrs``."""
    buf = io.BytesIO()
    frame = frame.copy()
    frame.attrs = {}
    frame.to_parquet(buf)
    return buf.getvalue()


def test_a_chain_of_days_from_saved_states_gives_the_bytes_of_one_run(days_weather):
    schedule = {d: v for d, v in zip(sorted(set(days_weather.index.date)), (6.0, 9.5, 7.0, 11.0))}
    whole = emulate(days_weather, schedule, seed=4, keep_trace=True)
    state = Building(days_weather, seed=4).initial_state(6.0)
    traces, bases = [], []
    while True:
        # a fresh plant object each day, the state carried only as bytes
        b = Building(days_weather, seed=4)
        if b.done(state):
            break
        d = b.day_of(state)
        day, state = b.run_day(state, schedule.get(d, 11.0))
        state = PlantState.from_bytes(state.to_bytes())
        traces.append(day.trace)
        bases.append(day.bas)
    assert _bytes(pd.concat(bases)) == _bytes(whole.bas)
    assert _bytes(pd.concat(traces)) == _bytes(whole.trace)
    assert traces[-1].attrs["final_tank_energy_j"] == whole.trace.attrs["final_tank_energy_j"]


def test_run_day_leaves_its_state_alone_and_repeats_exactly(days_weather):
    b = Building(days_weather, seed=1)
    s0 = b.initial_state(6.0)
    day0, s1 = b.run_day(s0, 6.0)
    before = s1.to_bytes()
    a, sa = b.run_day(s1, 8.0)
    again, sa2 = b.run_day(s1, 8.0)
    warm, _ = b.run_day(s1, 12.0)
    assert s1.to_bytes() == before
    assert sa.to_bytes() == sa2.to_bytes()
    assert _bytes(a.bas) == _bytes(again.bas)
    assert a.meta["day"] == "2025-07-21" and day0.meta["day"] == "2025-07-20"
    # the charge into Monday starts at 22:00 on Sunday and the day ends when the next window opens
    assert a.trace.index[0] == pd.Timestamp("2025-07-20 22:00", tz="Asia/Seoul")
    assert a.trace.index[-1] == pd.Timestamp("2025-07-21 21:59", tz="Asia/Seoul")
    # a warmer charge: warmer tank at the start of operation, less heat-pump work. Regression bound: the
    # charges are 4 K apart; Monday's 3-h pre-cooling draws on both tanks and narrows the gap (to about
    # 2.9 K at the time of writing), and 2 K is what the test asks to remain.
    mon = pd.Timestamp("2025-07-21").date()
    assert warm.daily.loc[mon, "t_tes_start_c"] > a.daily.loc[mon, "t_tes_start_c"] + 2.0
    assert warm.trace["q_hp_kw"].sum() < a.trace["q_hp_kw"].sum()


def test_run_day_refuses_a_state_off_a_day_boundary_and_a_setpoint_out_of_range(days_weather):
    b = Building(days_weather)
    s0 = b.initial_state(6.0)
    with pytest.raises(EmulatorError, match="outside the tank's 5-13 C"):
        b.run_day(s0, 14.0)
    with pytest.raises(EmulatorError, match="outside the tank's"):
        b.run_day(s0, float("nan"))
    off = replace(s0, step=17)
    with pytest.raises(EmulatorError, match="not the start of a charge day"):
        b.run_day(off, 6.0)
    _, s = b.run_day(s0, 6.0)
    while not b.done(s):
        _, s = b.run_day(s, 6.0)
    with pytest.raises(EmulatorError, match="end of the weather period"):
        b.day_of(s)
    assert b.days()[0].isoformat() == "2025-07-20" and b.days()[-1].isoformat() == "2025-07-24"


def test_optimal_start_pulls_the_building_down_before_a_monday(days_weather):
    on = emulate(days_weather, 6.0, keep_trace=True)
    cfg_off = BuildingConfig(control=replace(BuildingConfig().control, optimal_start=False))
    off = emulate(days_weather, 6.0, keep_trace=True, config=cfg_off)
    names = [f.name for f in on.config.floors]

    def unmet(r, day):
        t = r.trace.loc[day]
        occ = t["occupied"].to_numpy(bool)
        return sum(int(((t[f"t_room_c__{n}"] - 26.0 > 0.5).to_numpy() & occ).sum()) for n in names)

    mon = pd.Timestamp("2025-07-21").date()
    ctl = on.config.control
    # without it the AHUs start at 08:00 exactly; with it they start up to 3 h early on Monday
    assert off.daily.loc[mon, "precool_minutes"] == 0
    assert (off.trace["fan_on"] == off.trace["occupied"]).all()
    # The stated rule (ControlConfig): start when the hours left fall to (warmest return air - setpoint
    # - band) / rate. At the earliest start the weekend has left the warmest floor warm enough that the
    # rule asks for more than the longest lead, even with the controller's sensor reading 4 sigma low ...
    earliest = pd.Timestamp("2025-07-21", tz="Asia/Seoul") + pd.Timedelta(
        hours=ctl.start_hour - ctl.optimal_start_max_lead_h)
    at = on.trace.loc[earliest]
    warmest = max(float(at[f"t_room_c__{n}"]) for n in names)
    lead_h = (warmest - 4.0 * ctl.sensor_noise_k - float(at["t_set_c"]) - ctl.optimal_start_band_k) / (
        ctl.optimal_start_rate_k_per_h)
    assert lead_h >= ctl.optimal_start_max_lead_h
    # ... so the AHUs start at the earliest minute and run the whole lead
    assert on.daily.loc[mon, "precool_minutes"] == ctl.optimal_start_max_lead_h * 60
    first_on = on.trace.loc["2025-07-21"].index[on.trace.loc["2025-07-21", "fan_on"].to_numpy(bool)][0]
    assert first_on == earliest
    # Regression bounds: without the early start the five floors spend about 2,000 floor-minutes above
    # the setpoint + 0.5 K on Monday, with it about 250 (at the time of writing).
    assert unmet(off, "2025-07-21") > 100
    assert unmet(on, "2025-07-21") < unmet(off, "2025-07-21") / 4
    # the heat pump follows the pre-cooling load inside the off-peak window (regression bound: on
    # nearly every pre-cooling minute at the time of writing)
    pre = on.trace.loc[earliest:earliest + pd.Timedelta(hours=ctl.optimal_start_max_lead_h) - pd.Timedelta("1min")]
    assert (pre["q_hp_kw"][pre["fan_on"] == 1] > 0).mean() > 0.5
    # nothing happens early on a free day
    assert on.daily.loc[pd.Timestamp("2025-07-20").date(), "precool_minutes"] == 0
    assert np.isfinite(on.daily.loc[mon, "t_tes_start_c"])

"""The optimal-start submodel: the rule recovered from a record made by it, and the forecast day it schedules."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tescharge.surrogates.optimal_start import MIN_DAYS, OptimalStartModel, morning_leads

RATE, BAND, MAX_LEAD = 1.5, 0.4, 3.0


def _record(rooms_c: dict, *, occupied: bool = True) -> pd.DataFrame:
    """A BAS-like record: per day a constant overnight room temperature; the fans start by the rule (at 5-min
    steps), occupancy 08:00-18:00 on the days given, the room at the setpoint once the fans run."""
    parts = []
    for day, room in rooms_c.items():
        idx = pd.date_range(day, periods=288, freq="5min", tz="Asia/Seoul")
        hour = idx.hour + idx.minute / 60.0
        occ = (hour >= 8.0) & (hour < 18.0) if room is not None else np.zeros(288, bool)
        lead = 0.0 if room is None else float(np.clip((room - 26.0 - BAND) / RATE, 0.0, MAX_LEAD))
        fan = occ | ((hour >= 8.0 - lead - 1e-9) & (hour < 8.0) & (room is not None))
        t_ra = np.where(fan, 26.0, room if room is not None else 29.0)
        frame = pd.DataFrame({"fan_on": fan.astype(np.int8), "t_ra_c": t_ra, "t_set_c": 26.0}, index=idx)
        if occupied:
            frame["occupied_on"] = occ.astype(np.int8)
        parts.append(frame)
    return pd.concat(parts)


def _rooms(n: int, seed: int = 0) -> dict:
    rng = np.random.default_rng(seed)
    days = pd.date_range("2025-07-01", periods=n, freq="D")
    return {str(d.date()): float(rng.uniform(26.8, 30.0)) for d in days}


def test_the_rule_is_recovered_from_a_record_it_made():
    model = OptimalStartModel().fit(_record(_rooms(20)))
    # the leads are whole 5-min steps of the rule's: the fit is within a step's worth of it
    assert model.active
    assert model.rate_k_per_h_ == pytest.approx(RATE, rel=0.1)
    assert model.band_k_ == pytest.approx(BAND, abs=0.1)
    assert model.fit_info_["rmse_h"] < 5 / 60
    assert model.max_lead_h_ <= MAX_LEAD


def test_a_record_without_occupied_mode_or_early_starts_has_none():
    assert not OptimalStartModel().fit(_record(_rooms(20), occupied=False)).active
    cool = {d: 26.2 for d in _rooms(20)}  # never above setpoint + band: no morning starts early
    model = OptimalStartModel().fit(_record(cool))
    assert not model.active and "fewer than" in model.fit_info_["note"]
    assert len(morning_leads(_record(cool))) == 20


def test_mornings_after_a_break_are_counted_apart():
    rooms = _rooms(14)
    for d in ("2025-07-05", "2025-07-06", "2025-07-12", "2025-07-13"):  # weekends without occupancy
        rooms[d] = None
    leads = morning_leads(_record(rooms))
    assert set(leads.index[leads["after_break"]].astype(str)) == {"2025-07-07", "2025-07-14"}
    assert len(leads) == 10 >= MIN_DAYS


class _Room:
    """A zone-load stand-in: the room floats at a fixed temperature."""

    def __init__(self, t_c: float):
        self.t_c = t_c

    def predict(self, frame, t_room0=None):
        return pd.DataFrame({"t_room_c": np.full(len(frame), self.t_c), "q_req_kw": 0.0}, index=frame.index)


def _forecast_day(day="2025-07-15") -> pd.DataFrame:
    frame = _record({day: 28.0}, occupied=False)
    hour = frame.index.hour + frame.index.minute / 60.0
    frame["fan_on"] = ((hour >= 8.0) & (hour < 18.0)).astype(np.int8)  # a forecast: fans on the schedule only
    return frame.drop(columns="t_ra_c")


@settings(max_examples=15, deadline=None, derandomize=True)
@given(room=st.floats(26.0, 32.0))
def test_a_forecast_day_gets_the_start_the_rule_asks_for(room):
    model = OptimalStartModel().fit(_record(_rooms(20)))
    day = _forecast_day()
    out = model.schedule(day, _Room(room))
    assert (out["occupied_on"].to_numpy() == day["fan_on"].to_numpy()).all()  # the operating window is kept
    early = (out["fan_on"].to_numpy() > 0) & (out["occupied_on"].to_numpy() == 0)
    lead_h = early.sum() * 5 / 60
    want = float(model.lead_h(room, 26.0))
    assert want - 5 / 60 - 1e-9 <= lead_h <= want + 1e-9  # the first whole step at which the rule holds
    if early.any():
        first = int(np.flatnonzero(early)[0])
        assert early[first:first + early.sum()].all()  # one block, ending at occupancy
        assert out["occupied_on"].to_numpy()[first + early.sum()] == 1


def test_a_record_is_left_as_it_is_and_a_break_starts_early():
    rooms = _rooms(21)
    rooms.update({"2025-07-05": None, "2025-07-06": None, "2025-07-07": 31.5,
                  "2025-07-12": None, "2025-07-13": None, "2025-07-14": 30.5})
    model = OptimalStartModel().fit(_record(rooms))
    assert model.after_break_lead_h_ == pytest.approx(np.median([MAX_LEAD, (30.5 - 26.0 - BAND) / RATE]), abs=5 / 60)
    rec = _record({"2025-08-01": 28.0})
    assert model.schedule(rec, _Room(40.0)) is rec
    day = _forecast_day()
    plain = model.schedule(day, _Room(26.5))  # 0.1 K above the setpoint: inside the band, no early start
    brk = model.schedule(day, _Room(26.5), after_break=True)
    early = lambda f: int(((f["fan_on"] > 0) & (f["occupied_on"] == 0)).sum())  # noqa: E731
    assert early(plain) == 0
    assert early(brk) * 5 / 60 == pytest.approx(model.after_break_lead_h_, abs=5 / 60)


def test_round_trip(tmp_path):
    model = OptimalStartModel().fit(_record(_rooms(20)))
    back = OptimalStartModel.load(model.save(tmp_path / "optimal_start.json"))
    assert back.rate_k_per_h_ == model.rate_k_per_h_ and back.band_k_ == model.band_k_
    day = _forecast_day()
    assert (back.schedule(day, _Room(29.0))["fan_on"] == model.schedule(day, _Room(29.0))["fan_on"]).all()

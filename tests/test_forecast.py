"""A day's forecast inputs: shape, agreement with the emulator's BAS frame, the seeded error model."""
from __future__ import annotations

import datetime as dt

import numpy as np
import pandas as pd
import pytest

from tescharge import psychrometrics as psy
from tescharge.planning import forecast as fc
from tescharge.planning.datasets import emulated_season
from tescharge.planning.forecast import COLUMNS, FORECAST_ERRORS, forecast_day_frame
from tescharge.surrogates.data import select_days
from tescharge.surrogates.zone_load import INPUT_COLUMNS


@pytest.fixture(scope="module")
def bas():
    """The cached emulated July-September (read from disk; emulated once if absent)."""
    return emulated_season()


def test_columns_shape_and_index():
    f = forecast_day_frame("2025-07-15")
    assert tuple(f.columns) == COLUMNS
    assert set(INPUT_COLUMNS) | {"rh_oa_pct", "p_oa_pa"} == set(f.columns)
    assert f.shape == (288, len(COLUMNS))
    assert str(f.index.tz) == "Asia/Seoul"
    assert f.index[0] == pd.Timestamp("2025-07-15 00:00", tz="Asia/Seoul")
    assert f.index[-1] == pd.Timestamp("2025-07-15 23:55", tz="Asia/Seoul")
    assert (f.index[1:] - f.index[:-1] == pd.Timedelta(minutes=5)).all()
    assert np.isfinite(f.to_numpy(float)).all()
    assert f["fan_on"].sum() == 120                       # a Tuesday: 08:00-18:00
    assert f.attrs["error"] == "perfect" and f.attrs["date"] == "2025-07-15"


@pytest.mark.parametrize("date", ["2025-01-15", "2025-12-31", dt.date(2025, 4, 1),
                                  pd.Timestamp("2025-10-10 13:00", tz="UTC")])
def test_any_day_of_the_weather_file(date):
    f = forecast_day_frame(date)
    assert len(f) == 288 and np.isfinite(f.to_numpy(float)).all()
    day = f.index[0].date()
    assert f.index[0] == pd.Timestamp(day).tz_localize("Asia/Seoul")
    assert (f[list(fc.FACADE_COLUMNS)] >= 0).all().all()


def test_utc_timestamp_is_the_seoul_day():
    assert forecast_day_frame(pd.Timestamp("2025-10-10 20:00", tz="UTC")).attrs["date"] == "2025-10-11"


@pytest.mark.parametrize("date", ["2025-07-01", "2025-08-15", "2025-08-16", "2025-09-03", "2025-09-30"])
def test_equals_the_emulated_bas_frame(bas, date):
    """Same values as the BAS points, the outdoor sensor's noise apart (the forecast is the
    noise-free weather). 15 August is Liberation Day and the 16th a Saturday: AHU off."""
    f = forecast_day_frame(date)
    b = select_days(bas, date, date)
    assert f.index.equals(b.index)
    for c in ("t_set_c", "fan_on", "rh_oa_pct", "p_oa_pa"):
        # the forecast's fan_on is the occupancy schedule: the BAS records it as occupied_on (its
        # fan_on adds the optimal start's early minutes, which no day-ahead forecast knows)
        bc = "occupied_on" if c == "fan_on" else c
        np.testing.assert_allclose(f[c].to_numpy(float), b[bc].to_numpy(float), rtol=0, atol=1e-9, err_msg=c)
    for c in fc.FACADE_COLUMNS:  # pvlib's solar position on a different batch of instants: round-off
        np.testing.assert_allclose(f[c].to_numpy(float), b[c].to_numpy(float), rtol=0, atol=1e-3, err_msg=c)
    # t_oa_c: BAS = trimmed mean of 5 noisy (0.1 K) samples, SD ~0.06 K
    d = b["t_oa_c"].to_numpy(float) - f["t_oa_c"].to_numpy(float)
    assert abs(d.mean()) < 0.02 and 0.03 < d.std() < 0.09 and np.abs(d).max() < 0.35


def test_realistic_is_seeded():
    a = forecast_day_frame("2025-08-05", error="realistic", seed=7)
    b = forecast_day_frame("2025-08-05", error="realistic", seed=7)
    pd.testing.assert_frame_equal(a, b)
    c = forecast_day_frame("2025-08-05", error="realistic", seed=8)
    assert not np.allclose(a["t_oa_c"], c["t_oa_c"])
    p = forecast_day_frame("2025-08-05")
    for col in ("t_set_c", "fan_on", "p_oa_pa"):   # the schedule and pressure are not perturbed
        np.testing.assert_array_equal(a[col].to_numpy(), p[col].to_numpy())
    assert a["rh_oa_pct"].between(*fc.RH_CLIP_PCT).all()
    # one factor for the whole day and all façades
    lit = p["poa_s_wm2"] > 1.0
    ratio = (a.loc[lit, list(fc.FACADE_COLUMNS)] / p.loc[lit, list(fc.FACADE_COLUMNS)]).to_numpy()
    np.testing.assert_allclose(ratio, a.attrs["irradiance_factor"], rtol=1e-12)


def test_realistic_error_statistics():
    """Over 60 days the errors have the stated spreads (±30 %) and hourly correlation, and
    different dates are independent."""
    days = pd.date_range("2025-06-01", periods=60, freq="D")
    e_t, e_d, log_f = [], [], []
    for d in days:
        p = forecast_day_frame(d.date())
        r = forecast_day_frame(d.date(), error="realistic", seed=3)
        hourly = (p.index.minute == 0)
        e_t.append((r["t_oa_c"] - p["t_oa_c"]).to_numpy()[hourly])
        td = [psy.dew_point_from_humidity_ratio_c(psy.humidity_ratio(f["t_oa_c"], f["rh_oa_pct"], f["p_oa_pa"]),
                                                  f["p_oa_pa"]).to_numpy()[hourly] for f in (p, r)]
        unclipped = (r["rh_oa_pct"].to_numpy()[hourly] < 100.0)
        e_d.append(np.where(unclipped, td[1] - td[0], np.nan))
        log_f.append(np.log(r.attrs["irradiance_factor"]))
    e_t, e_d = np.array(e_t), np.array(e_d)
    assert e_t.std() == pytest.approx(fc.T_OA_ERROR_SD_K, rel=0.3)
    assert abs(e_t.mean()) < 0.5
    rho = (e_t[:, 1:] * e_t[:, :-1]).sum() / (e_t[:, :-1] ** 2).sum()   # mean known to be 0
    assert rho == pytest.approx(fc.T_OA_ERROR_RHO_1H, abs=0.1)
    assert np.nanstd(e_d) == pytest.approx(fc.T_DP_ERROR_SD_K, rel=0.3)
    assert abs(np.corrcoef(e_t.ravel()[np.isfinite(e_d.ravel())], e_d.ravel()[np.isfinite(e_d.ravel())])[0, 1]) < 0.2
    assert np.std(log_f) == pytest.approx(fc.IRRADIANCE_LOG_SD, rel=0.3)
    # independence across dates: the error at the end of one day does not carry into the next
    assert abs(np.corrcoef(e_t[:-1, -2], e_t[1:, 0])[0, 1]) < 0.35


def test_ar1_stationary():
    rng = np.random.default_rng(0)
    e = np.array([fc.ar1_hourly(rng, 24, 2.0, 0.8) for _ in range(2000)])
    assert e.std(axis=0) == pytest.approx(np.full(25, 2.0), rel=0.08)
    assert np.corrcoef(e[:, 10], e[:, 11])[0, 1] == pytest.approx(0.8, abs=0.05)
    with pytest.raises(ValueError, match="rho"):
        fc.ar1_hourly(rng, 24, 1.0, 1.0)


def test_errors_tuple():
    assert FORECAST_ERRORS == ("perfect", "realistic")


@pytest.mark.parametrize("kwargs, words", [
    ({"date": "2025-07-01", "error": "bogus"}, ["bogus", "perfect", "realistic"]),
    ({"date": "2017-11-30", "weather": "seoul-2018"}, ["2017-11-30", "2017-12-01"]),
    ({"date": "2018-12-01", "weather": "seoul-2018"}, ["2018-12-01", "available", "own period only"]),
    ({"date": "not-a-date"}, ["not-a-date"]),
    ({"date": "2025-13-45"}, ["2025-13-45"]),
    ({"date": None}, ["None"]),
    ({"date": "2025-07-01", "error": "realistic", "seed": -1}, ["seed"]),
    ({"date": "2025-07-01", "weather": "seoul-2018"}, ["2025-07-01", "2018"]),
])
def test_bad_inputs_name_themselves(kwargs, words):
    with pytest.raises(ValueError) as info:
        forecast_day_frame(**kwargs)
    for w in words:
        assert w in str(info.value), str(info.value)

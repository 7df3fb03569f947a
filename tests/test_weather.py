"""Tests of tescharge.weather against the real files and modified copies of them.

Reference values come from the files themselves, read independently of the
module (pandas for the CSV, the raw fields of pvlib's EPW parser), and from
pvlib's SPA solar position.
"""

from __future__ import annotations

import logging
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pvlib
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tescharge import weather as W
from tescharge.weather import (
    COLUMNS,
    HOURLY_COLUMNS,
    PVLIB_CLIMATES,
    SOURCES,
    WeatherError,
    facade_irradiance,
    load_weather,
    read_epw,
    read_seoul_2018,
    resample_hourly,
    spread_hourly_mean,
    validate_hourly,
)

# pvlib 0.16 itself calls DatetimeIndex.dayofyear, deprecated by pandas 3.1: not ours to fix
pytestmark = pytest.mark.filterwarnings("ignore:DatetimeIndex.dayofyear is deprecated")

EPW = W.SEOUL_TMYX_FILE
UCI = W.SEOUL_2018_FILE
SEOUL = (37.5714, 126.9658, 87.0)

# Float round-off of a mean of at most 60 sub-steps of values below 1500 W/m^2.
MEAN_ATOL = 1e-9
# States at the hourly instants are np.interp at its own nodes: exact.
STATE_ATOL = 1e-12


# ---------------------------------------------------------------------------
# fixtures: the real files, loaded once
# ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def tmyx_1min():
    t = time.perf_counter()
    w = load_weather("seoul-tmyx", step_min=1)
    return w, time.perf_counter() - t


@pytest.fixture(scope="module")
def tmyx():
    return load_weather("seoul-tmyx", step_min=5)


@pytest.fixture(scope="module")
def uci():
    return load_weather("seoul-2018", step_min=5)


@pytest.fixture(scope="module")
def epw_raw():
    """The EPW's own fields, from pvlib's parser, without tescharge."""
    data, meta = pvlib.iotools.read_epw(str(EPW))
    return data.reset_index(drop=True), meta


@pytest.fixture(scope="module")
def uci_raw():
    raw = pd.read_csv(UCI, encoding="latin-1")
    raw.index = pd.DatetimeIndex(
        pd.to_datetime(raw["Date"], format="%d/%m/%Y") + pd.to_timedelta(raw["Hour"], unit="h")
    ).tz_localize("Asia/Seoul")
    return raw


def _epw_labels_2025(raw):
    """Instants of the EPW rows mapped to 2025: hour h of a day is h:00, hour 24 the next 00:00."""
    base = pd.to_datetime(pd.DataFrame({"year": 2025, "month": raw["month"], "day": raw["day"]}))
    lab = pd.DatetimeIndex(base + pd.to_timedelta(raw["hour"], unit="h")).tz_localize("Asia/Seoul")
    # the last row (31 December, hour 24) is 1 January 00:00 of the same typical year
    return lab.where(lab.year == 2025, lab - pd.DateOffset(years=1))


# ---------------------------------------------------------------------------
# the frame's shape
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["tmyx", "uci"])
def test_frame_columns_dtypes_tz_freq(name, request):
    w = request.getfixturevalue(name)
    assert tuple(w.columns) == COLUMNS
    assert all(dt == np.float64 for dt in w.dtypes)
    assert str(w.index.tz) == "Asia/Seoul"
    assert w.index.freq == pd.Timedelta(minutes=5)
    assert w.index.is_monotonic_increasing and not w.index.has_duplicates
    assert (np.diff(w.index.asi8) == np.diff(w.index.asi8)[0]).all()
    assert not w.isna().any().any()
    for key in ("source", "latitude", "longitude", "altitude_m", "credit"):
        assert key in w.attrs
    assert w.attrs["latitude"] == pytest.approx(37.5714)
    assert w.attrs["longitude"] == pytest.approx(126.9658)


def test_sources_constant():
    assert SOURCES == ("seoul-tmyx", "seoul-2018")
    assert set(PVLIB_CLIMATES) <= {"greensboro", "sand-point", "miami"}
    assert "greensboro" in PVLIB_CLIMATES  # pvlib 0.16 ships 723170TYA.CSV


def test_tmy_mapped_to_one_contiguous_year(tmyx):
    idx = tmyx.index
    assert idx[0] == pd.Timestamp("2025-01-01 00:00", tz="Asia/Seoul")
    assert idx[-1] == pd.Timestamp("2025-12-31 23:55", tz="Asia/Seoul")
    assert len(idx) == 365 * 24 * 12
    assert (idx.year == 2025).all()
    hourly, meta = read_epw(EPW, tmy_year=2023)
    assert meta["typical_year"] and meta["cyclic"]
    assert (hourly.index.year == 2023).all() and len(hourly) == 8760


def test_tmy_leap_year_repeats_28_february():
    hourly, meta = read_epw(EPW, tmy_year=2024)
    assert len(hourly) == 8784 and meta["cyclic"]
    feb28 = hourly.loc["2024-02-28 01:00":"2024-02-29 00:00", "t_oa_c"].to_numpy()
    feb29 = hourly.loc["2024-02-29 01:00":"2024-03-01 00:00", "t_oa_c"].to_numpy()
    np.testing.assert_array_equal(feb29[:-1], feb28[:-1])


@pytest.mark.parametrize("year", [2019, 2026, 2031])
def test_typical_year_serves_any_year(year):
    """A typical year serves the requested year: the same weather by day of year, that year's dates."""
    a = load_weather("seoul-tmyx", start=f"{year}-07-15", end=f"{year}-07-16")
    b = load_weather("seoul-tmyx", start="2025-07-15", end="2025-07-16")
    assert a.index[0] == pd.Timestamp(f"{year}-07-15", tz="Asia/Seoul") and len(a) == len(b) == 2 * 288
    for c in ("t_oa_c", "rh_oa_pct"):
        np.testing.assert_array_equal(a[c].to_numpy(), b[c].to_numpy())
    # the hour's irradiance is the file's; within the hour it follows that year's sun
    hourly = [x["ghi_wm2"].to_numpy().reshape(-1, 12).mean(axis=1) for x in (a, b)]
    np.testing.assert_allclose(hourly[0], hourly[1], atol=0.5)


def test_typical_year_across_new_year_and_leap_day():
    w = load_weather("seoul-tmyx", start="2027-12-30", end="2028-01-02")
    assert len(w) == 4 * 288 and w.index.is_monotonic_increasing and w.index.freq == pd.Timedelta("5min")
    assert w.index[0].year == 2027 and w.index[-1].year == 2028
    leap = load_weather("seoul-tmyx", start="2028-02-29", end="2028-02-29")
    assert len(leap) == 288 and (leap.index.day == 29).all()


def test_actual_year_serves_its_own_period_only():
    with pytest.raises(WeatherError, match="own period only"):
        load_weather("seoul-2018", start="2019-07-01", end="2019-07-01")


def test_seoul_2018_keeps_its_real_dates(uci):
    assert uci.index[0] == pd.Timestamp("2017-12-01 00:00", tz="Asia/Seoul")
    assert uci.index[-1] == pd.Timestamp("2018-11-30 23:55", tz="Asia/Seoul")
    # no pressure in the file: standard atmosphere at 87 m
    assert np.allclose(uci["p_oa_pa"], pvlib.atmosphere.alt2pres(87.0))


# ---------------------------------------------------------------------------
# states at the hour instants, irradiance means over the file's hours
# ---------------------------------------------------------------------------

def test_epw_states_equal_the_file_at_its_instants(tmyx, epw_raw):
    raw, _ = epw_raw
    lab = _epw_labels_2025(raw)
    at = tmyx.reindex(lab)
    pairs = {"t_oa_c": "temp_air", "t_dp_oa_c": "temp_dew", "rh_oa_pct": "relative_humidity",
             "p_oa_pa": "atmospheric_pressure", "wind_ms": "wind_speed"}
    for ours, theirs in pairs.items():
        np.testing.assert_allclose(at[ours].to_numpy(), raw[theirs].to_numpy(float),
                                   rtol=0, atol=STATE_ATOL, err_msg=ours)


def test_states_are_linear_between_instants(tmyx):
    # 12:30 is halfway between 12:00 and 13:00
    t = pd.Timestamp("2025-07-15 12:00", tz="Asia/Seoul")
    half = tmyx.loc[t + pd.Timedelta(minutes=30), "t_oa_c"]
    ends = tmyx.loc[[t, t + pd.Timedelta(hours=1)], "t_oa_c"].mean()
    assert half == pytest.approx(ends, abs=1e-12)


@pytest.mark.parametrize("step", [1, 15])
def test_epw_irradiance_hour_means_conserved(step, tmyx_1min, epw_raw):
    """The TMYx hour h is centred on its label: the mean over h-30 min .. h+30 min is the file's."""
    w = tmyx_1min[0] if step == 1 else load_weather("seoul-tmyx", step_min=step)
    raw, _ = epw_raw
    per_hour, half = 60 // step, 30 // step
    for ours, theirs in (("ghi_wm2", "ghi"), ("dni_wm2", "dni"), ("dhi_wm2", "dhi")):
        v = np.roll(w[ours].to_numpy(), -half)  # row i <- [label_i - 30 min, label_i + 30 min)
        means = v.reshape(-1, per_hour).mean(axis=1)
        np.testing.assert_allclose(means, raw[theirs].to_numpy(float), rtol=0, atol=MEAN_ATOL,
                                   err_msg=ours)


def test_epw_irradiance_interval_read_from_its_extraterrestrial_column():
    _, meta = read_epw(EPW)
    assert meta["irradiance_interval"] == "centred"
    mae = meta["irradiance_interval_mae_wm2"]
    # the file's ETR is within ~6 W/m^2 of the centred hour and ~80 W/m^2 off the EPW convention
    assert mae["centred"] < 10 < 50 < mae["ending"]


def test_uci_irradiance_hour_means_conserved(uci, uci_raw):
    """UCI hour H is the hour ending at H: the mean over H-1 .. H is the file's MJ/m^2 x 1e6/3600."""
    means = uci["ghi_wm2"].to_numpy().reshape(-1, 12).mean(axis=1)
    ref = uci_raw["Solar Radiation (MJ/m2)"].to_numpy(float) * 1e6 / 3600
    # means[j] is the hour starting at 2017-12-01 00:00 + j h, i.e. file row j + 1
    np.testing.assert_allclose(means[:-1], ref[1:], rtol=0, atol=MEAN_ATOL)
    hourly = read_seoul_2018()
    for c in ("dni_wm2", "dhi_wm2"):
        np.testing.assert_allclose(uci[c].to_numpy().reshape(-1, 12).mean(axis=1),
                                   hourly[c].to_numpy(), rtol=0, atol=MEAN_ATOL)


def test_uci_states_equal_the_file_except_repaired_rows(uci, uci_raw):
    at = uci.reindex(uci_raw.index)
    t = uci_raw["Temperature(C)"].to_numpy(float)
    rh = uci_raw["Humidity(percentage)"].to_numpy(float)
    ok = (rh > 0) & (t != 0.0)  # the repaired rows are RH = 0, and T or Td dropouts at 0.0
    np.testing.assert_allclose(at["t_oa_c"].to_numpy()[ok], t[ok], atol=STATE_ATOL)
    np.testing.assert_allclose(at["rh_oa_pct"].to_numpy()[ok], rh[ok], atol=STATE_ATOL)
    np.testing.assert_allclose(at["wind_ms"], uci_raw["Wind speed (m/s)"], atol=STATE_ATOL)


def test_uci_hour_label_is_the_end_of_the_hour():
    """With the hour ending at the label, no hour has radiation while the sun is down all hour."""
    def night_hours_with_sun(hourly):
        n = 12
        off = pd.to_timedelta((np.arange(n) + 0.5) * 5, unit="min")
        utc = hourly.index.tz_convert("UTC").tz_localize(None).to_numpy()
        tt = pd.DatetimeIndex(np.repeat(utc, n)).tz_localize("UTC") + np.tile(
            off, len(hourly))
        el = pvlib.solarposition.get_solarposition(tt, *SEOUL, method="ephemeris")["elevation"]
        dark = (el.to_numpy().reshape(-1, n) < -0.833).all(axis=1)
        return int(((hourly["ghi_wm2"].to_numpy() > 0) & dark).sum())

    assert night_hours_with_sun(read_seoul_2018()) == 0
    assert night_hours_with_sun(read_seoul_2018(irradiance_interval="starting")) > 200


def test_step_60_is_the_hourly_frame():
    w = load_weather("seoul-2018", step_min=60)
    pd.testing.assert_frame_equal(w[list(HOURLY_COLUMNS)], read_seoul_2018(), check_freq=False,
                                  check_exact=False, atol=1e-9, rtol=0)


@pytest.mark.parametrize("bad", [7, 0, 90, 2.5, "5"])
def test_step_must_divide_60(bad):
    with pytest.raises(ValueError, match="divisor of 60"):
        load_weather("seoul-2018", step_min=bad, start="2018-07-01", end="2018-07-01")


# ---------------------------------------------------------------------------
# resampling as properties
# ---------------------------------------------------------------------------

@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    n_hours=st.integers(24, 72),
    day=st.integers(0, 360),
    step=st.sampled_from([1, 2, 5, 10, 15, 30, 60]),
    seed=st.integers(0, 2**32 - 1),
)
def test_resampling_conserves_hour_means_of_random_series(n_hours, day, step, seed):
    rng = np.random.default_rng(seed)
    idx = pd.date_range(pd.Timestamp("2025-01-01", tz="Asia/Seoul") + pd.Timedelta(days=day),
                        periods=n_hours, freq="h")
    hourly = pd.DataFrame({
        "t_oa_c": rng.uniform(-20, 40, n_hours), "rh_oa_pct": rng.uniform(5, 100, n_hours),
        "t_dp_oa_c": rng.uniform(-30, 25, n_hours), "p_oa_pa": rng.uniform(95e3, 103e3, n_hours),
        "wind_ms": rng.uniform(0, 15, n_hours), "ghi_wm2": rng.uniform(0, 1000, n_hours),
        "dni_wm2": rng.uniform(0, 1000, n_hours), "dhi_wm2": rng.uniform(0, 500, n_hours),
    }, index=idx)
    out = resample_hourly(hourly, step, latitude=SEOUL[0], longitude=SEOUL[1], altitude=SEOUL[2])
    k = 60 // step
    assert len(out) == n_hours * k and out.index.freq == pd.Timedelta(minutes=step)
    for c in ("ghi_wm2", "dni_wm2", "dhi_wm2"):
        v = out[c].to_numpy()
        assert (v >= 0).all()
        np.testing.assert_allclose(v.reshape(-1, k).mean(axis=1), hourly[c], rtol=0, atol=MEAN_ATOL)
    for c in ("t_oa_c", "rh_oa_pct", "t_dp_oa_c", "p_oa_pa", "wind_ms"):
        np.testing.assert_allclose(out[c].to_numpy()[::k], hourly[c], rtol=0, atol=STATE_ATOL)


@settings(max_examples=50, deadline=None)
@given(st.integers(1, 20), st.integers(1, 60), st.integers(0, 2**32 - 1))
def test_spread_hourly_mean_conserves_each_mean(n_h, n_sub, seed):
    rng = np.random.default_rng(seed)
    g = rng.uniform(0, 1200, n_h)
    w = rng.uniform(0, 900, (n_h, n_sub)) * (rng.uniform(size=(n_h, n_sub)) > 0.3)
    w[0] = 0.0  # an hour with no weight at all is spread uniformly
    out = spread_hourly_mean(g, w)
    np.testing.assert_allclose(out.mean(axis=1), g, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(out[0], g[0])
    assert (out >= 0).all()


def test_sub_hourly_dni_stays_below_extraterrestrial(tmyx_1min, uci):
    # a spike above the solar constant at sunrise is what a wrong hour convention produces
    for w in (tmyx_1min[0], uci):
        e0 = pvlib.irradiance.get_extra_radiation(w.index)
        assert (w["dni_wm2"] <= e0).all()


def test_one_minute_year_is_fast(tmyx_1min):
    w, seconds = tmyx_1min
    assert len(w) == 525_600
    assert seconds < 6.0, f"load_weather(step_min=1) took {seconds:.1f} s"


def test_ephemeris_solar_position_agrees_with_spa():
    t = pd.date_range("2025-06-21", "2025-06-22", freq="5min", tz="Asia/Seoul")
    spa = pvlib.solarposition.get_solarposition(t, *SEOUL)
    eph = W._solar_position(t, *SEOUL)
    up = spa["apparent_elevation"] > 1
    # 0.05 deg of sun angle changes beam on a façade by < 0.1 % at 1000 W/m^2
    assert (eph["apparent_zenith"] - spa["apparent_zenith"])[up].abs().max() < 0.05
    assert ((eph["azimuth"] - spa["azimuth"] + 180) % 360 - 180)[up].abs().max() < 0.05


# ---------------------------------------------------------------------------
# start / end
# ---------------------------------------------------------------------------

def test_start_end_whole_days_inclusive(tmyx):
    w = load_weather("seoul-tmyx", step_min=5, start="2025-07-01", end="2025-08-31")
    assert w.index[0] == pd.Timestamp("2025-07-01 00:00", tz="Asia/Seoul")
    assert w.index[-1] == pd.Timestamp("2025-08-31 23:55", tz="Asia/Seoul")
    assert len(w) == 62 * 288 and w.index.freq == pd.Timedelta(minutes=5)
    pd.testing.assert_frame_equal(w, tmyx.loc[w.index[0]:w.index[-1]], check_freq=False,
                                  check_exact=False, atol=1e-9, rtol=0)


def test_start_end_timestamps_and_dates():
    import datetime as dt

    w = load_weather("seoul-2018", step_min=15, start=dt.date(2018, 7, 1),
                     end=pd.Timestamp("2018-07-01 10:30"))
    assert w.index[0] == pd.Timestamp("2018-07-01 00:00", tz="Asia/Seoul")
    assert w.index[-1] == pd.Timestamp("2018-07-01 10:45", tz="Asia/Seoul")
    aware = load_weather("seoul-2018", step_min=15, start=pd.Timestamp("2018-06-30 15:00", tz="UTC"),
                         end="2018-07-01")
    assert aware.index[0] == pd.Timestamp("2018-07-01 00:00", tz="Asia/Seoul")


@pytest.mark.parametrize("source, start, end, period", [
    ("seoul-tmyx", "2024-12-31", "2025-01-02", "2025-01-01 00:00 to 2026-01-01 00:00"),  # a fixed tmy_year
    ("seoul-tmyx", "2025-12-01", "2026-01-01", "2025-01-01 00:00 to 2026-01-01 00:00"),
    ("seoul-2018", "2018-11-01", "2018-12-01", "2017-12-01 00:00 to 2018-12-01 00:00"),
    ("seoul-2018", "2017-11-30", None, "2017-12-01 00:00 to 2018-12-01 00:00"),
])
def test_ranges_outside_the_file_refused(source, start, end, period):
    kw = {"tmy_year": 2025} if source == "seoul-tmyx" else {}
    with pytest.raises(WeatherError, match="outside the available period") as err:
        load_weather(source, start=start, end=end, **kw)
    assert period in str(err.value)


def test_start_after_end_refused():
    with pytest.raises(WeatherError, match="not before"):
        load_weather("seoul-tmyx", start="2025-08-01", end="2025-07-01")


# ---------------------------------------------------------------------------
# bad data of the 2018 file, and the decomposition
# ---------------------------------------------------------------------------

def test_2018_rh_zero_rows_repaired_and_logged(caplog, uci_raw):
    rh_file = uci_raw["Humidity(percentage)"].to_numpy(float)
    zero = rh_file == 0
    assert zero.sum() == 17  # the file's own count, read without tescharge
    with caplog.at_level(logging.WARNING, logger="tescharge.weather"):
        hourly = read_seoul_2018()
    msgs = [r.getMessage() for r in caplog.records
            if r.name == "tescharge.weather" and "rh_oa_pct" in r.getMessage()]
    assert len(msgs) == 1 and "17 rows" in msgs[0]
    for t in uci_raw.index[zero]:
        assert t.strftime("%Y-%m-%d %H:%M") in msgs[0]  # all 17 named
    rh = hourly["rh_oa_pct"].reindex(uci_raw.index[zero]).to_numpy()
    ref = pvlib.atmosphere.rh_from_tdew(uci_raw["Temperature(C)"].to_numpy(float)[zero],
                                        uci_raw["Dew point temperature(C)"].to_numpy(float)[zero])
    np.testing.assert_allclose(rh, ref, rtol=1e-12)  # recomputed from the row's own T and Td
    assert ((hourly["rh_oa_pct"] > 0) & (hourly["rh_oa_pct"] <= 100)).all()


def test_2018_dew_point_and_temperature_dropouts_repaired(uci_raw):
    hourly = read_seoul_2018()
    t = pd.Timestamp("2018-11-29 18:00", tz="Asia/Seoul")
    assert uci_raw.loc[t, "Temperature(C)"] == 0.0  # between 5.8 and 5.2 C in the file
    assert 4.5 < hourly.loc[t, "t_oa_c"] < 6.5
    td_zero = pd.DatetimeIndex(["2018-05-27 09:00", "2018-05-29 00:00", "2018-06-02 10:00"],
                               tz="Asia/Seoul")
    assert (uci_raw.loc[td_zero, "Dew point temperature(C)"] == 0.0).all()
    # the repaired dew point closes RH(T, Td) = the file's RH to rounding
    rh = pvlib.atmosphere.rh_from_tdew(hourly.loc[td_zero, "t_oa_c"], hourly.loc[td_zero, "t_dp_oa_c"])
    np.testing.assert_allclose(rh, uci_raw.loc[td_zero, "Humidity(percentage)"], atol=1e-6)


def test_2018_decomposition_non_negative_and_closes():
    hourly = read_seoul_2018()
    mid = hourly.index + pd.Timedelta(minutes=30)
    z = pvlib.solarposition.get_solarposition(mid, *SEOUL)["zenith"].to_numpy()  # SPA
    ghi, dni, dhi = (hourly[c].to_numpy() for c in ("ghi_wm2", "dni_wm2", "dhi_wm2"))
    assert (dni >= 0).all() and (dhi >= 0).all() and (dhi <= ghi + 1e-9).all()
    # Erbs closes exactly at its own (ephemeris) zenith; SPA differs by < 0.01 deg -> < 0.3 W/m^2
    resid = ghi - dni * np.cos(np.radians(z)) - dhi
    assert np.abs(resid).max() < 1.0
    assert (dni[ghi == 0] == 0).all()


def test_greensboro_tmy3_month_junctions_are_not_repaired():
    """TMY3 smooths T and Td at month junctions but not RH: disagreement there is kept, not 'fixed'."""
    fr = W._tmy_rows("greensboro", tmy_year=2025)
    data, _ = pvlib.iotools.read_tmy3(str(PVLIB_CLIMATES["greensboro"]["file"]), map_variables=True)
    np.testing.assert_array_equal(fr.rows["t_dp_oa_c"].to_numpy(), data["temp_dew"].to_numpy(float))
    np.testing.assert_array_equal(fr.rows["t_oa_c"].to_numpy(), data["temp_air"].to_numpy(float))
    assert fr.meta["irradiance_interval"] == "ending"


# ---------------------------------------------------------------------------
# façades
# ---------------------------------------------------------------------------

def _window_sum(w, months, h0, h1, column):
    hour = w.index.hour + w.index.minute / 60
    mask = np.isin(w.index.month, months) & (hour >= h0) & (hour < h1)
    return w.loc[mask, column].sum()


@pytest.mark.parametrize("name", ["tmyx", "uci"])
def test_facades_follow_the_sun(name, request):
    w = request.getfixturevalue(name)
    poa = w[["poa_n_wm2", "poa_e_wm2", "poa_s_wm2", "poa_w_wm2"]]
    assert (poa >= 0).all().all() and np.isfinite(poa.to_numpy()).all()
    summer, winter = [6, 7, 8], [12, 1]
    # mornings light the east façade, afternoons the west; factor 2 is far inside 4-5 observed
    assert _window_sum(w, summer, 6, 10, "poa_e_wm2") > 2 * _window_sum(w, summer, 6, 10, "poa_w_wm2")
    assert _window_sum(w, summer, 15, 19, "poa_w_wm2") > 2 * _window_sum(w, summer, 15, 19, "poa_e_wm2")
    # at noon the sun is high in summer (76 deg at the solstice) but still south of the zenith
    assert _window_sum(w, summer, 12, 13, "poa_s_wm2") > _window_sum(w, summer, 12, 13, "poa_n_wm2")
    # winter noon: beam on the south façade only; S/N is 7 in the TMYx year, 2.5 in hazier 2017/18
    assert _window_sum(w, winter, 12, 13, "poa_s_wm2") > 2 * _window_sum(w, winter, 12, 13, "poa_n_wm2")


def test_north_facade_at_winter_noon_sees_diffuse_only(tmyx):
    hour = tmyx.index.hour + tmyx.index.minute / 60
    x = tmyx[np.isin(tmyx.index.month, [12, 1]) & (hour >= 12) & (hour < 13)]
    assert (x["solar_azimuth_deg"].between(150, 215)).all()  # the sun is behind the north façade
    iso = x["dhi_wm2"] / 2 + 0.2 * x["ghi_wm2"] / 2  # isotropic sky + ground, no beam
    lit = iso > 20
    ratio = (x["poa_n_wm2"] / iso)[lit]
    # Perez darkens the sky opposite the sun (circumsolar share): 0.8-1.02 observed; no beam > 1.1
    assert ratio.between(0.6, 1.1).all()


def test_facade_irradiance_isotropic_against_hand_formula():
    t = pd.DatetimeIndex(["2025-06-21 07:00", "2025-06-21 12:30", "2025-12-21 12:30",
                          "2025-09-23 16:00"], tz="Asia/Seoul")
    sp = pvlib.solarposition.get_solarposition(t, *SEOUL)
    ghi = np.array([300.0, 900.0, 450.0, 350.0])
    dni = np.array([600.0, 750.0, 700.0, 500.0])
    dhi = np.array([100.0, 150.0, 80.0, 90.0])
    out = facade_irradiance(t, ghi, dni, dhi, *SEOUL, model="isotropic", solar_position=sp)
    z = np.radians(sp["apparent_zenith"].to_numpy())
    az = np.radians(sp["azimuth"].to_numpy())
    for col, face in {"poa_n_wm2": 0, "poa_e_wm2": 90, "poa_s_wm2": 180, "poa_w_wm2": 270}.items():
        cos_aoi = np.sin(z) * np.cos(az - np.radians(face))  # vertical surface
        ref = dni * np.maximum(cos_aoi, 0) + dhi / 2 + 0.2 * ghi / 2
        np.testing.assert_allclose(out[col].to_numpy(), ref, rtol=1e-9, err_msg=col)
    assert out.loc[t[0], "poa_e_wm2"] > out.loc[t[0], "poa_w_wm2"]  # 07:00: the sun is east
    assert out.loc[t[3], "poa_w_wm2"] > out.loc[t[3], "poa_e_wm2"]  # 16:00: the sun is west


def test_facade_irradiance_no_beam_with_sun_below_horizon():
    t = pd.DatetimeIndex(["2025-06-21 02:00"], tz="Asia/Seoul")
    out = facade_irradiance(t, [10.0], [500.0], [10.0], *SEOUL)
    assert np.allclose(out[["poa_n_wm2", "poa_e_wm2", "poa_s_wm2", "poa_w_wm2"]], 10 / 2 + 0.2 * 10 / 2)


# ---------------------------------------------------------------------------
# other sources
# ---------------------------------------------------------------------------

def test_epw_by_path_equals_the_named_source(tmyx):
    for src in (str(EPW), Path(EPW)):
        w = load_weather(src, step_min=5, start="2025-03-01", end="2025-03-02")
        # same rows and rules; the sun placed on a shorter array agrees to ~1e-7 relative
        pd.testing.assert_frame_equal(w, tmyx.loc[w.index[0]:w.index[-1]], check_freq=False,
                                      check_exact=False, atol=1e-6, rtol=1e-6)
        assert w.attrs["source"] == str(src)


@pytest.mark.parametrize("name", sorted(PVLIB_CLIMATES))
def test_pvlib_climate_by_name(name):
    w = load_weather(name, step_min=15, start="2025-06-21", end="2025-06-21")
    assert tuple(w.columns) == COLUMNS and len(w) == 96 and str(w.index.tz) == "Asia/Seoul"
    assert w.attrs["utc_offset_h"] < 0  # US files keep their local standard time as wall clock
    assert w.attrs["irradiance_interval"] == "ending"
    # so the sun is highest around local noon of that climate, not of Seoul
    noon = w["solar_zenith_deg"].idxmin()
    assert 11 <= noon.hour + noon.minute / 60 <= 14
    assert w["ghi_wm2"].max() > 100 and (w[["poa_n_wm2", "poa_s_wm2"]] >= 0).all().all()


def test_unknown_source_refused():
    with pytest.raises(ValueError, match="unknown weather source"):
        load_weather("atlantis")


# ---------------------------------------------------------------------------
# bad data: small modified copies of the real files
# ---------------------------------------------------------------------------

def _uci_copy(tmp_path, edit, start="2018-07-01", days=10):
    """Write `days` days of the UCI file from `start`, edited by `edit(df)`, into tmp_path."""
    raw = pd.read_csv(UCI, encoding="latin-1")
    date = pd.to_datetime(raw["Date"], format="%d/%m/%Y")
    t0 = pd.Timestamp(start)
    part = raw[(date >= t0) & (date < t0 + pd.Timedelta(days=days))].reset_index(drop=True)
    part = edit(part.copy())
    path = tmp_path / "seoul_copy.csv"
    part.to_csv(path, index=False, encoding="latin-1")
    return path


def _row_time(df, i):
    d = pd.to_datetime(df.loc[i, "Date"], format="%d/%m/%Y") + pd.Timedelta(hours=int(df.loc[i, "Hour"]))
    return d.strftime("%Y-%m-%d %H:%M")


def _assert_names(err, path, column, *timestamps):
    msg = str(err.value)
    assert str(path) in msg, msg
    assert column in msg, msg
    for t in timestamps:
        assert t in msg, msg


def test_rh_zero_run_too_long_refused(tmp_path):
    def edit(df):
        rows = slice(100, 104)  # 5 h of RH = 0, and a dew point above the dry bulb
        df.loc[rows, "Humidity(percentage)"] = 0
        df.loc[rows, "Dew point temperature(C)"] = df.loc[rows, "Temperature(C)"] + 5
        return df

    path = _uci_copy(tmp_path, edit)
    first = _row_time(pd.read_csv(path), 100)
    with pytest.raises(WeatherError, match="RH <= 0") as err:
        read_seoul_2018(path)
    _assert_names(err, path, "Humidity(percentage)", first)


def test_rh_zero_short_run_without_dew_point_interpolated(tmp_path, caplog):
    def edit(df):
        df.loc[[100, 101], "Humidity(percentage)"] = 0
        df.loc[[100, 101], "Dew point temperature(C)"] = df.loc[[100, 101], "Temperature(C)"] + 5
        return df

    path = _uci_copy(tmp_path, edit)
    raw = pd.read_csv(path)
    with caplog.at_level(logging.WARNING, logger="tescharge.weather"):
        h = read_seoul_2018(path)
    t = pd.DatetimeIndex([_row_time(raw, i) for i in (99, 100, 101, 102)], tz="Asia/Seoul")
    rh = h.loc[t, "rh_oa_pct"].to_numpy()
    np.testing.assert_allclose(rh[1:3], rh[0] + (rh[3] - rh[0]) * np.array([1, 2]) / 3, atol=1e-9)
    assert any("2 interpolated in time" in r.getMessage() for r in caplog.records)


def test_nan_run_refused_and_short_run_interpolated(tmp_path):
    def long(df):
        df.loc[50:54, "Temperature(C)"] = np.nan
        return df

    path = _uci_copy(tmp_path, long)
    with pytest.raises(WeatherError, match="NaN") as err:
        read_seoul_2018(path)
    raw = pd.read_csv(path)
    _assert_names(err, path, "Temperature(C)", _row_time(raw, 50), _row_time(raw, 54))

    def short(df):
        df.loc[50:51, "Temperature(C)"] = np.nan
        return df

    raw = pd.read_csv(_uci_copy(tmp_path, lambda d: d))
    h = read_seoul_2018(_uci_copy(tmp_path, short))
    t = pd.DatetimeIndex([_row_time(raw, i) for i in (49, 50, 51, 52)], tz="Asia/Seoul")
    v = h.loc[t, "t_oa_c"].to_numpy()
    np.testing.assert_allclose(v[1:3], v[0] + (v[3] - v[0]) * np.array([1, 2]) / 3, atol=1e-9)


def test_missing_hours_refused_and_short_gap_interpolated(tmp_path):
    raw = pd.read_csv(_uci_copy(tmp_path, lambda d: d))
    path = _uci_copy(tmp_path, lambda d: d.drop(index=range(60, 65)))  # 5 hours absent
    with pytest.raises(WeatherError, match="missing") as err:
        read_seoul_2018(path)
    _assert_names(err, path, "time index", _row_time(raw, 59), _row_time(raw, 65))

    h = read_seoul_2018(_uci_copy(tmp_path, lambda d: d.drop(index=[60, 61])))
    t = pd.DatetimeIndex([_row_time(raw, i) for i in (59, 60, 61, 62)], tz="Asia/Seoul")
    assert h.index.freq == "h" and t.isin(h.index).all()
    v = h.loc[t, "t_oa_c"].to_numpy()
    np.testing.assert_allclose(v[1:3], v[0] + (v[3] - v[0]) * np.array([1, 2]) / 3, atol=1e-9)


def test_fahrenheit_temperatures_refused(tmp_path):
    def edit(df):
        df["Temperature(C)"] = df["Temperature(C)"] * 9 / 5 + 32
        return df

    path = _uci_copy(tmp_path, edit)
    with pytest.raises(WeatherError, match="Fahrenheit") as err:
        read_seoul_2018(path)
    _assert_names(err, path, "Temperature(C)", _row_time(pd.read_csv(path), 0))


def test_fraction_rh_refused(tmp_path):
    def edit(df):
        df["Humidity(percentage)"] = df["Humidity(percentage)"] / 100
        return df

    path = _uci_copy(tmp_path, edit)
    with pytest.raises(WeatherError, match="fraction") as err:
        read_seoul_2018(path)
    _assert_names(err, path, "Humidity(percentage)", _row_time(pd.read_csv(path), 0))


def test_non_monotonic_index_refused(tmp_path):
    def edit(df):
        df.iloc[[30, 31]] = df.iloc[[31, 30]].to_numpy()
        return df

    raw = pd.read_csv(_uci_copy(tmp_path, lambda d: d))
    path = _uci_copy(tmp_path, edit)
    with pytest.raises(WeatherError, match="not monotonic") as err:
        read_seoul_2018(path)
    _assert_names(err, path, "time index", _row_time(raw, 31), _row_time(raw, 30))


def test_duplicated_index_refused(tmp_path):
    def edit(df):
        df.iloc[31] = df.iloc[30].to_numpy()
        return df

    raw = pd.read_csv(_uci_copy(tmp_path, lambda d: d))
    path = _uci_copy(tmp_path, edit)
    with pytest.raises(WeatherError, match="duplicated") as err:
        read_seoul_2018(path)
    _assert_names(err, path, "time index", _row_time(raw, 30))


# EPW copies: the header and one month of rows, fields edited in place.
_EPW_FIELD = {"dry_bulb": 6, "dew_point": 7, "rh": 8, "pressure": 9, "ghi": 13, "wind": 21}


def _epw_copy(tmp_path, edit, month=7):
    lines = EPW.read_text(encoding="latin-1").splitlines(keepends=True)
    head, body = lines[:8], lines[8:]
    rows = [ln.split(",") for ln in body if int(ln.split(",")[1]) == month]
    rows = edit(rows)
    path = tmp_path / "seoul_copy.epw"
    path.write_text("".join(head) + "".join(",".join(r) for r in rows), encoding="latin-1")
    return path


def _epw_time(row):
    """The instant of an EPW row mapped to 2025 (hour h of the day is h:00)."""
    t = pd.Timestamp(year=2025, month=int(row[1]), day=int(row[2])) + pd.Timedelta(hours=int(row[3]))
    return t.strftime("%Y-%m-%d %H:%M")


def test_epw_copy_loads_by_path(tmp_path):
    path = _epw_copy(tmp_path, lambda r: r)
    w = load_weather(path, step_min=10, start="2025-07-10", end="2025-07-12")
    assert len(w) == 3 * 144 and w.attrs["irradiance_interval"] == "centred"
    with pytest.raises(WeatherError, match="2025-07-01 00:00 to 2025-08-01 00:00"):
        load_weather(path, start="2025-08-01")


def test_epw_duplicated_row_refused(tmp_path):
    path = _epw_copy(tmp_path, lambda r: r[:100] + [r[99]] + r[100:])
    with pytest.raises(WeatherError, match="duplicated") as err:
        read_epw(path)
    _assert_names(err, path, "time index", _epw_time(path.read_text().splitlines()[8 + 99].split(",")))


def test_epw_missing_hours_refused(tmp_path):
    full = _epw_copy(tmp_path, lambda r: r).read_text().splitlines()[8:]
    before, after = _epw_time(full[199].split(",")), _epw_time(full[205].split(","))
    path = _epw_copy(tmp_path, lambda r: r[:200] + r[205:])  # 5 hours absent
    with pytest.raises(WeatherError, match="5 hours missing") as err:
        read_epw(path)
    _assert_names(err, path, "time index", before, after)


def test_epw_missing_marker_interpolated(tmp_path):
    def edit(rows):
        for r in rows[300:302]:
            r[_EPW_FIELD["dry_bulb"]] = "99.9"  # the EPW "missing" marker
        return rows

    path = _epw_copy(tmp_path, edit)
    h, _ = read_epw(path)
    body = path.read_text().splitlines()[8:]
    t = pd.DatetimeIndex([_epw_time(body[i].split(",")) for i in (299, 300, 301, 302)], tz="Asia/Seoul")
    v = h.loc[t, "t_oa_c"].to_numpy()
    np.testing.assert_allclose(v[1:3], v[0] + (v[3] - v[0]) * np.array([1, 2]) / 3, atol=1e-9)


@pytest.mark.parametrize("field, value, column, what", [
    ("pressure", "50000", "Atmospheric Station Pressure", "impossible"),
    ("ghi", "-50", "Global Horizontal Radiation", "impossible"),
    ("dry_bulb", "75.0", "Dry Bulb Temperature", "impossible"),
    ("wind", "-3.0", "Wind Speed", "impossible"),
])
def test_epw_impossible_values_refused(tmp_path, field, value, column, what):
    def edit(rows):
        rows[400][_EPW_FIELD[field]] = value
        return rows

    path = _epw_copy(tmp_path, edit)
    row = path.read_text().splitlines()[8 + 400].split(",")
    with pytest.raises(WeatherError, match=what) as err:
        read_epw(path)
    _assert_names(err, path, column, _epw_time(row), f"= {float(value):g}")


def test_validate_hourly_on_a_frame():
    idx = pd.date_range("2025-07-01", periods=48, freq="h", tz="Asia/Seoul")
    df = pd.DataFrame({"t_oa_c": np.linspace(20, 30, 48), "ghi_wm2": np.r_[[-2.0], np.zeros(47)]},
                      index=idx)
    out = validate_hourly(df, file="frame")
    assert out.loc[idx[0], "ghi_wm2"] == 0.0  # sensor noise in [-5, 0) set to 0
    bad = df.copy()
    bad.loc[idx[5], "ghi_wm2"] = -20.0
    with pytest.raises(WeatherError, match="2025-07-01 05:00"):
        validate_hourly(bad, file="frame")
    with pytest.raises(WeatherError, match="no time zone"):
        validate_hourly(df.tz_localize(None), file="frame")


def test_site_flags_sunshine_at_night_and_a_foreign_pressure(tmp_path):
    """Values possible somewhere but not at the file's site are flagged (kept, warned, in attrs["flags"])."""
    lines = Path(EPW).read_text().splitlines()
    first = next(i for i, line in enumerate(lines) if line[:4].isdigit())
    out = []
    for i, line in enumerate(lines):
        f = line.split(",")
        if i >= first and f[1] == "7" and f[2] == "15" and f[3] in ("2", "3"):  # 01-03 h of 15 July
            f[13] = "400"  # global horizontal radiation at night
        if i >= first and f[1] == "7" and f[2] == "16":
            f[9] = "88000"  # the pressure of a site 1.1 km up, at a site of 87 m
        out.append(",".join(f))
    path = tmp_path / "site.epw"
    path.write_text("\n".join(out) + "\n")
    w = load_weather(path, start="2025-07-14", end="2025-07-17")
    flags = " ".join(w.attrs["flags"])
    assert "extraterrestrial" in flags and "2025-07-15 0" in flags and "standard atmosphere" in flags
    assert not load_weather("seoul-tmyx", start="2025-07-14", end="2025-07-17").attrs["flags"]

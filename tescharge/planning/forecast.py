r"""A day's forecast inputs, from the weather file and the building's schedule.

:func:`forecast_day_frame` builds, for one calendar day, exactly the columns that
:func:`tescharge.formulation.fixed.day_profiles` reads as forecast: the zone-load
model's inputs (:data:`tescharge.surrogates.zone_load.INPUT_COLUMNS`: ``t_set_c,
fan_on, t_oa_c, poa_n_wm2, poa_e_wm2, poa_s_wm2, poa_w_wm2``) and the humidity model's
(``rh_oa_pct, p_oa_pa``), without running the emulator, for any day of the weather
file (not only the emulated summer).

How the emulator's BAS frame gets them, and what is done here
--------------------------------------------------------------
The emulator runs on the weather at its 1-min step (:func:`tescharge.weather.load_weather`)
and writes 5-min BAS points labelled at the start of their interval
(:func:`tescharge.emulator.bas.bas_frame`):

* ``rh_oa_pct, p_oa_pa`` and the façade irradiance ``poa_*_wm2``: the plain mean of the
  five 1-min weather values (:func:`~tescharge.emulator.bas.block_mean`) — reproduced
  here with the same function on the same 1-min weather, so they agree to round-off;
* ``t_oa_c``: the outdoor sensor, the mean of the middle three of five noisy 1-min samples
  (noise :attr:`BASConfig.noise_t_k`, 0.1 K). The forecast is the noise-free 5-min mean of
  the weather, which is what a weather forecast would be; it differs from the BAS point by
  the sensor noise only (standard deviation about 0.06 K);
* ``t_set_c``: the occupied zone setpoint, constant (:attr:`ControlConfig.setpoint_c`,
  26 °C) — the trimmed mean of a constant is that constant;
* ``fan_on``: the AHU schedule (:func:`tescharge.emulator.schedule.ahu_on` on Korean working
  days, :func:`~tescharge.emulator.schedule.working_days`, between
  :attr:`ControlConfig.start_hour` and :attr:`ControlConfig.stop_hour`), 3-of-5 majority
  of the 1-min signal (:func:`~tescharge.emulator.bas.majority_vote`), as in the BAS.

Forecast error models (:data:`FORECAST_ERRORS`)
-----------------------------------------------
``"perfect"``: the weather itself. ``"realistic"``: a seeded day-ahead error, drawn
independently for every (``seed``, date):

* outdoor temperature: a zero-mean stationary AR(1) process at hourly nodes
  00:00 ... 24:00 of the day,

  .. math:: e_{h+1} = \rho\,e_h + \sqrt{1 - \rho^2}\,\sigma\,\varepsilon_h,
            \qquad e_0 \sim N(0, \sigma^2),\; \varepsilon_h \sim N(0, 1),

  with :data:`T_OA_ERROR_SD_K` and :data:`T_OA_ERROR_RHO_1H`, linearly interpolated to the
  5-min steps (which lowers the standard deviation between nodes by at most
  :math:`\sqrt{(1+\rho)/2}`, 2.5 % for :math:`\rho = 0.9`);
* dew point: a second, independent AR(1) of the same form (:data:`T_DP_ERROR_SD_K`,
  :data:`T_DP_ERROR_RHO_1H`); ``rh_oa_pct`` is recomputed from the perturbed temperature and
  dew point, :math:`RH' = 100\,e_s(T_d + e_d)/e_s(T + e_T)`, clipped to 1-100 %, with the
  dew point of the weather's (T, RH) by the same Magnus/Bolton form
  (:func:`tescharge.psychrometrics.dew_point_from_humidity_ratio_c`, its exact inverse);
  a temperature error alone therefore moves RH the way a forecast does (moisture content
  kept), and the dew-point error adds an error in the moisture content itself;
* façade irradiance: all four ``poa_*_wm2`` multiplied by one day-level lognormal factor
  :math:`\exp(\sigma z - \sigma^2/2)`, :math:`z \sim N(0, 1)`, of mean 1
  (:data:`IRRADIANCE_LOG_SD`), for the cloudiness of the day being mis-forecast;
* ``p_oa_pa`` (its errors matter to nothing downstream), ``t_set_c`` and ``fan_on`` (the
  building's own schedule, known) are not perturbed.
"""
from __future__ import annotations

import datetime as _dt

import numpy as np
import pandas as pd

from .. import TIMEZONE
from .. import psychrometrics as psy
from ..errors import InputError, TeschargeError

FORECAST_ERRORS = ("perfect", "realistic")
"""The forecast error models of :func:`forecast_day_frame`."""

COLUMNS = ("t_set_c", "fan_on", "t_oa_c", "poa_n_wm2", "poa_e_wm2", "poa_s_wm2", "poa_w_wm2",
           "rh_oa_pct", "p_oa_pa")
"""The forecast frame's columns: the zone-load model's inputs, then the humidity model's other two."""

FACADE_COLUMNS = ("poa_n_wm2", "poa_e_wm2", "poa_s_wm2", "poa_w_wm2")
"""Façade plane-of-array irradiance columns [W/m2]."""

T_OA_ERROR_SD_K = 1.7
"""Standard deviation of the day-ahead outdoor (2-m) temperature error [K]. Operational
global NWP verified against surface stations (e.g. ECMWF's annual evaluation reports,
Haiden et al., Tech. Memo. series) puts the day-1 RMSE of 2-m temperature over mid-latitude
land at roughly 1.5-2 K; 1.7 K is the middle of that range, unbiased."""

T_OA_ERROR_RHO_1H = 0.9
"""Lag-1 h autocorrelation of the temperature error [-]. Day-ahead errors come mostly from
misplaced synoptic and cloud features and persist for hours: 0.9 per hour is an e-folding
time of about 9.5 h, so one forecast errs in the same direction for much of the day."""

T_DP_ERROR_SD_K = 1.2
"""Standard deviation of the dew-point error [K], independent of the temperature error and
smaller than it: the temperature error alone already moves the RH by about 10 % points at
Seoul summer conditions (moisture content kept); this one adds the moisture-content error."""

T_DP_ERROR_RHO_1H = 0.9
"""Lag-1 h autocorrelation of the dew-point error [-] (as the temperature's)."""

IRRADIANCE_LOG_SD = 0.3
"""Standard deviation of the log of the day-level irradiance factor [-]. Day-ahead NWP
forecasts of daily global irradiation err by some 20-40 % (RMSE relative to the mean) in
cloudy mid-latitude climates (e.g. Lorenz et al. 2009, IEEE JSTARS 2(1); Perez et al. 2013,
Solar Energy 94); 0.3 suits Seoul's monsoon summer. The factor has mean 1."""

RH_CLIP_PCT = (1.0, 100.0)
"""Range the perturbed outdoor RH is clipped to [%]."""


def _parse_date(date) -> _dt.date:
    """The calendar day (Asia/Seoul) of ``date``: a date, a datetime/Timestamp (tz-aware ones are
    converted to Asia/Seoul first) or a parsable string."""
    if isinstance(date, _dt.date) and not isinstance(date, _dt.datetime):
        return date
    if date is None or isinstance(date, bool) or not isinstance(date, (str, _dt.datetime, np.datetime64)):
        raise InputError(f"forecast_day_frame: date {date!r} is not a date (give e.g. '2025-07-15')")
    try:
        ts = pd.Timestamp(date)
    except (ValueError, TypeError) as exc:
        raise InputError(f"forecast_day_frame: date {date!r} cannot be parsed as a date ({exc})") from None
    if ts is pd.NaT:
        raise InputError(f"forecast_day_frame: date {date!r} cannot be parsed as a date")
    if ts.tzinfo is not None:
        ts = ts.tz_convert(TIMEZONE)
    return ts.date()


def ar1_hourly(rng: np.random.Generator, n_hours: int, sd: float, rho: float) -> np.ndarray:
    r"""A zero-mean stationary AR(1) series at ``n_hours + 1`` hourly nodes.

    Parameters
    ----------
    rng : numpy.random.Generator
    n_hours : int
        Hours covered; the nodes are at 0, 1, ..., ``n_hours`` h.
    sd : float
        Marginal standard deviation :math:`\sigma` [unit of the series].
    rho : float
        Lag-1 autocorrelation :math:`\rho` [-], in [0, 1).

    Returns
    -------
    ndarray (n_hours + 1,)
        :math:`e_0 \sim N(0, \sigma^2)`, :math:`e_{h+1} = \rho e_h + \sqrt{1-\rho^2}\,\sigma\,\varepsilon_h`.
    """
    if not 0.0 <= rho < 1.0 or sd < 0:
        raise InputError(f"ar1_hourly: need sd >= 0 and 0 <= rho < 1, got sd={sd}, rho={rho}")
    z = rng.standard_normal(n_hours + 1)
    e = np.empty(n_hours + 1)
    e[0] = sd * z[0]
    innov = np.sqrt(1.0 - rho * rho) * sd
    for h in range(n_hours):
        e[h + 1] = rho * e[h] + innov * z[h + 1]
    return e


def _perfect(day: _dt.date, weather: str) -> pd.DataFrame:
    from ..emulator.bas import block_mean, majority_vote
    from ..emulator.config import BuildingConfig
    from ..emulator.schedule import ahu_on, working_days
    from ..weather import WeatherPeriodError, load_weather

    cfg = BuildingConfig()
    step_min = cfg.step_s / 60.0
    block = round(cfg.bas.output_step_min * 60 / cfg.step_s)
    try:
        w = load_weather(weather, step_min=int(step_min), start=str(day), end=str(day))
    except WeatherPeriodError as exc:
        raise InputError(f"forecast_day_frame: date {day.isoformat()} is outside the weather {weather!r}: "
                         f"{exc}") from None
    idx = w.index
    fan = ahu_on(idx, working_days(idx), cfg.control.start_hour, cfg.control.stop_hour)
    index = pd.DatetimeIndex(idx[::block], freq=f"{cfg.bas.output_step_min}min", name="time")
    cols = {
        "t_set_c": np.full(len(index), float(cfg.control.setpoint_c)),
        "fan_on": majority_vote(fan, block),
    }
    for c in ("t_oa_c",) + FACADE_COLUMNS + ("rh_oa_pct", "p_oa_pa"):
        cols[c] = block_mean(w[c].to_numpy(float), block)
    return pd.DataFrame(cols, index=index)[list(COLUMNS)]


def _realistic(frame: pd.DataFrame, day: _dt.date, seed: int) -> pd.DataFrame:
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), day.toordinal()]))
    hours = 24
    e_t = ar1_hourly(rng, hours, T_OA_ERROR_SD_K, T_OA_ERROR_RHO_1H)
    e_d = ar1_hourly(rng, hours, T_DP_ERROR_SD_K, T_DP_ERROR_RHO_1H)
    z_irr = rng.standard_normal()
    t_h = (frame.index - frame.index[0]) / pd.Timedelta(hours=1)
    t_h = np.asarray(t_h, float)
    nodes = np.arange(hours + 1, dtype=float)
    err_t = np.interp(t_h, nodes, e_t)
    err_d = np.interp(t_h, nodes, e_d)
    out = frame.copy()
    t = frame["t_oa_c"].to_numpy(float)
    rh = frame["rh_oa_pct"].to_numpy(float)
    p = frame["p_oa_pa"].to_numpy(float)
    t_dp = psy.dew_point_from_humidity_ratio_c(psy.humidity_ratio(t, np.clip(rh, *RH_CLIP_PCT), p), p)
    t_new = t + err_t
    rh_new = 100.0 * psy.saturation_vapor_pressure_pa(t_dp + err_d) / psy.saturation_vapor_pressure_pa(t_new)
    out["t_oa_c"] = t_new
    out["rh_oa_pct"] = np.clip(rh_new, *RH_CLIP_PCT)
    factor = float(np.exp(IRRADIANCE_LOG_SD * z_irr - 0.5 * IRRADIANCE_LOG_SD ** 2))
    for c in FACADE_COLUMNS:
        out[c] = frame[c].to_numpy(float) * factor
    out.attrs["irradiance_factor"] = factor
    return out


def perturbed_frame(frame: pd.DataFrame, seed: int) -> pd.DataFrame:
    """A forecast frame with one more draw of the realistic day-ahead error on top (the robust mode's scenarios).

    The realistic error model of the module docstring, applied to ``frame`` itself rather than to the weather:
    around the plan's own forecast, not around the truth, so a scenario knows no more of the day than the
    forecast does. The draw is fixed by ``(seed, the frame's date)``.

    Parameters
    ----------
    frame : DataFrame
        A :func:`forecast_day_frame` output (one calendar day).
    seed : int
        A non-negative integer.
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InputError(f"perturbed_frame: seed must be a non-negative integer, got {seed!r}")
    day = pd.Timestamp(frame.index[0]).date()
    out = _realistic(frame, day, int(seed))
    out.attrs.update(frame.attrs)
    out.attrs["scenario_seed"] = int(seed)
    return out


def forecast_day_frame(date, weather: str = "seoul-tmyx", *, error: str = "perfect", seed: int = 0,
                       plate=None) -> pd.DataFrame:
    """One calendar day's forecast inputs at the BAS step, from the weather and the building's schedule.

    Parameters
    ----------
    date : str, date or Timestamp
        The day (Asia/Seoul wall clock; a tz-aware Timestamp is converted first, a time of day
        is ignored). Any day of the weather file.
    weather : str
        A :func:`tescharge.weather.load_weather` source (default the Seoul typical year, which
        serves any year).
    error : {"perfect", "realistic"}
        ``"perfect"``: the weather itself; ``"realistic"``: with the seeded day-ahead errors of
        the module docstring (:data:`T_OA_ERROR_SD_K`, :data:`T_DP_ERROR_SD_K`,
        :data:`IRRADIANCE_LOG_SD`).
    seed : int
        Seed of the realistic error (a non-negative integer); with the date it fixes the
        draw, so the same ``(seed, date)`` gives the same forecast and different dates are
        independent. Unused for ``"perfect"``.
    plate : Nameplate, optional
        A building's nameplate whose schedule (occupied hours, setpoint, holidays) replaces the
        virtual building's (:func:`schedule_frame`).

    Returns
    -------
    DataFrame
        288 rows at 5 min from 00:00 to 23:55 (tz-aware ``Asia/Seoul`` index named ``time``,
        labels at the start of each interval) and the columns :data:`COLUMNS`:
        ``t_set_c`` [°C], ``fan_on`` [0/1, int8], ``t_oa_c`` [°C], ``poa_n_wm2``,
        ``poa_e_wm2``, ``poa_s_wm2``, ``poa_w_wm2`` [W/m2], ``rh_oa_pct`` [%], ``p_oa_pa`` [Pa].
        ``attrs``: ``date``, ``weather``, ``error``, ``seed`` (and ``irradiance_factor`` [-]
        for ``"realistic"``).

    Raises
    ------
    ValueError
        An unknown ``error``; a ``date`` that cannot be parsed, or outside the weather file's
        period (the message names the date and the available period); a bad ``seed``.
    """
    if error not in FORECAST_ERRORS:
        raise InputError(f"forecast_day_frame: unknown error {error!r}; choose one of {FORECAST_ERRORS}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InputError(f"forecast_day_frame: seed must be a non-negative integer, got {seed!r}")
    day = _parse_date(date)
    frame = _perfect(day, weather)
    if plate is not None:
        frame[["t_set_c", "fan_on"]] = schedule_frame(frame.index, plate)[["t_set_c", "fan_on"]]
    if error == "realistic":
        frame = _realistic(frame, day, int(seed))
    frame.attrs.update({"date": day.isoformat(), "weather": str(weather), "error": error, "seed": int(seed)})
    return frame


# ---------------------------------------------------------------------------------------------
# a forecast file
# ---------------------------------------------------------------------------------------------
FORECAST_FILE_COLUMNS = {
    "time": "ISO 8601 with UTC offset, e.g. 2026-07-15T13:00:00+09:00; the start of the value's interval",
    "t_oa_c": "outdoor dry bulb [°C], required",
    "rh_oa_pct": "outdoor relative humidity [%], or t_dp_c",
    "t_dp_c": "outdoor dew point [°C], or rh_oa_pct",
    "ghi_wm2": "global horizontal irradiance [W/m2], mean over the interval starting at time, required",
    "p_oa_pa": "outdoor pressure [Pa], optional (default: standard atmosphere at the site's altitude)",
}
"""The columns of a day-ahead forecast file (``tescharge plan --forecast FILE``): hourly or finer, regular."""


class ForecastError(TeschargeError, ValueError):
    """A forecast file that cannot be planned from; the message names the file, column and rows."""


def read_forecast(path, plate=None) -> pd.DataFrame:
    """A day-ahead forecast file (:data:`FORECAST_FILE_COLUMNS`) on the 5-min BAS grid.

    States (temperature, humidity, pressure) are interpolated linearly between the file's instants (the last
    value held for its own interval); the irradiance is the file's interval mean, spread evenly over the
    interval's 5-min steps, and the façade irradiance follows from it at the site of ``plate``
    (:func:`tescharge.weather.facade_from_ghi`). RH from a dew point by the Magnus form of
    :mod:`tescharge.psychrometrics`.

    Parameters
    ----------
    path : path or DataFrame
        The CSV file (or a frame with the same columns).
    plate : Nameplate, optional
        The building (site, schedule); default the virtual building's.

    Returns
    -------
    DataFrame
        Columns ``t_oa_c, rh_oa_pct, p_oa_pa`` and the façade irradiance ``poa_*_wm2`` on a regular 5-min
        Asia/Seoul index over the file's span.

    Raises
    ------
    ForecastError
        A missing file or column, text in numbers, naive or repeated times, a step longer than an hour or
        irregular, values outside physical ranges.
    """
    import pvlib

    from ..weather import facade_from_ghi
    from .nameplate import load_nameplate

    plate = plate or load_nameplate()
    if isinstance(path, pd.DataFrame):
        raw, name = path.copy(), path.attrs.get("file", "<forecast frame>")
    else:
        name = str(path)
        try:
            raw = pd.read_csv(path)
        except FileNotFoundError:
            raise ForecastError(f"forecast file not found: {path}") from None
        except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
            raise ForecastError(f"{path}: not a CSV file ({type(exc).__name__}: {exc})") from None
    need = ["time", "t_oa_c", "ghi_wm2"]
    missing = [c for c in need if c not in raw.columns]
    if "rh_oa_pct" not in raw.columns and "t_dp_c" not in raw.columns:
        missing.append("rh_oa_pct or t_dp_c")
    if missing:
        raise ForecastError(f"{name}: missing column(s) {missing}; a forecast file has "
                            + ", ".join(f"{k} ({v})" for k, v in FORECAST_FILE_COLUMNS.items()))
    if not len(raw):
        raise ForecastError(f"{name}: no data rows")
    try:
        t = pd.to_datetime(raw["time"], format="ISO8601", utc=False)
        idx = pd.DatetimeIndex(t)
    except (ValueError, TypeError):
        bad = pd.to_datetime(raw["time"], errors="coerce", utc=True, format="ISO8601").isna().to_numpy()
        row = int(np.flatnonzero(bad)[0]) if bad.any() else 0
        raise ForecastError(f"{name}: column 'time' row {row + 2}: {raw['time'].iloc[row]!r} is not an ISO 8601 time "
                            f"with a UTC offset (all rows must carry the same offset, e.g. +09:00)") from None
    if idx.tz is None:
        raise ForecastError(f"{name}: column 'time' has no UTC offset (e.g. 2026-07-15T13:00:00+09:00): the hours "
                            f"would be ambiguous")
    idx = idx.tz_convert(TIMEZONE)
    if idx.has_duplicates:
        raise ForecastError(f"{name}: column 'time' repeats {idx[idx.duplicated()][0]}")
    if not idx.is_monotonic_increasing:
        raise ForecastError(f"{name}: column 'time' is not in increasing order")
    cols = {}
    ranges = {"t_oa_c": (-40.0, 55.0), "rh_oa_pct": (0.0, 100.0), "t_dp_c": (-60.0, 40.0),
              "ghi_wm2": (0.0, 1500.0), "p_oa_pa": (60000.0, 110000.0)}
    for c, (lo, hi) in ranges.items():
        if c not in raw.columns:
            continue
        v = pd.to_numeric(raw[c], errors="coerce")
        bad = v.isna().to_numpy()
        if bad.any():
            row = int(np.flatnonzero(bad)[0])
            raise ForecastError(f"{name}: column '{c}' row {row + 2}: {raw[c].iloc[row]!r} is not a number")
        out = (v < lo) | (v > hi)
        if out.any():
            row = int(np.flatnonzero(out.to_numpy())[0])
            raise ForecastError(f"{name}: column '{c}' row {row + 2}: {v.iloc[row]:g} lies outside [{lo:g}, {hi:g}]")
        cols[c] = v.to_numpy(float)
    step = (idx[1:] - idx[:-1]) / pd.Timedelta(minutes=1) if len(idx) > 1 else np.array([60.0])
    step_min = float(np.min(step))
    if len(idx) > 1 and (np.ptp(step) > 1e-9 or step_min > 60 or 60 % step_min or step_min % 5):
        raise ForecastError(f"{name}: the time step must be regular, a multiple of 5 min and at most 60 min "
                            f"(found steps of {sorted(set(np.round(step, 3)))[:5]} min)")
    grid = pd.date_range(idx[0], idx[-1] + pd.Timedelta(minutes=step_min), freq="5min", inclusive="left",
                         name="time")
    x, xg = (np.asarray((i - idx[0]) / pd.Timedelta(seconds=1), float) for i in (idx, grid))
    frame = pd.DataFrame(index=grid)
    frame["t_oa_c"] = np.interp(xg, x, cols["t_oa_c"])
    p = np.interp(xg, x, cols["p_oa_pa"]) if "p_oa_pa" in cols else \
        np.full(len(grid), float(pvlib.atmosphere.alt2pres(plate.altitude_m)))
    frame["p_oa_pa"] = p
    if "rh_oa_pct" in cols:
        frame["rh_oa_pct"] = np.interp(xg, x, cols["rh_oa_pct"])
    else:
        t_dp = np.minimum(np.interp(xg, x, cols["t_dp_c"]), frame["t_oa_c"].to_numpy())
        frame["rh_oa_pct"] = np.clip(100.0 * psy.saturation_vapor_pressure_pa(t_dp)
                                     / psy.saturation_vapor_pressure_pa(frame["t_oa_c"].to_numpy()), *RH_CLIP_PCT)
    ghi = pd.Series(cols["ghi_wm2"], index=idx).reindex(grid, method="ffill").to_numpy(float)
    poa = facade_from_ghi(pd.DatetimeIndex(grid, freq="5min"), ghi, plate.latitude_deg, plate.longitude_deg,
                          plate.altitude_m)
    for c in FACADE_COLUMNS:
        frame[c] = poa[c].to_numpy(float)
    frame.attrs["file"] = name
    return frame


def schedule_frame(index: pd.DatetimeIndex, plate=None) -> pd.DataFrame:
    """The building's own schedule on a 5-min index: ``t_set_c`` [°C] and ``fan_on`` [0/1] (working days of
    the nameplate's country between its occupied hours)."""
    from ..emulator.schedule import ahu_on, working_days
    from .nameplate import load_nameplate

    plate = plate or load_nameplate()
    fan = ahu_on(index, working_days(index, plate.holidays), plate.occupied_start_hour, plate.occupied_stop_hour)
    return pd.DataFrame({"t_set_c": np.full(len(index), float(plate.setpoint_c)),
                         "fan_on": np.asarray(fan, np.int8)}, index=index)


def forecast_day_from_file(forecast, date, plate=None) -> pd.DataFrame:
    """One calendar day of a forecast file (:func:`read_forecast`) as :func:`forecast_day_frame` gives it.

    Raises
    ------
    ForecastError
        The file does not cover the whole day (00:00 to 24:00, Asia/Seoul).
    """
    frame = forecast if isinstance(forecast, pd.DataFrame) and "poa_n_wm2" in forecast.columns \
        else read_forecast(forecast, plate)
    day = _parse_date(date)
    start = pd.Timestamp(day).tz_localize(TIMEZONE)
    index = pd.date_range(start, start + pd.Timedelta(days=1), freq="5min", inclusive="left", name="time")
    if index[0] < frame.index[0] or index[-1] > frame.index[-1]:
        raise ForecastError(f"{frame.attrs.get('file', '<forecast>')}: covers {frame.index[0]} to "
                            f"{frame.index[-1]}, not the whole of {day} (00:00-24:00 Asia/Seoul)")
    out = frame.reindex(index)
    out = pd.concat([schedule_frame(index, plate), out], axis=1)[list(COLUMNS)]
    out.index = pd.DatetimeIndex(out.index, freq="5min", name="time")
    out.attrs.update({"date": day.isoformat(), "weather": frame.attrs.get("file", "<forecast>"), "error": "file",
                      "seed": 0})
    return out

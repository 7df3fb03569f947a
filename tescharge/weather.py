"""Outdoor weather for the virtual building: read, validate, resample.

The emulator needs the outdoor state (dry bulb, humidity, pressure, wind) and
the solar irradiance on the roof and on the four façades of a Seoul office
building at its own time step.  This module turns an hourly weather file into
that, in one call::

    from tescharge.weather import load_weather
    w = load_weather("seoul-tmyx", step_min=5, start="2025-07-01", end="2025-08-31")

Conventions
-----------
Every frame returned by this module uses the same column names, units last:

=====================  ==========================================================
``t_oa_c``             outdoor dry-bulb temperature [C]
``rh_oa_pct``          outdoor relative humidity [%]
``t_dp_oa_c``          outdoor dew-point temperature [C]
``p_oa_pa``            outdoor air pressure [Pa]
``wind_ms``            wind speed [m/s]
``ghi_wm2``            global horizontal irradiance [W/m^2]
``dni_wm2``            direct normal irradiance [W/m^2]
``dhi_wm2``            diffuse horizontal irradiance [W/m^2]
``poa_n_wm2`` ...      global irradiance on vertical façades facing N, E, S, W [W/m^2]
``solar_zenith_deg``   apparent (refraction-corrected) solar zenith [degrees]
``solar_azimuth_deg``  solar azimuth, clockwise from north [degrees]
=====================  ==========================================================

Time labels, which differ between files and are the usual source of a one-hour
error, are resolved once, here:

* EPW, TMY3 and TMY2 files label each row with the END of its hour (hour 1 is
  00:00-01:00).  The states of a row (temperature, humidity, pressure, wind)
  are the values at that instant.  ``pvlib.iotools.read_epw`` (0.16) indexes
  the row at hour - 1 and ``read_tmy3`` at the hour itself; this module reads
  the file's own month/day/hour fields and relies on neither.
* Which hour a row's *radiation* describes is read from the file's own
  extraterrestrial column, computed by the tool that wrote the file for the
  same interval: the pvlib TMY3/TMY2 files follow the convention (the hour
  ending at the label, mean absolute error 2-9 W/m^2), the Seoul TMYx file
  does not: its radiation is for the hour CENTRED on the label (h-0.5 to
  h+0.5; 6 W/m^2 against 80 W/m^2).  See :func:`read_epw`.
* The UCI Seoul 2018 file labels rows with the hour of the day 0-23.  Its
  states are taken at that instant.  Its solar radiation is the energy of the
  hour ENDING at the label: read so, no hour has radiation while the sun is
  below the horizon for all of it, whereas reading the label as the start of
  the hour gives 228 such hours.  See :func:`read_seoul_2018`.
* Frames returned by the readers (hourly) and by :func:`load_weather` (at the
  time step) are labelled at the START of each step: states are the values
  at that instant, irradiance is the mean over the step that starts there,
  and the solar angles are those of the middle of the step.

Data credits are in ``tescharge/data/README.md`` and in ``df.attrs["credit"]``.
"""

from __future__ import annotations

import datetime as _dt
import functools
import io
import logging
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import pvlib

from .errors import InputError, MissingFileError, TeschargeError

__all__ = [
    "COLUMNS",
    "HOURLY_COLUMNS",
    "PVLIB_CLIMATES",
    "SOURCES",
    "WeatherError",
    "facade_irradiance",
    "load_weather",
    "read_epw",
    "read_seoul_2018",
    "resample_hourly",
    "spread_hourly_mean",
    "validate_hourly",
]

logger = logging.getLogger("tescharge.weather")

TIMEZONE = "Asia/Seoul"
DATA_DIR = Path(__file__).resolve().parent / "data" / "weather"

SOURCES = ("seoul-tmyx", "seoul-2018")
"""Named Seoul sources; :data:`PVLIB_CLIMATES` names and EPW paths also work."""

SEOUL_TMYX_FILE = DATA_DIR / "KOR_SO_Seoul.WS.471080_TMYx.2007-2021.epw"
SEOUL_2018_FILE = DATA_DIR / "seoul_2018_hourly_uci.csv"

SEOUL_SITE = {"latitude": 37.5714, "longitude": 126.9658, "altitude_m": 87.0}
"""Seoul weather station (WMO 471080): latitude [deg N], longitude [deg E], altitude [m]."""

CREDITS = {
    "seoul-tmyx": (
        "Seoul.WS (WMO 471080) TMYx 2007-2021 typical year, Climate.OneBuilding.org, "
        "derived from NCEI ISD (Integrated Surface Database) and ERA5."
    ),
    "seoul-2018": (
        "Seoul hourly weather 2017-12-01 to 2018-11-30 from the 'Seoul Bike Sharing Demand' "
        "data set (V E Sathishkumar, Jangwoo Park, Yongyun Cho), UCI Machine Learning "
        "Repository (Dua & Graff), CC BY 4.0."
    ),
}

STATE_COLUMNS = ("t_oa_c", "rh_oa_pct", "t_dp_oa_c", "p_oa_pa", "wind_ms")
IRRADIANCE_COLUMNS = ("ghi_wm2", "dni_wm2", "dhi_wm2")
HOURLY_COLUMNS = STATE_COLUMNS + IRRADIANCE_COLUMNS
FACADE_AZIMUTHS = {"poa_n_wm2": 0.0, "poa_e_wm2": 90.0, "poa_s_wm2": 180.0, "poa_w_wm2": 270.0}
"""Façade column -> azimuth of the outward normal, clockwise from north [degrees]."""
SOLAR_COLUMNS = ("solar_zenith_deg", "solar_azimuth_deg")
COLUMNS = HOURLY_COLUMNS + tuple(FACADE_AZIMUTHS) + SOLAR_COLUMNS
"""Columns of :func:`load_weather`, in order."""

MAX_GAP_H = 3
"""Longest run of missing or invalid hours that is repaired [h]; longer runs are refused."""
ALBEDO = 0.2
"""Ground albedo in front of the façades [-]."""
CLEARSKY_FLOOR_WM2 = 10.0
"""Added to clear-sky GHI in the spreading weights [W/m^2]; see :func:`resample_hourly`."""
LINKE_TURBIDITY = 3.0
"""Linke turbidity of the clear sky that shapes irradiance within an hour [-]."""
CLOSURE_TOL_PCT = 5.0
"""RH, temperature and dew point disagree when RH departs from RH(T, Td) by more [%]."""
OUTLIER_K = 3.0
"""A temperature or dew point is an outlier when it departs from its neighbours more [K]."""

_PVLIB_DATA = Path(pvlib.__file__).resolve().parent / "data"
_PVLIB_CANDIDATES = {
    "greensboro": ("723170TYA.CSV", "tmy3",
                   "Greensboro Piedmont Triad Intl., NC, USA (USAF 723170), NREL TMY3"),
    "sand-point": ("703165TY.csv", "tmy3", "Sand Point, AK, USA (USAF 703165), NREL TMY3"),
    "miami": ("12839.tm2", "tmy2", "Miami, FL, USA (WBAN 12839), NREL TMY2"),
}
PVLIB_CLIMATES = {
    name: {"file": _PVLIB_DATA / fname, "format": fmt, "description": desc}
    for name, (fname, fmt, desc) in _PVLIB_CANDIDATES.items()
    if (_PVLIB_DATA / fname).exists()
}
"""Typical-year files shipped in ``pvlib/data`` that :func:`load_weather` reads by name."""


class WeatherError(TeschargeError, ValueError):
    """A weather file, or a request on it, that cannot be used as it is.

    The message names the file, the column, the rows (timestamps, in the
    file's local standard time) and the values concerned.
    """


class WeatherPeriodError(WeatherError):
    """A request outside the period a weather file covers (the message names both)."""


# ---------------------------------------------------------------------------
# small helpers
# ---------------------------------------------------------------------------

_HOUR = pd.Timedelta(hours=1)


def _fmt_t(ts) -> str:
    return pd.Timestamp(ts).strftime("%Y-%m-%d %H:%M")


def _examples(index, values=None, limit=5) -> str:
    """'2018-05-21 02:00 = 0, ...' for the first `limit` rows, and how many more."""
    index = pd.DatetimeIndex(index)
    n = len(index)
    if values is None:
        items = [_fmt_t(t) for t in index[:limit]]
    else:
        vals = np.asarray(values)[:limit]
        items = [f"{_fmt_t(t)} = {v:g}" for t, v in zip(index[:limit], vals)]
    more = f" and {n - limit} more" if n > limit else ""
    return ", ".join(items) + more


def _tz_note(index) -> str:
    tz = getattr(index, "tz", None)
    if tz is None:
        return ""
    off = pd.Timestamp(index[0]).utcoffset() if len(index) else None
    if off is None:
        return ""
    hours = off.total_seconds() / 3600
    return f" (times in the file's local standard time, UTC{hours:+g})"


def _runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start and stop (exclusive) positions of the runs of True in `mask`."""
    m = np.concatenate(([0], np.asarray(mask, dtype=np.int8), [0]))
    d = np.diff(m)
    return np.flatnonzero(d == 1), np.flatnonzero(d == -1)


def _interp_over(x: np.ndarray, y: np.ndarray, good: np.ndarray) -> np.ndarray:
    """Linear interpolation of y from the rows where `good`; ends hold the nearest value."""
    if good.sum() == 0:
        return np.full_like(y, np.nan, dtype=float)
    return np.interp(x, x[good], y[good])


def _seconds(index: pd.DatetimeIndex) -> np.ndarray:
    """Instants as float seconds since 1970 (independent of the index's unit)."""
    return (index.tz_convert("UTC").tz_localize(None) - pd.Timestamp("1970-01-01")) / pd.Timedelta(
        seconds=1
    )


def _fixed_tz(hours: float):
    if hours == 9:
        return TIMEZONE
    return _dt.timezone(_dt.timedelta(hours=float(hours)))


def _temp_from_tdew_rh(temp_dew, relative_humidity, coeff=(6.112, 17.62, 243.12)):
    """Dry bulb from dew point and RH, inverse of the Magnus form of pvlib [C]."""
    _, a, b = coeff
    g = a * temp_dew / (b + temp_dew) - np.log(np.asarray(relative_humidity) / 100.0)
    return b * g / (a - g)


# ---------------------------------------------------------------------------
# validation
# ---------------------------------------------------------------------------

def _check_index(index, file) -> None:
    """Refuse an index that is not a tz-aware, strictly increasing DatetimeIndex."""
    if not isinstance(index, pd.DatetimeIndex):
        raise WeatherError(f"{file}: the time index is not a DatetimeIndex ({type(index).__name__})")
    if index.tz is None:
        raise WeatherError(f"{file}: the time index has no time zone")
    if index.hasnans:
        bad = np.flatnonzero(index.isna())
        raise WeatherError(f"{file}: time index: {len(bad)} rows have no timestamp (rows {bad[:5].tolist()})")
    dup = index.duplicated(keep=False)
    if dup.any():
        first = index[dup][0]
        raise WeatherError(
            f"{file}: time index: duplicated timestamps, first {_fmt_t(first)} "
            f"({int(dup.sum())} rows share a timestamp: {_examples(index[dup])}){_tz_note(index)}"
        )
    d = np.diff(index.asi8)
    back = np.flatnonzero(d < 0)
    if back.size:
        i = back[0]
        raise WeatherError(
            f"{file}: time index is not monotonic: {_fmt_t(index[i])} is followed by "
            f"{_fmt_t(index[i + 1])} (row {i + 1}; {back.size} such steps back){_tz_note(index)}"
        )


def validate_hourly(df: pd.DataFrame, *, file="<frame>", file_columns=None,
                    max_gap_h: int = MAX_GAP_H) -> pd.DataFrame:
    """Check an hourly weather frame, repair what a documented rule allows, refuse the rest.

    Every reader of this module passes its rows through this function before
    anything else is done with them.  Checks run in this order:

    1. **Time index.**  A duplicated or non-monotonic index is refused, naming
       the first offending timestamps.  Steps must be whole hours.
    2. **Missing hours** (rows absent from the hourly sequence): gaps of at
       most `max_gap_h` hours are inserted and filled as in 5; longer gaps are
       refused.
    3. **Units.**  A temperature or dew-point column whose median exceeds
       45 C, or with more than 1 % (and at least 3) of its rows above 60 C,
       looks like degrees
       Fahrenheit; an RH column of at least 24 values whose maximum is at most
       1.5 looks like a fraction.  Both are refused, never converted.
    4. **Physically impossible values** are refused: temperature or dew point
       below -60 C or above 60 C, irradiance below -5 W/m^2 or above
       1500 W/m^2, pressure outside 80-110 kPa, wind below 0 or above 75 m/s.
       Irradiance in [-5, 0) W/m^2 is sensor noise and is set to 0.
    5. **NaN runs**, per column: runs of at most `max_gap_h` hours are
       interpolated linearly in time (irradiance too); at the ends of the
       frame they hold the nearest value.  Longer runs are refused.
    6. **Psychrometric closure** (only when t_oa_c, t_dp_oa_c and rh_oa_pct
       are all present): a row where RH departs from RH(T, Td) by more than
       ``CLOSURE_TOL_PCT`` has one faulty value.  If exactly one of T and Td
       departs by more than ``OUTLIER_K`` from the time interpolation of its
       consistent neighbours, and recomputing it from the other two (Magnus
       form, :func:`pvlib.atmosphere.tdew_from_rh`) gives a value at most half
       as far from them, it is replaced by that value.  Otherwise the row
       is kept (typical-year files disagree at their month junctions, where
       T and Td were smoothed but RH was not).
    7. **RH <= 0 or RH > 100.**  A row whose dew point is plausible (finite,
       at most T + 0.5 K, and within ``OUTLIER_K`` of the interpolation of
       the dew point of the rows with valid RH) gets RH recomputed from its
       own T and Td (:func:`pvlib.atmosphere.rh_from_tdew`), whatever the
       length of its run, since no value is invented.  Rows without a
       plausible dew point are interpolated in time if their run is at most
       `max_gap_h` hours long, and refused otherwise.

    Each repair is logged as a warning on ``logging.getLogger("tescharge.weather")``
    naming the rows, and listed in ``attrs["repairs"]`` of the result.

    Parameters
    ----------
    df : DataFrame
        Hourly rows with a tz-aware DatetimeIndex and any of the columns of
        :data:`HOURLY_COLUMNS` in their units ([C], [%], [Pa], [m/s], [W/m^2]).
    file : str or Path
        Name of the file the rows came from, for messages.
    file_columns : dict, optional
        Column -> the file's own column name, for messages.
    max_gap_h : int, default 3
        Longest run of missing hours or NaN values that is repaired [h].

    Returns
    -------
    DataFrame
        Regular hourly frame, float64, the same columns, no NaN.

    Raises
    ------
    WeatherError
        With the file, the column, the timestamps and the values.
    """
    file_columns = dict(file_columns or {})

    def col(c):
        own = file_columns.get(c)
        return f"column '{c}'" + (f" (file column '{own}')" if own and own != c else "")

    def fail(c, what, index, values=None):
        raise WeatherError(f"{file}: {col(c)}: {what}: {_examples(index, values)}{_tz_note(index)}")

    repairs: list[str] = []

    def repaired(c, rule, index):
        msg = f"{col(c)}: {len(index)} rows {rule}: {_examples(index, limit=30)}"
        repairs.append(msg)
        logger.warning("%s: %s%s", file, msg, _tz_note(index))

    _check_index(df.index, file)
    cols = [c for c in HOURLY_COLUMNS if c in df.columns]
    df = df[cols].astype("float64")
    idx = df.index

    # 1-2. regular hourly sequence, short gaps inserted
    inserted_mask = np.zeros(len(idx), dtype=bool)
    if len(idx) > 1:
        step = np.diff(idx.asi8) / (_HOUR / pd.Timedelta(1, unit=idx.unit))
        off = np.flatnonzero(np.abs(step - np.round(step)) > 1e-9)
        if off.size:
            raise WeatherError(
                f"{file}: time index: steps that are not whole hours after "
                f"{_examples(idx[off])}{_tz_note(idx)}"
            )
        gaps = np.flatnonzero(step > 1.5)
        if gaps.size:
            missing = np.round(step[gaps]).astype(int) - 1
            long = gaps[missing > max_gap_h]
            if long.size:
                i = long[0]
                raise WeatherError(
                    f"{file}: time index: {int(np.round(step[i])) - 1} hours missing (rows absent) "
                    f"between {_fmt_t(idx[i])} and {_fmt_t(idx[i + 1])}; gaps of at most "
                    f"{max_gap_h} h are interpolated ({long.size} longer gaps){_tz_note(idx)}"
                )
            full = pd.date_range(idx[0], idx[-1], freq="h")
            inserted = full.difference(idx)
            inserted_mask = ~full.isin(idx)
            df = df.reindex(full)
            idx = df.index
            msg = (f"{len(inserted)} missing hours (rows absent) inserted and interpolated in time: "
                   f"{_examples(inserted)}")
            repairs.append(msg)
            logger.warning("%s: %s%s", file, msg, _tz_note(idx))

    x = np.arange(len(idx), dtype=float)  # hours since the first row (regular now)
    values = {c: df[c].to_numpy(copy=True) for c in cols}

    # 3. units that look wrong
    for c in ("t_oa_c", "t_dp_oa_c"):
        if c in values:
            v = values[c]
            ok = np.isfinite(v)
            if ok.sum() >= 24:
                med = np.median(v[ok])
                hot = ok & (v > 60)
                if med > 45 or (hot.sum() >= 3 and hot.sum() > 0.01 * ok.sum()):
                    rows = ok & (v > 45)
                    fail(c, f"values look like degrees Fahrenheit, not Celsius (median {med:.1f}, "
                            f"max {v[ok].max():.1f} over {ok.sum()} rows); refused, not converted",
                         idx[rows], v[rows])
    if "rh_oa_pct" in values:
        v = values["rh_oa_pct"]
        ok = np.isfinite(v)
        if ok.sum() >= 24 and v[ok].max() <= 1.5:
            fail("rh_oa_pct", f"values look like a fraction (max {v[ok].max():g} <= 1.5 over "
                              f"{ok.sum()} rows), not percent; refused, not converted",
                 idx[ok], v[ok])

    # 4. physically impossible values
    limits = {"t_oa_c": (-60, 60, "C"), "t_dp_oa_c": (-60, 60, "C"),
              "p_oa_pa": (80e3, 110e3, "Pa"), "wind_ms": (0, 75, "m/s")}
    limits.update({c: (-5, 1500, "W/m^2") for c in IRRADIANCE_COLUMNS})
    for c, (lo, hi, unit) in limits.items():
        if c in values:
            v = values[c]
            bad = np.isfinite(v) & ((v < lo) | (v > hi))
            if bad.any():
                fail(c, f"physically impossible values (outside {lo:g} to {hi:g} {unit})",
                     idx[bad], v[bad])
    for c in IRRADIANCE_COLUMNS:
        if c in values:
            v = values[c]
            noise = np.isfinite(v) & (v < 0)
            if noise.any():
                v[noise] = 0.0
                repairs.append(f"{col(c)}: {noise.sum()} rows of noise in [-5, 0) W/m^2 set to 0")
                logger.info("%s: %s", file, repairs[-1])

    # 5a. NaN runs too long to repair (before any repair changes them)
    for c in cols:
        nan = ~np.isfinite(values[c])
        starts, stops = _runs(nan)
        long = np.flatnonzero(stops - starts > max_gap_h)
        if long.size:
            s, e = starts[long[0]], stops[long[0]]
            raise WeatherError(
                f"{file}: {col(c)}: {e - s} consecutive hours without a value (NaN) from "
                f"{_fmt_t(idx[s])} to {_fmt_t(idx[e - 1])}; runs of at most {max_gap_h} h are "
                f"interpolated ({long.size} longer runs){_tz_note(idx)}"
            )

    # 6. psychrometric closure: repair dropouts of T or Td
    have_psy = all(c in values for c in ("t_oa_c", "t_dp_oa_c", "rh_oa_pct"))
    if have_psy:
        t, td, rh = values["t_oa_c"], values["t_dp_oa_c"], values["rh_oa_pct"]
        finite = np.isfinite(t) & np.isfinite(td) & np.isfinite(rh) & (rh > 0) & (rh <= 100)
        with np.errstate(invalid="ignore", divide="ignore"):
            rh_calc = pvlib.atmosphere.rh_from_tdew(t, td)
        incons = finite & (np.abs(rh - rh_calc) > CLOSURE_TOL_PCT)
        if incons.any():
            good = finite & ~incons
            t_nb = _interp_over(x, t, good)
            td_nb = _interp_over(x, td, good)
            with np.errstate(invalid="ignore", divide="ignore"):
                td_new = pvlib.atmosphere.tdew_from_rh(t, rh)
                t_new = _temp_from_tdew_rh(td, rh)
            td_out = np.abs(td - td_nb) > OUTLIER_K
            t_out = np.abs(t - t_nb) > OUTLIER_K
            fix_td = incons & td_out & ~t_out & (np.abs(td_new - td_nb) <= 0.5 * np.abs(td - td_nb))
            fix_t = incons & t_out & ~td_out & (np.abs(t_new - t_nb) <= 0.5 * np.abs(t - t_nb))
            if fix_td.any():
                old = td[fix_td].copy()
                td[fix_td] = td_new[fix_td]
                repaired("t_dp_oa_c", "inconsistent with temperature and RH (outlier, e.g. "
                         f"{old[0]:g} C) recomputed from temperature and RH", idx[fix_td])
            if fix_t.any():
                old = t[fix_t].copy()
                t[fix_t] = t_new[fix_t]
                repaired("t_oa_c", "inconsistent with dew point and RH (outlier, e.g. "
                         f"{old[0]:g} C) recomputed from dew point and RH", idx[fix_t])
            kept = incons & ~fix_td & ~fix_t
            if kept.any():
                logger.info("%s: %d rows where RH, temperature and dew point disagree by more than "
                            "%g %% but no value is an outlier; kept: %s", file, kept.sum(),
                            CLOSURE_TOL_PCT, _examples(idx[kept]))

    # 7. RH <= 0 or > 100
    rh_marked = np.zeros(len(idx), dtype=bool)
    if "rh_oa_pct" in values:
        rh = values["rh_oa_pct"]
        bad = np.isfinite(rh) & ((rh <= 0) | (rh > 100))
        if bad.any():
            if "t_dp_oa_c" in values and "t_oa_c" in values:
                t, td = values["t_oa_c"], values["t_dp_oa_c"]
                td_nb = _interp_over(x, td, np.isfinite(td) & ~bad & np.isfinite(rh))
                plausible = (bad & np.isfinite(td) & np.isfinite(t) & (td <= t + 0.5)
                             & (np.abs(td - td_nb) <= OUTLIER_K))
            else:
                plausible = np.zeros_like(bad)
            rest = bad & ~plausible
            starts, stops = _runs(rest)
            long = np.flatnonzero(stops - starts > max_gap_h)
            if long.size:
                s, e = starts[long[0]], stops[long[0]]
                fail("rh_oa_pct", f"{e - s} consecutive rows with RH <= 0 or > 100 and no plausible "
                                  f"dew point to recompute it from; runs of at most {max_gap_h} h are "
                                  f"interpolated", idx[s:e], rh[s:e])
            old = rh[bad].copy()
            if plausible.any():
                rh[plausible] = np.minimum(
                    pvlib.atmosphere.rh_from_tdew(values["t_oa_c"][plausible], td[plausible]), 100.0)
            rh[rest] = np.nan  # filled by the interpolation below
            rh_marked = rest
            how = []
            if plausible.any():
                how.append(f"{plausible.sum()} recomputed from the row's dew point and temperature")
            if rest.any():
                how.append(f"{rest.sum()} interpolated in time")
            repaired("rh_oa_pct", f"with RH <= 0 or > 100 (values {sorted(set(old.tolist()))[:5]}) "
                     f"repaired ({', '.join(how)})", idx[bad])

    # 5b. fill the NaN runs (now including RH rows marked above)
    for c in cols:
        v = values[c]
        nan = ~np.isfinite(v)
        if nan.any():
            starts, stops = _runs(nan)
            long = np.flatnonzero(stops - starts > max_gap_h)
            if long.size:
                s, e = starts[long[0]], stops[long[0]]
                fail(c, f"{e - s} consecutive hours without a usable value; runs of at most "
                        f"{max_gap_h} h are interpolated", idx[s:e], v[s:e])
            v[nan] = _interp_over(x, v, ~nan)[nan]
            own = nan & ~inserted_mask & ~rh_marked if c == "rh_oa_pct" else nan & ~inserted_mask
            if own.any():
                repaired(c, "without a value (NaN) interpolated in time", idx[own])

    out = pd.DataFrame(values, index=idx)
    out.index.freq = None
    out.attrs["repairs"] = repairs
    return out


# ---------------------------------------------------------------------------
# file rows and their time conventions
# ---------------------------------------------------------------------------

_INTERVALS = {
    "ending": pd.Timedelta(minutes=-60),
    "centred": pd.Timedelta(minutes=-30),
    "starting": pd.Timedelta(0),
}
"""Irradiance interval of a row: its start relative to the row's label."""


@dataclass(frozen=True)
class _FileRows:
    """Validated file rows and what their labels mean.

    ``rows`` is indexed by the file's row label: its states are the values at
    that instant, its irradiance the mean over the hour starting at
    ``label + irr_start``.  ``period`` is the calendar period the file
    describes, ``[t0, t1)``; ``cyclic`` says it is one full typical year
    whose end joins its start.
    """

    rows: pd.DataFrame
    irr_start: pd.Timedelta
    period: tuple
    cyclic: bool
    meta: dict


def _etr_mean(labels, start_offset, latitude, longitude, n=6) -> np.ndarray:
    """Extraterrestrial horizontal irradiance averaged over the hour from label + offset [W/m^2]."""
    off = pd.to_timedelta((np.arange(n) + 0.5) * 60.0 / n, unit="min") + start_offset
    base = labels.tz_convert("UTC").tz_localize(None).to_numpy()
    tt = pd.DatetimeIndex(np.repeat(base, n)) + np.tile(off, len(labels))
    tt = tt.tz_localize("UTC")
    sp = pvlib.solarposition.get_solarposition(tt, latitude, longitude, method="ephemeris")
    e0 = np.asarray(pvlib.irradiance.get_extra_radiation(tt), dtype=float)
    cosz = np.maximum(np.cos(np.radians(sp["zenith"].to_numpy(dtype=float))), 0.0)
    return (e0 * cosz).reshape(-1, n).mean(axis=1)


def _interval_from_etr(labels, etr, latitude, longitude, file) -> tuple[str, dict]:
    """Which hour a file's irradiance describes, from its own extraterrestrial column.

    The tool that wrote the file computed the extraterrestrial horizontal
    irradiance (EPW field 11, TMY3 "ETR", TMY2 "ETR") for the same interval as
    its measured or modelled radiation.  The interval whose pvlib
    extraterrestrial mean is closest to that column (mean absolute error over
    the daylight rows) is taken: "ending" (the EPW/TMY convention, hour
    ``h-1`` to ``h``) or "centred" (``h-0.5`` to ``h+0.5``).
    """
    etr = np.asarray(etr, dtype=float)
    ok = np.isfinite(etr) & (etr >= 0) & (etr < 9999)
    if ok.sum() < 24 or etr[ok].max() <= 0:
        logger.info("%s: no usable extraterrestrial column; irradiance taken as the mean over the "
                    "hour ending at the label", file)
        return "ending", {}
    labels = labels[ok]
    etr = etr[ok]
    mae = {}
    for name in ("ending", "centred"):
        model = _etr_mean(labels, _INTERVALS[name], latitude, longitude)
        day = (etr > 0) | (model > 0)
        mae[name] = float(np.abs(model - etr)[day].mean())
    best = min(mae, key=mae.get)
    if best != "ending":
        logger.info("%s: the file's extraterrestrial column matches the hour centred on the label "
                    "(mean abs. error %.1f W/m^2) and not the hour ending there (%.1f W/m^2): its "
                    "irradiance is read as the mean over h-0.5 to h+0.5", file, mae["centred"],
                    mae["ending"])
    return best, mae


_TYPICAL_RE = re.compile(r"TMY|TRY|IWEC|CWEC|TYPICAL|IGDG|CSWD|CTYW|SWERA", re.I)


def _year_labels(month, day, hour_end, year, tz, file) -> pd.DatetimeIndex:
    """Row labels from year, month, day and hour 1-24 (hour 24 is 00:00 of the next day)."""
    base = pd.to_datetime(pd.DataFrame({"year": np.asarray(year), "month": np.asarray(month),
                                        "day": np.asarray(day)}), errors="coerce")
    if base.isna().any():
        bad = np.flatnonzero(base.isna().to_numpy())
        raise WeatherError(f"{file}: rows {bad[:5].tolist()} have impossible dates (year "
                           f"{np.asarray(year)[bad[0]]}, month {np.asarray(month)[bad[0]]}, "
                           f"day {np.asarray(day)[bad[0]]})")
    labels = pd.DatetimeIndex(base + pd.to_timedelta(np.asarray(hour_end, dtype=float), unit="h"))
    return labels.tz_localize(tz)


def _typical_rows(raw: pd.DataFrame, *, file, tz, tmy_year, typical: bool):
    """Label rows (year, month, day, hour 1-24) in `tmy_year`, or in their own years.

    Returns the rows with their labels, whether the year is cyclic, and the
    period ``[first label - 1 h, last label)``.
    """
    month, day, hour = (raw[c].to_numpy() for c in ("month", "day", "hour"))
    if typical and tmy_year is not None:
        year0 = pd.Timestamp(year=int(tmy_year), month=1, day=1)
        feb29 = (month == 2) & (day == 29)
        spans_feb29 = ((month == 2) & (day == 28)).any() and ((month == 3) & (day == 1)).any()
        if year0.is_leap_year and spans_feb29 and not feb29.any():
            # a leap year over a 365-day typical year: 29 February repeats the 28th's rows
            feb28 = (month == 2) & (day == 28)
            extra = raw.loc[feb28].assign(day=29)
            cut = int(np.flatnonzero(feb28)[-1]) + 1
            raw = pd.concat([raw.iloc[:cut], extra, raw.iloc[cut:]])
            month, day, hour = (raw[c].to_numpy() for c in ("month", "day", "hour"))
            logger.info("%s: tmy_year=%s is a leap year; 29 February repeats 28 February's rows", file, tmy_year)
        if feb29.any() and not year0.is_leap_year:
            logger.warning("%s: %d rows of 29 February dropped to fit tmy_year=%s", file,
                           int(feb29.sum()), tmy_year)
            raw = raw.loc[~feb29]
            month, day, hour = month[~feb29], day[~feb29], hour[~feb29]
        years = np.full(len(raw), int(tmy_year))
    else:
        years = raw["year"].to_numpy()
    labels = _year_labels(month, day, hour, years, tz, file)
    rows = raw.set_axis(labels)
    _check_index(rows.index, file)
    t0, t1 = labels[0] - _HOUR, labels[-1]
    cyclic = bool(
        typical and tmy_year is not None
        and t0 == pd.Timestamp(year=int(tmy_year), month=1, day=1).tz_localize(tz)
        and t1 == pd.Timestamp(year=int(tmy_year) + 1, month=1, day=1).tz_localize(tz)
    )
    return rows, cyclic, (t0, t1)


_EPW_MISSING = {"temp_air": 99.9, "temp_dew": 99.9, "relative_humidity": 999,
                "atmospheric_pressure": 999999, "ghi": 9999, "dni": 9999, "dhi": 9999,
                "wind_speed": 999}
_EPW_COLUMNS = {"t_oa_c": "temp_air", "rh_oa_pct": "relative_humidity", "t_dp_oa_c": "temp_dew",
                "p_oa_pa": "atmospheric_pressure", "wind_ms": "wind_speed", "ghi_wm2": "ghi",
                "dni_wm2": "dni", "dhi_wm2": "dhi"}
_EPW_FIELD_NAMES = {"t_oa_c": "Dry Bulb Temperature", "rh_oa_pct": "Relative Humidity",
                    "t_dp_oa_c": "Dew Point Temperature", "p_oa_pa": "Atmospheric Station Pressure",
                    "wind_ms": "Wind Speed", "ghi_wm2": "Global Horizontal Radiation",
                    "dni_wm2": "Direct Normal Radiation", "dhi_wm2": "Diffuse Horizontal Radiation"}


def _check_interval(irradiance_interval, allowed):
    if irradiance_interval not in allowed:
        raise InputError(f"irradiance_interval must be one of {allowed}, not {irradiance_interval!r}")


EPW_FIELDS = 35
"""Fields of an EPW data row (EnergyPlus Auxiliary Programs, "Weather Data Format")."""
EPW_HEADER_LINES = 8
"""Header records of an EPW file, LOCATION first and DATA PERIODS last."""
_EPW_TEXT_FIELD = 5  # the data source and uncertainty flags, the one non-numeric field of a data row


def check_epw_file(path) -> None:
    """Refuse a file that is not a readable EPW, naming the file, the line and the field.

    Checked before any parsing: text (not binary), the eight header records starting with
    ``LOCATION`` (numeric latitude, longitude, time zone and elevation), at least one data row,
    :data:`EPW_FIELDS` fields in every data row, and a number in every field but the flags.

    Raises
    ------
    WeatherError
        The first problem found.
    """
    path = Path(path)
    raw = path.read_bytes()
    head = raw[:65536]
    control = len(head) - len(head.translate(None, bytes(range(9)) + bytes(range(14, 32))))
    if b"\x00" in head or control > 0.01 * len(head):
        raise WeatherError(f"{path}: not a text file (an EPW weather file is comma-separated text)")
    text = raw.decode("latin-1")
    lines = text.splitlines()
    if not lines or not lines[0].upper().startswith("LOCATION,"):
        first = lines[0][:60] if lines else ""
        raise WeatherError(f"{path}, line 1: expected the EPW header record 'LOCATION,...', got {first!r} (not an EPW "
                           f"file, or its header is missing)")
    loc = lines[0].split(",")
    for k, name in ((6, "latitude"), (7, "longitude"), (8, "time zone"), (9, "elevation")):
        try:
            float(loc[k])
        except (IndexError, ValueError):
            raise WeatherError(f"{path}, line 1 (LOCATION), field {k + 1} ({name}): expected a number, got "
                               f"{loc[k] if k < len(loc) else 'nothing'!r}") from None
    if len(lines) < EPW_HEADER_LINES or not lines[EPW_HEADER_LINES - 1].upper().startswith("DATA PERIODS"):
        raise WeatherError(f"{path}: expected {EPW_HEADER_LINES} header records ending with 'DATA PERIODS' "
                           f"(line {EPW_HEADER_LINES}); the file has {min(len(lines), EPW_HEADER_LINES)} header line(s)")
    rows = [(i, ln) for i, ln in enumerate(lines[EPW_HEADER_LINES:], start=EPW_HEADER_LINES + 1) if ln.strip()]
    if not rows:
        raise WeatherError(f"{path}: the header is there but no data row follows it")
    for i, ln in rows:
        if ln.count(",") != EPW_FIELDS - 1:
            raise WeatherError(f"{path}, line {i}: {ln.count(',') + 1} fields, expected {EPW_FIELDS}")
    # every field but the flags a number: parsed in bulk, the first bad cell located only when there is one
    cells = pd.read_csv(io.StringIO("\n".join(ln for _, ln in rows)), header=None, keep_default_na=False)
    first = None
    for col in cells.columns.drop(_EPW_TEXT_FIELD):
        if not pd.api.types.is_numeric_dtype(cells[col]):  # text in it: where is the first cell that is no number?
            r = int(np.flatnonzero(pd.to_numeric(cells[col].astype(str).str.strip(), errors="coerce").isna())[0])
            first = min(first or (r, col), (r, col))
    if first is not None:
        r, col = first
        raise WeatherError(f"{path}, line {rows[r][0]}, field {col + 1}: expected a number, got "
                           f"{str(cells.iat[r, col]).strip()[:30]!r}")


def _epw_rows(path, *, tmy_year, irradiance_interval="auto") -> _FileRows:
    _check_interval(irradiance_interval, ("auto", "ending", "centred"))
    path = Path(path)
    check_epw_file(path)
    data, head = pvlib.iotools.read_epw(str(path))
    with open(path, encoding="latin-1") as f:
        header = [next(f, "") for _ in range(8)]
    comments = " ".join(ln.split(",", 1)[1].strip().strip('"')
                        for ln in header if ln.upper().startswith("COMMENTS") and "," in ln)
    utc = float(head["TZ"])
    tz = _fixed_tz(utc)
    raw = data[["year", "month", "day", "hour", "etr"] + list(_EPW_COLUMNS.values())]
    raw = raw.reset_index(drop=True)
    for c, miss in _EPW_MISSING.items():
        raw[c] = raw[c].astype(float).where(raw[c] < miss)
    # typical year: said so in the header, or the file's own years are not one sequence
    own = _year_labels(raw["month"], raw["day"], raw["hour"], raw["year"], tz, path)
    typical = bool(_TYPICAL_RE.search(str(head.get("data_type", "")))) or not bool(
        (np.diff(own.asi8) > 0).all())
    rows, cyclic, period = _typical_rows(raw, file=path, tz=tz, tmy_year=tmy_year, typical=typical)
    lat, lon = float(head["latitude"]), float(head["longitude"])
    mae = {}
    if irradiance_interval == "auto":
        irradiance_interval, mae = _interval_from_etr(rows.index, rows["etr"], lat, lon, path)
    rows = rows.rename(columns={v: k for k, v in _EPW_COLUMNS.items()})[list(HOURLY_COLUMNS)]
    rows = validate_hourly(rows, file=path, file_columns=_EPW_FIELD_NAMES)
    credit = CREDITS["seoul-tmyx"] if path.name == SEOUL_TMYX_FILE.name else (
        f"EPW file {path.name} ({head.get('city', '')}, {head.get('country', '')}, "
        f"{head.get('data_type', '')}). {comments}".strip())
    meta = {
        "file": str(path), "name": head.get("city", path.stem), "data_type": head.get("data_type"),
        "latitude": lat, "longitude": lon, "altitude_m": float(head["altitude"]),
        "utc_offset_h": utc, "typical_year": typical, "cyclic": cyclic,
        "irradiance_interval": irradiance_interval, "irradiance_interval_mae_wm2": mae,
        "credit": credit, "repairs": rows.attrs.get("repairs", []),
    }
    return _FileRows(rows, _INTERVALS[irradiance_interval], period, cyclic, meta)


def _hourly(fr: _FileRows) -> pd.DataFrame:
    """Start-labelled hourly frame of a file: states at the hour, irradiance over it."""
    frame, _ = _resample_rows(fr, 60, *fr.period)
    hourly = frame[list(HOURLY_COLUMNS)]
    hourly.attrs = dict(fr.meta)
    return hourly


def read_epw(path, *, tmy_year: int | None = 2025,
             irradiance_interval: str = "auto") -> tuple[pd.DataFrame, dict]:
    """Read an EnergyPlus weather (EPW) file into a validated hourly frame.

    The file is parsed with :func:`pvlib.iotools.read_epw`, then its rows are
    labelled from their own month, day and hour fields.  EPW hour ``h`` is
    labelled at its end: its dry bulb, dew point, RH, pressure and wind are
    the values at that instant.  (pvlib 0.16 indexes the row at ``h - 1``;
    this function does not use that index.)

    By the EPW convention the radiation fields are the mean over the hour
    ending at the label.  Which hour a file's radiation actually describes is
    read from its own extraterrestrial-radiation column (field 11), which the
    tool that wrote the file computed for the same interval
    (``irradiance_interval="auto"``): the interval, ending at the label or
    centred on it, whose pvlib extraterrestrial mean is closer to that column
    is taken.  The Seoul TMYx file (Climate.OneBuilding.org) computes it for
    the hour *centred* on the label, ``h-0.5`` to ``h+0.5`` (mean absolute
    error 6 W/m^2, against 80 W/m^2 for the hour ending there), and its GHI
    agrees: read as hour-ending, low morning sun would be twice clear sky and
    sub-hourly DNI would reach 1.9 kW/m^2 at sunrise, above the solar constant.

    EPW missing-value markers (99.9 C, 999 %, 999999 Pa, 9999 W/m^2, 999 m/s)
    become NaN and go through :func:`validate_hourly`.

    Parameters
    ----------
    path : str or Path
        The ``.epw`` file.
    tmy_year : int or None, default 2025
        A typical-year file (data type TMY, TMYx, IWEC, ... in the header, or
        rows whose own years do not form one sequence, as when months come
        from different years) is mapped to this single year, keeping month,
        day and hour; the state at 1 January 00:00, which the file gives as
        31 December hour 24, wraps around.  An actual-year file keeps its
        dates; ``None`` never maps.
    irradiance_interval : {"auto", "ending", "centred"}, default "auto"
        The hour a row's radiation describes, relative to its label.

    Returns
    -------
    hourly : DataFrame
        Columns :data:`HOURLY_COLUMNS`, index at the START of each hour in the
        file's standard time (``Asia/Seoul`` for UTC+9): states at that
        instant, irradiance the mean over that hour.  Where the file's
        radiation hours are centred on the labels, each whole hour's mean is
        made of the two half hours of the adjacent rows, split as in
        :func:`resample_hourly`.
    meta : dict
        ``latitude`` [deg N], ``longitude`` [deg E], ``altitude_m`` [m],
        ``utc_offset_h`` [h], ``typical_year``, ``cyclic``,
        ``irradiance_interval``, ``name``, ``data_type``, ``credit``,
        ``file``, ``repairs``.
    """
    fr = _epw_rows(path, tmy_year=tmy_year, irradiance_interval=irradiance_interval)
    return _hourly(fr), dict(fr.meta)


_UCI_PATTERNS = {
    "t_oa_c": r"^temperature", "rh_oa_pct": r"^humidity", "wind_ms": r"^wind speed",
    "t_dp_oa_c": r"^dew point", "solar": r"^solar radiation",
}


def _uci_rows(path=None, *, irradiance_interval="ending") -> _FileRows:
    _check_interval(irradiance_interval, ("ending", "starting"))
    path = Path(path) if path is not None else SEOUL_2018_FILE
    raw = pd.read_csv(path, encoding="latin-1")
    found = {}
    for key, pat in _UCI_PATTERNS.items():
        match = [c for c in raw.columns if re.search(pat, c.strip(), re.I)]
        if not match:
            raise WeatherError(f"{path}: no column matching {pat!r} (columns: {list(raw.columns)})")
        found[key] = match[0]
    for need in ("Date", "Hour"):
        if need not in raw.columns:
            raise WeatherError(f"{path}: no column {need!r} (columns: {list(raw.columns)})")
    date = pd.to_datetime(raw["Date"], format="%d/%m/%Y", errors="coerce")
    hour = pd.to_numeric(raw["Hour"], errors="coerce")
    if date.isna().any() or hour.isna().any():
        bad = np.flatnonzero((date.isna() | hour.isna()).to_numpy())
        raise WeatherError(f"{path}: columns 'Date' (d/m/Y) and 'Hour': unreadable in rows "
                           f"{bad[:5].tolist()}: {raw[['Date', 'Hour']].iloc[bad[:5]].values.tolist()}")
    labels = pd.DatetimeIndex(date + pd.to_timedelta(hour.astype(float), unit="h"))
    labels = labels.tz_localize(TIMEZONE)
    p_std = float(pvlib.atmosphere.alt2pres(SEOUL_SITE["altitude_m"]))
    num = {k: pd.to_numeric(raw[c], errors="coerce").to_numpy(dtype=float) for k, c in found.items()}
    rows = pd.DataFrame({
        "t_oa_c": num["t_oa_c"], "rh_oa_pct": num["rh_oa_pct"], "t_dp_oa_c": num["t_dp_oa_c"],
        "p_oa_pa": p_std, "wind_ms": num["wind_ms"], "ghi_wm2": num["solar"] * 1e6 / 3600.0,
    }, index=labels)
    file_columns = {k: found[k] for k in ("t_oa_c", "rh_oa_pct", "t_dp_oa_c", "wind_ms")}
    file_columns["ghi_wm2"] = found["solar"] + " x 1e6/3600"
    file_columns["p_oa_pa"] = "(standard atmosphere at 87 m)"
    rows = validate_hourly(rows, file=path, file_columns=file_columns)
    repairs = rows.attrs.get("repairs", [])
    # Erbs at the true zenith of the middle of each row's radiation hour
    irr_start = _INTERVALS[irradiance_interval]
    mid = rows.index + irr_start + pd.Timedelta(minutes=30)
    sp = _solar_position(mid, SEOUL_SITE["latitude"], SEOUL_SITE["longitude"],
                         SEOUL_SITE["altitude_m"])
    split = pvlib.irradiance.erbs(rows["ghi_wm2"].to_numpy(), sp["zenith"].to_numpy(), mid)
    rows["dni_wm2"] = np.asarray(split["dni"], dtype=float)
    rows["dhi_wm2"] = np.asarray(split["dhi"], dtype=float)
    rows = rows[list(HOURLY_COLUMNS)]
    t0 = rows.index[0].normalize()
    t1 = rows.index[-1].normalize() + pd.Timedelta(days=1)
    meta = {
        "file": str(path), "name": "Seoul 2018 (UCI)", "data_type": "measured",
        "latitude": SEOUL_SITE["latitude"], "longitude": SEOUL_SITE["longitude"],
        "altitude_m": SEOUL_SITE["altitude_m"], "utc_offset_h": 9.0, "typical_year": False,
        "cyclic": False, "irradiance_interval": irradiance_interval,
        "decomposition": "pvlib.irradiance.erbs", "credit": CREDITS["seoul-2018"],
        "repairs": repairs,
    }
    return _FileRows(rows, irr_start, (t0, t1), False, meta)


def read_seoul_2018(path=None, *, irradiance_interval: str = "ending") -> pd.DataFrame:
    """Read the UCI Seoul 2018 hourly weather into a validated hourly frame.

    The file (Date d/m/Y, Hour 0-23) gives temperature [C], humidity [%],
    wind speed [m/s], dew point [C] and solar radiation [MJ/m^2 per hour] for
    2017-12-01 to 2018-11-30 at Seoul (37.5714 N, 126.9658 E, 87 m).  States
    are taken at the labelled instant, Date + Hour.  Solar radiation becomes a
    mean irradiance ``G = H 1e6 / 3600`` [W/m^2] over the hour *ending* at the
    label (``irradiance_interval="ending"``).  Read that way, no hour has
    radiation while the sun is below the horizon for all of it, and the
    low-sun clearness index is the same in the morning and the afternoon
    (0.62 and 0.66); read as the hour starting at the label, 228 hours would
    have radiation at night and the clearness would be 0.16 and 1.47.

    Pressure is not in the file: it is the standard atmosphere at the station
    altitude, :func:`pvlib.atmosphere.alt2pres` (87 m -> 100284 Pa), constant.

    Only GHI is in the file.  It is split into DNI and DHI with the Erbs
    decomposition, :func:`pvlib.irradiance.erbs`, at the true solar zenith of
    the middle of each hour.  Erbs is chosen over DIRINT because it uses the
    hour alone (DIRINT's persistence term would carry repaired or interpolated
    hours into their neighbours), it closes ``GHI = DNI cos(z) + DHI`` exactly
    and never gives negative DHI, and its error is small next to the other
    uncertainties of façade gains.

    Bad data are handled by :func:`validate_hourly`.  In this file, 17 rows
    (May 2018) have RH = 0: each gets RH from its own dew point and
    temperature.  Nine rows have a dew point of 0.0 C that contradicts their
    temperature and RH, and one (2018-11-29 18:00) a temperature of 0.0 C
    between 5.8 and 5.2 C: each is recomputed from the other two quantities.

    Parameters
    ----------
    path : str or Path, optional
        The CSV file; the copy in the package by default.
    irradiance_interval : {"ending", "starting"}, default "ending"
        The hour a row's solar radiation describes, relative to its label.

    Returns
    -------
    DataFrame
        Columns :data:`HOURLY_COLUMNS`, index ``Asia/Seoul`` at the START of
        each hour, 2017-12-01 00:00 to 2018-11-30 23:00: states at that
        instant, irradiance the mean over that hour.  The radiation of the
        file's first row (2017-11-30 23:00-24:00) is outside this period; that
        of the last hour (2018-11-30 23:00-24:00), not in the file, holds the
        value before it (night, 0).
    """
    return _hourly(_uci_rows(path, irradiance_interval=irradiance_interval))


def _tmy_rows(name: str, *, tmy_year: int | None) -> _FileRows:
    """Rows of a pvlib bundled TMY3 or TMY2 file (labelled at the end of the hour)."""
    spec = PVLIB_CLIMATES[name]
    path = spec["file"]
    if spec["format"] == "tmy3":
        data, head = pvlib.iotools.read_tmy3(str(path), map_variables=True)
        date = pd.to_datetime(data["Date (MM/DD/YYYY)"], format="%m/%d/%Y")
        raw = pd.DataFrame({
            "year": date.dt.year.to_numpy(), "month": date.dt.month.to_numpy(),
            "day": date.dt.day.to_numpy(),
            "hour": data["Time (HH:MM)"].str.slice(0, 2).astype(int).to_numpy(),
            "etr": data["ghi_extra"].to_numpy(float),
            "t_oa_c": data["temp_air"].to_numpy(float),
            "rh_oa_pct": data["relative_humidity"].to_numpy(float),
            "t_dp_oa_c": data["temp_dew"].to_numpy(float),
            "p_oa_pa": data["pressure"].to_numpy(float) * 100.0,
            "wind_ms": data["wind_speed"].to_numpy(float), "ghi_wm2": data["ghi"].to_numpy(float),
            "dni_wm2": data["dni"].to_numpy(float), "dhi_wm2": data["dhi"].to_numpy(float),
        })
        raw = raw.mask(raw <= -9900)  # TMY3 missing-value marker
        file_columns = {"t_oa_c": "Dry-bulb (C)", "rh_oa_pct": "RHum (%)",
                        "t_dp_oa_c": "Dew-point (C)", "p_oa_pa": "Pressure (mbar) x 100",
                        "wind_ms": "Wspd (m/s)", "ghi_wm2": "GHI (W/m^2)",
                        "dni_wm2": "DNI (W/m^2)", "dhi_wm2": "DHI (W/m^2)"}
        credit = (f"{spec['description']}: National Solar Radiation Database typical "
                  f"meteorological year (Wilcox & Marion 2008), file {path.name} as distributed "
                  f"with pvlib-python.")
    else:
        data, head = pvlib.iotools.read_tmy2(str(path))
        raw = pd.DataFrame({
            "year": 1900 + data["year"].to_numpy(), "month": data["month"].to_numpy(),
            "day": data["day"].to_numpy(), "hour": data["hour"].to_numpy(),
            "etr": data["ETR"].to_numpy(float),
            "t_oa_c": data["DryBulb"].to_numpy(float) / 10.0,
            "rh_oa_pct": data["RHum"].to_numpy(float),
            "t_dp_oa_c": data["DewPoint"].to_numpy(float) / 10.0,
            "p_oa_pa": data["Pressure"].to_numpy(float) * 100.0,
            "wind_ms": data["Wspd"].to_numpy(float) / 10.0, "ghi_wm2": data["GHI"].to_numpy(float),
            "dni_wm2": data["DNI"].to_numpy(float), "dhi_wm2": data["DHI"].to_numpy(float),
        })
        file_columns = {"t_oa_c": "DryBulb (0.1 C)", "rh_oa_pct": "RHum (%)",
                        "t_dp_oa_c": "DewPoint (0.1 C)", "p_oa_pa": "Pressure (mbar) x 100",
                        "wind_ms": "Wspd (0.1 m/s)", "ghi_wm2": "GHI (Wh/m^2)",
                        "dni_wm2": "DNI (Wh/m^2)", "dhi_wm2": "DHI (Wh/m^2)"}
        credit = (f"{spec['description']}: NREL typical meteorological year TMY2 (Marion & "
                  f"Urban 1995), file {path.name} as distributed with pvlib-python.")
    utc = float(head["TZ"])
    tz = _fixed_tz(utc)
    lat, lon = float(head["latitude"]), float(head["longitude"])
    rows, cyclic, period = _typical_rows(raw, file=path, tz=tz, tmy_year=tmy_year, typical=True)
    interval, mae = _interval_from_etr(rows.index, rows["etr"], lat, lon, path)
    rows = validate_hourly(rows[list(HOURLY_COLUMNS)], file=path, file_columns=file_columns)
    meta = {"file": str(path), "name": name, "data_type": spec["format"].upper(),
            "latitude": lat, "longitude": lon, "altitude_m": float(head["altitude"]),
            "utc_offset_h": utc, "typical_year": True, "cyclic": cyclic,
            "irradiance_interval": interval, "irradiance_interval_mae_wm2": mae,
            "credit": credit, "repairs": rows.attrs.get("repairs", [])}
    return _FileRows(rows, _INTERVALS[interval], period, cyclic, meta)


# ---------------------------------------------------------------------------
# solar geometry and façades
# ---------------------------------------------------------------------------

def _solar_position(times, latitude, longitude, altitude) -> pd.DataFrame:
    """Sun position with pvlib's ephemeris algorithm.

    Within 0.01 deg of SPA (``nrel_numpy``) in zenith and 0.03 deg in azimuth
    while the sun is up, and ten times faster: a one-minute year (525,600
    instants) takes half a second.
    """
    return pvlib.solarposition.get_solarposition(
        pd.DatetimeIndex(times), latitude, longitude, altitude,
        pressure=pvlib.atmosphere.alt2pres(altitude), method="ephemeris")


def facade_irradiance(times, ghi, dni, dhi, latitude, longitude, altitude, *,
                      albedo: float = ALBEDO, model: str = "perez",
                      solar_position: pd.DataFrame | None = None) -> pd.DataFrame:
    """Global irradiance on four vertical façades facing N, E, S and W.

    Plane-of-array irradiance from :func:`pvlib.irradiance.get_total_irradiance`
    with tilt 90 deg and surface azimuths 0, 90, 180 and 270 deg: beam
    ``DNI max(cos(AOI), 0)``, sky diffuse from the Perez 1990 model (default;
    it resolves the circumsolar and horizon brightening that matter on vertical
    surfaces) or the isotropic sky, and ground-reflected ``albedo GHI / 2``.

    Parameters
    ----------
    times : DatetimeIndex
        tz-aware instants at which the sun is placed; for irradiance that is a
        mean over a step, the middle of the step.
    ghi, dni, dhi : array-like
        Global horizontal, direct normal, diffuse horizontal irradiance [W/m^2].
    latitude : float
        Site latitude [degrees north].
    longitude : float
        Site longitude [degrees east].
    altitude : float
        Site altitude [m].
    albedo : float, default 0.2
        Ground albedo [-].
    model : {"perez", "isotropic"}, default "perez"
        Sky diffuse model.
    solar_position : DataFrame, optional
        ``apparent_zenith`` and ``azimuth`` at `times` [degrees], as from
        :func:`pvlib.solarposition.get_solarposition`, to avoid computing it twice.

    Returns
    -------
    DataFrame
        Index `times`; columns ``poa_n_wm2``, ``poa_e_wm2``, ``poa_s_wm2``,
        ``poa_w_wm2`` [W/m^2], ``solar_zenith_deg`` (apparent) and
        ``solar_azimuth_deg`` [degrees].

    Notes
    -----
    With the sun below the horizon no façade gets beam, and the sky diffuse
    is the isotropic ``DHI / 2`` (Perez is undefined there and pvlib returns
    0, which would lose twilight diffuse light).
    """
    times = pd.DatetimeIndex(times)
    sp = solar_position if solar_position is not None else _solar_position(
        times, latitude, longitude, altitude)
    zen = np.asarray(sp["apparent_zenith"], dtype=float)
    az = np.asarray(sp["azimuth"], dtype=float)
    ghi, dni, dhi = (np.broadcast_to(np.asarray(v, dtype=float), zen.shape) for v in (ghi, dni, dhi))
    up = zen < 90.0
    if model == "perez":
        kwargs = {"dni_extra": np.asarray(pvlib.irradiance.get_extra_radiation(times), dtype=float),
                  "airmass": np.asarray(pvlib.atmosphere.get_relative_airmass(zen), dtype=float),
                  "model": "perez"}
    elif model == "isotropic":
        kwargs = {"model": "isotropic"}
    else:
        raise InputError(f"model must be 'perez' or 'isotropic', not {model!r}")
    out = {}
    with np.errstate(invalid="ignore", divide="ignore"):
        for column, surface_azimuth in FACADE_AZIMUTHS.items():
            r = pvlib.irradiance.get_total_irradiance(
                90.0, surface_azimuth, zen, az, dni, ghi, dhi, albedo=albedo, **kwargs)
            beam = np.where(up, np.nan_to_num(np.asarray(r["poa_direct"], dtype=float)), 0.0)
            sky = np.asarray(r["poa_sky_diffuse"], dtype=float)
            sky = np.where(up & np.isfinite(sky), sky, 0.5 * dhi)
            ground = np.nan_to_num(np.asarray(r["poa_ground_diffuse"], dtype=float))
            out[column] = np.maximum(beam + sky + ground, 0.0)
    out["solar_zenith_deg"] = zen
    out["solar_azimuth_deg"] = az
    return pd.DataFrame(out, index=times)


# ---------------------------------------------------------------------------
# resampling
# ---------------------------------------------------------------------------

def facade_from_ghi(index: pd.DatetimeIndex, ghi_wm2, latitude: float, longitude: float,
                    altitude: float) -> pd.DataFrame:
    """Façade irradiance from global horizontal irradiance alone (a BAS pyranometer or a forecast's GHI).

    GHI is split into beam and diffuse by the Erbs model (:func:`pvlib.irradiance.erbs`) with the sun at
    the middle of each step, then :func:`facade_irradiance` (Perez sky).

    Parameters
    ----------
    index : DatetimeIndex
        tz-aware step starts at a regular step; the irradiance is the mean over each step.
    ghi_wm2 : array-like
        Global horizontal irradiance [W/m^2].
    latitude, longitude : float
        Site [degrees north, degrees east].
    altitude : float
        Site altitude [m].

    Returns
    -------
    DataFrame
        :data:`FACADE_AZIMUTHS` columns [W/m^2] on ``index``.
    """
    import pvlib

    step = pd.Timedelta(index.freq) if index.freq is not None else pd.Timedelta(index[1] - index[0])
    mid = index + step / 2
    sp = _solar_position(mid, latitude, longitude, altitude)
    ghi = np.clip(np.nan_to_num(np.asarray(ghi_wm2, float)), 0.0, None)
    parts = pvlib.irradiance.erbs(ghi, sp["apparent_zenith"].to_numpy(), mid)
    poa = facade_irradiance(mid, ghi, np.nan_to_num(np.asarray(parts["dni"], float)),
                            np.nan_to_num(np.asarray(parts["dhi"], float)), latitude, longitude, altitude,
                            solar_position=sp)
    return poa[list(FACADE_AZIMUTHS)].set_axis(index)


def spread_hourly_mean(hour_mean, weights) -> np.ndarray:
    """Spread hourly means over sub-steps in proportion to weights, conserving each mean.

    .. math::

        G_{h,k} = G_h \\, \\frac{w_{h,k}}{\\frac{1}{n}\\sum_j w_{h,j}}

    so that :math:`\\frac{1}{n}\\sum_k G_{h,k} = G_h`.  An hour whose weights
    are all zero is spread uniformly.

    Parameters
    ----------
    hour_mean : array-like, shape (n_hours,)
        Mean over each hour [W/m^2].
    weights : array-like, shape (n_hours, n_sub)
        Non-negative weights of the sub-steps [any unit].

    Returns
    -------
    ndarray, shape (n_hours, n_sub)
        Mean over each sub-step [W/m^2].
    """
    g = np.asarray(hour_mean, dtype=float)[:, None]
    w = np.asarray(weights, dtype=float)
    mean_w = w.mean(axis=1, keepdims=True)
    safe = mean_w > 0
    shape = np.where(safe, w / np.where(safe, mean_w, 1.0), 1.0)
    return g * shape


def _clearsky(apparent_zenith, times, altitude) -> dict:
    """Ineichen-Perez clear sky [W/m^2] with a fixed Linke turbidity.

    Used only for the shape of irradiance within an hour, for which the
    turbidity hardly matters; a fixed value avoids pvlib's turbidity
    climatology file (HDF5) and its reader.
    """
    zen = np.asarray(apparent_zenith, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        am = pvlib.atmosphere.get_absolute_airmass(
            pvlib.atmosphere.get_relative_airmass(zen), pvlib.atmosphere.alt2pres(altitude))
        cs = pvlib.clearsky.ineichen(
            zen, np.asarray(am, dtype=float), LINKE_TURBIDITY, altitude=altitude,
            dni_extra=np.asarray(pvlib.irradiance.get_extra_radiation(pd.DatetimeIndex(times))))
    return {k: np.nan_to_num(np.asarray(cs[k], dtype=float)).clip(min=0.0)
            for k in ("ghi", "dni", "dhi")}


def _check_step(step_min) -> int:
    try:
        s = int(step_min)
    except (TypeError, ValueError):
        raise InputError(f"step_min must be a divisor of 60 [min], not {step_min!r}") from None
    if s != step_min or s < 1 or 60 % s:
        raise InputError(f"step_min must be a divisor of 60 [min] (1, 2, 3, 4, 5, 6, 10, 12, 15, "
                         f"20, 30, 60), not {step_min!r}")
    return s


def _resample_rows(fr: _FileRows, step_min: int, start, end):
    """Step frame over ``[start, end)`` from file rows, and the sun at the step middles."""
    step_min = _check_step(step_min)
    rows = fr.rows
    t0, t1 = fr.period
    start, end = pd.Timestamp(start), pd.Timestamp(end)
    if start < t0 or end > t1 or start >= end:
        raise WeatherPeriodError(f"{fr.meta.get('file')}: requested {_fmt_t(start)} to {_fmt_t(end)} is "
                           f"outside the available period {_fmt_t(t0)} to {_fmt_t(t1)}")
    if (start - t0) % _HOUR or (end - t0) % _HOUR:
        raise InputError("start and end must be whole hours")
    lat, lon, alt = fr.meta["latitude"], fr.meta["longitude"], fr.meta["altitude_m"]
    step = pd.Timedelta(minutes=step_min)
    index = pd.date_range(start, end, freq=step, inclusive="left")
    length = t1 - t0
    out = {}

    # states: linear in time between the instants they describe
    xs = _seconds(rows.index)
    if fr.cyclic:
        period_s = length / pd.Timedelta(seconds=1)
        s0 = _seconds(pd.DatetimeIndex([t0]))[0]
        xw = s0 + np.mod(xs - s0, period_s)
        order = np.argsort(xw, kind="stable")
        x_nodes = np.concatenate([xw[order] - period_s, xw[order], xw[order] + period_s])
        take = np.tile(order, 3)
    else:
        x_nodes, take = xs, np.arange(len(xs))
    x = _seconds(index)
    for c in STATE_COLUMNS:
        out[c] = np.interp(x, x_nodes, rows[c].to_numpy(dtype=float)[take])

    # irradiance: each row's hour spread over fine steps, then averaged to the step
    off_min = int(((fr.irr_start % _HOUR) / pd.Timedelta(minutes=1)))
    fine_min = math.gcd(step_min, off_min) if off_min else step_min
    fine = pd.Timedelta(minutes=fine_min)
    n = 60 // fine_min
    a = rows.index + fr.irr_start
    if fr.cyclic:
        a = a.where(a >= t0, a + length).where(a < t1, a - length)
    sel = (a < end) & (a + _HOUR > start)
    if fr.cyclic:
        sel |= (a + _HOUR > t1) & (a + _HOUR - length > start)
    a_sel = a[sel]
    a_utc = a_sel.tz_convert("UTC").tz_localize(None).to_numpy()
    fine_start = pd.DatetimeIndex(np.repeat(a_utc, n)).tz_localize("UTC").tz_convert(a.tz) \
        + np.tile(pd.to_timedelta(np.arange(n) * fine_min, unit="min"), len(a_sel))
    if fr.cyclic:
        fine_start = fine_start.where(fine_start < t1, fine_start - length)
    fine_mid = fine_start + fine / 2
    sp_fine = _solar_position(fine_mid, lat, lon, alt)
    zen = sp_fine["apparent_zenith"].to_numpy(dtype=float)
    cs = _clearsky(zen, fine_mid, alt)
    up = (zen < 90.0).reshape(-1, n)
    grid = pd.date_range(start, end, freq=fine, inclusive="left")
    pos = np.round((fine_start - start) / fine).astype(np.int64)
    keep = (pos >= 0) & (pos < len(grid))
    covered = np.zeros(len(grid), dtype=bool)
    covered[pos[keep]] = True
    if (~covered).sum() > n:  # pragma: no cover - at most one hour at a file's ends
        raise WeatherError(f"{fr.meta.get('file')}: internal: {(~covered).sum()} fine steps without "
                           f"irradiance")
    for c, key in (("ghi_wm2", "ghi"), ("dni_wm2", "dni"), ("dhi_wm2", "dhi")):
        w = cs[key].reshape(-1, n) + CLEARSKY_FLOOR_WM2
        if c == "dni_wm2":
            w = np.where(up, w, 0.0)
        v = spread_hourly_mean(rows.loc[sel, c].to_numpy(dtype=float), w).ravel()
        arr = np.full(len(grid), np.nan)
        arr[pos[keep]] = v[keep]
        if not covered.all():  # a file's first or last hour: hold the nearest value
            arr = pd.Series(arr).ffill().bfill().to_numpy()
        out[c] = arr.reshape(-1, step_min // fine_min).mean(axis=1)

    # sun at the middle of each step
    if fine_min == step_min and covered.all():
        sp = pd.DataFrame({"apparent_zenith": np.empty(len(grid)), "azimuth": np.empty(len(grid))})
        sp.iloc[pos[keep], 0] = zen[keep]
        sp.iloc[pos[keep], 1] = sp_fine["azimuth"].to_numpy(dtype=float)[keep]
        sp.index = index + step / 2
    else:
        sp = _solar_position(index + step / 2, lat, lon, alt)
    out["solar_zenith_deg"] = sp["apparent_zenith"].to_numpy(dtype=float)
    out["solar_azimuth_deg"] = sp["azimuth"].to_numpy(dtype=float)
    frame = pd.DataFrame(out, index=index)[list(HOURLY_COLUMNS + SOLAR_COLUMNS)]
    frame.index.freq = step
    return frame, sp


def resample_hourly(hourly: pd.DataFrame, step_min: int, *, latitude: float, longitude: float,
                    altitude: float, start=None, end=None, cyclic: bool = False) -> pd.DataFrame:
    """Hourly weather, labelled at the start of each hour, to a finer time step.

    * **States** (t_oa_c, rh_oa_pct, t_dp_oa_c, p_oa_pa, wind_ms) are
      interpolated linearly in time between the instants they describe.
      Beyond the last instant they interpolate toward the first one in a
      cyclic (typical) year, and hold the last value otherwise.
    * **Irradiance** (GHI, DNI, DHI) is spread over the sub-steps of each hour
      so that the mean over the hour equals the hourly value to round-off
      (:func:`spread_hourly_mean`).  The weights of GHI, DNI and DHI are the
      clear-sky GHI, DNI and DHI (Ineichen-Perez, :func:`pvlib.clearsky.ineichen`,
      Linke turbidity ``LINKE_TURBIDITY``) at the middle of each sub-step,
      plus ``CLEARSKY_FLOOR_WM2`` (10 W/m^2).  Where the sun is well up the
      shape is that of a clear sky; where clear sky is small (dawn, dusk) it
      tends to uniform, which keeps twilight diffuse light and bounds the
      peak-to-mean ratio of low-sun hours.  DNI goes only to the sub-steps
      with the sun above the horizon; an hour with none, or whose weights are
      all zero, is spread uniformly.  Only the shape within the hour comes
      from the clear sky, never the level.

    :func:`load_weather` applies the same rules to each file's own intervals
    (for a file whose radiation hours are centred on its labels, on half-hour
    boundaries).

    Parameters
    ----------
    hourly : DataFrame
        :data:`HOURLY_COLUMNS`, hourly, tz-aware, labelled at the start of
        each hour (states at that instant, irradiance over that hour).
    step_min : int
        Time step [min], a divisor of 60.
    latitude : float
        Site latitude [degrees north].
    longitude : float
        Site longitude [degrees east].
    altitude : float
        Site altitude [m].
    start, end : Timestamp, optional
        tz-aware whole hours; the result covers ``[start, end)``.  Default: all.
    cyclic : bool, default False
        `hourly` is one full typical year whose end joins its start.

    Returns
    -------
    DataFrame
        Index at the start of each step (``freq`` set); :data:`HOURLY_COLUMNS`
        then ``solar_zenith_deg`` (apparent) and ``solar_azimuth_deg`` at the
        middle of each step [degrees].
    """
    idx = hourly.index
    _check_index(idx, "<hourly frame>")
    if len(idx) > 1 and not (np.diff(idx.asi8) == np.diff(idx.asi8)[0]).all():
        raise WeatherError("<hourly frame>: the index is not regular hourly")
    period = (idx[0], idx[-1] + _HOUR)
    fr = _FileRows(hourly[list(HOURLY_COLUMNS)].astype(float), pd.Timedelta(0), period, cyclic,
                   {"file": "<hourly frame>", "latitude": latitude, "longitude": longitude,
                    "altitude_m": altitude})
    start = period[0] if start is None else start
    end = period[1] if end is None else end
    return _resample_rows(fr, step_min, start, end)[0]


# ---------------------------------------------------------------------------
# the entry point
# ---------------------------------------------------------------------------

@functools.lru_cache(maxsize=8)
def _named_rows(source: str, tmy_year) -> _FileRows:
    """Rows of a packaged or pvlib-bundled file, read once per process (files are read-only)."""
    if source == "seoul-tmyx":
        return _epw_rows(SEOUL_TMYX_FILE, tmy_year=tmy_year)
    if source == "seoul-2018":
        return _uci_rows()
    return _tmy_rows(source, tmy_year=tmy_year)


def _source_rows(source, tmy_year) -> _FileRows:
    if isinstance(source, str) and source in SOURCES:
        return _named_rows(source, None if source == "seoul-2018" else tmy_year)
    if isinstance(source, str) and source.lower() in PVLIB_CLIMATES:
        return _named_rows(source.lower(), tmy_year)
    if isinstance(source, (str, Path)) and str(source).lower().endswith(".epw"):
        if not Path(source).exists():
            raise MissingFileError(f"EPW file not found: {source}")
        return _epw_rows(source, tmy_year=tmy_year)
    raise WeatherError(f"unknown weather source {source!r}: use one of {SOURCES}, a pvlib climate "
                     f"{tuple(PVLIB_CLIMATES)}, or the path of an .epw file")


def _wallclock(value, name) -> pd.Timestamp:
    try:
        ts = pd.Timestamp(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} is not a date or timestamp: {value!r}") from None
    if ts is pd.NaT:
        raise InputError(f"{name} is not a date or timestamp: {value!r}")
    if ts.tzinfo is not None:
        ts = ts.tz_convert(TIMEZONE).tz_localize(None)
    return ts


DEFAULT_TMY_YEAR = 2025
"""The calendar year a typical-year file is mapped to when a request names no day (:func:`load_weather`)."""


def weather_period(source="seoul-tmyx") -> tuple[pd.Timestamp, pd.Timestamp, bool]:
    """The period a weather source covers, ``[first, end)`` as Asia/Seoul wall-clock Timestamps, and whether
    it is a typical year (which serves any year, :func:`load_weather`; its period is then that of
    :data:`DEFAULT_TMY_YEAR`)."""
    fr = _source_rows(source, DEFAULT_TMY_YEAR)
    t0, t1 = (pd.Timestamp(t.tz_localize(None)).tz_localize(TIMEZONE) for t in fr.period)
    return t0, t1, bool(fr.meta.get("typical_year"))


def _requested_years(start, end) -> list[int]:
    """The calendar years a request ``start``..``end`` (inclusive days, wall clock) touches."""
    s = _wallclock(start, "start")
    if end is None:
        return [s.year]
    e = _wallclock(end, "end")
    last = e if e == e.normalize() else e.ceil("h") - pd.Timedelta(minutes=1)
    return list(range(s.year, max(s.year, last.year) + 1))


def load_weather(source="seoul-tmyx", *, step_min: int = 5, start=None, end=None,
                 tmy_year: int | None = None) -> pd.DataFrame:
    """Outdoor weather and façade irradiance at the emulator's time step.

    Parameters
    ----------
    source : str or Path, default "seoul-tmyx"
        ``"seoul-tmyx"`` (Seoul TMYx 2007-2021 typical year), ``"seoul-2018"``
        (Seoul measured, 2017-12-01 to 2018-11-30), the name of a pvlib
        bundled climate (:data:`PVLIB_CLIMATES`), or the path of an EPW file.
    step_min : int, default 5
        Time step [min], a divisor of 60.
    start, end : str, date or Timestamp, optional
        First and last day, inclusive: ``end="2025-08-31"`` includes that
        whole day.  A `start` with a time of day is floored to the hour, an
        `end` with a time of day is an inclusive instant rounded up to the next
        whole hour.  Naive values are ``Asia/Seoul`` wall-clock time.  Outside
        the file's period: :class:`WeatherError` naming that period.
    tmy_year : int, optional
        Calendar year of a typical-year file, whose months come from different
        years: every row keeps its month, day and hour.  By default a typical
        year serves **any** requested year, as a building simulation runs a
        typical year for any run period: the rows of each requested calendar
        year are that year's (a request across New Year joins two copies of the
        typical year, which is cyclic), and :data:`DEFAULT_TMY_YEAR` when no
        ``start`` is given.  In a leap year, 29 February repeats the 28th's
        rows of a 365-day file.  An actual-year file (``"seoul-2018"``, an EPW
        of one real year) serves its own period only and ignores this.

    Returns
    -------
    DataFrame
        Columns :data:`COLUMNS`, float64; a regular tz-aware ``Asia/Seoul``
        index with ``freq`` set, labelled at the START of each step.  States
        are the values at that instant, irradiance (GHI, DNI, DHI, façades) the
        mean over the step, the solar angles those of its middle.  ``attrs``:
        ``source``, ``latitude`` [deg N], ``longitude`` [deg E], ``altitude_m``
        [m], ``credit``, and ``file``, ``step_min``, ``utc_offset_h``,
        ``typical_year``, ``irradiance_interval``, ``repairs``.

    Notes
    -----
    A climate whose file is not in UTC+9 (the pvlib US files) keeps its own
    local standard time as the wall-clock time, labelled ``Asia/Seoul``, so
    that the building's daily schedule meets that climate's local day; the
    sun is placed from the true instants.  ``attrs["utc_offset_h"]`` is the
    file's offset.

    The rules are in :func:`resample_hourly` (time step), :func:`facade_irradiance`
    (façades), :func:`validate_hourly` (bad data), :func:`read_epw` and
    :func:`read_seoul_2018` (time labels of the files).
    """
    step_min = _check_step(step_min)
    if tmy_year is None:
        fr = _source_rows(source, DEFAULT_TMY_YEAR)
        if fr.meta.get("typical_year") and start is not None:
            years = _requested_years(start, end)
            if len(years) > 1:
                parts = [load_weather(source, step_min=step_min, tmy_year=y,
                                      start=start if y == years[0] else f"{y}-01-01",
                                      end=end if y == years[-1] else f"{y}-12-31") for y in years]
                frame = pd.concat(parts)
                frame.index = pd.DatetimeIndex(frame.index, freq=f"{step_min}min")
                frame.attrs = dict(parts[0].attrs)
                return frame
            tmy_year = years[0]
        else:
            tmy_year = DEFAULT_TMY_YEAR
    fr = _source_rows(source, tmy_year)
    t0, t1 = fr.period
    tz = t0.tz
    p0, p1 = t0.tz_localize(None), t1.tz_localize(None)
    s = p0 if start is None else _wallclock(start, "start").floor("h")
    if end is None:
        e = p1
    else:
        e = _wallclock(end, "end")
        e = e + pd.Timedelta(days=1) if e == e.normalize() else e.ceil("h")
    if s < p0 or s >= p1 or e > p1:
        note = (f"; a typical year is mapped to tmy_year={tmy_year}" if fr.meta.get("typical_year")
                else "; an actual-year file serves its own period only")
        raise WeatherPeriodError(
            f"{source}: requested {_fmt_t(s)} to {_fmt_t(e)} (end exclusive) is outside the available "
            f"period {_fmt_t(p0)} to {_fmt_t(p1)} (file {Path(str(fr.meta.get('file'))).name}{note})")
    if s >= e:
        raise WeatherError(f"{source}: start {_fmt_t(s)} is not before end {_fmt_t(e)}")
    frame, sp = _resample_rows(fr, step_min, s.tz_localize(tz), e.tz_localize(tz))
    lat, lon, alt = fr.meta["latitude"], fr.meta["longitude"], fr.meta["altitude_m"]
    poa = facade_irradiance(sp.index, frame["ghi_wm2"].to_numpy(), frame["dni_wm2"].to_numpy(),
                            frame["dhi_wm2"].to_numpy(), lat, lon, alt, solar_position=sp)
    for c in FACADE_AZIMUTHS:
        frame[c] = poa[c].to_numpy()
    frame = frame[list(COLUMNS)]
    wall = frame.index.tz_localize(None)
    frame.index = pd.DatetimeIndex(wall.tz_localize(TIMEZONE), freq=f"{step_min}min")
    frame.attrs = {
        "source": str(source), "latitude": lat, "longitude": lon, "altitude_m": alt,
        "credit": fr.meta["credit"], "file": fr.meta.get("file"), "step_min": step_min,
        "utc_offset_h": fr.meta.get("utc_offset_h"), "typical_year": fr.meta.get("typical_year"),
        "irradiance_interval": fr.meta.get("irradiance_interval"),
        "repairs": list(fr.meta.get("repairs", [])),
        "flags": site_flags(frame, alt, name=Path(str(fr.meta.get("file") or source)).name),
    }
    return frame


SITE_GHI_EXCESS_WM2 = 10.0
"""An hour whose mean GHI exceeds the site's extraterrestrial horizontal irradiance by more than this is flagged
[W/m^2]."""
SITE_PRESSURE_BAND_PA = 10000.0
"""A pressure farther than this from the standard atmosphere at the site's altitude is flagged [Pa]."""


def site_flags(frame: pd.DataFrame, altitude_m: float, *, name: str = "weather") -> list[str]:
    """Values physically impossible *for the site*, flagged (logged as warnings, kept in ``attrs["flags"]``).

    The global ranges of :func:`validate_hourly` refuse what no site can have; these depend on where the file
    says it is: an hour's mean GHI above the extraterrestrial irradiance on a horizontal plane at the site
    (:func:`pvlib.irradiance.get_extra_radiation` times the cosine of the file's solar zenith, by
    :data:`SITE_GHI_EXCESS_WM2`: sunshine at night, a shifted time zone or wrong coordinates), and a pressure
    more than :data:`SITE_PRESSURE_BAND_PA` from the standard atmosphere at the site's altitude
    (:func:`pvlib.atmosphere.alt2pres`: a file of another altitude or in other units). The values are kept.
    """
    import pvlib

    flags = []
    step = pd.Timedelta(frame.index.freq) if frame.index.freq is not None else pd.Timedelta(minutes=5)
    cosz = np.maximum(np.cos(np.radians(frame["solar_zenith_deg"].to_numpy(float))), 0.0)
    etr = pvlib.irradiance.get_extra_radiation(frame.index + step / 2).to_numpy(float) * cosz
    h = pd.DataFrame({"ghi": frame["ghi_wm2"].to_numpy(float), "etr": etr}, index=frame.index).resample("1h").mean()
    bad = (h["ghi"] > h["etr"] + SITE_GHI_EXCESS_WM2).to_numpy()
    if bad.any():
        flags.append(f"{name}: {int(bad.sum())} hour(s) with GHI above the site's extraterrestrial irradiance "
                     f"(e.g. {_examples(h.index[bad])}; largest excess {float((h['ghi'] - h['etr'])[bad].max()):.0f} "
                     f"W/m^2): sunshine at night, a shifted time zone or wrong site coordinates?")
    p_std = float(pvlib.atmosphere.alt2pres(float(altitude_m)))
    p = frame["p_oa_pa"].to_numpy(float)
    off = np.abs(p - p_std) > SITE_PRESSURE_BAND_PA
    if off.any():
        flags.append(f"{name}: {int(off.sum())} step(s) with a pressure more than {SITE_PRESSURE_BAND_PA / 1000:g} "
                     f"kPa from the standard atmosphere at the site's {altitude_m:g} m ({p_std / 1000:.1f} kPa), e.g. "
                     f"{_examples(frame.index[off], p[off])} Pa")
    for f in flags:
        logger.warning(f)
    return flags

"""Office calendar and schedules: working days, AHU hours, internal-gain profiles."""
from __future__ import annotations

import holidays
import numpy as np
import pandas as pd

# Hourly fractions of peak for a weekday office, hour h covers [h, h+1).
# After ASHRAE 90.1 User's Manual (G-series office schedules), shifted to
# Korean office hours (lunch 12-13).
OCCUPANCY_WEEKDAY = np.array(
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.1, 0.6, 0.95, 0.95, 0.95,
     0.5, 0.95, 0.95, 0.95, 0.9, 0.7, 0.3, 0.1, 0.05, 0.0, 0.0, 0.0]
)
LIGHTING_WEEKDAY = np.array(
    [0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.1, 0.3, 0.9, 0.9, 0.9, 0.9,
     0.8, 0.9, 0.9, 0.9, 0.9, 0.8, 0.5, 0.3, 0.2, 0.1, 0.05, 0.05]
)
EQUIPMENT_WEEKDAY = np.array(
    [0.15, 0.15, 0.15, 0.15, 0.15, 0.15, 0.2, 0.5, 0.9, 0.9, 0.9, 0.9,
     0.8, 0.9, 0.9, 0.9, 0.9, 0.8, 0.5, 0.3, 0.25, 0.2, 0.15, 0.15]
)
OCCUPANCY_OFF = np.zeros(24)
LIGHTING_OFF = np.full(24, 0.05)
EQUIPMENT_OFF = np.full(24, 0.15)


def working_days(index: pd.DatetimeIndex, country: str = "KR") -> np.ndarray:
    """True for samples on a working day: Monday-Friday and not a public holiday of ``country``.

    Holidays (for South Korea, the default, incl. lunar-calendar ones and substitute days) come from the
    ``holidays`` package's calendar of ``country`` (ISO 3166 code) for the years in ``index``.
    """
    years = sorted(set(index.year))
    kr = holidays.country_holidays(country, years=years)
    dates = index.date
    unique = pd.unique(dates)
    free = {d for d in unique if d in kr}
    is_free = np.fromiter((d in free for d in dates), bool, len(dates))
    return (index.day_of_week < 5) & ~is_free


def hour_of_day(index: pd.DatetimeIndex) -> np.ndarray:
    """Local clock time as a fractional hour [h]."""
    return index.hour + index.minute / 60.0 + index.second / 3600.0


def gain_fractions(index: pd.DatetimeIndex, working: np.ndarray, day_factor: np.ndarray):
    """Occupancy, lighting and equipment fractions of peak at each sample [-].

    ``day_factor`` (one value per sample) scales the day's occupancy and plug loads
    (absences, meetings): the building is not the same every weekday.
    """
    hour = index.hour.to_numpy()
    occ = np.where(working, OCCUPANCY_WEEKDAY[hour], OCCUPANCY_OFF[hour]) * day_factor
    light = np.where(working, LIGHTING_WEEKDAY[hour], LIGHTING_OFF[hour])
    equip = np.where(working, EQUIPMENT_WEEKDAY[hour] * day_factor, EQUIPMENT_OFF[hour])
    return occ, light, equip


def ahu_on(index: pd.DatetimeIndex, working: np.ndarray, start_hour: float, stop_hour: float):
    """AHU run signal: working days between ``start_hour`` and ``stop_hour`` [h]."""
    h = hour_of_day(index)
    return working & (h >= start_hour) & (h < stop_hour)


def in_window(index: pd.DatetimeIndex, start_hour: float, end_hour: float) -> np.ndarray:
    """True inside a daily clock window that may wrap past midnight (e.g. 22-08 h)."""
    h = hour_of_day(index)
    if start_hour <= end_hour:
        return (h >= start_hour) & (h < end_hour)
    return (h >= start_hour) | (h < end_hour)

"""What the submodels may see of a BAS frame, and how it is split for calibration.

The submodels are calibrated on what a real building automation system records:
the emulator's BAS points and the weather, never its hidden ``true_`` columns,
which exist only to judge them. :func:`bas_view` enforces that.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from ..errors import InputError
from ..psychrometrics import AIR_DENSITY_KG_M3

TRUTH_PREFIX = "true_"

# What the modeller knows of the plant: its nameplate (paper Table 1, §4.1).
SUPPLY_AIR_M3H = 32820.0
"""Constant supply air volume of the reference AHU [m3/h] (paper Table 1)."""
SUPPLY_AIR_KGS = SUPPLY_AIR_M3H * AIR_DENSITY_KG_M3 / 3600.0
"""Supply air mass flow with the fan on [kg/s] (10.94)."""
SHR = 0.8
"""Sensible heat ratio the paper fixes to turn sensible into total coil duty [-] (eq. 5)."""
SATURATED_VALVE_PCT = 95.0
"""A coil valve at or above this opening is saturated [%]: the coil delivers what its water allows, not what the
zone asks, so the zone-load model leaves such steps out of its fit. On the emulated building the coil's duty
follows the floor's holding duty closely below this opening and falls far short of it above."""


def saturated_mask(frame: pd.DataFrame, valve_pct: float = SATURATED_VALVE_PCT) -> np.ndarray:
    """Steps with the fan on and the coil valve at or above ``valve_pct`` [%] (all False without ``valve_pct``)."""
    if "valve_pct" not in frame.columns:
        return np.zeros(len(frame), bool)
    valve = frame["valve_pct"].to_numpy(float)
    return (frame["fan_on"].to_numpy(float) > 0.5) & np.isfinite(valve) & (valve >= float(valve_pct))


def bas_view(frame: pd.DataFrame) -> pd.DataFrame:
    """The frame without its hidden truths (a copy)."""
    return frame.loc[:, [c for c in frame.columns if not c.startswith(TRUTH_PREFIX)]].copy()


def require_columns(frame: pd.DataFrame, columns, what: str) -> None:
    """Refuse a frame that lacks any of ``columns`` or offers a hidden truth as input."""
    leaked = [c for c in columns if c.startswith(TRUTH_PREFIX)]
    if leaked:
        raise InputError(f"{what}: hidden truth column(s) {leaked} cannot be a model input")
    missing = [c for c in columns if c not in frame.columns]
    if missing:
        raise InputError(f"{what}: frame lacks column(s) {missing}")


def columnwise_prediction(frame, columns, output: str, fn, what: str) -> pd.DataFrame:
    """``fn`` of the frame's ``columns`` (as float arrays, in that order) as a one-column frame ``output`` on the
    frame's index: the contract's ``predict(frame)`` of a model whose array form takes its inputs one by one."""
    if not isinstance(frame, pd.DataFrame):
        raise InputError(f"{what}: needs a DataFrame with the columns {list(columns)}, got {type(frame).__name__}")
    require_columns(frame, columns, what)
    return pd.DataFrame({output: fn(*(frame[c].to_numpy(float) for c in columns))}, index=frame.index)


def operating_mask(frame: pd.DataFrame) -> np.ndarray:
    """The steps a day-ahead plan covers: the BAS schedule's occupied mode (``occupied_on``) where the
    frame records it, else the fan status (``fan_on``). An optimal start runs the fans earlier."""
    col = "occupied_on" if "occupied_on" in frame.columns else "fan_on"
    return frame[col].to_numpy(float) > 0.5


def operating_days(frame: pd.DataFrame) -> list:
    """Dates on which the AHU ran (``fan_on``), in order."""
    on = frame["fan_on"].to_numpy().astype(bool)
    return sorted(set(frame.index[on].date))


def iso_weeks(frame: pd.DataFrame) -> list[tuple[str, pd.DataFrame]]:
    """The frame cut into calendar weeks (Monday first), labelled ``YYYY-Www``."""
    iso = frame.index.isocalendar()
    labels = np.array([f"{y}-W{w:02d}" for y, w in zip(iso["year"], iso["week"])], dtype=object)
    return [(lab, frame.loc[labels == lab]) for lab in dict.fromkeys(labels)]


SEASON = ("2025-07-01", "2025-09-30")
"""The emulated summer the submodels are calibrated and tested on by default (the paper's July-September of
the typical year, mapped to 2025)."""

SPLIT_FRACTIONS = {
    # The paper's RC protocol: the first two weeks train, the next four test.
    "zone_load": {"train": (0.0, 14 / 92), "test": (14 / 92, 42 / 92)},
    # Six weeks to fit (the last of them picks the ensemble weight), two test weeks.
    "humidity": {"train": (0.0, 42 / 92), "test": (42 / 92, 56 / 92)},
    "coil": {"train": (0.0, 42 / 92), "test": (42 / 92, 1.0)},
    "tes": {"train": (0.0, 42 / 92), "test": (42 / 92, 1.0)},
}
"""Each submodel's train and test days as fractions ``[from, to)`` of a calibration period's days: on a
July-September of 92 days exactly the paper's calendar splits (:data:`SPLITS`), on any other period the same
shares (:func:`splits_for`)."""
MARGIN_FRACTION = (62 / 92, 1.0)
"""The share of a calibration period the robust margins are calibrated on in closed loop
(:mod:`tescharge.planning.margins`): its last weeks (September of a July-September), on which no submodel is
fitted."""


def _period_days(first, last) -> pd.DatetimeIndex:
    days = pd.date_range(pd.Timestamp(first).normalize(), pd.Timestamp(last).normalize(), freq="D")
    if len(days) < 2:
        raise InputError(f"a calibration period needs at least two days, got {first}..{last}")
    return days


def _cut(days: pd.DatetimeIndex, lo: float, hi: float) -> tuple[str, str]:
    n = len(days)
    i, j = int(round(lo * n)), max(int(round(hi * n)), int(round(lo * n)) + 1)
    return str(days[min(i, n - 1)].date()), str(days[min(j, n) - 1].date())


def splits_for(first, last) -> dict:
    """The calendar splits (inclusive days ``(first, last)`` per submodel, ``train`` and ``test``) of a
    calibration period ``first``..``last``, by :data:`SPLIT_FRACTIONS`."""
    days = _period_days(first, last)
    return {m: {k: _cut(days, *f) for k, f in fr.items()} for m, fr in SPLIT_FRACTIONS.items()}


def margin_period_for(first, last) -> tuple[str, str]:
    """The closed-loop margin days (inclusive) of a calibration period, by :data:`MARGIN_FRACTION`."""
    return _cut(_period_days(first, last), *MARGIN_FRACTION)


def frame_period(frame: pd.DataFrame) -> tuple[str, str]:
    """The first and last calendar day of a frame's index."""
    if not len(frame):
        raise InputError("the frame has no rows")
    return str(frame.index[0].date()), str(frame.index[-1].date())


SPLITS = splits_for(*SEASON)
"""The calendar splits (inclusive days) of :data:`SEASON` for each submodel: zone load trained 1-14 July and
tested 15 July-11 August; humidity 1 July-11 August and 12-25 August; coil and tank 1 July-11 August and
12 August-30 September."""
MARGIN_PERIOD = margin_period_for(*SEASON)
"""The margin days of :data:`SEASON`: September."""


def select_days(frame: pd.DataFrame, first: str, last: str) -> pd.DataFrame:
    """Rows of the calendar days ``first`` .. ``last`` (inclusive)."""
    tz = frame.index.tz
    lo = pd.Timestamp(first).tz_localize(tz)
    hi = pd.Timestamp(last).tz_localize(tz) + pd.Timedelta(days=1)
    return frame.loc[(frame.index >= lo) & (frame.index < hi)]


def split(frame: pd.DataFrame, model: str, splits: dict | None = None) -> tuple[pd.DataFrame, pd.DataFrame]:
    """``(train, test)`` of ``frame`` for one submodel: by ``splits`` (as :func:`splits_for` returns), by
    default the shares of :data:`SPLIT_FRACTIONS` of the frame's own days (:data:`SPLITS` on the default
    season)."""
    s = (splits or splits_for(*frame_period(frame)))[model]
    return select_days(frame, *s["train"]), select_days(frame, *s["test"])

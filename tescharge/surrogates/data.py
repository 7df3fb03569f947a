"""What the submodels may see of a BAS frame, and how it is split for calibration.

The submodels are calibrated on what a real building automation system records:
the emulator's BAS points and the weather, never its hidden ``true_`` columns,
which exist only to judge them. :func:`bas_view` enforces that.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

TRUTH_PREFIX = "true_"

# What the modeller knows of the plant: its nameplate (paper Table 1, §4.1).
SUPPLY_AIR_M3H = 32820.0
"""Constant supply air volume of the reference AHU [m3/h] (paper Table 1)."""
AIR_DENSITY_KG_M3 = 1.2
"""Air density that turns the rated volume flow into a mass flow [kg/m3]."""
SUPPLY_AIR_KGS = SUPPLY_AIR_M3H * AIR_DENSITY_KG_M3 / 3600.0
"""Supply air mass flow with the fan on [kg/s] (10.94)."""
SHR = 0.8
"""Sensible heat ratio the paper fixes to turn sensible into total coil duty [-] (eq. 5)."""


def bas_view(frame: pd.DataFrame) -> pd.DataFrame:
    """The frame without its hidden truths (a copy)."""
    return frame.loc[:, [c for c in frame.columns if not c.startswith(TRUTH_PREFIX)]].copy()


def require_columns(frame: pd.DataFrame, columns, what: str) -> None:
    """Refuse a frame that lacks any of ``columns`` or offers a hidden truth as input."""
    leaked = [c for c in columns if c.startswith(TRUTH_PREFIX)]
    if leaked:
        raise ValueError(f"{what}: hidden truth column(s) {leaked} cannot be a model input")
    missing = [c for c in columns if c not in frame.columns]
    if missing:
        raise ValueError(f"{what}: frame lacks column(s) {missing}")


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
"""The emulated summer the submodels are calibrated and tested on (the paper's July-September)."""

SPLITS = {
    # The paper's RC protocol: the first two weeks train, the next four test.
    "zone_load": {"train": ("2025-07-01", "2025-07-14"), "test": ("2025-07-15", "2025-08-11")},
    # Six weeks to fit (the last of them picks the ensemble weight), two test weeks.
    "humidity": {"train": ("2025-07-01", "2025-08-11"), "test": ("2025-08-12", "2025-08-25")},
    "coil": {"train": ("2025-07-01", "2025-08-11"), "test": ("2025-08-12", "2025-09-30")},
    "tes": {"train": ("2025-07-01", "2025-08-11"), "test": ("2025-08-12", "2025-09-30")},
}
MARGIN_PERIOD = ("2025-09-01", "2025-09-30")
"""The days of :data:`SEASON` the robust margins are calibrated on in closed loop (:mod:`tescharge.planning.margins`):
the season's last weeks, on which no submodel is fitted."""
"""Calendar splits (inclusive days) of :data:`SEASON` for each submodel."""


def select_days(frame: pd.DataFrame, first: str, last: str) -> pd.DataFrame:
    """Rows of the calendar days ``first`` .. ``last`` (inclusive)."""
    tz = frame.index.tz
    lo = pd.Timestamp(first).tz_localize(tz)
    hi = pd.Timestamp(last).tz_localize(tz) + pd.Timedelta(days=1)
    return frame.loc[(frame.index >= lo) & (frame.index < hi)]


def split(frame: pd.DataFrame, model: str) -> tuple[pd.DataFrame, pd.DataFrame]:
    """``(train, test)`` of ``frame`` for one submodel (:data:`SPLITS`)."""
    s = SPLITS[model]
    return select_days(frame, *s["train"]), select_days(frame, *s["test"])

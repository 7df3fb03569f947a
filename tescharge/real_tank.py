"""Reader of a real stratified chilled-water tank: reference data for the emulator's tank.

The data are 21 days of 5-min trend logs of a campus chiller plant with one
stratified chilled-water tank (about 2,650 m3, 8.4 m tall), from late March,
as two Modelica text tables (``#1``, ``float tab1(rows,cols)``, then rows):
``TES_trend_updated.txt`` and ``chiller_trend_updated.txt``.  Nobody on the
project wrote them and no licence is stated, so they are read where they lie
and never copied into the project:

* the folder named by the environment variable ``TESCHARGE_TES_PLANT_DIR``, or
* ``<repository root>/../shared/data/tes_plant`` (the team's shared folder),
  with the repository root being the folder that holds ``tescharge/``.

::

    from tescharge.real_tank import available, read_real_tank
    if available():
        tank = read_real_tank()          # 5-min frame, Asia/Seoul index
        tank.loc[tank["mode"] == "discharge", "flow_discharge_ls"]

Columns of the tank file, and what was verified
-----------------------------------------------
The meanings come from the source project's calibration models (see the
shared data README); each was checked against the numbers of the file as
follows (6,049 rows, 300 s apart, time 7,171,200 ... 9,072,000 s):

``0 -> index``
                 time [s since the start of the year].  Exactly 300 s steps,
                 day 83.0 to 104.0 of the year: 21 days, 21 x 288 + 1 rows.
``1..16 -> t_l01_c .. t_l16_c``
                 layer temperatures [C], top to bottom.  Verified: at rest
                 (no flow) the top layer is warm (median 11.3 C) and the
                 bottom cold (median 4.3 C; top above bottom on 99.9 % of idle
                 steps): a stable stratification, which would be upside down
                 (and unstable) if the order were bottom to top.
``17 -> t_avg_c``
                 tank average [C].  Verified: it IS the arithmetic mean of
                 columns 1-16, to round-off (largest difference 5e-15 K over
                 all rows): a value the logger derived, not a separate sensor.
``18 -> t_return_c``
                 warm-side (top diffuser, building return) water [C].
``19 -> t_supply_c``
                 cold-side (bottom diffuser, supply) water [C].
                 Verified as the warm and cold pipes, and only roughly as
                 "bracketing" the layers: the means are 10.2 C and 4.7 C with
                 the layers between.  While charging, col 18 follows the top
                 layer (median +0.1 K; 97 % of steps at or above the warmest
                 layer - 0.3 K) and col 19 the bottom layer (median -0.1 K).
                 While discharging, col 19 follows the bottom layer (median
                 +0.4 K) but col 18, the return from the building entering at
                 the top, is usually a little COOLER than the top layer
                 (median -0.7 K, 5-95 % range -3.4 ... +1.4 K).  With no flow
                 the pipe sensors drift (col 19 reaches 19.7 C): they are
                 meaningful only while water flows.
``20 -> flow_ls``
                 tank flow [L/s].  Its sign was ESTABLISHED from the layers,
                 not assumed, three ways:

                 1. the layer mean rises when the flow is positive (+0.386 K/h
                    on average over the 1,208 steps with flow > 0.5 L/s) and
                    falls when it is negative (-0.241 K/h over 1,864 steps),
                    i.e. warm water replaces cold: positive = discharge;
                 2. the thermocline moves as it must: counting the layers
                    colder than the mid-temperature of the profile, the cold
                    zone grows upwards while the flow is negative (charge from
                    the bottom; +31 layers summed over those steps) and
                    shrinks while it is positive (-45 layers);
                 3. the energy balance closes with that sign: a least-squares
                    fit of d(t_avg)/dt = Q / (V rho c_p) + b with
                    Q = flow x rho c_p x (col 18 - col 19) gives
                    V = 2,600 m3, within 2 % of the stated 2,650 m3 (the
                    opposite sign would give a negative volume), and a residual
                    warming b of 0.012 K/h (about 36 kW for this tank) that
                    the pipe term does not explain (ambient gains, pump heat
                    or meter bias; not resolved).

                 91 % of the positive steps fall between 14:00 and 22:00 and
                 91 % of the negative ones between 22:00 and 06:00 (night
                 charging); the flow is exactly zero otherwise (the smallest
                 non-zero magnitude is 0.87 L/s).  ``flow_discharge_ls`` is
                 therefore the file's flow unchanged (positive = discharge),
                 and ``mode`` is
                 "discharge" / "charge" for flow above / below
                 +-:data:`IDLE_FLOW_LS`, else "idle".

                 One gap in the flow log: on day 104 (14 April here),
                 08:25-10:15 (23 steps), the flow reads 0 and the chiller
                 file's building load too, but the plant mode says discharge
                 and the layer mean rises 7.51 -> 8.33 C, the cold front
                 falling by two sensors: the tank discharged and the flow was
                 logged as zero.  ``mode`` says "idle" there, as the flow
                 does; :func:`flow_gaps` finds such steps from the plant mode
                 and :func:`discharge_days` can leave their days out.

Time
----
The year is not given.  The index is ``<year>-01-01 00:00 + time`` with
``year`` = :data:`ASSUMED_YEAR` (a non-leap year, so day 83 is 25 March; in a
leap year every date would be one day earlier; weekdays are therefore not
meaningful).  The seconds are taken as local clock time: the night charging
(22:00-06:00) and the afternoon-evening discharge that this reading gives are
what a time-of-use tariff makes a plant do, whereas an offset of many hours
would put the charging in daytime.  The site and its time zone are unknown;
the index is labelled ``Asia/Seoul`` only for consistency with the rest of the
package (whose data are all Seoul), not because the plant is in Seoul.

The chiller file (:func:`read_real_plant`)
------------------------------------------
11 columns, same time column.  Decoded only what the physics (or an exact
identity) verifies:

* col 10, plant mode 0-3: mode 2 holds on exactly the 1,864 steps with a
  negative (charging) tank flow, mode 3 on the 1,208 steps with a positive
  (discharging) one, plus the 23 steps of the flow-log gap above (which is
  how that gap was found); modes 0 and 1 have no tank flow, and in them the
  layer mean stays put (+0.004 K/h in mode 1, 0.000 in mode 0).  Mode 1 is
  the chiller serving the building directly (col 7 > 0), mode 0 the plant at
  rest (building load zero).  Hence ``plant_mode``
  "off" / "chiller_direct" / "charge" / "discharge".
* col 6, building load [W] -> ``q_building_kw``: in mode 3 it equals
  tank flow x 4,182.7448 J/(L K) x (col 18 - col 19) of the tank file to
  round-off (1,206 steps), in mode 1 it equals col 7 x 4,182.7448 x
  (col 3 - col 1) to round-off (498 steps): the logger's own Q = V rho c_p dT.
  That identity also fixes col 7 as the chiller-to-building flow [L/s]
  (``flow_chiller_building_ls``), col 3 as the building return [C]
  (``t_building_return_c``) and col 1 as the chiller supply to the building
  [C] (``t_chiller_supply_c``), as meaningful in mode 1 only.
* col 9, outdoor air temperature [C] -> ``t_oa_c``: 8.4-30.2 C, a daily cycle
  with its minimum at 05:00-07:00 and its maximum at 15:00-16:00, correlated
  with the building load (r = 0.75).  Plausibility, not a balance.
* NOT decoded: cols 2, 4, 5 and 8.  Col 5 equals col 8 while charging and is a
  flow-like 40-60, but 1.40 +- 0.13 times the tank's charging flow (not a
  constant factor, so not a unit), so a mass balance with the tank does not
  close; cols 2 and 4 look like cold-water temperatures (means 4.3 and 6.0 C)
  whose place in the loop could not be pinned down in reasonable time.  They are left out rather than guessed.

The outlet forms scored on this tank are in
:func:`tescharge.studies.validation.tes.mixing_outlet_metrics`.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pandas as pd

from .errors import InputError, MissingFileError

ENV_VAR = "TESCHARGE_TES_PLANT_DIR"
"""Environment variable naming the folder that holds the two trend files."""

TES_FILE = "TES_trend_updated.txt"
CHILLER_FILE = "chiller_trend_updated.txt"

ASSUMED_YEAR = 2025
"""Calendar year given to the seconds-of-year time column (not in the data)."""

TIMEZONE = "Asia/Seoul"
"""Label of the index, for consistency with the package; the site's zone is unknown."""

IDLE_FLOW_LS = 0.5
"""Tank flow magnitude below which a step is "idle" [L/s] (non-zero flows are >= 0.87 L/s)."""

DISCHARGE_SIGN = +1.0
"""Factor turning the file's flow into ``flow_discharge_ls``: established in the module docstring."""

LAYER_COLUMNS = tuple(f"t_l{i:02d}_c" for i in range(1, 17))
TES_COLUMNS = ("time_s",) + LAYER_COLUMNS + ("t_avg_c", "t_return_c", "t_supply_c", "flow_ls")
CHILLER_COLUMNS = ("time_s", "t_chiller_supply_c", "c2", "t_building_return_c", "c4", "c5",
                   "q_building_w", "flow_chiller_building_ls", "c8", "t_oa_c", "plant_mode_code")
PLANT_MODES = {0: "off", 1: "chiller_direct", 2: "charge", 3: "discharge"}

_T_RANGE_C = (-5.0, 45.0)      # chilled water, pipes that warm up at rest, outdoor air
_FLOW_RANGE_LS = (-1000.0, 1000.0)


def tes_plant_dir() -> Path | None:
    """Folder of the real plant's trend files, or None when it is absent.

    ``$TESCHARGE_TES_PLANT_DIR`` when set, else ``<repository root>/../shared/data/tes_plant``.
    """
    env = os.environ.get(ENV_VAR)
    folder = Path(env).expanduser() if env else Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "tes_plant"
    folder = folder.resolve()
    return folder if (folder / TES_FILE).is_file() else None


def available() -> bool:
    """True when the real tank's trend file can be read."""
    return tes_plant_dir() is not None


def _folder(folder) -> Path:
    if folder is not None:
        path = Path(folder).expanduser()
        if not (path / TES_FILE).is_file():
            raise MissingFileError(f"real tank data: no {TES_FILE} in {path}")
        return path
    found = tes_plant_dir()
    if found is None:
        env = os.environ.get(ENV_VAR)
        where = (f"${ENV_VAR}={env}" if env else
                 f"<repository root>/../shared/data/tes_plant (set ${ENV_VAR} to point elsewhere)")
        raise MissingFileError(f"real tank data not found: no {TES_FILE} in {where}")
    return found


def read_modelica_table(path, columns) -> np.ndarray:
    """Read a Modelica text table (``#1``, ``float tab1(rows,cols)``, rows) and check it.

    Parameters
    ----------
    path : path-like
        The file.
    columns : sequence of str
        Names of the columns, used in error messages; their number must match the header.

    Returns
    -------
    ndarray, shape (rows, cols), float64

    Raises
    ------
    ValueError
        Naming the file, the line (and data row) and the column of the first problem:
        a bad header, a row of the wrong length, a value that is not a finite number,
        a row count that differs from the header.
    """
    path = Path(path)
    name = path.name
    with open(path, encoding="ascii", errors="replace") as fh:
        lines = fh.read().splitlines()
    if not lines or lines[0].strip() != "#1":
        raise InputError(f"{name}: line 1 must be '#1' (Modelica text table), found {lines[0][:40]!r}"
                         if lines else f"{name}: empty file")
    header = lines[1].strip() if len(lines) > 1 else ""
    try:
        decl, shape = header.split("(", 1)
        if not decl.split()[0] == "float" or not shape.endswith(")"):
            raise ValueError
        n_rows, n_cols = (int(v) for v in shape[:-1].split(","))
    except ValueError:
        raise InputError(f"{name}: line 2 must read 'float tab1(rows,cols)', found {header[:60]!r}") from None
    if n_cols != len(columns):
        raise InputError(f"{name}: header declares {n_cols} columns, expected {len(columns)}")
    data = np.empty((n_rows, n_cols))
    row = 0
    for lineno, line in enumerate(lines[2:], start=3):
        text = line.strip()
        if not text or text.startswith("#"):
            continue
        if row >= n_rows:
            raise InputError(f"{name}: line {lineno}: more data rows than the {n_rows} the header declares")
        fields = text.split()
        if len(fields) != n_cols:
            raise InputError(f"{name}: line {lineno} (data row {row + 1}): {len(fields)} values, "
                             f"expected {n_cols}")
        for j, field in enumerate(fields):
            try:
                value = float(field)
            except ValueError:
                raise InputError(f"{name}: line {lineno} (data row {row + 1}), column {j} "
                                 f"({columns[j]}): {field!r} is not a number") from None
            if not np.isfinite(value):
                raise InputError(f"{name}: line {lineno} (data row {row + 1}), column {j} "
                                 f"({columns[j]}): {field!r} is not a finite number")
            data[row, j] = value
        row += 1
    if row != n_rows:
        raise InputError(f"{name}: {row} data rows, the header declares {n_rows}")
    return data


def _check_time_and_ranges(data: np.ndarray, columns, name: str, ranges: dict) -> None:
    t = data[:, 0]
    bad = np.flatnonzero(np.diff(t) <= 0)
    if bad.size:
        i = int(bad[0]) + 1
        raise InputError(f"{name}: line {i + 3} (data row {i + 1}), column 0 (time_s): time {t[i]:g} s "
                         f"does not increase (previous {t[i - 1]:g} s)")
    if t[0] < 0 or t[-1] > 366 * 86400:
        i = 0 if t[0] < 0 else len(t) - 1
        raise InputError(f"{name}: line {i + 3} (data row {i + 1}), column 0 (time_s): {t[i]:g} s is "
                         "not a time of the year")
    for j, (lo, hi) in ranges.items():
        out = np.flatnonzero((data[:, j] < lo) | (data[:, j] > hi))
        if out.size:
            i = int(out[0])
            raise InputError(f"{name}: line {i + 3} (data row {i + 1}), column {j} ({columns[j]}): "
                             f"{data[i, j]:g} outside the plausible {lo:g} ... {hi:g}")


def _index(seconds: np.ndarray, year: int) -> pd.DatetimeIndex:
    start = pd.Timestamp(year=year, month=1, day=1, tz=TIMEZONE)
    idx = start + pd.to_timedelta(np.round(seconds).astype("int64"), unit="s")
    return pd.DatetimeIndex(idx, name="time")


def read_real_tank(folder=None, *, year: int = ASSUMED_YEAR) -> pd.DataFrame:
    """The real tank's 5-min trend: 16 layers, average, pipes, flow and mode.

    Parameters
    ----------
    folder : path-like, optional
        Folder holding ``TES_trend_updated.txt``; default :func:`tes_plant_dir`.
    year : int, default :data:`ASSUMED_YEAR`
        Calendar year given to the file's seconds-of-year (not in the data).

    Returns
    -------
    DataFrame
        Tz-aware ``Asia/Seoul`` index (see the module docstring: the true zone is
        unknown); columns ``t_l01_c`` ... ``t_l16_c`` (top to bottom) [C],
        ``t_avg_c`` [C], ``t_return_c`` [C], ``t_supply_c`` [C], ``flow_ls`` (as
        logged) [L/s], ``flow_discharge_ls`` (positive = discharge) [L/s] and
        ``mode`` ("charge" / "discharge" / "idle").  ``attrs`` hold the source file.

    Raises
    ------
    FileNotFoundError
        When the data are not there.
    ValueError
        When the file is malformed: the message names the file, the line (data
        row) and the column.
    """
    path = _folder(folder) / TES_FILE
    data = read_modelica_table(path, TES_COLUMNS)
    ranges = {j: _T_RANGE_C for j in range(1, 20)}
    ranges[20] = _FLOW_RANGE_LS
    _check_time_and_ranges(data, TES_COLUMNS, path.name, ranges)
    frame = pd.DataFrame(data[:, 1:], columns=list(TES_COLUMNS[1:]), index=_index(data[:, 0], year))
    frame["flow_discharge_ls"] = DISCHARGE_SIGN * frame["flow_ls"]
    q = frame["flow_discharge_ls"].to_numpy()
    frame["mode"] = np.where(q > IDLE_FLOW_LS, "discharge", np.where(q < -IDLE_FLOW_LS, "charge", "idle"))
    frame.attrs = {"source": str(path), "year_assumed": year, "timezone_assumed": TIMEZONE}
    return frame


def read_real_plant(folder=None, *, year: int = ASSUMED_YEAR) -> pd.DataFrame:
    """The columns of the chiller trend that could be verified (module docstring).

    Returns
    -------
    DataFrame
        Same index as :func:`read_real_tank`; columns ``plant_mode_code`` (0-3),
        ``plant_mode`` ("off" / "chiller_direct" / "charge" / "discharge"),
        ``q_building_kw`` [kW], ``t_oa_c`` [C], and, meaningful in mode 1 only,
        ``flow_chiller_building_ls`` [L/s], ``t_chiller_supply_c`` [C],
        ``t_building_return_c`` [C].

    Raises
    ------
    FileNotFoundError, ValueError
        As :func:`read_real_tank`.
    """
    path = _folder(folder) / CHILLER_FILE
    if not path.is_file():
        raise MissingFileError(f"real plant data: no {CHILLER_FILE} in {path.parent}")
    data = read_modelica_table(path, CHILLER_COLUMNS)
    _check_time_and_ranges(data, CHILLER_COLUMNS, path.name, {1: _T_RANGE_C, 3: _T_RANGE_C, 9: _T_RANGE_C,
                                                             7: (0.0, 1000.0)})
    code = data[:, 10]
    bad = np.flatnonzero(~np.isin(code, list(PLANT_MODES)))
    if bad.size:
        i = int(bad[0])
        raise InputError(f"{path.name}: line {i + 3} (data row {i + 1}), column 10 (plant_mode_code): "
                         f"{code[i]:g} is not one of 0, 1, 2, 3")
    frame = pd.DataFrame(index=_index(data[:, 0], year))
    frame["plant_mode_code"] = code.astype(int)
    frame["plant_mode"] = [PLANT_MODES[int(c)] for c in code]
    frame["q_building_kw"] = data[:, 6] / 1000.0
    frame["t_oa_c"] = data[:, 9]
    frame["flow_chiller_building_ls"] = data[:, 7]
    frame["t_chiller_supply_c"] = data[:, 1]
    frame["t_building_return_c"] = data[:, 3]
    frame.attrs = {"source": str(path), "year_assumed": year, "timezone_assumed": TIMEZONE}
    return frame


def flow_gaps(tank: pd.DataFrame, plant: pd.DataFrame) -> pd.Series:
    """Steps whose plant mode says the tank charges or discharges while its flow reads idle.

    Parameters
    ----------
    tank, plant : DataFrame
        From :func:`read_real_tank` and :func:`read_real_plant` (same index).
    """
    plant = plant.reindex(tank.index)
    moving = plant["plant_mode"].isin(["charge", "discharge"])
    return (moving & (tank["mode"] == "idle")).rename("flow_gap")


def discharge_days(tank: pd.DataFrame, plant: pd.DataFrame | None = None) -> pd.Series:
    """Volume discharged per calendar day [m3], complete days only, largest first.

    With ``plant`` (:func:`read_real_plant`), days holding a :func:`flow_gaps` step are left out
    (their logged volume is short).
    """
    step_s = tank.index.to_series().diff().dt.total_seconds().median()
    vol = tank["flow_discharge_ls"].clip(lower=0.0) * step_s / 1000.0
    by_day = vol.groupby(tank.index.date).sum()
    counts = tank.groupby(tank.index.date).size()
    keep = counts[counts >= int(round(86400 / step_s))].index
    if plant is not None:
        gaps = flow_gaps(tank, plant)
        bad = set(gaps.index[gaps.to_numpy()].date)
        keep = [d for d in keep if d not in bad]
    return by_day.loc[keep].sort_values(ascending=False)


# ---------------------------------------------------------------------------------------------
# the TES outlet forms on the real tank, leave one day out
# ---------------------------------------------------------------------------------------------

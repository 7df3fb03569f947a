"""A building's BAS export, read and checked before the submodels are fitted on it.

The schema (:data:`SCHEMA`, printed by ``tescharge schema``) is the paper's Table 2 points with the names and
units of the emulator's BAS frame (:func:`tescharge.emulator.bas.bas_frame`), so an emulated season without its
hidden ``true_`` columns is a valid input. :func:`read_bas` reads a CSV or Parquet file; :func:`check_bas`
turns any such frame into the 5-min frame the calibration expects, or refuses it with a message that names the
file, column and rows. Every repair it makes is documented in its return value (and in the calibration's
``meta.json``):

* **time**: a ``time`` column (or the index) in ISO 8601 with a UTC offset, converted to Asia/Seoul; naive times
  are taken as Asia/Seoul wall clock (said so); duplicated times are refused; an unsorted file is sorted.
* **step**: 1-min data is averaged to 5 min (status points by a 3-of-5 majority, as the BAS preprocessing of
  the paper does); 5-min data is kept; any other regular step is refused.
* **units**: a temperature column whose median lies above 45 is taken as °F and converted; an RH, valve or
  percentage column whose values all lie in [0, 1] is taken as a fraction and multiplied by 100; a status
  column must hold 0/1 (or true/false, on/off).
* **bad values**: text in a numeric column is refused (column, first rows); values outside the column's
  physical range (:data:`SCHEMA`) become gaps.
* **stuck sensors**: an analog point that does not change for more than :data:`STUCK_HOURS` while the fans run
  becomes a gap over that run.
* **gaps**: missing steps are added; gaps of a required point up to :data:`MAX_FILL_MIN` are interpolated
  (status points held); a day with a longer gap in a required point (or in the irradiance, when given) is left
  out of the fit (named); the outdoor pressure is interpolated over any gap, the occupied mode falls back to
  the fan status, other optional points keep their gaps.
* **enough data**: at least :data:`MIN_OPERATING_DAYS` operating days remain, or the file is refused.
* **tank layers**: the 16 layer sensors give the tank average and the stratification. Missing ones are
  interpolated in height between the sensors there are (the top and bottom sensors standing in for layers 1
  and 16); with none at all the tank average is reconstructed
  from the energy balance (:func:`energy_balance_average_c`: the discharge ``m c_p (T_ret - T_sup)`` less the
  heat pump's ``q_hp_kw`` over the tank's capacity, anchored every day at the outlet of its first discharge step,
  when a charged tank is uniform) and written to every layer, and a warning says that the outlet model is then
  fitted on a reconstructed state.
* **charge variation**: the nightly charge (the tank outlet at the first discharge of each day) spanning less
  than :data:`MIN_CHARGE_SPAN_K` gives a warning: warm charges are then extrapolated by the outlet model.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from .. import TIMEZONE
from ..errors import TeschargeError
from ..surrogates.zone_load import FACADE_COLUMNS

log = logging.getLogger("tescharge.planning")


class BASError(TeschargeError, ValueError):
    """A BAS file or frame that cannot be calibrated on; the message names the file, column and rows."""


@dataclass(frozen=True)
class Point:
    """One BAS point of the schema."""

    name: str
    unit: str
    required: bool
    lo: float
    hi: float
    description: str


_LAYERS = tuple(f"t_tes_l{i:02d}_c" for i in range(1, 17))
SCHEMA: tuple[Point, ...] = (
    Point("t_oa_c", "°C", True, -40, 55, "outdoor air dry bulb"),
    Point("rh_oa_pct", "%", True, 0, 100, "outdoor air relative humidity"),
    Point("p_oa_pa", "Pa", False, 60000, 110000, "outdoor air pressure (default: standard atmosphere at the "
                                                  "site's altitude)"),
    Point("t_ra_c", "°C", True, 5, 45, "return air (the reference floor's AHU)"),
    Point("rh_ra_pct", "%", True, 0, 100, "return air relative humidity"),
    Point("t_sa_c", "°C", True, 0, 40, "supply air"),
    Point("t_ma_c", "°C", True, -40, 55, "mixed air (before the coil)"),
    Point("t_ea_c", "°C", False, -40, 55, "exhaust air (recorded, not used)"),
    Point("t_set_c", "°C", True, 10, 35, "zone temperature setpoint"),
    Point("valve_pct", "%", True, 0, 100, "cooling coil valve opening"),
    Point("t_chws_c", "°C", True, 0, 30, "chilled water to the coil (plate exchanger's secondary side)"),
    Point("t_chwr_c", "°C", True, 0, 40, "chilled water back from the coil"),
    Point("fan_on", "0/1", True, 0, 1, "AHU supply fan status"),
    Point("occupied_on", "0/1", False, 0, 1, "occupied mode of the BAS schedule (default: fan_on)"),
    Point("m_tes_kgs", "kg/s", True, -500, 500, "water flow through the tank, positive while it discharges "
                                                "(to the building), negative while it charges"),
    Point("t_tes_sup_c", "°C", True, 0, 30, "tank outlet to the plate exchanger (bottom diffuser)"),
    Point("t_tes_ret_c", "°C", True, 0, 40, "water returned to the tank (top diffuser)"),
    *(Point(c, "°C", False, 0, 40, f"tank layer sensor {i} (1 = top, 16 = bottom; missing ones are interpolated "
                                  f"in height, none at all: the energy balance)")
      for i, c in enumerate(_LAYERS, start=1)),
    Point("t_tes_top_c", "°C", False, 0, 40, "tank top sensor"),
    Point("t_tes_bot_c", "°C", False, 0, 40, "tank bottom sensor"),
    Point("hp_on", "0/1", False, 0, 1, "heat pump status"),
    Point("q_hp_kw", "kW", True, 0, 100000, "heat pump cooling output (charging)"),
    Point("p_hp_kw", "kW", False, 0, 100000, "heat pump electric input"),
    Point("t_hp_sup_c", "°C", False, -5, 30, "heat pump supply to the tank"),
    Point("ghi_wm2", "W/m2", False, 0, 1500, "global horizontal irradiance"),
    *(Point(f"poa_{f}_wm2", "W/m2", False, 0, 1500, f"irradiance on the {name} façade (default: from --weather)")
      for f, name in (("n", "north"), ("e", "east"), ("s", "south"), ("w", "west"))),
)
"""The BAS points: name, unit, required, physical range ``[lo, hi]``, description."""
POINTS = {p.name: p for p in SCHEMA}
STATUS_COLUMNS = ("fan_on", "occupied_on", "hp_on")
"""Status points (0/1)."""

STEP_MIN = 5
"""The calibration's step [min] (the paper's 5-min BAS preprocessing)."""
MAX_FILL_MIN = 30
"""Longest gap of an analog point that is interpolated [min]; longer ones leave their day out of the fit."""
STUCK_HOURS = 6.0
"""An analog point unchanged for longer than this while the fans run is taken as stuck [h]."""
MIN_OPERATING_DAYS = 21
"""Fewest operating days a calibration accepts (three weeks: the zone-load model's two training weeks and a
test week at the smallest)."""
MIN_CHARGE_SPAN_K = 2.0
"""A nightly charge spanning less than this is "no charge variation" [K]."""
_STUCK_EXEMPT = {"t_set_c", "m_tes_kgs", "valve_pct", "q_hp_kw", "p_hp_kw", "ghi_wm2", "p_oa_pa"} | set(FACADE_COLUMNS)
"""Points that may hold one value for hours without being stuck (setpoints, flows and outputs that rest at zero,
irradiance at night, a pressure that many weather feeds give as a constant)."""
USED_OPTIONAL = ("ghi_wm2",) + FACADE_COLUMNS + _LAYERS
"""Optional points the models read when present: their gaps are treated as a required point's."""


def schema_text() -> str:
    """The schema as a table for a person (``tescharge schema``)."""
    lines = ["BAS points for `tescharge calibrate` (CSV or Parquet, 1- or 5-min steps):",
             "  time         ISO 8601 with UTC offset (e.g. 2025-07-01T08:05:00+09:00); naive = Asia/Seoul wall clock",
             ""]
    w = max(len(p.name) for p in SCHEMA)
    for p in SCHEMA:
        lines.append(f"  {p.name:<{w}}  {p.unit:<5} {'required' if p.required else 'optional'}  "
                     f"[{p.lo:g}, {p.hi:g}]  {p.description}")
    lines += ["", "Flows: m_tes_kgs > 0 while the tank discharges to the building. Status points: 0/1 (true/false,",
              "on/off accepted). °F temperatures and fractional RH/valve are converted (and said so). Columns",
              "outside the schema are ignored; hidden truths (true_*) are dropped."]
    return "\n".join(lines)


def read_bas(path) -> pd.DataFrame:
    """Read a BAS export (``.csv`` or ``.parquet``) as it is; :func:`check_bas` checks it.

    Raises
    ------
    BASError
        A missing file, another suffix, or a file the reader cannot parse (named).
    """
    path = Path(path)
    if not path.is_file():
        raise BASError(f"BAS file not found: {path}")
    suffix = path.suffix.lower()
    try:
        if suffix == ".parquet":
            frame = pd.read_parquet(path)
        elif suffix in (".csv", ".txt"):
            frame = pd.read_csv(path, low_memory=False)
        else:
            raise BASError(f"{path}: a BAS file must be .csv or .parquet, got {suffix or 'no suffix'!r}")
    except BASError:
        raise
    except Exception as exc:  # noqa: BLE001 - the readers' many error types: one clear message
        raise BASError(f"{path}: cannot be read as {suffix[1:]} ({type(exc).__name__}: {exc})") from None
    frame.attrs["file"] = str(path)
    return frame


def _rows(index, mask, limit=5) -> str:
    pos = np.flatnonzero(np.asarray(mask))
    shown = ", ".join(str(index[i]) for i in pos[:limit])
    return f"{shown}{' ...' if pos.size > limit else ''} ({pos.size} rows)"


def _time_index(frame: pd.DataFrame, file: str, notes: list) -> pd.DataFrame:
    if "time" in frame.columns:
        raw = frame["time"]
        try:
            idx = pd.DatetimeIndex(pd.to_datetime(raw, format="ISO8601"))
        except (ValueError, TypeError):
            try:
                idx = pd.DatetimeIndex(pd.to_datetime(raw, utc=True, format="ISO8601"))
            except (ValueError, TypeError):
                bad = pd.to_datetime(raw, errors="coerce", utc=True, format="ISO8601").isna().to_numpy()
                raise BASError(f"{file}: column 'time': not ISO 8601 times at rows "
                               f"{_rows(frame.index, bad)}, e.g. {raw[bad].iloc[0]!r}") from None
        frame = frame.drop(columns="time").set_axis(idx)
    elif not isinstance(frame.index, pd.DatetimeIndex):
        raise BASError(f"{file}: no 'time' column (ISO 8601 with UTC offset) and no time index")
    idx = frame.index
    if idx.isna().any():
        raise BASError(f"{file}: column 'time' is empty at rows {_rows(np.arange(len(idx)), idx.isna())}")
    if idx.tz is None:
        idx = idx.tz_localize(TIMEZONE, ambiguous="raise", nonexistent="raise")
        notes.append("times without a UTC offset taken as Asia/Seoul wall clock")
    else:
        idx = idx.tz_convert(TIMEZONE)
    frame = frame.set_axis(pd.DatetimeIndex(idx, name="time"))
    dup = frame.index.duplicated(keep=False)
    if dup.any():
        raise BASError(f"{file}: column 'time' repeats times {_rows(frame.index, dup)}")
    if not frame.index.is_monotonic_increasing:
        frame = frame.sort_index()
        notes.append("rows sorted by time")
    return frame


def _numeric(frame: pd.DataFrame, file: str, notes: list) -> pd.DataFrame:
    out = {}
    for c in frame.columns:
        col = frame[c]
        if c in STATUS_COLUMNS and not pd.api.types.is_numeric_dtype(col):
            txt = col.astype("string").str.strip().str.lower()
            mapped = txt.map({"1": 1.0, "0": 0.0, "true": 1.0, "false": 0.0, "on": 1.0, "off": 0.0,
                              "1.0": 1.0, "0.0": 0.0})
            bad = mapped.isna() & txt.notna()
            if bad.any():
                raise BASError(f"{file}: column '{c}' must be 0/1 (true/false, on/off); rows "
                               f"{_rows(frame.index, bad)} hold e.g. {col[bad].iloc[0]!r}")
            out[c] = mapped.astype(float)
            continue
        if pd.api.types.is_bool_dtype(col):
            out[c] = col.astype(float)
            continue
        if not pd.api.types.is_numeric_dtype(col):
            num = pd.to_numeric(col, errors="coerce")
            bad = num.isna() & col.notna() & (col.astype("string").str.strip() != "")
            if bad.any():
                raise BASError(f"{file}: column '{c}' holds text at rows {_rows(frame.index, bad)}, "
                               f"e.g. {col[bad].iloc[0]!r}; expected numbers in {POINTS[c].unit}")
            col = num
        out[c] = col.astype(float)
    return pd.DataFrame(out, index=frame.index)


def _units(frame: pd.DataFrame, file: str, notes: list) -> pd.DataFrame:
    for c in frame.columns:
        p = POINTS[c]
        v = frame[c].to_numpy(float)
        fin = v[np.isfinite(v)]
        if not fin.size:
            continue
        if p.unit == "°C" and np.median(fin) > 45.0:
            frame[c] = (frame[c] - 32.0) / 1.8
            notes.append(f"column '{c}': median {np.median(fin):.1f} looks like °F; converted to °C")
        elif p.unit == "%" and fin.max() <= 1.0 and fin.min() >= 0.0 and np.ptp(fin) > 0:
            frame[c] = frame[c] * 100.0
            notes.append(f"column '{c}': all values in [0, 1] look like fractions; multiplied by 100")
        elif p.unit == "0/1":
            bad = np.isfinite(v) & ~np.isin(v, (0.0, 1.0))
            if bad.any():
                raise BASError(f"{file}: column '{c}' must be 0/1; rows {_rows(frame.index, bad)} hold e.g. "
                               f"{v[bad][0]:g}")
    return frame


def _ranges(frame: pd.DataFrame, notes: list) -> pd.DataFrame:
    for c in frame.columns:
        p = POINTS[c]
        v = frame[c].to_numpy(float)
        bad = np.isfinite(v) & ((v < p.lo) | (v > p.hi))
        if bad.any():
            frame.loc[bad, c] = np.nan
            notes.append(f"column '{c}': {int(bad.sum())} values outside [{p.lo:g}, {p.hi:g}] {p.unit} made gaps, "
                         f"rows {_rows(frame.index, bad)}")
    return frame


def _to_step(frame: pd.DataFrame, file: str, notes: list) -> pd.DataFrame:
    d = np.asarray((frame.index[1:] - frame.index[:-1]) / pd.Timedelta(minutes=1)) if len(frame) > 1 \
        else np.array([STEP_MIN])
    step = float(np.median(d))
    if abs(step - 1.0) < 1e-9:
        grid = frame.resample(f"{STEP_MIN}min", label="left", closed="left")
        analog = [c for c in frame.columns if c not in STATUS_COLUMNS]
        out = grid[analog].mean()
        for c in STATUS_COLUMNS:
            if c in frame.columns:
                out[c] = (grid[c].mean() >= 0.5).astype(float).where(grid[c].count() > 0)
        notes.append(f"1-min data averaged to {STEP_MIN} min (status points by majority)")
        return out[list(frame.columns)]
    if abs(step - STEP_MIN) > 1e-9:
        raise BASError(f"{file}: the time step is {step:g} min; give 1- or {STEP_MIN}-min data")
    off = np.asarray(frame.index != frame.index.floor(f"{STEP_MIN}min"))
    if off.any():
        raise BASError(f"{file}: times off the {STEP_MIN}-min grid at rows {_rows(frame.index, off)}")
    return frame


def _stuck(frame: pd.DataFrame, notes: list) -> pd.DataFrame:
    fan = frame["fan_on"].to_numpy(float) > 0.5 if "fan_on" in frame.columns else np.ones(len(frame), bool)
    n_stuck = int(STUCK_HOURS * 60 / STEP_MIN)
    for c in frame.columns:
        if c in STATUS_COLUMNS or c in _STUCK_EXEMPT:
            continue
        v = frame[c].to_numpy(float)
        same = np.r_[False, np.diff(v) == 0.0] & fan
        if not same.any():
            continue
        # runs of unchanged values while the fans run
        edges = np.diff(np.r_[0, same.astype(int), 0])
        starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
        long_runs = [(s - 1, e) for s, e in zip(starts, ends) if e - s >= n_stuck]
        for s, e in long_runs:
            frame.iloc[max(s, 0):e, frame.columns.get_loc(c)] = np.nan
        if long_runs:
            notes.append(f"column '{c}': stuck (unchanged over {STUCK_HOURS:g} h with the fans on) from "
                         + ", ".join(f"{frame.index[max(s, 0)]}" for s, _ in long_runs[:3])
                         + f"{' ...' if len(long_runs) > 3 else ''}; made gaps")
    return frame


def _gaps(frame: pd.DataFrame, notes: list) -> tuple[pd.DataFrame, list]:
    full = pd.date_range(frame.index[0].normalize(), frame.index[-1].normalize() + pd.Timedelta(days=1),
                         freq=f"{STEP_MIN}min", inclusive="left", tz=TIMEZONE, name="time")
    added = len(full) - len(frame)
    frame = frame.reindex(full)
    if added > 0:
        notes.append(f"{added} missing {STEP_MIN}-min steps added as gaps")
    limit = MAX_FILL_MIN // STEP_MIN
    required = [c for c in frame.columns if POINTS[c].required or c in USED_OPTIONAL]
    long_gap = pd.Series(False, index=frame.index)
    if "p_oa_pa" in frame.columns:  # slow and secondary: any gap is interpolated, the ends held
        frame["p_oa_pa"] = frame["p_oa_pa"].interpolate(limit_area="inside").ffill().bfill()
    if "occupied_on" in frame.columns and "fan_on" in frame.columns:
        frame["occupied_on"] = frame["occupied_on"].ffill(limit=limit).fillna(frame["fan_on"])
    for c in frame.columns:
        s = frame[c]
        if c not in required:
            continue  # other optional points keep their gaps (the heat pump's supply is empty while it is off)
        if c in STATUS_COLUMNS:
            frame[c] = s.ffill(limit=limit)
        else:
            frame[c] = s.interpolate(limit=limit, limit_area="inside")
        if c in required:
            long_gap |= frame[c].isna()
    bad_days = sorted(set(frame.index[long_gap.to_numpy()].date))
    if bad_days:
        notes.append(f"{len(bad_days)} day(s) with a gap over {MAX_FILL_MIN} min in a required point left out of "
                     f"the fit: " + ", ".join(str(d) for d in bad_days[:8]) + (" ..." if len(bad_days) > 8 else ""))
        keep = ~np.isin(frame.index.date, bad_days)
        frame = frame.loc[keep]
    return frame, [str(d) for d in bad_days]


def energy_balance_average_c(frame: pd.DataFrame, capacity_kj_per_k: float) -> np.ndarray:
    """The tank average [°C] from the BAS energy flows, without layer sensors (module docstring).

    ``dT/dt = (m c_p (T_ret - T_sup) [discharge] - q_hp) / C`` integrated step by step, reset each day to the
    tank outlet at its first discharge step; NaN before the first anchor.
    """
    from ..psychrometrics import CP_WATER_KJ_PER_KGK

    dt_s = STEP_MIN * 60.0
    m = frame["m_tes_kgs"].fillna(0.0).to_numpy(float)
    q_dis = np.where(m > 0, m * CP_WATER_KJ_PER_KGK * (frame["t_tes_ret_c"].to_numpy(float)
                                             - frame["t_tes_sup_c"].to_numpy(float)), 0.0)
    q_hp = frame["q_hp_kw"].fillna(0.0).to_numpy(float)
    rate = np.nan_to_num(q_dis - q_hp) * dt_s / float(capacity_kj_per_k)
    dates = np.asarray(frame.index.date)
    anchor = np.zeros(len(frame), bool)
    dis = m > 0
    for d in sorted(set(dates[dis])):
        anchor[np.flatnonzero(dis & (dates == d))[0]] = True
    out = np.full(len(frame), np.nan)
    t = np.nan
    sup = frame["t_tes_sup_c"].to_numpy(float)
    for i in range(len(frame)):
        if anchor[i] and np.isfinite(sup[i]):
            t = sup[i]
        out[i] = t
        t = t + rate[i]
    return out


def _layers(frame: pd.DataFrame, capacity_kj_per_k: float, notes: list, warnings: list) -> pd.DataFrame:
    have = [c for c in _LAYERS if c in frame.columns]
    if len(have) == len(_LAYERS):
        return frame
    for layer, stand_in in ((_LAYERS[0], "t_tes_top_c"), (_LAYERS[-1], "t_tes_bot_c")):
        if layer not in frame.columns and stand_in in frame.columns:  # the top and bottom sensors are layers 1, 16
            frame[layer] = frame[stand_in]
            have = [c for c in _LAYERS if c in frame.columns]
            notes.append(f"{stand_in} stands in for {layer}")
    if len(have) == len(_LAYERS):
        return frame
    if not have:
        t_avg = energy_balance_average_c(frame, capacity_kj_per_k)
        for c in _LAYERS:
            frame[c] = t_avg
        warnings.append("no tank layer sensors: the tank average is reconstructed from the energy balance (discharge "
                        "less the heat pump's output, anchored at each day's first outlet) and the outlet model is "
                        "fitted on that reconstruction, not on a measured state")
        return frame
    pos = np.array([_LAYERS.index(c) for c in have], float)
    vals = frame[have].to_numpy(float)
    for i, c in enumerate(_LAYERS):
        if c in frame.columns:
            continue
        j = int(np.searchsorted(pos, i))
        if j == 0:
            frame[c] = vals[:, 0]
        elif j == len(pos):
            frame[c] = vals[:, -1]
        else:
            w = (i - pos[j - 1]) / (pos[j] - pos[j - 1])
            frame[c] = (1 - w) * vals[:, j - 1] + w * vals[:, j]
    notes.append(f"tank layers {[c for c in _LAYERS if c not in have]} interpolated in height between the "
                 f"{len(have)} layer sensors there are")
    return frame


def nightly_charges_c(frame: pd.DataFrame) -> pd.Series:
    """Each operating day's charge as the BAS sees it [°C]: the tank outlet at the day's first discharge step."""
    dis = frame["m_tes_kgs"].to_numpy(float) > 0
    on = frame["fan_on"].to_numpy(float) > 0.5
    first = frame.loc[dis & on].groupby(frame.index[dis & on].date)["t_tes_sup_c"].first()
    return first.rename("charge_c")


def check_bas(frame: pd.DataFrame, *, file: str | None = None, p_oa_pa: float | None = None,
              tank_capacity_kj_per_k: float | None = None) -> tuple[pd.DataFrame, dict]:
    """Check and repair a BAS frame (module docstring) into the calibration's 5-min frame.

    Parameters
    ----------
    frame : DataFrame
        As :func:`read_bas` returns it (a ``time`` column or a time index), or an emulated season.
    file : str, optional
        The name the messages give (default ``frame.attrs["file"]`` or ``"<frame>"``).
    p_oa_pa : float, optional
        Outdoor pressure for a frame without ``p_oa_pa`` [Pa] (default the standard atmosphere at sea level).
    tank_capacity_kj_per_k : float, optional
        The tank's ``rho V c_p`` [kJ/K] for the energy balance of a BAS without layer sensors (default the
        virtual building's tank).

    Returns
    -------
    (DataFrame, dict)
        The frame on a regular 5-min Asia/Seoul index with the schema's columns only, and the report:
        ``notes`` (every repair, in words), ``warnings``, ``days_left_out``, ``operating_days``,
        ``charge_span_k``, ``period``, ``missing_optional``.

    Raises
    ------
    BASError
        Required points missing, text in numbers, repeated or unparsable times, an unsupported step,
        too few operating days.
    """
    file = file or frame.attrs.get("file", "<frame>")
    notes: list[str] = []
    warnings: list[str] = []
    if not len(frame):
        raise BASError(f"{file}: no rows")
    frame = frame.loc[:, [c for c in frame.columns if not str(c).startswith("true_")]]
    frame = _time_index(frame, file, notes)
    missing = [p.name for p in SCHEMA if p.required and p.name not in frame.columns]
    if missing:
        raise BASError(f"{file}: missing required column(s) {missing} (see `tescharge schema`)")
    ignored = [c for c in frame.columns if c not in POINTS]
    if ignored:
        notes.append(f"columns outside the schema ignored: {ignored[:10]}{' ...' if len(ignored) > 10 else ''}")
    frame = frame[[c for c in frame.columns if c in POINTS]]
    frame = _numeric(frame, file, notes)
    frame = _units(frame, file, notes)
    frame = _ranges(frame, notes)
    frame = _to_step(frame, file, notes)
    frame = _stuck(frame, notes)
    frame, left_out = _gaps(frame, notes)
    if "p_oa_pa" not in frame.columns:
        frame["p_oa_pa"] = float(p_oa_pa if p_oa_pa is not None else 101325.0)
        notes.append(f"no p_oa_pa: {frame['p_oa_pa'].iloc[0]:.0f} Pa assumed")
    if "occupied_on" not in frame.columns:
        notes.append("no occupied_on: the operating steps are the fan-on steps")
    if tank_capacity_kj_per_k is None:
        from ..psychrometrics import CP_WATER_KJ_PER_KGK, WATER_DENSITY_KG_M3
        from ..surrogates.tes import VOLUME_M3

        tank_capacity_kj_per_k = VOLUME_M3 * WATER_DENSITY_KG_M3 * CP_WATER_KJ_PER_KGK
    frame = _layers(frame, tank_capacity_kj_per_k, notes, warnings)
    fan = frame["fan_on"].fillna(0).to_numpy(float) > 0.5
    n_days = len(set(frame.index[fan].date))
    if n_days < MIN_OPERATING_DAYS:
        raise BASError(f"{file}: {n_days} operating day(s) with the fans on after the checks; need at least "
                       f"{MIN_OPERATING_DAYS}" + (f" ({len(left_out)} left out for gaps)" if left_out else ""))
    charges = nightly_charges_c(frame)
    span = float(charges.max() - charges.min()) if len(charges) else 0.0
    if span < MIN_CHARGE_SPAN_K:
        warnings.append(f"the nightly charge spans only {span:.1f} K ({charges.min():.1f}-{charges.max():.1f} °C): "
                        f"warm charges are extrapolated by the outlet model; run a commissioning test of varied "
                        f"charges (e.g. 5-12 °C over two to three weeks) before trusting them")
    for w in warnings:
        log.warning("%s: %s", file, w)
    report = {"file": str(file), "notes": notes, "warnings": warnings, "days_left_out": left_out,
              "operating_days": n_days, "charge_span_k": span,
              "period": [str(frame.index[0].date()), str(frame.index[-1].date())],
              "missing_optional": [p.name for p in SCHEMA if not p.required and p.name not in frame.columns]}
    return frame, report

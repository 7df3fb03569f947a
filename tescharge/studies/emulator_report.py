"""The emulator's realism report: one figure per subsystem and its season figures
next to the sizing targets of the design (DESIGN.md §2, "Sizing the emulator").

Four of the targets say whether the building is in the paper's regime, and
``summary.json`` carries their figures under fixed keys (in ``figures`` and,
with target and verdict, in ``regime``):

=====================================  ==============================================
``mean_potential_k``                   mean T_lim - t_chws over fan-on steps: 3.5-5.5 K
                                       (paper 4.52 K)
``median_tank_discharge_kwh_per_day``  median tank discharge per operating day:
                                       2,500-3,800 kWh
``collapse_days``                      operating days whose stratification collapsed:
                                       6-14 of 43, scaled to the period's operating days
``share_ref_coil_above_60pct``         share of fan-on steps on which the reference coil's
                                       true duty exceeds 60 % of its 194 kW rating: >= 10 %
=====================================  ==============================================

Their verdicts need a season (at least 28 days); a shorter run gets "n/a".

Every plotting function takes an :class:`~tescharge.emulator.EmulationResult`
(or frames) and an output folder and returns the path it wrote; figures are
drawn on :class:`matplotlib.figure.Figure` objects (no pyplot state, no display),
so the module runs headless.  :func:`write_report` writes everything;
:func:`run_report` also runs the emulator first.  ``experiments/emulator_report.py``
is the command-line front end.

Files written into the output folder:

====================================  =============================================
``room.png``                          reference floor: return air vs setpoint, true room air
``ahu_coil.png``                      valve position; coil duty vs demand; coil inlet vs limit
``tank_layers.png``                   16 layers: a day that stays stratified, one that
                                      collapses, and the real tank on a discharge day
``daily.png``                         building coil energy per day, tank start/end, collapse
``potential_histogram.png``           T_lim - T_chws while the fan runs (paper Fig. 15)
``season_figures.csv``                every figure, its target, whether it meets it, why
``summary.md``, ``summary.json``      the same, with the run's settings and notes
====================================  =============================================
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib
import numpy as np
import pandas as pd
from matplotlib import cm, colors
from matplotlib.dates import MO, DateFormatter, DayLocator, HourLocator, WeekdayLocator
from matplotlib.figure import Figure

from .. import psychrometrics as psy
from .. import real_tank
from ..emulator.report import format_season_figures, season_figures
from ..reporting import json_ready

PAPER_MEAN_POTENTIAL_K = 4.52
"""Mean potential (limit minus actual supply) of the paper's Fig. 15 [K]."""
PAPER_COLLAPSE_RATE = 9 / 62
"""Share of the paper's July-August days whose stratification collapsed [-]."""
DESIGN_SUPPLY_C = 7.0
"""Coil design chilled-water supply temperature [C] (paper)."""
DAILY_KWH_TARGET = (1800.0, 3800.0)
"""Span of July-August weekday building cooling energy that the design derives [kWh]."""
TANK_KWH_PER_K_TARGET = 317.0
"""Usable tank capacity M c_p the design derives [kWh/K]."""
POTENTIAL_TARGET_K = (3.5, 5.5)
"""Span of the season's mean potential that counts as the paper's regime [K]: its 4.52 K
(Fig. 15) within about 1 K."""
DISCHARGE_KWH_TARGET = (2500.0, 3800.0)
"""Span of the median tank discharge per operating day [kWh]: above the paper's low-load days
(about 2,200-2,500 kWh, DESIGN.md §2) and below the tank's 5 -> 17 C content."""
COLLAPSE_DAYS_TARGET = (6, 14)
"""Collapsed days per 43 operating days (July-August) [days]: around the paper's 9 of 62 days;
scaled to the operating days of another period."""
COLLAPSE_DAYS_TARGET_BASIS = 43
"""Operating days of July-August 2025 (Korean calendar), the basis of the collapse span [days]."""
REF_COIL_HIGH_LOAD = 0.6
"""Part load of the reference coil, as a fraction of its rating, that counts as high [-]."""
REF_COIL_HIGH_LOAD_SHARE_TARGET = 0.10
"""Least share of fan-on steps with the reference coil above ``REF_COIL_HIGH_LOAD`` [-]: the
paper's coil runs near its rating on the hottest days."""
SEASON_MIN_DAYS = 28
"""Shortest period whose season figures get a verdict [days]."""
REGIME_KEYS = ("mean_potential_k", "median_tank_discharge_kwh_per_day", "collapse_days",
               "share_ref_coil_above_60pct")
"""Keys of the four paper-regime figures in ``summary.json``."""

FIGURE_FILES = ("room.png", "ahu_coil.png", "tank_layers.png", "daily.png", "potential_histogram.png")
DPI = 110


# ---------------------------------------------------------------------------
# running the emulator
# ---------------------------------------------------------------------------
def season_period(weather: str = "seoul-tmyx", *, quick: bool = False) -> tuple[pd.Timestamp, pd.Timestamp, int]:
    """First day, last day and spin-up days of the report's period.

    July-August (62 days, 7 spin-up days); ``quick``: 1-7 July, 2 spin-up days.  The year
    is 2018 for ``"seoul-2018"`` (the file's own year), else 2025 (the year
    :func:`tescharge.weather.load_weather` gives a typical-year file).
    """
    year = 2018 if str(weather) == "seoul-2018" else 2025
    if quick:
        return pd.Timestamp(f"{year}-07-01"), pd.Timestamp(f"{year}-07-07"), 2
    return pd.Timestamp(f"{year}-07-01"), pd.Timestamp(f"{year}-08-31"), 7


def run_season(weather: str = "seoul-tmyx", *, quick: bool = False, seed: int = 0,
               progress: bool = False):
    """Run the emulator (conventional 6 C charge) over :func:`season_period`.

    Returns
    -------
    EmulationResult
        With ``meta`` holding the weather, period, seed and wall time [s].
    """
    from ..emulator import CONVENTIONAL_CHARGE_C, emulate_period

    start, end, spinup = season_period(weather, quick=quick)
    t0 = time.perf_counter()
    result = emulate_period(weather, start, end, CONVENTIONAL_CHARGE_C, seed=seed, spinup_days=spinup,
                            progress=progress)
    result.meta.update(quick=bool(quick), wall_s=round(time.perf_counter() - t0, 1))
    return result


# ---------------------------------------------------------------------------
# choosing the days to show
# ---------------------------------------------------------------------------
@dataclass
class ShownDays:
    """The days the figures show, and why."""

    window: list
    """Consecutive working days for the room and AHU figures (dates)."""
    holding: object | None
    """An operating day whose stratification holds (median load among such days)."""
    collapsed: object | None
    """The highest-load day whose stratification collapsed; None when none did."""
    fallback: object | None = None
    """When none collapsed: the day with the warmest tank at the end of operation."""
    notes: list = field(default_factory=list)


def pick_days(result, n_window: int = 3) -> ShownDays:
    """Choose the room/AHU window and the tank days from ``result.daily``.

    The window: the ``n_window`` consecutive operating days with the largest total
    building coil energy (a shorter run when no such stretch exists).
    """
    daily = result.daily
    op = daily[daily["operating"]]
    dates = list(daily.index)
    runs, cur = [], []
    for d in dates:
        if bool(daily.loc[d, "operating"]):
            cur.append(d)
        else:
            if cur:
                runs.append(cur)
            cur = []
    if cur:
        runs.append(cur)
    best, best_e = [], -1.0
    for run in runs:
        k = min(n_window, len(run))
        for i in range(len(run) - k + 1):
            part = run[i:i + k]
            e = float(daily.loc[part, "coil_energy_kwh"].sum())
            if len(part) > len(best) or (len(part) == len(best) and e > best_e):
                best, best_e = part, e
    notes = []
    holds = op[~op["collapsed"].astype(bool)]
    holding = None
    if len(holds):
        med = holds["coil_energy_kwh"].median()
        holding = (holds["coil_energy_kwh"] - med).abs().idxmin()
    col = op[op["collapsed"].astype(bool)]
    collapsed = col["coil_energy_kwh"].idxmax() if len(col) else None
    fallback = None
    if collapsed is None:
        notes.append("no day collapsed in the period")
        if len(op):
            fallback = op["t_tes_end_c"].idxmax()
    return ShownDays(window=best, holding=holding, collapsed=collapsed, fallback=fallback, notes=notes)


def _day_slice(frame: pd.DataFrame, days) -> pd.DataFrame:
    tz = frame.index.tz
    lo = pd.Timestamp(days[0]).tz_localize(tz)
    hi = pd.Timestamp(days[-1]).tz_localize(tz) + pd.Timedelta(days=1)
    return frame[(frame.index >= lo) & (frame.index < hi)]


def _shade(ax, index, mask, color="0.88", label=None):
    """Shade the spans of the index where mask holds."""
    mask = np.asarray(mask, bool)
    if not mask.any():
        return
    step = index[1] - index[0] if len(index) > 1 else pd.Timedelta(minutes=5)
    edges = np.flatnonzero(np.diff(np.r_[0, mask.astype(int), 0]))
    for k, (a, b) in enumerate(zip(edges[::2], edges[1::2])):
        ax.axvspan(index[a], index[b - 1] + step, color=color, lw=0, zorder=0,
                   label=label if k == 0 else None)


def _time_axis(ax, tz, days):
    if len(days) > 1:
        ax.xaxis.set_major_locator(DayLocator(tz=tz))
        ax.xaxis.set_major_formatter(DateFormatter("%a %d %b", tz=tz))
        ax.xaxis.set_minor_locator(HourLocator(byhour=[6, 12, 18], tz=tz))
    else:
        ax.xaxis.set_major_locator(HourLocator(byhour=range(0, 24, 3), tz=tz))
        ax.xaxis.set_major_formatter(DateFormatter("%H:%M", tz=tz))


# ---------------------------------------------------------------------------
# figures
# ---------------------------------------------------------------------------
def plot_room(result, out_dir, days=None) -> Path:
    """Reference floor: return air (BAS), setpoint and the true room air over working days."""
    days = days or pick_days(result).window
    b = _day_slice(result.bas, days)
    tz = b.index.tz
    fig = Figure(figsize=(11, 4.2), layout="constrained")
    ax = fig.add_subplot()
    _shade(ax, b.index, b["fan_on"].to_numpy() > 0, label="AHU fan on")
    ax.plot(b.index, b["t_ra_c"], lw=1.0, color="tab:red", label="return air $t_{ra}$ (BAS sensor)")
    ax.plot(b.index, b["true_t_room_c"], lw=1.0, color="k", ls="--", label="room air (true, hidden)")
    ax.plot(b.index, b["t_set_c"], lw=1.6, color="tab:blue", drawstyle="steps-post", label="zone setpoint $t_{set}$")
    ax.set_ylabel("temperature [°C]")
    ax.set_xlabel(f"local time ({tz})")
    _time_axis(ax, tz, days)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=4, fontsize=8, frameon=False)
    floor = result.config.reference_floor
    ax.set_title(f"Room, reference floor {floor}: return air against setpoint, "
                 f"{days[0]:%d %b} - {days[-1]:%d %b %Y} (the {len(days)} consecutive working days "
                 "of highest load)", fontsize=10)
    path = Path(out_dir) / "room.png"
    fig.savefig(path, dpi=DPI)
    return path


def plot_ahu_coil(result, out_dir, days=None) -> Path:
    """AHU coil: valve position; coil duty and demand; coil water inlet against its limit."""
    days = days or pick_days(result).window
    b = _day_slice(result.bas, days)
    tz = b.index.tz
    rated = result.config.coil.rated_capacity_kw
    fig = Figure(figsize=(12.5, 7.5), layout="constrained")
    ax1, ax2, ax3 = fig.subplots(3, 1, sharex=True)
    for ax in (ax1, ax2, ax3):
        _shade(ax, b.index, b["fan_on"].to_numpy() > 0, label="AHU fan on" if ax is ax1 else None)
        ax.grid(alpha=0.3)
    ax1.plot(b.index, b["valve_pct"], lw=0.9, color="tab:purple", label="coil valve (BAS)")
    ax1.set_ylabel("valve position [%]")
    ax1.set_ylim(-3, 103)
    ax2.plot(b.index, b["true_q_coil_kw"], lw=1.0, color="tab:blue", label="coil duty delivered (true)")
    ax2.plot(b.index, b["true_q_demand_kw"], lw=1.0, color="tab:orange", ls="--",
             label="demand: duty that holds the setpoint (true)")
    ax2.axhline(rated, color="0.3", lw=0.8, ls=":", label=f"coil rating {rated:.0f} kW")
    ax2.set_ylabel("cooling [kW]")
    on = b["fan_on"].to_numpy() > 0
    lim = b["true_t_lim_c"].where(on)
    ax3.plot(b.index, b["t_chws_c"].where(on), lw=1.0, color="tab:blue", label="coil water inlet $t_{chws}$ (BAS)")
    ax3.plot(b.index, lim, lw=1.0, color="tab:red", label="limit temperature $T_{lim}$ (true)")
    ax3.fill_between(b.index, b["t_chws_c"].where(on), lim, where=on & (lim > b["t_chws_c"]).to_numpy(),
                     color="tab:red", alpha=0.12, lw=0, label="potential $T_{lim} - t_{chws}$ > 0")
    ax3.fill_between(b.index, b["t_chws_c"].where(on), lim, where=on & (lim < b["t_chws_c"]).to_numpy(),
                     color="tab:blue", alpha=0.25, lw=0, label="inlet above the limit:\nsetpoint cannot be held")
    ax3.set_ylabel("water temperature [°C]")
    ax3.set_xlabel(f"local time ({tz})")
    for ax in (ax1, ax2, ax3):
        ax.legend(loc="upper left", bbox_to_anchor=(1.005, 1.0), fontsize=8, frameon=False)
    _time_axis(ax3, tz, days)
    fig.suptitle(f"AHU and coil, reference floor {result.config.reference_floor}, "
                 f"{days[0]:%d %b} - {days[-1]:%d %b %Y}", fontsize=11)
    path = Path(out_dir) / "ahu_coil.png"
    fig.savefig(path, dpi=DPI)
    return path


def _layer_colors(n=16) -> list:
    """Layer 1 (top) red ... layer n (bottom) blue."""
    cmap = matplotlib.colormaps["coolwarm"]
    return [cmap(1.0 - i / (n - 1)) for i in range(n)]


def _plot_layers(ax, frame, cols, shade_mask, shade_label, title):
    palette = _layer_colors(len(cols))
    hours = (frame.index - frame.index[0].normalize()).total_seconds() / 3600.0
    if shade_mask is not None and np.asarray(shade_mask).any():
        m = np.asarray(shade_mask, bool)
        edges = np.flatnonzero(np.diff(np.r_[0, m.astype(int), 0]))
        step = float(hours[1] - hours[0]) if len(hours) > 1 else 1 / 12
        for k, (a, b) in enumerate(zip(edges[::2], edges[1::2])):
            ax.axvspan(hours[a], hours[b - 1] + step, color="0.9", lw=0, zorder=0,
                       label=shade_label if k == 0 else None)
    for c, colr in zip(cols, palette):
        ax.plot(hours, frame[c], color=colr, lw=1.0)
    ax.set_xlim(0, 24)
    ax.set_xticks(range(0, 25, 3))
    ax.set_xlabel("hour of day")
    ax.grid(alpha=0.3)
    ax.set_title(title, fontsize=9)
    if shade_label:
        ax.legend(loc="upper left", bbox_to_anchor=(1.005, 1.0), fontsize=8, frameon=False)


def plot_tank_layers(result, out_dir, *, real: pd.DataFrame | None = None, days: ShownDays | None = None,
                     real_day=None) -> Path:
    """The emulator's 16 tank sensors through a stratified and a collapsed day, and the
    real tank's 16 layers on its largest discharge day (that panel only when ``real`` is given)."""
    days = days or pick_days(result)
    bas = result.bas
    daily = result.daily
    cols = [f"t_tes_l{i:02d}_c" for i in range(1, 17)]
    panels = []
    if days.holding is not None:
        e = daily.loc[days.holding, "coil_energy_kwh"]
        panels.append(("emu", days.holding, f"Emulator ({result.config.tank.volume_m3:.0f} m³), "
                       f"{days.holding:%a %d %b %Y}\nstratification holds "
                       f"(building coil {e:,.0f} kWh, median load)"))
    if days.collapsed is not None:
        e = daily.loc[days.collapsed, "coil_energy_kwh"]
        panels.append(("emu", days.collapsed, f"Emulator, {days.collapsed:%a %d %b %Y}\n"
                       f"stratification collapses (building coil {e:,.0f} kWh)"))
    elif days.fallback is not None:
        e = daily.loc[days.fallback, "coil_energy_kwh"]
        panels.append(("emu", days.fallback, f"Emulator, {days.fallback:%a %d %b %Y}: NO day collapsed\n"
                       f"in the period; warmest end of day shown ({e:,.0f} kWh)"))
    if real is not None:
        if real_day is None:
            real_day = real_tank.discharge_days(real).index[0]
        vol = float(real_tank.discharge_days(real).loc[real_day])
        panels.append(("real", real_day, f"Real tank (about 2,650 m³), {real_day:%d %b} (year unknown)\n"
                       f"a large discharge day ({vol:,.0f} m³ = {vol / 2650:.0%} of the tank)"))
    fig = Figure(figsize=(4.6 * len(panels) + 1.2, 4.6), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(panels), sharey=True))
    for ax, (kind, day, title) in zip(axes, panels):
        if kind == "emu":
            g = _day_slice(bas, [day])
            _plot_layers(ax, g, cols, g["m_tes_kgs"].to_numpy() > 0.0 if "m_tes_kgs" in g else None,
                         "tank discharging (m_tes > 0)", title)
            # state at the end of operation marks the collapse test
            on = np.flatnonzero(g["fan_on"].to_numpy() > 0)
            if on.size:
                h_end = (g.index[on[-1]] - g.index[0].normalize()).total_seconds() / 3600
                ax.axvline(h_end, color="k", lw=0.8, ls=":", label="end of operation")
                ax.legend(loc="upper left", bbox_to_anchor=(1.005, 1.0), fontsize=8, frameon=False)
        else:
            g = _day_slice(real, [day])
            _plot_layers(ax, g, list(real_tank.LAYER_COLUMNS), g["mode"].to_numpy() == "discharge",
                         "tank discharging (flow > 0)", title)
    axes[0].set_ylabel("layer temperature [°C]")
    sm = cm.ScalarMappable(norm=colors.Normalize(0.5, 16.5), cmap=colors.ListedColormap(_layer_colors()))
    cb = fig.colorbar(sm, ax=list(axes), ticks=[1, 4, 8, 12, 16], fraction=0.03, pad=0.01)
    cb.set_label("sensor (1 = top, 16 = bottom)")
    cb.ax.invert_yaxis()
    path = Path(out_dir) / "tank_layers.png"
    fig.savefig(path, dpi=DPI)
    return path


def plot_daily(result, out_dir) -> Path:
    """Per day: building coil energy (with the design's span), tank start/end, collapse marks."""
    d = result.daily.copy()
    x = pd.to_datetime(pd.Index(d.index))
    op = d["operating"].to_numpy().astype(bool)
    col = d["collapsed"].to_numpy().astype(bool)
    fig = Figure(figsize=(13, 6.5), layout="constrained")
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    ax1.axhspan(*DAILY_KWH_TARGET, color="tab:green", alpha=0.12, lw=0,
                label=f"design target span {DAILY_KWH_TARGET[0]:,.0f}-{DAILY_KWH_TARGET[1]:,.0f} kWh")
    ax1.bar(x[op & ~col], d["coil_energy_kwh"][op & ~col], width=0.8, color="tab:blue",
            label="building coil energy (5 floors)")
    ax1.bar(x[col], d["coil_energy_kwh"][col], width=0.8, color="tab:red",
            label="… on a day whose stratification collapsed")
    ax1.plot(x[op], d["discharge_kwh"][op], "D", ms=4, color="k", mfc="w", label="tank discharge")
    ax1.set_ylabel("energy per day [kWh]")
    ax1.grid(alpha=0.3, axis="y")
    limit = result.config.tank.discharge_limit_c
    ax2.plot(x[op], d["t_tes_start_c"][op], "o", ms=4, color="tab:blue", label="tank mean at start of operation")
    ax2.plot(x[op], d["t_tes_end_c"][op], "s", ms=4, color="tab:orange", label="tank mean at end of operation")
    ax2.plot(x[op], d["t_tes_out_max_c"][op], "^", ms=4, color="0.4", mfc="none",
             label="highest tank outlet in operation")
    if col.any():
        ax2.plot(x[col], d["t_tes_end_c"][col], "x", ms=10, mew=2, color="tab:red", label="collapse")
    ax2.axhline(limit, color="tab:red", lw=0.8, ls="--", label=f"discharge limit {limit:g} °C")
    ax2.set_ylabel("tank temperature [°C]")
    ax2.set_xlabel("day (weekends and holidays: AHUs off, no bar)")
    ax2.grid(alpha=0.3)
    for ax in (ax1, ax2):
        ax.legend(loc="upper left", bbox_to_anchor=(1.005, 1.0), fontsize=8, frameon=False)
    n_col = int(col.sum())
    ax1.set_title(f"Daily picture: {int(op.sum())} operating days of {len(d)}, "
                  f"{n_col} with collapsed stratification"
                  + ("" if n_col else " (none collapsed in the period)"), fontsize=10)
    if len(d) > 14:
        ax2.xaxis.set_major_locator(WeekdayLocator(byweekday=MO))
        ax2.xaxis.set_minor_locator(DayLocator())
    ax2.xaxis.set_major_formatter(DateFormatter("%a %d %b"))
    fig.autofmt_xdate()
    path = Path(out_dir) / "daily.png"
    fig.savefig(path, dpi=DPI)
    return path


def potential_k(result) -> np.ndarray:
    """True limit minus measured coil inlet while the reference floor's fan runs [K]."""
    b = result.bas
    on = b["fan_on"].to_numpy() > 0
    p = (b["true_t_lim_c"] - b["t_chws_c"]).to_numpy()[on]
    return p[np.isfinite(p)]


def plot_potential(result, out_dir) -> Path:
    """Histogram of the potential T_lim - t_chws while the fan runs (the paper's Fig. 15)."""
    p = potential_k(result)
    fig = Figure(figsize=(7.5, 4.5), layout="constrained")
    ax = fig.add_subplot()
    if p.size:
        lo, hi = math.floor(p.min()), math.ceil(p.max())
        ax.hist(p, bins=np.arange(lo, hi + 0.5, 0.5), color="tab:blue", alpha=0.8,
                weights=np.full(p.size, 100.0 / p.size), label="emulator, 5-min steps with fan on")
        ax.axvline(p.mean(), color="tab:blue", lw=1.5, label=f"emulator mean {p.mean():.2f} K")
    ax.axvline(PAPER_MEAN_POTENTIAL_K, color="tab:red", lw=1.5, ls="--",
               label=f"paper mean {PAPER_MEAN_POTENTIAL_K:.2f} K (Fig. 15)")
    ax.axvspan(*POTENTIAL_TARGET_K, color="tab:red", alpha=0.08, lw=0,
               label=f"target span of the mean, {POTENTIAL_TARGET_K[0]:g}-{POTENTIAL_TARGET_K[1]:g} K")
    ax.axvline(0.0, color="k", lw=0.6)
    ax.set_xlabel("potential $T_{lim} - t_{chws}$ [K]  (negative: the inlet is too warm for the load)")
    ax.set_ylabel("share of steps [%]")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.005, 1.0), frameon=False)
    ax.grid(alpha=0.3)
    neg = float((p < 0).mean() * 100) if p.size else float("nan")
    ax.set_title(f"Potential for raising the chilled-water supply, reference floor "
                 f"({p.size} steps, {neg:.0f} % below zero)", fontsize=10)
    path = Path(out_dir) / "potential_histogram.png"
    fig.savefig(path, dpi=DPI)
    return path


# ---------------------------------------------------------------------------
# figures and targets
# ---------------------------------------------------------------------------
def _f(v) -> float:
    return float(v) if v is not None and np.isfinite(v) else float("nan")


def charge_per_night_kwh(result) -> pd.Series:
    """Heat pump charge per night [kWh]: noon-to-noon windows, labelled by the day they precede.

    A night straddles two calendar days, so ``daily["charge_kwh"]`` splits it; this does not.
    """
    b = result.bas
    step_h = float(b.index.to_series().diff().dt.total_seconds().median()) / 3600.0 if len(b) > 1 else 5 / 60
    e = b["q_hp_kw"] * step_h
    return e.groupby((b.index + pd.Timedelta(hours=12)).date).sum()


def report_figures(result) -> dict:
    """:func:`season_figures` plus daily charge/discharge statistics, COP, the coil inlet and
    the evidence behind the potential (by part load; dry limit)."""
    fig = dict(season_figures(result))
    daily = result.daily
    op = daily[daily["operating"]]
    chg = charge_per_night_kwh(result)
    chg = chg[chg > 1.0]
    dis = op["discharge_kwh"]
    for name, s in (("charge", chg), ("discharge", dis)):
        fig[f"{name}_days"] = int(len(s))
        fig[f"{name}_kwh_day_mean"] = _f(s.mean()) if len(s) else float("nan")
        fig[f"{name}_kwh_day_median"] = _f(s.median()) if len(s) else float("nan")
        fig[f"{name}_kwh_day_min"] = _f(s.min()) if len(s) else float("nan")
        fig[f"{name}_kwh_day_max"] = _f(s.max()) if len(s) else float("nan")
    cop = daily.loc[daily["hp_electricity_kwh"] > 0, "hp_cop_mean"]
    fig["hp_cop_day_min"] = _f(cop.min()) if len(cop) else float("nan")
    fig["hp_cop_day_max"] = _f(cop.max()) if len(cop) else float("nan")
    e = op["coil_energy_kwh"]
    lo, hi = DAILY_KWH_TARGET
    fig["building_daily_kwh_p10"] = _f(e.quantile(0.1)) if len(e) else float("nan")
    fig["building_daily_kwh_p90"] = _f(e.quantile(0.9)) if len(e) else float("nan")
    fig["share_days_in_target_span"] = _f(((e >= lo) & (e <= hi)).mean()) if len(e) else float("nan")
    fig["days_outlet_above_discharge_limit"] = int((op["t_tes_out_max_c"] > result.config.tank.discharge_limit_c).sum())

    b = result.bas
    on = b["fan_on"].to_numpy() > 0
    g = b[on]
    pot = (g["true_t_lim_c"] - g["t_chws_c"]).to_numpy()
    fig["mean_t_chws_fan_on_c"] = _f(g["t_chws_c"].mean()) if len(g) else float("nan")
    collapsed_days = {str(d) for d in daily.index[daily["collapsed"].astype(bool)]}
    on_collapsed = np.isin(g.index.strftime("%Y-%m-%d"), sorted(collapsed_days))
    fig["mean_t_chws_fan_on_collapsed_days_c"] = _f(g["t_chws_c"][on_collapsed].mean()) if on_collapsed.any() else float("nan")
    fig["mean_t_chws_fan_on_other_days_c"] = _f(g["t_chws_c"][~on_collapsed].mean()) if (~on_collapsed).any() else float("nan")
    # the peaks come with the morning pull-down; the peak an hour after start is the steady one
    start = g.index.to_series().groupby(g.index.date).transform("min")
    settled = (g.index.to_series() - start) >= pd.Timedelta(hours=1)
    fig["peak_reference_demand_after_first_hour_kw"] = (
        _f(g.loc[settled.to_numpy(), "true_q_demand_kw"].max()) if settled.any() else float("nan"))
    if len(g):
        i = g["true_q_demand_kw"].idxmax()
        fig["peak_reference_demand_minutes_after_start"] = float((i - start.loc[i]).total_seconds() / 60.0)
        fig["peak_reference_demand_t_ma_c"] = _f(g.loc[i, "t_ma_c"])
    fig["mean_t_lim_fan_on_c"] = _f(g["true_t_lim_c"].mean()) if len(g) else float("nan")
    fig["mean_potential_k_collapsed_days"] = _f(pot[on_collapsed].mean()) if on_collapsed.any() else float("nan")
    fig["mean_potential_k_other_days"] = _f(pot[~on_collapsed].mean()) if (~on_collapsed).any() else float("nan")
    fig["median_potential_k"] = _f(np.median(pot)) if pot.size else float("nan")
    fig["share_potential_negative"] = _f((pot < 0).mean()) if pot.size else float("nan")
    rated = result.config.coil.rated_capacity_kw
    plr = (g["true_q_demand_kw"] / rated).to_numpy()
    fig["mean_part_load_ratio"] = _f(plr.mean()) if plr.size else float("nan")
    fig["share_steps_below_half_load"] = _f((plr < 0.5).mean()) if plr.size else float("nan")
    for key, lo_b, hi_b in (("below_25pct", -np.inf, 0.25), ("25_50pct", 0.25, 0.5), ("above_50pct", 0.5, np.inf)):
        s = (plr >= lo_b) & (plr < hi_b)
        fig[f"mean_potential_k_load_{key}"] = _f(pot[s].mean()) if s.any() else float("nan")
    # Where the limit lies above the mixed air's dew point the coil at its limit is (at
    # least partly) dry: sensible only, a much warmer admissible inlet.
    ref = result.config.floors[result.config.reference_index]
    x_oa = ref.outdoor_air_fraction
    w_oa = psy.humidity_ratio(g["t_oa_c"].to_numpy(), g["rh_oa_pct"].to_numpy(), g["p_oa_pa"].to_numpy())
    w_ma = x_oa * w_oa + (1 - x_oa) * g["true_w_room"].to_numpy()
    t_dp = psy.dew_point_from_humidity_ratio_c(w_ma, g["p_oa_pa"].to_numpy())
    dry = g["true_t_lim_c"].to_numpy() > t_dp
    fig["share_limit_above_dew_point"] = _f(dry.mean()) if dry.size else float("nan")
    fig["mean_potential_k_limit_dry"] = _f(pot[dry].mean()) if dry.any() else float("nan")
    fig["mean_potential_k_limit_wet"] = _f(pot[~dry].mean()) if (~dry).any() else float("nan")
    fig["coil_rated_kw"] = float(rated)
    # the paper-regime figures, under their fixed keys
    fig["median_tank_discharge_kwh_per_day"] = _f(dis.median()) if len(dis) else float("nan")
    q_ref = g["true_q_coil_kw"].to_numpy()
    fig["share_ref_coil_above_60pct"] = (
        _f((q_ref > REF_COIL_HIGH_LOAD * rated).mean()) if q_ref.size else float("nan"))
    fig["mean_ref_coil_part_load"] = _f(q_ref.mean() / rated) if q_ref.size else float("nan")
    fig["fan_on_steps"] = int(on.sum())
    fig["share_fan_on_steps_before_occupancy"] = (
        _f(1.0 - g["occupied_on"].to_numpy().astype(bool).mean()) if "occupied_on" in g and len(g) else float("nan"))
    return fig


def _after_start(fig: dict) -> str:
    m = fig.get("peak_reference_demand_minutes_after_start", float("nan"))
    if not m == m:
        return "at an unknown time"
    return "in the AHU's first 5-min step" if m < 5 else f"{m:.0f} min after the AHU starts"


def _verdict(ok: bool | None) -> str:
    return "n/a" if ok is None else ("yes" if ok else "no")


def target_table(fig: dict, *, period_days: int | None = None) -> pd.DataFrame:
    """Each design sizing target next to the emulator's figure, with a verdict and a reason.

    ``meets`` is "yes", "no", "partly" or "n/a"; ``rule`` states the test applied (the
    design words "roughly" and "approaches" are read with the tolerances given there).
    """
    days = period_days if period_days is not None else fig["days"]
    rows = []
    lo, hi = DAILY_KWH_TARGET
    e_min, e_max = fig["building_daily_kwh_min"], fig["building_daily_kwh_max"]
    ends_ok = abs(e_min - lo) <= 0.1 * lo and abs(e_max - hi) <= 0.1 * hi
    covers = e_min <= lo * 1.1 and e_max >= hi * 0.9
    meets = "yes" if ends_ok else ("partly" if covers else "no")
    if days < SEASON_MIN_DAYS:
        meets = "n/a"
    rows.append(dict(
        key="building_daily_kwh", figure="building coil energy per operating day, min / median / max", unit="kWh",
        emulator=f"{e_min:,.0f} / {fig['building_daily_kwh_median']:,.0f} / {e_max:,.0f}",
        target=f"span roughly {lo:,.0f}-{hi:,.0f}", meets=meets,
        rule="both ends within 10 % of the target's (needs >= 28 days); partly: covers it but wider",
        note=f"10th-90th percentile {fig['building_daily_kwh_p10']:,.0f}-{fig['building_daily_kwh_p90']:,.0f} kWh; "
             f"{fig['share_days_in_target_span']:.0%} of operating days inside the span"))
    peak, rated = fig["peak_reference_demand_kw"], fig["coil_rated_kw"]
    rows.append(dict(
        key="peak_reference_demand_kw", figure="reference floor peak demand (true)", unit="kW",
        emulator=f"{peak:,.0f}", target=f"approaches the coil's {rated:.0f}",
        meets=_verdict(0.85 * rated <= peak <= 1.10 * rated) if days >= SEASON_MIN_DAYS else "n/a",
        rule="85-110 % of the rating over the season",
        note=f"{peak / rated:.0%} of the rating, reached {_after_start(fig)} "
             f"(morning pull-down, mixed air {fig.get('peak_reference_demand_t_ma_c', float('nan')):.1f} C "
             f"against the rating's 28 C); from one hour after start the peak is "
             f"{fig['peak_reference_demand_after_first_hour_kw']:,.0f} kW ({fig['peak_reference_demand_after_first_hour_kw'] / rated:.0%}); "
             f"peak duty delivered {fig['peak_reference_coil_kw']:,.0f} kW"))
    season = days >= SEASON_MIN_DAYS
    n_op = fig["operating_days"]
    n_col = fig["collapse_days"]
    c_lo, c_hi = (v * n_op / COLLAPSE_DAYS_TARGET_BASIS for v in COLLAPSE_DAYS_TARGET)
    rows.append(dict(
        key="collapse_days", figure="operating days with collapsed stratification", unit="days",
        emulator=f"{n_col} of {n_op} operating days ({days} days)",
        target=f"{COLLAPSE_DAYS_TARGET[0]}-{COLLAPSE_DAYS_TARGET[1]} of {COLLAPSE_DAYS_TARGET_BASIS} operating days"
               + ("" if n_op == COLLAPSE_DAYS_TARGET_BASIS else f", here {c_lo:.1f}-{c_hi:.1f} of {n_op}")
               + f" (paper 9 of 62 days, {PAPER_COLLAPSE_RATE:.1%}, on high-load days)",
        meets=_verdict(c_lo <= n_col <= c_hi) if season else "n/a",
        rule=f"{COLLAPSE_DAYS_TARGET[0]}-{COLLAPSE_DAYS_TARGET[1]} per {COLLAPSE_DAYS_TARGET_BASIS} operating days, "
             f"scaled to the period's (needs >= {SEASON_MIN_DAYS} days)",
        note=f"{n_col / max(n_op, 1):.0%} of operating days (the paper does not say whether its 62 "
             "days include weekends); emulator criterion: at the end of operation top - bottom sensor < 2 K with "
             "the top > 12 C; the paper's: top - bottom <= 1 C"))
    pot = fig["mean_potential_k"]
    p_lo, p_hi = POTENTIAL_TARGET_K
    pot_note = ""
    if pot == pot:
        side = ("higher than" if pot > PAPER_MEAN_POTENTIAL_K + 0.05
                else "lower than" if pot < PAPER_MEAN_POTENTIAL_K - 0.05 else "about")
        pot_note = (
            f"{side} the paper's. Where it comes from: (1) part load - "
            f"{fig['share_steps_below_half_load']:.0%} of fan-on steps need under half the coil's rating "
            f"(mean demand {fig['mean_part_load_ratio']:.0%}); mean potential "
            f"{fig['mean_potential_k_load_below_25pct']:.1f} K below 25 % load, "
            f"{fig['mean_potential_k_load_25_50pct']:.1f} K at 25-50 %, "
            f"{fig['mean_potential_k_load_above_50pct']:.1f} K above 50 %; "
            f"(2) the true limit includes the dry regime - on {fig['share_limit_above_dew_point']:.0%} of steps the "
            f"limit lies above the mixed air's dew point (a sensible-only coil), potential there "
            f"{fig['mean_potential_k_limit_dry']:.1f} K against {fig['mean_potential_k_limit_wet']:.1f} K; "
            f"(3) the tank - {fig['mean_potential_k_other_days']:.1f} K on days that stay stratified, "
            f"{fig['mean_potential_k_collapsed_days']:.1f} K on collapsed days (the inlet follows the exhausted "
            f"tank's outlet); {fig['share_potential_negative']:.0%} of steps below zero")
    rows.append(dict(
        key="mean_potential_k", figure="mean potential T_lim - t_chws while the fan runs", unit="K",
        emulator=f"{pot:.2f}", target=f"{p_lo:g}-{p_hi:g} (paper {PAPER_MEAN_POTENTIAL_K:.2f})",
        meets=_verdict(p_lo <= pot <= p_hi) if season else "n/a",
        rule=f"{p_lo:g}-{p_hi:g} K (needs >= {SEASON_MIN_DAYS} days)", note=pot_note))
    dis_med = fig["median_tank_discharge_kwh_per_day"]
    d_lo, d_hi = DISCHARGE_KWH_TARGET
    rows.append(dict(
        key="median_tank_discharge_kwh_per_day", figure="tank discharge per operating day, median", unit="kWh",
        emulator=f"{dis_med:,.0f}", target=f"{d_lo:,.0f}-{d_hi:,.0f}",
        meets=_verdict(d_lo <= dis_med <= d_hi) if season else "n/a",
        rule=f"{d_lo:,.0f}-{d_hi:,.0f} kWh (needs >= {SEASON_MIN_DAYS} days)",
        note=f"min / max {fig['discharge_kwh_day_min']:,.0f} / {fig['discharge_kwh_day_max']:,.0f} kWh over "
             f"{fig['discharge_days']} operating days (whole calendar day, optimal start included); "
             f"tank 5 -> 17 C holds about {12 * fig['tank_capacity_kwh_per_k']:,.0f} kWh"))
    share = fig["share_ref_coil_above_60pct"]
    rows.append(dict(
        key="share_ref_coil_above_60pct",
        figure=f"fan-on steps with the reference coil above {REF_COIL_HIGH_LOAD:.0%} of its rating (true duty)",
        unit="-", emulator=f"{share:.1%}",
        target=f">= {REF_COIL_HIGH_LOAD_SHARE_TARGET:.0%} (above {REF_COIL_HIGH_LOAD * rated:.0f} kW)",
        meets=_verdict(share >= REF_COIL_HIGH_LOAD_SHARE_TARGET) if season else "n/a",
        rule=f">= {REF_COIL_HIGH_LOAD_SHARE_TARGET:.0%} of fan-on steps (needs >= {SEASON_MIN_DAYS} days)",
        note=f"mean duty {fig['mean_ref_coil_part_load']:.0%} of the {rated:.0f} kW (clean) rating over "
             f"{fig['fan_on_steps']} fan-on 5-min steps"
             + (f", {fig['share_fan_on_steps_before_occupancy']:.0%} of them before occupancy (optimal start)"
                if fig.get("share_fan_on_steps_before_occupancy", float("nan")) == fig.get(
                    "share_fan_on_steps_before_occupancy") else "")))
    t_in = fig["mean_t_chws_fan_on_c"]
    rows.append(dict(
        key="mean_t_chws_fan_on_c", figure="mean coil water inlet while the fan runs", unit="C",
        emulator=f"{t_in:.2f}", target=f"near the {DESIGN_SUPPLY_C:g} C design", meets=_verdict(abs(t_in - DESIGN_SUPPLY_C) <= 1.0),
        rule="within 1 K", note=f"{fig['mean_t_chws_fan_on_other_days_c']:.2f} C on days that stay stratified, "
        f"{fig['mean_t_chws_fan_on_collapsed_days_c']:.2f} C on collapsed days (the inlet follows the tank outlet); "
        f"limit temperature mean {fig['mean_t_lim_fan_on_c']:.2f} C"))
    cap = fig["tank_capacity_kwh_per_k"]
    rows.append(dict(
        key="tank_capacity_kwh_per_k", figure="tank capacity M c_p", unit="kWh/K", emulator=f"{cap:.1f}",
        target=f"about {TANK_KWH_PER_K_TARGET:.0f} (273 m3)", meets=_verdict(abs(cap / TANK_KWH_PER_K_TARGET - 1) <= 0.02),
        rule="within 2 %", note="5 -> 13 C about 2,540 kWh (paper Table 3: 2,286)"))
    t0 = fig["mean_t_tes_start_c"]
    rows.append(dict(
        key="mean_t_tes_start_c", figure="tank mean at start of operation (conventional 6 C charge)", unit="C",
        emulator=f"{t0:.2f}", target="fixed setpoint near the design supply, 6 C", meets=_verdict(abs(t0 - 6.0) <= 0.5),
        rule="within 0.5 K of the setpoint", note=f"tank mean at end of operation {fig['mean_t_tes_end_c']:.2f} C"))
    # informational rows, no target in the design
    info = [
        ("charge_kwh_day", "heat pump charge per night (noon to noon), mean / median / max", "kWh",
         f"{fig['charge_kwh_day_mean']:,.0f} / {fig['charge_kwh_day_median']:,.0f} / {fig['charge_kwh_day_max']:,.0f}",
         f"{fig['charge_days']} nights with charge; smallest {fig['charge_kwh_day_min']:,.0f} kWh: the weekend "
         "nights only top up the tank charged on Friday night"),
        ("discharge_kwh_day", "tank discharge per operating day, mean / min / max", "kWh",
         f"{fig['discharge_kwh_day_mean']:,.0f} / {fig['discharge_kwh_day_min']:,.0f} / {fig['discharge_kwh_day_max']:,.0f}",
         f"season total {fig['discharge_kwh_total'] / 1e3:.1f} MWh, charged {fig['charge_kwh_total'] / 1e3:.1f} MWh"),
        ("peak_building_coil_kw", "peak building coil duty (5 floors), reference floor", "kW",
         f"{fig['peak_building_coil_kw']:,.0f}, {fig['peak_reference_coil_kw']:,.0f}", ""),
        ("hp_cop", "heat pump COP, season (charge / electricity); daily min-max", "-",
         f"{fig['hp_cop_season']:.2f}; {fig['hp_cop_day_min']:.2f}-{fig['hp_cop_day_max']:.2f}",
         f"electricity {fig['hp_electricity_kwh_total'] / 1e3:.2f} MWh"),
        ("max_t_tes_out_c", "highest tank outlet in operation", "C", f"{fig['max_t_tes_out_c']:.2f}",
         f"discharge limit 17 C exceeded on {fig['days_outlet_above_discharge_limit']} operating days"),
        ("unmet_minutes_reference", "unmet minutes, reference floor (return > setpoint + 0.5 K)", "min",
         f"{fig['unmet_minutes_reference']}", ""),
    ]
    for key, name, unit, val, note in info:
        rows.append(dict(key=key, figure=name, unit=unit, emulator=val, target="", meets="n/a",
                         rule="no design target", note=note))
    return pd.DataFrame(rows, columns=["key", "figure", "unit", "emulator", "target", "meets", "rule", "note"])


# ---------------------------------------------------------------------------
# real tank, thermocline width
# ---------------------------------------------------------------------------
def thermocline_layers(frame: pd.DataFrame, cols, mask) -> float:
    """Mean number of sensors at an intermediate temperature (20-80 % of the top-bottom
    range) over the steps in ``mask``; NaN when no step has a range above 2 K.

    In a two-zone profile this is the thermocline's width in sensor spacings; a band of
    intermediate water (a partly charged tank) counts too.
    """
    t = frame.loc[np.asarray(mask, bool), list(cols)].to_numpy()
    if not t.size:
        return float("nan")
    top, bot = t.max(1), t.min(1)
    ok = (top - bot) > 2.0
    if not ok.any():
        return float("nan")
    frac = (t[ok] - bot[ok, None]) / (top[ok] - bot[ok])[:, None]
    return float(((frac > 0.2) & (frac < 0.8)).sum(1).mean())


def _load_real(real):
    """(tank frame, plant frame or None, note)."""
    if real is False:
        return None, None, "real tank panel skipped (not asked for)"
    if isinstance(real, pd.DataFrame):
        return real, None, ""
    if not real_tank.available():
        return None, None, (f"real tank panel skipped: the data were not found (set ${real_tank.ENV_VAR} or "
                            f"place {real_tank.TES_FILE} in <repository root>/../shared/data/tes_plant)")
    tank = real_tank.read_real_tank()
    try:
        plant = real_tank.read_real_plant()
    except FileNotFoundError:
        plant = None
    return tank, plant, ""


# ---------------------------------------------------------------------------
# writing the report
# ---------------------------------------------------------------------------
@dataclass
class ReportOutputs:
    """What :func:`write_report` wrote."""

    out_dir: Path
    figures: dict
    """Numbers of :func:`report_figures` (and the real tank's, when read)."""
    table: pd.DataFrame
    files: list
    notes: list


def write_report(result, out_dir, *, real="auto") -> ReportOutputs:
    """Write the figures, ``season_figures.csv``, ``summary.md`` and ``summary.json``.

    Parameters
    ----------
    result : EmulationResult
    out_dir : path-like
        Created if needed.
    real : "auto", DataFrame or False
        The real tank (:func:`tescharge.real_tank.read_real_tank`): "auto" reads it when
        available; False leaves its panel out.  Absent data: the panel is left out and
        the summary says so.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    shown = pick_days(result)
    real_frame, real_plant, real_note = _load_real(real)
    notes = list(shown.notes)
    if real_note:
        notes.append(real_note)
    files = [plot_room(result, out, shown.window), plot_ahu_coil(result, out, shown.window)]
    real_days = real_tank.discharge_days(real_frame, real_plant) if real_frame is not None else None
    real_day = real_days.index[0] if real_days is not None else None
    if real_plant is not None:
        notes.append("real tank day: the largest discharge among complete days without a gap in the flow log "
                     "(14 April 08:25-10:15 discharges with its flow logged as 0; see tescharge.real_tank)")
    files.append(plot_tank_layers(result, out, real=real_frame, days=shown, real_day=real_day))
    files += [plot_daily(result, out), plot_potential(result, out)]

    fig = report_figures(result)
    cols = [f"t_tes_l{i:02d}_c" for i in range(1, 17)]
    for label, day in (("holding", shown.holding), ("collapsed", shown.collapsed)):
        if day is not None:
            g = _day_slice(result.bas, [day])
            fig[f"thermocline_layers_emulator_{label}"] = thermocline_layers(g, cols, g["m_tes_kgs"] > 0)
    if real_frame is not None:
        g = _day_slice(real_frame, [real_day])
        fig["thermocline_layers_real"] = thermocline_layers(g, real_tank.LAYER_COLUMNS, g["mode"] == "discharge")
        fig["real_discharge_m3"] = float(real_days.loc[real_day])
    table = target_table(fig)
    table.to_csv(out / "season_figures.csv", index=False)
    files.append(out / "season_figures.csv")

    meta = {k: json_ready(v) for k, v in result.meta.items()}
    run = {"weather": meta.get("weather"), "start": meta.get("start"), "end": meta.get("end"),
           "seed": meta.get("seed", result.seed), "spinup_days": meta.get("spinup_days"),
           "charge_setpoint_c": meta.get("charge_setpoint_c"), "quick": meta.get("quick", False),
           "emulation_wall_s": meta.get("wall_s")}
    days_shown = {"room_ahu_window": [str(d) for d in shown.window],
                  "tank_holding": str(shown.holding) if shown.holding is not None else None,
                  "tank_collapsed": str(shown.collapsed) if shown.collapsed is not None else None,
                  "tank_fallback": str(shown.fallback) if shown.fallback is not None else None,
                  "real_tank_day": str(real_day) if real_day is not None else None}
    files += [out / "summary.md", out / "summary.json"]
    rows = table.set_index("key")
    regime = {k: {"value": json_ready(fig[k]), "target": rows.loc[k, "target"], "rule": rows.loc[k, "rule"],
                  "meets": rows.loc[k, "meets"]} for k in REGIME_KEYS}
    payload = {"run": run, "regime": regime, "figures": {k: json_ready(v) for k, v in fig.items()},
               "targets": table.to_dict(orient="records"), "days_shown": days_shown, "notes": notes,
               "files": [p.name for p in files]}
    (out / "summary.json").write_text(json.dumps(payload, indent=2, ensure_ascii=False) + "\n")
    (out / "summary.md").write_text(_summary_md(run, fig, table, days_shown, notes, result, files))
    return ReportOutputs(out_dir=out, figures=fig, table=table, files=files, notes=notes)


def _md_table(table: pd.DataFrame) -> str:
    cols = ["figure", "unit", "emulator", "target", "meets", "note"]
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for _, r in table.iterrows():
        lines.append("| " + " | ".join(str(r[c]).replace("|", "/") for c in cols) + " |")
    return "\n".join(lines)


def _summary_md(run, fig, table, days_shown, notes, result, files) -> str:
    quick = " (QUICK: one week, 2 spin-up days - the verdicts need the full season)" if run["quick"] else ""
    out = [f"# Emulator realism report{quick}", "",
           f"Weather `{run['weather']}`, {run['start']} to {run['end']}, seed {run['seed']}, "
           f"{run['spinup_days']} spin-up days, conventional charge setpoint {run['charge_setpoint_c']} C every night; "
           f"emulation took {run['emulation_wall_s']} s.", "",
           "## The paper's regime", "",
           "| figure (`summary.json` key) | emulator | target | meets |", "|---|---|---|---|"]
    rows = table.set_index("key")
    out += [f"| {rows.loc[k, 'figure']} (`{k}`) | {rows.loc[k, 'emulator']} | {rows.loc[k, 'target']} | "
            f"{rows.loc[k, 'meets']} |" for k in REGIME_KEYS]
    out += ["", "## Sizing targets (DESIGN.md §2) against the emulator", "",
            _md_table(table), "",
            "Rules for `meets`: " + "; ".join(f"{r.key}: {r.rule}" for r in table.itertuples() if r.rule != "no design target"),
            "", "## Season figures (`tescharge.emulator.report.season_figures`)", "", "```",
            format_season_figures(season_figures(result)), "```", "",
            "## Figures", ""]
    captions = {
        "room.png": f"room: reference-floor return air vs setpoint and the true room air, {', '.join(days_shown['room_ahu_window'])}",
        "ahu_coil.png": "AHU/coil: valve, coil duty vs demand (true), coil water inlet vs limit temperature, same days",
        "tank_layers.png": "tank: the emulator's 16 sensors on a stratified day "
                           f"({days_shown['tank_holding']}) and a "
                           + (f"collapsed day ({days_shown['tank_collapsed']})" if days_shown["tank_collapsed"]
                              else f"warmest day ({days_shown['tank_fallback']}; none collapsed)")
                           + (f", next to the real tank's 16 layers on {days_shown['real_tank_day']}"
                              if days_shown["real_tank_day"] else " (real tank panel skipped, see notes)"),
        "daily.png": "daily: building coil energy with the target span, tank start/end, collapse marks",
        "potential_histogram.png": "potential T_lim - t_chws while the fan runs, with the paper's 4.52 K",
    }
    for p in files:
        if p.suffix == ".png":
            out.append(f"* `{p.name}`: {captions.get(p.name, '')}")
    out += ["", "## The tank against the real one", ""]
    if "thermocline_layers_real" in fig:
        out.append(
            f"Sensors at an intermediate temperature (20-80 % of the top-bottom range) while discharging, mean "
            f"over the steps: emulator {fig.get('thermocline_layers_emulator_holding', float('nan')):.1f} "
            f"(stratified day), {fig.get('thermocline_layers_emulator_collapsed', float('nan')):.1f} (collapsed day); "
            f"real tank {fig['thermocline_layers_real']:.1f} on the day shown "
            f"({fig['real_discharge_m3']:,.0f} m3 discharged). In a two-zone profile that count is the "
            "thermocline's width; bands of intermediate water count too (the real tank holds such a band on "
            "some days, e.g. about 9.7 C on 14 April), so read the panels as well. The real tank is about ten "
            "times the emulator's volume, measured in spring (late March to mid April), and discharges in the "
            "afternoon and evening: compare the shape of the profile, not its level or timing.")
    else:
        out.append("Real tank data absent: panel skipped.")
    if notes:
        out += ["", "## Notes", ""] + [f"* {n}" for n in notes]
    out += ["", "Numbers: `summary.json` (all figures), `season_figures.csv` (the table above)."]
    return "\n".join(out) + "\n"


def run_report(out_dir, *, quick: bool = False, weather: str = "seoul-tmyx", seed: int = 0,
               real="auto", progress: bool = False) -> tuple[object, ReportOutputs]:
    """Run the emulator over the report's period and write the report; returns (result, outputs)."""
    result = run_season(weather, quick=quick, seed=seed, progress=progress)
    return result, write_report(result, out_dir, real=real)

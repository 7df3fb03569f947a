"""What a plan gives back besides ``plan.json``: the figure an operator checks, the export a BAS takes, the words.

* :func:`plan_figure` — ``plan.png``: the tank outlet against the coil limit over the day with the binding step
  marked, the tank average, the duty, and in shaping mode the room inside its comfort band; an infeasible plan
  says so in its title and shades the steps above the limit, a failed plan without a trajectory gives a figure
  that says it failed.
* :func:`write_setpoint_csv` — ``setpoint.csv``: one row, the charging window leading into the planned day (the
  heat pump's off-peak window, :class:`~tescharge.emulator.config.HeatPumpConfig`) as ISO 8601 times with their
  offset, and the charge setpoint [°C] (empty unless the plan is optimal).
* :func:`binding_text`, :func:`shortfall_text`, :func:`envelope_text` — the binding limit, an infeasible day's
  miss and the coil-envelope warning in words, for :func:`~tescharge.planning.plan.summary_text` and the figure's
  title.
"""
from __future__ import annotations

import csv
import math
import textwrap
from datetime import timedelta, timezone
from pathlib import Path
from zoneinfo import ZoneInfo

import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.dates import AutoDateLocator, DateFormatter, HourLocator
from matplotlib.figure import Figure

from ..emulator.config import HeatPumpConfig
from ..errors import InputError
from ..formulation.problem import T0_MAX_C, T0_MIN_C, T_END_MAX_C
from ..solvers import Result
from ..weather import TIMEZONE

SETPOINT_COLUMNS = ("charge_start", "charge_end", "charge_setpoint_c", "date", "mode", "status", "binding",
                    "shortfall_k")
"""The columns of ``setpoint.csv``: the charging window's start and end (ISO 8601 with offset), the setpoint [°C]
(empty unless ``status`` is ``optimal``), the planned day, the mode, the status, the binding limit and, for an
infeasible day, the shortfall at the coldest charge [K]."""

BINDING_KINDS = ("coil", "start", "end", "upper bound")
"""Every value :attr:`Result.binding` takes (None: no verified answer); :func:`binding_text` words each."""

SETPOINT_RESOLUTION_K = 1e-6
"""``setpoint.csv`` writes the setpoint rounded down to this [K]: never warmer than the verified ``T0*``."""

FIGURE_DPI = 110
"""Resolution of ``plan.png`` [dots per inch]."""

COMFORT_TOL_K = 0.01
"""The room counts as at an edge of its comfort band within this of it [K]."""

ACTIVE_TOL_K = 0.01
"""A coil check counts as met with equality (the outlet at the limit) within this slack [K]."""

SHOWN_TOL_K = 1e-6
"""The figure shades a step as above the limit when its outlet exceeds the limit by more than this [K] (an
optimal plan's binding step sits on the limit to round-off)."""


# ---------------------------------------------------------------------------------------------
# words
# ---------------------------------------------------------------------------------------------
def _hhmm(ts) -> str:
    return f"{pd.Timestamp(ts):%H:%M}"


def _binding_row(result: Result):
    traj = result.trajectory
    k = result.binding_step
    if k is None or not len(traj) or not 0 <= k < len(traj):
        return None
    return traj.iloc[k]


def binding_parts(result: Result) -> tuple[str, str]:
    """``(limit, note)``: the limit that sets the charge (optimal) or that no charge meets (infeasible), in words,
    and what goes with it ("" when nothing does).

    ``"coil"``: the tank outlet meets the coil limit (less the plate exchanger's approach) at the binding step,
    ``"coil limit at 14:35"``; noted: the other steps with the outlet at the limit, and in shaping mode the room at
    an edge of its comfort band then. ``"start"``: the start-temperature check of the eq. 13 outlet form (no water
    in the tank is colder than its charge, so the charge itself must meet the limit),
    ``"start-temperature check at 14:35"``. ``"end"``: the end-of-day outlet against its limit
    (:data:`~tescharge.formulation.problem.T_END_MAX_C`). ``"upper bound"``: the warmest charge allowed
    (:data:`~tescharge.formulation.problem.T0_MAX_C`), every check with slack. A failed result has none.
    """
    b = result.binding
    when = f" at {_hhmm(result.binding_time)}" if result.binding_time is not None else ""
    row = _binding_row(result)
    if b == "coil":
        notes = []
        active = _active_times(result)
        if result.status == "optimal" and active and active != _hhmm(result.binding_time):
            notes.append(f"the outlet at the limit over {active}")
        if row is not None and "t_room_hi_c" in row.index and math.isfinite(float(row["t_room_c"])):
            if float(row["t_room_c"]) >= float(row["t_room_hi_c"]) - COMFORT_TOL_K:
                notes.append(f"the room at its comfort band's upper limit, {float(row['t_room_hi_c']):.1f} °C")
            elif float(row["t_room_c"]) <= float(row["t_room_lo_c"]) + COMFORT_TOL_K:
                notes.append(f"the room at its comfort band's lower limit, {float(row['t_room_lo_c']):.1f} °C")
        return f"coil limit{when}", "; ".join(notes)
    if b == "start":
        return (f"start-temperature check{when or ' at the end of the day'}",
                "the coldest water the tank holds is its charge, so the charge itself must meet the coil limit")
    if b == "end":
        return f"end-of-day outlet limit ({T_END_MAX_C:g} °C)", ""
    if b == "upper bound":
        return f"the warmest charge allowed, {T0_MAX_C:g} °C", "every check has slack"
    if b is None:
        return "none", "no verified answer"
    return f"{b}{when}", ""


def binding_text(result: Result) -> str:
    """:func:`binding_parts` in one phrase: ``"coil limit at 14:35 (the outlet at the limit over 13:10-14:40)"``."""
    limit, note = binding_parts(result)
    return f"{limit} ({note})" if note else limit


def shortfall_text(result: Result) -> str:
    """An infeasible plan's miss in words: ``"the coil limit at 17:55 by 0.08 K (...)"``."""
    limit, note = binding_parts(result)
    return f"the {limit} by {result.shortfall_k:.2f} K" + (f" ({note})" if note else "")


def _time_ranges(times: pd.DatetimeIndex, step: pd.Timedelta | None) -> str:
    """``"08:00-08:25, 17:40"``: consecutive steps joined."""
    if not len(times):
        return ""
    times = pd.DatetimeIndex(sorted(set(times)))
    step = step if step is not None else (times[1] - times[0] if len(times) > 1 else pd.Timedelta(0))
    parts, start, prev = [], times[0], times[0]
    for t in times[1:]:
        if t - prev > step:
            parts.append((start, prev))
            start = t
        prev = t
    parts.append((start, prev))
    return ", ".join(_hhmm(a) if a == b else f"{_hhmm(a)}-{_hhmm(b)}" for a, b in parts)


def _step_of(traj: pd.DataFrame) -> pd.Timedelta | None:
    t = pd.DatetimeIndex(traj["time"]).unique().sort_values()
    return (t[1:] - t[:-1]).min() if len(t) > 1 else None


def _active_times(result: Result) -> str:
    """The steps of the binding step's scenario whose coil check is met within :data:`ACTIVE_TOL_K`."""
    traj = result.trajectory
    row = _binding_row(result)
    if row is None or "slack_k" not in traj:
        return ""
    if "scenario" in traj:
        traj = traj[traj["scenario"] == row["scenario"]]
    return _time_ranges(pd.DatetimeIndex(traj["time"][traj["slack_k"] <= ACTIVE_TOL_K]), _step_of(traj))


def envelope_text(result: Result, *, short: bool = False) -> str:
    """The coil-envelope warning in words, naming the steps whose coil inputs lie outside the coil limit's fitted
    envelope (there the limit is the envelope's boundary value, not a fitted one); empty when none do. ``short``:
    one line without the times (the figure's title)."""
    traj = result.trajectory
    if "coil_in_envelope" not in traj or not len(traj):
        return ""
    inside = traj["coil_in_envelope"].to_numpy(bool)
    if inside.all():
        return ""
    times = _time_ranges(pd.DatetimeIndex(traj["time"][~inside]), _step_of(traj))
    steps = f"{int((~inside).sum())} of {inside.size} steps"
    if "scenario" in traj and traj["scenario"].nunique() > 1:
        steps += f" of {traj['scenario'].nunique()} forecast scenarios"
    k = result.binding_step
    if k is not None and 0 <= k < inside.size and not inside[k]:
        if short:
            return f"WARNING: the binding step lies outside the coil limit's fitted envelope ({steps} outside)"
        return (f"WARNING: the binding step's coil inputs lie outside the coil limit's fitted envelope, so its "
                f"limit is the envelope's boundary value, not a fitted one ({steps} outside: {times})")
    if short:
        return f"note: {steps} have coil inputs outside the coil limit's fitted envelope"
    return f"note: {steps} have coil inputs outside the coil limit's fitted envelope ({times})"


# ---------------------------------------------------------------------------------------------
# the BAS export
# ---------------------------------------------------------------------------------------------
def plan_date(result: Result) -> pd.Timestamp:
    """The planned day (midnight, naive): ``stats["plan"]["date"]``, else the local date of the first step."""
    d = result.stats.get("plan", {}).get("date")
    if d is not None:
        return pd.Timestamp(d).normalize()
    if len(result.trajectory):
        t = pd.Timestamp(result.trajectory["time"].iloc[0])
        return t.tz_localize(None).normalize() if t.tzinfo is not None else t.normalize()
    raise InputError("plan_output: the result names no planned day (no stats['plan']['date'], no trajectory)")


def plan_timezone(result: Result):
    """The plan's local time zone: its trajectory's, else :data:`tescharge.weather.TIMEZONE`."""
    if len(result.trajectory):
        tz = pd.DatetimeIndex(result.trajectory["time"]).tz
        if tz is not None:
            return tz
    return ZoneInfo(TIMEZONE)


def charge_window(date, tz=TIMEZONE, heat_pump: HeatPumpConfig | None = None) -> tuple[pd.Timestamp, pd.Timestamp]:
    """The off-peak charging window leading into ``date``: from ``window_start_hour`` (on the evening before when
    the window wraps past midnight) to ``window_end_hour`` of ``date``, local times in ``tz``."""
    hp = heat_pump or HeatPumpConfig()
    day = pd.Timestamp(date).normalize()
    day = day.tz_localize(None) if day.tzinfo is not None else day
    start = day + pd.Timedelta(hours=hp.window_start_hour)
    if hp.window_start_hour > hp.window_end_hour:
        start -= pd.Timedelta(days=1)
    end = day + pd.Timedelta(hours=hp.window_end_hour)
    return start.tz_localize(tz), end.tz_localize(tz)


def _iso(ts: pd.Timestamp) -> str:
    return ts.isoformat(timespec="seconds")


def setpoint_row(result: Result) -> dict:
    """The one row of ``setpoint.csv`` (:data:`SETPOINT_COLUMNS`): the optimal charge, or an infeasible plan's
    ``fallback_t0_c`` when it has one; otherwise the setpoint is None."""
    start, end = charge_window(plan_date(result), plan_timezone(result))
    t0 = result.t0_c if result.status == "optimal" else result.fallback_t0_c
    ok = result.status in ("optimal", "infeasible") and math.isfinite(t0)
    return {"charge_start": _iso(start), "charge_end": _iso(end),
            "charge_setpoint_c": (math.floor(float(t0) / SETPOINT_RESOLUTION_K) * SETPOINT_RESOLUTION_K
                                  if ok else None),
            "date": str(plan_date(result).date()), "mode": result.mode, "status": result.status,
            "binding": result.binding, "shortfall_k": (round(float(result.shortfall_k), 4)
                                                       if result.shortfall_k is not None else None)}


def write_setpoint_csv(result: Result, path) -> Path:
    """``setpoint.csv`` for the BAS: one row of :data:`SETPOINT_COLUMNS`, written atomically.

    The setpoint is rounded down to :data:`SETPOINT_RESOLUTION_K`. An infeasible plan writes its fallback charge
    (``status`` says ``infeasible``: no charge meets every check) or, without one, leaves the setpoint empty, as a
    failed plan does (no verified setpoint: the BAS keeps its own schedule). Returns ``path``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    row = setpoint_row(result)
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=list(SETPOINT_COLUMNS), lineterminator="\n")
        w.writeheader()
        w.writerow({k: ("" if v is None else f"{v:.6f}" if k == "charge_setpoint_c" else v)
                    for k, v in row.items()})
    tmp.replace(path)
    return path


# ---------------------------------------------------------------------------------------------
# the figure
# ---------------------------------------------------------------------------------------------
C_OUT, C_LIM, C_AVG, C_TES, C_COIL, C_ROOM, C_BAD = ("tab:blue", "tab:red", "tab:purple", "tab:blue",
                                                      "tab:orange", "tab:green", "tab:red")


def _tz_label(tz) -> str:
    name = str(tz)
    if isinstance(tz, timezone) or name.startswith("UTC"):
        off = tz.utcoffset(None) if isinstance(tz, timezone) else None
        if off is not None:
            h = off / timedelta(hours=1)
            return f"UTC{h:+g}"
    return name


def _title(result: Result) -> tuple[str, str]:
    """(title, colour)."""
    p = result.stats.get("plan", {})
    head = f"{p.get('date', '?')} ({p.get('weather', '?')}), {result.mode} mode, {result.method}"
    if result.status == "optimal":
        return f"{head}\ncharge tonight to {result.t0_c:.2f} °C; binding: {binding_text(result)}", "black"
    if result.status == "infeasible":
        why = result.stats.get("fallback_charge")
        instead = (f"; charge at {result.fallback_t0_c:.2f} °C instead" + (f" ({why})" if why else "")
                   if math.isfinite(result.fallback_t0_c) else "")
        return (f"INFEASIBLE {head}\neven a {T0_MIN_C:g} °C charge misses {shortfall_text(result)}{instead}; shaded, "
                f"drawn at {T0_MIN_C:g} °C"), C_BAD
    return f"FAILED {head}\nno verified charge: the solver's answer is not presented", C_BAD


TITLE_WIDTH = 125
"""The figure's title lines are wrapped at this many characters [-] (11 in at 11 pt)."""


def _wrapped(title: str) -> str:
    return "\n".join(textwrap.fill(line, TITLE_WIDTH) for line in title.split("\n"))


def _legend(ax):
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, frameon=False)


def _scenario_frames(traj: pd.DataFrame):
    if "scenario" not in traj:
        return traj, []
    first = traj[traj["scenario"] == traj["scenario"].min()]
    return first, [g for s, g in traj.groupby("scenario") if s != traj["scenario"].min()]


def _finite(s: pd.Series) -> bool:
    return s is not None and bool(np.isfinite(pd.to_numeric(s, errors="coerce").to_numpy(float)).any())


def plan_figure(result: Result, path) -> Path:
    """``plan.png`` (:func:`build_plan_figure`), written atomically; returns ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig = build_plan_figure(result)
    FigureCanvasAgg(fig)
    tmp = path.with_name(path.name + ".tmp")
    fig.savefig(tmp, dpi=FIGURE_DPI, format="png")
    tmp.replace(path)
    return path


def build_plan_figure(result: Result) -> Figure:
    """The picture an operator checks before accepting tonight's setpoint (a Matplotlib ``Figure`` on the Agg
    canvas, no screen needed).

    Panels on one local-time axis (HH:MM in the trajectory's time zone): the tank outlet against the coil limit
    (less the plate exchanger's approach; the two sides of each step's coil check), the binding step marked and
    the tank average [°C]; the tank's discharge and the coil duty [kW]; in shaping mode the planned room
    temperature inside its comfort band, with the fixed schedule's for comparison [°C]. Robust mode with several
    forecast scenarios: the plan's own forecast drawn full, the others thin. An infeasible plan (drawn at the
    coldest charge) has INFEASIBLE and its shortfall in the title and the steps above the limit shaded; a failed
    plan without a trajectory gives a figure that says so. Legends sit beside the axes, never over the data.
    """
    traj = result.trajectory
    title, colour = _title(result)
    cols_ok = len(traj) and {"time", "t_out_c", "t_lim_c"} <= set(traj.columns)
    if not cols_ok:
        fig = Figure(figsize=(11, 3.2), layout="constrained")
        ax = fig.add_subplot()
        ax.set_axis_off()
        ax.text(0.5, 0.5, "no trajectory to show\n\n" + textwrap.fill(result.message or "(no message)", 100),
                ha="center", va="center", fontsize=10, color=colour, transform=ax.transAxes)
        fig.suptitle(_wrapped(title), color=colour, fontsize=11)
        return fig

    tz = plan_timezone(result)
    main, others = _scenario_frames(traj)
    shaping = "t_room_lo_c" in traj.columns and _finite(main.get("t_room_c"))
    n = 3 if shaping else 2
    fig = Figure(figsize=(11, 2.9 * n + 0.9), layout="constrained")
    axes = fig.subplots(n, 1, sharex=True, height_ratios=[1.4] + [1.0] * (n - 1))
    t = pd.DatetimeIndex(main["time"]).to_pydatetime()

    # 1: tank outlet against the coil limit, the tank average
    ax = axes[0]
    for g in others:
        tg = pd.DatetimeIndex(g["time"]).to_pydatetime()
        ax.plot(tg, g["t_lim_c"], color=C_LIM, lw=0.6, alpha=0.35)
        ax.plot(tg, g["t_out_c"], color=C_OUT, lw=0.6, alpha=0.35)
    if others:
        ax.plot([], [], color="0.5", lw=0.6, alpha=0.6, label=f"other forecast scenarios ({len(others)})")
    bo = result.stats.get("plan", {}).get("backoffs") or {}
    lim_label = "coil limit less the plate HX approach"
    if bo.get("limit_k"):
        lim_label += f" and the robust margin {bo['limit_k']:.2f} K"
    out_label = "tank outlet" + (f" + robust margin {bo['outlet_k']:.2f} K" if bo.get("outlet_k") else "")
    # the outlet wide underneath, the limit on top: where the two coincide (an active check) both stay visible
    ax.plot(t, main["t_out_c"], color=C_OUT, lw=3.0, alpha=0.8, label=f"{out_label} [°C]")
    ax.plot(t, main["t_lim_c"], color=C_LIM, lw=1.2, label=f"{lim_label} [°C]")
    if _finite(main.get("t_avg_c")):
        ax.plot(t, main["t_avg_c"], color=C_AVG, lw=1.0, ls="--", label="tank average [°C]")
    excess = (traj["t_out_c"] - traj["t_lim_c"]).to_numpy(float)
    over = excess > SHOWN_TOL_K
    if over.any():
        for g in [main] + others:
            gt = pd.DatetimeIndex(g["time"]).to_pydatetime()
            ax.fill_between(gt, g["t_lim_c"], g["t_out_c"], where=(g["t_out_c"] - g["t_lim_c"] > SHOWN_TOL_K).to_numpy(),
                            color=C_BAD, alpha=0.25, lw=0, interpolate=True)
        # and a strip in the axes' top margin, visible however small the excess
        ax.margins(y=0.09)
        ax.fill_between(t, 0.97, 1.0, where=(main["t_out_c"] - main["t_lim_c"] > SHOWN_TOL_K).to_numpy(), step="post",
                        transform=ax.get_xaxis_transform(), color=C_BAD, alpha=0.6, lw=0)
        ax.fill_between([], [], [], color=C_BAD, alpha=0.4, lw=0,
                        label=f"outlet above the limit ({int(over.sum())} steps, up to {excess.max():.2f} K)")
    if "coil_in_envelope" in main and not main["coil_in_envelope"].to_numpy(bool).all():
        # a strip in the axes' bottom margin, below every curve
        ax.margins(y=0.09)
        ax.fill_between(t, 0.0, 0.03, where=~main["coil_in_envelope"].to_numpy(bool), step="post",
                        transform=ax.get_xaxis_transform(), color="0.35", alpha=0.5, lw=0,
                        label="coil inputs outside the limit's fitted envelope")
    row = _binding_row(result)
    if row is not None:
        tb = pd.Timestamp(row["time"]).to_pydatetime()
        word = "binding" if result.status == "optimal" else "worst"
        ax.axvline(tb, color="0.3", lw=0.8, ls=":")
        ax.plot([tb], [float(row["t_out_c"])], "o", ms=7, mfc="none", mec="k", mew=1.5,
                label=f"{word} step {_hhmm(row['time'])}")
    if result.binding == "end" and math.isfinite(result.t_out_end_c):
        ax.plot([t[-1]], [result.t_out_end_c], "D", ms=6, color=C_OUT, mec="k",
                label=f"end-of-day outlet {result.t_out_end_c:.2f} °C (limit {T_END_MAX_C:g} °C)")
    ax.set_ylabel("temperature [°C]")

    # 2: duty
    ax = axes[1]
    for g in others:
        ax.plot(pd.DatetimeIndex(g["time"]).to_pydatetime(), g["q_tes_kw"], color=C_TES, lw=0.6, alpha=0.35)
    lf = bo.get("load_factor", 1.0)
    q_label = "tank discharge, whole building" + (f" × robust factor {lf:.2f}" if lf != 1.0 else "")
    ax.plot(t, main["q_tes_kw"], color=C_TES, lw=1.4, label=f"{q_label} [kW]")
    if _finite(main.get("q_coil_kw")):
        ax.plot(t, main["q_coil_kw"], color=C_COIL, lw=1.2, label="reference coil duty [kW]")
    ax.axhline(0.0, color="0.5", lw=0.6)
    ax.set_ylabel("duty [kW]")

    # 3: room temperature in its comfort band (shaping)
    if shaping:
        ax = axes[2]
        ax.fill_between(t, main["t_room_lo_c"], main["t_room_hi_c"], color=C_ROOM, alpha=0.15, lw=0,
                        label="comfort band")
        if _finite(main.get("t_room_fixed_c")):
            ax.plot(t, main["t_room_fixed_c"], color="0.4", lw=1.0, ls=":", label="fixed schedule's room [°C]")
        if _finite(main.get("t_set_c")):
            ax.plot(t, main["t_set_c"], color="0.4", lw=0.8, ls="--", label="setpoint [°C]")
        ax.plot(t, main["t_room_c"], color=C_ROOM, lw=1.5, label="planned room [°C]")
        ax.set_ylabel("room temperature [°C]")

    for ax in axes:
        ax.grid(alpha=0.3)
        _legend(ax)
    span_h = (t[-1] - t[0]).total_seconds() / 3600.0 if len(t) > 1 else 0.0
    loc = HourLocator(interval=max(1, int(math.ceil(span_h / 12.0))), tz=tz) if span_h >= 2 else AutoDateLocator(tz=tz)
    axes[-1].xaxis.set_major_locator(loc)
    axes[-1].xaxis.set_major_formatter(DateFormatter("%H:%M", tz=tz))
    if len(t) > 1:  # to the end of the last step: its check (the end-of-interval state) is drawn whole
        step = _step_of(main)
        axes[-1].set_xlim(t[0], (pd.Timestamp(t[-1]) + step).to_pydatetime())
    axes[-1].set_xlabel(f"local time ({_tz_label(tz)}), {plan_date(result):%Y-%m-%d}")
    envelope = envelope_text(result, short=True)
    if envelope:
        title += "\n" + envelope
    fig.suptitle(_wrapped(title), color=colour, fontsize=11)
    return fig

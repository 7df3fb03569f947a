"""Tomorrow's charge from tomorrow's forecast: ``tescharge.plan(date, ...)``.

The pipeline: the day's forecast inputs (:func:`~tescharge.planning.forecast.forecast_day_frame`,
perfect by default, a seeded day-ahead error model as an option), the submodels calibrated on
the emulator's data under conventional operation (:func:`~tescharge.planning.calibration.calibrated_submodels`,
cached on disk and rebuilt when their inputs change), the day's profiles, then the solve.
"""
from __future__ import annotations

import json
import logging
import math
from pathlib import Path

import pandas as pd

from ..errors import InputError
from ..formulation import MODES, day_profiles
from ..reporting import json_ready
from ..solvers import METHODS, Result, solve
from .config import ConfigError, PlanConfig, load_config

log = logging.getLogger("tescharge.planning")

TRAJECTORY_COLUMNS = ("time", "q_tes_kw", "t_avg_c", "t_out_c", "t_lim_c", "t_room_c", "q_coil_kw")
"""The columns ``trajectory.csv`` starts with (the rest of the Result's trajectory follows)."""
PLAN_FIELDS = ("t0_c", "status", "mode", "method", "iterations", "build_s", "solve_s", "binding_step",
               "binding_time", "shortfall_k", "fallback_t0_c", "message")


def day_frame(date, weather: str, cfg: PlanConfig, *, forecast=None, plate=None) -> pd.DataFrame:
    """The day's forecast inputs: from a forecast file when one is given
    (:func:`~tescharge.planning.forecast.forecast_day_from_file`, taken as it is: ``forecast.error`` does not
    apply), else from the weather source (:func:`~tescharge.planning.forecast.forecast_day_frame` with the
    configured error); the schedule is the nameplate's (``plate``) or the virtual building's."""
    from .forecast import forecast_day_frame, forecast_day_from_file

    if forecast is not None:
        return forecast_day_from_file(forecast, date, plate)
    return forecast_day_frame(date, weather, error=cfg["forecast.error"], seed=cfg["forecast.seed"], plate=plate)


ROOM_HISTORY_DAYS = 3
"""Days before a planned day that the RC model is run over to find the room's state at its midnight [-]: enough
for a weekend's float to carry into the Monday."""


def day_start(models, date, weather: str, cfg: PlanConfig, *, forecast=None) -> tuple[float, bool]:
    """How the day starts: the room temperature the RC model starts it from [°C], and whether the day before had
    no operation (a weekend, a holiday: the optimal start of a morning after a break).

    The room's temperature is the end of the :data:`ROOM_HISTORY_DAYS` days before, simulated from their forecasts
    in one run (started at the first one's mean outdoor temperature), so that a building that floated over a
    weekend starts its Monday warm. With fewer days before it in the weather file (or forecast file) the run
    starts at the first one there is; with none, the day's own mean outdoor temperature and False."""
    day = pd.Timestamp(date).normalize()
    plate = getattr(models, "nameplate", None)
    frames = []
    for back in range(1, ROOM_HISTORY_DAYS + 1):
        try:
            frames.append(day_frame((day - pd.Timedelta(days=back)).date(), weather, cfg, forecast=forecast,
                                    plate=plate))
        except ValueError:
            break
    if not frames:
        return float(day_frame(day.date(), weather, cfg, forecast=forecast, plate=plate)["t_oa_c"].mean()), False
    history = pd.concat(frames[::-1])
    sim = models.zone_load.predict(history, t_room0=float(frames[-1]["t_oa_c"].mean()))
    return float(sim["t_room_c"].iloc[-1]), not bool((frames[0]["fan_on"].to_numpy(float) > 0.5).any())


def resolve_models(models, weather: str):
    """``models`` as Submodels: a models folder's path (:func:`~tescharge.planning.own_building.load_models`),
    Submodels as they are, or None for the virtual building's calibration on ``weather`` (cached)."""
    if models is None:
        from .calibration import calibrated_submodels

        return calibrated_submodels(weather)
    if isinstance(models, (str, Path)):
        from .own_building import load_models

        return load_models(models)
    return models


SCENARIO_SEED_BASE = 1_000_000
"""Scenario k of a plan with forecast seed s draws its extra error with seed ``SCENARIO_SEED_BASE + 1000 s + k``:
a stream apart from every forecast's own."""


def forecast_profiles(models, frame, t_room0_c: float, *, after_break: bool = False):
    """The :class:`~tescharge.formulation.DayProfiles` of a forecast day (its ``fan_on`` is the occupancy
    schedule): with the models' optimal start (:class:`~tescharge.surrogates.optimal_start.OptimalStartModel`),
    the zone load runs with the fans from their predicted start, so the rooms are at the setpoint when
    occupancy begins, as the plant's are."""
    start = getattr(models, "optimal_start", None)
    if start is not None:
        frame = start.schedule(frame, models.zone_load, t_room0_c, after_break=after_break)
    return day_profiles(models, frame, t_room0_c=t_room0_c)


def _profiles_of(models, frame, t_room0_c: float, cfg: PlanConfig, *, after_break: bool = False):
    prof = forecast_profiles(models, frame, t_room0_c, after_break=after_break)
    step_s = 60.0 * cfg.step_min
    if step_s != prof.step_s:
        try:
            prof = prof.coarsen(step_s)
        except ValueError as exc:
            raise ConfigError(f"horizon.step_min={cfg.step_min}: {exc}") from None
    return prof


def plan_profiles(date, weather: str = "seoul-tmyx", config: PlanConfig | None = None, models=None, *,
                  forecast=None):
    """The day's :class:`~tescharge.formulation.DayProfiles` at the configured step (and the models)."""
    cfg = config or load_config()
    if models is None:  # the day first (a date outside the weather is refused before a calibration)
        frame = day_frame(date, weather, cfg, forecast=forecast)
        models = resolve_models(models, weather)
    else:
        models = resolve_models(models, weather)
        frame = day_frame(date, weather, cfg, forecast=forecast, plate=getattr(models, "nameplate", None))
    t_room0, after_break = day_start(models, date, weather, cfg, forecast=forecast)
    return _profiles_of(models, frame, t_room0, cfg, after_break=after_break), models


def scenario_profiles(date, weather: str, cfg: PlanConfig, models, n: int, *, forecast=None) -> list:
    """``n`` further forecasts of the day for the robust mode's scenario form: the plan's own forecast with one
    more draw of the realistic day-ahead error each (:func:`~tescharge.planning.forecast.perturbed_frame`,
    seeds :data:`SCENARIO_SEED_BASE` plus ``1000 forecast.seed + k`` for k from 1 to n), so the scenarios
    spread around what the plan believes, not around the weather (the plan's own forecast is scenario 0)."""
    from .forecast import perturbed_frame

    frame = day_frame(date, weather, cfg, forecast=forecast, plate=getattr(models, "nameplate", None))
    t_room0, after_break = day_start(models, date, weather, cfg, forecast=forecast)
    base = SCENARIO_SEED_BASE + 1000 * int(cfg["forecast.seed"])
    return [_profiles_of(models, perturbed_frame(frame, base + k), t_room0, cfg, after_break=after_break)
            for k in range(1, n + 1)]


def plan(date, mode: str = "fixed", method: str = "ipopt", weather: str = "seoul-tmyx", overrides=None, *,
         config=None, models=None, forecast=None) -> Result:
    """Plan one day: the warmest charge [°C] tonight so that tomorrow the tank's outlet meets the coil limit.

    Parameters
    ----------
    date : date-like
        The day to serve (the charge is for the night before it).
    mode : {"fixed", "shaping", "robust"}
        ``robust`` applies the calibration's back-offs times ``robust.margin_scale``
        (:meth:`PlanConfig.robust_backoffs`); with ``robust.scenarios = S > 1`` the plan's own
        forecast and ``S - 1`` seeded realistic forecasts share one charge (:func:`scenario_profiles`).
    method : one of :data:`tescharge.solvers.METHODS`
    weather : str
        A :func:`tescharge.weather.load_weather` source; the submodels are calibrated on the
        emulator's July-September under that weather.
    overrides : mapping or sequence of "key=value", optional
        Configuration keys (:mod:`tescharge.planning.config`), e.g. ``{"comfort.upper_k": 1.0}``.
    config : path, optional
        A TOML file of configuration keys.
    models : Submodels or path, optional
        Use these instead of the virtual building's cached calibration: Submodels, or the models folder
        of ``tescharge calibrate`` (:func:`~tescharge.planning.own_building.calibrate`), whose nameplate
        gives the schedule and site.
    forecast : path or DataFrame, optional
        A day-ahead forecast file (:data:`~tescharge.planning.forecast.FORECAST_FILE_COLUMNS`) to plan
        from instead of the weather source; it must cover the day (and the day before, for the room's
        starting temperature, or the day's mean outdoor temperature is used).

    Returns
    -------
    Result
        With ``stats["plan"]``: the date, weather and the configuration used (robust mode: and the
        applied ``backoffs``).
    """
    if mode not in MODES:
        raise InputError(f"plan: mode must be one of {MODES}, got {mode!r}")
    if method not in METHODS:
        raise InputError(f"plan: method must be one of {METHODS}, got {method!r}")
    cfg = load_config(config, overrides)
    prof, models = plan_profiles(date, weather, cfg, models, forecast=forecast)
    return plan_day(models, date, cfg, mode=mode, method=method, weather=weather, forecast=forecast, profiles=prof)


def plan_day(models, date, cfg: PlanConfig, *, mode: str = "fixed", method: str = "ipopt",
             weather: str = "seoul-tmyx", forecast=None, profiles=None, warm_start=None) -> Result:
    """The one pipeline every plan goes through (:func:`plan`, the season, the closed loop): models, date,
    configuration (and a warm start) -> verified :class:`~tescharge.solvers.Result`.

    Parameters
    ----------
    models : Submodels
    date : date-like
    cfg : PlanConfig
        The configuration (:func:`~tescharge.planning.config.load_config`): settings, forecast, robust
        back-offs and scenarios, fallback.
    mode, method, weather, forecast
        As :func:`plan`.
    profiles : DayProfiles, optional
        The day's profiles when the caller has them already (:func:`plan_profiles`); built otherwise.
    warm_start : Result, optional
        A previous optimal Result of the same mode (:func:`tescharge.solvers.solve`).
    """
    prof = profiles if profiles is not None else plan_profiles(date, weather, cfg, models, forecast=forecast)[0]
    if mode == "robust" and cfg["robust.scenarios"] > 1:
        prof = [prof] + scenario_profiles(date, weather, cfg, models, cfg["robust.scenarios"] - 1,
                                          forecast=forecast)
    fallback = None if cfg["solver.fallback"] == "none" else cfg["solver.fallback"]
    backoffs = cfg.robust_backoffs(models) if mode == "robust" else None
    res = solve(prof, mode=mode, method=method, settings=cfg.settings(), backoffs=backoffs, fallback=fallback,
                warm_start=warm_start)
    if res.status == "infeasible":
        infeasible_charge(res, prof, cfg, backoffs)
    source = str(weather) if forecast is None else f"forecast {getattr(forecast, 'attrs', {}).get('file', forecast)}"
    res.stats["plan"] = {"date": str(pd.Timestamp(date).date()), "weather": source, "config": dict(cfg.values)}
    if getattr(models, "nameplate", None) is not None:
        res.stats["plan"]["building"] = models.nameplate.name
    if backoffs is not None:
        res.stats["plan"]["backoffs"] = backoffs.as_dict()
    log.info("plan %s: %s", res.stats["plan"]["date"], res.summary())
    return res


def infeasible_charge(res: Result, profiles, cfg: PlanConfig, backoffs=None) -> Result:
    """Give an infeasible ``res`` the charge to apply instead (``fallback_t0_c``, said in its message), with the
    profiles and back-offs it was solved with (robust only: its back-offs and scenarios), as
    ``infeasible.charge`` asks: ``reference``, the reference charge ``infeasible.reference_c``;
    ``keep_reference``, the warmest charge up to ``infeasible.max_warming_k`` warmer that keeps every check the
    reference charge keeps, in the plan's own view (:func:`~tescharge.formulation.fixed.fallback_t0`; shaping: on
    the fixed setpoint schedule); ``coldest``, the coldest charge the problem allows
    (:data:`~tescharge.formulation.problem.T0_MIN_C`): the smallest shortfall, bought with heat-pump energy;
    ``none``, nothing."""
    from ..formulation.fixed import T0_MIN_C, fallback_t0

    policy, ref = cfg["infeasible.charge"], float(cfg["infeasible.reference_c"])
    if policy == "none":
        return res
    if policy == "reference":
        res.fallback_t0_c, why = ref, "the reference charge"
    elif policy == "coldest":
        res.fallback_t0_c, why = float(T0_MIN_C), "the coldest charge allowed"
    else:
        res.fallback_t0_c = fallback_t0(profiles, ref, cfg.settings(), backoffs,
                                        max_warming_k=float(cfg["infeasible.max_warming_k"]))
        why = (f"the warmest, at most {cfg['infeasible.max_warming_k']:g} K warmer, that keeps every check the "
               f"reference {ref:g} °C keeps")
    res.stats["fallback_charge"] = why
    res.message += f"; charge at {res.fallback_t0_c:.2f} °C instead ({why})"
    return res


def write_plan(result: Result, out_dir) -> tuple[Path, ...]:
    """``out_dir/plan.json`` (:data:`PLAN_FIELDS`, plus the binding limit, the end outlet, the solver and the
    configuration), ``out_dir/trajectory.csv`` (:data:`TRAJECTORY_COLUMNS` first), ``out_dir/setpoint.csv`` (the
    charging window and the setpoint for the BAS, :func:`~tescharge.planning.plan_output.write_setpoint_csv`) and
    ``out_dir/plan.png`` (:func:`~tescharge.planning.plan_output.plan_figure`). Returns the paths, in that order."""
    from .plan_output import plan_figure, write_setpoint_csv

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    record = {f: getattr(result, f) for f in PLAN_FIELDS}
    record.update(binding=result.binding, t_out_end_c=result.t_out_end_c, solver=result.solver,
                  solver_version=result.solver_version, **result.stats.get("plan", {}))
    plan_path = out / "plan.json"
    tmp = plan_path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(json_ready(record), indent=2, allow_nan=False) + "\n", encoding="utf-8")
    tmp.replace(plan_path)
    traj = result.trajectory
    traj_path = out / "trajectory.csv"
    if len(traj):
        cols = [c for c in TRAJECTORY_COLUMNS if c in traj.columns] + [c for c in traj.columns
                                                                       if c not in TRAJECTORY_COLUMNS]
        traj = traj[cols].copy()
        traj["time"] = pd.DatetimeIndex(traj["time"]).strftime("%Y-%m-%dT%H:%M:%S%z")
    else:
        traj = pd.DataFrame(columns=list(TRAJECTORY_COLUMNS))
    traj.to_csv(traj_path, index=False, float_format="%.6f")
    setpoint_path = write_setpoint_csv(result, out / "setpoint.csv")
    figure_path = plan_figure(result, out / "plan.png")
    return plan_path, traj_path, setpoint_path, figure_path


def summary_text(result: Result) -> str:
    """A few lines for a person: the charge, the limit that stops it there in words
    (:func:`~tescharge.planning.plan_output.binding_text`), the coil-envelope warning naming its steps, and how it
    was found."""
    from ..formulation.problem import T0_MIN_C
    from .plan_output import binding_text, envelope_text, shortfall_text

    p = result.stats.get("plan", {})
    head = f"{p.get('date', '?')} ({p.get('weather', '?')}), {result.mode} mode, {result.method}"
    if result.status == "optimal":
        body = f"charge tonight to {result.t0_c:.2f} °C; binding: {binding_text(result)}"
    elif result.status == "infeasible":
        body = f"INFEASIBLE: even a {T0_MIN_C:g} °C charge misses {shortfall_text(result)}; "
        if math.isfinite(result.fallback_t0_c):
            why = result.stats.get("fallback_charge")
            body += f"charge tonight to {result.fallback_t0_c:.2f} °C" + (f" ({why})" if why else "")
            body += " and expect the coil to fall short where the plan shows"
        else:
            body += f"charge to {T0_MIN_C:g} °C and expect the coil to fall short"
    else:
        body = f"FAILED: {result.message}"
    envelope = envelope_text(result)
    if envelope:
        body += f"\n  {envelope}"
    return (f"{head}\n  {body}\n  {result.iterations} iterations, build {result.build_s:.3f} s, "
            f"solve {result.solve_s * 1e3:.1f} ms")

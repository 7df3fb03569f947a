r"""Sensitivity of tonight's charge to what the plan assumes: one-at-a-time sweeps and Sobol indices.

The response is the warmest feasible charge ``T0*`` [°C] of a representative set of
operating days of July-August 2025 (:data:`DAYS`; forecast and submodels as a plan makes
them, :func:`tescharge.planning.plan.plan_profiles` with
:func:`~tescharge.planning.calibration.calibrated_submodels`), averaged over the days, in the
fixed and the shaping mode (Ipopt), and the **gain** over conventional charging
``T0* - T_conv`` [K] (:data:`~tescharge.emulator.config.CONVENTIONAL_CHARGE_C`, 6 °C).
An infeasible day counts as a 5 °C charge (the plan's answer to it) and is counted.

One-at-a-time sweeps (:data:`OAT_RANGES`)
-----------------------------------------
Every :class:`~tescharge.formulation.settings.Settings` field, the zone **setpoint** and the
**conventional setpoint** are moved alone between a low and a high value (the ranges and why
are in :data:`OAT_RANGES`), the others at their defaults. Per quantity: ``T0*`` at low, base and
high (the tornado figure), and at the base the NLP's parametric derivative
(:func:`tescharge.solvers.sensitivities`, the envelope theorem on Ipopt's multipliers) next to
the central finite-difference slope over :data:`FD_REL_STEP` of the range, with their relative
difference (:func:`relative_difference`).

* The setpoint is not a :class:`Settings` field: it enters the RC forecast itself. The sweep
  shifts the forecast frame's ``t_set_c`` on its operating (``fan_on``) steps by
  ``setpoint_shift_k`` before :func:`~tescharge.formulation.profiles.day_profiles` (the previous
  day, from which the midnight room temperature comes, keeps the 26 °C schedule), so both the
  loads and, in shaping mode, the comfort band move. It has no NLP parameter, hence no
  parametric derivative: only the finite-difference slope is reported.
* The conventional setpoint does not enter the problem: it moves the gain only, with slope
  exactly -1 (reported as the analytic derivative).

Global indices (:data:`SOBOL_RANGES`)
-------------------------------------
First-order and total Sobol indices (Saltelli's scheme, SALib's ``sobol`` sampler and
analyser, 95 % bootstrap intervals) of the mean over days of the fixed mode's ``T0*`` over
uniform ranges of the seven :class:`Settings` fields (the one-at-a-time ranges).
``N`` base samples give ``N (2D + 2)`` evaluations (D = 7). The fixed mode's response is
computed with the closed form (:func:`tescharge.formulation.fixed.closed_form_t0`, clipped into
[5, 13] °C, an infeasible day = 5 °C), which equals Ipopt's answer to about 1e-10 K on the
season (and is checked here on the first samples, :data:`SOBOL_IPOPT_CHECK`, with Ipopt); the
comfort fields do not enter the fixed mode, so their indices are zero up to sampling noise.

Execution
---------
The sweep points and Sobol samples are evaluated in chunks (a few hundred day evaluations each)
by the top-level :func:`evaluate_chunk`, which takes only numbers and dates and, in each process,
loads the calibrated submodels from the on-disk cache and builds the day profiles itself. The
chunks run in this process, or on a Dask scheduler (``scheduler="tcp://HOST:PORT"``) or a local
cluster of ``workers`` single-threaded processes; every evaluation is deterministic (no warm
start, no randomness), so the results are identical whichever runs them.
"""
from __future__ import annotations

import json
import logging
import time
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
import pandas as pd

from ..emulator.config import CONVENTIONAL_CHARGE_C
from ..formulation.problem import T0_MAX_C, T0_MIN_C
from ..formulation.settings import Settings
from ..reporting import json_ready, number
from .workers import Executor

log = logging.getLogger("tescharge.studies.sensitivity")

WEATHER = "seoul-tmyx"

DAYS = ("2025-07-02", "2025-07-03", "2025-07-11", "2025-07-17", "2025-07-24", "2025-08-21", "2025-08-26",
        "2025-08-28")
"""Representative operating days of July-August 2025: feasible at the defaults (fixed mode), spread over the
window, not at the 13 °C upper bound (where every derivative is zero); seven bind at the coil, 2025-07-02 at
the floor (the season study's days.csv on the emulated building)."""

QUICK_DAYS = ("2025-07-17", "2025-08-26")
"""The quick run's days (at a 15-min step, :meth:`DayProfiles.coarsen`)."""

QUICK_STEP_S = 900.0
"""The quick run's step [s]."""

MODES = ("fixed", "shaping")

T_CONV_C = float(CONVENTIONAL_CHARGE_C)
"""The conventional charge setpoint the gain is measured from [°C]."""

OAT_RANGES = {
    "ua_scale": (0.8, 1.2, "coil UA ±20 %: fouling and an uncertain fitted UA (the coil CV(RMSE) is about 10 %)"),
    "shr": (0.7, 0.9, "sensible heat ratio 0.8 ± 0.1: the latent share of a humid Seoul summer varies with the "
                      "weather and occupancy"),
    "volume_m3": (245.7, 300.3, "tank volume 273 m3 ± 10 %: the effective (mixed-out) volume differs from the "
                                "nominal one by dead zones and the thermocline"),
    "comfort_lower_k": (0.5, 2.0, "shaping band below the setpoint, 1 K from 0.5 K (tight) to 2 K (ASHRAE 55 "
                                  "allows about that in summer)"),
    "comfort_upper_k": (0.0, 1.0, "shaping band above the setpoint, 0.5 K from none to 1 K"),
    "load_scale": (0.85, 1.15, "load ±15 %: the zone-load model's cumulative daily load CV(RMSE) is about 17 %"),
    "oa_bias_k": (-1.7, 1.7, "outdoor-temperature forecast bias ±1.7 K: one standard deviation of the day-ahead "
                             "2-m temperature error (tescharge.planning.forecast.T_OA_ERROR_SD_K)"),
    "setpoint_shift_k": (-1.0, 1.0, "zone setpoint 26 °C ± 1 K during operation (t_set_c of the forecast frame, "
                                    "not a Settings field)"),
    "t_conv_c": (5.0, 7.0, "conventional charge setpoint 6 ± 1 °C: moves the gain only"),
}
"""One-at-a-time ranges: name -> (low, high, why). The base of each is its default (:class:`Settings`; setpoint
shift 0 K; conventional 6 °C)."""

BASE = {**Settings().as_dict(), "setpoint_shift_k": 0.0, "t_conv_c": T_CONV_C}
"""Base values of the swept quantities."""

SOBOL_RANGES = {n: OAT_RANGES[n][:2] for n in Settings.NAMES}
"""Uniform ranges of the Sobol analysis (the :class:`Settings` fields, the one-at-a-time ranges)."""

SOBOL_N, SOBOL_N_QUICK = 256, 16
"""Sobol base samples (``N (2D + 2)`` evaluations) of the full and the quick run."""

SOBOL_SEED = 20250701
"""Seed of the scrambled Sobol sequence and of the bootstrap (the analysis is reproducible)."""

SOBOL_IPOPT_CHECK = 32
"""How many of the first Sobol samples are also solved with Ipopt (fixed mode) to check the closed form."""

FD_REL_STEP = 1e-3
"""Central finite-difference half-step, as a share of the quantity's range [-]."""

ZERO_EFFECT_K = 1e-4
"""Derivatives whose effect over the whole range is below this [K] count as zero in :func:`relative_difference`
(the shaping mode's Ipopt tolerance leaves slopes of order 1e-8 K/unit where the true one is zero)."""

CHUNK_EVALUATIONS = 256
"""Day evaluations per task (closed form) [-]."""

CHUNK_POINTS_NLP = {"fixed": 16, "shaping": 2}
"""Sweep points per task by mode (each point solves every day)."""

STATUS_CODES = {"optimal": 0, "infeasible": 1, "failed": 2}


# ---------------------------------------------------------------------------------------------
# evaluation (runs in any process: takes and returns numbers only)
# ---------------------------------------------------------------------------------------------
@lru_cache(maxsize=4)
def _models(weather: str):
    from .season import planning_models

    return planning_models(weather)


@lru_cache(maxsize=256)
def day_profiles_at(date: str, step_s: float, setpoint_shift_k: float = 0.0, weather: str = WEATHER):
    """The day's profiles as a plan makes them (:func:`~tescharge.planning.plan.plan_profiles`, default
    configuration), at ``step_s`` and with the zone setpoint shifted by ``setpoint_shift_k`` [K] during operation.

    A zero shift is :func:`plan_profiles` itself; otherwise its steps with the forecast frame's ``t_set_c`` raised
    by the shift on the ``fan_on`` steps (the midnight room temperature, from the previous day's forecast, is the
    unshifted one)."""
    from ..planning.config import load_config
    from ..planning.forecast import forecast_day_frame
    from ..planning.plan import day_start, forecast_profiles, plan_profiles

    cfg = load_config()
    models = _models(weather)
    if setpoint_shift_k == 0.0:
        prof, _ = plan_profiles(date, weather, cfg, models)
    else:
        frame = forecast_day_frame(date, weather, error=cfg["forecast.error"], seed=cfg["forecast.seed"]).copy()
        on = frame["fan_on"].to_numpy(float) > 0.5
        t_set = frame["t_set_c"].to_numpy(float).copy()
        t_set[on] += float(setpoint_shift_k)
        frame["t_set_c"] = t_set
        t_room0, after_break = day_start(models, date, weather, cfg)
        prof = forecast_profiles(models, frame, t_room0, after_break=after_break)
        prof = prof.coarsen(60.0 * cfg.step_min)
    return prof.coarsen(float(step_s))


def _closed_form(prof, settings: Settings) -> float:
    from ..formulation.fixed import closed_form_t0

    t0 = float(closed_form_t0(prof, settings=settings)[0])
    return t0 if np.isfinite(t0) else -np.inf


def _solve_ipopt(prof, mode: str, settings: Settings):
    from ..solvers import solve

    res = solve(prof, mode=mode, method="ipopt", settings=settings)
    if res.status == "failed":
        retry = solve(prof, mode=mode, method="ipopt", settings=settings, x0="midpoint")
        if retry.status != "failed":
            retry.stats["retried"] = True
            return retry
    return res


def evaluate_chunk(kind: str, dates: tuple, step_s: float, rows, weather: str = WEATHER) -> dict:
    """Evaluate a chunk of points on every day (the task a Dask worker runs; numbers in, numbers out).

    Parameters
    ----------
    kind : {"closed-form", "fixed", "shaping"}
        ``"closed-form"``: the fixed mode's closed form; otherwise Ipopt in that mode.
    dates : tuple of str
    step_s : float
        Planning step [s].
    rows : array (M, 9)
        Per point: the seven :attr:`Settings.NAMES` values, the setpoint shift [K] and a derivative flag (1: also
        return ``dT0*/dθ`` from :func:`tescharge.solvers.sensitivities`; Ipopt kinds only).

    Returns
    -------
    dict
        ``t0_c`` (M, days) [°C] (closed form: unclipped, ``-inf`` when no charge meets the limits; Ipopt: the
        answer, NaN unless optimal), ``status`` (M, days) (:data:`STATUS_CODES`), ``deriv`` (M, days, 7)
        [K/unit] (NaN where not asked or not optimal).
    """
    rows = np.atleast_2d(np.asarray(rows, float))
    m, nd = rows.shape[0], len(dates)
    t0 = np.full((m, nd), np.nan)
    status = np.full((m, nd), STATUS_CODES["failed"], dtype=np.int8)
    deriv = np.full((m, nd, len(Settings.NAMES)), np.nan)
    for i, row in enumerate(rows):
        settings = Settings(**dict(zip(Settings.NAMES, (float(v) for v in row[:7]))))
        shift = float(row[7])
        for j, date in enumerate(dates):
            prof = day_profiles_at(str(date), float(step_s), shift, weather)
            if kind == "closed-form":
                t0[i, j] = _closed_form(prof, settings)
                status[i, j] = STATUS_CODES["optimal" if t0[i, j] >= T0_MIN_C else "infeasible"]
                continue
            from ..solvers import sensitivities

            res = _solve_ipopt(prof, kind, settings)
            status[i, j] = STATUS_CODES[res.status]
            if res.status == "optimal":
                t0[i, j] = res.t0_c
                if row[8] > 0.5:
                    d = sensitivities(res, prof, settings)
                    deriv[i, j] = [d[n] for n in Settings.NAMES]
    return {"t0_c": t0, "status": status, "deriv": deriv}


def evaluate(kind: str, rows, dates, step_s: float, executor: Executor, *, weather: str = WEATHER,
             chunk: int | None = None) -> dict:
    """Evaluate ``rows`` (see :func:`evaluate_chunk`) on ``dates`` in chunks through ``executor``; the chunks'
    outputs concatenated in row order."""
    rows = np.atleast_2d(np.asarray(rows, float))
    dates = tuple(str(d) for d in dates)
    if chunk is None:
        chunk = max(1, CHUNK_EVALUATIONS // len(dates)) if kind == "closed-form" else CHUNK_POINTS_NLP[kind]
    tasks = [(kind, dates, float(step_s), rows[i:i + chunk], weather) for i in range(0, len(rows), chunk)]
    parts = executor.map(evaluate_chunk, tasks, desc=f"{kind} ({len(rows)} points x {len(dates)} days)")
    return {k: np.concatenate([p[k] for p in parts]) for k in ("t0_c", "status", "deriv")}


# ---------------------------------------------------------------------------------------------
# the study
# ---------------------------------------------------------------------------------------------
def response_c(t0_c: np.ndarray, status: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per point (rows): the mean over days of the charge [°C], infeasible days at 5 °C (failed days make the mean
    NaN), and the counts of infeasible and failed days."""
    t = np.where(status == STATUS_CODES["infeasible"], T0_MIN_C, np.clip(t0_c, T0_MIN_C, T0_MAX_C))
    t = np.where(status == STATUS_CODES["failed"], np.nan, t)
    return t.mean(axis=1), (status == STATUS_CODES["infeasible"]).sum(axis=1), \
        (status == STATUS_CODES["failed"]).sum(axis=1)


def relative_difference(derivative: float, fd: float, span: float) -> float:
    """``|d - fd| / max(|d|, |fd|, ZERO_EFFECT_K / span)``: relative, with slopes whose effect over the range
    ``span`` is below :data:`ZERO_EFFECT_K` counted as zero (0 when both are)."""
    if not (np.isfinite(derivative) and np.isfinite(fd)):
        return float("nan")
    scale = max(abs(derivative), abs(fd), ZERO_EFFECT_K / span)
    return float(abs(derivative - fd) / scale)


@dataclass
class _Point:
    parameter: str
    label: str        # low, base, high, fd-, fd+
    value: float


def _row(values: dict, derivative: bool = False) -> list[float]:
    return [float(values[n]) for n in Settings.NAMES] + [float(values["setpoint_shift_k"]), float(derivative)]


def oat_points() -> tuple[list[_Point], np.ndarray]:
    """The one-at-a-time points (base first; then per quantity low, high, and the two finite-difference points)
    and their :func:`evaluate_chunk` rows. The conventional setpoint needs no solve."""
    pts, rows = [_Point("base", "base", 0.0)], [_row(BASE, derivative=True)]
    for name, (lo, hi, _why) in OAT_RANGES.items():
        if name == "t_conv_c":
            continue
        h = FD_REL_STEP * (hi - lo)
        for label, v in (("low", lo), ("high", hi), ("fd-", BASE[name] - h), ("fd+", BASE[name] + h)):
            pts.append(_Point(name, label, float(v)))
            rows.append(_row({**BASE, name: v}))
    return pts, np.asarray(rows)


def run(out_dir="results/sensitivity", *, quick: bool = False, scheduler: str | None = None,
        workers: int | None = None) -> dict:
    """One-at-a-time sweeps, derivatives against finite differences, and Sobol indices; write tables and figures.

    Parameters
    ----------
    out_dir : path
    quick : bool
        :data:`QUICK_DAYS` at :data:`QUICK_STEP_S` and :data:`SOBOL_N_QUICK` base samples (for the tests).
    scheduler : str, optional
        A Dask scheduler's address (``tcp://HOST:PORT``) to run the evaluations on.
    workers : int, optional
        Run them on a local Dask cluster of this many processes instead.

    Returns
    -------
    dict
        The content of ``summary.json``.
    """
    from ..planning.calibration import calibrated_submodels

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t_wall = time.perf_counter()
    dates = QUICK_DAYS if quick else DAYS
    step_s = QUICK_STEP_S if quick else 60.0 * _default_step_min()
    n_sobol = SOBOL_N_QUICK if quick else SOBOL_N
    calibrated_submodels(WEATHER)  # make sure the on-disk cache exists before any worker reads it
    log.info("sensitivity: %d days at %g s, Sobol N = %d", len(dates), step_s, n_sobol)
    timings = {}
    with Executor(1 if workers is None else int(workers), scheduler=scheduler, dask=workers is not None) as ex:
        pts, rows = oat_points()
        oat = {}
        for mode in MODES:
            t = time.perf_counter()
            oat[mode] = evaluate(mode, rows, dates, step_s, ex)
            timings[f"oat_{mode}_s"] = time.perf_counter() - t
            log.info("one-at-a-time, %s mode: %d points x %d days in %.1f s", mode, len(rows), len(dates),
                     timings[f"oat_{mode}_s"])
        problem, samples = sobol_problem(n_sobol)
        t = time.perf_counter()
        sob = evaluate("closed-form", _sobol_rows(samples), dates, step_s, ex)
        timings["sobol_s"] = time.perf_counter() - t
        k = min(SOBOL_IPOPT_CHECK, len(samples))
        t = time.perf_counter()
        chk = evaluate("fixed", _sobol_rows(samples[:k]), dates, step_s, ex)
        timings["sobol_ipopt_check_s"] = time.perf_counter() - t
        executor = ex.name
    oat_table, deriv_table, oat_days = _oat_tables(pts, oat, dates)
    sobol_table, sobol_info = _sobol_analysis(problem, samples, sob, chk, k)
    figures = [tornado_figure(oat_table, out / "tornado.png"), sobol_figure(sobol_table, out / "sobol.png")]
    oat_table.to_csv(out / "oat.csv", index=False, float_format="%.9g")
    oat_days.to_csv(out / "oat_days.csv", index=False, float_format="%.9g")
    deriv_table.to_csv(out / "derivatives.csv", index=False, float_format="%.9g")
    sobol_table.to_csv(out / "sobol.csv", index=False, float_format="%.6g")
    samp = pd.DataFrame(samples, columns=list(problem["names"]))
    samp["t0_mean_c"], samp["n_infeasible"], _ = response_c(sob["t0_c"], sob["status"])
    samp.to_csv(out / "sobol_samples.csv", index=False, float_format="%.9g")
    doc = {
        "quick": bool(quick), "days": list(dates), "step_s": step_s, "weather": WEATHER, "t_conv_c": T_CONV_C,
        "oat_ranges": {n: {"low": lo, "high": hi, "base": BASE[n], "why": why}
                       for n, (lo, hi, why) in OAT_RANGES.items()},
        "fd_rel_step": FD_REL_STEP, "zero_effect_k": ZERO_EFFECT_K,
        "base": {mode: _base_summary(oat_table, mode) for mode in MODES},
        "oat": oat_table.to_dict(orient="records"),
        "derivatives": deriv_table.to_dict(orient="records"),
        "derivative_agreement": {mode: _agreement(deriv_table, mode) for mode in MODES},
        "sobol": sobol_info,
        "timings_s": timings, "wall_s": time.perf_counter() - t_wall, "executor": executor,
        "files": ["oat.csv", "oat_days.csv", "derivatives.csv", "sobol.csv", "sobol_samples.csv", "summary.json",
                  "summary.md"] + [p.name for p in figures],
    }
    doc = json_ready(doc)
    (out / "summary.json").write_text(json.dumps(doc, indent=1, allow_nan=False))
    (out / "summary.md").write_text(_markdown(doc, oat_table, deriv_table, sobol_table))
    log.info("sensitivity written to %s in %.1f s (%s)", out, doc["wall_s"], executor)
    return doc


def _default_step_min() -> int:
    from ..planning.config import load_config

    return load_config().step_min


def sobol_problem(n: int, seed: int = SOBOL_SEED) -> tuple[dict, np.ndarray]:
    """SALib's problem over :data:`SOBOL_RANGES` and its Saltelli/Sobol samples (``n (2D + 2)`` rows)."""
    from SALib.sample import sobol as sobol_sample

    problem = {"num_vars": len(SOBOL_RANGES), "names": list(SOBOL_RANGES),
               "bounds": [list(b) for b in SOBOL_RANGES.values()]}
    return problem, sobol_sample.sample(problem, int(n), calc_second_order=True, seed=seed)


def _sobol_rows(samples: np.ndarray) -> np.ndarray:
    return np.column_stack([samples, np.zeros(len(samples)), np.zeros(len(samples))])


def _sobol_analysis(problem, samples, sob, chk, k):
    from SALib.analyze import sobol as sobol_analyze

    y, n_inf, n_fail = response_c(sob["t0_c"], sob["status"])
    if n_fail.any():
        raise RuntimeError("sensitivity: the closed form failed on a Sobol sample")
    res = sobol_analyze.analyze(problem, y, calc_second_order=True, seed=SOBOL_SEED, num_resamples=200)
    table = pd.DataFrame({"parameter": problem["names"], "low": [b[0] for b in problem["bounds"]],
                          "high": [b[1] for b in problem["bounds"]], "S1": res["S1"], "S1_conf": res["S1_conf"],
                          "ST": res["ST"], "ST_conf": res["ST_conf"]})
    cf = np.clip(np.where(sob["status"][:k] == STATUS_CODES["infeasible"], T0_MIN_C, sob["t0_c"][:k]),
                 T0_MIN_C, T0_MAX_C)
    ip = np.where(chk["status"] == STATUS_CODES["infeasible"], T0_MIN_C, chk["t0_c"])
    ok = chk["status"] != STATUS_CODES["failed"]
    s2 = np.asarray(res["S2"], float)
    info = {
        "n_base": int(len(samples) // (2 * problem["num_vars"] + 2)), "n_evaluations": int(sob["t0_c"].size),
        "n_samples": len(samples), "ranges": SOBOL_RANGES, "seed": SOBOL_SEED, "num_resamples": 200,
        "response": "mean over days of the fixed mode's T0* (closed form, clipped to [5, 13] °C; infeasible = 5 °C)",
        "response_mean_c": float(np.mean(y)), "response_sd_k": float(np.std(y, ddof=1)),
        "infeasible_day_evaluations": int(n_inf.sum()), "samples_with_an_infeasible_day": int((n_inf > 0).sum()),
        "indices": table.to_dict(orient="records"), "sum_S1": float(np.sum(res["S1"])),
        "S2": {f"{a}|{b}": float(s2[i, j]) for i, a in enumerate(problem["names"])
               for j, b in enumerate(problem["names"]) if j > i and np.isfinite(s2[i, j])},
        "ipopt_check": {"n_samples": int(k), "n_day_solves": int(ok.size), "n_failed": int((~ok).sum()),
                        "max_abs_diff_k": float(np.max(np.abs(cf[ok] - ip[ok]))) if ok.any() else None},
    }
    return table, info


def _oat_tables(pts, oat, dates):
    rows, day_rows = [], []
    base_idx = 0
    for mode in MODES:
        r = oat[mode]
        mean, n_inf, n_fail = response_c(r["t0_c"], r["status"])
        for i, p in enumerate(pts):
            rows.append({"parameter": p.parameter, "point": p.label, "value": p.value, "mode": mode,
                         "t0_mean_c": mean[i], "gain_k": mean[i] - T_CONV_C, "n_infeasible": int(n_inf[i]),
                         "n_failed": int(n_fail[i])})
            for j, d in enumerate(dates):
                day_rows.append({"parameter": p.parameter, "point": p.label, "value": p.value, "mode": mode,
                                 "date": d, "t0_c": r["t0_c"][i, j], "status": int(r["status"][i, j])})
        # conventional setpoint: no solve, the gain moves
        for label in ("low", "high", "fd-", "fd+"):
            lo, hi, _ = OAT_RANGES["t_conv_c"]
            h = FD_REL_STEP * (hi - lo)
            v = {"low": lo, "high": hi, "fd-": T_CONV_C - h, "fd+": T_CONV_C + h}[label]
            rows.append({"parameter": "t_conv_c", "point": label, "value": v, "mode": mode,
                         "t0_mean_c": mean[base_idx], "gain_k": mean[base_idx] - v,
                         "n_infeasible": int(n_inf[base_idx]), "n_failed": int(n_fail[base_idx])})
    table = pd.DataFrame(rows)
    deriv = []
    for mode in MODES:
        t = table[table["mode"] == mode]
        base_gain = float(t.loc[t["point"] == "base", "gain_k"].iloc[0])
        dv = oat[mode]["deriv"][base_idx]  # (days, 7)
        for name, (lo, hi, _why) in OAT_RANGES.items():
            s = t[t["parameter"] == name].set_index("point")
            h = FD_REL_STEP * (hi - lo)
            if name == "t_conv_c":
                fd = float(s.loc["fd+", "gain_k"] - s.loc["fd-", "gain_k"]) / (2 * h)
                d, quantity, src = -1.0, "gain_k", "analytic (-1: T_conv does not enter the problem)"
            else:
                fd = float(s.loc["fd+", "t0_mean_c"] - s.loc["fd-", "t0_mean_c"]) / (2 * h)
                quantity = "t0_mean_c"
                if name in Settings.NAMES:
                    d, src = float(np.mean(dv[:, Settings.NAMES.index(name)])), "NLP parametric (envelope theorem)"
                else:
                    d, src = float("nan"), "none (not an NLP parameter: enters the RC forecast)"
            deriv.append({"parameter": name, "mode": mode, "quantity": quantity, "base": BASE[name], "fd_step": h,
                          "derivative": d, "fd_slope": fd, "rel_diff": relative_difference(d, fd, hi - lo),
                          "derivative_source": src, "low": lo, "high": hi,
                          "t0_low_c": float(s.loc["low", "t0_mean_c"]), "t0_high_c": float(s.loc["high", "t0_mean_c"]),
                          "gain_low_k": float(s.loc["low", "gain_k"]), "gain_base_k": base_gain,
                          "gain_high_k": float(s.loc["high", "gain_k"])})
    return table, pd.DataFrame(deriv), pd.DataFrame(day_rows)


def _base_summary(table: pd.DataFrame, mode: str) -> dict:
    b = table[(table["mode"] == mode) & (table["point"] == "base")].iloc[0]
    return {"t0_mean_c": b["t0_mean_c"], "gain_k": b["gain_k"], "n_infeasible": b["n_infeasible"],
            "n_failed": b["n_failed"]}


def _agreement(deriv: pd.DataFrame, mode: str) -> dict:
    t = deriv[(deriv["mode"] == mode) & deriv["parameter"].isin(Settings.NAMES)]
    r = t["rel_diff"].to_numpy(float)
    return {"max_rel_diff": float(np.nanmax(r)) if np.isfinite(r).any() else None,
            "n_compared": int(np.isfinite(r).sum()), "n_settings": len(t)}


# ---------------------------------------------------------------------------------------------
# figures and the summary
# ---------------------------------------------------------------------------------------------
def tornado_figure(table: pd.DataFrame, path) -> Path:
    """Change of the gain ``T0* - T_conv`` [K] from the base at each quantity's low and high value, per mode,
    sorted by the fixed mode's span."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    names = list(OAT_RANGES)
    fig, axes = plt.subplots(1, len(MODES), figsize=(12, 5.2), sharey=True, constrained_layout=True)
    spans = {}
    data = {}
    for mode in MODES:
        t = table[table["mode"] == mode]
        base = float(t.loc[t["point"] == "base", "gain_k"].iloc[0])
        for n in names:
            s = t[t["parameter"] == n].set_index("point")["gain_k"]
            data[mode, n] = (float(s["low"]) - base, float(s["high"]) - base)
        spans.update({n: abs(data["fixed", n][1] - data["fixed", n][0]) for n in names} if mode == "fixed" else {})
    order = sorted(names, key=lambda n: np.nan_to_num(spans[n]))
    y = np.arange(len(order))
    for ax, mode in zip(axes, MODES):
        lo = np.array([data[mode, n][0] for n in order])
        hi = np.array([data[mode, n][1] for n in order])
        ax.barh(y, lo, color="tab:blue", label="low value")
        ax.barh(y, hi, color="tab:red", alpha=0.8, label="high value")
        ax.axvline(0, color="k", lw=0.8)
        ax.set_title(f"{mode} mode")
        ax.set_xlabel("change of T0* - T_conv from the base [K]")
        ax.grid(axis="x", alpha=0.3)
    axes[0].set_yticks(y, [f"{n} [{OAT_RANGES[n][0]:g}, {OAT_RANGES[n][1]:g}]" for n in order])
    axes[0].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    fig.suptitle("One-at-a-time sensitivity of the charge (mean over days)")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def sobol_figure(table: pd.DataFrame, path) -> Path:
    """First-order and total Sobol indices with their 95 % bootstrap intervals."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    x = np.arange(len(table))
    fig, ax = plt.subplots(figsize=(9, 4.5), constrained_layout=True)
    ax.bar(x - 0.2, table["S1"], 0.4, yerr=table["S1_conf"], capsize=3, label="first order S1")
    ax.bar(x + 0.2, table["ST"], 0.4, yerr=table["ST_conf"], capsize=3, label="total ST")
    ax.set_xticks(x, table["parameter"], rotation=20)
    ax.set_ylabel("Sobol index [-]")
    ax.set_title("Sobol indices of the mean fixed-mode T0* over days")
    ax.axhline(0, color="k", lw=0.8)
    ax.grid(axis="y", alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _markdown(doc: dict, oat: pd.DataFrame, deriv: pd.DataFrame, sobol: pd.DataFrame) -> str:
    lines = ["# Sensitivity of the warmest feasible charge T0*", "",
             f"Days ({len(doc['days'])}, step {doc['step_s']:g} s): {', '.join(doc['days'])}; weather "
             f"{doc['weather']}; response: mean over days of T0* [°C] (infeasible day = 5 °C), and the gain "
             f"T0* - T_conv [K] over conventional charging at {doc['t_conv_c']:g} °C. Executor: {doc['executor']}; "
             f"wall {doc['wall_s']:.1f} s.", ""]
    for mode in MODES:
        b = doc["base"][mode]
        lines.append(f"* base, {mode} mode: T0* = {b['t0_mean_c']:.4f} °C, gain {b['gain_k']:+.4f} K "
                     f"({b['n_infeasible']} infeasible, {b['n_failed']} failed days)")
    lines += ["", "## Ranges (one at a time; Sobol uses the Settings rows as uniform ranges)", "",
              "| quantity | low | base | high | why |", "|---|---|---|---|---|"]
    for n, r in doc["oat_ranges"].items():
        lines.append(f"| {n} | {r['low']:g} | {r['base']:g} | {r['high']:g} | {r['why']} |")
    lines += ["", "The setpoint shift moves the forecast frame's `t_set_c` on operating steps before `day_profiles` "
              "(loads, room temperature and the shaping band move); it has no NLP parameter, so only the "
              "finite-difference slope is given. The conventional setpoint moves the gain only (slope -1).", "",
              "## One at a time: T0* [°C] at low / base / high, derivative at the base against central differences", "",
              f"Half-step {doc['fd_rel_step']:g} x range; relative difference |d - fd| / max(|d|, |fd|, "
              f"{doc['zero_effect_k']:g} K / range).", "",
              "| quantity | mode | T0* low | T0* high | gain low | gain base | gain high | dT0*/dθ (NLP) | FD slope | "
              "rel. diff |", "|---|---|---|---|---|---|---|---|---|---|"]
    for _, r in deriv.iterrows():
        lines.append(f"| {r['parameter']} | {r['mode']} | {r['t0_low_c']:.4f} | {r['t0_high_c']:.4f} | "
                     f"{r['gain_low_k']:+.4f} | {r['gain_base_k']:+.4f} | {r['gain_high_k']:+.4f} | "
                     f"{number(r['derivative'], '.6g')} | {number(r['fd_slope'], '.6g')} | {number(r['rel_diff'], '.2e')} |")
    for mode in MODES:
        a = doc["derivative_agreement"][mode]
        lines.append(f"\n{mode} mode: largest relative difference over the {a['n_compared']} Settings fields "
                     f"{number(a['max_rel_diff'], '.2e')}.")
    n_inf = oat.groupby("mode")["n_infeasible"].sum().to_dict()
    n_fail = oat.groupby("mode")["n_failed"].sum().to_dict()
    lines.append(f"\nInfeasible day-evaluations in the sweeps: {n_inf}; failed: {n_fail}.")
    s = doc["sobol"]
    lines += ["", "## Sobol indices (mean fixed-mode T0* over days)", "",
              f"N = {s['n_base']} base samples, {s['n_samples']} samples x {len(doc['days'])} days = "
              f"{s['n_evaluations']} closed-form evaluations (seed {s['seed']}, {s['num_resamples']} bootstrap "
              f"resamples, 95 % intervals). Response mean {s['response_mean_c']:.4f} °C, sd {s['response_sd_k']:.4f} K; "
              f"{s['infeasible_day_evaluations']} infeasible day evaluations (counted as 5 °C) in "
              f"{s['samples_with_an_infeasible_day']} samples. Closed form against Ipopt on the first "
              f"{s['ipopt_check']['n_samples']} samples: max |diff| {number(s['ipopt_check']['max_abs_diff_k'], '.2e')} K "
              f"({s['ipopt_check']['n_failed']} Ipopt failures).", "",
              "| parameter | range | S1 | ± | ST | ± |", "|---|---|---|---|---|---|"]
    for _, r in sobol.sort_values("ST", ascending=False).iterrows():
        lines.append(f"| {r['parameter']} | [{r['low']:g}, {r['high']:g}] | {r['S1']:.3f} | {r['S1_conf']:.3f} | "
                     f"{r['ST']:.3f} | {r['ST_conf']:.3f} |")
    lines += [f"\nSum of S1: {s['sum_S1']:.3f}.", "", "Figures: tornado.png, sobol.png.", ""]
    return "\n".join(lines)

"""Solver speed: medians of repeated solves of :func:`tescharge.solvers.solve`, the issue's targets, the seasons
and solve time against N.

The speed study (:func:`speed_study`, :func:`run_speed`, ``experiments/solver_speed.py``): medians of repeated
solves (after one untimed warm-up) at N = 120 on five coil-bound days (:data:`SPEED_DAYS`), the ratios the issue
sets targets on (:data:`TARGETS`), the five days at N = 40 and 120 (:func:`horizon_study`), every mode's season
cold and warm, serial and on two forked workers (:func:`season_study`), the answers' agreement
(:func:`answer_spread`), and solve time against N with the fitted exponent of ``solve_s ~ N^b``
(:func:`scaling_study`).

The problems (:func:`load_models`, :func:`season_days`, :func:`profiles_for`), the timing (:func:`timed_solve`,
:func:`capped_solve`), the warm-started season (:func:`season_run`) and the N sweep are the solver benchmark's
too (:mod:`tescharge.studies.solver_benchmark`).

Times are ``time.perf_counter()`` around each ``solve`` call (``wall_s`` [s]: what a caller waits, verification
included); ``Result.solve_s`` [s] (the solver's own span) is recorded beside it. A method that raises is recorded
as status ``"error"`` with the exception's text; nothing here stops on one solver's failure.
"""
from __future__ import annotations

import json
import logging
import math
import platform
import time
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import InputError
from ..formulation.problem import MODES, problem_for
from ..formulation.profiles import Submodels, day_profiles
from ..planning.datasets import emulated_season
from ..reporting import json_ready, number
from ..solvers import solve
from ..surrogates.data import bas_view, operating_days, select_days

log = logging.getLogger("tescharge.studies.solver_speed")

SEASON_WINDOW = ("2025-07-01", "2025-08-31")
"""The paper's 62-day window (July-August 2025 of the emulated season); its operating days are the problems."""
SPEED_DAYS = ("2025-07-15", "2025-08-13", "2025-08-14", "2025-08-22", "2025-08-28")
"""Five coil-bound days of the emulated season (the fixed mode's coil check binds on each), spread over the window."""
SPEED_DAYS_QUICK = ("2025-08-13", "2025-08-22")
N_VALUES = (30, 60, 120, 240, 480, 960, 1440)
N_VALUES_QUICK = (30, 60, 120)
SCALING_DAY = "2025-08-13"

TARGETS = {
    "ratio_shaping_ipopt_vs_closed_form": ("<=", 20.0),
    "exponent_shaping_40_120": ("<=", 1.1),
    "season_fixed_wall_s_2_cores": ("<=", 1.5),
    "season_shaping_wall_s_2_cores": ("<=", 1.5),
    "season_robust_wall_s_2_cores": ("<=", 1.5),
    "season_warm_over_cold_max": ("<=", 1.0),
    "answers_max_abs_dt0_k": ("<=", 1e-6),
}
"""The issue's targets: (comparison, bound), every figure from one run on the same days. The ratio is of the
medians of ``Result.solve_s`` (over the days of the per-day medians); the exponent is of the shaping mode's
median solve time at N = 40 and 120 on the speed days; the seasons are the 43 operating days of July-August,
solved in date order by :func:`tescharge.solvers.pool.solve_days` with two workers (the wall time of the solves,
the slower of cold and warm starts); "warm over cold" is the largest ratio of warm to cold wall time of a serial
season over the modes; the answers compare every way a day was solved here (cold, warm, serial, two workers; the
closed form where it exists) with its serial cold Ipopt answer."""
TARGET_LABELS = {
    "ratio_shaping_ipopt_vs_closed_form": "shaping Ipopt median solve / closed-form median solve [x]",
    "exponent_shaping_40_120": "shaping solve time exponent, N = 40 -> 120 [-]",
    "season_fixed_wall_s_2_cores": "43-day fixed season, wall time of the solves on 2 cores [s]",
    "season_shaping_wall_s_2_cores": "43-day shaping season, wall time of the solves on 2 cores [s]",
    "season_robust_wall_s_2_cores": "43-day robust season, wall time of the solves on 2 cores [s]",
    "season_warm_over_cold_max": "warm-started season / cold season, wall time, worst mode [x]",
    "answers_max_abs_dt0_k": "answers: max |T0 - serial cold Ipopt T0| over days, modes and ways [K]",
}
SEASON_WORKERS = 2
"""Processes of the pooled seasons (the target's 2 cores)."""
HORIZON_N = (40, 120)
"""The horizons of the target's exponent."""


# ---------------------------------------------------------------------------------------------
# data
# ---------------------------------------------------------------------------------------------
def load_models() -> tuple[Submodels, str]:
    """The submodels the speed study and the benchmark solve with
    (:func:`~tescharge.studies.season.planning_models`) and where they came from. Returns ``(models, source)``."""
    from .season import planning_models

    return planning_models(), "tescharge.studies.season.planning_models()"


def season_days(frame: pd.DataFrame, first: str = SEASON_WINDOW[0], last: str = SEASON_WINDOW[1]) -> list[str]:
    """Operating days (ISO dates, in order) between ``first`` and ``last`` inclusive."""
    lo, hi = pd.Timestamp(first).date(), pd.Timestamp(last).date()
    return [d.isoformat() for d in operating_days(frame) if lo <= d <= hi]


def profiles_for(models: Submodels, frame: pd.DataFrame, days) -> dict:
    """``{day: DayProfiles}`` (N = 120 steps of 300 s)."""
    return {d: day_profiles(models, select_days(frame, d, d)) for d in days}


def previous_day(day: str, days: list[str]) -> str:
    """The operating day before ``day`` in ``days`` (the first day's own date when it is the first)."""
    i = days.index(day)
    return days[max(i - 1, 0)]


# ---------------------------------------------------------------------------------------------
# timing
# ---------------------------------------------------------------------------------------------
def solve_record(res, walls, solves, *, build_s, repeats, warmup, error=None) -> dict:
    """One timed solve as a record: ``status``, ``message``, ``t0_c`` [°C], ``iterations``, the medians ``wall_s``
    and ``solve_s`` of the timed calls [s], ``build_s`` [s], ``repeats``, ``warmup``, ``binding``, ``solver``,
    ``solver_version`` and the ``result`` itself; with ``res`` None, an error record carrying ``error`` as its
    message (NaN figures)."""
    if res is None:
        return {"status": "error", "message": error, "t0_c": math.nan, "iterations": math.nan,
                "wall_s": math.nan, "solve_s": math.nan, "build_s": math.nan, "repeats": 0, "warmup": warmup,
                "binding": None, "solver": "", "solver_version": "", "result": None}
    return {"status": res.status, "message": res.message, "t0_c": float(res.t0_c), "iterations": int(res.iterations),
            "wall_s": float(np.median(walls)), "solve_s": float(np.median(solves)), "build_s": float(build_s),
            "repeats": int(repeats), "warmup": warmup, "binding": res.binding, "solver": res.solver,
            "solver_version": res.solver_version, "result": res}


def timed_solve(profiles, problem=None, *, mode: str, method: str, repeats: int = 5, warmup: bool = True,
                single_shot_s: float | None = None, **kwargs) -> dict:
    """Median times of ``repeats`` calls of :func:`tescharge.solvers.solve` after one untimed warm-up.

    Parameters
    ----------
    profiles, problem, mode, method, **kwargs
        Passed to ``solve``.
    repeats : int
        Timed calls [-].
    warmup : bool
        One untimed call first (builds and caches the problem; its ``build_s`` is recorded).
    single_shot_s : float, optional
        When the warm-up alone takes longer than this [s], it is kept as the one timed sample
        (``repeats = 1``, ``warmup = False`` in the record): large N in shaping mode takes minutes.

    Returns
    -------
    dict
        ``status, message, t0_c`` [°C], ``iterations, wall_s`` (median perf_counter span of the
        call) [s], ``solve_s`` (median ``Result.solve_s``) [s], ``build_s`` [s], ``repeats``,
        ``warmup``, ``binding, solver, solver_version`` and ``result`` (the last Result). A call
        that raises gives status ``"error"`` and the exception as message.
    """
    def once():
        t = time.perf_counter()
        try:
            r = solve(profiles, problem, mode=mode, method=method, **kwargs)
        except Exception as exc:  # noqa: BLE001 - recorded as this method's failure, never fatal
            return None, time.perf_counter() - t, f"{type(exc).__name__}: {exc}"
        return r, time.perf_counter() - t, None

    build_s = 0.0
    if warmup:
        r, w, err = once()
        if err:
            return solve_record(None, [], [], build_s=math.nan, repeats=0, warmup=True, error=err)
        build_s = r.build_s
        if single_shot_s is not None and w > single_shot_s:
            return solve_record(r, [w], [r.solve_s], build_s=build_s, repeats=1, warmup=False)
    walls, solves, res = [], [], None
    for _ in range(max(int(repeats), 1)):
        r, w, err = once()
        if err:
            return solve_record(None, [], [], build_s=math.nan, repeats=0, warmup=warmup, error=err)
        walls.append(w)
        solves.append(r.solve_s)
        res = r
        build_s = build_s or r.build_s
    return solve_record(res, walls, solves, build_s=build_s, repeats=len(walls), warmup=warmup)


def _capped_main(spec_path: str) -> None:  # pragma: no cover - runs in a child process
    """Child process of :func:`capped_solve`: read the spec, solve, write the record as JSON."""
    spec = json.loads(Path(spec_path).read_text())
    out = Path(spec["out"])
    try:
        models, _ = load_models()
        prof = day_profiles(models, select_days(bas_view(emulated_season()), spec["day"], spec["day"]))
        if spec.get("n_steps"):
            prof = prof.resample(spec["n_steps"])
        Path(spec["started"]).write_text("started")
        t = time.perf_counter()
        res = solve(prof, mode=spec["mode"], method=spec["method"], **spec.get("kwargs", {}))
        rec = solve_record(res, [time.perf_counter() - t], [res.solve_s], build_s=res.build_s, repeats=1, warmup=False)
    except Exception as exc:  # noqa: BLE001
        rec = solve_record(None, [], [], build_s=math.nan, repeats=0, warmup=False, error=f"{type(exc).__name__}: {exc}")
    rec.pop("result")
    out.write_text(json.dumps(json_ready(rec)))


def capped_solve(day: str, *, mode: str, method: str, cap_s: float, n_steps: int | None = None,
                 start_timeout_s: float = 600.0, **kwargs) -> dict:
    """One solve of ``day`` in a child process (a fresh interpreter), stopped after ``cap_s`` seconds of solving.

    The child loads the same submodels (:func:`load_models`) and the day's profiles before the
    clock starts; ``kwargs`` (JSON values) go to ``solve``. Returns a :func:`timed_solve` record
    (one sample, no warm-up, ``result`` None); when the cap is hit, status ``"timeout"`` with
    ``wall_s = cap_s``; a child that dies gives status ``"error"``.
    """
    import subprocess
    import sys
    import tempfile

    def fail(msg, status="error", wall=math.nan):
        rec = solve_record(None, [], [], build_s=math.nan, repeats=0, warmup=False, error=msg)
        rec.update(status=status, wall_s=wall)
        return rec

    with tempfile.TemporaryDirectory(prefix="tescharge_capped_") as tmp:
        tmp = Path(tmp)
        spec = {"day": day, "mode": mode, "method": method, "n_steps": n_steps, "kwargs": kwargs,
                "out": str(tmp / "record.json"), "started": str(tmp / "started")}
        (tmp / "spec.json").write_text(json.dumps(spec))
        code = f"from {__name__} import _capped_main; _capped_main({str(tmp / 'spec.json')!r})"
        with open(tmp / "stderr.txt", "w") as err:
            proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.DEVNULL, stderr=err)
            try:
                return _wait_capped(proc, tmp, cap_s, start_timeout_s, fail)
            finally:
                if proc.poll() is None:
                    proc.kill()
                    proc.wait(10)


def _wait_capped(proc, tmp: Path, cap_s: float, start_timeout_s: float, fail) -> dict:
    import subprocess

    t = time.perf_counter()
    while not (tmp / "started").exists():
        if proc.poll() is not None:
            break
        if time.perf_counter() - t > start_timeout_s:
            return fail(f"the child process did not start solving within {start_timeout_s:.0f} s")
        time.sleep(0.05)
    try:
        proc.wait(timeout=cap_s)
    except subprocess.TimeoutExpired:
        return fail(f"no answer within the {cap_s:.0f} s cap (child process stopped)", "timeout", float(cap_s))
    if not (tmp / "record.json").exists():
        tail = (tmp / "stderr.txt").read_text()[-300:]
        return fail(f"child process exited with code {proc.returncode} without an answer: {tail}")
    rec = json.loads((tmp / "record.json").read_text())
    rec = {k: (math.nan if v is None and k in ("t0_c", "wall_s", "solve_s", "build_s", "iterations") else v)
           for k, v in rec.items()}
    rec["result"] = None
    return rec


def timed_paper_style(profiles, *, repeats: int = 5) -> dict:
    """:func:`tescharge.solvers.numeric.paper_style_bisection` (the hybrid coil inverted per step at every trial,
    as the paper's workflow reads) timed like :func:`timed_solve`; status ``optimal`` / ``infeasible`` by its
    returned number (it returns no verified Result), ``error`` when it raises or is absent."""
    try:
        from ..solvers.numeric import paper_style_bisection

        paper_style_bisection(profiles)
        walls, out = [], None
        for _ in range(max(int(repeats), 1)):
            t = time.perf_counter()
            out = paper_style_bisection(profiles)
            walls.append(time.perf_counter() - t)
    except Exception as exc:  # noqa: BLE001
        return solve_record(None, [], [], build_s=math.nan, repeats=0, warmup=True, error=f"{type(exc).__name__}: {exc}")
    t0, trials = out
    rec = solve_record(None, [], [], build_s=0.0, repeats=len(walls), warmup=True)
    rec.update(status="optimal" if np.isfinite(t0) else "infeasible", message="paper-style bisection (hybrid coil)",
               t0_c=float(t0), iterations=int(trials), wall_s=float(np.median(walls)), solve_s=float(np.median(walls)),
               solver="paper-style bisection", solver_version="tescharge")
    return rec


def record_row(rec: dict, **keys) -> dict:
    """A table row: ``keys`` first, then the record without its ``result``."""
    return {**keys, **{k: v for k, v in rec.items() if k != "result"}}


# ---------------------------------------------------------------------------------------------
# the speed study (season_run, fit_exponent, scaling_study and scaling_figure are the benchmark's too)
# ---------------------------------------------------------------------------------------------
def season_run(profiles: dict, days: list[str], *, mode: str, warm: bool, method: str = "ipopt",
               warm_from: str = "previous", progress: bool = False) -> pd.DataFrame:
    """Solve ``days`` in order, each warm-started (``warm``) or cold.

    ``warm_from="previous"``: from the previous day's Result whatever its status;
    ``"last-optimal"``: from the latest optimal one (an infeasible day's point is a poor start).
    One untimed solve of the first day builds the problem first. Returns one row per day:
    ``day, mode, warm, warm_from, status, t0_c, iterations, solve_s, wall_s, message``.
    """
    if warm_from not in ("previous", "last-optimal"):
        raise InputError(f"season_run: warm_from must be 'previous' or 'last-optimal', got {warm_from!r}")
    from tqdm.auto import tqdm

    try:
        solve(profiles[days[0]], mode=mode, method=method)
    except Exception as exc:  # noqa: BLE001
        log.warning("season %s/%s: the build solve raised %s", mode, method, exc)
    rows, prev = [], None
    for d in tqdm(days, desc=f"season {mode} {'warm' if warm else 'cold'}", disable=None if progress else True, leave=False):
        t = time.perf_counter()
        try:
            res = solve(profiles[d], mode=mode, method=method, warm_start=prev if warm else None)
            err = None
        except Exception as exc:  # noqa: BLE001
            res, err = None, f"{type(exc).__name__}: {exc}"
        w = time.perf_counter() - t
        if res is None:
            rows.append({"day": d, "mode": mode, "warm": warm, "warm_from": warm_from if warm else "", "status": "error", "t0_c": math.nan,
                         "iterations": math.nan, "solve_s": math.nan, "wall_s": w, "message": err})
            continue
        rows.append({"day": d, "mode": mode, "warm": warm, "warm_from": warm_from if warm else "", "status": res.status,
                     "t0_c": res.t0_c, "iterations": res.iterations, "solve_s": res.solve_s, "wall_s": w,
                     "message": res.message})
        if warm_from == "previous" or res.status == "optimal":
            prev = res
    return pd.DataFrame(rows)


def fit_exponent(n, t) -> float:
    """Slope ``b`` of the least-squares line ``log t = a + b log n`` (finite, positive pairs only)."""
    n, t = np.asarray(n, float), np.asarray(t, float)
    ok = np.isfinite(n) & np.isfinite(t) & (n > 0) & (t > 0)
    if ok.sum() < 2:
        return math.nan
    return float(np.polyfit(np.log(n[ok]), np.log(t[ok]), 1)[0])


def scaling_study(profiles, n_values=N_VALUES, *, modes=("fixed", "shaping"), repeats: int = 5,
                  single_shot_s: float = 10.0, progress: bool = False) -> pd.DataFrame:
    """Ipopt solve time against N: the day resampled (:meth:`DayProfiles.resample`), a problem built per
    N (``build_s``, timed apart), then :func:`timed_solve`. One row per (mode, N)."""
    from tqdm.auto import tqdm

    rows = []
    for mode in modes:
        for n in tqdm(n_values, desc=f"N sweep {mode}", disable=None if progress else True, leave=False):
            q = profiles.resample(n)
            t = time.perf_counter()
            prob = problem_for(mode, q.n_steps, q.step_s, q.models, n_scenarios=1, solver="ipopt",
                               solver_options=None)
            build_wall = time.perf_counter() - t
            rec = timed_solve(q, prob, mode=mode, method="ipopt", repeats=repeats, single_shot_s=single_shot_s)
            rows.append(record_row(rec, mode=mode, n_steps=int(n), step_s=float(q.step_s), problem_build_s=float(prob.build_s),
                             problem_build_wall_s=build_wall))
            log.info("N = %d %s: build %.2f s, solve %.4f s (%s)", n, mode, prob.build_s, rec["solve_s"], rec["status"])
    return pd.DataFrame(rows)


SPEED_VARIANTS = (
    # (label, mode, method, warm, kind)
    ("closed form", "fixed", "closed-form", False, "cheap"),
    ("bisection", "fixed", "bisection", False, "cheap"),
    ("ipopt cold", "fixed", "ipopt", False, "cheap"),
    ("ipopt warm", "fixed", "ipopt", True, "cheap"),
    ("sqpmethod", "fixed", "sqpmethod", False, "cheap"),
    ("sca", "fixed", "sca", False, "cheap"),
    ("ipopt cold", "shaping", "ipopt", False, "cheap"),
    ("ipopt warm", "shaping", "ipopt", True, "cheap"),
    ("bisection", "shaping", "bisection", False, "slow"),
    ("sca", "shaping", "sca", False, "cheap"),
)
"""The speed study's variants; ``slow`` ones run fewer repeats. Shaping sqpmethod runs once, capped."""


def horizon_study(profiles: dict, days, *, n_values=HORIZON_N, modes=("fixed", "shaping"), repeats: int = 5,
                  progress: bool = False) -> pd.DataFrame:
    """Ipopt on each day resampled to each N (:meth:`DayProfiles.resample`), a problem built per N: one row per
    (mode, N, day) with :func:`timed_solve`'s record."""
    from tqdm.auto import tqdm

    rows = []
    for mode in modes:
        for n in tqdm(n_values, desc=f"horizons {mode}", disable=None if progress else True, leave=False):
            for day in days:
                q = profiles[day].resample(n)
                prob = problem_for(mode, q.n_steps, q.step_s, q.models)
                _compiled(prob)
                rec = timed_solve(q, prob, mode=mode, method="ipopt", repeats=repeats)
                rows.append(record_row(rec, mode=mode, n_steps=int(n), day=day))
    return pd.DataFrame(rows)


def horizon_exponent(horizons: pd.DataFrame, mode: str, n_values=HORIZON_N) -> float:
    """``log(t(N2) / t(N1)) / log(N2 / N1)`` of the median ``solve_s`` over the days at each N."""
    n1, n2 = n_values
    h = horizons[(horizons["mode"] == mode) & horizons["status"].isin(("optimal", "infeasible"))]
    t1 = h.loc[h["n_steps"] == n1, "solve_s"].median()
    t2 = h.loc[h["n_steps"] == n2, "solve_s"].median()
    if not (np.isfinite(t1) and np.isfinite(t2) and t1 > 0 and t2 > 0):
        return math.nan
    return float(np.log(t2 / t1) / np.log(n2 / n1))


def season_study(profiles: dict, days: list[str], *, modes=MODES, workers=(1, SEASON_WORKERS), repeats: int = 3,
                 progress: bool = False) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Every mode's season of ``days`` (date order), cold and warm-started, serial and on ``workers`` processes
    (:func:`tescharge.solvers.pool.solve_days`), ``repeats`` times, the variants of a mode interleaved. Returns
    ``(runs, days)``: one row per (mode, warm, workers) with the median wall time of the solves [s] (and every
    repeat's), the sum of ``solve_s`` [s], the iterations and the statuses of the last repeat; and one row per
    (mode, warm, workers, day) with its answer."""
    from tqdm.auto import tqdm

    from ..solvers.pool import solve_days

    runs, per_day = [], []
    variants = [(w, k) for w in (False, True) for k in workers]
    for mode in tqdm(modes, desc="seasons", disable=None if progress else True, leave=False):
        profs = [profiles[d] for d in days]
        solve(profs[0], mode=mode)  # built and compiled before the clock starts
        first = profs[0]
        _compiled(problem_for(mode, first.n_steps, first.step_s, first.models))
        walls = {v: [] for v in variants}
        last = {v: [] for v in variants}
        errors = {v: None for v in variants}
        # the repeats interleave the variants, so that a change in the machine's load falls on all of them
        for _ in range(max(int(repeats), 1)):
            for warm, k in variants:
                if errors[(warm, k)]:
                    continue
                t = time.perf_counter()
                try:
                    res = solve_days(profs, mode=mode, warm=warm, workers=k)
                except Exception as exc:  # noqa: BLE001 - recorded, never fatal
                    errors[(warm, k)] = f"{type(exc).__name__}: {exc}"
                    continue
                walls[(warm, k)].append(time.perf_counter() - t)
                last[(warm, k)] = res
        for warm, k in variants:
            res, w = last[(warm, k)], walls[(warm, k)]
            runs.append({"mode": mode, "warm": warm, "workers": k, "days": len(days),
                         "wall_s": float(np.median(w)) if w else math.nan,
                         "wall_s_repeats": ",".join(f"{x:.3f}" for x in w),
                         "solve_s_sum": float(sum(r.solve_s for r in res)) if res else math.nan,
                         "iterations": int(sum(r.iterations for r in res)) if res else 0,
                         "optimal": int(sum(r.status == "optimal" for r in res)),
                         "infeasible": int(sum(r.status == "infeasible" for r in res)),
                         "failed": int(sum(r.status == "failed" for r in res)), "error": errors[(warm, k)] or ""})
            for d, r in zip(days, res):
                per_day.append({"mode": mode, "warm": warm, "workers": k, "day": d, "status": r.status,
                                "t0_c": float(r.t0_c), "iterations": int(r.iterations), "solve_s": float(r.solve_s),
                                "jit": bool(r.stats.get("jit", False))})
            log.info("season %s %s, %d worker(s): %s s", mode, "warm" if warm else "cold", k, runs[-1]["wall_s_repeats"])
    return pd.DataFrame(runs), pd.DataFrame(per_day)


def answer_spread(per_day: pd.DataFrame, closed_form: pd.DataFrame | None = None) -> dict:
    """The largest ``|T0 - T0 of the serial cold Ipopt solve|`` [K] over the days of each mode and way of solving
    (and of the closed form where given: ``day, mode, t0_c, status``), and the days whose status differs."""
    ref = per_day[(~per_day["warm"]) & (per_day["workers"] == 1)].set_index(["mode", "day"])
    out, worst, status = {}, 0.0, []
    others = [per_day]
    if closed_form is not None and len(closed_form):
        others.append(closed_form.assign(warm=False, workers=0))
    for df in others:
        for (mode, warm, k), g in df.groupby(["mode", "warm", "workers"]):
            r = ref.loc[mode].reindex(g["day"])
            same = g["status"].to_numpy() == r["status"].to_numpy()
            opt = same & (g["status"].to_numpy() == "optimal")
            diff = np.abs(g["t0_c"].to_numpy() - r["t0_c"].to_numpy())[opt]
            m = float(diff.max()) if diff.size else 0.0
            key = f"{mode}/{'closed-form' if k == 0 else ('warm' if warm else 'cold')}/{k}"
            out[key] = m
            worst = max(worst, m)
            status += [f"{key} {d}" for d in g["day"].to_numpy()[~same]]
    return {"by_way": out, "max_abs_dt0_k": worst, "status_changes": status}


def _compiled(problem) -> None:
    """Wait for the problem's compiled functions (:mod:`tescharge.solvers.jit`) so that the timings are theirs."""
    from ..solvers.build import nlp_solver

    try:
        nlp_solver(problem).compiled(wait=True)
    except Exception as exc:  # noqa: BLE001 - interpreted then; the figures say so (jit column)
        log.warning("the compiled functions are not available (%s)", exc)


def speed_study(models, frame, *, quick: bool = False, progress: bool = True) -> dict:
    """The speed study (see the module docstring). Returns ``{"runs", "variants", "season", "scaling", "horizons",
    "seasons", "season_days"}`` (DataFrames) and ``"summary"`` (figures, ratios, targets met or missed)."""
    from tqdm.auto import tqdm

    days = list(SPEED_DAYS_QUICK if quick else SPEED_DAYS)
    repeats, slow_repeats = (2, 1) if quick else (5, 2)
    cap_s = 20.0 if quick else 120.0
    all_days = season_days(frame)
    season = all_days[:8] if quick else all_days
    need = sorted(set(days) | {previous_day(d, all_days) for d in days} | set(season) | {SCALING_DAY})
    profs = profiles_for(models, frame, need)
    first = profs[days[0]]
    for mode in ("fixed", "shaping"):  # built and compiled before any clock starts
        solve(first, mode=mode)
        _compiled(problem_for(mode, first.n_steps, first.step_s, first.models))

    rows = []
    for day in tqdm(days, desc="speed days", disable=None if progress else True):
        prev = previous_day(day, all_days)
        warm = {m: solve(profs[prev], mode=m, method="ipopt") for m in ("fixed", "shaping")}
        for label, mode, method, use_warm, kind in SPEED_VARIANTS:
            kw = {"warm_start": warm[mode]} if use_warm else {}
            rec = timed_solve(profs[day], mode=mode, method=method, repeats=slow_repeats if kind == "slow" else repeats,
                              **kw)
            rows.append(record_row(rec, day=day, variant=label, mode=mode, method=method, warm=use_warm))
            log.info("%s %s %s: %s, wall %.4f s", day, mode, label, rec["status"], rec["wall_s"])
        rec = timed_paper_style(profs[day], repeats=repeats)
        rows.append(record_row(rec, day=day, variant="paper-style bisection", mode="fixed", method="paper-style", warm=False))
    # shaping sqpmethod: once, with a time cap
    rec = capped_solve(days[0], mode="shaping", method="sqpmethod", cap_s=cap_s)
    rows.append(record_row(rec, day=days[0], variant="sqpmethod (once, capped)", mode="shaping", method="sqpmethod",
                     warm=False))
    log.info("%s shaping sqpmethod (cap %.0f s): %s, %s", days[0], cap_s, rec["status"], rec["message"])
    runs = pd.DataFrame(rows)
    variants = variant_table(runs)

    horizons = horizon_study(profs, days, repeats=repeats, progress=progress)
    season_runs, season_answers = season_study(profs, season, repeats=2 if quick else 3, progress=progress)
    cf = pd.DataFrame([{"mode": m, "day": d, **_answer(solve(profs[d], mode=m, method="closed-form"))}
                       for m in ("fixed", "robust") for d in season])
    spread = answer_spread(season_answers, cf)
    # the shaping season as before (sum of solve_s, warm from the previous day or the latest optimal one)
    shaping_seasons = pd.concat([season_run(profs, season, mode="shaping", warm=w, warm_from=f, progress=progress)
                                 for w, f in ((True, "previous"), (False, "previous"), (True, "last-optimal"))],
                                ignore_index=True)
    scaling = scaling_study(profs[SCALING_DAY], N_VALUES_QUICK if quick else N_VALUES, repeats=repeats,
                            progress=progress)
    summary = speed_summary(variants, shaping_seasons, scaling, horizons=horizons, season_runs=season_runs, spread=spread,
                            days=days, season=season, repeats=repeats, slow_repeats=slow_repeats, cap_s=cap_s)
    return {"runs": runs, "variants": variants, "season": shaping_seasons, "scaling": scaling,
            "horizons": horizons, "seasons": season_runs, "season_days": season_answers, "summary": summary}


def _answer(res) -> dict:
    return {"status": res.status, "t0_c": float(res.t0_c)}


def variant_table(runs: pd.DataFrame) -> pd.DataFrame:
    """Per (mode, variant): medians over the days of the per-day medians, and the statuses seen."""
    out = []
    for (mode, variant), g in runs.groupby(["mode", "variant"], sort=False):
        ok = g[g["status"].isin(("optimal", "infeasible"))]
        out.append({"mode": mode, "variant": variant, "method": g["method"].iloc[0], "days": len(g),
                    "answered": len(ok), "statuses": ",".join(sorted(set(g["status"]))),
                    "wall_s": float(ok["wall_s"].median()) if len(ok) else math.nan,
                    "solve_s": float(ok["solve_s"].median()) if len(ok) else math.nan,
                    "iterations": float(ok["iterations"].median()) if len(ok) else math.nan,
                    "repeats": int(g["repeats"].max()),
                    "message": "" if len(ok) == len(g) else str(g.loc[~g.index.isin(ok.index), "message"].iloc[0])})
    return pd.DataFrame(out)


def _verdict(key: str, value) -> bool | None:
    if value is None or not np.isfinite(value):
        return None
    op, bound = TARGETS[key]
    return bool(value >= bound) if op == ">=" else bool(value <= bound)


def speed_summary(variants: pd.DataFrame, seasons: pd.DataFrame, scaling: pd.DataFrame, *,
                  horizons: pd.DataFrame | None = None, season_runs: pd.DataFrame | None = None,
                  spread: dict | None = None, **info) -> dict:
    """The headline figures of the speed study, with each target met (True), missed (False) or unknown (None).
    ``seasons``: the shaping seasons of :func:`season_run`; ``horizons``: :func:`horizon_study`'s rows;
    ``season_runs``: :func:`season_study`'s runs; ``spread``: :func:`answer_spread`."""

    def med(mode, variant, col="wall_s"):
        r = variants[(variants["mode"] == mode) & (variants["variant"] == variant)]
        return float(r[col].iloc[0]) if len(r) else math.nan

    fig = {
        "ratio_shaping_ipopt_vs_closed_form": med("shaping", "ipopt cold", "solve_s") / med("fixed", "closed form",
                                                                                         "solve_s"),
        "ratio_shaping_ipopt_vs_closed_form_wall": med("shaping", "ipopt cold") / med("fixed", "closed form"),
        "closed_form_solve_s": med("fixed", "closed form", "solve_s"),
        "shaping_ipopt_solve_s": med("shaping", "ipopt cold", "solve_s"),
        "shaping_ipopt_iterations": med("shaping", "ipopt cold", "iterations"),
        "speedup_ipopt_fixed_vs_bisection": med("fixed", "bisection") / med("fixed", "ipopt cold"),
        "speedup_ipopt_shaping_vs_shaping_bisection": med("shaping", "bisection") / med("shaping", "ipopt cold"),
        "speedup_ipopt_fixed_vs_paper_style_bisection": med("fixed", "paper-style bisection") / med("fixed", "ipopt cold"),
    }
    for tag, sel in (("warm", seasons["warm"] & (seasons["warm_from"] == "previous")), ("cold", ~seasons["warm"]),
                     ("warm_last_optimal", seasons["warm_from"] == "last-optimal")):
        s = seasons[sel]
        fig[f"season_{tag}_shaping_solve_s"] = float(s["solve_s"].sum())
        fig[f"season_{tag}_shaping_wall_s"] = float(s["wall_s"].sum())
        fig[f"season_{tag}_shaping_iterations"] = float(s["iterations"].sum())
        fig[f"season_{tag}_shaping_statuses"] = s["status"].value_counts().to_dict()
    fig["season_days"] = int((~seasons["warm"]).sum())
    for mode in ("fixed", "shaping"):
        s = scaling[(scaling["mode"] == mode) & scaling["status"].isin(("optimal", "infeasible"))]
        fig[f"exponent_{mode}"] = fit_exponent(s["n_steps"], s["solve_s"])
        fig[f"exponent_{mode}_wall"] = fit_exponent(s["n_steps"], s["wall_s"])
        fig[f"exponent_{mode}_build"] = fit_exponent(s["n_steps"], s["problem_build_s"])
    if horizons is not None and len(horizons):
        for mode in sorted(set(horizons["mode"])):
            n1, n2 = HORIZON_N
            fig[f"exponent_{mode}_{n1}_{n2}"] = horizon_exponent(horizons, mode)
            h = horizons[horizons["mode"] == mode]
            for n in HORIZON_N:
                fig[f"{mode}_N{n}_solve_s_median"] = float(h.loc[h["n_steps"] == n, "solve_s"].median())
                fig[f"{mode}_N{n}_iterations_median"] = float(h.loc[h["n_steps"] == n, "iterations"].median())
    if season_runs is not None and len(season_runs):
        ratios = []
        for mode in sorted(set(season_runs["mode"])):
            g = season_runs[season_runs["mode"] == mode]

            def wall(warm, k, g=g):
                r = g[(g["warm"] == warm) & (g["workers"] == k)]
                return float(r["wall_s"].iloc[0]) if len(r) else math.nan

            pooled = max(wall(False, SEASON_WORKERS), wall(True, SEASON_WORKERS))
            fig[f"season_{mode}_wall_s_2_cores"] = pooled
            fig[f"season_{mode}_wall_s_serial_cold"] = wall(False, 1)
            fig[f"season_{mode}_wall_s_serial_warm"] = wall(True, 1)
            fig[f"season_{mode}_pool_speedup_cold"] = wall(False, 1) / wall(False, SEASON_WORKERS)
            fig[f"season_{mode}_warm_over_cold"] = wall(True, 1) / wall(False, 1)
            it = {w: int(g.loc[(g["warm"] == w) & (g["workers"] == 1), "iterations"].sum()) for w in (False, True)}
            fig[f"season_{mode}_iterations_cold"], fig[f"season_{mode}_iterations_warm"] = it[False], it[True]
            ratios.append(fig[f"season_{mode}_warm_over_cold"])
        fig["season_warm_over_cold_max"] = float(np.nanmax(ratios)) if ratios else math.nan
    if spread is not None:
        fig["answers_max_abs_dt0_k"] = spread["max_abs_dt0_k"]
        fig["answers_by_way_k"] = spread["by_way"]
        fig["answers_status_changes"] = spread["status_changes"]
    fig["meets_target"] = {k: _verdict(k, fig.get(k)) for k in TARGETS}
    fig["targets"] = {k: f"{op} {b:g}" for k, (op, b) in TARGETS.items()}
    fig.update(info)
    return fig


def write_speed(study: dict, out_dir) -> list[Path]:
    """Write the speed study: ``speed.json``, ``speed.md``, ``speed_runs.csv``, ``speed_variants.csv``,
    ``season.csv`` (the shaping seasons), ``seasons.csv`` and ``season_days.csv`` (every mode's, serial and pooled),
    ``horizons.csv``, ``scaling.csv`` and ``figures/scaling.png``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name in ("runs", "variants", "season", "scaling", "horizons", "seasons", "season_days"):
        if name not in study:
            continue
        p = out / f"{'speed_' if name in ('runs', 'variants') else ''}{name}.csv"
        study[name].to_csv(p, index=False)
        paths.append(p)
    paths.append(scaling_figure(study["scaling"], out / "figures" / "scaling.png"))
    doc = {"summary": json_ready(study["summary"]), "variants": json_ready(study["variants"].set_index(
        study["variants"]["mode"] + " / " + study["variants"]["variant"])),
        "scaling": json_ready(study["scaling"].drop(columns=["message"]).set_index(
            study["scaling"]["mode"] + " N=" + study["scaling"]["n_steps"].astype(str)))}
    if "seasons" in study:
        sr = study["seasons"]
        doc["seasons"] = json_ready(sr.set_index(sr["mode"] + " " + sr["warm"].map({True: "warm", False: "cold"})
                                                 + " x" + sr["workers"].astype(str)))
    (out / "speed.json").write_text(json.dumps(doc, indent=1, allow_nan=False))
    (out / "speed.md").write_text("\n".join(speed_markdown(study)) + "\n")
    return paths + [out / "speed.json", out / "speed.md"]


def target_rows(summary: dict) -> list[tuple[str, str, str, str]]:
    """``(label, value, target, verdict)`` of every target of :data:`TARGETS`."""
    rows = []
    for k, label in TARGET_LABELS.items():
        met = summary["meets_target"].get(k)
        spec = ".2e" if k == "answers_max_abs_dt0_k" else ".3g"
        rows.append((label, number(summary.get(k), spec), summary["targets"][k],
                     "n/a" if met is None else ("met" if met else "missed")))
    return rows


def speed_markdown(study: dict) -> list[str]:
    s = study["summary"]
    lines = ["# Solver speed", "",
             (f"Days (N = 120, 5-min steps): {', '.join(s['days'])} (coil-bound). Medians over {s['repeats']} "
             f"repeats after one untimed warm-up ({s['slow_repeats']} for shaping bisection, whose inner Ipopt "
             "feasibility NLP per trial costs seconds a day); then the median over the days. `wall` is "
             "perf_counter around `solve`, `solve_s` the Result's own figure. Warm = `warm_start` the previous "
             "operating day's Result. Every figure is from this one run."), "",
             "## Targets", "", "| figure | value | target | met |", "|---|---|---|---|"]
    for label, value, target, verdict in target_rows(s):
        lines.append(f"| {label} | {value} | {target} | {'**missed**' if verdict == 'missed' else verdict} |")
    lines += ["", "| mode | variant | wall [ms] | solve_s [ms] | iterations | answered/days | statuses | note |",
              "|---|---|---|---|---|---|---|---|"]
    for _, r in study["variants"].iterrows():
        lines.append(f"| {r['mode']} | {r['variant']} | {number(r['wall_s'] * 1e3, '.2f')} | "
                     f"{number(r['solve_s'] * 1e3, '.2f')} | {number(r['iterations'], '.0f')} | {r['answered']}/{r['days']} | "
                     f"{r['statuses']} | {str(r['message'])[:120]} |")
    if "seasons" in study and len(study["seasons"]):
        lines += ["", (f"## Seasons ({len(s['season'])} operating days of {SEASON_WINDOW[0]}..{SEASON_WINDOW[1]}, "
                       "date order, Ipopt)"), "",
                  "Wall time of the solves; `workers` processes forked by `tescharge.solvers.pool.solve_days` (each "
                  "warm-starts from its own run's previous optimal day).", "",
                  "| mode | start | workers | wall [s] | sum solve_s [s] | iterations | optimal | infeasible | failed |",
                  "|---|---|---|---|---|---|---|---|---|"]
        for _, r in study["seasons"].iterrows():
            lines.append(f"| {r['mode']} | {'warm' if r['warm'] else 'cold'} | {r['workers']} | {number(r['wall_s'], '.3f')} | "
                         f"{number(r['solve_s_sum'], '.3f')} | {r['iterations']} | {r['optimal']} | {r['infeasible']} | "
                         f"{r['failed']} |")
        lines += ["", "Answers against the serial cold Ipopt solve of each day (max |ΔT0| [K]): " + ", ".join(
            f"{k} {number(v, '.1e')}" for k, v in s.get("answers_by_way_k", {}).items())
            + (f"; status changes: {', '.join(s['answers_status_changes'])}" if s.get("answers_status_changes")
               else "; no status change") + "."]
    if "horizons" in study and len(study["horizons"]):
        n1, n2 = HORIZON_N
        lines += ["", f"## Horizon N = {n1} -> {n2} (the speed days resampled)", "",
                  "| mode | N | median solve_s [ms] | median iterations |", "|---|---|---|---|"]
        for mode in ("fixed", "shaping"):
            for n in HORIZON_N:
                lines.append(f"| {mode} | {n} | {number(s.get(f'{mode}_N{n}_solve_s_median', math.nan) * 1e3, '.2f')} | "
                             f"{number(s.get(f'{mode}_N{n}_iterations_median'), '.0f')} |")
        lines += ["", (f"Exponent: fixed {number(s.get(f'exponent_fixed_{n1}_{n2}'), '.3f')}, shaping "
                       f"{number(s.get(f'exponent_shaping_{n1}_{n2}'), '.3f')}.")]
    lines += ["", (f"Shaping season, sums of solve_s: warm from the previous day {s['season_warm_shaping_solve_s']:.3f} s "
              f"({s['season_warm_shaping_iterations']:.0f} iterations, {s['season_warm_shaping_statuses']}); cold: "
              f"{s['season_cold_shaping_solve_s']:.3f} s ({s['season_cold_shaping_iterations']:.0f} iterations); warm from "
              f"the latest optimal day (skipping infeasible days' points): {s['season_warm_last_optimal_shaping_solve_s']:.3f} s "
              f"({s['season_warm_last_optimal_shaping_iterations']:.0f} iterations)."), "",
              "## Solve time against N (Ipopt, day " + SCALING_DAY + ")", "",
              "| mode | N | build [s] | solve_s [s] | wall [s] | iterations | repeats | status |",
              "|---|---|---|---|---|---|---|---|"]
    for _, r in study["scaling"].iterrows():
        lines.append(f"| {r['mode']} | {r['n_steps']} | {r['problem_build_s']:.3f} | {number(r['solve_s'], '.4g')} | "
                     f"{number(r['wall_s'], '.4g')} | {number(r['iterations'], '.0f')} | {r['repeats']} | {r['status']} |")
    lines += ["", (f"Fitted exponents (solve_s ~ N^b): fixed {number(s['exponent_fixed'], '.3f')}, shaping "
              f"{number(s['exponent_shaping'], '.3f')}; build: fixed {number(s['exponent_fixed_build'], '.3f')}, shaping "
              f"{number(s['exponent_shaping_build'], '.3f')}.")]
    return lines


def scaling_figure(scaling: pd.DataFrame, path) -> Path:
    """Solve and build time against N, log-log, with the fitted lines."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    fig, ax = plt.subplots(figsize=(6.4, 4.4), constrained_layout=True)
    for (mode, g), color in zip(scaling.groupby("mode", sort=False), ("tab:blue", "tab:red", "tab:green")):
        ok = g[g["status"].isin(("optimal", "infeasible"))]
        b = fit_exponent(ok["n_steps"], ok["solve_s"])
        ax.loglog(ok["n_steps"], ok["solve_s"], "o-", color=color, label=f"{mode}: solve (b = {b:.2f})")
        ax.loglog(g["n_steps"], g["problem_build_s"], "s--", color=color, alpha=0.5, label=f"{mode}: build")
    ax.set_xlabel("steps N [-]")
    ax.set_ylabel("time [s]")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    ax.set_title("Ipopt solve time against N")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def versions() -> dict:
    """Versions of the interpreter and the solver stack."""
    out = {"python": platform.python_version(), "platform": platform.platform()}
    for name in ("casadi", "numpy", "pandas", "cvxpy", "clarabel", "tescharge"):
        try:
            mod = __import__(name)
            out[name] = getattr(mod, "__version__", "?")
        except Exception as exc:  # noqa: BLE001
            out[name] = f"unavailable ({type(exc).__name__})"
    return out


def run_speed(out_dir="results/solver_speed", *, quick: bool = False) -> dict:
    """Load the submodels and the season, run :func:`speed_study`, write it (:func:`write_speed`)."""
    t = time.perf_counter()
    models, source = load_models()
    frame = bas_view(emulated_season())
    study = speed_study(models, frame, quick=quick)
    from ..toolchain import jit_mode

    study["summary"]["jit"] = jit_mode()
    study["summary"]["models"] = source
    study["summary"]["versions"] = versions()
    study["summary"]["wall_s"] = time.perf_counter() - t
    write_speed(study, out_dir)
    return study

"""Solver benchmark: every method of :func:`tescharge.solvers.solve` on every operating day and mode.

The benchmark (:func:`run`, ``experiments/solver_benchmark.py``, ``tescharge study solver_benchmark``): failures
first, then iterations and time, accuracy against the best answer, solver versions and options, Dolan-Moré
performance profiles (:func:`performance_profile`), warm against cold starts and the N sweep (the speed study's
:func:`~tescharge.studies.solver_speed.season_run` and :func:`~tescharge.studies.solver_speed.scaling_study`).

The problems, the timing and the capped child-process solves are the speed study's
(:mod:`tescharge.studies.solver_speed`): times are ``time.perf_counter()`` around each ``solve`` call (``wall_s``
[s]: what a caller waits, verification included); ``Result.solve_s`` [s] (the solver's own span) is recorded
beside it. A method that raises is recorded as status ``"error"`` with the exception's text; nothing here stops
on one solver's failure.

References
----------
E. D. Dolan and J. J. Moré, "Benchmarking optimization software with performance profiles",
Math. Program. 91 (2002) 201-213.
"""
from __future__ import annotations

import json
import logging
import math
import time
from pathlib import Path

import numpy as np
import pandas as pd

from ..formulation.problem import MODES
from ..planning.datasets import emulated_season
from ..reporting import json_ready, number
from ..surrogates.data import bas_view
from .solver_speed import (
    N_VALUES,
    N_VALUES_QUICK,
    SCALING_DAY,
    capped_solve,
    fit_exponent,
    load_models,
    profiles_for,
    record_row,
    scaling_figure,
    scaling_study,
    season_days,
    season_run,
    solve_record,
    timed_solve,
    versions,
)

log = logging.getLogger("tescharge.studies.solver_benchmark")

BENCH_DAYS_QUICK = ("2025-08-13", "2025-08-22", "2025-08-18", "2025-08-26")
"""--quick problems: two coil-bound days (high and mid load), an infeasible one (08-18) and one bound by the
end-of-day outlet (08-26), as the calibrated submodels plan them."""
MODE_METHODS = {
    "fixed": ("closed-form", "bisection", "ipopt", "sqpmethod", "sca"),
    "robust": ("closed-form", "bisection", "ipopt", "sqpmethod", "sca"),
    "shaping": ("bisection", "ipopt", "sqpmethod", "sca"),
}
"""The methods each mode is benchmarked with (the closed form exists for fixed and robust only)."""
CAPPED = {("shaping", "sqpmethod")}
"""(mode, method) pairs run in a child process stopped after a time cap (CasADi's sqpmethod has no time limit)."""
SLOW = {("shaping", "bisection")}
"""(mode, method) pairs of seconds a day (an inner Ipopt feasibility NLP per bisection trial): fewer repeats."""

ACCURACY_TOL_K = 1e-3
"""``|ΔT0|`` up to which an optimal answer counts as the best one (the bisection's bracket is 1e-4 K)."""
FAILED = ("failed", "error", "timeout")


# ---------------------------------------------------------------------------------------------
# the benchmark
# ---------------------------------------------------------------------------------------------
def performance_profile(times: pd.DataFrame, taus=None) -> pd.DataFrame:
    r"""Dolan-Moré performance profiles.

    Parameters
    ----------
    times : DataFrame
        One row per problem, one column per solver: the cost (time [s]) of that solver on that
        problem; NaN, inf or a negative value = a failure (counted as inf).
    taus : array_like, optional
        Ratios ``τ >= 1`` to evaluate at; default 200 points log-spaced from 1 to the largest
        finite ratio (times 1.05).

    Returns
    -------
    DataFrame
        Index ``tau``, one column per solver: :math:`\rho_s(\tau)` [-], the share of *all*
        problems on which the solver's ratio is at most τ.

    Notes
    -----
    .. math:: r_{p,s} = \frac{t_{p,s}}{\min_s t_{p,s}}, \qquad
              \rho_s(\tau) = \frac{1}{n_p} \left|\{p : r_{p,s} \le \tau\}\right|

    A problem every solver failed gives inf ratios throughout; a best time of 0 gives ratio 1 to
    the solvers at 0 and inf to the rest. ``ρ_s(1)`` is the share of problems ``s`` wins (ties
    count for every tied solver) and ``ρ_s(∞)`` the share it solves.
    """
    t = times.to_numpy(dtype=float, copy=True).reshape(len(times), len(times.columns))
    t = np.where(np.isfinite(t) & (t >= 0), t, np.inf)
    if t.shape[0]:
        best = t.min(axis=1, keepdims=True)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(np.isfinite(t), t / best, np.inf)
        zero = best[:, 0] == 0
        ratio[zero] = np.where(t[zero] == 0, 1.0, np.inf)
        ratio[~np.isfinite(best[:, 0])] = np.inf
    else:
        ratio = t
    if taus is None:
        finite = ratio[np.isfinite(ratio)]
        top = max(float(finite.max()) if finite.size else 1.0, 1.0) * 1.05
        taus = np.logspace(0.0, np.log10(max(top, 1.0 + 1e-9)), 200)
    taus = np.asarray(taus, float)
    n_p = max(t.shape[0], 1)
    rho = {s: [(ratio[:, j] <= tau).sum() / n_p for tau in taus] for j, s in enumerate(times.columns)}
    return pd.DataFrame(rho, index=pd.Index(taus, name="tau"))


def profile_figure(profile: pd.DataFrame, path, *, title: str) -> Path:
    """ρ_s(τ) as steps on a log τ axis."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    fig, ax = plt.subplots(figsize=(6.4, 4.4), constrained_layout=True)
    for s in profile.columns:
        ax.step(profile.index, profile[s], where="post", label=s)
    ax.set_xscale("log")
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlabel("τ (time / best time on the problem) [-]")
    ax.set_ylabel("ρ(τ): share of problems [-]")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title(title)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def benchmark_runs(profiles: dict, days: list[str], *, repeats: int, slow_repeats: int, cap_s: float,
                   cap_days: int, modes=MODES, progress: bool = True) -> pd.DataFrame:
    """Every (day, mode, method) of :data:`MODE_METHODS` with :func:`~tescharge.studies.solver_speed.timed_solve`:
    an untimed warm-up per day (the first builds the problem), ``repeats`` timed calls; the :data:`SLOW` pairs
    run ``slow_repeats`` and warm up on their first day only (the problem is built then; a warm-up per day
    would double their seconds a day). The :data:`CAPPED` pairs run once in a child process
    (:func:`~tescharge.studies.solver_speed.capped_solve`) with ``cap_s`` on the first ``cap_days`` days and
    are recorded as ``"skipped"`` on the rest. ``elapsed_s`` is each row's whole cost, warm-up included."""
    from tqdm.auto import tqdm

    jobs = [(d, m, meth) for m in modes for meth in MODE_METHODS[m] for d in days]
    rows = []
    capped_done: dict = {}
    warmed: set = set()
    for day, mode, method in tqdm(jobs, desc="benchmark", disable=None if progress else True):
        t_job = time.perf_counter()
        if (mode, method) in CAPPED:
            k = capped_done.get((mode, method), 0)
            if k < cap_days:
                rec = capped_solve(day, mode=mode, method=method, cap_s=cap_s)
                capped_done[(mode, method)] = k + 1
            else:
                why = (f"not run: {mode}/{method} is capped at {cap_s:.0f} s and tried on the first {cap_days} "
                       "day(s) only") if cap_days else (f"not run: {mode}/{method} takes minutes a day; the quick "
                                                        "benchmark leaves it out (the full run tries it, capped)")
                rec = solve_record(None, [], [], build_s=math.nan, repeats=0, warmup=False, error=why)
                rec["status"] = "skipped"
        else:
            slow = (mode, method) in SLOW
            first = (mode, method) not in warmed
            warmed.add((mode, method))
            rec = timed_solve(profiles[day], mode=mode, method=method, repeats=slow_repeats if slow else repeats,
                              warmup=first or not slow)
        res = rec.get("result")
        rows.append(record_row(rec, day=day, mode=mode, method=method,
                         options=json.dumps(json_ready(res.options), sort_keys=True) if res is not None else "",
                         shortfall_k=(res.shortfall_k if res is not None else None),
                         elapsed_s=time.perf_counter() - t_job))
        log.debug("%s %s %s: %s %.6g", day, mode, method, rec["status"], rec["t0_c"])
    return pd.DataFrame(rows)


def reference(runs: pd.DataFrame) -> pd.DataFrame:
    """Per (day, mode) the best answer: the closed form where it exists (fixed, robust), else the largest
    verified T0 across methods; its status ``optimal`` / ``infeasible`` (every answering method
    certified infeasibility) / ``unknown``."""
    out = []
    for (day, mode), g in runs.groupby(["day", "mode"], sort=False):
        cf = g[g["method"] == "closed-form"]
        if len(cf) and cf["status"].iloc[0] in ("optimal", "infeasible"):
            st, t0, src = cf["status"].iloc[0], float(cf["t0_c"].iloc[0]), "closed-form"
        else:
            opt = g[g["status"] == "optimal"]
            if len(opt):
                i = opt["t0_c"].idxmax()
                st, t0, src = "optimal", float(opt.loc[i, "t0_c"]), f"max verified ({opt.loc[i, 'method']})"
            elif (g["status"] == "infeasible").any():
                st, t0, src = "infeasible", math.nan, "certified infeasible"
            else:
                st, t0, src = "unknown", math.nan, "no method answered"
        out.append({"day": day, "mode": mode, "ref_status": st, "ref_t0_c": t0, "ref_source": src})
    return pd.DataFrame(out)


def accuracy(runs: pd.DataFrame, ref: pd.DataFrame) -> pd.DataFrame:
    """``runs`` with the reference, ``abs_dt0_k = |T0 - T0_best|`` [K] (optimal answers) and ``correct``:
    the status matches the reference's and, when optimal, within :data:`ACCURACY_TOL_K`."""
    a = runs.merge(ref, on=["day", "mode"], how="left")
    a["abs_dt0_k"] = (a["t0_c"] - a["ref_t0_c"]).abs()
    a.loc[a["status"] != "optimal", "abs_dt0_k"] = np.nan
    a["correct"] = (a["status"] == a["ref_status"]) & (
        (a["status"] != "optimal") | (a["abs_dt0_k"] <= ACCURACY_TOL_K))
    return a


def method_table(acc: pd.DataFrame) -> pd.DataFrame:
    """Per (mode, method): counts of each status, correct answers, median iterations and times, the
    largest and median ``|ΔT0|``."""
    out = []
    for (mode, method), g in acc.groupby(["mode", "method"], sort=False):
        ok = g[g["status"].isin(("optimal", "infeasible"))]
        out.append({"mode": mode, "method": method, "problems": len(g),
                    "optimal": int((g["status"] == "optimal").sum()),
                    "infeasible": int((g["status"] == "infeasible").sum()),
                    "failed": int(g["status"].isin(FAILED + ("skipped",)).sum()),
                    "correct": int(g["correct"].sum()),
                    "iterations_median": float(ok["iterations"].median()) if len(ok) else math.nan,
                    "wall_s_median": float(ok["wall_s"].median()) if len(ok) else math.nan,
                    "solve_s_median": float(ok["solve_s"].median()) if len(ok) else math.nan,
                    "build_s": float(g["build_s"].max()) if g["build_s"].notna().any() else math.nan,
                    "abs_dt0_k_max": float(g["abs_dt0_k"].max()) if g["abs_dt0_k"].notna().any() else math.nan,
                    "abs_dt0_k_median": float(g["abs_dt0_k"].median()) if g["abs_dt0_k"].notna().any() else math.nan})
    return pd.DataFrame(out)


def profile_times(acc: pd.DataFrame, mode: str) -> pd.DataFrame:
    """Problem x solver table of ``wall_s`` for one mode; an incorrect answer or a failure is inf."""
    g = acc[acc["mode"] == mode]
    t = g.assign(cost=np.where(g["correct"], g["wall_s"], np.inf)).pivot(index="day", columns="method", values="cost")
    return t[[m for m in MODE_METHODS[mode] if m in t.columns]]


def solver_records(runs: pd.DataFrame) -> dict:
    """Per ``mode/method``: solver, its version and the options of its first answered run."""
    out = {}
    for (mode, method), g in runs.groupby(["mode", "method"], sort=False):
        ok = g[g["solver"] != ""]
        first = ok.iloc[0] if len(ok) else g.iloc[0]
        out[f"{mode}/{method}"] = {"solver": first["solver"], "solver_version": first["solver_version"],
                                   "options": json.loads(first["options"]) if first["options"] else {}}
    return out


def run(out_dir="results/solver_benchmark", *, quick: bool = False) -> dict:
    """Run the benchmark and write its tables, figures, ``summary.json`` and ``summary.md``; return the summary.

    ``quick``: four days (:data:`BENCH_DAYS_QUICK`), one repeat, N up to 120, shaping sqpmethod not
    run (recorded as skipped; the full run tries it once with a 60 s cap), through the same code.
    """
    t_wall = time.perf_counter()
    out = Path(out_dir)
    (out / "figures").mkdir(parents=True, exist_ok=True)
    models, source = load_models()
    frame = bas_view(emulated_season())
    season = season_days(frame)
    days = [d for d in BENCH_DAYS_QUICK if d in season] if quick else season
    repeats, slow_repeats = (1, 1) if quick else (3, 1)
    cap_s, cap_days = (10.0, 0) if quick else (60.0, 1)
    log.info("benchmark on %d days (%s..%s), models: %s", len(days), days[0], days[-1], source)
    profs = profiles_for(models, frame, sorted(set(days) | {SCALING_DAY}))

    runs = benchmark_runs(profs, days, repeats=repeats, slow_repeats=slow_repeats, cap_s=cap_s, cap_days=cap_days)
    runs.to_csv(out / "runs.csv", index=False)
    ref = reference(runs)
    acc = accuracy(runs, ref)
    methods = method_table(acc)
    failures = acc.loc[acc["status"] != "optimal", ["mode", "method", "day", "status", "ref_status", "message"]]
    figures, profiles = [], {}
    for mode in MODES:
        tt = profile_times(acc, mode)
        prof = performance_profile(tt)
        prof.to_csv(out / f"perf_profile_{mode}.csv")
        profiles[mode] = {"rho_at_1": prof.iloc[0].to_dict(), "rho_max": prof.iloc[-1].to_dict(),
                          "tau_max": float(prof.index[-1])}
        figures.append(profile_figure(prof, out / "figures" / f"perf_profile_{mode}.png",
                                      title=f"Performance profile, {mode} mode ({len(tt)} days, wall time)"))
    warm_cold = pd.concat([season_run(profs, days, mode=m, warm=w, progress=True)
                           for m in ("fixed", "shaping") for w in (False, True)], ignore_index=True)
    wc = (warm_cold.groupby(["mode", "warm"])
          .agg(days=("day", "size"), optimal=("status", lambda s: int((s == "optimal").sum())),
               solve_s_sum=("solve_s", "sum"), solve_s_median=("solve_s", "median"),
               iterations_median=("iterations", "median"), wall_s_sum=("wall_s", "sum")).reset_index())
    scaling = scaling_study(profs[SCALING_DAY], N_VALUES_QUICK if quick else N_VALUES, repeats=repeats,
                            progress=True)
    figures.append(scaling_figure(scaling, out / "figures" / "scaling.png"))

    tables = {"runs": runs, "reference": ref, "accuracy": acc, "methods": methods, "failures": failures,
              "warm_cold": warm_cold, "warm_cold_summary": wc, "scaling": scaling}
    for name, df in tables.items():
        df.to_csv(out / f"{name}.csv", index=False)
    _parquet(runs, out / "runs.parquet")
    _parquet(acc, out / "accuracy.parquet")

    fixed_opt = acc[(acc["mode"] == "fixed") & (acc["status"] == "optimal") & (acc["ref_source"] == "closed-form")]
    summary = {
        "days": days, "n_days": len(days), "quick": quick, "models": source, "repeats": repeats,
        "slow_repeats": slow_repeats, "cap_s": cap_s, "cap_days": cap_days,
        "failures": json_ready(failures.groupby(["mode", "method"]).size().rename("n").reset_index()
                               .assign(key=lambda d: d["mode"] + "/" + d["method"]).set_index("key")["n"]),
        "failure_rows": len(failures),
        "methods": json_ready(methods.set_index(methods["mode"] + "/" + methods["method"])),
        "accuracy_fixed_vs_closed_form_k": json_ready(fixed_opt.groupby("method")["abs_dt0_k"].max()),
        "reference_statuses": json_ready(ref.groupby("mode")["ref_status"].value_counts()
                                         .rename("n").reset_index().assign(key=lambda d: d["mode"] + "/" + d["ref_status"])
                                         .set_index("key")["n"]),
        "performance_profiles": json_ready(profiles),
        "warm_cold": json_ready(wc.set_index(wc["mode"] + "/" + wc["warm"].map({True: "warm", False: "cold"}))),
        "scaling_exponent": {m: fit_exponent(scaling.loc[(scaling["mode"] == m) & (scaling["status"] == "optimal"),
                                                         "n_steps"],
                                             scaling.loc[(scaling["mode"] == m) & (scaling["status"] == "optimal"),
                                                         "solve_s"]) for m in ("fixed", "shaping")},
        "solvers": solver_records(runs),
        "versions": versions(),
        "figures": [str(p.relative_to(out)) for p in figures],
        "tables": sorted(f"{n}.csv" for n in tables) + ["runs.parquet", "accuracy.parquet"],
    }
    summary["wall_s"] = time.perf_counter() - t_wall
    summary = json_ready(summary)
    (out / "summary.json").write_text(json.dumps(summary, indent=1, allow_nan=False))
    (out / "summary.md").write_text(_markdown(summary, methods, failures, wc, scaling))
    log.info("benchmark written to %s in %.1f s", out, summary["wall_s"])
    return summary


def _parquet(df: pd.DataFrame, path: Path) -> None:
    try:
        df.to_parquet(path, index=False)
    except Exception as exc:  # noqa: BLE001 - the CSV holds the same table
        log.warning("could not write %s (%s); the CSV has the same table", path.name, exc)


def _markdown(summary: dict, methods: pd.DataFrame, failures: pd.DataFrame, wc: pd.DataFrame,
              scaling: pd.DataFrame) -> str:
    lines = ["# Solver benchmark", "",
             (f"{summary['n_days']} operating days ({summary['days'][0]} .. {summary['days'][-1]}), modes "
             f"{', '.join(MODES)}, N = 120 steps of 300 s. Models: {summary['models']}. Medians over "
             f"{summary['repeats']} repeat(s) after an untimed warm-up (shaping bisection {summary['slow_repeats']}); "
             f"shaping sqpmethod in a child process capped at {summary['cap_s']:.0f} s, on the first "
             f"{summary['cap_days']} day(s)."), "",
             f"## Failures (status != optimal: {len(failures)} rows)", "",
             "Infeasible rows are correct when the reference is infeasible too.", "",
             "| mode | method | day | status | reference | message |", "|---|---|---|---|---|---|"]
    for _, r in failures.iterrows():
        lines.append(f"| {r['mode']} | {r['method']} | {r['day']} | {r['status']} | {r['ref_status']} | "
                     f"{str(r['message']).replace('|', '/')[:160]} |")
    lines += ["", "## Iterations, time and accuracy", "",
              ("Accuracy against the best answer per day and mode (the closed form where it exists, else the "
              f"largest verified T0); correct = same status and |ΔT0| <= {ACCURACY_TOL_K} K."), "",
              ("| mode | method | optimal | infeasible | failed | correct/problems | iterations | wall [ms] | "
              "solve_s [ms] | build [s] | max abs ΔT0 [K] |"), "|---|---|---|---|---|---|---|---|---|---|---|"]
    for _, r in methods.iterrows():
        lines.append(f"| {r['mode']} | {r['method']} | {r['optimal']} | {r['infeasible']} | {r['failed']} | "
                     f"{r['correct']}/{r['problems']} | {number(r['iterations_median'], '.0f')} | "
                     f"{number(r['wall_s_median'] * 1e3, '.2f')} | {number(r['solve_s_median'] * 1e3, '.2f')} | "
                     f"{number(r['build_s'], '.3f')} | {number(r['abs_dt0_k_max'], '.2e')} |")
    lines += ["", "## Performance profiles (wall time; incorrect or failed = inf)", "",
              "| mode | method | ρ(1) (wins) | ρ(τ_max) (solved) |", "|---|---|---|---|"]
    for mode, p in summary["performance_profiles"].items():
        for m in p["rho_at_1"]:
            lines.append(f"| {mode} | {m} | {number(p['rho_at_1'][m], '.2f')} | {number(p['rho_max'][m], '.2f')} |")
    lines += ["", "Figures: " + ", ".join(summary["figures"]), "", "## Warm against cold start (Ipopt, days in date order)",
              "", "| mode | start | days | optimal | sum solve_s [s] | median solve_s [ms] | median iterations |",
              "|---|---|---|---|---|---|---|"]
    for _, r in wc.iterrows():
        lines.append(f"| {r['mode']} | {'warm' if r['warm'] else 'cold'} | {r['days']} | {r['optimal']} | "
                     f"{r['solve_s_sum']:.3f} | {r['solve_s_median'] * 1e3:.1f} | {r['iterations_median']:.0f} |")
    lines += ["", "## Solve time against N (Ipopt, " + SCALING_DAY + ")", "",
              "| mode | N | build [s] | solve_s [s] | iterations | status |", "|---|---|---|---|---|---|"]
    for _, r in scaling.iterrows():
        lines.append(f"| {r['mode']} | {r['n_steps']} | {r['problem_build_s']:.3f} | {number(r['solve_s'], '.4g')} | "
                     f"{number(r['iterations'], '.0f')} | {r['status']} |")
    ex = summary["scaling_exponent"]
    lines += ["", f"Exponent b of solve_s ~ N^b: fixed {number(ex['fixed'], '.3f')}, shaping {number(ex['shaping'], '.3f')}.",
              "", "## Solvers and versions", "", "```", json.dumps(summary["versions"], indent=1), "```", "",
              "| mode/method | solver | version | options |", "|---|---|---|---|"]
    for k, v in summary["solvers"].items():
        lines.append(f"| {k} | {v['solver']} | {v['solver_version']} | `{json.dumps(v['options'])[:300]}` |")
    return "\n".join(lines) + "\n"

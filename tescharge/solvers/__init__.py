"""Solvers of the day-ahead problem and their one Result type (DESIGN.md §5).

Fixed mode so far: ``solve(profiles_or_problem, method=...)`` with

* ``"ipopt"`` (default): the raw CasADi ``nlpsol`` of
  :class:`tescharge.formulation.fixed.FixedModeProblem`, built once per (N, Δt, submodels),
  the day as the parameter vector; the answer is accepted only on Ipopt's
  ``Solve_Succeeded`` and after the forward simulation confirms every check;
* ``"bisection"``: the paper's iterative method — forward simulation of the tank,
  the ``T_out <= T_lim`` check at every step (and the end limit), bisection on
  ``T0`` until the bracket is narrower than ``tol`` (1e-4 K); the feasible end of the
  bracket is returned (so it is at most ``tol`` below the optimum);
* ``"closed-form"``: :func:`tescharge.formulation.fixed.closed_form_t0`.

Infeasible days give ``status="infeasible"``, the binding step and the shortfall, never an
exception.
"""
from __future__ import annotations

import time

import numpy as np

from ..formulation.fixed import (T0_MAX_C, T0_MIN_C, DayProfiles, FixedModeProblem, closed_form_t0, evaluate,
                                 problem_for, trajectory_frame)
from .result import Result

__all__ = ["Result", "solve", "METHODS"]

METHODS = ("ipopt", "bisection", "closed-form")
FEASIBILITY_TOL_K = 1e-7
"""A check counts as met when ``lhs - rhs <= FEASIBILITY_TOL_K`` [K] (round-off of the verifying simulation)."""


def _binding(profiles: DayProfiles, ev: dict, t0_c: float, t0_max_c: float):
    """Which limit binds at ``t0_c``: (binding, step, time)."""
    k = int(np.argmin(ev["coil_slack_k"]))
    cands = [(float(ev["coil_slack_k"][k]), "coil", k), (float(ev["end_slack_k"]), "end", None),
             (t0_max_c - t0_c, "upper bound", None)]
    slack, what, step = min(cands, key=lambda c: c[0])
    if what == "coil" and profiles.models.tes.floor_at_start and ev["t_out_eq13_c"][k] < t0_c:
        what = "floor"
    return what, step, (profiles.times[step] if step is not None else None)


def _envelope_note(profiles: DayProfiles, step) -> str:
    """A warning when the binding step's coil inputs lie outside the smooth limit's fitted envelope."""
    n_out = int((~profiles.coil_in_envelope).sum())
    if step is not None and not profiles.coil_in_envelope[step]:
        return (f"; WARNING: the binding step's coil inputs lie outside the coil limit's fitted envelope "
                f"(T_lim extrapolated; {n_out} of {profiles.n_steps} steps outside)")
    if n_out:
        return f"; note: {n_out} of {profiles.n_steps} steps have coil inputs outside the fitted envelope"
    return ""


def _finish(profiles, t0_c, *, method, t0_max_c=T0_MAX_C, t0_min_c=T0_MIN_C, **kw) -> Result:
    """Verify ``t0_c`` by forward simulation and build the Result (optimal or infeasible)."""
    if np.isfinite(t0_c) and t0_c >= t0_min_c - FEASIBILITY_TOL_K:
        t0_c = float(min(max(t0_c, t0_min_c), t0_max_c))
        ev = evaluate(profiles, t0_c)
        if ev["violation_k"] > FEASIBILITY_TOL_K:
            return Result(np.nan, "failed", f"{kw.pop('message', '')}; the forward simulation at T0 = "
                          f"{t0_c:.6f} °C violates a check by {ev['violation_k']:.3g} K", "fixed", method,
                          trajectory=trajectory_frame(profiles, ev), t_out_end_c=ev["t_out_end_c"], **kw)
        what, step, when = _binding(profiles, ev, t0_c, t0_max_c)
        msg = kw.pop("message", "optimal") + _envelope_note(profiles, step)
        return Result(t0_c, "optimal", msg, "fixed", method, binding=what,
                      binding_step=step, binding_time=when, t_out_end_c=ev["t_out_end_c"],
                      trajectory=trajectory_frame(profiles, ev), **kw)
    return _infeasible(profiles, method=method, t0_min_c=t0_min_c, **kw)


def _infeasible(profiles, *, method, t0_min_c=T0_MIN_C, **kw) -> Result:
    ev = evaluate(profiles, t0_min_c)
    msg = kw.pop("message", "")
    if ev["violation_k"] <= FEASIBILITY_TOL_K:
        return Result(np.nan, "failed", f"{msg}; but T0 = {t0_min_c} °C meets every check: not infeasible",
                      "fixed", method, trajectory=trajectory_frame(profiles, ev), **kw)
    k = int(np.argmin(ev["coil_slack_k"]))
    if -ev["coil_slack_k"][k] >= -ev["end_slack_k"]:
        what, step, when = "coil", k, profiles.times[k]
        if profiles.models.tes.floor_at_start and ev["t_out_eq13_c"][k] < t0_min_c:
            what = "floor"
    else:
        what, step, when = "end", None, None
    short = float(ev["violation_k"])
    where = f"step {step} ({when})" if step is not None else "the end of operation"
    where += _envelope_note(profiles, step)
    return Result(np.nan, "infeasible", f"{msg + '; ' if msg else ''}infeasible: at T0 = {t0_min_c} °C the "
                  f"{what} limit is missed by {short:.4f} K at {where}", "fixed", method, binding=what,
                  binding_step=step, binding_time=when, shortfall_k=short, t_out_end_c=ev["t_out_end_c"],
                  trajectory=trajectory_frame(profiles, ev), **kw)


def _closed_form(profiles: DayProfiles, **options) -> Result:
    t_start = time.perf_counter()
    t0, _, _ = closed_form_t0(profiles)
    solve_s = time.perf_counter() - t_start
    return _finish(profiles, t0, method="closed-form", solve_s=solve_s, solver="closed form",
                   solver_version="tescharge", message="closed form", options=dict(options),
                   stats={"t0_unbounded_c": float(t0)})


def _bisection(profiles: DayProfiles, tol: float = 1e-4, max_iter: int = 100, **options) -> Result:
    t_start = time.perf_counter()
    lo, hi = T0_MIN_C, T0_MAX_C
    n = 0

    def feasible(t0):
        nonlocal n
        n += 1
        return evaluate(profiles, t0)["violation_k"] <= 0.0

    common = dict(method="bisection", solver="bisection", solver_version="tescharge",
                  options={"tol": tol, "max_iter": max_iter, **options})
    if feasible(hi):
        return _finish(profiles, hi, iterations=n, solve_s=time.perf_counter() - t_start,
                       message="the upper bound 13 °C passes every check", stats={"bracket_c": (hi, hi)},
                       **common)
    if not feasible(lo):
        return _infeasible(profiles, iterations=n, solve_s=time.perf_counter() - t_start,
                           message="the lower bound fails a check", stats={"bracket_c": (lo, lo)}, **common)
    while hi - lo > tol and n < max_iter:
        mid = 0.5 * (lo + hi)
        if feasible(mid):
            lo = mid
        else:
            hi = mid
    solve_s = time.perf_counter() - t_start
    if hi - lo > tol:
        return Result(np.nan, "failed", f"bisection: bracket {hi - lo:.3g} K > tol after {n} simulations",
                      "fixed", iterations=n, solve_s=solve_s, stats={"bracket_c": (lo, hi)}, **common)
    return _finish(profiles, lo, iterations=n, solve_s=solve_s, message=f"bracket [{lo:.6f}, {hi:.6f}] °C",
                   stats={"bracket_c": (lo, hi)}, **common)


def _ipopt(problem: FixedModeProblem, profiles: DayProfiles, build_s: float, x0="closed-form",
           **options) -> Result:
    problem._check_models(profiles)
    p = problem.parameters(profiles)
    t_start = time.perf_counter()
    if x0 == "closed-form":
        guess = closed_form_t0(profiles)[0]
        guess = T0_MIN_C if not np.isfinite(guess) else min(max(guess, T0_MIN_C), T0_MAX_C)
    elif x0 == "midpoint":
        guess = 0.5 * (T0_MIN_C + T0_MAX_C)
    else:
        guess = float(x0)
    sol = problem.solver(x0=problem.initial_guess(profiles, guess), p=p, lbx=problem.lbx, ubx=problem.ubx,
                         lbg=problem.lbg, ubg=problem.ubg)
    solve_s = time.perf_counter() - t_start
    st = problem.solver.stats()
    ret = str(st.get("return_status"))
    stats = {k: v for k, v in st.items() if not isinstance(v, dict)}
    stats["t0_last_iterate_c"] = float(problem.unscale_t(float(sol["x"][0])))
    stats["x0_c"] = guess
    common = dict(method="ipopt", iterations=int(st.get("iter_count", 0)), build_s=build_s, solve_s=solve_s,
                  solver="ipopt", solver_version=problem.solver_version,
                  options={**problem.ipopt_options, "x0": x0, **options}, stats=stats)
    if ret == "Solve_Succeeded" and st.get("success", False):
        return _finish(profiles, stats["t0_last_iterate_c"], message=f"Ipopt: {ret}", **common)
    if ret in ("Infeasible_Problem_Detected",):
        return _infeasible(profiles, message=f"Ipopt: {ret}", **common)
    return Result(np.nan, "failed", f"Ipopt: {ret} (last iterate T0 = {stats['t0_last_iterate_c']:.6f} °C, "
                  "not presented as optimal)", "fixed", **common)


def solve(problem_or_profiles, profiles: DayProfiles | None = None, method: str = "ipopt", **options) -> Result:
    """Solve one day of the fixed mode.

    Parameters
    ----------
    problem_or_profiles : FixedModeProblem or DayProfiles
        A built problem (then ``profiles`` gives the day), or the day's profiles alone
        (the problem for its N, Δt and submodels is built on first use and cached).
    profiles : DayProfiles, optional
        The day, when a problem is passed.
    method : {"ipopt", "bisection", "closed-form"}
    **options
        ``ipopt``: ``x0`` ("closed-form" default, "midpoint" or a temperature [°C]);
        ``bisection``: ``tol`` [K] (1e-4), ``max_iter``.

    Returns
    -------
    Result
    """
    if method not in METHODS:
        raise ValueError(f"solve: method must be one of {METHODS}, got {method!r}")
    build_s = 0.0
    if isinstance(problem_or_profiles, FixedModeProblem):
        problem = problem_or_profiles
        if profiles is None:
            raise ValueError("solve: a FixedModeProblem needs profiles= (the day)")
    elif isinstance(problem_or_profiles, DayProfiles):
        if profiles is not None:
            raise ValueError("solve: pass the profiles once")
        profiles, problem = problem_or_profiles, None
    else:
        raise TypeError(f"solve: expected FixedModeProblem or DayProfiles, got {type(problem_or_profiles).__name__}")
    if method == "closed-form":
        return _closed_form(profiles, **options)
    if method == "bisection":
        return _bisection(profiles, **options)
    if problem is None:
        problem = problem_for(profiles)
        build_s = problem.build_s if problem.built_now else 0.0
    return _ipopt(problem, profiles, build_s, **options)

"""The baselines: the fixed mode's closed form and the paper's bisection (forward simulation and the coil check
at every step; in shaping mode each trial charge solves the inner feasibility problem)."""
from __future__ import annotations

import time

import numpy as np

from ..errors import InputError
from ..formulation.fixed import closed_form_t0, evaluate
from ..formulation.problem import T0_MAX_C, T0_MIN_C, problem_for
from .result import Result
from .verify import FEASIBILITY_TOL_K, finish_numeric, infeasible_numeric, scenarios_of


def solve_closed_form(profiles, *, mode, settings, backoffs, **options) -> Result:
    """``T0* = min_k T0_k`` (each step's largest charge) and the other limits (fixed, robust: min over scenarios)."""
    if mode == "shaping":
        raise InputError("solve: the closed form exists for the fixed and robust modes only (shaping's duty "
                         "schedule is a decision); use method='ipopt' or 'bisection'")
    t_start = time.perf_counter()
    t0 = min(closed_form_t0(pr, settings=settings, backoffs=backoffs)[0] for pr in scenarios_of(profiles))
    solve_s = time.perf_counter() - t_start
    return finish_numeric(profiles, t0, mode=mode, method="closed-form", settings=settings, backoffs=backoffs,
                          solve_s=solve_s, solver="closed form", solver_version="tescharge", message="closed form",
                          options=dict(options), stats={"t0_unbounded_c": float(t0)})


def solve_bisection(profiles, *, mode, settings, backoffs, tol: float = 1e-4, max_iter: int = 100,
                    **options) -> Result:
    """Bisection on ``T0`` until the bracket is narrower than ``tol`` [K]; the feasible end is returned.

    Fixed and robust modes: each trial is a forward simulation of every scenario's tank (the loads and
    limits, which do not depend on the charge, are computed once). Shaping: each
    trial solves the inner feasibility problem (Ipopt: the least worst violation over the duty
    schedules at that charge, :func:`tescharge.solvers.nlp.shaping_feasibility`), warm from the
    previous trial's duty schedule.
    """
    from .nlp import shaping_feasibility

    t_start = time.perf_counter()
    lo, hi = T0_MIN_C, T0_MAX_C
    n = 0
    inner = {"x": None, "iterations": 0, "failures": 0}
    prob = None
    if mode == "shaping":
        first = scenarios_of(profiles)[0]
        prob = problem_for("shaping", first.n_steps, first.step_s, first.models, feasibility=True)

    # The loads, air states and coil limits do not depend on the charge: derived once, every trial is the
    # forward simulation of the tank and the checks (the paper's workflow with the coil model inverted at every
    # trial is paper_style_bisection).
    derived = [(pr, pr.derived(settings, backoffs)) for pr in scenarios_of(profiles)] if mode != "shaping" else []

    def feasible(t0):
        nonlocal n
        n += 1
        if mode != "shaping":
            return all(evaluate(pr, t0, derived=d)["violation_k"] <= 0.0 for pr, d in derived)
        s_star, sol, st, _ = shaping_feasibility(profiles, t0, settings, x0=inner["x"], problem=prob)
        inner["iterations"] += int(st.get("iter_count", 0))
        if not st.get("success"):
            inner["failures"] += 1
            return False
        if s_star <= FEASIBILITY_TOL_K:
            inner["x"] = sol["x"]
            return True
        return False

    common = dict(mode=mode, method="bisection", settings=settings, backoffs=backoffs, solver="bisection",
                  solver_version="tescharge", options={"tol": tol, "max_iter": max_iter, **options})

    def stats(bracket):
        return {"bracket_c": bracket, "inner_iterations": inner["iterations"], "inner_failures": inner["failures"],
                "inner": "Ipopt feasibility NLP per trial" if mode == "shaping" else "forward simulation"}

    def done(t0, message, bracket):
        if mode != "shaping":
            return finish_numeric(profiles, t0, iterations=n, solve_s=time.perf_counter() - t_start,
                                  message=message, stats=stats(bracket), **common)
        from .nlp import shaping_result

        return shaping_result(profiles, t0, inner["x"], settings, message=message, iterations=n,
                              solve_s=time.perf_counter() - t_start, stats=stats(bracket),
                              **{k: v for k, v in common.items() if k not in ("settings", "backoffs")})

    if feasible(hi):
        return done(hi, "the upper bound 13 °C passes every check", (hi, hi))
    if not feasible(lo):
        if mode == "shaping":
            from .nlp import certify_shaping_infeasible

            return certify_shaping_infeasible(scenarios_of(profiles)[0], settings, "bisection: the lower bound "
                                              "fails", "bisection", dict(iterations=n, solve_s=time.perf_counter()
                                                                         - t_start, stats=stats((lo, lo))))
        return infeasible_numeric(profiles, iterations=n, solve_s=time.perf_counter() - t_start,
                                  message="the lower bound fails a check", stats=stats((lo, lo)),
                                  **{k: v for k, v in common.items()})
    while hi - lo > tol and n < max_iter:
        mid = 0.5 * (lo + hi)
        if feasible(mid):
            lo = mid
        else:
            hi = mid
    if hi - lo > tol:
        return Result(np.nan, "failed", f"bisection: bracket {hi - lo:.3g} K > tol after {n} trials", mode,
                      "bisection", iterations=n, solve_s=time.perf_counter() - t_start, stats=stats((lo, hi)))
    return done(lo, f"bracket [{lo:.6f}, {hi:.6f}] °C", (lo, hi))


def paper_style_bisection(profiles, settings=None, *, tol: float = 1e-4, max_iter: int = 100):
    """The paper's trial-and-adjust as it reads, for speed comparisons: every trial charge re-runs the forward
    simulation and computes each step's limit by inverting the **hybrid** coil model (its vectorised bracketing
    root-find, :meth:`HybridCoilModel.limit_temperature_c`), as the paper's workflow does without a smooth
    surrogate. Fixed mode.

    It answers a slightly different problem from every other method (the hybrid limit instead of its smooth
    fit, which differs by up to the fit's 0.06 K), so it returns numbers, not a verified :class:`Result`.

    Returns
    -------
    (t0_c, trials)
        ``t0_c`` the feasible end of the final bracket [°C] (NaN if even 5 °C fails).
    """
    from ..formulation.problem import T_END_MAX_C

    models = profiles.models
    if models.coil is None:
        raise InputError("paper_style_bisection: the submodels carry no hybrid coil model (Submodels.coil)")
    base = profiles.derived(settings)
    tes = models.tes
    rise = np.cumsum(base.q_tes_kw) * profiles.step_s / base.capacity_kj_k
    lr = float(np.mean(base.q_tes_kw))
    trials = 0

    def feasible(t0):
        nonlocal trials
        trials += 1
        lim = np.asarray(models.coil.limit_temperature_c(base.q_coil_eq_kw, base.t_room_c, base.rh_pct).t_lim_c)
        t_avg = t0 + rise
        t_out = np.maximum(tes.operating_outlet_c(t0, t_avg), t0 if tes.start_floor else -np.inf)
        end = float(tes.end_check_c(t0, t_avg[-1], lr))
        return bool(np.all(t_out <= lim)) and max(end, t0) <= T_END_MAX_C

    lo, hi = T0_MIN_C, T0_MAX_C
    if feasible(hi):
        return hi, trials
    if not feasible(lo):
        return float("nan"), trials
    while hi - lo > tol and trials < max_iter:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if feasible(mid) else (lo, mid)
    return lo, trials

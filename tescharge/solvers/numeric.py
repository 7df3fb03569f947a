"""The baselines: the fixed mode's closed form and the paper's bisection (forward simulation and the coil check
at every step; in shaping mode each trial charge solves the inner feasibility problem)."""
from __future__ import annotations

import time

import numpy as np

from ..errors import InputError
from ..formulation.fixed import closed_form_t0, evaluate
from ..formulation.problem import T0_MAX_C, T0_MIN_C, mode_spec
from .result import Result, SolveInfo
from .verify import FEASIBILITY_TOL_K, finish_numeric, infeasible_numeric, scenarios_of


def solve_closed_form(profiles, *, mode, settings, backoffs, **options) -> Result:
    """``T0* = min_k T0_k`` (each step's largest charge) and the other limits (fixed, robust: min over scenarios)."""
    if not mode_spec(mode).closed_form:
        raise InputError("solve: the closed form exists for the fixed and robust modes only (shaping's duty "
                         "schedule is a decision); use method='ipopt' or 'bisection'")
    t_start = time.perf_counter()
    t0 = min(closed_form_t0(pr, settings=settings, backoffs=backoffs)[0] for pr in scenarios_of(profiles))
    info = SolveInfo(solve_s=time.perf_counter() - t_start, solver="closed form", solver_version="tescharge",
                     options=dict(options), stats={"t0_unbounded_c": float(t0)})
    return finish_numeric(profiles, t0, mode=mode, method="closed-form", settings=settings, backoffs=backoffs,
                          message="closed form", info=info)


class SimulationTrials:
    """Bisection's trial in the fixed and robust modes: a forward simulation of every scenario's tank and the
    checks (the loads, air states and coil limits, which do not depend on the charge, are derived once; the
    paper's workflow with the coil model inverted at every trial is :func:`paper_style_bisection`)."""

    inner = "forward simulation"

    def __init__(self, profiles, mode, settings, backoffs):
        self.profiles, self.mode, self.settings, self.backoffs = profiles, mode, settings, backoffs
        self.derived = [(pr, pr.derived(settings, backoffs)) for pr in scenarios_of(profiles)]
        self.iterations = self.failures = 0

    def feasible(self, t0: float) -> bool:
        return all(evaluate(pr, t0, derived=d)["violation_k"] <= 0.0 for pr, d in self.derived)

    def done(self, t0: float, message: str, info: SolveInfo) -> Result:
        return finish_numeric(self.profiles, t0, mode=self.mode, method="bisection", settings=self.settings,
                              backoffs=self.backoffs, message=message, info=info)

    def none(self, t0_min: float, info: SolveInfo) -> Result:
        return infeasible_numeric(self.profiles, mode=self.mode, method="bisection", settings=self.settings,
                                  backoffs=self.backoffs, message="the lower bound fails a check", info=info)


class FeasibilityTrials:
    """Bisection's trial in shaping mode: the inner feasibility problem (Ipopt: the least worst violation over the
    duty schedules at that charge, :func:`tescharge.solvers.nlp.shaping_feasibility`), warm from the previous
    feasible trial's duty schedule."""

    inner = "Ipopt feasibility NLP per trial"

    def __init__(self, profiles, mode, settings, backoffs):
        from .nlp import feasibility_problem

        self.first = scenarios_of(profiles)[0]
        self.profiles, self.mode, self.settings = profiles, mode, settings
        self.problem = feasibility_problem(self.first)
        self.x = None
        self.iterations = self.failures = 0

    def feasible(self, t0: float) -> bool:
        from .nlp import shaping_feasibility

        s_star, sol, st, _ = shaping_feasibility(self.profiles, t0, self.settings, x0=self.x, problem=self.problem)
        self.iterations += int(st.get("iter_count", 0))
        if not st.get("success"):
            self.failures += 1
            return False
        if s_star <= FEASIBILITY_TOL_K:
            self.x = sol["x"]
            return True
        return False

    def done(self, t0: float, message: str, info: SolveInfo) -> Result:
        from .nlp import shaping_result

        return shaping_result(self.profiles, t0, self.x, self.settings, message=message, mode=self.mode,
                              method="bisection", info=info)

    def none(self, t0_min: float, info: SolveInfo) -> Result:
        from .nlp import certify_shaping_infeasible

        return certify_shaping_infeasible(self.first, self.settings, "bisection: the lower bound fails", "bisection",
                                          info)


BISECTION_TRIALS = {"fixed": SimulationTrials, "robust": SimulationTrials, "shaping": FeasibilityTrials}
"""The trial of every mode."""


def solve_bisection(profiles, *, mode, settings, backoffs, tol: float = 1e-4, max_iter: int = 100,
                    **options) -> Result:
    """Bisection on ``T0`` until the bracket is narrower than ``tol`` [K]; the feasible end is returned.

    Fixed and robust modes: each trial is a forward simulation of every scenario's tank
    (:class:`SimulationTrials`). Shaping: each trial solves the inner feasibility problem
    (:class:`FeasibilityTrials`), warm from the previous trial's duty schedule.
    """
    t_start = time.perf_counter()
    lo, hi = T0_MIN_C, T0_MAX_C
    n = 0
    trials = BISECTION_TRIALS[mode](profiles, mode, settings, backoffs)

    def feasible(t0):
        nonlocal n
        n += 1
        return trials.feasible(t0)

    def info(bracket) -> SolveInfo:
        return SolveInfo(iterations=n, solve_s=time.perf_counter() - t_start, solver="bisection",
                         solver_version="tescharge", options={"tol": tol, "max_iter": max_iter, **options},
                         stats={"bracket_c": bracket, "inner_iterations": trials.iterations,
                                "inner_failures": trials.failures, "inner": trials.inner})

    if feasible(hi):
        return trials.done(hi, "the upper bound 13 °C passes every check", info((hi, hi)))
    if not feasible(lo):
        return trials.none(lo, info((lo, lo)))
    while hi - lo > tol and n < max_iter:
        mid = 0.5 * (lo + hi)
        if feasible(mid):
            lo = mid
        else:
            hi = mid
    if hi - lo > tol:
        return Result.of(np.nan, "failed", f"bisection: bracket {hi - lo:.3g} K > tol after {n} trials", mode,
                         "bisection", info((lo, hi)))
    return trials.done(lo, f"bracket [{lo:.6f}, {hi:.6f}] °C", info((lo, hi)))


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
    rise = np.cumsum(base.q_tes_kw) * profiles.step_s / base.capacity_kj_per_k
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

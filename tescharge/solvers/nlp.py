"""The NLP methods: Ipopt (default) and CasADi's sqpmethod on one built :class:`DayAheadProblem`;
warm starts; and ``dT0*/dp`` from the NLP's parametric derivatives.

What differs between the modes lives in one class per kind of mode: :class:`CondensedNLP` (fixed,
robust: the closed form starts it, a forward simulation verifies it and certifies an infeasible day) and
:class:`ShapingNLP` (the fixed schedule's closed form starts it, a feasibility problem at 5 °C first
tells a day no duty schedule can serve, the NLP's own constraints verify the answer); :data:`NLP_MODES`
maps each mode to its class.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..errors import InputError
from ..formulation.fixed import closed_form_t0
from ..formulation.problem import (
    T0_MAX_C,
    T0_MIN_C,
    T_END_MAX_C,
    T_SCALE_K,
    DayAheadProblem,
    problem_for,
    scale_t,
    unscale_t,
)
from ..formulation.settings import Settings
from .build import nlp_solver
from .result import Result, SolveInfo
from .verify import FEASIBILITY_TOL_K, binding_of, envelope_note, finish_numeric, infeasible_result, scenarios_of

SUCCESS = {"ipopt": ("Solve_Succeeded",), "sqpmethod": ("Solve_Succeeded",)}


def fixed_start_c(profiles, settings, backoffs) -> float:
    """The fixed (robust: the tightest scenario's) closed form clipped into [5, 13] °C: the NLP's start, and a
    feasible point of the shaping mode (no deviation)."""
    t0 = min(closed_form_t0(pr, settings=settings, backoffs=backoffs)[0] for pr in scenarios_of(profiles))
    return _clip_start(t0)


def _clip_start(t0_c: float) -> float:
    return T0_MIN_C if not np.isfinite(t0_c) else float(min(max(t0_c, T0_MIN_C), T0_MAX_C))


def shaping_trajectory(problem: DayAheadProblem, profiles, x, p, settings: Settings):
    """Trajectory frame and end-of-day outlet of a shaping-mode point ``x``."""
    out = problem.outputs(x, p)
    tes = problem.models.tes
    t0 = float(unscale_t(x[0]))
    t_avg = np.concatenate([[t0], unscale_t(x[problem.x_blocks["t_tank_0"]])])
    g = np.asarray(tes.operating_outlet_c(t0, t_avg[1:]), float)
    t_out = np.maximum(g, t0) if tes.start_floor else g
    t_fixed = profiles.t_room_c + settings.oa_bias_k * profiles.dt_room_dbias
    q_fixed = settings.load_scale * (profiles.q_req_kw + settings.oa_bias_k * profiles.dq_dbias_kw_k)
    from ..formulation.profiles import in_envelope

    traj = pd.DataFrame({
        "time": profiles.times, "q_tes_kw": out["q_tes_kw"], "t_avg_start_c": t_avg[:-1], "t_avg_c": t_avg[1:],
        "t_out_model_c": g, "t_out_c": t_out, "t_lim_c": out["t_lim_c"], "slack_k": out["t_lim_c"] - t_out,
        "t_room_c": out["t_room_c"], "t_set_c": profiles.t_set_c, "rh_pct": out["rh_pct"],
        "q_req_kw": out["q_req_kw"], "q_coil_kw": out["q_req_kw"] / settings.shr, "q_coil_eq_kw": out["q_coil_eq_kw"],
        "coil_in_envelope": in_envelope(problem.models, out["q_coil_eq_kw"], out["t_coil_in_c"], out["rh_coil_in_pct"]),
        "t_room_lo_c": np.minimum(profiles.t_set_c - settings.comfort_lower_k, t_fixed),
        "t_room_hi_c": np.maximum(profiles.t_set_c + settings.comfort_upper_k, t_fixed),
        "t_room_fixed_c": t_fixed, "q_req_fixed_kw": q_fixed})
    end = float(tes.end_check_c(t0, t_avg[-1], float(np.mean(out["q_tes_kw"]))))
    end = max(end, t0) if tes.start_floor else end
    return traj, end


def run_nlp(problem: DayAheadProblem, p, x0, *, lbx=None, ubx=None, warm=None):
    """One call of the problem's solver from the full-form point ``x0``; returns ``(solution, stats, seconds)``
    (:meth:`tescharge.solvers.build.NLPSolver.solve`). ``lbx``/``ubx``: full-form bounds whose ``T0`` entry is
    fixed (the feasibility problem's trial); ``warm``: a previous ``Result.solution`` of this problem."""
    t0_fixed = None
    if lbx is not None or ubx is not None:
        lo = problem.lbx[0] if lbx is None else lbx[0]
        hi = problem.ubx[0] if ubx is None else ubx[0]
        if lo != hi:
            raise InputError("run_nlp: only a fixed charge (lbx[0] == ubx[0]) may be set")
        t0_fixed = float(lo)
    return nlp_solver(problem).solve(p, x0, t0_fixed=t0_fixed, warm=warm)


def feasibility_problem(profiles) -> DayAheadProblem:
    """The shaping mode's inner feasibility problem of the day's horizon and submodels (cached)."""
    return problem_for("shaping", profiles.n_steps, profiles.step_s, profiles.models, feasibility=True)


def shaping_feasibility(profiles, t0_c: float, settings: Settings, *, x0=None, problem=None):
    """The shaping mode's inner feasibility problem at a fixed charge: the least worst violation ``s*`` [K] over
    the duty schedules (Ipopt). Returns ``(s_star, sol, stats, seconds)``; feasible iff ``s* <= 0``."""
    prob = problem or feasibility_problem(profiles)
    p = prob.parameters(profiles, settings)
    if x0 is None:
        x0 = prob.initial_guess(profiles, t0_c, settings)
        x0[prob.x_blocks["slack"]] = max(0.0, prob.violation(x0, p)) + 1.0
    else:
        x0 = np.array(x0, float)
        x0[0] = scale_t(t0_c)
    sol, st, dt = nlp_solver(prob).solve(p, x0, t0_fixed=float(scale_t(t0_c)))
    return float(sol["x"][prob.x_blocks["slack"]][0]), sol, st, dt


def start_point(problem: DayAheadProblem, profiles, x0, settings: Settings, backoffs):
    """``(T0 guess [°C], scaled start vector)`` for ``x0`` = "closed-form" (the fixed closed form, clipped),
    "midpoint" (9 °C) or a temperature [°C]; the states follow by forward simulation without deviations."""
    if x0 == "closed-form":
        guess = fixed_start_c(profiles, settings, backoffs)
    elif x0 == "midpoint":
        guess = 0.5 * (T0_MIN_C + T0_MAX_C)
    else:
        guess = float(x0)
    return guess, problem.initial_guess(profiles, guess, settings, backoffs)


@dataclass
class _Day:
    """One NLP solve's inputs and its running record."""

    profiles: object
    first: object
    problem: DayAheadProblem
    settings: Settings
    backoffs: object
    method: str
    x0: object
    options: dict
    p: np.ndarray
    t_start: float
    build_s: float
    cf_c: float | None = None
    guess: float = np.nan
    guess_x: np.ndarray | None = None
    warm: dict | None = None

    def info(self, st: dict, *, stats: dict, solution: dict | None = None) -> SolveInfo:
        solver = nlp_solver(self.problem)
        return SolveInfo(iterations=int(st.get("iter_count", 0)), build_s=self.build_s,
                         solve_s=time.perf_counter() - self.t_start, solver=self.method, solver_version=solver.version,
                         options={**solver.run_options(self.warm is not None), "x0": self.x0, **self.options},
                         stats=stats, solution=solution or {})


class CondensedNLP:
    """Fixed and robust modes: the charge is the only decision. Started from the closed form (of the tightest
    scenario), verified by forward simulation; a failed solve is certified infeasible by the simulation at 5 °C
    when Ipopt says so or the closed form lies below 5 °C."""

    def start(self, day: _Day) -> None:
        day.guess, day.guess_x = start_point(day.problem, day.profiles, day.x0, day.settings, day.backoffs)

    def prepare(self, day: _Day) -> Result | None:
        return None

    def warm(self, day: _Day, solution: dict) -> None:
        """A warm start: this day's own start (the closed form, the optimum itself in the fixed mode) with the previous
        solution's multipliers: fewer iterations over a season than a cold start or a start from the previous day's
        primal point (``experiments/solver_speed.py`` reports the warm/cold ratio)."""
        self.start(day)
        ws = solution["solver"]
        day.warm = {"solver": {"x": nlp_solver(day.problem).form.to_solver(day.guess_x), "lam_x": ws["lam_x"],
                               "lam_g": ws["lam_g"]}}

    def accept(self, problem, profiles, t0_c: float, x, *, method: str, settings, backoffs, message: str,
               info: SolveInfo) -> Result:
        """A converged solve's Result: ``t0_c`` verified by forward simulation of every scenario."""
        return finish_numeric(profiles, t0_c, mode=problem.mode, method=method, settings=settings, backoffs=backoffs,
                              message=message, info=info)

    def certify(self, problem, profiles, *, method: str, settings, backoffs, message: str,
                info: SolveInfo) -> Result | None:
        """The infeasible Result when the forward simulation at 5 °C misses a check, else None."""
        from .verify import infeasible_numeric

        res = infeasible_numeric(profiles, mode=problem.mode, method=method, settings=settings, backoffs=backoffs,
                                 message=message, info=info)
        return res if res.status == "infeasible" else None

    def conclude(self, day: _Day, ok: bool, ret: str, info: SolveInfo, sol: dict) -> Result:
        t0 = info.stats["t0_last_iterate_c"]
        kw = dict(method=day.method, settings=day.settings, backoffs=day.backoffs, message=f"{day.method}: {ret}",
                  info=info)
        if ok:
            return self.accept(day.problem, day.profiles, t0, sol["x"], **kw)
        if ret == "Infeasible_Problem_Detected" or fixed_start_c(day.profiles, day.settings, day.backoffs) == T0_MIN_C:
            res = self.certify(day.problem, day.profiles, **kw)
            if res is not None:
                return res
        return failed_result(day.problem.mode, day.method, f"{day.method}: {ret}", t0, info)


class ShapingNLP:
    """Shaping mode: the duty and the room are decisions. Started from the fixed schedule's closed form (a
    feasible point); a day the fixed schedule cannot serve even from 5 °C is first asked whether any duty
    schedule can (the feasibility problem at 5 °C: if none, the day is infeasible without the optimisation, if
    one can, the optimisation starts from it); the answer is verified with the NLP's own constraints."""

    def start(self, day: _Day) -> None:
        day.cf_c = closed_form_t0(day.first, settings=day.settings)[0]
        start = _clip_start(day.cf_c) if day.x0 == "closed-form" else day.x0
        day.guess, day.guess_x = start_point(day.problem, day.profiles, start, day.settings, None)

    def warm(self, day: _Day, solution: dict) -> None:
        """A warm start from the previous solution's primal and dual values (with the shaping mode's warm options,
        :data:`~tescharge.solvers.build.WARM_DUTY_IPOPT_OPTIONS`). Another day's duty schedule is about as good a start as
        this day's own fixed trajectory; the pushes keep the warm start from being slower than a cold one
        (``experiments/solver_speed.py`` reports the warm/cold ratio over a season)."""
        day.warm = solution
        day.guess_x = np.array(solution["x"], float)
        day.guess = float(unscale_t(day.guess_x[0]))

    def prepare(self, day: _Day) -> Result | None:
        if day.cf_c is None:
            day.cf_c = closed_form_t0(day.first, settings=day.settings)[0]
        if day.cf_c >= T0_MIN_C - FEASIBILITY_TOL_K:
            return None
        # (Ipopt on its own runs such a day to its iteration limit before it gives up)
        phase1 = shaping_feasibility(day.first, T0_MIN_C, day.settings)
        s_star, sol1, st1, _ = phase1
        if st1.get("success") and s_star > FEASIBILITY_TOL_K:
            day.warm = None  # the optimisation is not run
            info = day.info(st1, stats={"phase1_iterations": int(st1.get("iter_count", 0)), "phase1_s_star_k": s_star})
            return certify_shaping_infeasible(day.first, day.settings, f"{day.method}: not solved", day.method, info,
                                              phase1=phase1)
        if st1.get("success"):
            feas = feasibility_problem(day.first)
            guess_x = day.problem.initial_guess(day.profiles, T0_MIN_C, day.settings)
            for name in ("t_tank_0", "dx", "dq"):
                guess_x[day.problem.x_blocks[name]] = sol1["x"][feas.x_blocks[name]]
            day.guess, day.guess_x = T0_MIN_C, guess_x
            day.warm = None  # a feasible point of this day beats another day's solution
        return None

    def accept(self, problem, profiles, t0_c: float, x, *, method: str, settings, backoffs, message: str,
               info: SolveInfo) -> Result:
        """A converged solve's Result: the point ``x`` checked against the NLP's own constraints."""
        return shaping_result(scenarios_of(profiles)[0], t0_c, x, settings, message=message, method=method,
                              problem=problem, info=info)

    def certify(self, problem, profiles, *, method: str, settings, backoffs, message: str,
                info: SolveInfo) -> Result:
        """Infeasible when no duty schedule serves the day from 5 °C (the feasibility problem), else failed."""
        return certify_shaping_infeasible(scenarios_of(profiles)[0], settings, message, method, info)

    def conclude(self, day: _Day, ok: bool, ret: str, info: SolveInfo, sol: dict) -> Result:
        kw = dict(method=day.method, settings=day.settings, backoffs=None, message=f"{day.method}: {ret}", info=info)
        if ok:
            return self.accept(day.problem, day.profiles, info.stats["t0_last_iterate_c"], sol["x"], **kw)
        return self.certify(day.problem, day.profiles, **kw)


NLP_MODES = {"fixed": CondensedNLP(), "robust": CondensedNLP(), "shaping": ShapingNLP()}
"""The home of every mode: how its solves start, and how a solve's answer is accepted or certified infeasible
(the NLP methods and the SCA alike)."""


def failed_result(mode: str, method: str, message: str, t0_c: float, info: SolveInfo) -> Result:
    """The Result of a solve that neither converged nor was certified infeasible (its last iterate said, never
    presented as optimal)."""
    return Result.of(np.nan, "failed", f"{message} (last iterate T0 = {t0_c:.6f} °C, not presented as optimal)",
                     mode, method, info)


def solve_nlp(profiles, *, mode: str, method: str, settings: Settings, backoffs, problem=None, x0="closed-form",
              warm_start: Result | None = None, **options) -> Result:
    """Solve one day with an NLP method; the answer is accepted only on the solver's success and after
    verification."""
    scen = scenarios_of(profiles)
    first = scen[0]
    build_s = 0.0
    if problem is None:
        problem = problem_for(mode, first.n_steps, first.step_s, first.models, n_scenarios=len(scen), solver=method,
                              solver_options=options.pop("solver_options", None))
        build_s = problem.build_s if problem.built_now else 0.0
    elif problem.mode != mode or problem.solver_name != method:
        raise InputError(f"solve: the problem is built for mode {problem.mode!r} and solver {problem.solver_name!r}, "
                         f"not {mode!r} / {method!r}")
    home = NLP_MODES[mode]
    bo = backoffs if problem.spec.takes_backoffs else None
    p = problem.parameters(profiles, settings, bo)
    day = _Day(profiles, first, problem, settings, bo, method, x0, options, p, time.perf_counter(), build_s)
    solver = nlp_solver(problem)
    if warm_start is not None and solver.accepts_warm(warm_start.solution):
        home.warm(day, warm_start.solution)
    else:
        home.start(day)
    early = home.prepare(day)
    if early is not None:
        return early
    sol, st, _ = solver.solve(p, day.guess_x, warm=day.warm)
    ret = str(st.get("return_status"))
    stats = {k: v for k, v in st.items() if not isinstance(v, (dict, list))}
    stats["t0_last_iterate_c"] = float(unscale_t(sol["x"][0]))
    stats["x0_c"] = day.guess
    stats["warm_start"] = day.warm is not None
    info = day.info(st, stats=stats, solution={**sol, "p": p})
    ok = ret in SUCCESS[method] and bool(st.get("success", False))
    return home.conclude(day, ok, ret, info, sol)


def shaping_result(profiles, t0_c, x, settings, *, message, mode="shaping", method, problem=None,
                   info: SolveInfo | None = None, **info_fields) -> Result:
    """A verified shaping-mode Result at the point ``x`` (of the optimisation or of the feasibility problem,
    whose slack is set to 0 for the check). ``info``: how the solve went (or its fields one by one)."""
    info = SolveInfo.of(info, **info_fields)
    x = np.array(x, float)
    if problem is None:
        problem = feasibility_problem(profiles)
    if problem.feasibility:
        x[problem.x_blocks["slack"]] = 0.0
    # Ipopt may end up to its bound relaxation (1e-8 relative) beyond a bound: the answer is the bound
    x[0] = float(np.clip(x[0], scale_t(T0_MIN_C), scale_t(T0_MAX_C)))
    t0_c = float(min(max(t0_c, T0_MIN_C), T0_MAX_C))
    p = problem.parameters(profiles, settings)
    viol = problem.violation(x, p)
    traj, t_end = shaping_trajectory(problem, profiles, x, p, settings)
    t0 = float(unscale_t(x[0]))
    if viol > FEASIBILITY_TOL_K or abs(t0 - t0_c) > 1e-9:
        return Result.of(np.nan, "failed", f"{message}, but the returned point violates a constraint by {viol:.3g}",
                         mode, method, info, trajectory=traj, t_out_end_c=t_end)
    what, step, when = binding_of(traj, T_END_MAX_C - t_end, t0, profiles.models.tes.start_floor)
    return Result.of(t0, "optimal", message + envelope_note(traj, step), mode, method, info, binding=what,
                     binding_step=step, binding_time=when, t_out_end_c=t_end, trajectory=traj)


def certify_shaping_infeasible(profiles, settings, msg, method, info: SolveInfo | dict, phase1=None) -> Result:
    """Infeasible if the feasibility problem at 5 °C has ``s* > 0``; otherwise the solve failed. ``info``: how the
    solve went (a :class:`SolveInfo` or a dict of its fields); ``phase1``: that problem's solution when already
    solved."""
    info = SolveInfo.of(info)
    s_star, sol, st, _ = phase1 or shaping_feasibility(profiles, T0_MIN_C, settings)
    prob = feasibility_problem(profiles)
    traj, t_end = shaping_trajectory(prob, profiles, sol["x"], prob.parameters(profiles, settings), settings)
    if st.get("success") and s_star > FEASIBILITY_TOL_K:
        k = int(np.argmin(traj["slack_k"].to_numpy()))
        coil_short = -float(traj["slack_k"].iloc[k])
        if coil_short >= t_end - T_END_MAX_C:
            what, step, when = "coil", k, traj["time"].iloc[k]
        else:
            what, step, when = "end", None, None
        return infeasible_result(traj, what, step, when, s_star, T0_MIN_C, msg + "; least worst violation over "
                                 "the duty schedules at 5 °C", "shaping", method, info, t_out_end_c=t_end)
    return Result.of(np.nan, "failed", f"{msg} (not presented as optimal; the feasibility problem at 5 °C gives "
                     f"s* = {s_star:.3g} K, {st.get('return_status')})", "shaping", method, info)


def sensitivities(result: Result, profiles, settings: Settings | None = None, backoffs=None,
                  names=Settings.NAMES, problem: DayAheadProblem | None = None) -> dict:
    r"""``dT0*/dθ`` for the named settings from the NLP's parametric derivatives.

    At a KKT point the optimal value ``V(p) = f(x*(p))`` has ``dV/dp = ∂L/∂p = λ_g^T ∂g/∂p``
    (the envelope theorem; ``f`` does not depend on ``p``, the bounds do not either), and here
    ``V = -z0 = -(T0* - 10)/5``, so ``dT0*/dθ = -5 λ_g^T ∂g/∂θ`` — exact where the active set does
    not change, and well defined even when the primal solution is not unique (shaping's duty
    schedules), because only the multipliers enter. ``∂g/∂θ`` is CasADi's exact Jacobian of the
    constraint function; ``λ_g`` are the full form's multipliers (the solver's form maps its own back,
    :meth:`tescharge.solvers.form.SolverForm.to_full`).

    Parameters
    ----------
    result : Result
        An optimal result of an NLP method of this day (its multipliers are the expansion point).
    names : sequence of str
        Of :attr:`Settings.NAMES`.

    Returns
    -------
    dict
        name -> derivative [K per unit of the setting].
    """
    import casadi as ca

    if result.status != "optimal" or "lam_g" not in result.solution:
        raise InputError("sensitivities: need an optimal Result of an NLP method (with its multipliers)")
    unknown = [n for n in names if n not in Settings.NAMES]
    if unknown:
        raise InputError(f"sensitivities: unknown setting(s) {unknown}; known {Settings.NAMES}")
    settings = settings or Settings()
    scen = scenarios_of(profiles)
    problem = problem or problem_for(result.mode, scen[0].n_steps, scen[0].step_s, scen[0].models,
                                     n_scenarios=len(scen))
    p_val = result.solution["p"]
    if p_val.size != problem.nlp["p"].numel():
        raise InputError("sensitivities: the result was not solved on this problem")
    sl = problem.p_blocks["settings"]
    jac = problem.jacobian_g_p_fn()
    dg = jac(result.solution["x"], p_val)[:, sl]
    d = -T_SCALE_K * np.asarray(ca.mtimes(ca.DM(result.solution["lam_g"]).T, dg), float).ravel()
    return {n: float(d[Settings.NAMES.index(n)]) for n in names}

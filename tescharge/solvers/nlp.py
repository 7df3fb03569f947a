"""The NLP methods: Ipopt (default) and CasADi's sqpmethod on one built :class:`DayAheadProblem`;
warm starts; and ``dT0*/dp`` from the NLP's parametric derivatives."""
from __future__ import annotations

import time

import numpy as np
import pandas as pd

from ..errors import InputError
from ..formulation.fixed import closed_form_t0
from ..formulation.problem import (
    T0_MAX_C,
    T0_MIN_C,
    T_END_MAX_C,
    T_SCALE_K,
    WARM_IPOPT,
    DayAheadProblem,
    problem_for,
    scale_t,
    unscale_t,
)
from ..formulation.settings import Settings
from .result import Result
from .verify import FEASIBILITY_TOL_K, binding_of, envelope_note, finish_numeric, infeasible_result, scenarios_of

SUCCESS = {"ipopt": ("Solve_Succeeded",), "sqpmethod": ("Solve_Succeeded",)}


def fixed_start_c(profiles, settings, backoffs) -> float:
    """The fixed (robust: the tightest scenario's) closed form clipped into [5, 13] °C: the NLP's start, and a
    feasible point of the shaping mode (no deviation)."""
    t0 = min(closed_form_t0(pr, settings=settings, backoffs=backoffs)[0] for pr in scenarios_of(profiles))
    return T0_MIN_C if not np.isfinite(t0) else float(min(max(t0, T0_MIN_C), T0_MAX_C))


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
    """One call of the problem's solver; returns ``(sol dict of numpy, stats, seconds)``."""
    solver = problem.nlpsol(warm=warm is not None and problem.solver_name == "ipopt")
    args = dict(x0=x0, p=problem.solver_parameters(p), lbx=problem.lbx if lbx is None else lbx, ubx=problem.ubx if ubx is None else ubx,
                lbg=problem.lbg, ubg=problem.ubg)
    if warm is not None:
        args.update(lam_x0=warm["lam_x"], lam_g0=warm["lam_g"])
    t = time.perf_counter()
    with _interrupt_guard():
        sol = solver(**args)
    dt = time.perf_counter() - t
    st = solver.stats()
    return {k: np.asarray(v, float).ravel() for k, v in sol.items()}, st, dt


class _interrupt_guard:
    """Turn an interrupt during a CasADi solve into the KeyboardInterrupt it is.

    CasADi checks for Ctrl-C inside the solve (through Python's signal handlers), stops the solver and reports
    ``NonIpopt_Exception_Thrown``; the interrupt itself never reaches Python, so the failed solve would be
    answered by the fallback and stored as the day's plan. While the solve runs, a SIGINT handler records the
    interrupt; after it, the interrupt is raised. Only in the main thread (where handlers can be set)."""

    def __enter__(self):
        import signal
        import threading

        self.flag = False
        self.old = None
        if threading.current_thread() is threading.main_thread() and \
                signal.getsignal(signal.SIGINT) is signal.default_int_handler:
            def handler(signum, frame):
                self.flag = True
                raise KeyboardInterrupt

            self.old = signal.signal(signal.SIGINT, handler)
        return self

    def __exit__(self, exc_type, exc, tb):
        import signal

        if self.old is not None:
            signal.signal(signal.SIGINT, self.old)
        if self.flag and exc_type is None:
            raise KeyboardInterrupt("interrupted during a solve")
        return False


def shaping_feasibility(profiles, t0_c: float, settings: Settings, *, x0=None, problem=None):
    """The shaping mode's inner feasibility problem at a fixed charge: the least worst violation ``s*`` [K] over
    the duty schedules (Ipopt). Returns ``(s_star, sol, stats, seconds)``; feasible iff ``s* <= 0``."""
    prob = problem or problem_for("shaping", profiles.n_steps, profiles.step_s, profiles.models, feasibility=True)
    p = prob.parameters(profiles, settings)
    lbx, ubx = prob.lbx.copy(), prob.ubx.copy()
    lbx[0] = ubx[0] = scale_t(t0_c)
    if x0 is None:
        x0 = prob.initial_guess(profiles, t0_c, settings)
        x0[prob.x_blocks["slack"]] = max(0.0, prob.violation(x0, p)) + 1.0
    else:
        x0 = np.array(x0, float)
        x0[0] = scale_t(t0_c)
    sol, st, dt = run_nlp(prob, p, x0, lbx=lbx, ubx=ubx)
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
    bo = backoffs if mode == "robust" else None
    p = problem.parameters(profiles, settings, bo)
    t_start = time.perf_counter()
    # shaping: the fixed schedule's closed form, once (the start point and the phase-1 test both read it)
    cf_c = closed_form_t0(first, settings=settings)[0] if mode == "shaping" else None
    warm = None
    if warm_start is not None and warm_start.solution.get("x") is not None and \
            len(warm_start.solution["x"]) == problem.lbx.size:
        warm = warm_start.solution
        guess_x = np.array(warm["x"], float)
        guess = float(unscale_t(guess_x[0]))
    else:
        start = x0
        if x0 == "closed-form" and cf_c is not None:
            start = T0_MIN_C if not np.isfinite(cf_c) else float(min(max(cf_c, T0_MIN_C), T0_MAX_C))
        guess, guess_x = start_point(problem, profiles, start, settings, bo)
    phase1 = None
    if mode == "shaping" and cf_c < T0_MIN_C - FEASIBILITY_TOL_K:
        # The fixed schedule cannot be served even from 5 °C: first ask whether any duty schedule can
        # (the feasibility problem at 5 °C); if none, the day is infeasible without the optimisation, and if
        # one can, the optimisation starts from it (Ipopt on its own runs such a day to its iteration limit
        # before it gives up).
        phase1 = shaping_feasibility(first, T0_MIN_C, settings)
        s_star, sol1, st1, _ = phase1
        if st1.get("success") and s_star > FEASIBILITY_TOL_K:
            return certify_shaping_infeasible(first, settings, f"{method}: not solved", method, {
                "iterations": int(st1.get("iter_count", 0)), "build_s": build_s,
                "solve_s": time.perf_counter() - t_start, "solver": method, "solver_version": problem.solver_version,
                "options": {**problem.options, "x0": x0, **options},
                "stats": {"phase1_iterations": int(st1.get("iter_count", 0)), "phase1_s_star_k": s_star}},
                phase1=phase1)
        if st1.get("success"):
            feas = problem_for("shaping", first.n_steps, first.step_s, first.models, feasibility=True)
            guess_x = problem.initial_guess(profiles, T0_MIN_C, settings)
            for name in ("t_tank_0", "dx", "dq"):
                guess_x[problem.x_blocks[name]] = sol1["x"][feas.x_blocks[name]]
            guess, warm = T0_MIN_C, None  # a feasible point of this day beats another day's solution
    sol, st, _ = run_nlp(problem, p, guess_x, warm=warm)
    solve_s = time.perf_counter() - t_start
    ret = str(st.get("return_status"))
    stats = {k: v for k, v in st.items() if not isinstance(v, (dict, list))}
    stats["t0_last_iterate_c"] = float(unscale_t(sol["x"][0]))
    stats["x0_c"] = guess
    stats["warm_start"] = warm is not None
    common = dict(iterations=int(st.get("iter_count", 0)), build_s=build_s, solve_s=solve_s, solver=method,
                  solver_version=problem.solver_version,
                  options={**problem.options, **(WARM_IPOPT if warm is not None else {}), "x0": x0, **options},
                  stats=stats, solution={"x": sol["x"], "lam_g": sol["lam_g"], "lam_x": sol["lam_x"], "p": p})
    ok = ret in SUCCESS[method] and bool(st.get("success", False))
    if mode != "shaping":
        if ok:
            return finish_numeric(profiles, stats["t0_last_iterate_c"], mode=mode, method=method, settings=settings,
                                  backoffs=bo, message=f"{method}: {ret}", **common)
        if ret == "Infeasible_Problem_Detected" or fixed_start_c(profiles, settings, bo) == T0_MIN_C:
            from .verify import infeasible_numeric

            res = infeasible_numeric(profiles, mode=mode, method=method, settings=settings, backoffs=bo,
                                     message=f"{method}: {ret}", **common)
            if res.status == "infeasible":
                return res
        return Result(np.nan, "failed", f"{method}: {ret} (last iterate T0 = {stats['t0_last_iterate_c']:.6f} °C, "
                      "not presented as optimal)", mode, **{**common, "method": method})
    # shaping: verify with the NLP's own constraints at the returned point
    if ok:
        return shaping_result(first, stats["t0_last_iterate_c"], sol["x"], settings, message=f"{method}: {ret}",
                              mode=mode, method=method, problem=problem, **common)
    return certify_shaping_infeasible(first, settings, f"{method}: {ret}", method, common)


def shaping_result(profiles, t0_c, x, settings, *, message, mode="shaping", method, problem=None, **common) -> Result:
    """A verified shaping-mode Result at the point ``x`` (of the optimisation or of the feasibility problem,
    whose slack is set to 0 for the check)."""
    x = np.array(x, float)
    if problem is None:
        problem = problem_for("shaping", profiles.n_steps, profiles.step_s, profiles.models, feasibility=True)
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
        return Result(np.nan, "failed", f"{message}, but the returned point violates a constraint by {viol:.3g}",
                      mode, method, trajectory=traj, t_out_end_c=t_end, **common)
    what, step, when = binding_of(traj, T_END_MAX_C - t_end, t0, profiles.models.tes.start_floor)
    return Result(t0, "optimal", message + envelope_note(traj, step), mode, method, binding=what,
                  binding_step=step, binding_time=when, t_out_end_c=t_end, trajectory=traj, **common)


def certify_shaping_infeasible(profiles, settings, msg, method, common, phase1=None) -> Result:
    """Infeasible if the feasibility problem at 5 °C has ``s* > 0``; otherwise the solve failed. ``phase1``: that
    problem's solution when already solved."""
    s_star, sol, st, _ = phase1 or shaping_feasibility(profiles, T0_MIN_C, settings)
    prob = problem_for("shaping", profiles.n_steps, profiles.step_s, profiles.models, feasibility=True)
    traj, t_end = shaping_trajectory(prob, profiles, sol["x"], prob.parameters(profiles, settings), settings)
    if st.get("success") and s_star > FEASIBILITY_TOL_K:
        k = int(np.argmin(traj["slack_k"].to_numpy()))
        coil_short = -float(traj["slack_k"].iloc[k])
        if coil_short >= t_end - T_END_MAX_C:
            what, step, when = "coil", k, traj["time"].iloc[k]
        else:
            what, step, when = "end", None, None
        return infeasible_result(traj, what, step, when, s_star, T0_MIN_C, msg + "; least worst violation over "
                                 "the duty schedules at 5 °C", "shaping", method, t_out_end_c=t_end, **common)
    return Result(np.nan, "failed", f"{msg} (not presented as optimal; the feasibility problem at 5 °C gives "
                  f"s* = {s_star:.3g} K, {st.get('return_status')})", "shaping", method, **common)


def sensitivities(result: Result, profiles, settings: Settings | None = None, backoffs=None,
                  names=Settings.NAMES, problem: DayAheadProblem | None = None) -> dict:
    r"""``dT0*/dθ`` for the named settings from the NLP's parametric derivatives.

    At a KKT point the optimal value ``V(p) = f(x*(p))`` has ``dV/dp = ∂L/∂p = λ_g^T ∂g/∂p``
    (the envelope theorem; ``f`` does not depend on ``p``, the bounds do not either), and here
    ``V = -z0 = -(T0* - 10)/5``, so ``dT0*/dθ = -5 λ_g^T ∂g/∂θ`` — exact where the active set does
    not change, and well defined even when the primal solution is not unique (shaping's duty
    schedules), because only the multipliers enter. ``∂g/∂θ`` is CasADi's exact Jacobian of the
    constraint function.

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

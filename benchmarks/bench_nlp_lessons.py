"""The NLP design choices checked on the real surrogates: initial guess, warm starts, duty scaling, Opti,
the barrier update, condensing, and where a fixed-mode solve spends its time.

Prints, from one run, medians over the days (and over repeats per day) of Ipopt iterations and
solve time for:

* the initial guess: the closed form's forward simulation vs the 5..13 °C midpoint;
* the previous day's primal-dual point (warm start) vs a cold start, day after day;
* the shaping mode's duty decisions scaled to 100 kW units vs unscaled kW;
* CasADi's ``Opti`` stack (tank states as variables, the recursion as equalities) vs the raw, condensed
  ``nlpsol`` of the fixed mode;
* Ipopt's monotone vs adaptive barrier update (fixed and shaping);
* the fixed mode condensed (T0 the only variable) vs with the tank states as variables;
* a fixed-mode Ipopt call split into its fixed cost (``max_iter=0``) and its cost per iteration;
* the shaping mode's solver form (every check a row, or the duty bound and the comfort band as bounds and
  two-sided rows) and its functions interpreted or compiled (:mod:`tescharge.solvers.jit`), days interleaved;
* the shaping NLP's coil limit as CasADi's B-spline node or as the active cell's polynomial
  (``SmoothCoilLimit.casadi_function``), interpreted and compiled, days interleaved.

    python benchmarks/bench_nlp_lessons.py [--days 8] [--repeats 5]
"""
from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from tescharge.formulation import closed_form_t0, day_profiles
from tescharge.formulation import problem as problem_mod
from tescharge.planning.calibration import calibrated_submodels
from tescharge.planning.datasets import emulated_season
from tescharge.solvers import solve
from tescharge.solvers.build import IPOPT_OPTIONS, configure_solver, nlp_solver
from tescharge.surrogates.data import bas_view, operating_days, select_days


def _days(frame, n):
    days = [d for d in operating_days(frame) if d.month == 8]
    return days[:: max(1, len(days) // n)][:n]


def _med(xs):
    return statistics.median(xs)


def _timed(fn, repeats):
    out, ts = None, []
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t)
    return out, _med(ts)


def opti_fixed(prof, models):
    """The fixed mode through ``casadi.Opti`` (bounds become constraints there), built once; returns a solver
    callable taking the day's coil limit and discharge."""
    import casadi as ca

    from tescharge.formulation.problem import T_END_MAX_C

    n, tes = prof.n_steps, models.tes
    opti = ca.Opti()
    z = opti.variable(n + 1)
    q = opti.parameter(n)
    lim = opti.parameter(n)
    t = 10.0 + 5.0 * z
    cap = tes.capacity_kj_per_k_
    opti.minimize(-z[0])
    opti.subject_to(z[1:] - z[:-1] - q * (prof.step_s / (cap * 5.0)) == 0)
    y0, y = ca.SX.sym("t0"), ca.SX.sym("t")
    g = ca.Function("g", [y0, y], [tes.operating_outlet_c(y0, y)]).map(n)
    opti.subject_to(g(ca.repmat(t[0], 1, n), t[1:].T).T <= lim)
    if tes.start_floor:
        opti.subject_to(t[0] <= lim)
    opti.subject_to(tes.end_check_c(t[0], t[n], ca.sum1(q) / n) <= T_END_MAX_C)
    opti.subject_to(opti.bounded(-1.0, z[0], 0.6))
    opti.solver("ipopt", {"print_time": False}, {**IPOPT_OPTIONS})

    def run(d, x0):
        opti.set_value(q, d.q_tes_kw)
        opti.set_value(lim, d.t_lim_c)
        opti.set_initial(z, x0)
        sol = opti.solve()
        return float(10 + 5 * sol.value(z[0])), int(sol.stats()["iter_count"])

    return run


def _shaping_problem(first, models, name, jit, *, form_options=None, coil_form=None):
    """A shaping problem of its own, its functions compiled or not (``jit``), solved once on ``first``."""
    prob = problem_mod.DayAheadProblem("shaping", first.n_steps, first.step_s, models, coil_form=coil_form)
    ns = configure_solver(prob, form_options=form_options, use_jit=jit)
    solve(first, prob, mode="shaping")
    if jit and ns.compiled(wait=True) is None:
        print(f"   {name}: no compiled functions here (no compiler?): interpreted")
    return prob


def _interleaved(probs, profs, repeats):
    """Per problem, per day (days outermost, problems interleaved): median ``solve_s``, iterations, the NLP's
    functions per iteration [s] and ``T0``."""
    rec = {name: {"t": [], "it": [], "fun": [], "t0": []} for name in probs}
    for p in profs:
        for name, prob in probs.items():
            rs = [solve(p, prob, mode="shaping") for _ in range(repeats)]
            r = rs[-1]
            rec[name]["t"].append(_med([x.solve_s for x in rs]))
            rec[name]["it"].append(r.iterations)
            rec[name]["fun"].append(sum(v for k, v in r.stats.items() if k.startswith("t_wall_nlp_")) / max(r.iterations, 1))
            rec[name]["t0"].append(r.t0_c)
    return rec


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--days", type=int, default=8)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)
    models = calibrated_submodels()
    frame = bas_view(emulated_season())
    days = _days(frame, args.days)
    profs = [day_profiles(models, select_days(frame, str(d), str(d))) for d in days]
    print(f"{len(profs)} August operating days, N = {profs[0].n_steps}, Δt = {profs[0].step_s:g} s, "
          f"{args.repeats} repeats per figure (medians)")
    for p in profs[:1]:  # build the problems and warm caches outside the timings
        solve(p), solve(p, mode="shaping")

    print("\n1. initial guess (Ipopt, fixed and shaping)")
    for mode in ("fixed", "shaping"):
        for x0 in ("closed-form", "midpoint"):
            its, ts = [], []
            for p in profs:
                r, t = _timed(lambda p=p, mode=mode, x0=x0: solve(p, mode=mode, x0=x0), args.repeats)
                its.append(r.iterations)
                ts.append(t)
            print(f"   {mode:8s} x0={x0:12s} iterations {_med(its):5.1f}   solve {_med(ts) * 1e3:7.2f} ms")

    print("\n2. warm start from the previous day's primal-dual point vs cold (day after day)")
    for mode in ("fixed", "shaping"):
        cold_i, warm_i, cold_t, warm_t = [], [], [], []
        prev = solve(profs[0], mode=mode)
        for p in profs[1:]:
            rc, tc = _timed(lambda p=p, mode=mode: solve(p, mode=mode), args.repeats)
            rw, tw = _timed(lambda p=p, prev=prev, mode=mode: solve(p, mode=mode, warm_start=prev), args.repeats)
            assert abs(rc.t0_c - rw.t0_c) < 1e-6 or rc.status != "optimal"
            cold_i.append(rc.iterations)
            warm_i.append(rw.iterations)
            cold_t.append(tc)
            warm_t.append(tw)
            prev = rc
        print(f"   {mode:8s} cold: {_med(cold_i):5.1f} it {_med(cold_t) * 1e3:7.2f} ms   warm: {_med(warm_i):5.1f} it "
              f"{_med(warm_t) * 1e3:7.2f} ms   ratio cold/warm time {_med(cold_t) / _med(warm_t):4.2f}")

    print("\n3. shaping: duty decisions in 100 kW units vs kW")
    for scale in (100.0, 1.0):
        saved = problem_mod.Q_SCALE_KW
        problem_mod.Q_SCALE_KW = scale
        try:
            prob = problem_mod.DayAheadProblem("shaping", profs[0].n_steps, profs[0].step_s, models)
            its, ts, t0s = [], [], []
            for p in profs:
                r, t = _timed(lambda p=p, prob=prob: solve(p, prob, mode="shaping"), max(1, args.repeats // 2))
                its.append(r.iterations)
                ts.append(t)
                t0s.append(r.t0_c)
        finally:
            problem_mod.Q_SCALE_KW = saved
        print(f"   unit {scale:5.0f} kW: iterations {_med(its):5.1f}   solve {_med(ts) * 1e3:7.2f} ms   "
              f"mean T0* {np.nanmean(t0s):.6f} °C")

    print("\n4. fixed mode: casadi.Opti vs the raw nlpsol (same constraints, Ipopt, same options; the solver call")
    print("   alone, from the same start)")
    run = opti_fixed(profs[0], models)
    prob = problem_mod.problem_for("fixed", profs[0].n_steps, profs[0].step_s, models)
    raw = prob.nlpsol()
    form = nlp_solver(prob).form
    raw_t, opti_t, diffs = [], [], []
    for p in profs:
        d = p.derived()
        t0_guess = min(max(closed_form_t0(p)[0], 5.0), 13.0)
        x0 = problem_mod.scale_t(t0_guess + np.concatenate([[0.0], np.cumsum(d.q_tes_kw) * p.step_s / d.capacity_kj_per_k]))
        sp = form.parameters(prob.parameters(p))
        bounds = dict(zip(("lbx", "ubx", "lbg", "ubg"), form.bounds(prob.parameters(p))))
        xr = form.to_solver(prob.initial_guess(p, t0_guess))
        sol, t = _timed(lambda sp=sp, xr=xr, b=bounds: raw(x0=xr, p=sp, **b), args.repeats)
        if not raw.stats()["success"]:  # an infeasible day: Opti raises there
            continue
        (t0, _), to = _timed(lambda d=d, x0=x0: run(d, x0), args.repeats)
        raw_t.append(t)
        opti_t.append(to)
        diffs.append(abs(t0 - float(problem_mod.unscale_t(float(sol["x"][0])))))
    print(f"   raw nlpsol {_med(raw_t) * 1e3:7.2f} ms   Opti {_med(opti_t) * 1e3:7.2f} ms   "
          f"Opti/raw {_med(opti_t) / _med(raw_t):4.2f}   max |ΔT0*| {max(diffs):.2e} K")

    print("\n5. Ipopt's barrier update: monotone vs adaptive (Ipopt only, from the closed-form start)")
    for mode in ("fixed", "shaping"):
        for strategy in ("monotone", "adaptive"):
            prob = problem_mod.DayAheadProblem(mode, profs[0].n_steps, profs[0].step_s, models,
                                               solver_options={"mu_strategy": strategy})
            its, ts = [], []
            for p in profs:
                r, t = _timed(lambda p=p, prob=prob, mode=mode: solve(p, prob, mode=mode), max(1, args.repeats // 2))
                its.append(r.iterations)
                ts.append(r.solve_s)
            print(f"   {mode:8s} {strategy:9s} iterations {_med(its):5.1f}   solve {_med(ts) * 1e3:7.2f} ms")

    print("\n6. fixed mode condensed (T0 the only variable) vs the tank states as variables")
    for condensed in (True, False):
        prob = problem_mod.DayAheadProblem("fixed", profs[0].n_steps, profs[0].step_s, models, condensed=condensed)
        its, ts = [], []
        for p in profs:
            rs = [solve(p, prob) for _ in range(args.repeats + 1)][1:]
            its.append(rs[0].iterations)
            ts.append(_med([r.solve_s for r in rs]))
        print(f"   condensed={condensed!s:5s} iterations {_med(its):5.1f}   solve {_med(ts) * 1e3:7.2f} ms")

    print("\n7. one fixed-mode Ipopt call: fixed cost (max_iter=0) and cost per iteration (the solver call alone)")
    import casadi as ca

    prob = problem_mod.problem_for("fixed", profs[0].n_steps, profs[0].step_s, models)
    p = profs[0]
    ns = nlp_solver(prob)
    sp = ns.form.parameters(prob.parameters(p))
    x0 = ns.form.to_solver(prob.initial_guess(p, min(max(closed_form_t0(p)[0], 5.0), 13.0)))
    zero = ca.nlpsol("zero", "ipopt", ns.form.nlp, {"ipopt": {**ns.options, "max_iter": 0},
                                                    "print_time": False, "expand": ns.form.expand})
    full = prob.nlpsol()
    bounds = dict(zip(("lbx", "ubx", "lbg", "ubg"), ns.form.bounds(prob.parameters(p))))
    _, t_zero = _timed(lambda: zero(x0=x0, p=sp, **bounds), 5 * args.repeats)
    _, t_full = _timed(lambda: full(x0=x0, p=sp, **bounds), 5 * args.repeats)
    st = full.stats()
    n_it = st["iter_count"]
    t_fun = sum(v for k, v in st.items() if k.startswith("t_wall_nlp_"))
    print(f"   {p.date}: full {t_full * 1e3:.2f} ms in {n_it} iterations; fixed cost {t_zero * 1e3:.2f} ms; "
          f"{(t_full - t_zero) / max(n_it, 1) * 1e3:.2f} ms per iteration, of which the NLP's functions "
          f"{t_fun / max(n_it, 1) * 1e3:.2f} ms")

    print("\n8. shaping: the solver's form and its functions, days interleaved (Ipopt's own split per iteration)")
    variants = {"rows, interpreted": ({"simple_bounds": False, "pair_rows": False}, False),
                "bounds, interpreted": ({}, False), "rows, compiled": ({"simple_bounds": False, "pair_rows": False}, True),
                "bounds, compiled": ({}, True)}
    probs = {name: _shaping_problem(profs[0], models, name, jit, form_options=form)
             for name, (form, jit) in variants.items()}
    rec = _interleaved(probs, profs, max(1, args.repeats // 2))
    for name, r in rec.items():
        kkt = nlp_solver(probs[name]).form
        print(f"   {name:20s} rows {kkt.ng:5d}  iterations {_med(r['it']):5.1f}   solve {_med(r['t']) * 1e3:7.2f} ms   "
              f"functions per iteration {_med(r['fun']) * 1e3:5.2f} ms")

    print("\n9. shaping: the coil limit as CasADi's B-spline node or the active cell's polynomial, days interleaved")
    forms = {f"{form}, {'compiled' if jit else 'interpreted'}": (form, jit)
             for jit in (False, True) for form in ("bspline", "cells")}
    probs = {name: _shaping_problem(profs[0], models, name, jit, coil_form=form) for name, (form, jit) in forms.items()}
    rec = _interleaved(probs, profs, max(1, args.repeats // 2))
    ref = np.array(rec["bspline, interpreted"]["t0"], float)
    for name, r in rec.items():
        dt0 = np.nanmax(np.abs(np.array(r["t0"], float) - ref))
        print(f"   {name:22s} iterations {_med(r['it']):5.1f}   solve {_med(r['t']) * 1e3:7.2f} ms   "
              f"functions per iteration {_med(r['fun']) * 1e3:5.2f} ms   max |ΔT0*| vs the node {dt0:.1e} K")


if __name__ == "__main__":
    main()

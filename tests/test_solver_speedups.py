"""What makes the solves fast changes no answer: the solver's form (rows as bounds, two-sided rows, copies
substituted) maps back to the full form's KKT point, the compiled NLP functions give the interpreted ones'
answers bit for bit (and a missing or failing compiler costs the speed only), the problems are cached by the
submodels that own them, the solve-info record is strict, and a season over forked workers gives the serial
answers. No timing is asserted (benchmarks/bench_nlp_lessons.py and experiments/solver_speed.py measure it).

Models: the session's calibrated submodels (``conftest.submodels``, B-spline coil form); the days are constructed
(``conftest.synthetic_day``: the same made-up forecast at three load levels, the first bound by the coil limit), not
dates of the emulated season: none of these tests is about a date.
"""
from __future__ import annotations

import copy
import logging
import pickle

import casadi as ca
import numpy as np
import pytest

from tescharge.formulation import Settings, problem_for
from tescharge.formulation.problem import MODE_SPECS, MODES, DayAheadProblem, ProblemCache, mode_spec, problems_of
from tescharge.solvers import Result, SolveInfo, sensitivities, solve
from tescharge.solvers import jit as jit_mod
from tescharge.solvers.build import configure_solver, nlp_solver
from tescharge.solvers.form import SolverForm
from tescharge.solvers.pool import solve_days

DAYS = (1.0, 1.1, 1.2)
"""Load factors of the constructed days (conftest.synthetic_day): coil-bound at 1.0 and 1.1 (a colder charge), no
charge >= 5 °C at 1.2 (with the calibration of December 2026)."""
STATIONARITY_TOL = 1e-7   # Ipopt's tol 1e-10 on the scaled problem; the mapped multipliers add round-off
SAME_ANSWER_K = 1e-7      # two equivalent forms: Ipopt's tolerance, far below the 1e-6 K the issue asks


@pytest.fixture(scope="module")
def profiles(make_day, synthetic_days):
    days = {load: make_day(load) for load in DAYS}
    assert days[DAYS[0]].vector().tolist() == synthetic_days["coil"].vector().tolist()  # the coil-bound day
    return days


def _kkt(problem, res):
    """Worst stationarity of the full form's Lagrangian and worst complementarity at a Result's point."""
    x, lg, lx, p = (res.solution[k] for k in ("x", "lam_g", "lam_x", "p"))
    X, P = problem.nlp["x"], problem.nlp["p"]
    lag = problem.nlp["f"] + ca.dot(ca.DM(lg), problem.nlp["g"])
    grad = np.asarray(ca.Function("grad_lag", [X, P], [ca.gradient(lag, X)])(x, p), float).ravel() + lx
    g = np.asarray(problem.g_fn(x, p), float).ravel()
    ineq = problem.lbg != problem.ubg
    comp = np.abs(lg[ineq] * (g - problem.ubg)[ineq])
    return float(np.max(np.abs(grad))), float(np.max(comp)), float(np.min(lg[ineq]))


def test_the_solver_form_takes_rows_out_and_maps_back_to_a_kkt_point(profiles):
    p = profiles[DAYS[0]]
    prob = problem_for("shaping", p.n_steps, p.step_s, p.models)
    form = nlp_solver(prob).form
    n = p.n_steps
    # the duty's lower bound became bounds, the band's two rows per step one two-sided row
    assert len(form.bound_rows) == n and len(form.pairs) == n
    assert form.ng == prob.lbg.size - 2 * n and form.nx == prob.lbx.size
    r = solve(p, mode="shaping")
    assert r.status == "optimal", r.message
    stat, comp, lam_min = _kkt(prob, r)
    assert stat < STATIONARITY_TOL and comp < STATIONARITY_TOL and lam_min >= 0.0


def test_every_form_gives_the_same_answer_and_sensitivities(profiles):
    p = profiles[DAYS[0]]
    base = solve(p, mode="shaping")
    sens = sensitivities(base, p)
    for opts in ({"simple_bounds": False, "pair_rows": False}, {"drop_copies": True}):
        prob = DayAheadProblem("shaping", p.n_steps, p.step_s, p.models)
        configure_solver(prob, form_options=opts, use_jit=False)
        r = solve(p, prob, mode="shaping")
        assert r.status == "optimal" and abs(r.t0_c - base.t0_c) <= SAME_ANSWER_K, opts
        if opts.get("drop_copies"):  # the copies' multipliers come from the copies' stationarity
            assert _kkt(prob, r)[0] < STATIONARITY_TOL
        other = sensitivities(r, p, problem=prob)
        for k, v in sens.items():
            assert other[k] == pytest.approx(v, rel=1e-4, abs=1e-6), (opts, k)


def test_the_identity_form_is_the_full_form(profiles):
    p = profiles[DAYS[0]]
    prob = problem_for("fixed", p.n_steps, p.step_s, p.models)
    form = SolverForm(prob, lift_limit=False)
    assert form.nlp["g"] is prob.nlp["g"] and form.bounds_fn is None
    lifted = nlp_solver(prob).form
    assert lifted.expand and lifted.t_lim_fn is not None  # the coil limit lifted, the rest SX


def test_compiled_functions_give_the_interpreted_answers_bit_for_bit(profiles, tmp_path, monkeypatch):
    monkeypatch.setenv("TESCHARGE_CACHE_DIR", str(tmp_path))
    p = profiles[DAYS[0]].resample(24)  # a small problem compiles in a second or two
    interp = DayAheadProblem("shaping", p.n_steps, p.step_s, p.models)
    configure_solver(interp, use_jit=False)
    comp = DayAheadProblem("shaping", p.n_steps, p.step_s, p.models)
    ns = configure_solver(comp, use_jit=True)
    a = solve(p, interp, mode="shaping")
    ns.compiled(wait=True)
    if ns._compiled.state != "ready":
        pytest.skip(f"no working C compiler here ({ns._compiled.state})")
    b = solve(p, comp, mode="shaping")
    assert b.stats["jit"] and not a.stats["jit"]
    assert a.status == b.status == "optimal"
    assert a.t0_c == b.t0_c and a.iterations == b.iterations
    np.testing.assert_array_equal(a.solution["x"], b.solution["x"])
    lib = ns._compiled.path
    assert lib.parent == tmp_path / "nlp_jit" and lib.exists() and not list(lib.parent.glob("*.lock"))
    # the same problem built again finds the library by its key, without compiling
    again = DayAheadProblem("shaping", p.n_steps, p.step_s, p.models)
    ns2 = configure_solver(again, use_jit=True)
    assert ns2.compiled() is not None and ns2._compiled.digest == ns._compiled.digest
    assert np.isnan(ns2._compiled.codegen_s)  # a cache hit generates no code


def test_a_background_compile_is_used_once_ready(profiles, tmp_path, monkeypatch):
    monkeypatch.setenv("TESCHARGE_CACHE_DIR", str(tmp_path))
    p = profiles[DAYS[1]].resample(24)
    prob = DayAheadProblem("shaping", p.n_steps, p.step_s, p.models)
    ns = configure_solver(prob, use_jit=True)
    first = solve(p, prob, mode="shaping")
    if ns._compiled.state == "failed":
        pytest.skip("no working C compiler here")
    assert not first.stats["jit"] or ns._compiled.state == "ready"  # never waited for
    ns._compiled.wait(timeout_s=120)
    later = solve(p, prob, mode="shaping")
    assert later.stats["jit"] and later.t0_c == first.t0_c


def test_no_compiler_costs_the_speed_not_the_answer(profiles, tmp_path, monkeypatch, caplog):
    monkeypatch.setenv("TESCHARGE_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(jit_mod, "compiler", lambda: None)
    monkeypatch.setattr(jit_mod, "_warned", set())
    p = profiles[DAYS[1]].resample(24)
    prob = DayAheadProblem("shaping", p.n_steps, p.step_s, p.models)
    ns = configure_solver(prob, use_jit=True)
    with caplog.at_level(logging.WARNING, logger="tescharge.solvers.jit"):
        r = solve(p, prob, mode="shaping")
    assert r.status in ("optimal", "infeasible") and not r.stats["jit"]
    assert ns._compiled.state == "failed" and any("no C compiler" in m for m in caplog.messages)


def test_a_failing_compiler_costs_the_speed_not_the_answer(profiles, tmp_path, monkeypatch):
    monkeypatch.setenv("TESCHARGE_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("CC", "false")  # a compiler that always fails
    monkeypatch.setattr(jit_mod, "_warned", set())
    p = profiles[DAYS[1]].resample(24)
    ref = DayAheadProblem("shaping", p.n_steps, p.step_s, p.models)
    configure_solver(ref, use_jit=False)
    prob = DayAheadProblem("shaping", p.n_steps, p.step_s, p.models)
    ns = configure_solver(prob, use_jit=True)
    ns.compiled(wait=True)
    assert ns._compiled.state == "failed"
    a, b = solve(p, ref, mode="shaping"), solve(p, prob, mode="shaping")
    assert a.t0_c == b.t0_c or (a.status == b.status != "optimal")
    assert not list((tmp_path / "nlp_jit").glob("*.so")) and not list((tmp_path / "nlp_jit").glob("*.lock"))


def test_the_problems_are_cached_by_the_submodels_that_own_them(profiles, submodels):
    p = profiles[DAYS[0]]
    a = problem_for("fixed", p.n_steps, p.step_s, submodels)
    assert problem_for("fixed", p.n_steps, p.step_s, submodels, n_scenarios=1) is a and not a.built_now
    assert problems_of(submodels) is problems_of(submodels) and len(problems_of(submodels)) >= 1
    # a copy or a pickle of the submodels starts with an empty cache (the problems hold CasADi functions)
    assert len(problems_of(copy.deepcopy(submodels))) == 0
    assert len(problems_of(pickle.loads(pickle.dumps(submodels)))) == 0
    cache = ProblemCache(maxsize=2)
    for k in range(3):
        cache.get(k, lambda k=k: k)
    assert len(cache) == 2 and cache.get(0, lambda: "rebuilt") == ("rebuilt", True)


def test_every_mode_has_its_spec():
    assert set(MODE_SPECS) == set(MODES)
    assert mode_spec("shaping").decides_duty and not mode_spec("fixed").decides_duty
    assert mode_spec("robust").takes_backoffs and mode_spec("robust").takes_scenarios
    with pytest.raises(ValueError, match="mode must be one of"):
        mode_spec("tuesday")


def test_the_parameters_are_read_by_name(profiles):
    p = profiles[DAYS[0]]
    prob = problem_for("shaping", p.n_steps, p.step_s, p.models)
    assert list(prob.theta) == list(Settings.NAMES)
    pv = prob.parameters(p, Settings(comfort_upper_k=0.7))
    th = ca.Function("theta", [prob.nlp["p"]], [ca.vertcat(*prob.theta.values())])
    np.testing.assert_array_equal(np.asarray(th(pv), float).ravel(), Settings(comfort_upper_k=0.7).vector())


def test_the_solve_info_record_is_strict():
    info = SolveInfo.of(iterations=3, solve_s=0.1)
    r = Result.of(1.0, "optimal", "ok", "fixed", "ipopt", info)
    assert r.iterations == 3 and r.info == info
    with pytest.raises(TypeError, match="unknown field"):
        SolveInfo.of(iterationz=3)


def test_a_season_over_forked_workers_gives_the_serial_answers(profiles):
    days = [profiles[d] for d in DAYS] * 2  # six days: two runs of three
    serial = solve_days(days, mode="fixed", warm=False, workers=1)
    pooled = solve_days(days, mode="fixed", warm=True, workers=2)
    assert [r.status for r in pooled] == [r.status for r in serial]
    for a, b in zip(serial, pooled):
        if a.status == "optimal":
            assert abs(a.t0_c - b.t0_c) <= 1e-9
    assert any(r.stats.get("warm_start") for r in pooled)
    # this process solves the first run (its first day once, the rest warm-started from it); the later run, forked,
    # starts cold
    if serial[0].status == "optimal":
        assert not pooled[0].stats.get("warm_start") and pooled[1].stats.get("warm_start")
    assert not pooled[3].stats.get("warm_start")
    with pytest.raises(ValueError, match="warm starts are its own"):
        solve_days(days, mode="fixed", warm_start=serial[0])


def test_the_shaping_nlp_embeds_the_cell_form_where_it_compiles_and_both_forms_agree(profiles, monkeypatch):
    """Where the NLP's functions compile, the shaping problem embeds the coil limit's active-cell form (the
    compiled Hessian is cheaper), elsewhere CasADi's B-spline node (cheaper interpreted); the fixed mode's limit
    is a parameter either way. The two shaping problems give the same charge (Ipopt's tolerance)."""
    import dataclasses

    from tescharge import toolchain

    p = profiles[DAYS[0]]
    base = dataclasses.replace(p.models, coil_form="bspline")
    monkeypatch.setattr(toolchain, "compiler", lambda: "cc")
    monkeypatch.setenv("TESCHARGE_JIT", "auto")
    assert dataclasses.replace(base).embedded_coil_fn is base.coil_limit.casadi_function("cells")
    monkeypatch.setenv("TESCHARGE_JIT", "off")
    node = dataclasses.replace(base)
    assert node.embedded_coil_fn is node.coil_fn is base.coil_limit.casadi_function("bspline")
    monkeypatch.setattr(toolchain, "compiler", lambda: None)
    monkeypatch.setenv("TESCHARGE_JIT", "auto")
    assert dataclasses.replace(base).embedded_coil_fn is node.coil_fn
    sx = dataclasses.replace(base, coil_form="sx")
    assert sx.embedded_coil_fn is sx.coil_fn  # a chosen SX form is kept

    monkeypatch.setattr(toolchain, "compiler", lambda: "cc")
    cells = dataclasses.replace(base)
    answers = []
    for models in (cells, node):
        q = dataclasses.replace(p, models=models)
        prob = DayAheadProblem("shaping", q.n_steps, q.step_s, models)
        configure_solver(prob, use_jit=False)
        answers.append(solve(q, prob, mode="shaping"))
    assert answers[0].status == answers[1].status == "optimal"
    assert answers[0].t0_c == pytest.approx(answers[1].t0_c, abs=SAME_ANSWER_K)

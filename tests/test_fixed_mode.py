"""The fixed mode end to end: profiles from the fitted submodels, the NLP built once, three solvers.

Models: the session's calibrated submodels (``conftest.submodels``) with the coil limit's
piecewise-cubic CasADi form; the last test compares the B-spline form.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tescharge.formulation import DayAheadProblem, closed_form_t0, day_profiles, evaluate, problem_for
from tescharge.formulation.problem import T_END_MAX_C
from tescharge.planning.datasets import emulated_season
from tescharge.solvers import Result, solve
from tescharge.surrogates.data import bas_view, select_days

# August/September operating days of the emulated season (Seoul TMYx, 6 °C charging, seed 0): 08-22 mid-load,
# 08-13 and 08-19 high-load, 09-03 the lowest load (bound by 13 °C); the end-of-day limit is checked on the
# constructed day bound by it (conftest.synthetic_days, "end"), which no recalibration moves to another limit
# unnoticed. With the mixing form there is no floor check (T0 <= T_lim): the eq. 13 form's floor is tested on its
# own (test_eq13_form_keeps_its_floor).
DAYS = ("2025-08-22", "2025-08-13", "2025-08-19", "2025-09-03")
END_DAY = "constructed end"
INFEASIBLE_DAY = "2025-08-18"  # no charge >= 5 °C meets the coil limit: its closed form lies below 5 °C (checked)


def _pull_down(p, factor):
    """The day with a morning pull-down: the first 30 min at ``factor`` x the day's peak sensible load."""
    q = p.q_req_kw.copy()
    q[:6] = factor * q.max()
    return p.with_(q_req_kw=q)


# constructed days: (base day, how); 08-22 with a 1.3 x peak pull-down (its first 30 min), 09-03 at half its
# load (bound by 13 °C)
CASES = {"2025-08-22 pull-down": ("2025-08-22", lambda p: _pull_down(p, 1.3)),
         "2025-09-03 x0.5": ("2025-09-03", lambda p: p.scaled(0.5))}
CHECKED = DAYS + tuple(CASES) + (END_DAY,)

IPOPT_VS_CLOSED_K = 1e-6  # Ipopt runs with tol 1e-10 on O(1)-scaled variables: far below this
BISECTION_TOL_K = 1e-4    # the bisection's bracket width; it returns the bracket's feasible end
CHECK_TOL_K = 1e-7        # round-off of the verifying forward simulation


@pytest.fixture(scope="module")
def frame():
    return bas_view(emulated_season())


@pytest.fixture(scope="module")
def models(submodels):
    """The session's calibrated submodels with the coil limit's piecewise-cubic ("sx") form."""
    return dataclasses.replace(submodels, coil_form="sx")


@pytest.fixture(scope="module")
def profiles(models, frame, synthetic_days):
    out = {d: day_profiles(models, select_days(frame, d, d)) for d in DAYS + (INFEASIBLE_DAY,)}
    out.update({name: how(out[base]) for name, (base, how) in CASES.items()})
    out[END_DAY] = dataclasses.replace(synthetic_days["end"], models=models)
    return out


@pytest.fixture(scope="module")
def problem(profiles):
    p = profiles[DAYS[0]]
    return DayAheadProblem("fixed", p.n_steps, p.step_s, p.models)


@pytest.fixture(scope="module")
def solved(problem, profiles):
    return {d: {m: solve(profiles[d], problem, method=m) for m in ("closed-form", "bisection", "ipopt")}
            for d in CHECKED}


def test_profiles_are_the_operating_period_with_units(profiles):
    p = profiles[DAYS[0]]
    assert p.n_steps == 120 and p.step_s == 300.0
    assert p.times[0].hour == 8 and p.times[-1].hour == 17
    # the tank sees what the tank-load model forecasts for the whole building (room load, outdoor air)
    from tescharge.surrogates.tank_load import tank_load_kw

    tl = p.models.tank_load
    np.testing.assert_allclose(p.q_tes_kw, tank_load_kw(tl.coef_, p.q_req_kw, p.t_oa_c, p.t_room_c, p.oa_latent_kw),
                               rtol=1e-12)
    assert np.all(p.q_coil_kw > 0) and np.all((p.rh_pct > 20) & (p.rh_pct < 100))


@pytest.mark.parametrize("day", CHECKED)
def test_ipopt_equals_closed_form_and_bisection_its_tolerance(solved, day):
    r = solved[day]
    assert all(x.status == "optimal" and x.success for x in r.values()), {m: x.message for m, x in r.items()}
    cf, bi, ip = r["closed-form"].t0_c, r["bisection"].t0_c, r["ipopt"].t0_c
    assert abs(ip - cf) <= IPOPT_VS_CLOSED_K
    assert cf - BISECTION_TOL_K <= bi <= cf + CHECK_TOL_K  # bisection keeps the feasible end
    assert r["ipopt"].stats["return_status"] == "Solve_Succeeded"
    assert r["bisection"].iterations <= 20


def test_the_days_cover_each_binding_limit(solved):
    kinds = {solved[d]["closed-form"].binding for d in CHECKED}
    assert {"coil", "end", "upper bound"} <= kinds


@pytest.mark.parametrize("day", CHECKED)
def test_trajectory_satisfies_every_constraint(solved, profiles, day):
    for method, r in solved[day].items():
        tr = r.trajectory
        assert len(tr) == profiles[day].n_steps
        # each row's two sides of its coil check
        assert np.all(tr["t_out_c"] <= tr["t_lim_c"] + CHECK_TOL_K), method
        assert r.t_out_end_c <= T_END_MAX_C + CHECK_TOL_K
        assert 5.0 <= r.t0_c <= 13.0
        # the outlet the check uses: the model at the end-of-interval state (eq. 13 form: floored at T0)
        floor = r.t0_c if profiles[day].models.tes.start_floor else -np.inf
        np.testing.assert_allclose(tr["t_out_c"], np.maximum(tr["t_out_model_c"], floor), atol=0)
        # energy balance of eq. 12 closes: C (T(N) - T0) = sum Q dt
        cap = profiles[day].models.tes.capacity_kj_per_k_
        rise = tr["t_avg_c"].iloc[-1] - r.t0_c
        assert math.isclose(cap * rise, tr["q_tes_kw"].sum() * 300.0, rel_tol=1e-10)
        assert tr["t_avg_start_c"].iloc[0] == r.t0_c
        np.testing.assert_allclose(tr["t_avg_c"].to_numpy()[:-1], tr["t_avg_start_c"].to_numpy()[1:], atol=1e-12)


@pytest.mark.parametrize("day", CHECKED)
def test_binding_step_has_no_slack(solved, day):
    r = solved[day]["ipopt"]
    if r.binding in ("coil", "start"):
        assert abs(r.trajectory["slack_k"].iloc[r.binding_step]) < 1e-6
        assert r.binding_time == r.trajectory["time"].iloc[r.binding_step]
    elif r.binding == "upper bound":
        assert r.t0_c == pytest.approx(13.0, abs=1e-9)


def test_nlp_embeds_the_same_coil_limit(problem, profiles):
    for d in CHECKED:
        p = profiles[d]
        t_lim = np.asarray(problem.t_lim_fn(problem.parameters(p)), float).ravel()
        np.testing.assert_allclose(t_lim, p.t_lim_c, atol=1e-10)


def test_built_once_resolved_for_several_days(problem, profiles, solved):
    solver = problem.solver
    t0s = []
    for d in DAYS:
        r = solve(profiles[d], problem)
        assert r.status == "optimal" and r.build_s == 0.0
        t0s.append(r.t0_c)
        assert problem.solver is solver
    assert len(set(np.round(t0s, 6))) >= 4  # different days, different answers, one nlpsol
    # the profiles-only entry point builds once and caches
    p1 = profiles[DAYS[1]]
    a = problem_for("fixed", p1.n_steps, p1.step_s, p1.models)
    r1, r2 = solve(profiles[DAYS[1]]), solve(profiles[DAYS[2]])
    assert problem_for("fixed", p1.n_steps, p1.step_s, p1.models) is a and r2.build_s == 0.0
    assert r1.t0_c == pytest.approx(solved[DAYS[1]]["closed-form"].t0_c, abs=IPOPT_VS_CLOSED_K)


def test_ipopt_from_a_cold_start_finds_the_same_answer(problem, profiles, solved):
    for d in (DAYS[0], DAYS[1]):
        r = solve(profiles[d], problem, x0="midpoint")
        assert r.status == "optimal"
        assert abs(r.t0_c - solved[d]["closed-form"].t0_c) <= IPOPT_VS_CLOSED_K


@pytest.mark.parametrize("case", ["scaled x3", "real day"])
def test_infeasible_day_is_reported_not_raised(problem, profiles, case):
    p = profiles[DAYS[0]].scaled(3.0) if case == "scaled x3" else profiles[INFEASIBLE_DAY]
    assert closed_form_t0(p)[0] < 5.0
    short = []
    for m in ("closed-form", "bisection", "ipopt"):
        r = solve(p, problem, method=m)
        assert r.status == "infeasible" and not r.success, (m, r.message)
        assert math.isnan(r.t0_c)
        assert r.shortfall_k > 0 and r.binding in ("coil", "start", "end")
        if r.binding != "end":
            assert r.binding_step is not None and r.binding_time is not None
            row = r.trajectory.iloc[r.binding_step]
            assert row["t_out_c"] - row["t_lim_c"] == pytest.approx(r.shortfall_k, abs=1e-12)
        assert "infeasible" in r.message
        short.append(r.shortfall_k)
    assert max(short) - min(short) < 1e-12  # the same diagnosis: the simulation at T0 = 5 °C


def test_failure_is_never_a_number(problem, profiles):
    one_iteration = DayAheadProblem("fixed", problem.n_steps, problem.step_s, problem.models,
                                    solver_options={"max_iter": 1})
    r = solve(profiles[DAYS[1]], one_iteration, x0=5.0)
    assert r.status == "failed" and math.isnan(r.t0_c)
    assert "Maximum_Iterations_Exceeded" in r.message
    with pytest.raises(ValueError):
        Result(float("nan"), "optimal", "", "fixed", "ipopt")
    with pytest.raises(ValueError):
        Result(1.0, "infeasible", "", "fixed", "ipopt")


def test_wrong_horizon_is_refused(problem, profiles):
    p = profiles[DAYS[0]]
    short = DayAheadProblem("fixed", p.n_steps - 1, p.step_s, p.models)
    with pytest.raises(ValueError, match="built for N"):
        solve(p, short)


def _t0_star(p):
    t0 = closed_form_t0(p)[0]
    return t0 if t0 >= 5.0 else -math.inf  # infeasible: no answer at all


@settings(max_examples=8, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(day=st.sampled_from(DAYS), factor=st.floats(1.0, 1.6), extra=st.floats(0.0, 0.5))
def test_more_load_never_raises_t0(profiles, day, factor, extra):
    """Scaling the day's load (tank and coil alike) up never raises T0* (closed form; -inf = infeasible).

    Only T0* itself is monotone: the unbounded closed-form value of an infeasible day need not be
    (where a scaled day's coil inputs leave the smooth limit's envelope, its extrapolated T_lim need not be
    monotone in the load)."""
    base = profiles[day].scaled(factor)
    more = profiles[day].scaled(factor * (1.0 + extra))
    assert _t0_star(more) <= _t0_star(base) + 1e-9


def test_end_limit_binding_agrees_across_methods(solved):
    """A day bound by the end-of-day outlet (the mixing form at the last state): every method agrees and the outlet
    there sits on the 17 °C limit."""
    r = solved[END_DAY]
    assert all(x.status == "optimal" and x.binding == "end" for x in r.values()), {m: x.binding for m, x in r.items()}
    assert r["ipopt"].t_out_end_c == pytest.approx(T_END_MAX_C, abs=1e-6)
    assert r["closed-form"].t_out_end_c == pytest.approx(T_END_MAX_C, abs=1e-6)
    # one end limit: the trajectory's own outlet at its last state is the end-of-day outlet
    tr = r["ipopt"].trajectory
    assert tr["t_out_c"].iloc[-1] == pytest.approx(r["ipopt"].t_out_end_c, abs=1e-9)


def _eq13_models(models):
    import copy

    tes = copy.deepcopy(models.tes)
    tes.outlet_form = "eq13"
    return dataclasses.replace(models, tes=tes)


def test_eq13_form_keeps_its_floor_and_eq14(models, frame):
    """The paper's forms stay available: with ``outlet_form="eq13"`` the 1.3 x pull-down day is bound by the floor
    T0 <= T_lim in its pull-down, and eq. 14, shifted 1 K over its limit at 09-03's coil-bound charge, binds the
    end - in every method."""
    eq13 = _eq13_models(models)
    assert eq13.tes.start_floor
    p = _pull_down(day_profiles(eq13, select_days(frame, "2025-08-22", "2025-08-22")), 1.3)
    r = {m: solve(p, method=m) for m in ("closed-form", "bisection", "ipopt")}
    assert r["closed-form"].binding == "start" and r["closed-form"].binding_step < 6  # inside the pull-down
    assert abs(r["ipopt"].t0_c - r["closed-form"].t0_c) <= IPOPT_VS_CLOSED_K

    low = day_profiles(eq13, select_days(frame, "2025-09-03", "2025-09-03"))
    t0_coil = min(closed_form_t0(low)[0], 13.0)
    ev_end = evaluate(low, t0_coil)["t_out_end_model_c"]         # eq. 14 (unfloored) at the coil-bound T0
    shifted = _eq13_models(models)  # a fresh copy: the problems built for ``eq13`` embed its coefficients
    shifted.tes.end_coef_ = shifted.tes.end_coef_.copy()
    shifted.tes.end_coef_[5] += (T_END_MAX_C - ev_end) + 1.0    # now 1 K over the limit there
    p = day_profiles(shifted, select_days(frame, "2025-09-03", "2025-09-03"))
    t0, binding, _ = closed_form_t0(p)
    assert binding == "end" and 5.0 < t0 < t0_coil
    r = {m: solve(p, method=m) for m in ("closed-form", "bisection", "ipopt")}
    assert all(x.status == "optimal" and x.binding == "end" for x in r.values()), {m: x.message for m, x in r.items()}
    assert abs(r["ipopt"].t0_c - t0) <= IPOPT_VS_CLOSED_K
    assert t0 - BISECTION_TOL_K <= r["bisection"].t0_c <= t0 + CHECK_TOL_K
    assert r["ipopt"].t_out_end_c == pytest.approx(T_END_MAX_C, abs=1e-6)


def models_limit_low(problem) -> float:
    """The lowest limit the smooth coil limit gives [°C]."""
    return float(problem.models.coil_limit.limit_range_[0])


def test_extrapolated_coil_limit_is_flagged(problem, profiles):
    """A day that starts with a pull-down beyond the smooth limit's fitted duty range: its T_lim there is
    an extrapolation, and the Result says so instead of passing the number off as a model value.

    With the optimal start (the emulated building's early morning start) no day of the season leaves the
    envelope: 08-22 with its first 30 min at 2.4 x its peak load, beyond the fitted duty range (checked
    first), is constructed instead."""
    p = _pull_down(profiles["2025-08-22"], 2.4)
    assert not p.coil_in_envelope.all()
    r = solve(p, problem, method="closed-form")
    assert not r.trajectory["coil_in_envelope"].iloc[r.binding_step]
    assert "WARNING" in r.message
    # the limit there is the envelope's boundary value: a shortfall of kelvins, not tens of them
    if r.status == "infeasible":
        assert 0 < r.shortfall_k < 5.0 - models_limit_low(problem) + 1.0
    assert profiles[DAYS[0]].coil_in_envelope.all()
    assert "WARNING" not in solve(profiles[DAYS[0]], problem).message


def test_bspline_coil_form_gives_the_same_answers(models, frame, solved):
    """CasADi's native B-spline node (about 13x faster Ipopt solves) equals the SX form inside the envelope."""
    fast = dataclasses.replace(models, coil_form="bspline")
    for d in DAYS[:3]:
        p = day_profiles(fast, select_days(frame, d, d))
        assert p.coil_in_envelope.all()
        r = solve(p)
        assert r.status == "optimal"
        assert abs(r.t0_c - solved[d]["closed-form"].t0_c) <= IPOPT_VS_CLOSED_K


@pytest.mark.parametrize("case", ["pull-down x2", "real day", "scaled x3"])
@pytest.mark.parametrize("cap", [0.5, 8.0])
def test_fallback_charge_keeps_what_the_reference_keeps(profiles, case, cap):
    """An infeasible day's fallback (:func:`fallback_t0`) is no colder than the reference, at most ``cap`` warmer,
    and every check the reference charge meets still holds there; a day the reference meets no check on is
    given the reference. The cases: a 2 x peak pull-down, which loses its first 30 min at any charge but keeps
    the rest above the reference (checked: the lost morning does not pin the charge); the season's infeasible
    day; the 3 x day."""
    from tescharge.formulation.fixed import fallback_t0

    base = {"pull-down x2": _pull_down(profiles["2025-08-22"], 2.0), "real day": profiles[INFEASIBLE_DAY],
            "scaled x3": profiles[DAYS[0]].scaled(3.0)}[case]
    ref = 6.0
    t_fb = fallback_t0(base, ref, max_warming_k=cap)
    assert ref <= t_fb <= ref + cap + 1e-12
    if case == "pull-down x2":
        assert t_fb > ref + min(cap, 1.0) - 1e-9  # the lost morning does not pin the charge
    at_ref, at_fb = evaluate(base, ref), evaluate(base, t_fb)
    kept = at_ref["coil_slack_k"] >= 0
    assert (at_fb["coil_slack_k"][kept] >= -CHECK_TOL_K).all()
    if at_ref["end_slack_k"] >= 0:
        assert at_fb["end_slack_k"] >= -CHECK_TOL_K
    if not kept.any() and at_ref["end_slack_k"] < 0:
        assert t_fb == ref
    elif t_fb < ref + cap - 1e-9:  # not capped: a kept check binds (warmer loses it)
        warmer = evaluate(base, t_fb + 1e-3)
        assert (warmer["coil_slack_k"][kept] < 0).any() or (at_ref["end_slack_k"] >= 0 > warmer["end_slack_k"])

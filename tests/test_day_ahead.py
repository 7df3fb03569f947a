"""The shaping and robust modes, the swept settings, the sensitivities and warm starts.

Models: the session's fitted submodels (``conftest.submodels``), CasADi's B-spline coil form. The checks over the
season's days keep their dates (a coil-bound, a low-load, an end-bound and an infeasible day of the emulated season);
the tests that need "a coil-bound day" use the constructed one (``conftest.synthetic_days["coil"]``: made-up load,
room and weather arrays through the calibrated submodels), which no change to the emulator moves.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tescharge import psychrometrics as psy
from tescharge.formulation import Backoffs, DayAheadProblem, Settings, closed_form_t0, day_profiles
from tescharge.solvers import sensitivities, solve
from tescharge.surrogates.data import select_days

# the days of tests/test_fixed_mode.py (fixed closed form: 08-22 8.42 °C, 08-13 5.99, 08-19 6.58 coil-bound,
# 09-03 at the 13 °C bound, 08-26 bound by the end-of-day outlet at 12.13 °C)
DAYS = ("2025-08-22", "2025-08-13", "2025-08-19", "2025-09-03", "2025-08-26")
INFEASIBLE_DAY = "2025-08-18"
BISECTION_TOL_K = 1e-4
IPOPT_VS_CLOSED_K = 1e-6
CHECK_TOL_K = 1e-7


@pytest.fixture(scope="module")
def models(submodels):
    return submodels


@pytest.fixture(scope="module")
def profiles(models, season_bas):
    return {d: day_profiles(models, select_days(season_bas, d, d)) for d in DAYS + (INFEASIBLE_DAY,)}


@pytest.fixture(scope="module")
def shaped(profiles):
    return {d: {m: solve(profiles[d], mode=m) for m in ("fixed", "shaping")} for d in DAYS}


@pytest.fixture(scope="module")
def day(synthetic_days):
    """The constructed coil-bound day (fixed mode bound by the coil limit at an interior charge)."""
    return synthetic_days["coil"]


@pytest.fixture(scope="module")
def day_shaped(day):
    return {m: solve(day, mode=m) for m in ("fixed", "shaping")}


SHAPING_GAIN_MIN_K = 1e-3
"""What "shaping gains" means on a coil-bound day [K]: warmer than the fixed charge by far more than the solvers'
tolerances (Ipopt 1e-6 K, bisection 1e-4 K). How much warmer is the models' (it moves with every calibration), not
the test's."""


def test_the_constructed_days_are_bound_as_named(synthetic_days, season_bas):
    """conftest.synthetic_days: the BAS step and operating window, on no day of the emulated season, and Ipopt binds
    each day where the closed form does (the fixture checks the closed form)."""
    names = {"coil": "coil", "end": "end", "upper": "upper bound"}
    for kind, p in synthetic_days.items():
        assert p.n_steps == 120 and p.step_s == 300.0 and p.times[0].hour == 8 and p.times[-1].hour == 17
        assert p.date not in set(season_bas.index.date)
        r = solve(p, mode="fixed")
        if kind == "infeasible":
            assert r.status == "infeasible" and r.binding == "coil", r.message
        else:
            assert r.status == "optimal" and r.binding == names[kind], (kind, r.binding, r.message)


def test_rh_follows_the_room_at_the_forecast_moisture(profiles, models, season_bas):
    """At the base forecast, RH recomputed from the humidity ratio equals the humidity model's RH."""
    d = DAYS[0]
    frame = select_days(season_bas, d, d)
    zone = models.zone_load.predict(frame)
    hum = models.humidity.forecast(frame, t_room_c=zone["t_room_c"])
    # the humidity model forecasts every fan-on step (an optimal start runs the fans before 08:00); the
    # profiles cover the occupied period
    np.testing.assert_allclose(profiles[d].rh_pct, hum["rh_ra_pct"].reindex(profiles[d].times).to_numpy(),
                               atol=1e-9)
    # and a cooler room at the same moisture is more humid
    p = profiles[d]
    assert np.all(psy.relative_humidity_pct(p.t_room_c - 1.0, p.w_room, p.p_pa) > p.rh_pct)


@pytest.mark.parametrize("day", DAYS)
def test_shaping_is_never_below_fixed(shaped, day):
    f, s = shaped[day]["fixed"], shaped[day]["shaping"]
    assert f.status == s.status == "optimal", (f.message, s.message)
    assert s.t0_c >= f.t0_c - IPOPT_VS_CLOSED_K


def test_shaping_gains_on_a_coil_bound_day(day_shaped):
    """The room may warm to the top of its band where the coil limit binds: less duty there, a warmer limit."""
    f, s = day_shaped["fixed"], day_shaped["shaping"]
    assert f.status == s.status == "optimal" and f.binding == "coil", (f.message, s.message)
    assert s.t0_c > f.t0_c + SHAPING_GAIN_MIN_K


@pytest.mark.parametrize("day", DAYS)
def test_shaping_trajectory_keeps_every_constraint(shaped, profiles, day):
    r = shaped[day]["shaping"]
    tr = r.trajectory
    s = Settings()
    assert np.all(tr["t_out_c"] <= tr["t_lim_c"] + CHECK_TOL_K)
    assert np.all(tr["t_room_c"] <= tr["t_room_hi_c"] + CHECK_TOL_K)
    assert np.all(tr["t_room_c"] >= tr["t_room_lo_c"] - CHECK_TOL_K)
    assert np.all(tr["q_req_kw"] >= -CHECK_TOL_K)
    assert r.t_out_end_c <= 17.0 + CHECK_TOL_K
    # the band is the comfort band widened only where the fixed trajectory lies outside it
    p = profiles[day]
    np.testing.assert_allclose(tr["t_room_hi_c"], np.maximum(p.t_set_c + s.comfort_upper_k, p.t_room_c))
    # the tank's energy balance closes on the decided duties
    cap = p.models.tes.capacity_kj_per_k_
    assert math.isclose(cap * (tr["t_avg_c"].iloc[-1] - r.t0_c), tr["q_tes_kw"].sum() * p.step_s, rel_tol=1e-9)


def test_a_zero_band_keeps_shaping_between_fixed_and_the_default_band(day):
    """A zero-width band pins the room to the fixed trajectory where that lies inside the band: shaping can then
    only trade duty where the fixed room is outside the setpoint ± 0 band, never below fixed."""
    p = day
    s = Settings(comfort_lower_k=0.0, comfort_upper_k=0.0)
    r0 = solve(p, mode="shaping", settings=s)
    rf = solve(p, mode="fixed", settings=s)
    r1 = solve(p, mode="shaping")
    assert rf.t0_c - 1e-6 <= r0.t0_c <= r1.t0_c + 1e-6


def test_shaping_bisection_with_inner_feasibility_agrees_with_ipopt(day, day_shaped):
    b = solve(day, mode="shaping", method="bisection")
    ip = day_shaped["shaping"]
    assert b.status == "optimal", b.message
    assert ip.t0_c - BISECTION_TOL_K - 1e-6 <= b.t0_c <= ip.t0_c + 1e-6
    assert b.stats["inner"].startswith("Ipopt feasibility")
    assert np.all(b.trajectory["t_out_c"] <= b.trajectory["t_lim_c"] + CHECK_TOL_K)


def test_shaping_infeasible_day_is_reported(profiles):
    r = solve(profiles[INFEASIBLE_DAY], mode="shaping")
    assert r.status == "infeasible" and math.isnan(r.t0_c) and r.shortfall_k > 0
    rf = solve(profiles[INFEASIBLE_DAY], mode="fixed")
    assert r.shortfall_k <= rf.shortfall_k + 1e-9  # shaping can only shrink the shortfall


def test_closed_form_refused_in_shaping(day):
    with pytest.raises(ValueError, match="closed form"):
        solve(day, mode="shaping", method="closed-form")


# ---------------------------------------------------------------------------------------------- robust
BACKOFFS = Backoffs(load_factor=1.1, limit_k=0.4, outlet_k=0.2, source="test")


@pytest.mark.parametrize("day", DAYS)
def test_robust_closed_form_ipopt_and_bisection_agree_and_never_exceed_fixed(profiles, shaped, day):
    p = profiles[day]
    r = {m: solve(p, mode="robust", method=m, backoffs=BACKOFFS) for m in ("closed-form", "bisection", "ipopt")}
    cf = r["closed-form"]
    assert len({x.status for x in r.values()}) == 1, {m: x.message for m, x in r.items()}
    if cf.status == "infeasible":  # e.g. 08-01: fixed 5.69 °C, the margins (load +10 %) push it to 4.62 °C
        assert closed_form_t0(p, backoffs=BACKOFFS)[0] < 5.0 <= shaped[day]["fixed"].t0_c
        assert max(x.shortfall_k for x in r.values()) - min(x.shortfall_k for x in r.values()) < 1e-12
        return
    assert abs(r["ipopt"].t0_c - cf.t0_c) <= IPOPT_VS_CLOSED_K
    assert cf.t0_c - BISECTION_TOL_K <= r["bisection"].t0_c <= cf.t0_c + CHECK_TOL_K
    assert cf.t0_c <= shaped[day]["fixed"].t0_c + 1e-12
    tr = cf.trajectory
    assert np.all(tr["t_out_c"] <= tr["t_lim_c"] + CHECK_TOL_K)


def test_robust_scenarios_share_one_charge(day):
    p = day
    scen = [p, p.scaled(1.05), p.with_(t_room_c=p.t_room_c - 0.3)]
    one = [solve(s, mode="robust", method="closed-form", backoffs=BACKOFFS).t0_c for s in scen]
    r = solve(scen, mode="robust", backoffs=BACKOFFS)
    rc = solve(scen, mode="robust", method="closed-form", backoffs=BACKOFFS)
    assert r.status == "optimal", r.message
    assert abs(r.t0_c - min(one)) <= IPOPT_VS_CLOSED_K and abs(rc.t0_c - min(one)) <= 1e-12
    assert set(r.trajectory["scenario"]) == {0, 1, 2}
    with pytest.raises(ValueError, match="robust"):
        solve(scen, mode="fixed")


def test_robust_uses_the_models_backoffs_by_default(day, models):
    r = solve(day, mode="robust", method="closed-form")
    expected = closed_form_t0(day, backoffs=models.backoffs or Backoffs())[0]
    assert r.t0_c == pytest.approx(min(max(expected, 5.0), 13.0), abs=1e-12)


# ---------------------------------------------------------------------------------------------- settings
def test_settings_refuse_bad_values():
    for bad in ({"load_scale": 0.0}, {"shr": 1.5}, {"comfort_upper_k": -1.0}, {"volume_m3": float("nan")}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            Settings(**bad)
    with pytest.raises(ValueError, match="load_factor"):
        Backoffs(load_factor=0.9)


def _t0(p, **kw):
    t0 = closed_form_t0(p, settings=Settings(**kw))[0]
    return min(t0, 13.0) if t0 >= 5.0 else -math.inf


@settings(max_examples=12, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(day=st.sampled_from(DAYS), ls=st.floats(0.6, 1.4), more=st.floats(0.0, 0.4))
def test_more_load_never_raises_t0(profiles, day, ls, more):
    assert _t0(profiles[day], load_scale=ls * (1 + more)) <= _t0(profiles[day], load_scale=ls) + 1e-9


@settings(max_examples=12, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(day=st.sampled_from(DAYS), vol=st.floats(150.0, 400.0), more=st.floats(0.0, 150.0))
def test_a_larger_tank_never_lowers_t0(profiles, day, vol, more):
    assert _t0(profiles[day], volume_m3=vol + more) >= _t0(profiles[day], volume_m3=vol) - 1e-9


@settings(max_examples=4, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(up=st.floats(0.0, 1.0), more=st.floats(0.1, 1.0))
def test_a_wider_band_never_lowers_shaping_t0(day, up, more):
    p = day
    a = solve(p, mode="shaping", settings=Settings(comfort_upper_k=up))
    b = solve(p, mode="shaping", settings=Settings(comfort_upper_k=up + more))
    assert a.status == b.status == "optimal"
    assert b.t0_c >= a.t0_c - 1e-6


# ---------------------------------------------------------------------------------------------- sensitivities
FD_STEPS = {"load_scale": 1e-4, "volume_m3": 0.1, "ua_scale": 1e-4, "shr": 1e-4, "oa_bias_k": 1e-3,
            "comfort_upper_k": 1e-4, "comfort_lower_k": 1e-4}


@pytest.mark.parametrize("mode", ["fixed", "shaping"])
def test_sensitivities_match_finite_differences(day, mode):
    p = day
    base = Settings()
    r = solve(p, mode=mode)
    sens = sensitivities(r, p, base)
    names = ("load_scale", "volume_m3", "ua_scale", "shr", "oa_bias_k") + (
        ("comfort_upper_k",) if mode == "shaping" else ())
    for n in names:
        h = FD_STEPS[n]
        up = solve(p, mode=mode, settings=base.with_(**{n: getattr(base, n) + h})).t0_c
        dn = solve(p, mode=mode, settings=base.with_(**{n: getattr(base, n) - h})).t0_c
        fd = (up - dn) / (2 * h)
        assert sens[n] == pytest.approx(fd, rel=1e-3, abs=1e-5), (n, sens[n], fd)
    assert sens["load_scale"] < 0 < sens["volume_m3"]


# ---------------------------------------------------------------------------------------------- warm starts
def test_warm_start_gives_the_same_answer(day, make_day):
    """The warm start (the previous solve's primal-dual point, here of the same constructed day at 1.1 x its load)
    against a cold start at the midpoint: the same answer in both modes; fewer iterations in the fixed mode. In the
    shaping mode a warm start from another day need not be faster (on season days it has taken more iterations than
    a cold start): the previous day's duty schedule and multipliers are no better a guess than the midpoint (the season
    warm-starts anyway)."""
    other = make_day(1.1)
    for mode in ("fixed", "shaping"):
        prev = solve(other, mode=mode)
        cold = solve(day, mode=mode, x0="midpoint")
        warm = solve(day, mode=mode, warm_start=prev)
        assert warm.status == cold.status == "optimal"
        assert warm.stats["warm_start"] and not cold.stats["warm_start"]
        assert abs(warm.t0_c - cold.t0_c) <= 1e-6
        if mode == "fixed":
            assert warm.iterations <= cold.iterations


def test_fallback_answers_a_failed_solve(day, models):
    p = day
    one = DayAheadProblem("fixed", p.n_steps, p.step_s, models, solver_options={"max_iter": 1})
    assert solve(p, one, x0=5.0).status == "failed"
    r = solve(p, one, x0=5.0, fallback="bisection")
    assert r.status == "optimal" and r.method == "bisection" and "failed" in r.message


@settings(max_examples=6, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(day=st.sampled_from(DAYS[:3]), steps=st.integers(1, 6), heat=st.floats(5.0, 80.0))
def test_shaping_never_does_worse_than_the_fixed_answer_when_the_forecast_asks_for_heat(profiles, day, steps, heat):
    """A forecast whose first steps ask for heat (negative sensible load, as the RC model gives after a cool
    night): the fixed answer stays feasible in the shaping mode, so shaping is optimal and not colder."""
    p = profiles[day]
    q = p.q_req_kw.copy()
    q[:steps] = -heat
    p = p.with_(q_req_kw=q)
    fixed, shaped = solve(p, mode="fixed"), solve(p, mode="shaping")
    if fixed.status == "optimal":
        assert shaped.status == "optimal", shaped.message
        assert shaped.t0_c >= fixed.t0_c - 1e-6


def test_the_2018_day_shaping_once_failed_is_served(models):
    """2 Jul 2018 with the typical-year models: fixed is optimal at 13 °C, and shaping failed (its RC forecast
    asks for 63 kW of heat at 08:00, which the duty bound forbade although the fixed schedule has it)."""
    import tescharge

    f = tescharge.plan("2018-07-02", mode="fixed", weather="seoul-2018", models=models)
    s = tescharge.plan("2018-07-02", mode="shaping", weather="seoul-2018", models=models)
    assert f.status == s.status == "optimal" and s.t0_c >= f.t0_c - 1e-6

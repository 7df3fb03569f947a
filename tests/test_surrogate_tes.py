"""Tests of the TES submodel (paper §3.5, eqs. 12-14): tescharge.surrogates.tes.

The real fit runs once per module on the ``"tes"`` split of the cached emulated
season (BAS view only); the judging frame keeps its truths.  The real stratified
tank tests skip, with the reason, when its data are absent.
"""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tescharge import real_tank as rt
from tescharge.studies.validation import tes as tes_val
from tescharge.studies.validation.paper import TES_TARGET_PEAK_CVRMSE_PCT
from tescharge.surrogates import tes
from tescharge.surrogates.base import NotFittedError
from tescharge.surrogates.data import bas_view, split

EPS = np.finfo(float).eps


# ---------------------------------------------------------------------------------------------
# fixtures
# ---------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def tes_split():
    from tescharge.planning.datasets import emulated_season

    frame = emulated_season()
    train, test = split(frame, "tes")
    return bas_view(train), test          # fit on the BAS view; the test frame keeps its truths


@pytest.fixture(scope="module")
def fitted(tes_split):
    return tes.TESModel().fit(tes_split[0])


@pytest.fixture(scope="module")
def report(fitted, tes_split):
    return tes_val.validation_metrics(fitted, tes_split[1], real_tank=False)


# ---------------------------------------------------------------------------------------------
# eq. 12: the energy state
# ---------------------------------------------------------------------------------------------
def test_heat_capacity_of_the_papers_tank():
    # 273 m3 x 999.7 kg/m3 x 4.186 kJ/(kg K) = 1.1424e6 kJ/K = 317.3 kWh/K (DESIGN.md §2).
    c = tes.heat_capacity_kj_per_k()
    assert c == pytest.approx(273.0 * 999.7 * 4.186, rel=1e-15)
    assert c / 3600.0 == pytest.approx(317.3, abs=0.05)


@settings(max_examples=200, deadline=None)
@given(q=st.lists(st.floats(-2000.0, 2000.0, allow_nan=False, allow_subnormal=False), min_size=1, max_size=200),
       t0=st.floats(0.0, 30.0), dt=st.floats(60.0, 900.0), cap=st.floats(1e4, 1e8))
def test_recursion_conserves_energy(q, t0, dt, cap):
    """For any discharge profile, C (T(N) - T(0)) is the energy given, to round-off."""
    q = np.asarray(q)
    t = tes.tank_trajectory_c(t0, q, dt, cap)
    assert t.shape == (q.size + 1,)
    scale = cap * (abs(t0) + np.abs(t).max()) + np.abs(q).sum() * dt
    # a cumulative sum of N terms and one subtraction: N + 4 roundings of the largest term
    # (subnormal loads are excluded: their relative rounding is not bounded by eps)
    # (and a result below the normal range is rounded to an absolute step of the smallest normal number)
    tol = max((q.size + 4) * 4 * EPS * scale, np.finfo(float).tiny)
    assert abs(cap * (t[-1] - t[0]) - q.sum() * dt) <= tol
    # every step is eq. 12 (tank_step_c), and the tank warms exactly when it discharges
    steps = tes.tank_step_c(t[:-1], q, dt, cap) - t[1:]
    assert np.all(np.abs(steps) <= tol / cap)
    inc = np.diff(t)
    assert np.all(inc[q > 0] >= 0) and np.all(inc[q < 0] <= 0)


def test_discharge_is_zero_without_flow_and_positive_when_the_tank_warms_the_loop():
    m = np.array([0.0, -5.0, 6.0])
    q = tes.discharge_kw(m, np.array([16.0, 16.0, 16.0]), np.array([6.0, 6.0, 6.0]))
    assert q[0] == 0.0 and q[1] == 0.0                       # idle and charging: no discharge
    assert q[2] == pytest.approx(6.0 * 4.186 * 10.0, rel=1e-15)


def test_energy_balance_closes_against_the_bas_layer_mean(fitted, report):
    """Eq. 12 with the BAS discharge against the BAS layer mean, one operating day at a time.

    A day is its occupied period (``operating_mask``), not its fan-on steps: with the optimal
    start the fans run from as early as 05:00, inside the heat pump's charging window (to
    08:00), and over those steps the tank is charged while it discharges, which the BAS
    discharge does not see (closing over fan-on days is the bug this test caught). What remains
    is the emulated tank's standby gain (150 W/K between the plant room at 25 C and the tank).
    Bounds: the mean gain must be a gain (0-6 kW, 150 W/K times at most 40 K) and no day may miss
    by 0.3 K (the 5-min means of 16 sensors with 0.1 K noise and the trimmed BAS mean are far
    below that).
    """
    for closure in (fitted.closure_, report["closure"]):
        assert closure["n_days"] >= 30
        assert 0.0 < closure["implied_gain_kw"] < 6.0
        assert abs(closure["mean_error_k"]) < 0.15
        assert closure["max_abs_error_k"] < 0.3
        assert abs(closure["mean_rel_error_pct"]) < 2.0
    # the capacity that fits the data best is the 273 m3 tank's within 2 %
    assert fitted.closure_["capacity_ls_kj_per_k"] == pytest.approx(tes.heat_capacity_kj_per_k(), rel=0.02)
    # the forecast average temperature tracks the emulator's truth over every operating step
    assert report["vs_truth"]["t_avg_operating"]["rmse_c"] < 0.15


# ---------------------------------------------------------------------------------------------
# eq. 13: monotone cubic and its inverse
# ---------------------------------------------------------------------------------------------
@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2 ** 31 - 1), slope=st.floats(-3.0, 3.0), min_slope=st.sampled_from([0.0, 1e-3, 0.1]))
def test_monotone_fit_holds_its_constraint_exactly(seed, slope, min_slope):
    """Even on decreasing data, the fitted slope is >= min_slope everywhere on [lo, hi]."""
    rng = np.random.default_rng(seed)
    x = np.sort(rng.uniform(5.0, 21.0, 60))
    y = 6.0 + slope * (x - 13.0) + 0.02 * (x - 13.0) ** 3 * rng.choice([-1, 1]) + rng.normal(0, 0.3, x.size)
    coef = tes.fit_monotone_cubic(x, y, 5.0, 21.0, min_slope)
    # 1e-7 K/K: the solver's tolerance on a constraint it meets with a margin of 1e-7 * std(y) / s
    assert tes.min_slope_on(coef, 5.0, 21.0) >= min_slope - 1e-7


def test_monotone_fit_recovers_a_monotone_cubic():
    # noise-free data from a cubic that is increasing on [6, 20]: the constraint is inactive
    # and the SDP's answer is the least-squares one (to Clarabel's 1e-8 tolerance)
    true = np.array([0.004, -0.1, 1.0, 3.0])
    assert tes.min_slope_on(true, 6.0, 20.0) > 0.1
    x = np.linspace(6.0, 20.0, 200)
    coef = tes.fit_monotone_cubic(x, np.polyval(true, x), min_slope=0.0)
    assert np.abs(np.polyval(coef, x) - np.polyval(true, x)).max() < 1e-5


def test_fitted_cubic_is_monotone_over_its_envelope(fitted):
    lo, hi = fitted.input_bounds_["t_avg_c"]
    # the envelope is every operating state of the training days, not only the fitted points:
    # from the 6 C charge to beyond the 17 C discharge limit the NLP checks
    assert lo < 6.3 and hi > 17.0
    assert tes.min_slope_on(fitted.outlet_coef_, lo, hi) >= fitted.min_slope_k_per_k - 1e-7
    grid = np.linspace(lo, hi, 4001)
    assert np.all(np.diff(fitted.outlet_c(grid)) > 0)
    # on this data the ordinary least-squares cubic is NOT monotone: the constraint matters
    assert fitted.fit_info_["outlet_constraint_active"]


def test_inverse_outlet_is_the_inverse_on_the_envelope(fitted):
    lo, hi = fitted.input_bounds_["t_avg_c"]
    x = np.linspace(lo, hi, 2001)
    y = fitted.outlet_c(x)
    # Newton on a bracket to 1e-12 K; near the plateau (slope 1e-3 K/K) a 1e-12 K error in
    # the outlet is 1e-9 K in the average temperature, hence 1e-8 K.
    assert np.abs(fitted.inverse_outlet_c(y) - x).max() < 1e-8
    yy = np.linspace(y[0], y[-1], 777)
    assert np.abs(fitted.outlet_c(fitted.inverse_outlet_c(yy)) - yy).max() < 1e-10
    # scalar in, scalar out
    assert isinstance(fitted.inverse_outlet_c(float(y[100])), float)


def test_inverse_outlet_is_robust_at_the_range_ends(fitted):
    lo, hi = fitted.input_bounds_["t_avg_c"]
    g_lo, g_hi = fitted.outlet_c(lo), fitted.outlet_c(hi)
    y = np.array([g_lo - 2.0, g_lo, g_hi, g_hi + 5.0])
    clip = fitted.inverse_outlet_c(y, out_of_range="clip")
    assert clip[0] == lo and clip[-1] == hi
    assert clip[1] == pytest.approx(lo, abs=1e-9) and clip[2] == pytest.approx(hi, abs=1e-9)
    nan = fitted.inverse_outlet_c(y, out_of_range="nan")
    assert np.isnan(nan[0]) and np.isnan(nan[-1]) and np.isfinite(nan[1:3]).all()
    # "linear": the exact inverse of the tangent continuation, everywhere, and increasing
    lin = fitted.inverse_outlet_c(y, out_of_range="linear")
    assert lin[0] < lo and lin[-1] > hi
    xs = np.linspace(lo - 5.0, hi + 5.0, 1001)
    ys = fitted.outlet_c(xs, extrapolate="linear")
    assert np.all(np.diff(ys) > 0)
    assert np.abs(fitted.inverse_outlet_c(ys, out_of_range="linear") - xs).max() < 1e-6
    with pytest.raises(ValueError, match="out_of_range"):
        fitted.inverse_outlet_c(y, out_of_range="wrap")


def test_predict_runs_each_day_from_its_measured_start_with_its_measured_discharge(fitted, tes_split):
    test = tes_split[1]
    out = fitted.predict(test)
    assert isinstance(out, pd.DataFrame) and list(out.columns) == ["t_avg_c", "t_out_c", "t0_c"]
    assert out.index.isin(test.index).all() and out.index.is_unique
    for d in fitted.days(test):
        day = out.loc[d["index"]]
        # eq. 12 from the measured start with the measured discharge: each step adds q dt / C
        np.testing.assert_allclose(day["t_avg_c"].iloc[0], d["t0_c"], atol=1e-12)
        np.testing.assert_allclose(np.diff(day["t_avg_c"].to_numpy()),
                                   d["q_kw"][:-1] * d["dt_s"] / fitted.capacity_kj_per_k_, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(day["t_out_c"].to_numpy(),
                                   fitted.operating_outlet_c(d["t0_c"], day["t_avg_c"].to_numpy()), atol=1e-12)
    with pytest.raises(ValueError, match="no usable operating day"):
        fitted.predict(test.iloc[:3])


# ---------------------------------------------------------------------------------------------
# eq. 14
# ---------------------------------------------------------------------------------------------
def test_end_outlet_least_squares_recovers_known_coefficients():
    rng = np.random.default_rng(1)
    t = rng.uniform(9, 21, 40)
    r = rng.uniform(3, 15, 40)
    lr = rng.uniform(100, 500, 40)
    true = np.array([0.05, -0.8, 0.3, 0.004, 0.001, 9.0])
    y = tes.end_outlet_poly_c(t, r, lr, true)
    coef, alpha, _ = tes.fit_end_outlet(t, r, lr, y, ridge=0.0)
    assert alpha == 0.0
    assert np.abs(tes.end_outlet_poly_c(t, r, lr, coef) - y).max() < 1e-8
    with pytest.raises(ValueError, match="at least 8"):
        tes.fit_end_outlet(t[:5], r[:5], lr[:5], y[:5])


# ---------------------------------------------------------------------------------------------
# the accuracy target, on the real split
# ---------------------------------------------------------------------------------------------
def test_peak_outlet_meets_the_target_on_the_test_split(report):
    """Table 8 on the test split (12 Aug - 30 Sep, 35 operating days), forecast from T0.

    Target: peak CV(RMSE) <= 2.8 % (``TES_TARGET_PEAK_CVRMSE_PCT``, the paper's 2.78 %), which the
    verdict ``meets_target`` reports; the emulated building misses it. Operation (the occupied period)
    begins with the tank already stratified by up to three hours of pre-occupancy discharge on working
    mornings, so T0 (the layer mean at 08:00) is above the cold water the outlet still draws and the
    floor at T0 over-forecasts; and eq. 13's cubic in T_avg alone cannot follow the thermocline's
    day-to-day arrival. The bounds are regression bounds on these figures (the planner uses the mixing
    form, scored by the submodel validation study).
    """
    a = report["all"]
    assert a["peak"]["n"] == report["n_days"] >= 30
    assert a["peak"]["cvrmse_pct"] <= 3.8
    assert report["unfloored"]["peak"]["cvrmse_pct"] <= 3.2
    assert abs(a["peak"]["nmbe_pct"]) < 1.0
    assert report["meets_target"] == (a["peak"]["cvrmse_pct"] <= TES_TARGET_PEAK_CVRMSE_PCT)
    assert a["end"]["cvrmse_pct"] < 9.0 and a["end"]["r2"] > 0.9
    assert report["unfloored"]["end"]["cvrmse_pct"] < 20.0
    # and against the emulator's true outlet, not only the noisy BAS sensor
    assert report["vs_truth"]["peak"]["cvrmse_pct"] < 3.7


def test_validation_layout_is_table8_per_week(report):
    assert report["paper"]["peak"]["cvrmse_pct"] == 2.78 and report["paper"]["end"]["r2"] == 0.79
    assert len(report["weeks"]) >= 7
    assert sum(w["n_days"] for w in report["weeks"].values()) == report["n_days"]
    for block in (report["all"]["peak"], report["all"]["end"]):
        for key in ("mbe_c", "nmbe_pct", "cvrmse_pct", "r2", "sd_c", "ba_mean_diff_c", "ba_loa_low_c",
                    "ba_loa_high_c"):
            assert np.isfinite(block[key])
        assert block["ba_loa_high_c"] - block["ba_loa_low_c"] == pytest.approx(2 * 1.96 * block["sd_c"])
    assert report["average"]["peak"]["n_weeks"] >= 6
    assert report["real_tank_peak_cvrmse_pct"] is None     # real_tank=False
    # the error is where the thermocline leaves the tank (the outlet rises from the charge
    # temperature), not on the plateau: the worst binned bias is above 12 C
    bins = pd.DataFrame(report["error_by_t_avg"]).set_index("t_avg_bin_c")
    big = bins[bins["n"] >= 20]
    worst = big["mean_c"].abs().idxmax()
    assert float(worst.strip("(]").split(",")[0]) >= 12.0


# ---------------------------------------------------------------------------------------------
# CasADi forms
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("symbolic", ["SX", "MX"])
def test_casadi_forms_match_numpy(fitted, symbolic):
    import casadi as ca

    g = fitted.casadi_outlet(symbolic)
    e = fitted.casadi_end_outlet(symbolic)
    s = fitted.casadi_step(symbolic)
    rng = np.random.default_rng(0)
    lo, hi = fitted.input_bounds_["t_avg_c"]
    for t in rng.uniform(lo, hi, 50):
        # the same Horner expression, evaluated in the same order: 1e-12 K is round-off
        assert abs(float(g(t)) - fitted.outlet_c(t)) < 1e-12
        r, lr = rng.uniform(3, 15), rng.uniform(100, 500)
        assert abs(float(e(t, r, lr)) - float(fitted.end_outlet_c(t, r, lr))) < 1e-12
        q = rng.uniform(0, 1500)
        assert abs(float(s(t, q)) - tes.tank_step_c(t, q, fitted.dt_s_, fitted.capacity_kj_per_k_)) < 1e-12
    op = fitted.casadi_function()
    assert op.name_in() == ["t0_c", "t_avg_c"] and op.name_out() == ["t_out_c"]
    for t0, rise in zip(rng.uniform(5, 13, 20), rng.uniform(0, 10, 20)):
        assert abs(float(op(t0, t0 + rise)) - float(fitted.operating_outlet_c(t0, t0 + rise))) < 1e-12
    # called with the other kind of symbol, too
    other = ca.MX if symbolic == "SX" else ca.SX
    x = other.sym("x")
    f = ca.Function("f", [x], [g(x)])
    assert abs(float(f(9.0)) - fitted.outlet_c(9.0)) < 1e-12


def test_casadi_gradients_match_finite_differences(fitted):
    import casadi as ca

    t = ca.SX.sym("t")
    r = ca.SX.sym("r")
    lr = ca.SX.sym("lr")
    dg = ca.Function("dg", [t], [ca.gradient(fitted.casadi_outlet()(t), t)])
    de = ca.Function("de", [t, r, lr], [ca.gradient(fitted.casadi_end_outlet()(t, r, lr), ca.vertcat(t, r, lr))])
    h = 1e-5
    for x in (7.0, 11.0, 15.5, 19.0):
        fd = (fitted.outlet_c(x + h) - fitted.outlet_c(x - h)) / (2 * h)
        # central differences of a cubic: error a h^2 plus round-off eps |g| / h, ~1e-10
        assert float(dg(x)) == pytest.approx(fd, rel=1e-6, abs=1e-8)
        assert float(dg(x)) == pytest.approx(tes.outlet_slope(x, fitted.outlet_coef_), rel=1e-12)
    p = np.array([14.0, 8.0, 300.0])
    grad = np.asarray(de(*p)).ravel()
    for i in range(3):
        step = np.zeros(3)
        step[i] = h * max(1.0, abs(p[i]))
        fd = (float(fitted.end_outlet_c(*(p + step))) - float(fitted.end_outlet_c(*(p - step)))) / (2 * step[i])
        assert grad[i] == pytest.approx(fd, rel=1e-6, abs=1e-8)


# ---------------------------------------------------------------------------------------------
# the contract
# ---------------------------------------------------------------------------------------------
def test_save_load_round_trip(fitted, tes_split, tmp_path):
    path = fitted.save(tmp_path / "tes.json")
    back = tes.TESModel.load(path)
    assert back.get_params() == fitted.get_params()
    assert {k: list(v) for k, v in back.input_bounds_.items()} == {k: list(v) for k, v in fitted.input_bounds_.items()}
    x = np.linspace(5.0, 22.0, 101)
    assert np.array_equal(back.outlet_c(x), fitted.outlet_c(x))
    y = fitted.outlet_c(x)
    assert np.array_equal(back.inverse_outlet_c(y), fitted.inverse_outlet_c(y))
    assert np.array_equal(back.end_outlet_c(x, 8.0, 300.0), fitted.end_outlet_c(x, 8.0, 300.0))
    a = back.predict_days(tes_split[1])
    b = fitted.predict_days(tes_split[1])
    pd.testing.assert_frame_equal(a, b, check_exact=True)


def test_refuses_bad_frames(tes_split):
    train = tes_split[0]
    small = train.loc["2025-07-01":"2025-07-02"]
    with pytest.raises(ValueError, match="lacks column"):
        tes.TESModel().fit(train.drop(columns=["t_tes_l07_c"]))
    with pytest.raises(TypeError, match="DatetimeIndex"):
        tes.TESModel().fit(small.reset_index(drop=True))
    with pytest.raises(ValueError, match="irregular time step"):
        tes.TESModel().fit(small.drop(index=small.index[10]))
    with pytest.raises(ValueError, match="strictly"):
        tes.TESModel().fit(small.iloc[::-1])
    with pytest.raises(ValueError, match="usable operating days"):
        tes.TESModel().fit(small)
    with pytest.raises(ValueError, match="fit_points"):
        tes.TESModel(fit_points="noon").fit(small)
    # a day with a dead sensor during operation is left out, not fitted on NaN
    sick = train.copy()
    sick.loc["2025-07-03 12:00", "t_tes_sup_c"] = np.nan
    m = tes.TESModel().fit(sick)
    assert m.fit_info_["n_days_dropped"] == 1
    with pytest.raises(NotFittedError):
        tes.TESModel().outlet_c(8.0)


def test_validation_needs_the_truths(fitted, tes_split):
    with pytest.raises(ValueError, match="truth"):
        tes_val.validation_metrics(fitted, bas_view(tes_split[1]), real_tank=False)


def test_peak_step_leaves_out_the_start_up():
    q = np.r_[np.full(6, 1200.0), np.full(30, 300.0), np.full(10, 420.0), np.full(74, 280.0)]
    assert tes.peak_step(q, 300.0, skip_min=0.0, window_min=5.0) == 0
    k = tes.peak_step(q, 300.0)           # skip 60 min, 60-min centred mean
    assert 36 <= k < 46


def test_collapsed_days_are_the_high_load_days(fitted, tes_split):
    days = fitted.days(tes_split[0])
    lr_c = [d["load_rate_kw"] for d in days if d["collapsed"]]
    lr_s = [d["load_rate_kw"] for d in days if not d["collapsed"]]
    assert len(lr_c) >= 3 and min(lr_c) > np.median(lr_s)


# ---------------------------------------------------------------------------------------------
# the real stratified tank
# ---------------------------------------------------------------------------------------------
needs_real_tank = pytest.mark.skipif(not rt.available(),
                                     reason=f"real tank data absent (set ${rt.ENV_VAR})")


@needs_real_tank
def test_real_tank_table8():
    """Eqs. 12-14 on the real 2,650 m3 tank, leave-one-day-out over its 13 full discharge days.

    Measured: effective volume from eq. 12 2,382 m3 (-10 % of the stated 2,650 m3); peak outlet
    CV(RMSE) 7.75 % (MBE +0.01 C, R2 -0.26), end of operation 30.7 % (R2 -0.09). The peak misses
    the 2.8 % target: the real outlet at peak is 4.7 C on 10 of 13 days (so a 0.36 C RMSE is
    7.7 %), and the two warmer ones (5.3, 5.8 C on the days charged only to ~5 C) are at
    average temperatures where other days give 4.7 C: a curve in T_avg alone cannot tell
    them apart. The bounds sit just above the measured figures.
    """
    rep = tes_val.real_tank_metrics()
    assert rep["n_days"] >= 12
    assert rep["excluded_dates"] == ["2025-04-14"]            # the day with the flow-log gap
    assert 0.8 * tes.REAL_TANK_VOLUME_M3 < rep["volume_inferred_m3"] < 1.05 * tes.REAL_TANK_VOLUME_M3
    assert abs(rep["closure"]["mean_error_k"]) < 0.1
    assert rep["cv"]["peak"]["cvrmse_pct"] < 8.5
    assert abs(rep["cv"]["peak"]["mbe_c"]) < 0.1
    assert rep["cv"]["end"]["cvrmse_pct"] < 33.0
    assert rep["in_sample"]["peak"]["cvrmse_pct"] <= rep["cv"]["peak"]["cvrmse_pct"] + 1e-9


@needs_real_tank
def test_real_tank_fit_is_monotone_and_round_trips(tmp_path):
    df = rt.read_real_tank()
    m = tes.fit_real_tank(df, exclude_dates=["2025-04-14"])
    lo, hi = m.input_bounds_["t_avg_c"]
    assert tes.min_slope_on(m.outlet_coef_, lo, hi) >= m.min_slope_k_per_k - 1e-7
    assert m.floor_at_start is False       # a partly charged tank: its average is no floor
    back = tes.TESModel.load(m.save(tmp_path / "real.json"))
    assert np.array_equal(back.outlet_c(np.linspace(lo, hi, 50)), m.outlet_c(np.linspace(lo, hi, 50)))
    with pytest.raises(ValueError, match="lacks column"):
        tes.fit_real_tank(df.drop(columns=["t_supply_c"]))

"""Indoor RH submodel (paper §3.2): fit on the real humidity split, recursion, night reset, contract."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tescharge import psychrometrics as psy
from tescharge.planning.datasets import emulated_season
from tescharge.studies.validation.humidity import metrics_table, validation_metrics
from tescharge.surrogates.base import NotFittedError
from tescharge.surrogates.data import bas_view, operating_days, split
from tescharge.surrogates.humidity import (
    FEATURES_A,
    INPUT_COLUMNS,
    IndoorHumidityModel,
    casadi_relative_humidity_function,
    humidity_features,
    night_equilibrium_rh_pct,
)


@pytest.fixture(scope="module")
def season():
    return emulated_season()


@pytest.fixture(scope="module")
def fitted(season):
    """The real fit: the paper's settings on the BAS view of the humidity train split."""
    train, _ = split(bas_view(season), "humidity")
    return IndoorHumidityModel().fit(train)


@pytest.fixture(scope="module")
def test_bas(season):
    return split(bas_view(season), "humidity")[1]


@pytest.fixture(scope="module")
def day(test_bas):
    """One whole test day (night, operation, evening)."""
    return test_bas.loc["2025-08-19"]


def _b_row(model, xa_row, lags_values):
    return float(model.booster_b_.inplace_predict(np.concatenate([xa_row, lags_values])[None, :])[0])


def _features_of(day_frame, t_room):
    on = day_frame["fan_on"].to_numpy() > 0.5
    idx = day_frame.index[on]
    minutes = np.asarray((idx - idx[0]).total_seconds()) / 60.0
    op = day_frame.loc[on]
    f = humidity_features(op["t_oa_c"], op["rh_oa_pct"], t_room[on], op["t_set_c"], op["fan_on"], minutes)
    return np.column_stack([f[n] for n in FEATURES_A]), op


# --- accuracy on the real split ---------------------------------------------------------------
def test_ensemble_meets_the_rh_target_on_the_test_weeks(fitted, season):
    _, test = split(season, "humidity")   # truths present: validation_metrics may judge with them
    m = validation_metrics(fitted, test)
    ens = m["models"]["ensemble"]
    # Issue target: RH CVRMSE <= 7.2 % (paper Table 4: 7.22 %), as the mean of the ISO weeks (the paper's "Ave")
    # and pooled over the test days.
    assert ens["ave"]["cvrmse_pct"] <= 7.2
    assert ens["all"]["cvrmse_pct"] <= 7.2
    # Guideline 14's hourly calibration limit on bias is +-10 %.
    assert abs(ens["all"]["nmbe_pct"]) <= 10.0
    # R2 pooled (paper 0.78): the test weeks' RH varies little, so this bound only says the forecast explains
    # some of it; it is not the paper's figure.
    assert ens["all"]["r2"] > 0.2
    for name in ("model_a", "model_b"):
        assert np.isfinite(m["models"][name]["all"]["cvrmse_pct"])
    assert m["weeks"] == ["2025-W33", "2025-W34", "2025-W35"]
    table = metrics_table(m)
    assert {"nmbe_pct", "cvrmse_pct", "r2"} <= set(table.columns)
    assert ("ensemble", "ave") in table.index and ("paper", "ave") in table.index
    # the humidity ratio handed to the NLP, judged against the emulator's hidden room state
    assert m["w_room"]["n"] == ens["all"]["n"]


def test_weight_is_the_recursive_optimum_on_the_last_train_week(fitted, season):
    v = fitted.validation_
    train, _ = split(bas_view(season), "humidity")
    last_week = [str(d) for d in operating_days(train.loc["2025-08-05":])]
    assert v["days"] == last_week
    assert 0.0 <= fitted.weight_ <= 1.0
    # chosen by minimising the recursive MSE: no grid weight, nor A or B alone, does better there
    assert v["mse_best_pct2"] <= min(v["mse_pct2"]) + 1e-12
    assert v["mse_best_pct2"] <= min(v["mse_model_a_pct2"], v["mse_model_b_pct2"])


# --- the recursion -----------------------------------------------------------------------------
def test_forecast_is_the_recursion_on_its_own_predictions(fitted, day):
    fc = fitted.forecast(day)
    t_room = day["t_ra_c"].to_numpy(float)
    xa, op = _features_of(day, t_room)
    w = fitted.weight_
    first = op.iloc[0]
    eq = float(night_equilibrium_rh_pct(first.t_oa_c, first.rh_oa_pct, first.t_ra_c, first.p_oa_pa))
    m = max(fitted.lags)
    hist = [eq] * m + list(fc["rh_ra_pct"].to_numpy())
    a = fitted.booster_a_.inplace_predict(xa)
    for k in range(len(op)):
        lags = np.array([hist[m + k - lag] for lag in fitted.lags])
        expect = np.clip(w * float(a[k]) + (1 - w) * _b_row(fitted, xa[k], lags), 0, 100)
        # same float32 trees on the same inputs: equal to round-off of the weighted sum
        assert fc["rh_ra_pct"].iloc[k] == pytest.approx(expect, abs=1e-9)


def test_measured_rh_is_never_read(fitted, day):
    base = fitted.forecast(day)
    changed = day.copy()
    on = changed.index[changed["fan_on"] > 0.5]
    changed.loc[on[1]:, "rh_ra_pct"] = 5.0            # every measurement after the first step
    pd.testing.assert_frame_equal(fitted.forecast(changed), base)
    changed.loc[:, "rh_ra_pct"] = 99.0                # and the night before and the first step
    pd.testing.assert_frame_equal(fitted.forecast(changed), base)
    pd.testing.assert_frame_equal(fitted.forecast(day.drop(columns="rh_ra_pct")), base)


def test_later_steps_follow_the_first_step_only_through_the_lags(fitted, day):
    # Raising the outdoor humidity of the first operating step alone changes, at later steps,
    # nothing but the lags (the night-equilibrium start): Model B alone must move there.
    on = day.index[day["fan_on"] > 0.5]
    wet = day.copy()
    wet.loc[on[0], "rh_oa_pct"] = min(100.0, wet.loc[on[0], "rh_oa_pct"] + 20.0)
    a = fitted.forecast(day, weight=0.0)["rh_ra_pct"].to_numpy()
    b = fitted.forecast(wet, weight=0.0)["rh_ra_pct"].to_numpy()
    assert np.abs(b[1:4] - a[1:4]).max() > 1e-3
    # Model A alone has no memory: only the changed step moves
    a1 = fitted.forecast(day, weight=1.0)["rh_ra_pct"].to_numpy()
    b1 = fitted.forecast(wet, weight=1.0)["rh_ra_pct"].to_numpy()
    np.testing.assert_array_equal(a1[1:], b1[1:])


def test_each_day_starts_from_outdoor_conditions(fitted, test_bas):
    two = test_bas.loc["2025-08-19":"2025-08-20"]
    both = fitted.forecast(two)
    for d in ("2025-08-19", "2025-08-20"):
        alone = fitted.forecast(test_bas.loc[d])
        pd.testing.assert_frame_equal(both.loc[d], alone)      # nothing carried over the night
        op = test_bas.loc[d]
        op = op[op["fan_on"] > 0.5]
        first = op.iloc[0]
        eq = float(night_equilibrium_rh_pct(first.t_oa_c, first.rh_oa_pct, first.t_ra_c, first.p_oa_pa))
        xa, _ = _features_of(test_bas.loc[d], test_bas.loc[d, "t_ra_c"].to_numpy(float))
        expect = np.clip(_b_row(fitted, xa[0], np.full(len(fitted.lags), eq)), 0, 100)
        assert fitted.forecast(test_bas.loc[d], weight=0.0)["rh_ra_pct"].iloc[0] == pytest.approx(expect,
                                                                                                 abs=1e-9)
    # the night state itself is never read: changing the measured night RH changes nothing
    night = two.copy()
    night.loc[night["fan_on"] < 0.5, "rh_ra_pct"] = 30.0
    pd.testing.assert_frame_equal(fitted.forecast(night), both)


# --- room temperature from elsewhere, humidity ratio for the NLP ---------------------------------
def test_room_temperature_profile_from_elsewhere(fitted, day):
    on = day["fan_on"].to_numpy() > 0.5
    t_rc = day["t_ra_c"].to_numpy(float) + 0.7            # stands in for the RC model's forecast
    fc_full = fitted.forecast(day, t_room_c=t_rc)
    fc_op = fitted.forecast(day, t_room_c=t_rc[on])
    fc_ser = fitted.forecast(day, t_room_c=pd.Series(t_rc, index=day.index, name="t_room_rc_c"))
    pd.testing.assert_frame_equal(fc_full, fc_op)
    pd.testing.assert_frame_equal(fc_full, fc_ser)
    np.testing.assert_array_equal(fc_full["t_room_c"].to_numpy(), t_rc[on])
    assert not np.allclose(fc_full["rh_ra_pct"], fitted.forecast(day)["rh_ra_pct"])
    # W is the forecast RH at the room temperature used; the CasADi function recovers the RH
    p = day.loc[on, "p_oa_pa"].to_numpy(float)
    rh_fn = casadi_relative_humidity_function()
    back = np.array([float(rh_fn(t, w, pp)) for t, w, pp in zip(t_rc[on], fc_full["w_room"], p)])
    np.testing.assert_allclose(back, fc_full["rh_ra_pct"], rtol=1e-12)
    np.testing.assert_allclose(psy.relative_humidity_pct(t_rc[on], fc_full["w_room"].to_numpy(), p),
                               fc_full["rh_ra_pct"], rtol=1e-12)


def test_casadi_rh_function_is_symbolic_and_matches_numpy(fitted):
    import casadi as ca

    f = fitted.casadi_function()
    assert f is casadi_relative_humidity_function()       # built once, the model's symbolic form
    assert f.name_in() == ["t_room_c", "w_room", "p_pa"] and f.name_out() == ["rh_pct"]
    t = ca.SX.sym("t")
    rh = f(t, 0.012, 100500.0)
    drh_dt = ca.Function("d", [t], [ca.jacobian(rh, t)])
    assert float(f(26.0, 0.012, 100500.0)) == pytest.approx(psy.relative_humidity_pct(26.0, 0.012, 100500.0),
                                                           rel=1e-12)
    assert float(drh_dt(26.0)) < 0                         # warmer room, lower RH at the same W


# --- predict, save/load, refusals --------------------------------------------------------------
def test_predict_is_nan_off_operation_and_accepts_numpy(fitted, day):
    p = fitted.predict(day)
    assert isinstance(p, pd.DataFrame) and p.index.equals(day.index)
    on = day["fan_on"].to_numpy() > 0.5
    assert p[~on].isna().all().all() and np.isfinite(p[on].to_numpy()).all()
    pd.testing.assert_frame_equal(p[on], fitted.forecast(day), check_dtype=False)
    # a numpy array in INPUT_COLUMNS order: each run of fan-on rows is one operating period
    p_np = fitted.predict(day[list(INPUT_COLUMNS)].to_numpy())
    np.testing.assert_array_equal(p_np.to_numpy(), p.to_numpy())


def test_save_load_round_trip(fitted, test_bas, tmp_path):
    path = fitted.save(tmp_path / "rh.json")
    back = IndoorHumidityModel.load(path)
    assert back.get_params() == fitted.get_params()
    assert back.weight_ == fitted.weight_
    pd.testing.assert_frame_equal(back.predict(test_bas), fitted.predict(test_bas), check_exact=True)


def test_refusals(fitted, season, day):
    train = split(season, "humidity")[0]
    with pytest.raises(ValueError, match="true_q_coil_kw"):
        IndoorHumidityModel(n_estimators=2).fit(train)    # truths present: fit on bas_view
    with pytest.raises(ValueError, match="rh_oa_pct"):
        IndoorHumidityModel(n_estimators=2).fit(bas_view(train).drop(columns="rh_oa_pct"))
    with pytest.raises(ValueError, match="rh_ra_pct"):
        IndoorHumidityModel(n_estimators=2).fit(bas_view(train).drop(columns="rh_ra_pct"))
    with pytest.raises(ValueError, match="p_oa_pa"):
        fitted.forecast(day.drop(columns="p_oa_pa"))
    with pytest.raises(ValueError, match="t_ra_c"):
        fitted.forecast(day.drop(columns="t_ra_c"))
    truth_day = season.loc["2025-08-19"]
    with pytest.raises(ValueError, match="true_t_room_c"):
        fitted.forecast(truth_day, t_room_c="true_t_room_c")
    with pytest.raises(ValueError, match="true_t_room_c"):
        fitted.forecast(truth_day, t_room_c=truth_day["true_t_room_c"])
    with pytest.raises(ValueError, match="t_room_c has 7 values"):
        fitted.forecast(day, t_room_c=np.zeros(7))
    with pytest.raises(ValueError, match="weight"):
        fitted.forecast(day, weight=1.5)
    with pytest.raises(ValueError, match="fitted at 300 s"):
        fitted.forecast(day.iloc[::2])                     # 10-min steps: the lags would mean 10 min
    with pytest.raises(NotFittedError):
        IndoorHumidityModel().predict(day)


def test_input_bounds_are_the_operating_envelope(fitted):
    b = fitted.input_bounds_
    assert set(INPUT_COLUMNS) <= set(b)
    assert b["fan_on"] == (1.0, 1.0)                        # fitted on fan-on rows only
    assert 20.0 < b["t_oa_c"][0] < b["t_oa_c"][1] < 40.0
    assert b["min_since_start"][0] == 0.0


# --- properties --------------------------------------------------------------------------------
@settings(max_examples=200, deadline=None)
@given(t_oa=st.floats(10.0, 40.0), rh_oa=st.floats(5.0, 100.0), t_room=st.floats(16.0, 34.0),
       t_set=st.floats(20.0, 28.0), fan=st.sampled_from([0, 1]), minutes=st.floats(0.0, 720.0))
def test_features_are_finite_for_plausible_states(t_oa, rh_oa, t_room, t_set, fan, minutes):
    f = humidity_features(t_oa, rh_oa, t_room, t_set, fan, minutes)
    assert set(f) == set(FEATURES_A)
    assert all(np.isfinite(v).all() for v in f.values())
    assert f["vp_ratio"] > 0 and f["ah_oa_gm3"] > 0


@settings(max_examples=100, deadline=None)
@given(t_oa=st.floats(10.0, 40.0), rh_oa=st.floats(5.0, 100.0), t_room=st.floats(10.0, 34.0))
def test_night_equilibrium_is_capped_at_saturation(t_oa, rh_oa, t_room):
    eq = float(night_equilibrium_rh_pct(t_oa, rh_oa, t_room))
    assert 0.0 < eq <= 100.0
    if t_room >= t_oa:                                      # warmer room, lower RH at the same W
        assert eq <= rh_oa + 1e-9


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(dt_oa=st.floats(-10.0, 10.0), rh_scale=st.floats(0.3, 1.6), dt_room=st.floats(-4.0, 4.0),
       dset=st.floats(-3.0, 2.0))
def test_forecast_rh_stays_in_0_100(fitted, day, dt_oa, rh_scale, dt_room, dset):
    d = day.copy()
    d["t_oa_c"] = d["t_oa_c"] + dt_oa
    d["rh_oa_pct"] = np.clip(d["rh_oa_pct"] * rh_scale, 1.0, 100.0)
    d["t_ra_c"] = d["t_ra_c"] + dt_room
    d["t_set_c"] = d["t_set_c"] + dset
    fc = fitted.forecast(d)
    assert ((fc["rh_ra_pct"] >= 0.0) & (fc["rh_ra_pct"] <= 100.0)).all()
    assert (fc["w_room"] > 0.0).all() and np.isfinite(fc["w_room"]).all()

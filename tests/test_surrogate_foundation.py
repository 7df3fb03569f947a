"""Guideline 14 metrics, the surrogate contract, and the BAS-only data views."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import xgboost as xgb
from hypothesis import given, settings
from hypothesis import strategies as st

from tescharge.metrics import cvrmse_pct, guideline14, nmbe_pct, r2
from tescharge.surrogates.base import NotFittedError, Surrogate, bounds_of
from tescharge.surrogates.data import SPLITS, bas_view, iso_weeks, require_columns, select_days, split


# --- metrics ----------------------------------------------------------------------------------
def test_guideline14_by_hand():
    y = np.array([10.0, 12.0, 14.0, 16.0])
    f = np.array([11.0, 11.0, 15.0, 15.0])
    # n - p = 3 degrees of freedom, mean 13
    assert nmbe_pct(y, f) == pytest.approx(100 * 0.0 / (3 * 13))
    assert cvrmse_pct(y, f) == pytest.approx(100 * np.sqrt(4 / 3) / 13)
    assert r2(y, f) == pytest.approx(1 - 4 / 20)


def test_nmbe_sign_is_positive_when_the_model_under_predicts():
    y = np.array([10.0, 10.0, 10.0])
    assert nmbe_pct(y, y - 1.0) > 0
    assert nmbe_pct(y, y + 1.0) < 0


def test_metrics_drop_nan_pairs_and_refuse_mismatch():
    y = np.array([1.0, 2.0, np.nan, 4.0])
    f = np.array([1.0, 2.0, 3.0, np.nan])
    assert guideline14(y, f)["n"] == 2
    with pytest.raises(ValueError, match="differ in length"):
        cvrmse_pct(y, f[:3])


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(1.0, 100.0), min_size=3, max_size=40))
def test_perfect_prediction(y):
    y = np.asarray(y)
    m = guideline14(y, y)
    assert m["nmbe_pct"] == 0 and m["cvrmse_pct"] == 0 and m["rmse"] == 0
    if np.ptp(y) > 0:
        assert m["r2"] == 1.0


# --- the contract -----------------------------------------------------------------------------
class _Toy(Surrogate):
    _params = ("alpha", "label")
    _fitted = ("coef_", "input_bounds_", "names_")
    _boosters = ("booster_",)

    def __init__(self, alpha=1.0, label="x"):
        self.alpha = alpha
        self.label = label

    def fit(self, frame):
        self.coef_ = np.array([self.alpha, 2.0])
        self.input_bounds_ = bounds_of(frame, ["a"])
        self.names_ = ["a"]
        d = xgb.DMatrix(frame[["a"]].to_numpy(), label=frame["b"].to_numpy())
        self.booster_ = xgb.train({"max_depth": 2, "seed": 0, "nthread": 1}, d, num_boost_round=5)
        return self

    def predict(self, a):
        self._check_fitted()
        return self.booster_.predict(xgb.DMatrix(np.asarray(a, float).reshape(-1, 1))) + self.coef_[0]


def test_save_load_round_trip_is_exact(tmp_path):
    frame = pd.DataFrame({"a": np.linspace(0, 1, 50), "b": np.sin(np.linspace(0, 3, 50))})
    m = _Toy(alpha=0.5, label="y").fit(frame)
    path = m.save(tmp_path / "toy.json")
    back = _Toy.load(path)
    assert back.get_params() == {"alpha": 0.5, "label": "y"}
    assert back.input_bounds_ == {"a": (0.0, 1.0)} == m.input_bounds_
    np.testing.assert_array_equal(back.coef_, m.coef_)
    x = np.linspace(-0.2, 1.2, 17)
    np.testing.assert_array_equal(back.predict(x), m.predict(x))
    assert "pickle" not in path.read_text()


def test_unfitted_and_wrong_model_are_refused(tmp_path):
    with pytest.raises(NotFittedError, match="not fitted"):
        _Toy().predict([0.1])
    frame = pd.DataFrame({"a": [0.0, 1.0, 2.0], "b": [1.0, 0.0, 1.0]})
    path = _Toy().fit(frame).save(tmp_path / "toy.json")

    class _Other(_Toy):
        pass

    with pytest.raises(ValueError, match="holds a '_Toy' model, not _Other"):
        _Other.load(path)


# --- data views -------------------------------------------------------------------------------
def _frame():
    idx = pd.date_range("2025-07-01", "2025-09-30 23:55", freq="5min", tz="Asia/Seoul")
    return pd.DataFrame({"t_ra_c": 26.0, "fan_on": 0, "true_t_lim_c": 12.0}, index=idx)


def test_bas_view_hides_truths_and_inputs_cannot_be_truths():
    f = _frame()
    assert list(bas_view(f).columns) == ["t_ra_c", "fan_on"]
    with pytest.raises(ValueError, match=r"hidden truth column\(s\) \['true_t_lim_c'\]"):
        require_columns(f, ["t_ra_c", "true_t_lim_c"], "Model.fit")
    with pytest.raises(ValueError, match=r"Model.fit: frame lacks column\(s\) \['t_sa_c'\]"):
        require_columns(f, ["t_sa_c"], "Model.fit")


def test_splits_follow_the_calendar():
    f = _frame()
    train, test = split(f, "zone_load")
    assert train.index[0].isoformat() == "2025-07-01T00:00:00+09:00"
    assert len(set(train.index.date)) == 14 and len(set(test.index.date)) == 28
    assert train.index[-1] < test.index[0]
    for model in SPLITS:
        a, b = split(f, model)
        assert len(a) and len(b) and a.index[-1] < b.index[0]
    assert len(select_days(f, "2025-08-15", "2025-08-15")) == 288
    weeks = iso_weeks(select_days(f, "2025-07-07", "2025-07-20"))
    assert [w for w, _ in weeks] == ["2025-W28", "2025-W29"]


# --- the four submodels' shared contract -------------------------------------------------------
UNIT_SUFFIXES = ("_c", "_k", "_kw", "_pct", "_pa", "_kgs")
UNITLESS = {"w_room"}  # a humidity ratio [kg/kg]


def _contract_day(season_bas):
    """Two operating days of the BAS view, with the smooth limit's inputs at the measured state."""
    day = select_days(season_bas, "2025-08-20", "2025-08-21").copy()
    day["q_req_kw"] = 90.0
    return day


@pytest.mark.parametrize("name", ["humidity", "zone_load", "tes", "coil_limit"])
def test_the_four_submodels_share_fit_predict_and_casadi_function(submodels, season_bas, name):
    import casadi as ca

    model = getattr(submodels, name)
    frame = _contract_day(season_bas)
    assert isinstance(model, Surrogate) and callable(model.fit) and model.is_fitted
    out = model.predict(frame)
    assert isinstance(out, pd.DataFrame) and len(out) and out.index.isin(frame.index).all()
    assert all(c.endswith(UNIT_SUFFIXES) or c in UNITLESS for c in out.columns), list(out.columns)
    fn = model.casadi_function()
    assert isinstance(fn, ca.Function)
    assert all(n.endswith(UNIT_SUFFIXES) or n in UNITLESS or n in ("x", "d", "x_next")
               for n in fn.name_in() + fn.name_out())
    # the symbolic form gives the numeric prediction
    if name == "humidity":
        on = out.dropna()
        rh = fn(on["t_room_c"].to_numpy(), on["w_room"].to_numpy(), frame.loc[on.index, "p_oa_pa"].to_numpy())
        np.testing.assert_allclose(np.asarray(rh).ravel(), on["rh_ra_pct"], atol=1e-9)
    elif name == "tes":
        got = np.asarray(fn(out["t0_c"].to_numpy()[None, :], out["t_avg_c"].to_numpy()[None, :])).ravel()
        if model.start_floor:  # the problem adds the start check; the prediction floors at the charge
            got = np.maximum(got, out["t0_c"].to_numpy())
        np.testing.assert_allclose(got, out["t_out_c"], atol=1e-9)
    elif name == "coil_limit":
        got = fn(frame["q_req_kw"].to_numpy()[None, :], frame["t_ra_c"].to_numpy()[None, :],
                 frame["rh_ra_pct"].to_numpy()[None, :])
        np.testing.assert_allclose(np.asarray(got).ravel(), out["t_lim_c"], atol=1e-8)
    else:  # one step of the open-loop form is the model's discrete matrices
        ol = model.discrete_matrices()
        x, q, d = np.array([26.0, 27.0]), 50.0, np.array([30.0, 400.0, 1.0])
        x_next, t_mean = fn(x, q, d)
        np.testing.assert_allclose(np.asarray(x_next).ravel(), ol.A @ x + ol.B_q.ravel() * q + ol.B_d @ d, atol=1e-12)
        assert np.isfinite(float(t_mean))

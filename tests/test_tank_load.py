"""The tank-load grey box, the plate exchanger's approach and the mixing outlet form, on synthetic data with
known answers (the fits on the emulated season are exercised by tests/test_calibration.py)."""
from __future__ import annotations

import casadi as ca
import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tescharge import psychrometrics as psy
from tescharge.surrogates.plate_hx import PlateHXModel
from tescharge.surrogates.tank_load import TankLoadModel, oa_latent_kw, tank_load_kw
from tescharge.surrogates.tes import MIXING_BOUNDS, fit_mixing_outlet, mixing_start_c, outlet_mixing_c

COEF = (4.2, 0.9, 0.2, -40.0)


class _Zone:
    """A zone-load stand-in: a known room load and room temperature per step."""

    def predict(self, day):
        h = day.index.hour + day.index.minute / 60.0
        return pd.DataFrame({"q_req_kw": 40.0 + 30.0 * np.sin(np.pi * (h - 6) / 14) + day.index.day % 5,
                             "t_room_c": 25.5 + 0.05 * (h - 8)}, index=day.index)


def _frame(days=8, coef=COEF, t_coil=13.0):
    idx = pd.date_range("2025-07-07", periods=288 * days, freq="5min", tz="Asia/Seoul")
    h = idx.hour + idx.minute / 60.0
    on = ((h >= 8) & (h < 18) & (idx.day_of_week < 5)).astype(float)
    t_oa = 28.0 + 4.0 * np.sin(np.pi * (h - 9) / 12) + (idx.day % 3)
    rh = 60.0 + 10.0 * np.cos(np.pi * h / 12)
    p = np.full(len(idx), psy.P_ATM_PA)
    f = pd.DataFrame({"t_oa_c": t_oa, "rh_oa_pct": rh, "p_oa_pa": p, "t_sa_c": np.full(len(idx), t_coil),
                      "fan_on": on, "occupied_on": on}, index=idx)
    zone = _Zone().predict(f)
    w_oa = psy.humidity_ratio(t_oa, rh, p)
    q = tank_load_kw(coef, zone["q_req_kw"].to_numpy(), t_oa, zone["t_room_c"].to_numpy(), oa_latent_kw(w_oa, t_coil, p))
    f["t_tes_sup_c"] = 6.0
    f["t_tes_ret_c"] = 11.0
    f["m_tes_kgs"] = np.where(on > 0, q / (psy.CP_WATER_KJ_PER_KGK * 5.0), 0.0)
    return f


def test_tank_load_fit_recovers_known_coefficients():
    m = TankLoadModel().fit(_frame(), zone_load=_Zone())
    np.testing.assert_allclose(m.coef_, COEF, rtol=1e-6, atol=1e-6)
    assert m.t_coil_c_ == pytest.approx(13.0)
    assert m.fit_info_["daily_cvrmse_pct"] < 1e-6 and m.fit_info_["n_days"] == 6  # weekdays only


def test_tank_load_is_linear_and_the_same_in_casadi():
    q, t_oa, t_room, lat = ca.SX.sym("q"), ca.SX.sym("t_oa"), ca.SX.sym("t_room"), ca.SX.sym("lat")
    fn = ca.Function("f", [q, t_oa, t_room, lat], [tank_load_kw(COEF, q, t_oa, t_room, lat)])
    x = (50.0, 31.0, 26.0, 12.0)
    assert float(fn(*x)) == pytest.approx(tank_load_kw(COEF, *x), abs=1e-12)
    # exactly linear: the Hessian in (q, t_room) - the shaping mode's decisions - is zero
    assert ca.hessian(tank_load_kw(COEF, q, t_oa, t_room, lat), ca.vertcat(q, t_room))[0].nnz() == 0


def test_tank_load_refuses_what_it_cannot_fit():
    with pytest.raises(ValueError, match="zone_load"):
        TankLoadModel().fit(_frame())
    with pytest.raises(ValueError, match="t_tes_ret_c"):
        TankLoadModel().fit(_frame().drop(columns="t_tes_ret_c"), zone_load=_Zone())
    with pytest.raises(ValueError, match="operating day"):
        TankLoadModel().fit(_frame(days=3), zone_load=_Zone())


def test_plate_hx_recovers_a_linear_approach():
    f = _frame()
    q = f["m_tes_kgs"] * psy.CP_WATER_KJ_PER_KGK * 5.0
    f["t_chws_c"] = f["t_tes_sup_c"] + 0.02 + 6e-4 * q
    m = PlateHXModel().fit(f)
    np.testing.assert_allclose(m.coef_, (0.02, 6e-4), rtol=1e-6)
    assert m.approach_k(np.array([0.0, 100.0])) == pytest.approx([0.02, 0.08])
    assert float(ca.Function("a", [x := ca.SX.sym("q")], [m.approach_k(x)])(100.0)) == pytest.approx(0.08)
    with pytest.raises(ValueError, match="50"):
        PlateHXModel().fit(f.iloc[:126])  # 30 operating steps


_coef = st.tuples(st.floats(2.0, 12.0), st.floats(MIXING_BOUNDS[0][1], 0.0), st.floats(-1.5, 1.0), st.floats(-0.5, 0.5))


@settings(max_examples=60, deadline=None)
@given(coef=_coef, t0=st.floats(5.0, 13.0), rise=st.floats(0.0, 14.0))
def test_mixing_outlet_rises_with_the_charge_and_with_the_rise(coef, t0, rise):
    """Strictly increasing in T0 at fixed rise (the slope is at least 1: what makes every step's largest charge a
    unique root) and non-decreasing in the rise at fixed T0 (strictly in exact arithmetic; before the
    breakthrough the slope is below double precision)."""
    h = 1e-4
    g = outlet_mixing_c
    assert g(t0 + h, t0 + h + rise, coef) - g(t0, t0 + rise, coef) >= 0.999 * h
    assert g(t0, t0 + rise + h, coef) >= g(t0, t0 + rise, coef)


@settings(max_examples=40, deadline=None)
@given(coef=_coef, t0=st.floats(5.5, 12.5), rise=st.floats(0.5, 12.0))
def test_largest_start_inverts_the_mixing_outlet(coef, t0, rise):
    limit = outlet_mixing_c(t0, t0 + rise, coef)
    assert mixing_start_c(np.array([limit]), np.array([rise]), coef)[0] == pytest.approx(t0, abs=1e-9)


def test_mixing_outlet_is_the_same_in_casadi_and_its_fit_recovers_it():
    coef = (7.2, -0.7, -0.1, -0.3)
    t0, ta = ca.SX.sym("t0"), ca.SX.sym("ta")
    fn = ca.Function("g", [t0, ta], [outlet_mixing_c(t0, ta, coef)])
    assert float(fn(8.0, 15.0)) == pytest.approx(outlet_mixing_c(8.0, 15.0, coef), abs=1e-12)
    rng = np.random.default_rng(3)
    t0s = rng.uniform(5.0, 12.0, 400)
    avg = t0s + rng.uniform(0.0, 12.0, 400)
    fitted, info = fit_mixing_outlet(t0s, avg, outlet_mixing_c(t0s, avg, coef))
    np.testing.assert_allclose(fitted, coef, atol=1e-4)
    assert info["rmse_k"] < 1e-6 and info["n_points"] == 400
    # the cold water as its own input: the fully charged tank's T_cold = T0 is the default
    assert outlet_mixing_c(8.0, 15.0, coef, t_cold_c=8.0) == outlet_mixing_c(8.0, 15.0, coef)
    with pytest.raises(ValueError, match="at least 8"):
        fit_mixing_outlet([6.0] * 3, [7.0] * 3, [6.0] * 3)


def test_days_the_plant_did_not_keep_up_with_are_left_out():
    """Two days with the coil valve fully open for an hour deliver half their load (the coils starved): the fit
    leaves them out and still recovers the coefficients; keeping every day does not."""
    f = _frame(days=10)
    f["valve_pct"] = 60.0
    starved = [d for d in sorted(set(f.index.date)) if d.weekday() < 5][:2]
    for d in starved:
        sel = (f.index.date == d) & (f["occupied_on"].to_numpy() > 0)
        f.loc[sel, "m_tes_kgs"] *= 0.5
        hour = np.flatnonzero(sel)[:12]
        f.iloc[hour, f.columns.get_loc("valve_pct")] = 100.0
    m = TankLoadModel().fit(f, zone_load=_Zone())
    np.testing.assert_allclose(m.coef_, COEF, rtol=1e-6, atol=1e-6)
    assert m.fit_info_["days_left_out"] == [str(d) for d in starved] and m.fit_info_["n_days"] == 6
    every = TankLoadModel(max_saturated_min=float("inf")).fit(f, zone_load=_Zone())
    assert not np.allclose(every.coef_, COEF, rtol=1e-3)


def test_charging_model_bounds_what_one_night_can_reach():
    from tescharge.surrogates.charging import ChargingModel

    idx = pd.date_range("2025-07-07", periods=288 * 4, freq="5min", tz="Asia/Seoul")
    h = idx.hour
    q = np.where((h >= 22) | (h < 8), 480.0, 0.0)
    q[idx.date == idx[0].date()] *= 0.5                   # the first night (and the morning) at half output
    m = ChargingModel().fit(pd.DataFrame({"q_hp_kw": q}, index=idx))
    assert m.night_kwh_max_ == pytest.approx(480.0 * 10.0)  # 22:00-08:00 at full output
    cap = 1.1424e6                                         # 273 m3 of water [kJ/K]
    assert m.coldest_start_c(20.0, cap) == pytest.approx(20.0 - 4800.0 * 3600.0 / cap)
    with pytest.raises(ValueError, match="q_hp_kw"):
        ChargingModel().fit(pd.DataFrame({"x": q}, index=idx))

"""Tests of tescharge.surrogates.zone_load (the 4R2C zone load model, paper §3.3).

1. the physics: exact discretisation against a fine numerical integration, the
   closed form against ``scipy.linalg.expm``, the BAS load estimate by hand;
2. identification: known parameters recovered from data simulated by the same structure;
3. the real calibration on the paper's split (first two weeks train, next four test)
   against the issue's targets; positivity of R and C;
4. the CasADi embedding: the same matrices as a CasADi recursion give the same numbers;
5. the contract: save/load round trip, refusing bad frames;
6. property (hypothesis): more outdoor heat never lowers the required heat.

Every tolerance says where its size comes from.
"""
from __future__ import annotations

import casadi as ca
import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from tescharge import psychrometrics as psy
from tescharge.planning.datasets import emulated_season
from tescharge.studies.validation.paper import ZONE_LOAD_TARGETS
from tescharge.studies.validation.zone_load import validation_metrics
from tescharge.surrogates.base import NotFittedError
from tescharge.surrogates.data import bas_view, saturated_mask, select_days, split
from tescharge.surrogates.zone_load import (
    PHYSICAL,
    PHYSICAL_BOUNDS,
    SUPPLY_AIR_KGS,
    ZoneLoadModel,
    building_load_kw,
    continuous_matrices,
    measured_sensible_load_kw,
    office_gain_fraction,
    zoh_discretise,
    zoh_discretise_2x2,
)

# A plausible parameter set for the synthetic tests, each 1.5-3x away from the fit's
# initial guess (PHYSICAL_BOUNDS): 15 MJ/K room, 500 MJ/K envelope, conductances
# 670 / 10,000 / 170 W/K.
TRUE_PARAMS = {"c_room_j_k": 1.5e7, "c_env_j_k": 5.0e8, "r_oe_k_w": 1.5e-3, "r_er_k_w": 1.0e-4,
               "r_or_k_w": 6.0e-3, "a_sol_room_m2": 25.0, "a_sol_env_m2": 60.0, "g_room_w": 3.5e4,
               "g_env_w": 2.0e3}
# ln R_AHU = a + b1 f_startup + b2 f_startup_slow + c f_hours_on: R_AHU 2e-6 K/W in steady
# operation (offset 0.08 K at 40 kW, visible to the fit) and larger in the pull-down.
TRUE_COEF = {"a": float(np.log(2e-6)), "b1": 1.5, "b2": 1.0, "c": 0.5}


@pytest.fixture(scope="module")
def season():
    return emulated_season()


@pytest.fixture(scope="module")
def real_split(season):
    train, _ = split(bas_view(season), "zone_load")
    _, test = split(season, "zone_load")  # truths kept for judging only
    return train, test


@pytest.fixture(scope="module")
def fitted(real_split):
    """The real calibration on the paper's split (BAS view only)."""
    train, _ = real_split
    return ZoneLoadModel().fit(train)


def _with_zoh(fitted, method):
    m = ZoneLoadModel(**(fitted.get_params() | {"zoh_method": method}))
    for name in m._fitted:
        setattr(m, name, getattr(fitted, name))
    return m


@pytest.fixture(scope="module")
def fitted_fast(fitted):
    """The fitted model evaluated with the closed-form discretisation (the default)."""
    return _with_zoh(fitted, "closed_form")


@pytest.fixture(scope="module")
def fitted_expm(fitted):
    """The same fitted model evaluated through scipy.linalg.expm."""
    return _with_zoh(fitted, "expm")


def _known_model(zoh_method="closed_form", terms=("startup", "startup_slow", "hours_on"), coef=None):
    m = ZoneLoadModel(zoh_method=zoh_method, r_ahu_terms=terms)
    m.params_ = dict(TRUE_PARAMS)
    m.r_ahu_coef_ = dict(TRUE_COEF if coef is None else coef)
    m.input_bounds_ = {}
    m.fit_info_ = {}
    return m


def _synthetic_frame(model, frame):
    """BAS-like frame whose t_ra_c and t_sa_c are the model's own outputs (no noise); the coil keeps up with that
    load, so its valve is recorded at 50 % (the real plant's saturated steps say nothing about the model's)."""
    sim = model.simulate(frame, t_room0=float(frame["t_ra_c"].iloc[0]))
    out = frame.copy()
    out["valve_pct"] = 50.0
    out["t_ra_c"] = sim["t_room_c"].to_numpy()
    w = psy.humidity_ratio(out["t_ra_c"].to_numpy(), out["rh_ra_pct"].to_numpy(), out["p_oa_pa"].to_numpy())
    cp = psy.CP_DRY_AIR_KJ_PER_KGK + psy.CP_VAPOR_KJ_PER_KGK * w
    out["t_sa_c"] = out["t_ra_c"] - sim["q_req_kw"].to_numpy() / (SUPPLY_AIR_KGS * cp)
    return out, sim


# ---------------------------------------------------------------------------
# 1. physics
# ---------------------------------------------------------------------------
def test_measured_sensible_load_by_hand():
    # 10.94 kg/s x (1.006 + 1.86 W) x 4 K, W from 26 C / 50 % at sea level; fan off gives 0.
    w = psy.humidity_ratio(26.0, 50.0, 101325.0)
    expected = 32820 * 1.2 / 3600 * (1.006 + 1.86 * w) * 4.0
    got = measured_sensible_load_kw(np.array([26.0, 26.0]), np.array([22.0, 22.0]), np.array([50.0, 50.0]),
                                    np.array([101325.0, 101325.0]), np.array([1, 0]))
    assert got[0] == pytest.approx(expected, rel=1e-12)  # same arithmetic, round-off only
    assert got[1] == 0.0


def test_building_load_scaling():
    assert building_load_kw(np.array([40.0]), 5.0)[0] == pytest.approx(200.0)
    assert building_load_kw(np.array([40.0]), 5.0, shr=0.8)[0] == pytest.approx(250.0)
    with pytest.raises(ValueError):
        building_load_kw(1.0, scale=0.0)
    with pytest.raises(ValueError):
        building_load_kw(1.0, shr=1.2)


def test_gain_schedule_is_bounded_and_follows_operation():
    idx = pd.date_range("2025-07-05", periods=2 * 288, freq="5min", tz="Asia/Seoul")  # Sat, Sun
    fan = np.zeros(len(idx))
    fan[288 + 96:288 + 216] = 1  # Sunday operated 08-18 h: a working day by the operation signal
    phi = office_gain_fraction(idx, fan)
    assert np.all((phi >= 0) & (phi <= 1))
    sat, sun = phi[:288], phi[288:]
    assert np.ptp(sat) == 0.0                      # idle day: flat standby
    assert sun[10 * 12] > 0.8 and sun[3 * 12] < 0.2  # working day: high at 10 h, low at 3 h


def _fine_step(a, b, x0, w, h):
    """Step of dx/dt = A x + B w with w held, by Radau at tight tolerances; also the step mean."""
    n = len(x0)

    def rhs(t, z):
        x = z[:n]
        return np.concatenate([a @ x + b @ w, x])

    sol = solve_ivp(rhs, (0.0, h), np.concatenate([x0, np.zeros(n)]), method="Radau", rtol=1e-12, atol=1e-12)
    z = sol.y[:, -1]
    return z[:n], z[n:] / h


@pytest.mark.parametrize("k_w_per_k", [0.0, 1 / 2e-5, 1 / 3e-7])  # off, pull-down, tight tracking
def test_zoh_is_exact_against_fine_integration(k_w_per_k):
    a, b_q, b_d = continuous_matrices(TRUE_PARAMS)
    a_cl = a + k_w_per_k * (b_q @ np.array([[1.0, 0.0]]))
    b_cl = np.hstack([-k_w_per_k * b_q, b_d])
    rng = np.random.default_rng(1)
    x = np.array([28.0, 27.0])
    x_fine = x.copy()
    for _ in range(6):
        w = np.array([26.0, rng.uniform(22, 34), rng.uniform(0, 400), rng.uniform(0, 1)])
        ad, bd, sx, sw = zoh_discretise(a_cl, b_cl, 300.0)
        x_next = ad @ x + bd @ w
        mean = sx @ x + sw @ w
        x_f, mean_f = _fine_step(a_cl, b_cl, x_fine, w, 300.0)
        # Radau at rtol = atol = 1e-12 over a stiff 300 s step (closed-loop time constant down
        # to 7 s) stays within ~1e-9 K of the exact solution; 1e-7 K leaves margin.
        np.testing.assert_allclose(x_next, x_f, rtol=0, atol=1e-7)
        np.testing.assert_allclose(mean, mean_f, rtol=0, atol=1e-7)
        x, x_fine = x_next, x_f


def test_closed_form_equals_expm():
    a, b_q, b_d = continuous_matrices(TRUE_PARAMS)
    ks = np.array([0.0, 1e3, 5e4, 1e6, 3e6, 1e7])
    a_s = a[None] + ks[:, None, None] * (b_q @ np.array([[1.0, 0.0]]))[None]
    b_s = np.concatenate([-ks[:, None, None] * b_q[None], np.broadcast_to(b_d, (len(ks),) + b_d.shape)], axis=2)
    cf = zoh_discretise_2x2(a_s, b_s, 300.0)
    for j in range(len(ks)):
        ref = zoh_discretise(a_s[j], b_s[j], 300.0)
        for got, want in zip(cf, ref):
            # Two evaluations of the same exponential: they differ by round-off, relative
            # to the largest entry of each matrix (~1e-15; 1e-12 leaves margin).
            np.testing.assert_allclose(got[j], want, rtol=0, atol=1e-12 * np.abs(want).max())


# ---------------------------------------------------------------------------
# 2. identification on data the structure generated
# ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def synthetic(real_split):
    train, _ = real_split
    # The whole training split, Tue 1 - Mon 14 July: 10 working days and two weekends, with the
    # BAS's own control (fan_on, the optimal start's runs before 08:00 included: 50-75 min most
    # days, 3 h on the Mondays), the inputs the real calibration sees. The old window, Thu 3 -
    # Tue 8 July, no longer determines the parameters: with the early starts its one Monday
    # restart (3 h early) left b2 off by up to 0.42 and g_env_w by up to 33 % over noise seeds
    # 0-2; Tue 8 - Sun 13 (no restart after the weekend) is worse (g_env_w off 100-131 %, r_or
    # up to 111 %); the old window on the schedule's occupied hours instead (no early starts)
    # gave 19 %, 12 %, 0.24 (the old building: 17 %, 8.5 %, 0.21), but on a control the
    # model never gets.
    frame = select_days(train, "2025-07-01", "2025-07-14")
    synth, _ = _synthetic_frame(_known_model(), frame)
    return synth


def test_recovers_known_parameters(synthetic):
    m = ZoneLoadModel().fit(synthetic)
    assert m.fit_info_["success"]
    # Noise-free data of the same structure: the fit drives both residual blocks to ~0 and
    # every parameter returns to within the optimiser's tolerance. Measured worst errors:
    # 6.4e-6 relative (r_or_k_w) and 5.8e-6 absolute (c); 1e-3 leaves margin for other
    # BLAS/scipy builds and still rejects any other optimum.
    for name in PHYSICAL:
        assert m.params_[name] == pytest.approx(TRUE_PARAMS[name], rel=1e-3), name
    for name in ("a", "b1", "b2", "c"):
        assert m.r_ahu_coef_[name] == pytest.approx(TRUE_COEF[name], abs=1e-3), name
    # noise-free data: the fit reproduces it to the optimiser's tolerance, far below a sensor's 0.1 K
    assert m.fit_info_["train_room_all"]["rmse"] < 1e-3          # K
    assert m.fit_info_["train_load_operating"]["rmse"] < 1e-2    # kW


def test_recovers_known_parameters_from_noisy_data(synthetic):
    # BAS-like sensor noise (0.1 K on return and supply air: 0.1 K on T, ~1.6 kW on Q).
    # The two weeks then determine the parameters to a few per cent, except the outdoor-room
    # resistance (170 W/K next to a 10,000 W/K envelope-room coupling), the least
    # determined. Bounds 30 % on it, 15 % on the others and 0.3 on the coefficients: the spread of the noise
    # seeds, far below the initial guess's 1.5-3x offsets (a fit that did not move from its start fails).
    rng = np.random.default_rng(0)
    noisy = synthetic.copy()
    noisy["t_ra_c"] += rng.normal(0.0, 0.1, len(noisy))
    noisy["t_sa_c"] += rng.normal(0.0, 0.1, len(noisy))
    m = ZoneLoadModel().fit(noisy)
    assert m.fit_info_["success"]
    for name in PHYSICAL:
        rel = 0.3 if name == "r_or_k_w" else 0.15
        assert m.params_[name] == pytest.approx(TRUE_PARAMS[name], rel=rel), name
    for name in ("a", "b1", "b2", "c"):
        assert m.r_ahu_coef_[name] == pytest.approx(TRUE_COEF[name], abs=0.3), name


def _starved(frame):
    """``frame`` with the coil saturated (valve 100 %) from 15:00 to 18:00 of every operating day, delivering
    60 % of the model's load there with the return air 0.4 K warm."""
    out = frame.copy()
    on = out["fan_on"].to_numpy(float) > 0.5
    sat = on & np.isin(out.index.hour, (15, 16, 17))
    out["valve_pct"] = np.where(sat, 100.0, out["valve_pct"].to_numpy(float))
    t_ra, t_sa = out["t_ra_c"].to_numpy(), out["t_sa_c"].to_numpy()
    out["t_sa_c"] = np.where(sat, t_ra + 0.4 - 0.6 * (t_ra - t_sa), t_sa)
    out["t_ra_c"] = np.where(sat, t_ra + 0.4, t_ra)
    return out, sat


def test_saturated_steps_are_left_out_of_the_fit(synthetic):
    # A coil at a full valve delivers what its water allows: those steps say nothing of the load the zone asks,
    # so the fit leaves them out and recovers the structure exactly; fitting through them does not.
    starved, sat = _starved(synthetic)
    assert sat.sum() > 100
    m = ZoneLoadModel().fit(starved)
    assert m.fit_info_["n_saturated_left_out"] == int(sat.sum()) and m.fit_info_["valve_known"]
    for name in PHYSICAL:
        assert m.params_[name] == pytest.approx(TRUE_PARAMS[name], rel=1e-3), name
    every = ZoneLoadModel(saturated_valve_pct=None).fit(starved)
    assert every.fit_info_["n_saturated_left_out"] == 0
    worst = max(abs(every.params_[k] / TRUE_PARAMS[k] - 1.0) for k in PHYSICAL)
    assert worst > 0.05
    # no valve recorded: no step counts as saturated, so the fit uses every step
    assert not saturated_mask(starved.drop(columns="valve_pct")).any() and saturated_mask(starved).sum() == sat.sum()


# ---------------------------------------------------------------------------
# 3. the real calibration
# ---------------------------------------------------------------------------
def test_real_split_meets_targets(fitted_fast, real_split):
    _, test = real_split
    fitted = fitted_fast
    assert fitted.fit_info_["success"], fitted.fit_info_["message"]
    v = validation_metrics(fitted, test)
    t5, cum = v["table5"], v["table6_cumulative"]
    # Issue targets: room temperature CV(RMSE) <= 2.4 %, cumulative load CV(RMSE) <= 17 %,
    # both as the paper's 'Ave' (mean of the test weeks) and pooled over the test split.
    assert t5.loc["ave", "cvrmse_pct"] <= ZONE_LOAD_TARGETS["room_cvrmse_pct"]
    assert t5.loc["pooled", "cvrmse_pct"] <= ZONE_LOAD_TARGETS["room_cvrmse_pct"]
    assert cum.loc["ave", "cvrmse_pct"] <= ZONE_LOAD_TARGETS["cumulative_load_cvrmse_pct"]
    assert cum.loc["pooled", "cvrmse_pct"] <= ZONE_LOAD_TARGETS["cumulative_load_cvrmse_pct"]
    # Per-step load: no worse than the paper's 39.35 %.
    assert v["table6_instantaneous"].loc["pooled", "cvrmse_pct"] <= 39.35
    # Bias: the daily energy within 5 % on average (NMBE of the daily sums).
    assert abs(v["truth"]["daily_q_req_vs_q_meas"]["nmbe_pct"]) < 5.0


def test_parameters_positive_and_physical(fitted_fast, real_split):
    _, test = real_split
    fitted = fitted_fast
    for name in PHYSICAL:
        lo, hi, _ = PHYSICAL_BOUNDS[name]
        assert lo <= fitted.params_[name] <= hi and fitted.params_[name] > 0, name
    ol, fixed = fitted.discrete_matrices(frame=test)
    assert np.all(fixed.r_ahu_k_w > 0)
    # Positive system: every closed-loop step map and input map for T_oa, solar and gains
    # is elementwise non-negative, and the open loop is stable (spectral radius < 1).
    assert np.all(fixed.A >= 0) and np.all(fixed.B[:, :, 1:] >= 0)
    assert np.max(np.abs(np.linalg.eigvals(ol.A))) < 1
    # The load responds to the room above setpoint with a positive gain.
    on = test["fan_on"].to_numpy() > 0.5
    assert np.all(fixed.C_q[on, 0, 0] > 0)


# ---------------------------------------------------------------------------
# 4. CasADi
# ---------------------------------------------------------------------------
def test_casadi_recursion_matches_simulate(fitted, real_split):
    _, test = real_split
    frame = select_days(test, "2025-07-20", "2025-07-21")  # Sun - Mon: free float, pull-down, operation
    sim = fitted.simulate(frame)
    _, fx = fitted.discrete_matrices(frame=frame)
    x0 = ca.MX.sym("x0", 2)
    x = x0
    t_out, q_out = [], []
    for k in range(len(frame)):
        w = ca.DM(fx.w[k])
        t_out.append(ca.mtimes(ca.DM(fx.C_t[k]), x) + ca.mtimes(ca.DM(fx.D_t[k]), w))
        q_out.append(ca.mtimes(ca.DM(fx.C_q[k]), x) + ca.mtimes(ca.DM(fx.D_q[k]), w))
        x = ca.mtimes(ca.DM(fx.A[k]), x) + ca.mtimes(ca.DM(fx.B[k]), w)
    f = ca.Function("rollout", [x0], [ca.vertcat(*t_out), ca.vertcat(*q_out)])
    start = [sim["t_room_state_c"].iloc[0], sim["t_env_c"].iloc[0]]
    t_ca, q_ca = (np.asarray(v).ravel() for v in f(start))
    # The same matrices in another arithmetic: round-off only (~1e-13 K, ~1e-12 kW).
    np.testing.assert_allclose(t_ca, sim["t_room_c"].to_numpy(), rtol=0, atol=1e-9)
    np.testing.assert_allclose(q_ca, sim["q_req_kw"].to_numpy(), rtol=0, atol=1e-9)


def test_casadi_open_loop_step_matches_fixed_mode_when_off(fitted_fast, real_split):
    # On a weekend the AHU is off: the shaping-mode step with Q = 0 is the fixed mode.
    _, test = real_split
    frame = select_days(test, "2025-07-19", "2025-07-20")
    sim = fitted_fast.simulate(frame)
    _, fx = fitted_fast.discrete_matrices(frame=frame)
    step = fitted_fast.casadi_function()
    x = np.array([sim["t_room_state_c"].iloc[0], sim["t_env_c"].iloc[0]])
    t_ca = []
    for k in range(len(frame)):
        x_next, t_mean = step(x, 0.0, fx.w[k, 1:])
        t_ca.append(float(t_mean))
        x = np.asarray(x_next).ravel()
    np.testing.assert_allclose(t_ca, sim["t_room_c"].to_numpy(), rtol=0, atol=1e-9)  # round-off


def test_expm_and_closed_form_models_agree(fitted_expm, fitted_fast, real_split):
    # The expm and the closed-form (default) evaluation of the fitted model over a day:
    # the same exact discretisation, round-off apart (1e-9 K and kW).
    _, test = real_split
    frame = select_days(test, "2025-07-21", "2025-07-21")
    a, b = fitted_expm.simulate(frame), fitted_fast.simulate(frame)
    np.testing.assert_allclose(a["t_room_c"], b["t_room_c"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(a["q_req_kw"], b["q_req_kw"], rtol=0, atol=1e-9)
    ol_a, ol_b = fitted_expm.discrete_matrices(), fitted_fast.discrete_matrices()
    for name in ("A", "B_q", "B_d", "C_mean", "D_q_mean", "D_d_mean"):
        x, y = getattr(ol_a, name), getattr(ol_b, name)
        np.testing.assert_allclose(x, y, rtol=0, atol=1e-12 * np.abs(x).max())


# ---------------------------------------------------------------------------
# 5. contract
# ---------------------------------------------------------------------------
def test_save_load_round_trip(fitted_fast, real_split, tmp_path):
    _, test = real_split
    fitted = fitted_fast
    frame = select_days(test, "2025-07-21", "2025-07-22")
    path = fitted.save(tmp_path / "zone.json")
    back = ZoneLoadModel.load(path)
    assert back.get_params() == fitted.get_params()
    pd.testing.assert_frame_equal(back.predict(frame), fitted.predict(frame), check_exact=True)
    # numpy input with the times given separately gives the same numbers
    cols = ["t_set_c", "fan_on", "t_oa_c", "poa_n_wm2", "poa_e_wm2", "poa_s_wm2", "poa_w_wm2"]
    arrays = {c: frame[c].to_numpy() for c in cols}
    got = back.predict(arrays, index=frame.index, t_room0=float(frame["t_ra_c"].iloc[0]))
    np.testing.assert_array_equal(got.to_numpy(), fitted.predict(frame).to_numpy())


def test_refuses_bad_frames(real_split):
    train, _ = real_split
    frame = select_days(train, "2025-07-07", "2025-07-07")
    with pytest.raises(NotFittedError):
        ZoneLoadModel().predict(frame)
    m = _known_model()
    with pytest.raises(ValueError, match="lacks"):
        m.predict(frame.drop(columns=["t_oa_c"]))
    with pytest.raises(ValueError, match="regular"):
        m.predict(frame.drop(frame.index[10]))
    bad = frame.copy()
    bad.iloc[5, bad.columns.get_loc("t_oa_c")] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        m.predict(bad)
    bad = frame.copy()
    bad["fan_on"] = bad["fan_on"].astype(float) * 0.5
    with pytest.raises(ValueError, match="fan_on"):
        m.predict(bad)
    with pytest.raises(TypeError):
        ZoneLoadModel().fit(frame.to_numpy())
    with pytest.raises(ValueError, match="lacks"):
        ZoneLoadModel().fit(frame.drop(columns=["t_sa_c"]))
    with pytest.raises(ValueError, match="index="):
        m.predict({"t_oa_c": frame["t_oa_c"].to_numpy()})
    with pytest.raises(ValueError):
        ZoneLoadModel(zoh_method="euler")
    with pytest.raises(ValueError, match="unknown R_AHU"):
        ZoneLoadModel(r_ahu_terms=("startup", "moon", "hours_on")).inputs(frame)


# ---------------------------------------------------------------------------
# 6. property: more outdoor heat never lowers the required heat
# ---------------------------------------------------------------------------
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(rise=st.lists(st.floats(0.0, 6.0), min_size=24, max_size=24), base=st.floats(-4.0, 4.0))
def test_more_outdoor_heat_never_lowers_required_heat(fitted_fast, real_split, rise, base):
    _, test = real_split
    frame = select_days(test, "2025-07-21", "2025-07-22").copy()  # Monday pull-down and Tuesday
    frame["t_oa_c"] = frame["t_oa_c"] + base
    hotter = frame.copy()
    hourly = np.repeat(np.asarray(rise), 12)
    hotter["t_oa_c"] = hotter["t_oa_c"] + np.tile(hourly, 2)   # >= 0 at every step
    # The same initial state for both (the default start derives the envelope from the first
    # outdoor temperature, which would change it).
    x0 = np.array([float(frame["t_ra_c"].iloc[0]), 27.0])
    q = fitted_fast.predict(frame, x0=x0)["q_req_kw"].to_numpy()
    q_hot = fitted_fast.predict(hotter, x0=x0)["q_req_kw"].to_numpy()
    # Setpoint held, same start: a positive linear system. Round-off only (1e-9 kW).
    assert np.all(q_hot >= q - 1e-9)


def test_weather_driven_r_ahu_can_break_monotonicity(real_split):
    # Why the default R_AHU regressors are schedule-only: with R_AHU falling as T_oa rises
    # (b1 < 0), a one-step outdoor warm spell tightens the loop, over-cools the room and
    # lowers the next step's required heat. The property test above could thus fail.
    _, test = real_split
    frame = select_days(test, "2025-07-22", "2025-07-22").copy()
    coef = {"a": float(np.log(2e-5)), "b1": -2.0, "b2": 0.0, "c": 0.0}
    m = _known_model(terms=("t_oa", "startup", "hours_on"), coef=coef)
    hotter = frame.copy()
    k = 12 * 12  # 12:00
    hotter.iloc[k, hotter.columns.get_loc("t_oa_c")] += 3.0
    x0 = np.array([float(frame["t_ra_c"].iloc[0]), 27.0])
    q = m.predict(frame, x0=x0)["q_req_kw"].to_numpy()
    q_hot = m.predict(hotter, x0=x0)["q_req_kw"].to_numpy()
    assert (q_hot - q).min() < -0.1  # kW: a clear violation, far above round-off

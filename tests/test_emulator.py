"""The virtual building: its parts (coil, tank, heat pump, BAS), its inputs, its outputs."""
from __future__ import annotations

import hashlib
from dataclasses import replace
from datetime import date

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.special import erfinv

from tescharge import psychrometrics as psy
from tescharge.emulator import CONVENTIONAL_CHARGE_C, BuildingConfig, EmulatorError, emulate
from tescharge.emulator.bas import majority_vote, trimmed_block_mean
from tescharge.emulator.coil import rated_coil, valve_flow_fraction
from tescharge.emulator.config import HeatPumpConfig, TankConfig
from tescharge.emulator.plant import heat_pump_cop, wet_bulb_c
from tescharge.emulator.schedule import working_days
from tescharge.emulator.tank import StratifiedTank
from tescharge.studies import emulator_report as er

CFG = BuildingConfig()
M_AIR = CFG.floors[CFG.reference_index].supply_air_kgs
COIL = rated_coil(CFG.coil, M_AIR)
M_W = COIL.m_water_design_kgs


def _carnot_share_cop(t_chw_leaving_c, t_wet_bulb_c, hp: HeatPumpConfig):
    """The heat pump's stated cycle (``HeatPumpConfig``): ``carnot_efficiency`` times the reversed-Carnot
    COP between the evaporating temperature (leaving chilled water less the evaporator approach) and the
    condensing one (tower water at the wet bulb plus its approach, not below its minimum, plus its range
    and the condenser approach) [-]; also returns that Carnot COP."""
    t_ev = np.asarray(t_chw_leaving_c, float) - hp.evaporator_approach_k + 273.15
    t_cw = np.maximum(np.asarray(t_wet_bulb_c, float) + hp.tower_approach_k, hp.min_condenser_water_c)
    t_cd = t_cw + hp.condenser_water_range_k + hp.condenser_approach_k + 273.15
    carnot = t_ev / (t_cd - t_ev)
    return hp.carnot_efficiency * carnot, carnot


def _trimmed_noise_sd(sigma: float, block: int = 5) -> float:
    """Standard deviation of the BAS's 5-min point for white sensor noise ``sigma`` [K]: the mean of a
    block's samples without its largest and smallest (the paper's §4.1 rule as ``bas.py`` reads it),
    from order statistics by a seeded Monte Carlo (2e5 blocks; its own error about 0.2 %)."""
    draws = np.sort(np.random.default_rng(0).normal(0.0, sigma, size=(200_000, block)), axis=1)
    return float(draws[:, 1:-1].mean(axis=1).std())


# --- coil -------------------------------------------------------------------------------------
def test_clean_coil_delivers_design_duty_at_rating_through_open_valve():
    c = CFG.coil
    m_w = M_W * valve_flow_fraction(1.0, c.valve_rangeability, c.valve_authority)
    assert m_w == pytest.approx(c.rated_water_kgh / 3600)
    w_in = psy.humidity_ratio(c.rated_air_in_c, c.rated_air_in_rh_pct)
    s = rated_coil(c, M_AIR, clean=True).evaluate(c.rated_air_in_c, w_in, c.rated_water_in_c, M_AIR, m_w)
    # rated_coil solves the clean conductance for the rated duty (brentq, xtol 1e-9 on UA [kW/K]).
    assert float(s.q_kw) == pytest.approx(c.rated_capacity_kw, rel=1e-6)
    # Energy balance on the water: the rated duty at the design flow fixes the rise [K] ...
    rise = float(s.t_water_out_c) - c.rated_water_in_c
    assert rise == pytest.approx(c.rated_capacity_kw / (m_w * psy.CP_WATER_KJ_PER_KGK), rel=1e-9)
    # ... and it is Table 1's 7/12 C design, whose outlet the paper gives to the whole degree.
    assert abs(float(s.t_water_out_c) - 12.0) <= 0.5
    assert bool(s.wet)
    # Regression bound: a wet coil's leaving air lies near saturation (about 88 % at the rating here).
    assert psy.relative_humidity_pct(float(s.t_air_out_c), float(s.w_air_out)) > 85.0


def test_fouled_coil_keeps_its_shares_of_the_clean_conductances_and_delivers_less():
    c = CFG.coil
    clean = rated_coil(c, M_AIR, clean=True)
    assert COIL.ua_air_kw_k == pytest.approx((1 - c.air_side_fouling_derate) * clean.ua_air_kw_k, rel=1e-12)
    assert COIL.ua_water_design_kw_k == pytest.approx(
        (1 - c.water_side_fouling_derate) * clean.ua_water_design_kw_k, rel=1e-12)
    w_in = psy.humidity_ratio(c.rated_air_in_c, c.rated_air_in_rh_pct)
    states = [k.evaluate(c.rated_air_in_c, w_in, c.rated_water_in_c, M_AIR, M_W) for k in (clean, COIL)]
    q = [float(st_.q_kw) for st_ in states]
    assert q[1] < q[0]
    # Fouling costs part of the capacity, not more than its share of the conductance: the wet coil's
    # duty is eps(NTU*) m_a (h_ai - h_s,wi) with eps concave in NTU* and eps(0) = 0, so scaling the
    # overall conductance 1/UA* = c_p,a/UA_a + c_s/UA_w by k < 1 keeps at least k of the duty. c_s is
    # the saturation curve's slope over the clean coil's water range (the fouled coil's narrower range
    # has a smaller c_s, which only helps it).
    assert bool(states[0].wet) and bool(states[1].wet)
    span = float(states[0].t_water_out_c) - c.rated_water_in_c
    c_s = (psy.saturated_enthalpy_kj_per_kg(c.rated_water_in_c + span)
           - psy.saturated_enthalpy_kj_per_kg(c.rated_water_in_c)) / span
    cpa = psy.CP_DRY_AIR_KJ_PER_KGK + psy.CP_VAPOR_KJ_PER_KGK * w_in
    ua_star = [1.0 / (cpa / k.ua_air_kw_k + c_s / k.ua_water_design_kw_k) for k in (clean, COIL)]
    assert q[1] >= ua_star[1] / ua_star[0] * q[0]
    # no fouling: the coil in service is the clean one
    unfouled = replace(c, air_side_fouling_derate=0.0, water_side_fouling_derate=0.0)
    assert rated_coil(unfouled, M_AIR).ua_air_kw_k == pytest.approx(clean.ua_air_kw_k, rel=1e-12)
    with pytest.raises(ValueError, match="water_side_fouling_derate"):
        rated_coil(replace(c, water_side_fouling_derate=1.0), M_AIR)


def test_coil_dry_regime_when_air_dew_point_is_below_the_water():
    w = psy.humidity_ratio(26.0, 30.0)  # dew point about 7 C
    s = COIL.evaluate(26.0, w, 14.0, M_AIR, M_W)
    assert not bool(s.wet)
    assert float(s.w_air_out) == w
    # Sensible only: the air-side temperature drop carries the whole duty.
    cpa = psy.CP_DRY_AIR_KJ_PER_KGK + psy.CP_VAPOR_KJ_PER_KGK * w
    assert float(s.q_kw) == pytest.approx(M_AIR * cpa * (26.0 - float(s.t_air_out_c)), rel=1e-12)


def test_coil_wet_regime_dehumidifies_humid_air():
    w = psy.humidity_ratio(27.0, 65.0)
    s = COIL.evaluate(27.0, w, 7.0, M_AIR, M_W)
    assert bool(s.wet)
    assert float(s.w_air_out) < w


@settings(max_examples=150, deadline=None)
@given(t_ai=st.floats(20.0, 34.0), rh=st.floats(25.0, 90.0), t_wi=st.floats(4.0, 19.0),
       frac=st.floats(0.02, 1.0))
def test_coil_physical_bounds(t_ai, rh, t_wi, frac):
    w = psy.humidity_ratio(t_ai, rh)
    m_w = M_W * frac
    s = COIL.evaluate(t_ai, w, t_wi, M_AIR, m_w)
    q = float(s.q_kw)
    assert q >= 0.0
    # Neither stream can pass the other's inlet: the water leaves below the entering
    # air, the air above the entering water.
    assert float(s.t_water_out_c) <= t_ai + 1e-9
    assert float(s.t_air_out_c) >= t_wi - 1e-9
    assert float(s.t_air_out_c) <= t_ai + 1e-9
    assert float(s.w_air_out) <= w + 1e-15
    # Second law: not more than the air gives up brought to the entering water's temperature, sensibly
    # (dry) or saturated there (wet: the enthalpy potential against water-temperature saturated air).
    h_ai = psy.enthalpy_kj_per_kg(t_ai, w)
    cpa = psy.CP_DRY_AIR_KJ_PER_KGK + psy.CP_VAPOR_KJ_PER_KGK * w
    assert q <= M_AIR * max(h_ai - psy.saturated_enthalpy_kj_per_kg(t_wi), cpa * (t_ai - t_wi), 0.0) + 1e-6
    # Warmer water never cools more; more water never cools less.
    assert float(COIL.evaluate(t_ai, w, t_wi + 0.5, M_AIR, m_w).q_kw) <= q + 1e-9
    assert float(COIL.evaluate(t_ai, w, t_wi, M_AIR, min(m_w * 1.2, M_W * 1.2)).q_kw) >= q - 1e-9


def test_limit_temperature_is_the_warmest_inlet_that_meets_the_target():
    t_ai = np.array([27.0, 28.0, 26.5, 27.0])
    w = psy.humidity_ratio(t_ai, np.array([55.0, 62.0, 50.0, 55.0]))
    target = np.array([16.0, 16.5, 19.0, 30.0])  # the last needs no cooling
    m = np.full(4, M_AIR)
    t_lim = COIL.limit_inlet_temperature_c(t_ai, w, target, m)
    assert t_lim[3] == t_ai[3]
    full = np.full(3, M_W)
    at = COIL.evaluate(t_ai[:3], w[:3], t_lim[:3], m[:3], full).t_air_out_c
    warmer = COIL.evaluate(t_ai[:3], w[:3], t_lim[:3] + 0.01, m[:3], full).t_air_out_c
    assert np.all(at <= target[:3] + 1e-6)
    assert np.all(warmer > target[:3])
    # A demand no water above 0 C can meet reports the search floor.
    assert COIL.limit_inlet_temperature_c(30.0, 0.02, 5.0, M_AIR) == 0.0


def test_valve_is_equal_percentage_and_shuts():
    c = CFG.coil
    x = np.linspace(0.1, 1.0, 10)
    f = valve_flow_fraction(x, c.valve_rangeability, c.valve_authority)
    assert np.all(np.diff(f) > 0)
    assert valve_flow_fraction(0.0, c.valve_rangeability, c.valve_authority) == 0.0
    # Installed equal-percentage: with authority N the valve takes N of the circuit's fixed pressure drop
    # when open, so the flow f at inherent fraction phi = R**(x - 1) meets (1 - N) f**2 + N (f/phi)**2 = 1.
    # At half stroke that lies above the inherent phi (N < 1) and far below half the flow.
    r, n = c.valve_rangeability, c.valve_authority
    phi = r ** (0.5 - 1.0)
    half = valve_flow_fraction(0.5, r, n)
    assert (1.0 - n) * half**2 + n * (half / phi) ** 2 == pytest.approx(1.0, rel=1e-12)
    assert phi < half < 0.5


# --- tank -------------------------------------------------------------------------------------
@settings(max_examples=60, deadline=None)
@given(profile=st.lists(st.floats(5.0, 17.0), min_size=40, max_size=40),
       m_down=st.floats(0.0, 45.0), m_up=st.floats(0.0, 40.0),
       t_top=st.floats(5.0, 20.0), t_bottom=st.floats(4.0, 14.0))
def test_tank_step_conserves_energy_and_leaves_a_stable_column(profile, m_down, m_up, t_top, t_bottom):
    tank = StratifiedTank(TankConfig(), np.sort(np.asarray(profile))[::-1].copy())
    e0 = tank.energy_j()
    _, _, e_adv, e_loss = tank.step(60.0, m_down, t_top, m_up, t_bottom, 25.0)
    assert tank.energy_j() - e0 == pytest.approx(e_adv + e_loss, abs=1e-6 * (abs(e0) + 1.0))
    assert np.all(np.diff(tank.t_c) <= 1e-9)  # warm above cold


def test_tank_charging_moves_a_thermocline_up():
    cfg = TankConfig()
    tank = StratifiedTank.uniform(cfg, 14.0)
    flow, dt = 20.0, 60.0  # [kg/s], [s]
    steps = int(0.5 * tank.mass_kg / (flow * dt))  # half a tank volume
    for _ in range(steps):
        tank.step(dt, 0.0, 0.0, flow, 6.0, cfg.ambient_c)
    t = tank.t_c
    duration = steps * dt  # [s]
    cp = 1000.0 * psy.CP_WATER_KJ_PER_KGK  # [J/(kg K)]
    # The most the standby gain can warm any layer (or the mean) in the run [K]: the shell's UA against
    # the coldest water in the tank.
    gain = cfg.loss_ua_w_k * (cfg.ambient_c - 6.0) * duration / (tank.mass_kg * cp)
    assert t[-1] == pytest.approx(6.0, abs=gain)    # bottom is charged
    assert t[0] == pytest.approx(14.0, abs=gain)    # top untouched
    # Energy balance: the charged share of the volume left at 14 C and came back at 6 C.
    share = steps * dt * flow / tank.mass_kg
    assert tank.mean_c == pytest.approx(14.0 - (14.0 - 6.0) * share, abs=gain)
    # A thermocline, not a mixed tank: most layers are near one end or the other. The explicit upwind
    # advection spreads the front like a binomial, variance steps C (1 - C) layers**2 at Courant number C,
    # plus the effective conduction's 2 a t / dz**2 and the inlet diffuser's (k**2 - 1)/12; the layers
    # between 7 and 13 C (the middle 75 % of the 8 K step) then span 2 sqrt(2) erfinv(0.75) sigma layers,
    # allowed one more layer for where the band falls on the grid and one for the normal approximation.
    courant = flow * dt / tank.layer_mass_kg
    dz = cfg.height_m / cfg.n_nodes  # [m]
    alpha = cfg.effective_conductivity_w_mk / (tank.mass_kg / cfg.volume_m3 * cp)  # [m2/s]
    var = (steps * courant * (1.0 - courant) + 2.0 * alpha * duration / dz**2
           + (cfg.inlet_mixing_nodes**2 - 1) / 12.0)
    band = 2.0 * np.sqrt(2.0) * erfinv(0.75) * np.sqrt(var)  # [layers]
    assert np.mean((t < 7.0) | (t > 13.0)) >= 1.0 - (band + 2.0) / cfg.n_nodes


def test_tank_rejects_a_step_too_long_for_its_layers():
    tank = StratifiedTank.uniform(TankConfig(), 10.0)
    with pytest.raises(ValueError, match="Courant"):
        tank.step(600.0, 45.0, 12.0, 0.0, 6.0, 25.0)


# --- plant ------------------------------------------------------------------------------------
def test_heat_pump_cop_gains_a_few_percent_per_kelvin():
    cfg = HeatPumpConfig()
    t_chw = np.array([6.0, 7.0, 9.0, 13.0])
    cops = heat_pump_cop(t_chw, 22.0, cfg)
    # The stated cycle: a fixed share of the reversed-Carnot COP at the evaporating and condensing
    # temperatures; second law: below that Carnot COP, and a heat pump (above 1).
    share, carnot = _carnot_share_cop(t_chw, 22.0, cfg)
    assert cops == pytest.approx(share, rel=1e-12)
    assert np.all((1.0 < cops) & (cops < carnot))
    gain = cops[1] / cops[0] - 1.0
    assert 0.02 < gain < 0.04  # the paper quotes 2-4 % per K (its refs. 9, 38)
    assert np.all(np.diff(cops) > 0)


def test_wet_bulb_against_psychrolib():
    psychrolib = pytest.importorskip("psychrolib")
    psychrolib.SetUnitSystem(psychrolib.SI)
    for t, rh in [(25.0, 60.0), (30.0, 70.0), (22.0, 90.0), (33.0, 45.0)]:
        ref = psychrolib.GetTWetBulbFromRelHum(t, rh / 100.0, 101325.0)
        # Adiabatic-saturation approximation (< 0.1 K) plus Magnus vs Hyland-Wexler
        # (W_s within 0.5 %, about 0.05 K here).
        assert float(wet_bulb_c(t, rh)) == pytest.approx(ref, abs=0.15)


# --- calendar ---------------------------------------------------------------------------------
def test_working_days_follow_the_korean_calendar():
    idx = pd.date_range("2025-08-11", "2025-08-18", freq="D", tz="Asia/Seoul")
    work = dict(zip(idx.date, working_days(idx)))
    assert work[date(2025, 8, 14)]           # Thursday
    assert not work[date(2025, 8, 15)]       # Liberation Day (Friday)
    assert not work[date(2025, 8, 16)]       # Saturday
    assert work[date(2025, 8, 18)]           # Monday


# --- BAS --------------------------------------------------------------------------------------
def test_fan_status_is_on_when_three_of_five_minutes_are():
    flags = np.array([1, 1, 1, 0, 0, 1, 1, 0, 0, 0, 1, 1, 1, 1, 1])
    assert majority_vote(flags, 5).tolist() == [1, 0, 1]


def test_trimmed_mean_drops_one_sample_at_each_end():
    v = np.array([1.0, 2.0, 3.0, 4.0, 100.0, 5.0, 5.0, 5.0, 5.0, -50.0])
    out = trimmed_block_mean(v, 5)
    assert out.tolist() == [3.0, 5.0]


def test_bas_frame_has_the_paper_points_and_keeps_truths_apart(week):
    bas = week.bas
    points = ["t_ea_c", "t_ra_c", "t_oa_c", "t_ma_c", "t_sa_c", "t_set_c", "rh_ra_pct", "fan_on",
              "valve_pct", "t_chws_c", "t_chwr_c", "t_tes_top_c", "t_tes_bot_c"]
    truths = ["true_q_coil_kw", "true_m_w_kgs", "true_q_demand_kw", "true_q_building_kw",
              "true_t_lim_c", "true_t_tes_avg_c"]
    assert set(points + truths) <= set(bas.columns)
    assert str(bas.index.tz) == "Asia/Seoul"
    assert (bas.index[1:] - bas.index[:-1] == pd.Timedelta("5min")).all()
    assert len(bas) == 7 * 288
    assert set(np.unique(bas["fan_on"])) == {0, 1}
    # Every column names its unit or is a flag/ratio; truths are all prefixed.
    for c in bas.columns:
        assert c.startswith("true_") or c.split("_")[-1] in {"c", "pct", "kw", "kgs", "pa", "wm2", "on"}, c
    # Five working days of the occupied hours, at 5-min points; the optimal start may run the
    # AHUs earlier on a working morning (at most its lead), never later nor on a free day.
    ctl = week.config.control
    hour = bas.index.hour + bas.index.minute / 60
    working = bas["true_working_day"].to_numpy(bool)
    occupied = working & (hour >= ctl.start_hour) & (hour < ctl.stop_hour)
    points_per_day = (ctl.stop_hour - ctl.start_hour) * 60 / week.config.bas.output_step_min
    assert int(occupied.sum()) == 5 * points_per_day
    assert (bas["fan_on"][occupied] == 1).all()
    early = (bas["fan_on"] == 1).to_numpy() & ~occupied
    assert early.any()
    assert (working[early]).all() and (hour[early] < ctl.start_hour).all()
    assert (hour[early] >= ctl.start_hour - ctl.optimal_start_max_lead_h).all()


def test_bas_points_are_noisy_versions_of_the_truth(week):
    bas = week.bas
    on = bas["fan_on"] == 1
    err = (bas["t_ra_c"] - bas["true_t_room_c"] - week.config.floors[1].return_air_rise_k)[on]
    # The configured sensor noise through the trimmed mean of five: its spread is what order statistics
    # give, and it is unbiased. Tolerances: four standard errors of a sample standard deviation,
    # 1/sqrt(2 (n - 1)), and of a sample mean, sd/sqrt(n).
    sd = _trimmed_noise_sd(week.config.bas.noise_t_k)
    n = len(err)
    assert err.std() == pytest.approx(sd, rel=4.0 / np.sqrt(2.0 * (n - 1)))
    assert abs(err.mean()) < 4.0 * sd / np.sqrt(n)


def test_room_temperature_hunts_around_the_setpoint(week):
    bas = week.bas
    on = (bas["fan_on"] == 1) & (bas.index.hour >= 10)  # after the morning pull-down
    dev = (bas["t_ra_c"] - bas["t_set_c"])[on]
    # Regression bound: the PI loop's integral action keeps the return air centred on the setpoint
    # (median about 0.04 K on this week at the time of writing).
    assert abs(dev.median()) < 0.3
    # The PI loop hunts (valve dead band, the controller's own sensor noise), as the paper's measured
    # data do (§5, "severe oscillation"): its spread stands well above the BAS noise floor, which is all
    # a room held still would show. Regression bounds (three times that floor, and 1 K): the spread on
    # this week is about 0.35 K at the time of writing.
    noise_floor = _trimmed_noise_sd(week.config.bas.noise_t_k)
    assert 3.0 * noise_floor < dev.std() < 1.0


# --- the season -------------------------------------------------------------------------------
def test_season_is_sized_so_the_decision_is_not_trivial(season):
    d = season.daily
    op = d[d["operating"]]
    assert len(op) == 43  # 62 days less weekends and Liberation Day
    cfg = season.config
    sp = CONVENTIONAL_CHARGE_C
    e = op["coil_energy_kwh"]
    # The design's sizing span of July-August weekday building cooling energy [kWh].
    lo, hi = er.DAILY_KWH_TARGET
    assert lo < e.median() < hi
    # Partial-load days: below the design's reading of the paper's low-load days (about 2,200-2,500 kWh,
    # see er.DISCHARGE_KWH_TARGET; the paper's text gives no figure, so a regression bound in effect: the
    # lightest day is about 1,700 kWh at the time of writing). Days beyond the tank: more than it holds
    # from its coldest charge to the discharge limit, which no charge setpoint could cover [kWh].
    tank_kwh_per_k = cfg.tank.volume_m3 * psy.WATER_DENSITY_KG_M3 * psy.CP_WATER_KJ_PER_KGK / 3600.0
    assert e.min() < 2200
    assert e.max() > tank_kwh_per_k * (cfg.tank.discharge_limit_c - cfg.tank.min_charge_c)
    # Stratification holds on most days and collapses on high-load ones: the design's span around the
    # paper's 9 of 62 days, scaled to the operating days, and only on days above the median load.
    c_lo, c_hi = (v * len(op) / er.COLLAPSE_DAYS_TARGET_BASIS for v in er.COLLAPSE_DAYS_TARGET)
    assert c_lo <= op["collapsed"].sum() <= c_hi
    assert op.loc[op["collapsed"], "coil_energy_kwh"].min() > e.median()
    # Charge reaches the setpoint before operation, except where a long optimal start (after a
    # weekend) drew on the tank faster than the heat pump refills it: then the tank starts warmer.
    # The dense reference floor is the warmest in the morning, so the start leads by an hour or more
    # on a median day (about 80 min at the time of writing; 2 h or less on most days; 3 h after
    # weekends). Regression bound: "most days".
    short = op["precool_minutes"] <= 120
    assert short.sum() >= len(op) // 2
    # No water in the tank is colder than the heat pump supplies; a charged tank's warmest water (its
    # top) is within the heat pump's full band of the setpoint, and after a short start it still is.
    assert (op["t_tes_start_c"] >= sp - 1e-9).all()
    assert (op.loc[short, "t_tes_start_c"] <= sp + cfg.heat_pump.full_band_k).all()
    # Regression bound: what a 3-h start after a weekend leaves (up to about 2.4 K here at the time of writing).
    assert (op["t_tes_start_c"] <= sp + 3.0).all()
    # The day's COP (charge over electricity) is a weighted harmonic mean of its charging minutes' COPs,
    # each the stated cycle's at that minute's wet bulb: it lies between their extremes (1e-4: the
    # pressure is read from the 5-min BAS points), and never above the cycle's COP at the tower's
    # coldest condenser water.
    tr = season.trace
    charging = tr["q_hp_kw"].to_numpy() > 0
    p = season.bas["p_oa_pa"].reindex(tr.index, method="ffill").to_numpy()
    t_oa, w_oa = tr["t_oa_c"].to_numpy(), tr["w_oa"].to_numpy()
    t_wb = wet_bulb_c(t_oa, psy.relative_humidity_pct(t_oa, w_oa, p), p)
    minute_cop = pd.Series(np.where(charging, _carnot_share_cop(sp, t_wb, cfg.heat_pump)[0], np.nan), tr.index)
    by_day = minute_cop.groupby(tr.index.date)
    day_cop = season.daily["hp_cop_mean"].dropna()
    assert len(day_cop) > 0
    assert (day_cop >= by_day.min().reindex(day_cop.index) * (1 - 1e-4)).all()
    assert (day_cop <= by_day.max().reindex(day_cop.index) * (1 + 1e-4)).all()
    coldest_tower_wb = cfg.heat_pump.min_condenser_water_c - cfg.heat_pump.tower_approach_k
    assert (day_cop <= _carnot_share_cop(sp, coldest_tower_wb, cfg.heat_pump)[0]).all()


def test_limit_temperature_lies_above_the_supply_on_most_minutes(season):
    bas = season.bas
    on = bas["fan_on"] == 1
    pot = (bas["true_t_lim_c"] - bas["t_chws_c"])[on]
    assert pot.notna().all()
    # Where the tank stays stratified the inlet is below the limit nearly always; on the days
    # it collapses (the sizing wants er.COLLAPSE_DAYS_TARGET, 6-14 of 43) the exhausted tank's outlet
    # exceeds the limit for much of the day, so the season-wide share is lower. Regression bounds:
    # the shares are about 0.92 and 0.80 on this season at the time of writing.
    collapsed = {d for d, c in season.daily["collapsed"].items() if c}
    held = ~np.isin(pot.index.date, sorted(collapsed))
    assert (pot[held] > 0).mean() > 0.85
    assert (pot > 0).mean() > 0.7


def test_determinism_same_seed_same_bytes(week_weather, tmp_path):
    w = week_weather.loc[:"2025-07-22 23:59"]
    digests = []
    for run, seed in enumerate((5, 5, 6)):
        r = emulate(w, 7.0, seed=seed, spinup_days=1)
        path = tmp_path / f"run{run}.parquet"
        r.to_parquet(path)
        digests.append(hashlib.sha256(path.read_bytes()).hexdigest())
    assert digests[0] == digests[1]
    assert digests[0] != digests[2]


def test_per_day_charge_schedule_is_followed(week_weather):
    w = week_weather
    days = sorted(set(w.index.date))
    schedule = {d: (9.0 if i % 2 else 6.0) for i, d in enumerate(days)}
    r = emulate(w, schedule, spinup_days=1)
    op = r.daily[r.daily["operating"]]
    # A long optimal start (after the weekend, or after a collapsed day that the 480 kW heat pump
    # cannot fully recharge in its 10-h window) draws on the tank before occupancy; otherwise the
    # tank starts the day at or below that day's setpoint plus the heat pump's full band (the charge
    # stops once the warmest water, the top, is within it; the tank is never heated).
    band = r.config.heat_pump.full_band_k
    short = op["precool_minutes"] <= 120
    assert short.sum() >= 3  # regression bound: three of this week's five days
    for d, row in op.iterrows():
        # Regression bound on long starts: up to about 1.6 K above the setpoint here at the time of writing.
        assert row["t_tes_start_c"] <= schedule[d] + (band if short[d] else 3.0)
    # After a discharged day the heat pump charges to the new setpoint (the first
    # day starts from the uniform 6 C tank of the first setpoint instead), to within its full band.
    ends = op["t_tes_end_c"].shift(1)
    recharged = op.index[1:][(ends.iloc[1:].to_numpy() > op["t_tes_start_c"].iloc[1:].to_numpy() + 1.0)
                             & short.iloc[1:].to_numpy()]
    assert len(recharged) >= 3  # regression bound: the three short days after a discharged one
    for d in recharged:
        assert op.loc[d, "t_tes_start_c"] == pytest.approx(schedule[d], abs=band), d


# --- bad input --------------------------------------------------------------------------------
@pytest.mark.parametrize("value", [4.9, 13.5, float("nan")])
def test_charge_setpoint_outside_range_is_refused(week_weather, value):
    with pytest.raises(EmulatorError, match=r"charge setpoint .* 2025-07-20 .*5-13 C"):
        emulate(week_weather, value)


def test_schedule_missing_a_day_is_refused(week_weather):
    with pytest.raises(EmulatorError, match="no value for 1 simulated day.*2025-07-27"):
        emulate(week_weather, {d: 7.0 for d in sorted(set(week_weather.index.date))[:-1]})


def test_schedule_need_not_name_spinup_days(week_weather):
    days = sorted(set(week_weather.index.date))
    r = emulate(week_weather.loc[:"2025-07-22 23:59"], {days[1]: 8.0, days[2]: 8.0}, spinup_days=1)
    assert list(r.daily.index) == days[1:3]


def test_impossible_zone_setpoint_is_refused(week_weather):
    with pytest.raises(EmulatorError, match="zone setpoint 40 C at 2025-07-20 00:00.* outside 18-32 C"):
        emulate(week_weather, 6.0, zone_setpoint_c=40.0)


def test_weather_with_a_gap_is_refused(week_weather):
    w = week_weather.drop(week_weather.index[1000:1030])
    with pytest.raises(EmulatorError, match=r"gap of 1860 s after 2025-07-20 16:39"):
        emulate(w, 6.0)


def test_weather_with_missing_values_is_refused(week_weather):
    w = week_weather.copy()
    w.iloc[2000:2003, w.columns.get_loc("rh_oa_pct")] = np.nan
    with pytest.raises(EmulatorError, match=r"rh_oa_pct has 3 missing value.*2025-07-21 09:20"):
        emulate(w, 6.0)


def test_weather_lacking_a_column_is_refused(week_weather):
    with pytest.raises(EmulatorError, match="lacks column.*poa_s_wm2"):
        emulate(week_weather.drop(columns="poa_s_wm2"), 6.0)


def test_spinup_longer_than_the_period_is_refused(week_weather):
    with pytest.raises(EmulatorError, match="spinup_days=8"):
        emulate(week_weather, 6.0, spinup_days=8)


def test_emulator_never_imports_a_surrogate():
    """DESIGN.md §1: the emulator depends on psychrometrics and weather only (and on the package's error base
    class, ``tescharge.errors``, and its progress lines, ``tescharge.progress``: modules that import nothing of
    the package)."""
    import ast
    from pathlib import Path

    import tescharge.emulator as emu

    allowed = {"psychrometrics", "weather", "emulator", "errors", "progress"}
    for path in Path(emu.__file__).parent.glob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.level >= 1:
                mod = (node.module or "").split(".")[0]
                if node.level == 2:  # from ..x import y, or from .. import y
                    names = [mod] if mod else [a.name.split(".")[0] for a in node.names]
                    assert all(n in allowed for n in names), (path.name, node.module, names)
            elif isinstance(node, ast.Import):
                for alias in node.names:
                    assert not alias.name.startswith("tescharge.") or alias.name.split(".")[1] in allowed, (
                        path.name, alias.name)
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("tescharge."):
                assert node.module.split(".")[1] in allowed, (path.name, node.module)

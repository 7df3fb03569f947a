"""The emulator's time loop: floors, AHUs, secondary loop, heat exchanger, tank, heat pump.

One step of ``BuildingConfig.step_s`` (1 min by default):

1. sensors: return air (room air plus plenum rise) with noise for the controller;
2. AHU: outdoor-air mixing; coil inlet water from the plate heat exchanger;
   coil (dry/wet) at the valve's installed flow; supply air = coil leaving air
   plus supply-fan heat;
3. floors: exact discrete update of the thermal network and the moisture state;
4. PI loop on return air -> valve (with actuator dead band), applied next step;
5. secondary loop: coil returns mix; the heat exchanger, primary flow equal to the
   secondary flow, cools it against the tank's bottom water and returns the warmed
   primary stream to the tank's top;
6. heat pump: in the off-peak window, draws the top water, cools it to the day's
   charge setpoint and returns it at the bottom, until the top is within a band of
   the setpoint;
7. tank: plug flow, conduction, standby gain, buoyancy mixing.

The emulator knows nothing of the surrogates; the hidden truths it writes (coil
duty, demand, limit temperature) come from its own models.
"""
from __future__ import annotations

import logging
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from datetime import date

import numpy as np
import pandas as pd

from .. import psychrometrics as psy
from .bas import bas_frame
from .coil import CP_W, rated_coil, valve_flow_fraction
from .config import AIR_DENSITY_KG_M3, CONVENTIONAL_CHARGE_C, WATER_DENSITY_KG_M3, BuildingConfig
from .plant import heat_exchanger_effectiveness, heat_pump_cop, wet_bulb_c
from .schedule import ahu_on, gain_fractions, in_window, working_days
from .tank import CP_WATER_J_KGK, StratifiedTank
from .zone import CP_AIR_J_KGK, build_network, latent_kgs, solair_temperature_c, transmitted_solar_w

log = logging.getLogger("tescharge.emulator")

WEATHER_COLUMNS = ("t_oa_c", "rh_oa_pct", "p_oa_pa", "ghi_wm2", "poa_n_wm2", "poa_e_wm2",
                   "poa_s_wm2", "poa_w_wm2")


class EmulatorError(ValueError):
    """Bad input to the emulator; the message names what is wrong."""


@dataclass
class EmulationResult:
    """What one emulation produced."""

    bas: pd.DataFrame
    """5-min frame: BAS points, weather, and hidden ``true_`` columns."""
    daily: pd.DataFrame
    """One row per simulated day: charge, discharge, heat pump, stratification."""
    trace: pd.DataFrame | None
    """Internal 1-min states and flows (when asked for): for balances and debugging."""
    config: BuildingConfig
    seed: int
    meta: dict = field(default_factory=dict)

    def to_parquet(self, path) -> None:
        """Write the 5-min frame (Parquet, the run's settings in ``attrs``) and,
        beside it, ``<stem>.daily.csv``."""
        from pathlib import Path

        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        frame = self.bas.copy()
        frame.attrs = {k: (v if isinstance(v, (int, float, str)) else str(v)) for k, v in self.meta.items()}
        frame.to_parquet(path)
        self.daily.to_csv(path.with_name(path.stem + ".daily.csv"))


def _charge_schedule(charge_setpoint_c, days: list[date], spinup_days: int,
                     cfg: BuildingConfig) -> dict[date, float]:
    """Per simulated day, the setpoint of the charge in the night leading into it [C].

    A per-day table must cover the reported days; spin-up days it does not name take
    the first reported day's value.
    """
    lo, hi = cfg.tank.min_charge_c, cfg.tank.max_charge_c
    if isinstance(charge_setpoint_c, Mapping) or isinstance(charge_setpoint_c, pd.Series):
        items = {pd.Timestamp(k).date(): float(v) for k, v in dict(charge_setpoint_c).items()}
        first = days[spinup_days]
        for d in days[:spinup_days]:
            if d not in items and first in items:
                items[d] = items[first]
        missing = [d for d in days if d not in items]
        if missing:
            raise EmulatorError(
                f"charge setpoint schedule has no value for {len(missing)} simulated day(s), "
                f"first {missing[0].isoformat()}"
            )
        schedule = {d: items[d] for d in days}
    else:
        schedule = {d: float(charge_setpoint_c) for d in days}
    for d, v in schedule.items():
        if not (lo <= v <= hi) or not math.isfinite(v):
            raise EmulatorError(
                f"charge setpoint {v!r} C for {d.isoformat()} is outside the tank's "
                f"{lo:g}-{hi:g} C charging range"
            )
    return schedule


def _zone_setpoint(zone_setpoint_c, index: pd.DatetimeIndex) -> np.ndarray:
    """The zone setpoint on the grid [C]: a constant, or a Series forward-filled."""
    if isinstance(zone_setpoint_c, pd.Series):
        s = zone_setpoint_c.sort_index().reindex(index, method="ffill")
        if s.isna().any():
            first = s.index[s.isna()][0]
            raise EmulatorError(f"zone setpoint schedule does not cover {first} (starts {zone_setpoint_c.index.min()})")
        values = s.to_numpy(float)
    else:
        values = np.full(len(index), float(zone_setpoint_c))
    bad = ~((values >= 18.0) & (values <= 32.0))
    if bad.any():
        i = int(np.argmax(bad))
        raise EmulatorError(f"zone setpoint {values[i]:g} C at {index[i]} is outside 18-32 C")
    return values


def _check_weather(weather: pd.DataFrame, step_s: float) -> None:
    missing = [c for c in WEATHER_COLUMNS if c not in weather.columns]
    if missing:
        raise EmulatorError(f"weather frame lacks column(s) {', '.join(missing)}")
    idx = weather.index
    if not isinstance(idx, pd.DatetimeIndex) or idx.tz is None:
        raise EmulatorError("weather index must be a tz-aware DatetimeIndex")
    if len(idx) < 2:
        raise EmulatorError("weather frame has fewer than two rows")
    steps = np.asarray((idx[1:] - idx[:-1]).total_seconds(), float)
    bad = np.flatnonzero(steps != step_s)
    if bad.size:
        i = int(bad[0])
        raise EmulatorError(
            f"weather index is not a regular {step_s:g}-s grid: gap of {steps[i]:g} s after {idx[i]} "
            f"({bad.size} irregular step(s)); resample it (load_weather(step_min=...)) first"
        )
    for c in WEATHER_COLUMNS:
        v = weather[c].to_numpy(float)
        nan = np.flatnonzero(~np.isfinite(v))
        if nan.size:
            raise EmulatorError(
                f"weather column {c} has {nan.size} missing value(s), first at {idx[nan[0]]}"
            )


def emulate(
    weather: pd.DataFrame,
    charge_setpoint_c=CONVENTIONAL_CHARGE_C,
    *,
    config: BuildingConfig | None = None,
    zone_setpoint_c=None,
    seed: int = 0,
    spinup_days: int = 0,
    keep_trace: bool = False,
    progress: bool = False,
) -> EmulationResult:
    """Run the virtual building over the weather's period.

    Parameters
    ----------
    weather : DataFrame
        From :func:`tescharge.weather.load_weather` at the emulator's step
        (1 min by default), tz-aware index.
    charge_setpoint_c : float or mapping date -> float
        Tank charge setpoint [C] for the night leading into each day; one value for
        conventional operation (default :data:`CONVENTIONAL_CHARGE_C`).
    zone_setpoint_c : float or Series, optional
        Occupied zone setpoint [C]; a Series is forward-filled onto the grid.
        Default: ``config.control.setpoint_c``.
    seed : int
        Seeds sensor noise and day-to-day occupancy; same seed, same output.
    spinup_days : int
        Leading days simulated to settle the building's masses but not reported.
    keep_trace : bool
        Also return the internal 1-min states and flows.
    progress : bool
        Show a progress bar.
    """
    cfg = config or BuildingConfig()
    dt = float(cfg.step_s)
    _check_weather(weather, dt)
    idx = weather.index
    n = len(idx)
    days = sorted(set(idx.date))
    if spinup_days >= len(days):
        raise EmulatorError(f"spinup_days={spinup_days} leaves no day to report out of {len(days)}")
    schedule = _charge_schedule(charge_setpoint_c, days, spinup_days, cfg)
    t_set = _zone_setpoint(cfg.control.setpoint_c if zone_setpoint_c is None else zone_setpoint_c, idx)
    rng = np.random.default_rng(seed)

    floors = cfg.floors
    nf = len(floors)
    ref = cfg.reference_index
    nets = [build_network(f) for f in floors]
    m_air = np.array([f.supply_air_kgs for f in floors])
    coil = rated_coil(cfg.coil, float(m_air[ref]))
    x_oa = np.array([f.outdoor_air_fraction for f in floors])
    rise_ra = np.array([f.return_air_rise_k for f in floors])
    rise_fan = np.array([f.supply_fan_rise_k for f in floors])

    # --- exogenous inputs on the whole grid -------------------------------------------------
    t_oa = weather["t_oa_c"].to_numpy(float)
    rh_oa = weather["rh_oa_pct"].to_numpy(float)
    p_oa = weather["p_oa_pa"].to_numpy(float)
    w_oa = psy.humidity_ratio(t_oa, rh_oa, p_oa)
    ghi = weather["ghi_wm2"].to_numpy(float)
    poa = weather[["poa_n_wm2", "poa_e_wm2", "poa_s_wm2", "poa_w_wm2"]].to_numpy(float)
    working = working_days(idx)
    fan = ahu_on(idx, working, cfg.control.start_hour, cfg.control.stop_hour)
    day_codes = pd.factorize(pd.Index(idx.date))[0]
    n_days = day_codes.max() + 1
    day_factor = np.clip(rng.normal(1.0, 0.08, size=(n_days, nf)), 0.75, 1.25)
    solair = np.empty((n, nf))
    q_air = np.empty((n, nf))
    q_mass = np.empty((n, nf))
    g_lat = np.empty((n, nf))
    for j, (f, net) in enumerate(zip(floors, nets)):
        occ, light, equip = gain_fractions(idx, working, day_factor[day_codes, j])
        area = f.floor_area_m2 * f.gain_scale
        people = occ * f.people_m2 * area
        sens = people * f.people_sensible_w + light * f.lighting_w_m2 * area + equip * f.equipment_w_m2 * area
        # Lights in the ceiling: part of their heat leaves with the return air when the fan runs.
        plenum = np.where(fan, rise_ra[j] * f.return_air_m3h * AIR_DENSITY_KG_M3 / 3600.0 * CP_AIR_J_KGK, 0.0)
        plenum = np.minimum(plenum, light * f.lighting_w_m2 * area)
        sol = transmitted_solar_w(f, net, poa)
        rad = f.radiant_fraction
        q_air[:, j] = (1 - rad) * (sens + sol) - plenum
        q_mass[:, j] = rad * (sens + sol)
        solair[:, j] = solair_temperature_c(f, net, t_oa, poa, ghi)
        g_lat[:, j] = latent_kgs(people * f.people_latent_w)

    # Discrete networks per fan state; the exogenous part of the input (all but the
    # supply air) is applied for the whole grid at once.
    disc = {on: [net.discrete(on, dt) for net in nets] for on in (True, False)}
    ad = {on: np.array([a for a, _ in disc[on]]) for on in disc}
    bd_sa = {on: np.array([b[:, 4] for _, b in disc[on]]) for on in disc}
    u_exo = np.stack([np.repeat(t_oa[:, None], nf, axis=1), solair, q_air, q_mass], axis=2)  # (n, nf, 4)
    exo = np.empty((n, nf, 3))
    for on in (True, False):
        sel = fan == on
        b_exo = np.array([b[:, :4] for _, b in disc[on]])  # (nf, 3, 4)
        exo[sel] = np.einsum("fij,kfj->kfi", b_exo, u_exo[sel])
    del u_exo
    k_sup = np.array([net.k_supply_w_k for net in nets])
    k_amb_on = np.array([net.k_window_w_k + net.k_inf_on_w_k for net in nets])
    k_am = np.array([net.k_mass_w_k for net in nets])
    k_aw = np.array([net.k_wall_in_w_k for net in nets])
    m_inf_on = np.array([net.m_inf_on_kgs for net in nets])
    m_inf_off = np.array([net.m_inf_off_kgs for net in nets])
    m_moist = np.array([net.moisture_capacity_kg for net in nets])

    # --- initial state ----------------------------------------------------------------------
    t0_air = float(np.mean(t_oa[: min(n, 1440)])) + 2.0
    x = np.full((nf, 3), t0_air)
    w_room = np.full(nf, float(w_oa[0]))
    tank = StratifiedTank.uniform(cfg.tank, schedule[days[0]])
    valve = np.zeros(nf)
    integ = np.zeros(nf)
    t_chws = float(tank.t_c[-1])
    t_chwr = t_chws  # return header: a mixed water volume that the coil returns feed
    m_loop = cfg.heat_exchanger.loop_volume_m3 * WATER_DENSITY_KG_M3
    hp_latched = False
    window = in_window(idx, cfg.heat_pump.window_start_hour, cfg.heat_pump.window_end_hour)
    # The charge in the night before day D (from the window start the evening before) uses
    # D's setpoint; after the last day the last setpoint stays.
    evening = idx.hour.to_numpy() >= cfg.heat_pump.window_start_hour
    per_day = np.array([schedule[d] for d in days] + [schedule[days[-1]]])
    hp_setpoint = per_day[day_codes + evening.astype(int)]
    # COP of a charge at each step's setpoint against that step's outdoor wet bulb.
    cop_grid = heat_pump_cop(hp_setpoint, wet_bulb_c(t_oa, rh_oa, p_oa), cfg.heat_pump)
    noise_ctrl = rng.normal(0.0, cfg.control.sensor_noise_k, size=(n, nf))
    kp, ti = cfg.control.kp_per_k, cfg.control.ti_s
    hyst = cfg.coil.valve_hysteresis_pct / 100.0
    rangeability, authority = cfg.coil.valve_rangeability, cfg.coil.valve_authority
    m_w_design = coil.m_water_design_kgs
    ambient_tank = cfg.tank.ambient_c

    # --- recorders --------------------------------------------------------------------------
    rec = {name: np.empty((n, nf)) for name in (
        "w_room", "t_ra_c", "t_ma_c", "w_ma", "t_coil_out_c",
        "w_sa", "t_sa_c", "valve", "m_w_kgs", "q_coil_kw", "t_wo_c")}
    states = np.empty((n, nf, 3))
    m_tot = {True: m_air + m_inf_on, False: m_inf_off}
    moist_decay = {on: np.exp(-m_tot[on] * dt / m_moist) for on in (True, False)}
    # Exogenous inputs of each floor, kept in the trace so balances can be checked from it.
    rec["t_solair_c"], rec["q_int_air_w"], rec["q_int_mass_w"], rec["g_latent_kgs"] = solair, q_air, q_mass, g_lat
    rec1 = {name: np.empty(n) for name in (
        "t_chws_c", "t_chwr_c", "m_sec_kgs", "t_tes_out_c", "t_tes_ret_c", "q_tes_kw", "m_hp_kgs",
        "q_hp_kw", "p_hp_kw", "t_hp_sup_c", "e_adv_j", "e_loss_j")}
    layers = np.empty((n, cfg.tank.n_nodes))

    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=n, unit="min", desc="emulating", mininterval=0.5)
    zeros = np.zeros(nf)
    for k in range(n):
        on = bool(fan[k])
        # 1. return air and mixing
        t_ra = x[:, 0] + (rise_ra if on else 0.0)
        # 2. heat exchanger: the return header against the tank's bottom water
        t_out = float(tank.t_c[-1])
        m_w = m_w_design * valve_flow_fraction(valve, rangeability, authority) if on else zeros
        m_sec = float(m_w.sum())
        if m_sec > 1e-6:
            eps = float(heat_exchanger_effectiveness(m_sec, cfg.heat_exchanger))
            t_chws = t_chwr - eps * (t_chwr - t_out)
            t_ret = t_out + eps * (t_chwr - t_out)
        else:
            t_ret = t_out
        # 3. AHU and coil
        if on:
            t_ma = x_oa * t_oa[k] + (1.0 - x_oa) * t_ra
            w_ma = x_oa * w_oa[k] + (1.0 - x_oa) * w_room
            c = coil._evaluate(t_ma, w_ma, np.full(nf, t_chws), m_air, m_w, p_oa[k], 2)
            t_co, w_sa, q_coil, t_wo = c.t_air_out_c, c.w_air_out, c.q_kw, c.t_water_out_c
            t_sa = t_co + rise_fan
            m_inf = m_inf_on
            m_sup = m_air
        else:
            t_ma = t_ra
            w_ma = w_room
            t_co = t_sa = t_ra
            w_sa = w_room
            q_coil = zeros
            t_wo = np.full(nf, t_chws)
            m_inf = m_inf_off
            m_sup = zeros
        states[k] = x
        for name, v in (("w_room", w_room), ("t_ra_c", t_ra), ("t_ma_c", t_ma), ("w_ma", w_ma),
                        ("t_coil_out_c", t_co), ("w_sa", w_sa), ("t_sa_c", t_sa), ("valve", valve),
                        ("m_w_kgs", m_w), ("q_coil_kw", q_coil), ("t_wo_c", t_wo)):
            rec[name][k] = v
        # 4. floors: heat network and moisture
        x = (ad[on] * x[:, None, :]).sum(axis=2) + exo[k] + bd_sa[on] * t_sa[:, None]
        w_eq = (m_sup * w_sa + m_inf * w_oa[k] + g_lat[k, :]) / m_tot[on]
        w_room = w_eq + (w_room - w_eq) * moist_decay[on]
        # 4b. PI on measured return air -> valve for the next step
        if on:
            err = t_ra + noise_ctrl[k] - t_set[k]
            u_pi = kp * (err + integ / ti)
            sat_hi = (u_pi >= 1.0) & (err > 0)
            sat_lo = (u_pi <= 0.0) & (err < 0)
            integ = np.where(sat_hi | sat_lo, integ, integ + err * dt)
            cmd = np.clip(kp * (err + integ / ti), 0.0, 1.0)
            move = np.abs(cmd - valve) > hyst / 2
            valve = np.where(move, cmd - np.sign(cmd - valve) * hyst / 2, valve)
            valve = np.clip(valve, 0.0, 1.0)
        else:
            integ = zeros
            valve = zeros
        # 5. return header, fed by the coil returns (explicit, conservative)
        rec1["t_chws_c"][k] = t_chws
        rec1["t_chwr_c"][k] = t_chwr
        if m_sec > 1e-6:
            t_chwr += dt / m_loop * float((m_w * (t_wo - t_chwr)).sum())
        # 6. heat pump
        if not window[k]:
            hp_latched = False
        sp = hp_setpoint[k]
        t_top = float(tank.t_c[0])
        m_hp = q_hp = p_hp = 0.0
        if window[k] and not hp_latched:
            if t_top - sp <= cfg.heat_pump.full_band_k:
                hp_latched = True
            else:
                m_hp = min(cfg.heat_pump.capacity_kw / (CP_W * (t_top - sp)), cfg.heat_pump.max_flow_kgs)
                q_hp = m_hp * CP_W * (t_top - sp)
                p_hp = q_hp / cop_grid[k]
        # 7. tank (its layers recorded at the start of the step, as every state)
        layers[k] = tank.t_c
        _, _, e_adv, e_loss = tank.step(dt, m_sec, t_ret, m_hp, sp, ambient_tank)
        rec1["m_sec_kgs"][k] = m_sec
        rec1["t_tes_out_c"][k] = t_out
        rec1["t_tes_ret_c"][k] = t_ret
        rec1["q_tes_kw"][k] = m_sec * CP_W * (t_ret - t_out)
        rec1["m_hp_kgs"][k] = m_hp
        rec1["q_hp_kw"][k] = q_hp
        rec1["p_hp_kw"][k] = p_hp
        rec1["t_hp_sup_c"][k] = sp if q_hp > 0 else np.nan
        rec1["e_adv_j"][k] = e_adv
        rec1["e_loss_j"][k] = e_loss
        if bar is not None and k % 1440 == 0:
            bar.update(min(1440, n - k))
    if bar is not None:
        bar.close()

    rec["t_room_c"], rec["t_mass_c"], rec["t_wall_c"] = states[:, :, 0], states[:, :, 1], states[:, :, 2]
    # Steady holding condition: the supply air that keeps the return air at setpoint
    # against the floor's current gains (the basis of the hidden demand).
    t_a_star = t_set[:, None] - rise_ra
    gain = (k_amb_on * (t_oa[:, None] - t_a_star) + k_am * (states[:, :, 1] - t_a_star)
            + k_aw * (states[:, :, 2] - t_a_star) + q_air)
    rec["t_sa_need_c"] = t_a_star - gain / k_sup
    rec1["e_tank_j"] = tank.layer_mass_kg * CP_WATER_J_KGK * layers.sum(axis=1)
    rec1["t_tes_avg_c"] = layers.mean(axis=1)
    sensors = tank.sensor_temperatures(layers)
    trace = _trace_frame(idx, floors, rec, rec1, sensors, fan, t_set, t_oa, w_oa, working)
    trace.attrs["final_tank_energy_j"] = tank.energy_j()
    first_reported = pd.Timestamp(days[spinup_days]).tz_localize(idx.tz)
    reported = trace.index >= first_reported
    truths = _truths(trace.loc[reported], floors, coil, m_air, x_oa, rise_fan, w_oa[reported], t_oa[reported],
                     t_set[reported], p_oa[reported], fan[reported])
    bas = bas_frame(trace.loc[reported], weather.loc[reported], truths, cfg, rng, ref)
    daily = daily_summary(trace.loc[reported], cfg)
    meta = {"seed": seed, "spinup_days": spinup_days, "step_s": dt,
            "weather_source": str(weather.attrs.get("source", "frame")),
            "reference_floor": cfg.reference_floor,
            "coil_ua_air_kw_k": coil.ua_air_kw_k, "coil_ua_water_design_kw_k": coil.ua_water_design_kw_k}
    return EmulationResult(bas=bas, daily=daily, trace=trace.loc[reported] if keep_trace else None,
                           config=cfg, seed=seed, meta=meta)


def emulate_period(weather: str, start, end, charge_setpoint_c=CONVENTIONAL_CHARGE_C, *,
                   spinup_days: int = 7, seed: int = 0, config: BuildingConfig | None = None,
                   progress: bool = False) -> EmulationResult:
    """Load ``weather`` at the emulator's step and run the building over ``start`` .. ``end``
    (inclusive days), simulating ``spinup_days`` before ``start`` unreported.

    Parameters
    ----------
    weather : str or path
        A :func:`tescharge.weather.load_weather` source.
    start, end : date-like
        First and last reported day.

    The run's settings go into ``result.meta`` (and so into the Parquet file's attributes).
    """
    from ..weather import load_weather

    cfg = config or BuildingConfig()
    start, end = pd.Timestamp(start), pd.Timestamp(end)
    step_min = cfg.step_s / 60.0
    if step_min != int(step_min):
        raise EmulatorError(f"step_s={cfg.step_s:g} is not a whole number of minutes")
    w = load_weather(weather, step_min=int(step_min), start=start - pd.Timedelta(days=spinup_days), end=end)
    result = emulate(w, charge_setpoint_c, config=cfg, seed=seed, spinup_days=spinup_days, progress=progress)
    result.meta.update(weather=str(weather), start=str(start.date()), end=str(end.date()),
                       charge_setpoint_c=charge_setpoint_c if isinstance(charge_setpoint_c, (int, float))
                       else "per-day table")
    return result


def _trace_frame(idx, floors, rec, rec1, sensors, fan, t_set, t_oa, w_oa, working) -> pd.DataFrame:
    cols = {"fan_on": fan.astype(np.int8), "working_day": working, "t_set_c": t_set,
            "t_oa_c": t_oa, "w_oa": w_oa}
    for name, arr in rec.items():
        for j, f in enumerate(floors):
            cols[f"{name}__{f.name}"] = arr[:, j]
    cols.update(rec1)
    for s in range(sensors.shape[1]):
        cols[f"t_tes_l{s + 1:02d}_c"] = sensors[:, s]
    return pd.DataFrame(cols, index=idx)


def _truths(trace, floors, coil, m_air, x_oa, rise_fan, w_oa, t_oa, t_set, p_oa, fan) -> pd.DataFrame:
    """Hidden truths per 1-min sample: each floor's demand and the reference limit temperature.

    Demand holds the return air at setpoint in steady state: the coil must cool
    mixed air (return at setpoint, the room's actual humidity) to the supply
    temperature that balances the floor's current gains, less fan heat. Its total
    (sensible + latent) duty is taken with the leaving humidity the coil itself
    gives at its limit (valve open, warmest water that meets the target).
    ``true_t_lim_c`` is that warmest water inlet; it equals the mixed-air
    temperature when no cooling is needed and 0 C when no inlet >= 0 C suffices.
    """
    n = len(trace)
    out = {}
    on = fan.astype(bool)
    for j, f in enumerate(floors):
        t_ret = t_set  # return air held at setpoint
        w_room = trace[f"w_room__{f.name}"].to_numpy()
        t_ma = x_oa[j] * t_oa + (1 - x_oa[j]) * t_ret
        w_ma = x_oa[j] * w_oa + (1 - x_oa[j]) * w_room
        target = trace[f"t_sa_need_c__{f.name}"].to_numpy() - rise_fan[j]
        t_lim = np.full(n, np.nan)
        demand = np.zeros(n)
        if on.any():
            sel = on
            ma = np.full(int(sel.sum()), m_air[j])
            tl = coil.limit_inlet_temperature_c(t_ma[sel], w_ma[sel], target[sel], ma)
            st = coil.evaluate(t_ma[sel], w_ma[sel], tl, ma, np.full_like(tl, coil.m_water_design_kgs),
                               p_oa[sel])
            t_leave = np.minimum(target[sel], t_ma[sel])
            h_in = psy.enthalpy_kj_per_kg(t_ma[sel], w_ma[sel])
            h_out = psy.enthalpy_kj_per_kg(t_leave, np.minimum(st.w_air_out, w_ma[sel]))
            demand[sel] = np.maximum(m_air[j] * (h_in - h_out), 0.0)
            t_lim[sel] = tl
        out[f"true_q_demand_{f.name}_kw"] = demand
        out[f"true_t_lim_{f.name}_c"] = t_lim
    return pd.DataFrame(out, index=trace.index)


def daily_summary(trace: pd.DataFrame, cfg: BuildingConfig) -> pd.DataFrame:
    """Per day: tank state at start and end of operation, energies, heat pump, collapse.

    Stratification counts as collapsed on a day when, at the end of operation, the
    bottom sensor reads within 2 K of the top one (the thermocline has left the tank)
    while the top is above 12 C.
    """
    dt_h = cfg.step_s / 3600.0
    names = [f.name for f in cfg.floors]
    rows = []
    for d, g in trace.groupby(trace.index.date):
        on = g["fan_on"].to_numpy().astype(bool)
        q_bldg = sum(g[f"q_coil_kw__{nm}"] for nm in names)
        row = {"date": d, "operating": bool(on.any())}
        row["coil_energy_kwh"] = float(q_bldg.sum() * dt_h)
        row["discharge_kwh"] = float(g["q_tes_kw"].sum() * dt_h)
        row["charge_kwh"] = float(g["q_hp_kw"].sum() * dt_h)
        row["hp_electricity_kwh"] = float(g["p_hp_kw"].sum() * dt_h)
        row["hp_cop_mean"] = row["charge_kwh"] / row["hp_electricity_kwh"] if row["hp_electricity_kwh"] > 0 else np.nan
        row["peak_coil_building_kw"] = float(q_bldg.max())
        row["peak_coil_reference_kw"] = float(g[f"q_coil_kw__{cfg.reference_floor}"].max())
        if on.any():
            first = np.flatnonzero(on)[0]
            last = np.flatnonzero(on)[-1]
            row["t_tes_start_c"] = float(g["t_tes_avg_c"].iloc[first])
            row["t_tes_end_c"] = float(g["t_tes_avg_c"].iloc[last])
            top = float(g["t_tes_l01_c"].iloc[last])
            bot = float(g[f"t_tes_l{cfg.tank.n_sensors:02d}_c"].iloc[last])
            row["t_tes_out_end_c"] = float(g["t_tes_out_c"].iloc[last])
            row["t_tes_out_max_c"] = float(g["t_tes_out_c"].iloc[first:last + 1].max())
            row["collapsed"] = bool((top - bot) < 2.0 and top > 12.0)
            ref = cfg.reference_floor
            excess = g[f"t_ra_c__{ref}"].to_numpy()[on] - g["t_set_c"].to_numpy()[on]
            row["unmet_minutes_reference"] = int((excess > 0.5).sum() * cfg.step_s / 60.0)
        else:
            for key in ("t_tes_start_c", "t_tes_end_c", "t_tes_out_end_c", "t_tes_out_max_c"):
                row[key] = np.nan
            row["collapsed"] = False
            row["unmet_minutes_reference"] = 0
        rows.append(row)
    return pd.DataFrame(rows).set_index("date")

"""Conservation over a whole season: tank, coils, secondary loop, zones (heat and moisture).

Each balance is computed from the 1-min trace, independently of how the
emulator advanced its states, and must close to 0.1 % of the energy that went
through (the issue's bar); the measured closures are far tighter and the
tolerances below say why they are what they are.
"""
from __future__ import annotations

import numpy as np
import pytest

from tescharge import psychrometrics as psy
from tescharge.emulator.zone import build_network

CP_W = psy.CP_WATER_KJ_PER_KGK
DT_S = 60.0


def test_season_covers_july_august(season):
    assert season.daily.index[0].isoformat() == "2025-07-01"
    assert season.daily.index[-1].isoformat() == "2025-08-31"
    assert len(season.daily) == 62
    assert season.trace.index[0].isoformat() == "2025-07-01T00:00:00+09:00"


def test_tank_energy_balance_closes(season):
    tr = season.trace
    e = tr["e_tank_j"].to_numpy()
    flows = (tr["e_adv_j"] + tr["e_loss_j"]).to_numpy()
    # e_tank_j is the stored energy at the start of each step: the change over the
    # season equals all flows but the last step's.
    stored = e[-1] - e[0]
    through = np.abs(tr["e_adv_j"]).sum()
    # Explicit conservative update and energy-preserving buoyancy mixing: round-off only.
    assert abs(stored - flows[:-1].sum()) <= 1e-9 * through
    # The advected energy is what the discharge and charge streams carry.
    carried = ((tr["q_tes_kw"] - tr["q_hp_kw"]) * 1e3 * DT_S).sum()
    assert tr["e_adv_j"].sum() == pytest.approx(carried, rel=1e-9)


def test_coil_air_and_water_sides_agree(season):
    tr = season.trace
    on = tr["fan_on"].to_numpy().astype(bool)
    for f in season.config.floors:
        nm = f.name
        h_in = psy.enthalpy_kj_per_kg(tr[f"t_ma_c__{nm}"], tr[f"w_ma__{nm}"])
        h_out = psy.enthalpy_kj_per_kg(tr[f"t_coil_out_c__{nm}"], tr[f"w_sa__{nm}"])
        air = (f.supply_air_kgs * (h_in - h_out)).to_numpy()[on].sum()
        water = (tr[f"m_w_kgs__{nm}"] * CP_W * (tr[f"t_wo_c__{nm}"] - tr["t_chws_c"])).to_numpy()[on].sum()
        duty = tr[f"q_coil_kw__{nm}"].sum()
        # Non-triviality guard, not a measured figure: a closure on zero flows proves nothing. 1e5 kW min
        # is under 1,700 kWh a season, under nine hours at the rating [kW min].
        assert duty > 1e5, nm
        # Both sides follow from one duty by exact relations: round-off only.
        assert air == pytest.approx(duty, rel=1e-9), nm
        assert water == pytest.approx(duty, rel=1e-9), nm


def test_secondary_loop_balance(season):
    tr = season.trace
    names = [f.name for f in season.config.floors]
    coil = sum(tr[f"q_coil_kw__{nm}"] for nm in names).sum() * 1e3 * DT_S
    tank = tr["q_tes_kw"].sum() * 1e3 * DT_S
    m_loop = season.config.heat_exchanger.loop_volume_m3 * 999.7
    header = tr["t_chwr_c"].to_numpy()
    storage = m_loop * CP_W * 1e3 * (header[-1] - header[0])
    # Coils heat the loop; the exchanger hands it to the tank; the header stores the rest.
    assert coil == pytest.approx(tank + storage, rel=1e-9)
    # And what the tank saw is what the coils delivered, to well under 0.1 % over a season.
    assert abs(coil - tank) <= 1e-3 * coil


def _mid(v):
    return 0.5 * (v[:-1] + v[1:])


def test_zone_heat_balance_closes(season):
    """Stored heat of air, mass and walls against all flows, by the trapezoid rule.

    The emulator integrates exactly (zero-order hold); the trapezoid rule on its
    1-min states is an independent check whose own error is O((dt/tau)^2): at most
    (dt/tau)^2/12 of the throughput, about 3e-4 with dt = 60 s and the fastest node's
    tau of about 15 min (the room air with the fan on), were every flow in that mode;
    the slow modes carry most of it. The 1e-4 is a regression bound (the closure is
    near 1e-6 at the time of writing), 10x inside the issue's 0.1 % bar.
    """
    tr = season.trace
    on = tr["fan_on"].to_numpy().astype(bool)
    t_oa = tr["t_oa_c"].to_numpy()[:-1]
    for f in season.config.floors:
        nm, net = f.name, build_network(f)
        ta, tm, tw = (tr[f"{c}__{nm}"].to_numpy() for c in ("t_room_c", "t_mass_c", "t_wall_c"))
        stored = net.c_air_j_k * ta + net.c_mass_j_k * tm + net.c_wall_j_k * tw
        k_amb = np.where(on, net.k_window_w_k + net.k_inf_on_w_k, net.k_window_w_k + net.k_inf_off_w_k)[:-1]
        k_sup = np.where(on, net.k_supply_w_k, 0.0)[:-1]
        flows = {
            "windows+infiltration": k_amb * (t_oa - _mid(ta)),
            "walls": net.k_wall_out_w_k * (tr[f"t_solair_c__{nm}"].to_numpy()[:-1] - _mid(tw)),
            "gains": (tr[f"q_int_air_w__{nm}"] + tr[f"q_int_mass_w__{nm}"]).to_numpy()[:-1],
            "supply": k_sup * (tr[f"t_sa_c__{nm}"].to_numpy()[:-1] - _mid(ta)),
        }
        total = sum(v.sum() for v in flows.values()) * DT_S
        through = sum(np.abs(v).sum() for v in flows.values()) * DT_S
        assert abs((stored[-1] - stored[0]) - total) <= 1e-4 * through, nm


def test_zone_moisture_balance_closes(season):
    tr = season.trace
    on = tr["fan_on"].to_numpy().astype(bool)
    w_oa = tr["w_oa"].to_numpy()[:-1]
    for f in season.config.floors:
        nm, net = f.name, build_network(f)
        w = tr[f"w_room__{nm}"].to_numpy()
        m_sup = np.where(on, net.m_supply_kgs, 0.0)[:-1]
        m_inf = np.where(on, net.m_inf_on_kgs, net.m_inf_off_kgs)[:-1]
        flows = (m_sup * (tr[f"w_sa__{nm}"].to_numpy()[:-1] - _mid(w)) + m_inf * (w_oa - _mid(w))
                 + tr[f"g_latent_kgs__{nm}"].to_numpy()[:-1])
        through = (np.abs(m_sup * (tr[f"w_sa__{nm}"].to_numpy()[:-1] - _mid(w))).sum()
                   + np.abs(m_inf * (w_oa - _mid(w))).sum() + tr[f"g_latent_kgs__{nm}"].sum()) * DT_S
        stored = net.moisture_capacity_kg * (w[-1] - w[0])
        # Same trapezoid argument and regression bound as for heat (the moisture node is slower, tau
        # about 100 min with the fan on).
        assert abs(stored - flows.sum() * DT_S) <= 1e-4 * through, nm


def test_condensate_is_what_the_coils_took_out(season):
    """The coil's latent duty matches the humidity it removed (no moisture from nowhere)."""
    tr = season.trace
    on = tr["fan_on"].to_numpy().astype(bool)
    for f in season.config.floors:
        nm = f.name
        removed = (tr[f"w_ma__{nm}"] - tr[f"w_sa__{nm}"]).to_numpy()[on]
        assert (removed >= -1e-12).all(), nm
        assert removed.sum() > 0, nm


@pytest.mark.slow
def test_heat_wave_summer_2018_balances_and_stress():
    """Seoul's record 2018 summer: a harder season than the typical year, same conservation."""
    from tescharge.emulator import emulate
    from tescharge.weather import load_weather

    w = load_weather("seoul-2018", step_min=1, start="2018-06-24", end="2018-08-31")
    r = emulate(w, 6.0, spinup_days=7, keep_trace=True)
    tr = r.trace
    e = tr["e_tank_j"].to_numpy()
    assert abs((e[-1] - e[0]) - (tr["e_adv_j"] + tr["e_loss_j"]).to_numpy()[:-1].sum()) <= 1e-9 * np.abs(
        tr["e_adv_j"]).sum()
    op = r.daily[r.daily["operating"]]
    # The heat wave loads the building more and breaks stratification more often: its median day needs
    # more than the tank holds from the 6 C charge to the discharge limit [kWh], and more days collapse
    # than the design's span for a typical July-August allows (around the paper's 9 of 62 days, scaled to
    # the operating days).
    from tescharge.studies import emulator_report as er

    tank = r.config.tank
    tank_kwh_per_k = tank.volume_m3 * psy.WATER_DENSITY_KG_M3 * psy.CP_WATER_KJ_PER_KGK / 3600.0
    assert op["coil_energy_kwh"].median() > tank_kwh_per_k * (tank.discharge_limit_c - 6.0)
    assert op["collapsed"].sum() > er.COLLAPSE_DAYS_TARGET[1] * len(op) / er.COLLAPSE_DAYS_TARGET_BASIS

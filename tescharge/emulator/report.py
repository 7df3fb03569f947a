"""Season figures of an emulation, next to the sizing targets the design derives from the paper."""
from __future__ import annotations

import numpy as np

from .. import psychrometrics as psy

TARGETS = {
    "building_daily_kwh": "1,800-3,800 kWh per operating day (Jul-Aug)",
    "peak_reference_demand_kw": "approaches the coil's 194 kW on the hottest days",
    "collapse_days": "stratification collapses on high-load days (paper: 9 of 62 days)",
    "mean_potential_k": "limit minus actual coil inlet, paper 4.52 K",
    "tank_capacity_kwh_per_k": "about 317 kWh/K (273 m3)",
}


def season_figures(result) -> dict:
    """Figures a reader checks first: loads, peaks, collapse, potential, heat pump."""
    daily = result.daily
    bas = result.bas
    op = daily[daily["operating"]]
    on = bas["fan_on"].to_numpy().astype(bool)
    potential = (bas["true_t_lim_c"] - bas["t_chws_c"]).to_numpy()[on]
    peak_ref = bas.groupby(bas.index.date)["true_q_demand_kw"].max()
    cfg = result.config
    tank_kwh_per_k = cfg.tank.volume_m3 * psy.WATER_DENSITY_KG_M3 * psy.CP_WATER_KJ_PER_KGK / 3600.0
    return {
        "days": int(len(daily)),
        "operating_days": int(len(op)),
        "building_daily_kwh_min": float(op["coil_energy_kwh"].min()) if len(op) else np.nan,
        "building_daily_kwh_median": float(op["coil_energy_kwh"].median()) if len(op) else np.nan,
        "building_daily_kwh_max": float(op["coil_energy_kwh"].max()) if len(op) else np.nan,
        "peak_reference_demand_kw": float(peak_ref.max()) if len(peak_ref) else np.nan,
        "peak_reference_coil_kw": float(op["peak_coil_reference_kw"].max()) if len(op) else np.nan,
        "peak_building_coil_kw": float(op["peak_coil_building_kw"].max()) if len(op) else np.nan,
        "collapse_days": int(op["collapsed"].sum()) if len(op) else 0,
        "mean_potential_k": float(np.nanmean(potential)) if potential.size else np.nan,
        "mean_t_tes_start_c": float(op["t_tes_start_c"].mean()) if len(op) else np.nan,
        "mean_t_tes_end_c": float(op["t_tes_end_c"].mean()) if len(op) else np.nan,
        "max_t_tes_out_c": float(op["t_tes_out_max_c"].max()) if len(op) else np.nan,
        "charge_kwh_total": float(daily["charge_kwh"].sum()),
        "discharge_kwh_total": float(daily["discharge_kwh"].sum()),
        "hp_electricity_kwh_total": float(daily["hp_electricity_kwh"].sum()),
        "hp_cop_season": float(daily["charge_kwh"].sum() / daily["hp_electricity_kwh"].sum())
        if daily["hp_electricity_kwh"].sum() > 0 else np.nan,
        "unmet_minutes_reference": int(op["unmet_minutes_reference"].sum()) if len(op) else 0,
        "tank_capacity_kwh_per_k": float(tank_kwh_per_k),
    }


def format_season_figures(fig: dict) -> str:
    """A table a reader takes in at a glance."""
    rows = [
        ("days simulated / operating", f"{fig['days']} / {fig['operating_days']}", ""),
        ("building coil energy per operating day [kWh]",
         f"{fig['building_daily_kwh_min']:.0f} / {fig['building_daily_kwh_median']:.0f} / "
         f"{fig['building_daily_kwh_max']:.0f} (min/median/max)", TARGETS["building_daily_kwh"]),
        ("reference floor peak demand [kW]", f"{fig['peak_reference_demand_kw']:.0f}",
         TARGETS["peak_reference_demand_kw"]),
        ("reference / building peak coil duty [kW]",
         f"{fig['peak_reference_coil_kw']:.0f} / {fig['peak_building_coil_kw']:.0f}", ""),
        ("days with collapsed stratification", f"{fig['collapse_days']} of {fig['operating_days']}",
         TARGETS["collapse_days"]),
        ("mean potential: T_lim - coil inlet [K]", f"{fig['mean_potential_k']:.2f}", TARGETS["mean_potential_k"]),
        ("tank mean at start / end of operation [C]",
         f"{fig['mean_t_tes_start_c']:.2f} / {fig['mean_t_tes_end_c']:.2f}", ""),
        ("highest tank outlet in operation [C]", f"{fig['max_t_tes_out_c']:.2f}", "discharge limit 17 C"),
        ("charged / discharged [MWh]",
         f"{fig['charge_kwh_total'] / 1e3:.1f} / {fig['discharge_kwh_total'] / 1e3:.1f}", ""),
        ("heat pump electricity [MWh], season COP",
         f"{fig['hp_electricity_kwh_total'] / 1e3:.2f}, {fig['hp_cop_season']:.2f}", ""),
        ("unmet minutes, reference floor (return > setpoint + 0.5 K)",
         f"{fig['unmet_minutes_reference']}", ""),
    ]
    w0 = max(len(r[0]) for r in rows)
    w1 = max(len(r[1]) for r in rows)
    lines = [f"{'figure':<{w0}}  {'emulator':<{w1}}  target (design)", "-" * (w0 + w1 + 30)]
    lines += [f"{a:<{w0}}  {b:<{w1}}  {c}" for a, b, c in rows]
    return "\n".join(lines)

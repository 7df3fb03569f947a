"""Submodel validation: the paper's Tables 4-8 on the emulator's data, and each surrogate
against the emulator's hidden truths.

Every submodel is fitted on its calibration split of the emulated summer
(:data:`tescharge.surrogates.data.SPLITS`), seeing only the BAS view, and scored on
its test split; the truths (``true_`` columns) enter only the scoring.

The tables of each submodel are those of :mod:`tescharge.studies.validation` (one
module per submodel); the paper's figures they are set against are
:mod:`tescharge.studies.validation.paper`.

Writes ``metrics.json`` (flat headline figures plus each submodel's full tables),
``metrics.md`` (the paper's table layout, per test week and average, next to the
paper's figures and the targets), figures (time series, scatter, Bland-Altman) and
the fitted models as JSON.
"""
from __future__ import annotations

import dataclasses
import json
import logging
import time
from pathlib import Path

import numpy as np
import pandas as pd

from ..formulation import Submodels
from ..formulation.profiles import day_profiles
from ..planning.calibration import fit_building_scale, fit_submodels
from ..planning.datasets import emulated_season
from ..reporting import json_ready
from ..surrogates import coil as coil_mod
from ..surrogates import zone_load as zone_mod
from ..surrogates.coil_limit import smooth_fidelity
from ..surrogates.data import SPLITS, bas_view, operating_days, operating_mask, select_days, split
from .plots import comparison_figure
from .validation import coil as coil_val
from .validation import humidity as hum_val
from .validation import tes as tes_val
from .validation import zone_load as zone_val
from .validation.paper import PAPER_HEADLINE

log = logging.getLogger("tescharge.studies.submodel_validation")

TARGETS = {
    "rh_cvrmse_pct": 7.2, "room_t_cvrmse_pct": 2.4, "load_cum_cvrmse_pct": 17.0,
    "coil_sa_t_cvrmse_pct": 2.8, "coil_q_cvrmse_pct": 10.0, "tes_peak_cvrmse_pct": 2.8,
    "t_lim_rmse_vs_truth_k": 0.5, "smooth_t_lim_max_err_k": 0.1,
    "tank_energy_daily_cvrmse_pct": 8.0, "tank_energy_daily_abs_nmbe_pct": 3.0, "t_lim_rmse_vs_truth_warm_k": 0.5,
    "outlet_rmse_closed_loop_k": 1.0, "real_tank_mixing_peak_cvrmse_pct": 6.0,
}
"""Upper bounds the issue sets on the emulator's test weeks."""

LABELS = {
    "rh_cvrmse_pct": "indoor RH, CV(RMSE) [%] (Table 4)",
    "rh_r2": "indoor RH, R² [-] (Table 4, mean of the weeks)",
    "rh_r2_pooled": "indoor RH, R² [-] (all test steps pooled)",
    "room_t_cvrmse_pct": "room temperature, CV(RMSE) [%] (Table 5)",
    "load_cvrmse_pct": "load per step, CV(RMSE) [%] (Table 6)",
    "load_cum_cvrmse_pct": "cumulative load, CV(RMSE) [%] (Table 6)",
    "coil_sa_t_cvrmse_pct": "coil supply air, CV(RMSE) [%] (Table 7)",
    "coil_q_cvrmse_pct": "coil capacity, CV(RMSE) [%] (Table 7)",
    "tes_peak_cvrmse_pct": "TES outlet at peak, CV(RMSE) [%] (Table 8)",
    "tes_end_cvrmse_pct": "TES outlet at end, CV(RMSE) [%] (Table 8)",
    "t_lim_rmse_vs_truth_k": "planned T_lim against the emulator's truth, conventional days, RMSE [K]",
    "t_lim_rmse_vs_truth_warm_k": "planned T_lim against the truth, warm-water check days, RMSE [K]",
    "coil_t_lim_rmse_vs_truth_measured_k": "hybrid coil's T_lim at measured inputs against the truth, RMSE [K]",
    "tank_energy_daily_cvrmse_pct": "planned tank energy, daily CV(RMSE) [%]",
    "tank_energy_daily_abs_nmbe_pct": "planned tank energy, daily |NMBE| [%]",
    "tank_energy_step_cvrmse_pct": "planned tank discharge per step, CV(RMSE) [%]",
    "outlet_rmse_closed_loop_k": "TES outlet (mixing form) over all operating steps, charges 5-13 °C, RMSE [K]",
    "real_tank_mixing_peak_cvrmse_pct": "real tank outlet at peak, mixing form (bottom baseline), CV(RMSE) [%]",
    "smooth_t_lim_max_err_k": "smooth T_lim surrogate against the hybrid, max |error| [K]",
    "real_tank_peak_cvrmse_pct": "real tank outlet at peak, CV(RMSE) [%]",
}


def fit_all(frame: pd.DataFrame) -> tuple[dict, dict]:
    """Fit the four submodels on their calibration splits of the BAS view
    (:func:`tescharge.planning.calibration.fit_submodels`), plus the wet-only coil variant.

    Returns ``(models, fit_seconds)``.
    """
    models, seconds = fit_submodels(frame)
    # The wet-only variant shows what modelling the dry regime is worth (same mixed-air view, same metric).
    coil_train = models["coil_inputs"].training_frame(split(bas_view(frame), "coil")[0])
    models["coil_wet_only"] = coil_mod.HybridCoilModel(regimes="wet", shr=models["coil_inputs"].hybrid_shr).fit(
        coil_train)
    return models, seconds


def headline(v: dict) -> dict:
    """The flat figures of ``metrics.json`` from the submodels' validation tables."""
    hum, zone, coil, tes = v["humidity"], v["zone_load"], v["coil"], v["tes"]
    real = tes.get("real_tank") or {}
    real_peak = (real.get("cv") or {}).get("peak", {}).get("cvrmse_pct") if real.get("available", True) else None
    return {
        "rh_cvrmse_pct": hum["models"]["ensemble"]["ave"]["cvrmse_pct"],
        "rh_r2": hum["models"]["ensemble"]["ave"]["r2"],
        "rh_cvrmse_pooled_pct": hum["models"]["ensemble"]["all"]["cvrmse_pct"],
        "rh_r2_pooled": hum["models"]["ensemble"]["all"]["r2"],
        "room_t_cvrmse_pct": float(zone["table5"].loc["ave", "cvrmse_pct"]),
        "load_cvrmse_pct": float(zone["table6_instantaneous"].loc["ave", "cvrmse_pct"]),
        "load_cum_cvrmse_pct": float(zone["table6_cumulative"].loc["ave", "cvrmse_pct"]),
        "coil_sa_t_cvrmse_pct": coil["headline"]["coil_sa_t_cvrmse_pct"],
        "coil_q_cvrmse_pct": coil["headline"]["coil_q_cvrmse_pct"],
        "tes_peak_cvrmse_pct": tes["average"]["peak"]["cvrmse_pct"],
        "tes_end_cvrmse_pct": tes["average"]["end"]["cvrmse_pct"],
        "coil_t_lim_rmse_vs_truth_measured_k": coil["headline"]["t_lim_rmse_vs_truth_k"],
        "smooth_t_lim_max_err_k": v["smooth_coil"]["max_abs_err_k"],
        "real_tank_peak_cvrmse_pct": real_peak,
        "building_load_daily_nmbe_vs_truth_pct": zone["truth"]["daily_building_total_vs_true_building"]["nmbe_pct"],
    }


def run(out_dir="results/submodel_validation", *, quick: bool = False) -> dict:
    """Fit, validate, and write the tables and figures; return the headline figures.

    ``quick`` skips the per-day figures beyond the first test week (same fits, same
    metrics: the metrics are what the tests check).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t_wall = time.perf_counter()
    frame = emulated_season(commissioning=True)
    models, fit_s = fit_all(frame)
    test = {name: split(frame, name)[1] for name in ("humidity", "zone_load", "coil", "tes")}
    test["coil"] = models["coil_inputs"].training_frame(test["coil"])  # the coil in its own (mixed-air) terms
    v = {
        "humidity": hum_val.validation_metrics(models["humidity"], test["humidity"]),
        "zone_load": zone_val.validation_metrics(models["zone_load"], test["zone_load"]),
        "coil": coil_val.validation_metrics(models["coil"], test["coil"], wet_only=models["coil_wet_only"],
                                            smooth=models["smooth_coil"]),
        "smooth_coil": smooth_fidelity(models["smooth_coil"], models["coil"]),
        "tes": tes_val.validation_metrics(models["tes"], test["tes"]),
    }
    head = headline(v)
    checks = plan_checks(models, frame)
    head.update({k: val for k, val in checks.items() if k != "warm_check"})
    head["tank_energy_daily_abs_nmbe_pct"] = abs(head["tank_energy_daily_nmbe_pct"])
    head["real_tank_mixing_peak_cvrmse_pct"] = _real_tank_mixing()
    figures = _figures(models, test, out / "figures", quick=quick)
    for name, m in models.items():
        m.save(out / "models" / f"{name}.json")
    # the building scale too (the tank's load for a folder read without tank_load.json)
    _, building = fit_building_scale(_models(models), frame)
    (out / "models" / "building.json").write_text(json.dumps(building, indent=1))
    doc = {
        **{k: json_ready(val) for k, val in head.items()},
        "paper": PAPER_HEADLINE,
        "targets": TARGETS,
        "meets_target": {k: (None if head.get(k) is None else bool(head[k] <= lim)) for k, lim in TARGETS.items()},
        "fit_s": fit_s,
        "wall_s": time.perf_counter() - t_wall,
        "figures": [str(p.relative_to(out)) for p in figures],
        "tables": json_ready(v),
        "warm_check": json_ready(checks["warm_check"]),
    }
    (out / "metrics.json").write_text(json.dumps(doc, indent=1, allow_nan=False))
    (out / "metrics.md").write_text(_markdown(head, v, fit_s))
    return doc


def _markdown(head: dict, v: dict, fit_s: dict) -> str:
    lines = ["# Submodel validation on the emulator's test weeks", "",
             "Each submodel fitted on its calibration split of the emulated July-September (BAS columns only), "
             "scored on its test split. Figures: ASHRAE Guideline 14 (NMBE, CV(RMSE) with n - 1, R²).", "",
             "| figure | tescharge | paper | target | meets |", "|---|---|---|---|---|"]
    for key, label in LABELS.items():
        val = head.get(key)
        paper = PAPER_HEADLINE.get(key)
        lim = TARGETS.get(key)
        meets = "" if lim is None or val is None else ("yes" if val <= lim else "**no**")
        lines.append(f"| {label} | {'n/a (data absent)' if val is None else f'{val:.3g}'} | "
                     f"{'' if paper is None else paper} | {'' if lim is None else f'<= {lim}'} | {meets} |")
    lines += ["", "Fit times [s]: " + ", ".join(f"{k} {s:.1f}" for k, s in fit_s.items()), ""]
    # Table 4: RH per week
    lines += ["## Table 4 - indoor relative humidity (ensemble, recursive day forecast)", "",
              "| week | NMBE [%] | CV(RMSE) [%] | R² | n |", "|---|---|---|---|---|"]
    ens = v["humidity"]["models"]["ensemble"]
    for wk, m in ens.items():
        lines.append(f"| {wk} | {m['nmbe_pct']:.2f} | {m['cvrmse_pct']:.2f} | {m['r2']:.2f} | {m['n']} |")
    p = v["humidity"]["paper"]["ave"]
    lines += [f"| paper ave | {p['nmbe_pct']} | {p['cvrmse_pct']} | {p['r2']} | |",
              f"\nEnsemble weight on model A: {v['humidity']['weight']:.3f}.", ""]
    for title, key in (("Table 5 - room (return-air) temperature, operating steps", "table5"),
                       ("Table 6 - cooling load per step", "table6_instantaneous"),
                       ("Table 6 - cumulative daily load", "table6_cumulative")):
        t = v["zone_load"][key]
        lines += [f"## {title}", "", "| week | NMBE [%] | CV(RMSE) [%] | R² | n |", "|---|---|---|---|---|"]
        for wk, r in t.iterrows():
            lines.append(f"| {wk} | {r['nmbe_pct']:.2f} | {r['cvrmse_pct']:.2f} | {r['r2']:.2f} | {int(r['n'])} |")
        lines.append("")
    z = v["zone_load"]["truth"]
    lines += ["Reference-floor load scaled by the coil-capacity ratio (x5, divided by SHR 0.8) against the "
              "emulator's true building demand, daily energy: "
              f"NMBE {z['daily_building_total_vs_true_building']['nmbe_pct']:.1f} %, "
              f"CV(RMSE) {z['daily_building_total_vs_true_building']['cvrmse_pct']:.1f} % "
              f"(true mean {z['daily_true_building_kwh_mean']:.0f} kWh/day, model {z['daily_building_total_kwh_mean']:.0f}).",
              ""]
    lines += ["## Table 7 - coil", ""] + coil_val.markdown_table(v["coil"], v["smooth_coil"]) + [""]
    lines += ["## Table 8 - TES outlet", "", "| week | peak CV(RMSE) [%] | peak R² | end CV(RMSE) [%] | end R² |",
              "|---|---|---|---|---|"]
    for wk, m in v["tes"]["weeks"].items():
        lines.append(f"| {wk} | {m['peak']['cvrmse_pct']:.2f} | {m['peak']['r2']:.2f} | "
                     f"{m['end']['cvrmse_pct']:.2f} | {m['end']['r2']:.2f} |")
    a, p = v["tes"]["average"], v["tes"]["paper"]
    lines += [f"| ave | {a['peak']['cvrmse_pct']:.2f} | {a['peak']['r2']:.2f} | {a['end']['cvrmse_pct']:.2f} | "
              f"{a['end']['r2']:.2f} |",
              f"| paper | {p['peak']['cvrmse_pct']} | {p['peak']['r2']} | {p['end']['cvrmse_pct']} | {p['end']['r2']} |",
              ""]
    real = v["tes"].get("real_tank") or {}
    if real.get("cv"):
        lines.append(f"Real stratified tank (leave-one-day-out over {real['cv']['peak'].get('n', '?')} days): "
                     f"peak CV(RMSE) {real['cv']['peak']['cvrmse_pct']:.2f} %, "
                     f"effective volume {real.get('volume_inferred_m3', float('nan')):.0f} m³ "
                     f"(stated {real.get('volume_stated_m3', float('nan')):.0f}).")
    else:
        lines.append("Real stratified tank: data absent, not scored.")
    return "\n".join(lines) + "\n"


def _figures(models: dict, test: dict, folder: Path, *, quick: bool) -> list[Path]:
    paths = []
    # Indoor RH: recursive forecast over the test split.
    t = test["humidity"]
    fc = models["humidity"].forecast(bas_view(t))
    meas = t["rh_ra_pct"].reindex(fc.index)
    paths.append(comparison_figure(meas, fc["rh_ra_pct"], title="Indoor RH, recursive day forecast (test weeks)",
                                   quantity="return-air RH", unit="%", path=folder / "rh.png"))
    # Zone: room temperature and load on operating steps.
    t = test["zone_load"]
    pred = models["zone_load"].predict(bas_view(t))
    on = t["fan_on"] == 1
    if quick:
        on &= t.index < t.index[0] + pd.Timedelta(days=7)
    paths.append(comparison_figure(t["t_ra_c"][on], pred["t_room_c"][on], title="Room (return-air) temperature, RC 4R2C",
                                   quantity="temperature", unit="C", path=folder / "room_temperature.png"))
    q_meas = pd.Series(zone_mod.measured_sensible_load_kw(t["t_ra_c"], t["t_sa_c"], t["rh_ra_pct"], t["p_oa_pa"],
                                                          t["fan_on"]), index=t.index)
    paths.append(comparison_figure(q_meas[on], pred["q_req_kw"][on], title="Sensible load removed by the AHU, RC 4R2C",
                                   quantity="load", unit="kW", path=folder / "load.png",
                                   measured_label="BAS estimate"))
    # Coil limit temperature against the truth.
    paths += coil_val.validation_figures(models["coil"], test["coil"], folder)
    # TES outlet at peak and at the end, one point per day.
    days = models["tes"].predict_days(test["tes"])
    for kind, meas_col, pred_col in (("peak", "t_out_peak_c", "t_out_peak_pred_c"),
                                     ("end", "t_out_end_c", "t_out_end_pred_c")):
        idx = pd.DatetimeIndex(pd.to_datetime(days.index))
        paths.append(comparison_figure(pd.Series(days[meas_col].to_numpy(), index=idx),
                                       pd.Series(days[pred_col].to_numpy(), index=idx),
                                       title=f"TES outlet at {kind} load, one point per test day",
                                       quantity="outlet temperature", unit="C", path=folder / f"tes_{kind}.png"))
    return paths


# ---------------------------------------------------------------------------------------------
# what the plan sees: the tank's energy, the coil limit and the outlet against the truths
# ---------------------------------------------------------------------------------------------
WARM_CHECK = {"low_c": 5.0, "high_c": 13.0, "seed": 11}
"""The warm-water check run (:func:`plan_checks`): the TES test split's working days charged at setpoints spread
over 5-13 °C (:func:`~tescharge.planning.commissioning.stratified_charges`), conventional otherwise."""
WARM_DAY_C = 7.0
"""A day of the check run counts as warm-water when its charge is at least this [°C]."""


def _models(models: dict) -> Submodels:
    return Submodels(models["humidity"], models["zone_load"], models["smooth_coil"], models["tes"],
                     coil=models["coil"], tank_load=models.get("tank_load"), plate_hx=models.get("plate_hx"),
                     coil_inputs=models.get("coil_inputs"), charging=models.get("charging"))


def _rmse(a) -> float:
    a = np.asarray(a, float)
    return float(np.sqrt(np.mean(a ** 2))) if a.size else float("nan")


def _limit_errors(sub: Submodels, frame: pd.DataFrame, days) -> tuple[np.ndarray, list]:
    """Per occupied step of ``days``: the planned coil limit (no back-off, no exchanger) minus ``true_t_lim_c``."""
    bare = dataclasses.replace(sub, plate_hx=None)
    errs, per_day = [], []
    for d in days:
        day = select_days(frame, str(d), str(d))
        on = operating_mask(day)
        if not on.any():
            continue
        pr = day_profiles(bare, bas_view(day))
        e = pr.derived().t_lim_c - day["true_t_lim_c"].to_numpy(float)[on]
        e = e[np.isfinite(e)]
        errs.append(e)
        per_day.append(d)
    return (np.concatenate(errs) if errs else np.array([])), per_day


def plan_checks(models: dict, frame: pd.DataFrame, weather: str = "seoul-tmyx") -> dict:
    """The figures of what the day-ahead problem is fed, against what the plant did.

    * ``tank_energy_*``: the planned tank discharge (day forecast, perfect weather) against the BAS tank
      energy (flow x c_p x (return - supply)) on the TES test split's operating steps: daily CV(RMSE) and
      NMBE [%], per-step CV(RMSE) [%];
    * ``t_lim_rmse_vs_truth_k`` / ``t_lim_bias_vs_truth_k``: the planned coil limit against ``true_t_lim_c``
      over the coil test split's occupied steps (conventional charging) [K];
    * a warm-water check run: the TES test split emulated again with charges spread over 5-13 °C
      (:data:`WARM_CHECK`); ``t_lim_rmse_vs_truth_warm_k`` over its days charged at :data:`WARM_DAY_C` or
      warmer, ``..._warm_late_k`` after 14:00; ``outlet_rmse_closed_loop_k``: the TES model's outlet at the
      measured start and layer mean against the BAS outlet over every operating step with flow, all charges;
      ``outlet_chain_rmse_closed_loop_k``: the same with the layer mean the plan forecasts (planned discharge).
    """
    from ..emulator import emulate_period
    from ..planning.commissioning import stratified_charges
    from ..surrogates.tank_load import measured_tank_kw

    sub = _models(models)
    out = {}
    test = split(frame, "tes")[1]
    bas = bas_view(test)
    e_plan, e_meas, s_plan, s_meas = [], [], [], []
    for d in operating_days(bas):
        day = select_days(bas, str(d), str(d))
        on = operating_mask(day)
        q_plan = day_profiles(sub, day).q_tes_kw
        q_meas = measured_tank_kw(day)[on]
        e_plan.append(q_plan.sum() / 12.0)
        e_meas.append(q_meas.sum() / 12.0)
        s_plan.append(q_plan)
        s_meas.append(q_meas)
    e_plan, e_meas = np.array(e_plan), np.array(e_meas)
    s_err = np.concatenate(s_plan) - np.concatenate(s_meas)
    out["tank_energy_daily_cvrmse_pct"] = 100.0 * _rmse(e_plan - e_meas) / float(e_meas.mean())
    out["tank_energy_daily_nmbe_pct"] = 100.0 * float((e_plan - e_meas).sum()) / float(e_meas.sum())
    out["tank_energy_step_cvrmse_pct"] = 100.0 * _rmse(s_err) / float(np.concatenate(s_meas).mean())
    out["tank_energy_days"] = int(e_plan.size)

    coil_test = split(frame, "coil")[1]
    err, _ = _limit_errors(sub, coil_test, operating_days(coil_test))
    out["t_lim_rmse_vs_truth_k"], out["t_lim_bias_vs_truth_k"] = _rmse(err), float(err.mean())

    first, last = SPLITS["tes"]["test"]
    days = [d.date() for d in pd.date_range(first, last)]
    working = [d for d in days if d in set(operating_days(bas))]
    charges = {d: 6.0 for d in pd.date_range(pd.Timestamp(first) - pd.Timedelta(days=7), last).date}
    charges.update(stratified_charges(working, **{k: WARM_CHECK[k] for k in ("low_c", "high_c")},
                                      seed=WARM_CHECK["seed"]))
    run = emulate_period(weather, first, last, charges, spinup_days=7).bas
    warm = [d for d in working if charges[d] >= WARM_DAY_C]
    err, _ = _limit_errors(sub, run, warm)
    out["t_lim_rmse_vs_truth_warm_k"], out["t_lim_bias_vs_truth_warm_k"] = _rmse(err), float(err.mean())
    late = []
    for d in warm:
        day = select_days(run, str(d), str(d))
        on = operating_mask(day)
        late.append(day.index[on].hour >= 14)
    err_all, _ = _limit_errors(sub, run, warm)
    late = np.concatenate(late) if late else np.array([], bool)
    out["t_lim_rmse_vs_truth_warm_late_k"] = _rmse(err_all[late]) if late.size == err_all.size else float("nan")
    tes = sub.tes
    res, chain = [], []
    run_bas = bas_view(run)
    for td in tes.days(run_bas):
        v = td["valid"]
        res.append(td["t_out_c"][v] - tes.operating_outlet_c(td["t0_c"], td["t_avg_c"][v]))
        pr = day_profiles(sub, select_days(run_bas, str(td["date"]), str(td["date"])))
        if pr.n_steps == v.size:
            t_plan = td["t0_c"] + np.cumsum(pr.q_tes_kw) * pr.step_s / tes.capacity_kj_per_k_
            chain.append(td["t_out_c"][v] - tes.operating_outlet_c(td["t0_c"], t_plan[v]))
    out["outlet_rmse_closed_loop_k"] = _rmse(np.concatenate(res))
    out["outlet_chain_rmse_closed_loop_k"] = _rmse(np.concatenate(chain)) if chain else float("nan")
    out["warm_check"] = {"period": [first, last], "n_days": len(working), "n_warm_days": len(warm),
                         "charges_c": {str(d): charges[d] for d in working}}
    return out


def _real_tank_mixing():
    """The mixing form's peak CV(RMSE) on the real tank, leave one day out (None without the data)."""
    from .. import real_tank
    from .validation.tes import mixing_outlet_metrics

    if not real_tank.available():
        return None
    forms = mixing_outlet_metrics()["forms"]
    return float(forms["mixing_bottom_baseline"]["peak"]["cvrmse_pct"])

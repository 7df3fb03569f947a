"""Submodel validation: the paper's Tables 4-8 on the emulator's data, and each surrogate
against the emulator's hidden truths.

Every submodel is fitted on its calibration split of the emulated summer
(:data:`tescharge.surrogates.data.SPLITS`), seeing only the BAS view, and scored on
its test split; the truths (``true_`` columns) enter only the scoring.

Writes ``metrics.json`` (flat headline figures plus each submodel's full tables),
``metrics.md`` (the paper's table layout, per test week and average, next to the
paper's figures and the targets), figures (time series, scatter, Bland-Altman) and
the fitted models as JSON.
"""
from __future__ import annotations

import json
import logging
import time
from pathlib import Path

import pandas as pd

from ..formulation import Submodels
from ..planning.calibration import fit_building_scale, fit_submodels
from ..planning.datasets import emulated_season
from ..reporting import json_ready
from ..surrogates import coil as coil_mod
from ..surrogates import humidity as hum_mod
from ..surrogates import tes as tes_mod
from ..surrogates import zone_load as zone_mod
from ..surrogates.data import bas_view, split
from .plots import comparison_figure

log = logging.getLogger("tescharge.studies.submodel_validation")

PAPER = {
    "rh_cvrmse_pct": 7.22, "rh_r2": 0.78, "rh_r2_pooled": 0.78,
    "room_t_cvrmse_pct": 2.36, "load_cvrmse_pct": 39.35, "load_cum_cvrmse_pct": 17.13,
    "coil_sa_t_cvrmse_pct": 2.84, "coil_q_cvrmse_pct": 9.98,
    "tes_peak_cvrmse_pct": 2.78, "tes_end_cvrmse_pct": 17.84,
}
"""The paper's figures on its building (Tables 4-8, averages)."""

TARGETS = {
    "rh_cvrmse_pct": 7.2, "room_t_cvrmse_pct": 2.4, "load_cum_cvrmse_pct": 17.0,
    "coil_sa_t_cvrmse_pct": 2.8, "coil_q_cvrmse_pct": 10.0, "tes_peak_cvrmse_pct": 2.8,
    "t_lim_rmse_vs_truth_k": 0.5, "smooth_t_lim_max_err_k": 0.1,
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
    "t_lim_rmse_vs_truth_k": "T_lim against the emulator's truth, RMSE [K]",
    "smooth_t_lim_max_err_k": "smooth T_lim surrogate against the hybrid, max |error| [K]",
    "real_tank_peak_cvrmse_pct": "real tank outlet at peak, CV(RMSE) [%]",
}


def fit_all(frame: pd.DataFrame) -> tuple[dict, dict]:
    """Fit the four submodels on their calibration splits of the BAS view
    (:func:`tescharge.planning.calibration.fit_submodels`), plus the wet-only coil variant.

    Returns ``(models, fit_seconds)``.
    """
    models, seconds = fit_submodels(frame)
    # The wet-only variant shows what modelling the dry regime is worth.
    models["coil_wet_only"] = coil_mod.HybridCoilModel(regimes="wet").fit(split(bas_view(frame), "coil")[0])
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
        "t_lim_rmse_vs_truth_k": coil["headline"]["t_lim_rmse_vs_truth_k"],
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
    frame = emulated_season()
    models, fit_s = fit_all(frame)
    test = {name: split(frame, name)[1] for name in ("humidity", "zone_load", "coil", "tes")}
    v = {
        "humidity": hum_mod.validation_metrics(models["humidity"], test["humidity"]),
        "zone_load": zone_mod.validation_metrics(models["zone_load"], test["zone_load"]),
        "coil": coil_mod.validation_metrics(models["coil"], test["coil"], wet_only=models["coil_wet_only"],
                                            smooth=models["smooth_coil"]),
        "smooth_coil": coil_mod.smooth_fidelity(models["smooth_coil"], models["coil"]),
        "tes": tes_mod.validation_metrics(models["tes"], test["tes"]),
    }
    head = headline(v)
    figures = _figures(models, test, out / "figures", quick=quick)
    for name, m in models.items():
        m.save(out / "models" / f"{name}.json")
    # the building scale too, so that Submodels.load of this folder plans the tank's whole load
    _, building = fit_building_scale(Submodels(models["humidity"], models["zone_load"], models["smooth_coil"],
                                               models["tes"]), frame)
    (out / "models" / "building.json").write_text(json.dumps(building, indent=1))
    doc = {
        **{k: json_ready(val) for k, val in head.items()},
        "paper": PAPER,
        "targets": TARGETS,
        "meets_target": {k: (None if head.get(k) is None else bool(head[k] <= lim)) for k, lim in TARGETS.items()},
        "fit_s": fit_s,
        "wall_s": time.perf_counter() - t_wall,
        "figures": [str(p.relative_to(out)) for p in figures],
        "tables": json_ready(v),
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
        paper = PAPER.get(key)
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
    lines += ["## Table 7 - coil", ""] + coil_mod.markdown_table(v["coil"], v["smooth_coil"]) + [""]
    lines += ["## Table 8 - TES outlet", "", "| week | peak CV(RMSE) [%] | peak R² | end CV(RMSE) [%] | end R² |",
              "|---|---|---|---|---|"]
    for wk, m in v["tes"]["weeks"].items():
        lines.append(f"| {wk} | {m['peak']['cvrmse_pct']:.2f} | {m['peak']['r2']:.2f} | "
                     f"{m['end']['cvrmse_pct']:.2f} | {m['end']['r2']:.2f} |")
    a = v["tes"]["average"]
    lines += [f"| ave | {a['peak']['cvrmse_pct']:.2f} | {a['peak']['r2']:.2f} | {a['end']['cvrmse_pct']:.2f} | "
              f"{a['end']['r2']:.2f} |", "| paper | 2.78 | 0.91 | 17.84 | 0.79 |", ""]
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
    paths += coil_mod.validation_figures(models["coil"], test["coil"], folder)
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

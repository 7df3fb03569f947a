"""Validation of the TES submodel: the paper's Table 8 on the emulator's test split and on the real tank.

Scores a fitted :class:`~tescharge.surrogates.tes.TESModel`: each operating day is forecast
from its measured start temperature and its measured discharge (eq. 12, then eqs. 13-14) and
compared with the BAS outlet at the day's peak-load step and at its last operating step, per
ISO week, on average (the paper's Table 8 [1]_) and pooled, in ASHRAE Guideline 14 figures
[2]_ with a Bland–Altman summary (differences measured minus predicted [°C]):

* :func:`table8_block` — the figures of one comparison;
* :func:`validation_metrics` — Table 8 on a test frame, and the forecast against the
  emulator's hidden truths (outlet, average temperature), by regime (stratified/collapsed);
* :func:`error_by_t_avg` — where eq. 13 errs: the outlet residual binned by the average
  temperature [K];
* :func:`real_tank_metrics` — Table 8 on the real stratified tank of
  :mod:`tescharge.real_tank`, leave-one-day-out and in-sample.

The paper's figures and the target are
:data:`~tescharge.studies.validation.paper.PAPER_TABLE8` and
:data:`~tescharge.studies.validation.paper.TES_TARGET_PEAK_CVRMSE_PCT`.

References
----------
.. [1] Oh, Kim & Kim (2026), "Determining optimal thermal energy storage
   charging temperature for cooling using integrated building and coil
   modeling", arXiv 2601.10976, §3.5 (eqs. 12-14), §5.4 and Table 8.
.. [2] ASHRAE Guideline 14-2014, Measurement of Energy, Demand, and Water Savings.
"""
from __future__ import annotations

import time

import numpy as np
import pandas as pd

from ...errors import InputError
from ...metrics import guideline14
from ...surrogates.data import iso_weeks
from ...surrogates.tes import (
    REAL_TANK_VOLUME_M3,
    TESModel,
    energy_balance_closure,
    fit_real_tank,
    real_tank_days,
    require_columns_truth,
)
from .paper import PAPER_TABLE8, TES_TARGET_PEAK_CVRMSE_PCT

__all__ = [
    "table8_block",
    "error_by_t_avg",
    "validation_metrics",
    "real_tank_metrics",
]


def table8_block(measured, predicted) -> dict:
    """Table 8 figures of one comparison, with a Bland–Altman summary.

    Differences are measured minus predicted (the Guideline 14 sign: positive when
    the model under-predicts).

    Returns
    -------
    dict
        ``n``, ``mbe_c``, ``nmbe_pct``, ``cvrmse_pct``, ``r2``, ``rmse_c``, ``sd_c`` (SD of
        the differences), ``ba_mean_diff_c``, ``ba_loa_low_c``, ``ba_loa_high_c``
        (mean ± 1.96 SD). NaN figures when fewer than 3 pairs.
    """
    y = np.asarray(measured, float).ravel()
    f = np.asarray(predicted, float).ravel()
    ok = np.isfinite(y) & np.isfinite(f)
    y, f = y[ok], f[ok]
    out = {"n": int(y.size)}
    if y.size < 3:
        nan = float("nan")
        out.update(mbe_c=nan, nmbe_pct=nan, cvrmse_pct=nan, r2=nan, rmse_c=nan, sd_c=nan,
                   ba_mean_diff_c=nan, ba_loa_low_c=nan, ba_loa_high_c=nan)
        return out
    g = guideline14(y, f)
    diff = y - f
    sd = float(diff.std(ddof=1))
    out.update(mbe_c=float(diff.mean()), nmbe_pct=g["nmbe_pct"], cvrmse_pct=g["cvrmse_pct"], r2=g["r2"],
               rmse_c=g["rmse"], sd_c=sd, ba_mean_diff_c=float(diff.mean()),
               ba_loa_low_c=float(diff.mean() - 1.96 * sd), ba_loa_high_c=float(diff.mean() + 1.96 * sd))
    return out


def _blocks(rows: pd.DataFrame, kind: str = "pred", end_kind: str | None = None) -> dict:
    return {"peak": table8_block(rows["t_out_peak_c"], rows[f"t_out_peak_{kind}_c"]),
            "end": table8_block(rows["t_out_end_c"], rows[f"t_out_end_{end_kind or kind}_c"])}


def _average(blocks: list[dict]) -> dict:
    out = {}
    for part in ("peak", "end"):
        keys = [k for k in blocks[0][part] if k != "n"]
        out[part] = {k: float(np.nanmean([b[part][k] for b in blocks])) if any(
            np.isfinite(b[part][k]) for b in blocks) else float("nan") for k in keys}
        out[part]["n_weeks"] = int(sum(np.isfinite(b[part]["cvrmse_pct"]) for b in blocks))
    return out


def error_by_t_avg(days: list[dict], model: TESModel, edges=None) -> pd.DataFrame:
    """Where eq. 13 errs: the outlet residual (measured − forecast) over all operating steps,
    binned by the measured average temperature [K]; columns ``mean_c``, ``sd_c``, ``n``, and the
    share of steps on collapsed days."""
    edges = np.arange(5.0, 23.0, 1.0) if edges is None else np.asarray(edges, float)
    t, r, col = [], [], []
    for d in days:
        sim = model.simulate_day(d["t0_c"], d["q_kw"], d["dt_s"])
        v = d["valid"]
        t.append(d["t_avg_c"][v])
        r.append(d["t_out_c"][v] - sim["t_out_c"][v])
        col.append(np.full(v.sum(), d["collapsed"]))
    t, r, col = np.concatenate(t), np.concatenate(r), np.concatenate(col)
    b = pd.cut(t, edges)
    df = pd.DataFrame({"bin": b, "res": r, "col": col.astype(float)})
    g = df.groupby("bin", observed=True)
    return pd.DataFrame({"mean_c": g["res"].mean(), "sd_c": g["res"].std(), "n": g["res"].size(),
                         "collapsed_share": g["col"].mean()})


def validation_metrics(model: TESModel, test_frame: pd.DataFrame, *, real_tank: bool = True) -> dict:
    """The paper's Table 8 for the TES submodel on a test frame, per ISO week and on average.

    Each operating day is forecast from its measured start temperature and its
    measured discharge (eq. 12, then eqs. 13-14: :meth:`~tescharge.surrogates.tes.TESModel.simulate_day`), and
    compared with the BAS outlet ``t_tes_sup_c`` at the day's peak-load step and at
    its last operating step.

    Parameters
    ----------
    model : TESModel
        Fitted.
    test_frame : DataFrame
        BAS frame **with** the truths :data:`~tescharge.surrogates.tes.TRUTH_COLUMNS` (judging only).
    real_tank : bool
        Also fit and score the real stratified tank (:func:`real_tank_metrics`);
        ``real_tank_peak_cvrmse_pct`` is None when its data are absent.

    Returns
    -------
    dict
        ``paper`` (Table 8, :data:`~tescharge.studies.validation.paper.PAPER_TABLE8`),
        ``target_peak_cvrmse_pct``; ``weeks`` {label: {"n_days",
        "peak", "end"}} and ``average`` (mean over weeks) and ``all`` (pooled days),
        each block :func:`table8_block`; ``unfloored`` (the forecast with eqs. 13-14 alone,
        without ``floor_at_start``); ``static`` (eqs. 13-14 on the measured layer mean);
        ``by_regime`` (stratified / collapsed days); ``vs_truth``: the forecast
        against ``true_t_tes_out_c`` at the peak and end steps, the forecast average
        temperature against ``true_t_tes_avg_c`` over all operating steps, and the BAS
        outlet sensor against the truth (the noise floor); ``operating_steps`` (eq. 13
        over every operating step) and ``error_by_t_avg`` (records); ``closure``
        (:func:`~tescharge.surrogates.tes.energy_balance_closure` on the test days); ``n_days``, ``n_collapsed``;
        ``meets_target``; ``predict_day_s`` (mean time of one day's forecast [s]);
        ``real_tank`` and ``real_tank_peak_cvrmse_pct``.
    """
    model._check_fitted()
    require_columns_truth(test_frame)
    days = model.days(test_frame, truths=True)
    if not days:
        raise InputError("validation_metrics: no operating days in the test frame")
    t0 = time.perf_counter()
    rows = model.predict_days(days)
    predict_day_s = (time.perf_counter() - t0) / len(days)
    weeks = {}
    rows_ts = rows.copy()
    rows_ts.index = pd.DatetimeIndex([pd.Timestamp(d) for d in rows.index]).tz_localize(test_frame.index.tz)
    for label, wk in iso_weeks(rows_ts):
        weeks[label] = {"n_days": int(len(wk)), **_blocks(wk)}
    out = {
        "submodel": "tes",
        "paper": PAPER_TABLE8,
        "target_peak_cvrmse_pct": TES_TARGET_PEAK_CVRMSE_PCT,
        "fit_points": model.fit_points_used_,
        "n_days": int(len(rows)),
        "n_collapsed": int(rows["collapsed"].sum()),
        "weeks": weeks,
        "average": _average(list(weeks.values())),
        "all": _blocks(rows),
        "unfloored": _blocks(rows, "eq13", "eq14"),
        "static": _blocks(rows, "static"),
        "by_regime": {name: _blocks(rows[rows["collapsed"] == flag])
                      for name, flag in (("stratified", False), ("collapsed", True))},
    }
    sim_t, true_t, sim_out, true_out, meas_out = [], [], [], [], []
    for d in days:
        sim = model.simulate_day(d["t0_c"], d["q_kw"], d["dt_s"])
        sim_t.append(sim["t_avg_c"][:-1])
        true_t.append(d["true_t_avg_c"])
        v = d["valid"]
        sim_out.append(sim["t_out_c"][v])
        true_out.append(d["true_t_out_c"][v])
        meas_out.append(d["t_out_c"][v])
    out["vs_truth"] = {
        "peak": table8_block(rows["true_t_out_peak_c"], rows["t_out_peak_pred_c"]),
        "end": table8_block(rows["true_t_out_end_c"], rows["t_out_end_pred_c"]),
        "t_avg_operating": table8_block(np.concatenate(true_t), np.concatenate(sim_t)),
        "bas_outlet_sensor_peak": table8_block(rows["true_t_out_peak_c"], rows["t_out_peak_c"]),
    }
    out["operating_steps"] = {
        "measured": table8_block(np.concatenate(meas_out), np.concatenate(sim_out)),
        "truth": table8_block(np.concatenate(true_out), np.concatenate(sim_out)),
    }
    eb = error_by_t_avg(days, model)
    out["error_by_t_avg"] = [{"t_avg_bin_c": str(k), **{c: float(v) for c, v in r.items()}} for k, r in eb.iterrows()]
    out["closure"] = energy_balance_closure(days, model.capacity_kj_per_k_)
    out["meets_target"] = bool(out["all"]["peak"]["cvrmse_pct"] <= TES_TARGET_PEAK_CVRMSE_PCT)
    out["predict_day_s"] = float(predict_day_s)
    out["real_tank"] = None
    out["real_tank_peak_cvrmse_pct"] = None
    if real_tank:
        from ... import real_tank as rt

        if rt.available():
            rep = real_tank_metrics()
            out["real_tank"] = rep
            out["real_tank_peak_cvrmse_pct"] = rep["cv"]["peak"]["cvrmse_pct"]
    return out


def real_tank_metrics(df: pd.DataFrame | None = None, *, exclude_flow_gaps: bool = True, min_steps: int = 24,
                      **params) -> dict:
    """Table 8 on the real stratified tank: leave-one-day-out and in-sample.

    For each discharge day, eqs. 12-14 (effective volume included) are fitted on the
    other days and the day is forecast from its measured start temperature and
    measured discharge; the pooled forecasts give the ``cv`` figures. ``in_sample``
    is the fit on all days scored on the same days.

    Parameters
    ----------
    df : DataFrame, optional
        :func:`tescharge.real_tank.read_real_tank` output; default: read it.
    exclude_flow_gaps : bool
        Leave out days whose flow log has a gap (:func:`tescharge.real_tank.flow_gaps`).
    min_steps : int
        :func:`~tescharge.surrogates.tes.fit_real_tank`.
    **params
        :class:`~tescharge.surrogates.tes.TESModel` hyper-parameters.

    Returns
    -------
    dict
        ``n_days``, ``dates``, ``excluded_dates``, ``volume_stated_m3``, ``volume_inferred_m3``,
        ``closure`` (:func:`~tescharge.surrogates.tes.energy_balance_closure` at the inferred volume),
        ``closure_stated_volume``, ``cv`` and ``in_sample`` ({"peak", "end"} blocks of
        :func:`table8_block`), ``cv_static`` (eqs. 13-14 on the measured average
        temperature, without eq. 12), ``coef`` (eqs. 13 and 14 of the all-days fit),
        ``fit_s``.
    """
    from ... import real_tank as rt

    if df is None:
        df = rt.read_real_tank()
    excluded = []
    if exclude_flow_gaps:
        try:
            plant = rt.read_real_plant()
            gaps = rt.flow_gaps(df, plant)
            excluded = sorted(set(gaps.index[gaps.to_numpy()].date))
        except FileNotFoundError:
            excluded = []
    full = fit_real_tank(df, exclude_dates=excluded, min_steps=min_steps, **params)
    days = real_tank_days(df, full, excluded, min_steps)
    dates = [d["date"] for d in days]
    stated = TESModel(volume_m3=REAL_TANK_VOLUME_M3)
    closure_stated = energy_balance_closure(real_tank_days(df, stated, excluded, min_steps), stated.capacity_kj_per_k)
    cv_rows = []
    for d in dates:
        m = fit_real_tank(df, exclude_dates=list(excluded) + [d], min_steps=min_steps, **params)
        day = [x for x in real_tank_days(df, m, excluded, min_steps) if x["date"] == d]
        cv_rows.append(m.predict_days(day))
    cv = pd.concat(cv_rows)
    ins = full.predict_days(days)
    return {
        "n_days": len(dates), "dates": [str(d) for d in dates], "excluded_dates": [str(d) for d in excluded],
        "volume_stated_m3": REAL_TANK_VOLUME_M3, "volume_inferred_m3": full.fit_info_["volume_inferred_m3"],
        "closure": full.closure_, "closure_stated_volume": closure_stated, "fit_points": full.fit_points_used_,
        "cv": _blocks(cv), "in_sample": _blocks(ins), "cv_static": _blocks(cv, "static"),
        "coef": {"outlet": full.outlet_coef_.tolist(), "end": full.end_coef_.tolist(),
                 "t_avg_range_c": list(full.input_bounds_["t_avg_c"])},
        "fit_s": full.fit_info_["fit_s"],
    }

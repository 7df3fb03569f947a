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
  :mod:`tescharge.real_tank`, leave-one-day-out and in-sample;
* :func:`mixing_outlet_metrics` — eq. 13 and the mixing outlet forms on the same tank, leave one
  day out (:data:`MIXING_FORMS`).

The paper's figures and the target are
:data:`~tescharge.studies.validation.paper.PAPER_TABLE8` and
:data:`~tescharge.studies.validation.paper.TES_TARGET_PEAK_CVRMSE_PCT`.

The TES outlet forms on the real tank (:func:`mixing_outlet_metrics`)
---------------------------------------------------------------------
The tank starts each discharge partly charged: before the run its bottom layer
holds 4.3 C water on 11 of the 13 scored days while the layer mean ``T0`` is
5.0-8.9 C, and the outlet pipe reads the bottom water plus about 0.5 K (4.7 C)
until the thermocline arrives.  :func:`mixing_outlet_metrics` scores the forms leave one day
out on the days and peak steps of :func:`real_tank_metrics` (eq. 12 forecast from the measured
``T0`` and discharge; also "static", the output equation on the measured layer mean): eq. 13, the
mixing form with the layer mean as its charge, the mixing form with the bottom layer as its charge,
and the bottom baseline with the rise from ``T0``. The mixing form with the layer mean as its charge
does worst here because its pre-breakthrough outlet is ``T0 + c0`` and the outlet does not follow
``T0``; the two variants that give the outlet the cold water's temperature do best at the peak.
The figures are the function's output (and :mod:`tescharge.studies.submodel_validation`'s report).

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
from ...real_tank import flow_gaps, read_real_plant, read_real_tank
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
    "MIXING_FORMS",
    "outlet_bottom_baseline_c",
    "mixing_outlet_metrics",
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


MIXING_FORMS = ("eq13", "mixing", "mixing_t0_bottom", "mixing_bottom_baseline")
"""Outlet forms scored by :func:`mixing_outlet_metrics` (its docstring says what each is)."""


def outlet_bottom_baseline_c(t0_c, t_bot0_c, t_avg_c, coef, t0_ref_c: float | None = None):
    r"""The mixing form with the cold water, not the layer mean, as the outlet before breakthrough [C].

    .. math::

        T_{out} = T_{b,0} + c_0 + (T_{avg} - T_{b,0})\,\sigma\!\left(
            \frac{T_{avg} - T_0 - \mu_0 - \mu_1 (T_0 - T_{ref})}{w}\right)

    ``T0`` is the layer mean before the run and ``T_b0`` the bottom layer before the run (the
    coldest water, which leaves first). For a fully charged tank (``T_b0 = T0``) this is exactly
    :func:`tescharge.surrogates.tes.outlet_mixing_c`; for a partly charged one the outlet stays near
    the cold water until the thermocline arrives and then tends to the average, as before.

    Parameters
    ----------
    t0_c, t_bot0_c : float or array_like
        Layer mean and bottom layer at the step before the run [C].
    t_avg_c : array_like
        Layer mean now (measured, or the eq. 12 forecast) [C].
    coef : sequence of 4 floats
        ``(mu0 [K], mu1 [K/K], log_w [log K], c0 [K])``.
    t0_ref_c : float, optional
        ``T_ref`` [C]; default :data:`tescharge.surrogates.tes.MIXING_T0_REF_C`.
    """
    from ...surrogates.tes import MIXING_T0_REF_C

    ref = MIXING_T0_REF_C if t0_ref_c is None else float(t0_ref_c)
    mu0, mu1, log_w, c0 = (float(v) for v in coef)
    t0, tb, ta = (np.asarray(v, float) for v in (t0_c, t_bot0_c, t_avg_c))
    u = (ta - t0 - mu0 - mu1 * (t0 - ref)) * np.exp(-log_w)
    return tb + c0 + (ta - tb) / (1.0 + np.exp(-u))


def _fit_bottom_baseline(t0, tb, ta, y) -> np.ndarray:
    """Least squares of :func:`outlet_bottom_baseline_c` within ``MIXING_BOUNDS``, best of three starts."""
    from scipy.optimize import least_squares

    from ...surrogates.tes import MIXING_BOUNDS

    lo, hi = (np.asarray(b, float) for b in MIXING_BOUNDS)
    best = None
    for mu0 in (1.0, 2.5, 4.0):  # [K] of rise: before, at and after the typical breakthrough
        x0 = np.clip([mu0, -0.5, 0.0, 0.0], lo + 1e-9, hi - 1e-9)
        sol = least_squares(lambda p: outlet_bottom_baseline_c(t0, tb, ta, p) - y, x0, bounds=(lo, hi),
                            x_scale="jac")
        if best is None or sol.cost < best.cost:
            best = sol
    return np.asarray(best.x, float)


def _with_bottom(days: list[dict], tank: pd.DataFrame) -> list[dict]:
    """Add ``t_bot0_c``, the bottom layer at the step before each day's first discharge step [C]."""
    bot = tank["t_l16_c"].to_numpy(float)
    for d in days:
        i0 = int(tank.index.get_loc(d["index"][0]))
        d["t_bot0_c"] = float(bot[i0 - 1 if i0 > 0 else i0])
    return days


def _stack(days: list[dict]):
    """Per valid (non-flush, flowing) step of ``days``: T0, T_b0, layer mean, outlet [C]."""
    t0 = np.concatenate([np.full(int(d["valid"].sum()), d["t0_c"]) for d in days])
    tb = np.concatenate([np.full(int(d["valid"].sum()), d["t_bot0_c"]) for d in days])
    ta = np.concatenate([d["t_avg_c"][d["valid"]] for d in days])
    y = np.concatenate([d["t_out_c"][d["valid"]] for d in days])
    return t0, tb, ta, y


def mixing_outlet_metrics(df: pd.DataFrame | None = None, *, exclude_flow_gaps: bool = True,
                          min_steps: int = 24, held_out=None) -> dict:
    """Eq. 13 and the mixing outlet forms on the real tank, leave one day out.

    The days, the peak-load step and the flush steps are those of
    :func:`real_tank_metrics`: each calendar day's discharge
    (``mode == "discharge"``, days with at least ``min_steps`` such steps, the flow-gap day left
    out), ``T0`` = the layer mean of the step before the first discharge step, the peak = the
    largest one-hour centred mean of the discharge after the first hour
    (:func:`~tescharge.surrogates.tes.peak_step`), moved to the nearest valid step; the first
    :data:`~tescharge.surrogates.tes.REAL_TANK_FLUSH_STEPS` steps of each run (pipe sensors still
    reading stagnant water) are never fitted or scored.

    For each held-out day ``d`` the tank model is fitted on the other days only
    (:func:`~tescharge.surrogates.tes.fit_real_tank` with ``d`` excluded: eq. 12's effective
    volume, eq. 13 on the peak steps, the mixing form on every valid step), every other outlet
    form is fitted on the valid steps of those same days, and the held-out day is forecast from
    its measured ``T0`` (and ``T_b0``) and its measured discharge, eq. 12 giving the layer mean.
    The pooled forecasts give the figures (measured minus forecast, ASHRAE Guideline 14).

    The forms (:data:`MIXING_FORMS`):

    * ``"eq13"`` - the monotone cubic in the layer mean, as ``real_tank_metrics`` scores it (its
      ``cv`` peak block is reproduced);
    * ``"mixing"`` - :func:`~tescharge.surrogates.tes.outlet_mixing_c` as it is, with ``T0`` = the
      layer mean, fitted by :func:`~tescharge.surrogates.tes.fit_mixing_outlet`;
    * ``"mixing_t0_bottom"`` - the same function and fitter, with the bottom layer before the run,
      ``T_b0``, passed as the charge (the real tank starts partly charged: its coldest water, not its
      mean, is what leaves first);
    * ``"mixing_bottom_baseline"`` - :func:`outlet_bottom_baseline_c`: ``T_b0`` as the baseline,
      the rise and breakthrough shift still measured from the layer mean ``T0``.

    Parameters
    ----------
    df : DataFrame, optional
        :func:`~tescharge.real_tank.read_real_tank` output; default: read it.
    exclude_flow_gaps : bool
        Leave out days whose flow log has a gap (:func:`~tescharge.real_tank.flow_gaps`; needs the chiller file).
    min_steps : int
        Discharge days with fewer steps are left out [-].
    held_out : iterable of dates, optional
        Hold out (and score) only these days; default every day. Training always uses all the
        other days.

    Returns
    -------
    dict
        ``n_days``, ``dates`` (scored days), ``excluded_dates``; ``forms``: per form,
        ``peak`` and ``all_steps`` (the eq. 12 forecast; :func:`table8_block`:
        ``cvrmse_pct`` [%], ``nmbe_pct`` [%], ``rmse_c`` [K], ``mbe_c`` [K], ``r2`` [-], ``n``), and
        ``peak_static`` / ``all_steps_static`` (the form on the measured layer mean, the output
        equation alone); ``folds``: per held-out day ``held_out``, ``train_dates``, ``volume_m3``
        (eq. 12's effective volume) [m3] and ``coef`` per form.
    """
    from ...surrogates import tes

    if df is None:
        df = read_real_tank()
    excluded = []
    if exclude_flow_gaps:
        try:
            gaps = flow_gaps(df, read_real_plant())
            excluded = sorted(set(gaps.index[gaps.to_numpy()].date))
        except FileNotFoundError:
            excluded = []
    model0 = tes.TESModel(volume_m3=tes.REAL_TANK_VOLUME_M3)
    all_dates = [d["date"] for d in tes.real_tank_days(df, model0, excluded, min_steps)]
    targets = all_dates if held_out is None else [pd.Timestamp(x).date() for x in held_out]
    missing = [str(x) for x in targets if x not in all_dates]
    if missing:
        raise InputError(f"mixing_outlet_metrics: {missing} are not discharge days of the data")
    keys = ("peak_m", "all_m") + tuple(f"{k}_{f}" for f in MIXING_FORMS
                                       for k in ("peak_f", "peak_s", "all_f", "all_s"))
    acc = {k: [] for k in keys}
    folds = []
    for d_out in targets:
        model = tes.fit_real_tank(df, exclude_dates=list(excluded) + [d_out], min_steps=min_steps)
        train = _with_bottom(tes.real_tank_days(df, model, list(excluded) + [d_out], min_steps), df)
        train_dates = [d["date"] for d in train]
        if d_out in train_dates:  # the guarantee the figures rest on
            raise AssertionError(f"mixing_outlet_metrics: held-out {d_out} among the training days")
        day = [x for x in tes.real_tank_days(df, model, excluded, min_steps) if x["date"] == d_out]
        day = _with_bottom(day, df)[0]
        t0, tb, ta, y = _stack(train)
        coef = {"eq13": model.outlet_coef_,
                "mixing": tes.fit_mixing_outlet(t0, ta, y)[0],
                "mixing_t0_bottom": tes.fit_mixing_outlet(tb, ta, y)[0],
                "mixing_bottom_baseline": _fit_bottom_baseline(t0, tb, ta, y)}
        t_sim = tes.tank_trajectory_c(day["t0_c"], day["q_kw"], day["dt_s"], model.capacity_kj_per_k_)[:-1]
        sim = model.simulate_day(day["t0_c"], day["q_kw"], day["dt_s"])
        preds = {
            "eq13": (sim["t_out_c"], np.asarray(model.outlet_c(day["t_avg_c"]), float)),
            "mixing": tuple(tes.outlet_mixing_c(day["t0_c"], t, coef["mixing"]) for t in (t_sim, day["t_avg_c"])),
            "mixing_t0_bottom": tuple(tes.outlet_mixing_c(day["t_bot0_c"], t, coef["mixing_t0_bottom"])
                                      for t in (t_sim, day["t_avg_c"])),
            "mixing_bottom_baseline": tuple(outlet_bottom_baseline_c(day["t0_c"], day["t_bot0_c"], t,
                                                                     coef["mixing_bottom_baseline"])
                                            for t in (t_sim, day["t_avg_c"])),
        }
        k, v = day["peak"], day["valid"]
        acc["peak_m"].append([day["t_out_c"][k]])
        acc["all_m"].append(day["t_out_c"][v])
        for form, (fc, st) in preds.items():
            acc[f"peak_f_{form}"].append([fc[k]])
            acc[f"peak_s_{form}"].append([st[k]])
            acc[f"all_f_{form}"].append(np.asarray(fc)[v])
            acc[f"all_s_{form}"].append(np.asarray(st)[v])
        folds.append({"held_out": str(d_out), "train_dates": [str(x) for x in train_dates],
                      "volume_m3": float(model.volume_m3),
                      "coef": {f: np.asarray(c, float).tolist() for f, c in coef.items()}})
    cat = {k: np.concatenate(v) for k, v in acc.items()}
    forms = {f: {"peak": table8_block(cat["peak_m"], cat[f"peak_f_{f}"]),
                 "all_steps": table8_block(cat["all_m"], cat[f"all_f_{f}"]),
                 "peak_static": table8_block(cat["peak_m"], cat[f"peak_s_{f}"]),
                 "all_steps_static": table8_block(cat["all_m"], cat[f"all_s_{f}"])} for f in MIXING_FORMS}
    return {"n_days": len(targets), "dates": [str(x) for x in targets], "excluded_dates": [str(x) for x in excluded],
            "forms": forms, "folds": folds}

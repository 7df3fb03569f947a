r"""Validation of the zone load submodel: the paper's Tables 5 and 6, and the errors against the truths.

Scores a fitted :class:`~tescharge.surrogates.zone_load.ZoneLoadModel` (the 4R2C network
of the reference floor) on a test frame, in ASHRAE Guideline 14 figures (NMBE, CV(RMSE)
[%], R² [-]) per ISO week, on average (the paper's "Ave" [1]_) and pooled:

* :func:`validation_metrics` — the room (return-air) temperature (Table 5), the sensible
  load per step and its running daily sum (Table 6) against the BAS estimate
  :func:`~tescharge.surrogates.zone_load.measured_sensible_load_kw`, and the errors against
  the emulator's hidden truths (room air, floor and building demand, per step and in daily
  energy [kWh]);
* :func:`cumulative_daily_kwh` — the running daily sum of a load [kWh], the series Table 6's
  cumulative figures compare.

The paper's figures and the targets are
:data:`~tescharge.studies.validation.paper.PAPER_TABLES5_6` and
:data:`~tescharge.studies.validation.paper.ZONE_LOAD_TARGETS`.

References
----------
.. [1] Oh, Kim & Kim (2026), "Determining optimal thermal energy storage
   charging temperature for cooling using integrated building and coil
   modeling", arXiv:2601.10976, §3.3, Tables 5 and 6.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from ...metrics import guideline14
from ...surrogates.data import SHR, iso_weeks
from ...surrogates.zone_load import BUILDING_SCALE, ZoneLoadModel, building_load_kw, measured_sensible_load_kw
from .paper import PAPER_TABLES5_6, ZONE_LOAD_TARGETS

__all__ = [
    "cumulative_daily_kwh",
    "validation_metrics",
]


def cumulative_daily_kwh(q_kw, index: pd.DatetimeIndex, fan_on, step_s: float = 300.0) -> np.ndarray:
    """Running sum of the load within each calendar day, reset at midnight [kWh] (the series
    the paper's 'cumulative cooling load' compares)."""
    e = pd.Series(np.asarray(q_kw, float) * np.asarray(fan_on, float) * step_s / 3600.0, index=index)
    return e.groupby(np.asarray(index.normalize().asi8)).cumsum().to_numpy()


def _table(rows: dict) -> pd.DataFrame:
    df = pd.DataFrame(rows).T
    weeks = [k for k in df.index if k not in ("ave", "pooled")]
    return df.loc[weeks + ["ave", "pooled"]] if weeks else df


def _metric_rows(frame, pairs, min_n: int = 2):
    """Per iso week: guideline14 of each (name -> (measured, predicted)) on the rows of a mask."""
    out = {}
    for name, (meas, pred, mask) in pairs.items():
        rows = {}
        s_meas = pd.Series(meas, index=frame.index)
        s_pred = pd.Series(pred, index=frame.index)
        s_mask = pd.Series(mask, index=frame.index)
        for lab, wk in iso_weeks(frame):
            m = s_mask.loc[wk.index].to_numpy()
            if m.sum() < min_n:
                continue
            g = guideline14(s_meas.loc[wk.index].to_numpy()[m], s_pred.loc[wk.index].to_numpy()[m])
            g["days"] = int(len(set(wk.index[m].date)))
            rows[lab] = g
        ave = {k: float(np.mean([r[k] for r in rows.values()])) for k in ("nmbe_pct", "cvrmse_pct", "r2", "rmse")}
        ave["n"] = int(sum(r["n"] for r in rows.values()))
        ave["days"] = int(sum(r["days"] for r in rows.values()))
        rows["ave"] = ave
        g = guideline14(np.asarray(meas)[mask], np.asarray(pred)[mask])
        g["days"] = ave["days"]
        rows["pooled"] = g
        out[name] = _table(rows)
    return out


def validation_metrics(model: ZoneLoadModel, test_frame: pd.DataFrame, scale: float = BUILDING_SCALE) -> dict:
    """The paper's Tables 5 and 6 on a test frame, and the errors against the emulator's truths.

    Parameters
    ----------
    model : ZoneLoadModel
        Fitted on the training split.
    test_frame : DataFrame
        The test split with BAS columns; ``true_`` columns, where present, are read
        **for judging only** (never as inputs).
    scale : float
        Coil-capacity ratio for the building load [-].

    Returns
    -------
    dict
        ``table5`` room temperature vs ``t_ra_c`` on the operating steps, per iso week,
        ``ave`` (mean of the weeks, the paper's 'Ave') and ``pooled`` (all test steps);
        ``table6_instantaneous`` and ``table6_cumulative`` the sensible load vs the BAS
        estimate :func:`~tescharge.surrogates.zone_load.measured_sensible_load_kw` per
        operating step and as the running daily sum [kWh] (:func:`cumulative_daily_kwh`) on
        the operating steps; ``room_all_steps`` the room temperature over all steps (nights
        too); ``truth`` errors against ``true_t_room_c`` (the model is calibrated on the return
        air, which runs above the room air while the fan runs: the mean gap is reported),
        ``true_q_demand_kw`` (floor, total coil duty incl. latent and outdoor air: compared
        with ``q_req`` and ``q_req/SHR``, and the BAS estimate ``Q_meas/SHR`` for scale) and
        ``true_q_building_kw`` (compared with
        :func:`~tescharge.surrogates.zone_load.building_load_kw` with and without the SHR),
        per operating step and in daily energy; ``daily`` the daily energies [kWh];
        ``paper`` (:data:`~tescharge.studies.validation.paper.PAPER_TABLES5_6`) and
        ``targets`` (:data:`~tescharge.studies.validation.paper.ZONE_LOAD_TARGETS`) for
        reference. Tables are DataFrames with rows per week (``days`` counts the operating
        days in it; a partial week counts as one row).
    """
    model._check_fitted()
    pred = model.predict(test_frame)
    f = test_frame
    on = f["fan_on"].to_numpy(float) > 0.5
    allm = np.ones(len(f), bool)
    t_ra = f["t_ra_c"].to_numpy(float)
    q_meas = measured_sensible_load_kw(f["t_ra_c"], f["t_sa_c"], f["rh_ra_pct"], f["p_oa_pa"], f["fan_on"])
    t_hat = pred["t_room_c"].to_numpy()
    q_hat = pred["q_req_kw"].to_numpy()
    cum_meas = cumulative_daily_kwh(q_meas, f.index, on, model.step_s)
    cum_hat = cumulative_daily_kwh(q_hat, f.index, on, model.step_s)
    out = _metric_rows(f, {
        "table5": (t_ra, t_hat, on),
        "room_all_steps": (t_ra, t_hat, allm),
        "table6_instantaneous": (q_meas, q_hat, on),
        "table6_cumulative": (cum_meas, cum_hat, on),
    })
    h = model.step_s / 3600.0
    daily = pd.DataFrame({"q_meas_kwh": q_meas * on * h, "q_req_kwh": q_hat * on * h}, index=f.index)
    truth = {}
    if "true_t_room_c" in f.columns:
        truth["room_vs_true_t_room_operating"] = guideline14(f["true_t_room_c"].to_numpy()[on], t_hat[on])
        truth["t_ra_minus_true_room_operating_mean_k"] = float(np.mean(t_ra[on] - f["true_t_room_c"].to_numpy()[on]))
    if "true_q_demand_kw" in f.columns:
        dem = f["true_q_demand_kw"].to_numpy(float)
        daily["true_q_demand_kwh"] = dem * h
        truth["q_req_vs_true_demand_per_step"] = guideline14(dem[on], q_hat[on])
        truth["q_req_over_shr_vs_true_demand_per_step"] = guideline14(dem[on], q_hat[on] / SHR)
        truth["q_meas_over_shr_vs_true_demand_per_step"] = guideline14(dem[on], q_meas[on] / SHR)
    if "true_q_building_kw" in f.columns:
        qb = f["true_q_building_kw"].to_numpy(float)
        b_s = building_load_kw(q_hat, scale)
        b_t = building_load_kw(q_hat, scale, SHR)
        daily["true_q_building_kwh"] = qb * h
        daily["building_sensible_kwh"] = b_s * on * h
        daily["building_total_kwh"] = b_t * on * h
        truth["building_sensible_vs_true_building_per_step"] = guideline14(qb[on], b_s[on])
        truth["building_total_vs_true_building_per_step"] = guideline14(qb[on], b_t[on])
    d = daily.groupby(pd.Index(f.index.date, name="date")).sum()
    d = d.loc[d["q_meas_kwh"] > 0]
    truth["daily_q_req_vs_q_meas"] = guideline14(d["q_meas_kwh"], d["q_req_kwh"])
    if "true_q_demand_kwh" in d:
        truth["daily_q_req_over_shr_vs_true_demand"] = guideline14(d["true_q_demand_kwh"], d["q_req_kwh"] / SHR)
        truth["daily_q_req_vs_true_demand"] = guideline14(d["true_q_demand_kwh"], d["q_req_kwh"])
    if "true_q_building_kwh" in d:
        truth["daily_building_sensible_vs_true_building"] = guideline14(d["true_q_building_kwh"],
                                                                       d["building_sensible_kwh"])
        truth["daily_building_total_vs_true_building"] = guideline14(d["true_q_building_kwh"], d["building_total_kwh"])
        truth["daily_true_building_kwh_mean"] = float(d["true_q_building_kwh"].mean())
        truth["daily_building_total_kwh_mean"] = float(d["building_total_kwh"].mean())
        truth["daily_building_sensible_kwh_mean"] = float(d["building_sensible_kwh"].mean())
    out["truth"] = truth
    out["daily"] = d
    out["paper"] = PAPER_TABLES5_6
    out["targets"] = ZONE_LOAD_TARGETS
    return out

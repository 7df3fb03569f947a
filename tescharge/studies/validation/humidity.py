"""Validation of the indoor relative humidity submodel: the paper's Table 4 on a test frame.

Scores a fitted :class:`~tescharge.surrogates.humidity.IndoorHumidityModel` by its
recursive day forecast (Model A, Model B and the ensemble) against the BAS return-air
relative humidity of the fan-on steps, per ISO week, on average (the paper's "Ave",
Table 4 [1]_) and pooled, in ASHRAE Guideline 14 figures (NMBE, CV(RMSE) [%], R² [-]):

* :func:`validation_metrics` — the figures, and the humidity ratio against the emulator's
  ``true_w_room`` where present;
* :func:`metrics_table` — the same as a Table 4-style frame next to the paper's
  (:data:`~tescharge.studies.validation.paper.PAPER_TABLE4`).

References
----------
.. [1] Oh, Kim & Kim (2026), "Determining optimal thermal energy storage
   charging temperature for cooling using integrated building and coil
   modeling", arXiv:2601.10976, §3.2, Table 4.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from ...metrics import guideline14
from ...surrogates.data import iso_weeks
from ...surrogates.humidity import TARGET, IndoorHumidityModel
from .paper import PAPER_TABLE4

__all__ = [
    "validation_metrics",
    "metrics_table",
]


def validation_metrics(model: IndoorHumidityModel, test_frame: pd.DataFrame) -> dict:
    """Table 4 of the paper on a test frame: NMBE, CVRMSE, R² per test week and on average.

    Parameters
    ----------
    model : IndoorHumidityModel
        A fitted model.
    test_frame : DataFrame
        Test days (BAS columns; hidden truths may be present, for judging only).

    Returns
    -------
    dict
        ``weight``: the ensemble weight; ``weeks``: ISO-week labels
        (:func:`~tescharge.surrogates.data.iso_weeks`);
        ``models``: for ``"model_a"``, ``"model_b"`` (recursive) and ``"ensemble"``, a dict
        ``{week label: guideline14, "ave": mean of the weekly figures (the paper's "Ave"),
        "all": guideline14 of all test steps pooled}`` of the fan-on rows' ``rh_ra_pct``;
        ``w_room``: the ensemble's humidity ratio against ``true_w_room`` (pooled, if present);
        ``paper``: :data:`~tescharge.studies.validation.paper.PAPER_TABLE4`.
    """
    on = test_frame["fan_on"].to_numpy(float) > 0.5
    measured = test_frame[TARGET].to_numpy(float)
    runs = {"model_a": 1.0, "model_b": 0.0, "ensemble": float(model.weight_)}
    preds, fcs = {}, {}
    for name, w in runs.items():
        fc = model.forecast(test_frame, weight=w)
        fcs[name] = fc
        p = np.full(len(test_frame), np.nan)
        p[on] = fc["rh_ra_pct"].to_numpy()
        preds[name] = p
    labels = np.empty(len(test_frame), dtype=object)
    weeks = []
    pos = pd.Series(np.arange(len(test_frame)), index=test_frame.index)
    for lab, part in iso_weeks(test_frame):
        idx = pos.loc[part.index].to_numpy()
        if on[idx].sum() >= 2:
            labels[idx] = lab
            weeks.append(lab)
    models = {}
    for name, p in preds.items():
        res = {}
        for lab in weeks:
            sel = on & (labels == lab)
            res[lab] = guideline14(measured[sel], p[sel])
        res["ave"] = {k: float(np.mean([res[lab][k] for lab in weeks]))
                      for k in ("nmbe_pct", "cvrmse_pct", "r2", "rmse")}
        res["ave"]["n"] = int(sum(res[lab]["n"] for lab in weeks))
        res["all"] = guideline14(measured[on], p[on])
        models[name] = res
    out = {"weight": float(model.weight_), "weeks": weeks, "models": models, "paper": PAPER_TABLE4}
    if "true_w_room" in test_frame.columns:
        out["w_room"] = guideline14(test_frame["true_w_room"].to_numpy(float)[on],
                                    fcs["ensemble"]["w_room"].to_numpy())
    return out


def metrics_table(metrics: dict) -> pd.DataFrame:
    """:func:`validation_metrics` as a Table 4-style frame: rows (model, week), columns NMBE, CVRMSE, R²."""
    rows = []
    for name, res in metrics["models"].items():
        for lab in metrics["weeks"] + ["ave", "all"]:
            r = res[lab]
            rows.append({"model": name, "week": lab, "nmbe_pct": r["nmbe_pct"], "cvrmse_pct": r["cvrmse_pct"],
                         "r2": r["r2"], "n": r["n"]})
    for lab, r in metrics["paper"].items():
        rows.append({"model": "paper", "week": lab, "nmbe_pct": r["nmbe_pct"], "cvrmse_pct": r["cvrmse_pct"],
                     "r2": r["r2"], "n": np.nan})
    return pd.DataFrame(rows).set_index(["model", "week"])

"""Goodness-of-fit measures of ASHRAE Guideline 14 (2014): NMBE, CV(RMSE), R².

All take measured and predicted values of one quantity (NaN pairs dropped) and
return percentages where the Guideline does. ``p`` is the number of parameters
subtracted from the degrees of freedom; the Guideline's calibrated-simulation
use takes ``p = 1``, the default here.

References
----------
ASHRAE Guideline 14-2014, Measurement of Energy, Demand, and Water Savings,
§4.3 and Annex B.
"""
from __future__ import annotations

import numpy as np

from .errors import InputError


def _pairs(measured, predicted):
    y = np.asarray(measured, float).ravel()
    f = np.asarray(predicted, float).ravel()
    if y.shape != f.shape:
        raise InputError(f"measured ({y.size}) and predicted ({f.size}) differ in length")
    ok = np.isfinite(y) & np.isfinite(f)
    if ok.sum() < 2:
        raise InputError("fewer than two finite measured/predicted pairs")
    return y[ok], f[ok]


def nmbe_pct(measured, predicted, p: int = 1) -> float:
    """Normalised mean bias error [%]: sum(y - y_hat) / ((n - p) mean(y)) * 100.

    Positive when the model under-predicts (the Guideline's sign).
    """
    y, f = _pairs(measured, predicted)
    return float(100.0 * (y - f).sum() / ((y.size - p) * y.mean()))


def cvrmse_pct(measured, predicted, p: int = 1) -> float:
    """Coefficient of variation of the RMSE [%]: sqrt(sum((y - y_hat)^2) / (n - p)) / mean(y) * 100."""
    y, f = _pairs(measured, predicted)
    return float(100.0 * np.sqrt(((y - f) ** 2).sum() / (y.size - p)) / y.mean())


def r2(measured, predicted) -> float:
    """Coefficient of determination 1 - SS_res / SS_tot [-]."""
    y, f = _pairs(measured, predicted)
    ss_tot = ((y - y.mean()) ** 2).sum()
    return float(1.0 - ((y - f) ** 2).sum() / ss_tot) if ss_tot > 0 else float("nan")


def rmse(measured, predicted) -> float:
    """Root-mean-square error, in the unit of the data."""
    y, f = _pairs(measured, predicted)
    return float(np.sqrt(((y - f) ** 2).mean()))


def guideline14(measured, predicted, p: int = 1) -> dict:
    """``{"nmbe_pct", "cvrmse_pct", "r2", "rmse", "n"}`` of one comparison."""
    y, f = _pairs(measured, predicted)
    return {
        "nmbe_pct": nmbe_pct(y, f, p),
        "cvrmse_pct": cvrmse_pct(y, f, p),
        "r2": r2(y, f),
        "rmse": rmse(y, f),
        "n": int(y.size),
    }

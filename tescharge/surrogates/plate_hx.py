r"""The plate heat exchanger between the tank and the coils: its approach, from what the BAS records.

The coil's limit is a limit on the water **entering the coil** (``t_chws_c``, the secondary
loop's supply), but the tank delivers ``t_tes_sup_c`` to the primary side of a plate heat
exchanger; the secondary supply is warmer by the exchanger's approach. At a fixed
conductance and flows the approach grows with the duty it carries, so it is fitted as

.. math:: \Delta T_{app} = a + \kappa\,Q_{tes}

by least squares on every operating step with flow through the tank (``m_tes_kgs > 0``),
:math:`Q_{tes} = \dot m_{tes} c_p (T_{ret} - T_{sup})`. The day-ahead problem compares the tank
outlet with :math:`T_{lim} - \Delta T_{app}(Q_{tes})`. On the emulated building the approach is
a fraction of a kelvin over the duties the tank carries (the fit's ``coef_``).
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from ..errors import InputError
from .base import Surrogate
from .data import operating_mask, require_columns
from .tank_load import measured_tank_kw

FIT_COLUMNS = ("m_tes_kgs", "t_tes_sup_c", "t_tes_ret_c", "t_chws_c", "fan_on")
"""BAS columns :meth:`PlateHXModel.fit` reads."""


class PlateHXModel(Surrogate):
    """The exchanger's approach as a linear function of the duty it carries (module docstring).

    Attributes
    ----------
    coef_ : ndarray (2,)
        ``(a [K], kappa [K/kW])``.
    fit_info_ : dict
        Steps used, RMSE [K], mean approach [K].
    """

    _params = ()
    _fitted = ("coef_", "fit_info_")

    def fit(self, frame: pd.DataFrame) -> PlateHXModel:
        """Calibrate on a BAS frame.

        Raises
        ------
        ValueError
            Missing columns, or fewer than 50 operating steps with flow through the tank.
        """
        require_columns(frame, FIT_COLUMNS, "PlateHXModel.fit")
        use = operating_mask(frame) & (frame["m_tes_kgs"].to_numpy(float) > 0.0)
        q = measured_tank_kw(frame)[use]
        app = (frame["t_chws_c"].to_numpy(float) - frame["t_tes_sup_c"].to_numpy(float))[use]
        ok = np.isfinite(q) & np.isfinite(app)
        if ok.sum() < 50:
            raise InputError(f"PlateHXModel.fit: {int(ok.sum())} operating steps with flow through the tank "
                             "(need at least 50)")
        x = np.column_stack([np.ones(int(ok.sum())), q[ok]])
        coef, *_ = np.linalg.lstsq(x, app[ok], rcond=None)
        res = x @ coef - app[ok]
        self.coef_ = np.asarray(coef, float)
        self.fit_info_ = {"n_steps": int(ok.sum()), "rmse_k": float(np.sqrt(np.mean(res ** 2))),
                          "mean_approach_k": float(app[ok].mean())}
        return self

    def approach_k(self, q_tes_kw):
        """The approach [K] at the tank discharge ``q_tes_kw`` [kW] (numpy or CasADi)."""
        self._check_fitted()
        a, kappa = (float(v) for v in self.coef_)
        if isinstance(q_tes_kw, (list, tuple)):
            q_tes_kw = np.asarray(q_tes_kw, float)
        return a + kappa * q_tes_kw

    def predict(self, frame: pd.DataFrame) -> pd.Series:
        """The approach [K] at the BAS-measured tank discharge of every row of ``frame``."""
        return pd.Series(self.approach_k(measured_tank_kw(frame)), index=frame.index, name="approach_k")

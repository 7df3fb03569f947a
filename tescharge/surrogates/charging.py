r"""What the heat pump can do in one night: the coldest charge a plan can count on.

A plan's ``T0`` is the tank's average at the start of operation, reached by the heat pump in the
night before. It can only remove so much heat in its window: after a day that left the tank warm,
a cold plan may be out of reach; and a plan warmer than the tank already is is reached without
charging at all (the tank simply stays colder). The most the heat pump delivered in any one night
of the BAS record (``q_hp_kw`` summed over the night's steps) bounds what it can deliver:

.. math:: T_{0,min} = T_{start} - E_{night,max} / (M c_p)

with :math:`T_{start}` the tank average when the night's window opens (the previous day's end
state) and :math:`M c_p` the tank's heat capacity. A plan below :math:`T_{0,min}` is not
realisable: the tank will start warmer and the day is at risk, which the plan must say.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from ..errors import InputError
from .base import Surrogate
from .data import require_columns

FIT_COLUMNS = ("q_hp_kw",)
"""BAS columns :meth:`ChargingModel.fit` reads."""
NIGHT_START_HOUR = 12
"""A night's heat-pump energy is summed from this hour of one day to the same hour of the next [h]."""


class ChargingModel(Surrogate):
    """The heat pump's largest nightly delivery (module docstring).

    Attributes
    ----------
    night_kwh_max_ : float
        The most heat [kWh] the heat pump removed in one night of the record.
    capacity_kw_ : float
        Its largest 5-min output [kW] (for the record).
    fit_info_ : dict
        Nights seen, the median night [kWh].
    """

    _params = ()
    _fitted = ("night_kwh_max_", "capacity_kw_", "fit_info_")

    def fit(self, frame: pd.DataFrame) -> ChargingModel:
        """Calibrate on a BAS frame.

        Raises
        ------
        ValueError
            Missing ``q_hp_kw``, or fewer than three nights with charging.
        """
        require_columns(frame, FIT_COLUMNS, "ChargingModel.fit")
        step_h = float(pd.Timedelta(frame.index[1] - frame.index[0]).total_seconds()) / 3600.0
        q = frame["q_hp_kw"].to_numpy(float)
        night = (frame.index - pd.Timedelta(hours=NIGHT_START_HOUR)).date
        e = pd.Series(np.nan_to_num(q) * step_h).groupby(night).sum()
        e = e[e > 0]
        if len(e) < 3:
            raise InputError(f"ChargingModel.fit: {len(e)} night(s) with heat-pump output (need at least 3)")
        self.night_kwh_max_ = float(e.max())
        self.capacity_kw_ = float(np.nanmax(q))
        self.fit_info_ = {"n_nights": int(len(e)), "median_night_kwh": float(e.median())}
        return self

    def coldest_start_c(self, t_start_c, capacity_kj_per_k: float):
        """The coldest tank average the night can reach from ``t_start_c`` [°C] (arrays broadcast)."""
        self._check_fitted()
        return np.asarray(t_start_c, float) - self.night_kwh_max_ * 3600.0 / float(capacity_kj_per_k)

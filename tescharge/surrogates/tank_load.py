r"""The tank's load: what the whole building draws from the TES, from what the BAS records.

The zone-load model (:mod:`~tescharge.surrogates.zone_load`) forecasts the reference floor's
**room-side** sensible load, supply air × c_p × (return − supply). The tank carries more:
every floor's coil, and at each coil the outdoor air's sensible and latent heat and the fan's
heat on top of the room's. On the emulated building the tank's daily energy is far from a fixed
multiple of the room-side load — cool, dry days well below it, hot humid ones above — so a
fixed "number of floors" cannot serve. This submodel forecasts the tank discharge itself, as a
grey box on physically meaningful regressors the plan has a day ahead:

.. math::

    Q_{tes}(k) = a\,Q_{req}(k)
      + b\,\dot m_{a}\,c_{p,a}\,\bigl(T_{oa}(k) - T_{room}(k)\bigr)
      + c\,\dot m_{a}\,h_{fg}\,\max\bigl(W_{oa}(k) - W_s(T_{coil}),\,0\bigr) + d

* ``a`` [-]: reference-floor equivalents of room load the building has;
* ``b`` [-]: the building's outdoor-air flow in units of the reference AHU's supply flow
  :math:`\dot m_a` (:data:`~tescharge.surrogates.data.SUPPLY_AIR_KGS`) — the outdoor air's
  sensible load, negative on days cooler than the rooms (fixed minimum outdoor air, no economiser);
* ``c`` [-]: the same for its latent load: the outdoor air's moisture above saturation at the
  coil's leaving temperature :math:`T_{coil}` (the median BAS supply-air temperature while
  the fans run) is condensed at the coils;
* ``d`` [kW]: what does not scale — fan heat, pumps, the tank's standby gains; left unbounded, since it
  also carries the linear form's misfit (a bound at zero fits the test days better but plans worse in the
  closed loop, the yardstick that decides).

``a, b, c >= 0`` by bounded least squares (``scipy.optimize.lsq_linear``) on every operating
step of the training days on which the plant kept up; the target is the BAS tank energy
:math:`\dot m_{tes} c_p (T_{ret} - T_{sup})` while the tank discharges, and the regressors are
the **plan's** forecasts (the zone-load model's ``q_req_kw`` and ``t_room_c``, run as the plan
runs it, from each day's midnight) with the measured weather, so the fit sees the forecast errors
the plan will make. The form is linear in ``Q_req`` and ``T_room`` — the shaping mode's
decisions — and in the weather, so the NLP embeds it exactly.

Days the plant did not keep up with are left out of the fit: where the reference coil's valve
stood fully open (``valve_pct >= 99``) for more than ``max_saturated_min`` of the occupied time,
the coils delivered what they could, not what the building asked, so the tank's energy that day
is a lower bound of the load (censored data), and fitting on it biases the forecast low. On the
emulated calibration season the commissioning test's warm charges starve the coils on many days,
so this matters; the fit's daily CV(RMSE) and NMBE on the test days are in :meth:`TankLoadModel.scores`
and the submodel validation study's output.
"""
from __future__ import annotations

import time

import numpy as np
import pandas as pd

from .. import psychrometrics as psy
from ..errors import InputError
from .base import Surrogate
from .data import SUPPLY_AIR_KGS, operating_days, operating_mask, require_columns, select_days

FIT_COLUMNS = ("t_oa_c", "rh_oa_pct", "p_oa_pa", "t_sa_c", "fan_on", "m_tes_kgs", "t_tes_sup_c", "t_tes_ret_c")
"""BAS columns :meth:`TankLoadModel.fit` reads (besides the zone-load model's inputs; ``valve_pct`` where
present, to leave out the days the plant did not keep up with)."""
VALVE_OPEN_PCT = 99.0
"""A valve at or above this is fully open [%]."""



def oa_latent_kw(w_oa, t_coil_c: float, p_pa=psy.P_ATM_PA):
    """The latent regressor ``m_a h_fg max(W_oa - W_s(T_coil), 0)`` [kW] (numpy).

    Parameters
    ----------
    w_oa : array_like
        Outdoor humidity ratio [kg/kg].
    t_coil_c : float
        Coil leaving-air temperature [°C].
    p_pa : array_like
        Air pressure [Pa].
    """
    w_s = psy.saturation_humidity_ratio(float(t_coil_c), np.asarray(p_pa, float))
    return SUPPLY_AIR_KGS * psy.H_FG_0C_KJ_PER_KG * np.maximum(np.asarray(w_oa, float) - w_s, 0.0)


def tank_load_kw(coef, q_req_kw, t_oa_c, t_room_c, latent_kw):
    """The tank discharge [kW] from the regressors (numpy or CasADi; linear in every input).

    Parameters
    ----------
    coef : sequence of 4 floats
        ``(a [-], b [-], c [-], d [kW])``.
    q_req_kw : numeric or symbol
        Reference floor's room-side sensible load [kW].
    t_oa_c, t_room_c : numeric or symbol
        Outdoor and room temperature [°C].
    latent_kw : numeric or symbol
        :func:`oa_latent_kw` [kW].
    """
    a, b, c, d = (float(v) for v in coef)
    return (a * q_req_kw + (b * SUPPLY_AIR_KGS * psy.CP_DRY_AIR_KJ_PER_KGK) * (t_oa_c - t_room_c)
            + c * latent_kw + d)


def measured_tank_kw(frame: pd.DataFrame, cp_kj_kgk: float = psy.CP_WATER_KJ_PER_KGK) -> np.ndarray:
    """The BAS tank discharge ``m c_p (T_ret - T_sup)`` while the tank discharges, else 0 [kW]."""
    m = frame["m_tes_kgs"].to_numpy(float)
    dt = frame["t_tes_ret_c"].to_numpy(float) - frame["t_tes_sup_c"].to_numpy(float)
    return np.where(m > 0.0, m * cp_kj_kgk * dt, 0.0)


class TankLoadModel(Surrogate):
    """The tank's discharge as a grey box on the plan's forecasts (module docstring).

    Parameters
    ----------
    max_saturated_min : float, default 30
        Days whose reference coil valve was fully open for longer than this while occupied are left
        out of the fit [min]; ``inf`` keeps every day.

    Attributes
    ----------
    coef_ : ndarray (4,)
        ``(a, b, c, d)``.
    t_coil_c_ : float
        Coil leaving-air temperature of the latent regressor [°C].
    step_s_ : float
        The training frame's step [s].
    fit_info_ : dict
        Days and steps used, the per-step RMSE [kW], the daily energies' CV(RMSE) and NMBE [%]
        on the training days, the fit time [s].
    """

    _params = ("max_saturated_min",)
    _fitted = ("coef_", "t_coil_c_", "step_s_", "fit_info_")

    def __init__(self, max_saturated_min: float = 30.0):
        self.max_saturated_min = max_saturated_min

    def regressors(self, frame: pd.DataFrame, zone_load) -> pd.DataFrame:
        """Per operating step of every day of ``frame``: the target and the plan-side regressors.

        ``q_req_kw`` and ``t_room_c`` come from ``zone_load.predict`` on each calendar day (from its
        midnight, started at the day's first measured return air, as the plan runs it).
        """
        require_columns(frame, FIT_COLUMNS, "TankLoadModel")
        parts = []
        for d in operating_days(frame):
            day = select_days(frame, str(d), str(d))
            on = operating_mask(day)
            if not on.any():
                continue
            zone = zone_load.predict(day)
            op = day.loc[on]
            w_oa = psy.humidity_ratio(op["t_oa_c"].to_numpy(float), op["rh_oa_pct"].to_numpy(float),
                                      op["p_oa_pa"].to_numpy(float))
            parts.append(pd.DataFrame({
                "q_tank_kw": measured_tank_kw(op), "q_req_kw": zone["q_req_kw"].to_numpy(float)[on],
                "t_room_c": zone["t_room_c"].to_numpy(float)[on], "t_oa_c": op["t_oa_c"].to_numpy(float),
                "w_oa": w_oa, "p_pa": op["p_oa_pa"].to_numpy(float), "date": d}, index=op.index))
        if not parts:
            raise InputError("TankLoadModel: the frame has no operating step")
        return pd.concat(parts)

    def saturated_minutes(self, frame: pd.DataFrame) -> dict:
        """Per operating day, the occupied minutes with the reference coil's valve fully open [min] (empty without
        ``valve_pct``)."""
        if "valve_pct" not in frame.columns:
            return {}
        step_min = float(pd.Timedelta(frame.index[1] - frame.index[0]).total_seconds()) / 60.0
        out = {}
        for d in operating_days(frame):
            day = select_days(frame, str(d), str(d))
            out[d] = step_min * int(((day["valve_pct"].to_numpy(float) >= VALVE_OPEN_PCT) & operating_mask(day)).sum())
        return out

    def fit(self, frame: pd.DataFrame, zone_load=None) -> TankLoadModel:
        """Calibrate on a BAS frame (the training days) with a fitted zone-load model.

        Raises
        ------
        ValueError
            No zone-load model, missing columns, fewer than 5 operating days.
        """
        from scipy.optimize import lsq_linear

        if zone_load is None:
            raise InputError("TankLoadModel.fit: needs the fitted zone-load model (zone_load=...)")
        t_start = time.perf_counter()
        require_columns(frame, FIT_COLUMNS, "TankLoadModel.fit")
        fan = frame["fan_on"].to_numpy(float) > 0.5
        self.t_coil_c_ = float(np.median(frame["t_sa_c"].to_numpy(float)[fan]))
        reg = self.regressors(frame, zone_load)
        sat = self.saturated_minutes(frame)
        starved = sorted(d for d, m in sat.items() if m > float(self.max_saturated_min))
        reg = reg[~reg["date"].isin(starved)]
        n_days = reg["date"].nunique()
        if n_days < 5:
            raise InputError(f"TankLoadModel.fit: {n_days} operating day(s) the plant kept up with (need at least 5; "
                             f"{len(starved)} left out with the coil valve fully open for more than "
                             f"{self.max_saturated_min:g} min)")
        x = self._design(reg)
        sol = lsq_linear(x, reg["q_tank_kw"].to_numpy(float), bounds=([0, 0, 0, -np.inf], [np.inf] * 4))
        self.coef_ = np.asarray(sol.x, float)
        self.step_s_ = float(pd.Timedelta(reg.index[1] - reg.index[0]).total_seconds())
        self.fit_info_ = {}
        self.fit_info_ = {"n_days": int(n_days), "n_steps": int(len(reg)), **self.scores(reg),
                          "days_left_out": [str(d) for d in starved], "valve_known": bool(sat),
                          "fit_s": time.perf_counter() - t_start}
        return self

    def _design(self, reg: pd.DataFrame) -> np.ndarray:
        lat = oa_latent_kw(reg["w_oa"], self.t_coil_c_, reg["p_pa"])
        oa = SUPPLY_AIR_KGS * psy.CP_DRY_AIR_KJ_PER_KGK * (reg["t_oa_c"].to_numpy(float)
                                                         - reg["t_room_c"].to_numpy(float))
        return np.column_stack([reg["q_req_kw"].to_numpy(float), oa, lat, np.ones(len(reg))])

    def discharge_kw(self, q_req_kw, t_oa_c, t_room_c, latent_kw):
        """The tank discharge [kW] (:func:`tank_load_kw` with the fitted coefficients; numpy or CasADi, linear in
        every input): the form the day-ahead problem embeds."""
        self._check_fitted()
        return tank_load_kw(self.coef_, q_req_kw, t_oa_c, t_room_c, latent_kw)

    def latent_kw(self, w_oa, p_pa):
        """The outdoor air's latent regressor at the fitted coil leaving temperature (:func:`oa_latent_kw`) [kW]."""
        self._check_fitted()
        return oa_latent_kw(w_oa, self.t_coil_c_, p_pa)

    def predict_regressors(self, reg: pd.DataFrame) -> np.ndarray:
        """The tank discharge [kW] at :meth:`regressors` rows."""
        return self.discharge_kw(reg["q_req_kw"].to_numpy(float), reg["t_oa_c"].to_numpy(float),
                                 reg["t_room_c"].to_numpy(float), self.latent_kw(reg["w_oa"], reg["p_pa"]))

    def scores(self, reg: pd.DataFrame) -> dict:
        """Per-step RMSE [kW] and CV(RMSE) [%], daily-energy CV(RMSE) and NMBE [%] at :meth:`regressors` rows."""
        pred = self.predict_regressors(reg)
        meas = reg["q_tank_kw"].to_numpy(float)
        days = pd.DataFrame({"p": pred, "m": meas, "d": reg["date"].to_numpy()}).groupby("d").sum()
        e_m = days["m"].to_numpy(float)
        err = days["p"].to_numpy(float) - e_m
        rmse = float(np.sqrt(np.mean((pred - meas) ** 2)))
        return {"step_rmse_kw": rmse, "step_cvrmse_pct": 100.0 * rmse / float(np.mean(meas)),
                "daily_cvrmse_pct": 100.0 * float(np.sqrt(np.mean(err ** 2))) / float(np.mean(e_m)),
                "daily_nmbe_pct": 100.0 * float(err.sum()) / float(e_m.sum()), "n_days": int(len(days))}

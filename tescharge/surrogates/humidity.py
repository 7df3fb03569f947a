r"""Indoor relative humidity submodel: two XGBoost models and a recursive day forecast.

The coil model needs the state of the air entering the coil, so the day-ahead
problem needs tomorrow's room humidity. This module is the paper's §3.2 [1]_
(DESIGN.md §3 item 1): a gradient-boosted tree model [2]_ of the return-air relative
humidity during AHU operation, driven by weather and operating inputs that are
known a day ahead, with physics-informed features built with
:mod:`tescharge.psychrometrics`.

* **Model A** sees exogenous features only (:data:`FEATURES_A`).
* **Model B** sees the same features plus the relative humidity of the
  previous steps (``lags``, in steps of the frame, 5 min).
* The **forecast** runs each operating day step by step from the day's first
  fan-on step. The lagged humidity fed to Model B is the forecast's own output
  of the previous steps, never a measurement, and the output of a step is the
  weighted ensemble

  .. math:: \widehat{\mathrm{RH}}_k = w\,A(x_k)
            + (1 - w)\,B\bigl(x_k, \widehat{\mathrm{RH}}_{k-1},
            \widehat{\mathrm{RH}}_{k-2}, \widehat{\mathrm{RH}}_{k-3}\bigr),

  clipped to [0, 100] %. ``w = 1`` is Model A alone, ``w = 0`` is Model B alone
  run recursively on its own predictions.
* **Night equilibrium** (paper §3.2): before each day's operation the room is
  taken to be in moisture equilibrium with the outdoor air, so every lag
  before the first step holds

  .. math:: \mathrm{RH}_{\mathrm{eq}} = \min\bigl(100,\;
            \mathrm{RH}(T_{\mathrm{room},0},\, W_{oa,0})\bigr),

  the relative humidity the outdoor humidity ratio would have at the room
  temperature of the first operating step. Nothing is carried from one day to
  the next.

What the NLP should take
------------------------
The day-ahead NLP decides (or re-computes) the room temperature, and relative
humidity at a fixed humidity ratio falls by about 3.7 %RH per kelvin near
26 °C and 65 %. The quantity to hand to it is therefore the forecast
**humidity ratio** ``w_room`` [kg/kg] of :meth:`IndoorHumidityModel.forecast`,
the moisture content, and the NLP recomputes the relative humidity at its own
room temperature with ``psychrometrics.relative_humidity_pct(t_room, w_room, p)``,
which is symbolic in CasADi (:func:`casadi_relative_humidity_function` builds
it once as a ``casadi.Function``). W is not independent of the room
temperature the forecast was run with (the features see it): a warmer room gives
a somewhat higher forecast W, a cooler one a lower. Run the forecast with the room temperature profile the NLP is expected
to realise (the RC model's forecast) and let the NLP move around it.

Calibration
-----------
Fit on the BAS view of the ``"humidity"`` split (:data:`~tescharge.surrogates.data.SPLITS`),
fan-on rows only (the coil only sees the room air while the fan runs). Model B
is trained with teacher forcing: its lags are the *measured* humidity of the
previous steps (before the first fan-on step, the measured night values).
The last ``validation_days`` calendar days of the training frame (the last
week) are held out; A and B are fitted on the rest, each validation day is
forecast recursively (as above, from outdoor conditions), and ``w`` is the
weight in [0, 1] that minimises the mean squared error of those forecasts.
Then, with ``refit=True`` (the default), A and B are refitted on the whole
training frame and ``w`` is kept: six weeks of data instead of five, and the
weight is a property of the recursion (how much to trust the autoregressive
path), not of one week's trees. The paper's Table 4 on the test split is
:func:`tescharge.studies.validation.humidity.validation_metrics`.

Features
--------
All from the outdoor state, the room temperature used and the operating
schedule (:func:`humidity_features`). Beyond the paper's list, the minutes
since the start of the day's operation are a feature: the room air is pulled
down from its night state over the first hours after fan start. It matters
most to the recursion: without it the recursive forecast's CVRMSE [3]_ on held-out
weeks of the training split is clearly worse, Model B's and the ensemble's alike. The
setpoint and the airflow are constant in the emulated data (26 °C, constant
air volume), so :math:`\Delta T_{set}` carries only the room temperature and
the two interaction terms are rescaled outdoor humidities there; they are kept
because the paper uses them and a building with setpoint schedules would
inform them. The chilled-water temperature, which sets how much the coil
dehumidifies, is not an input: it is what the day-ahead problem decides, and
the paper's model does not use it either.

References
----------
.. [1] Oh, Kim & Kim (2026), "Determining optimal thermal energy storage
   charging temperature for cooling using integrated building and coil
   modeling", arXiv:2601.10976, §3.2, eqs. 1-4, Fig. 3, Table 4.
.. [2] Chen, T. and Guestrin, C. (2016), "XGBoost: a scalable tree boosting
   system", KDD '16, 785-794.
.. [3] ASHRAE Guideline 14-2014, Measurement of Energy, Demand, and Water Savings.
"""
from __future__ import annotations

from typing import ClassVar

import numpy as np
import pandas as pd

from .. import psychrometrics as psy
from ..errors import InputError
from .base import Surrogate, bounds_of
from .data import SUPPLY_AIR_M3H, TRUTH_PREFIX, require_columns
from .trees import TreeEnsemble

__all__ = [
    "SUPPLY_AIRFLOW_M3S",
    "INPUT_COLUMNS",
    "TARGET",
    "FEATURES_A",
    "humidity_features",
    "night_equilibrium_rh_pct",
    "casadi_relative_humidity_function",
    "IndoorHumidityModel",
]

SUPPLY_AIRFLOW_M3S = SUPPLY_AIR_M3H / 3600.0
"""Design supply airflow of the constant-volume AHU [m³/s] (paper Table 1: 32,820 m³/h)."""

INPUT_COLUMNS = ("t_oa_c", "rh_oa_pct", "p_oa_pa", "t_set_c", "fan_on", "t_ra_c")
"""BAS columns the model reads (``t_ra_c`` is the room temperature unless another
profile is given); also the column order of a numpy input to :meth:`IndoorHumidityModel.predict`."""

TARGET = "rh_ra_pct"
"""The predicted quantity: return-air relative humidity [%] (#H1)."""

FEATURES_A = (
    "t_oa_c",          # outdoor dry bulb [°C]
    "rh_oa_pct",       # outdoor relative humidity [%]
    "t_dp_oa_c",       # outdoor dew point, Magnus-Tetens (eq. 1) [°C]
    "ah_oa_gm3",       # outdoor absolute humidity (eq. 2) [g/m³]
    "vp_ratio",        # e_oa / e_s(T_room) (eqs. 3-4) [-]
    "dt_o_k",          # T_room - T_oa [K]
    "dt_set_k",        # T_set - T_room [K]
    "ah_flow_gs",      # AH_oa x airflow, the outdoor moisture carried by the supply volume [g/s]
    "tset_rh_oa",      # T_set x RH_oa [°C %]
    "min_since_start", # minutes since the first fan-on step of the day [min]
)
"""Features of Model A, in column order (:func:`humidity_features`)."""

_WEIGHT_GRID = np.linspace(0.0, 1.0, 21)


# --------------------------------------------------------------------------
# Pure functions
# --------------------------------------------------------------------------
def humidity_features(t_oa_c, rh_oa_pct, t_room_c, t_set_c, fan_on, min_since_start) -> dict:
    r"""Physics-informed features of the humidity models (Model A's inputs).

    Parameters
    ----------
    t_oa_c : array_like
        Outdoor air temperature [°C].
    rh_oa_pct : array_like
        Outdoor relative humidity [%], > 0.
    t_room_c : array_like
        Room (return-air) temperature [°C].
    t_set_c : array_like
        Zone setpoint [°C].
    fan_on : array_like
        Supply fan status [0/1].
    min_since_start : array_like
        Minutes since the first fan-on step of the day [min].

    Returns
    -------
    dict
        ``{name: ndarray}`` for every name in :data:`FEATURES_A` (broadcast shape).

    Notes
    -----
    With :math:`e_{oa} = \mathrm{RH}_{oa}/100 \cdot e_s(T_{oa})` (eqs. 3-4),

    .. math::
        T_{dp,oa} &= \text{eq. 1}, \qquad
        \mathrm{AH}_{oa} = \frac{216.7\, e_{oa}[\mathrm{hPa}]}{T_{oa} + 273.15}, \\
        \text{vp ratio} &= e_{oa} / e_s(T_{room}), \qquad
        \Delta T_o = T_{room} - T_{oa}, \qquad \Delta T_{set} = T_{set} - T_{room}, \\
        \text{AH flow} &= \mathrm{AH}_{oa}\, u_{fan}\, \dot V_{sup}, \qquad
        \text{T}_{set}\text{-RH} = T_{set}\, \mathrm{RH}_{oa},

    with :math:`\dot V_{sup}` = :data:`SUPPLY_AIRFLOW_M3S`. The vapour-pressure
    ratio times 100 is the relative humidity the outdoor air would have at the
    room temperature (the night-equilibrium value before capping).
    """
    t_oa = np.asarray(t_oa_c, float)
    rh_oa = np.asarray(rh_oa_pct, float)
    t_room = np.asarray(t_room_c, float)
    t_set = np.asarray(t_set_c, float)
    fan = np.asarray(fan_on, float)
    minutes = np.asarray(min_since_start, float)
    e_oa = psy.vapor_pressure_pa(t_oa, rh_oa)
    ah = psy.absolute_humidity_gm3(t_oa, rh_oa)
    out = {
        "t_oa_c": t_oa,
        "rh_oa_pct": rh_oa,
        "t_dp_oa_c": psy.dew_point_c(t_oa, rh_oa),
        "ah_oa_gm3": ah,
        "vp_ratio": e_oa / psy.saturation_vapor_pressure_pa(t_room),
        "dt_o_k": t_room - t_oa,
        "dt_set_k": t_set - t_room,
        "ah_flow_gs": ah * fan * SUPPLY_AIRFLOW_M3S,
        "tset_rh_oa": t_set * rh_oa,
        "min_since_start": minutes,
    }
    shape = np.broadcast_shapes(*(np.shape(v) for v in out.values()))
    return {k: np.broadcast_to(np.asarray(v, float), shape) for k, v in out.items()}


def night_equilibrium_rh_pct(t_oa_c, rh_oa_pct, t_room_c, p_pa=psy.P_ATM_PA):
    r"""Relative humidity of room air in moisture equilibrium with the outdoor air.

    Parameters
    ----------
    t_oa_c : array_like
        Outdoor air temperature [°C].
    rh_oa_pct : array_like
        Outdoor relative humidity [%].
    t_room_c : array_like
        Room temperature [°C].
    p_pa : array_like, default 101325
        Barometric pressure [Pa].

    Returns
    -------
    ndarray
        :math:`\min(100, \mathrm{RH}(T_{room}, W_{oa}))` [%].

    Notes
    -----
    .. math:: W_{oa} = 0.621945\,\frac{e_{oa}}{P - e_{oa}}, \qquad
              \mathrm{RH}_{eq} = \min\left(100,\;
              100\,\frac{P\,W_{oa}}{(0.621945 + W_{oa})\,e_s(T_{room})}\right)

    The paper's reset of each day's humidity to outdoor conditions (§3.2).
    """
    p = np.asarray(p_pa, float)
    w_oa = psy.humidity_ratio(np.asarray(t_oa_c, float), np.asarray(rh_oa_pct, float), p)
    return np.minimum(100.0, psy.relative_humidity_pct(np.asarray(t_room_c, float), w_oa, p))


_CA_RH_FUNCTION = None


def casadi_relative_humidity_function():
    r"""``casadi.Function`` ``rh_room(t_room_c, w_room, p_pa) -> rh_pct`` (built once).

    The relative humidity [%] of room air of humidity ratio ``w_room`` [kg/kg]
    at the room temperature ``t_room_c`` [°C] and pressure ``p_pa`` [Pa]: the
    way the NLP turns the forecast humidity ratio of
    :meth:`IndoorHumidityModel.forecast` into the relative humidity at the room
    temperature it decides. It is :func:`tescharge.psychrometrics.relative_humidity_pct`
    on SX symbols, smooth, not clipped.
    """
    global _CA_RH_FUNCTION
    if _CA_RH_FUNCTION is None:
        import casadi as ca

        t = ca.SX.sym("t_room_c")
        w = ca.SX.sym("w_room")
        p = ca.SX.sym("p_pa")
        _CA_RH_FUNCTION = ca.Function("rh_room", [t, w, p], [psy.relative_humidity_pct(t, w, p)],
                                      ["t_room_c", "w_room", "p_pa"], ["rh_pct"])
    return _CA_RH_FUNCTION


# --------------------------------------------------------------------------
# Operating periods
# --------------------------------------------------------------------------
def _periods(index, fan_on) -> list[np.ndarray]:
    """Row positions of each operating period, in order.

    With a DatetimeIndex: the fan-on rows of each calendar day (one period a
    day, the paper's operating day). Otherwise: each run of consecutive fan-on
    rows.
    """
    on = np.asarray(fan_on, float) > 0.5
    pos = np.flatnonzero(on)
    if pos.size == 0:
        return []
    if isinstance(index, pd.DatetimeIndex):
        day = index[pos].normalize()
        cuts = np.flatnonzero(day[1:] != day[:-1]) + 1
    else:
        cuts = np.flatnonzero(np.diff(pos) != 1) + 1
    return np.split(pos, cuts)


def _minutes_since_start(index, periods, n, step_s) -> np.ndarray:
    minutes = np.full(n, np.nan)
    for p in periods:
        if isinstance(index, pd.DatetimeIndex):
            minutes[p] = np.asarray((index[p] - index[p[0]]).total_seconds(), float) / 60.0
        else:
            minutes[p] = np.arange(p.size) * step_s / 60.0
    return minutes


def _step_seconds(index) -> float:
    d = np.asarray((index[1:] - index[:-1]).total_seconds(), float)
    return float(np.median(d)) if d.size else float("nan")


# --------------------------------------------------------------------------
# The submodel
# --------------------------------------------------------------------------
class IndoorHumidityModel(Surrogate):
    r"""Indoor RH submodel of the paper (§3.2): XGBoost Models A and B, weighted recursive forecast.

    Parameters
    ----------
    n_estimators : int, default 300
        Boosting rounds of each model (paper: 300).
    max_depth : int, default 5
        Tree depth (paper: 5).
    learning_rate : float, default 0.05
        Shrinkage (paper: 0.05).
    lags : tuple of int, default (1, 2, 3)
        Lags of the relative humidity fed to Model B [steps of the frame].
    seed : int, default 0
        XGBoost seed.
    validation_days : int, default 7
        Calendar days at the end of the training frame that pick the ensemble weight.
    refit : bool, default True
        Refit A and B on the whole training frame after the weight is chosen.
    n_jobs : int, default 1
        XGBoost training threads (prediction always uses one). One, not two: with ~3,600
        rows a second thread gains nothing, and on a loaded machine two OpenMP threads
        can stall each boosting round, many times slower than one.

    Attributes
    ----------
    weight_ : float
        Ensemble weight :math:`w` of Model A [-].
    booster_a_, booster_b_ : xgboost.Booster
        Models A and B.
    feature_names_a_, feature_names_b_ : list of str
        Their feature columns, in order.
    step_s_ : float
        Time step of the training frame [s]; the lags are counted in it.
    input_bounds_ : dict
        ``{column: (low, high)}`` of :data:`INPUT_COLUMNS` (and ``min_since_start``)
        over the fan-on training rows.
    validation_ : dict
        The weight search: validation days, weights tried, their recursive MSE [%²],
        and the MSE of A alone and of B alone.

    Notes
    -----
    The forecast of one step (see the module docstring):

    .. math:: \widehat{\mathrm{RH}}_k = \mathrm{clip}_{[0,100]}\Bigl(w\,A(x_k)
              + (1 - w)\,B\bigl(x_k, \widehat{\mathrm{RH}}_{k-l}, l \in \text{lags}\bigr)\Bigr),
              \qquad \widehat{\mathrm{RH}}_{k} = \mathrm{RH}_{eq} \text{ for } k < 0.

    References
    ----------
    .. [1] Oh, Kim & Kim (2026), arXiv:2601.10976, §3.2 and Table 4.
    """

    _params: ClassVar[tuple[str, ...]] = ("n_estimators", "max_depth", "learning_rate", "lags", "seed",
                                          "validation_days", "refit", "n_jobs")
    _fitted: ClassVar[tuple[str, ...]] = ("weight_", "feature_names_a_", "feature_names_b_", "step_s_",
                                          "input_bounds_", "validation_")
    _boosters: ClassVar[tuple[str, ...]] = ("booster_a_", "booster_b_")

    def __init__(self, n_estimators=300, max_depth=5, learning_rate=0.05, lags=(1, 2, 3), seed=0,
                 validation_days=7, refit=True, n_jobs=1):
        self.n_estimators = n_estimators
        self.max_depth = max_depth
        self.learning_rate = learning_rate
        self.lags = tuple(int(v) for v in lags)
        self.seed = seed
        self.validation_days = validation_days
        self.refit = refit
        self.n_jobs = n_jobs

    # ---------------------------------------------------------------- helpers
    def _xgb_params(self) -> dict:
        return {"objective": "reg:squarederror", "max_depth": int(self.max_depth),
                "eta": float(self.learning_rate), "tree_method": "hist", "nthread": int(self.n_jobs),
                "seed": int(self.seed)}

    def _train_booster(self, x, y, names):
        import xgboost as xgb

        ok = np.isfinite(y)
        dtrain = xgb.DMatrix(x[ok], label=y[ok], feature_names=list(names))
        return xgb.train(self._xgb_params(), dtrain, num_boost_round=int(self.n_estimators))

    def _feature_matrix(self, frame, t_room, minutes) -> np.ndarray:
        """Model A's features (:data:`FEATURES_A`) on every row of ``frame`` (NaN rows off operation)."""
        f = humidity_features(frame["t_oa_c"].to_numpy(float), frame["rh_oa_pct"].to_numpy(float), t_room,
                              frame["t_set_c"].to_numpy(float), frame["fan_on"].to_numpy(float), minutes)
        return np.column_stack([f[name] for name in FEATURES_A])

    def _training_arrays(self, frame):
        """Features of A, lags (measured, teacher forcing), target, on the fan-on rows."""
        index = frame.index
        periods = _periods(index, frame["fan_on"])
        rows = np.concatenate(periods) if periods else np.array([], int)
        minutes = _minutes_since_start(index, periods, len(frame), self.step_s_)
        xa = self._feature_matrix(frame, frame["t_ra_c"].to_numpy(float), minutes)[rows]
        rh = frame[TARGET].to_numpy(float)
        lagged = np.column_stack([np.concatenate([np.full(lag, np.nan), rh[:-lag]])[rows] for lag in self.lags])
        return xa, lagged, rh[rows], rows, periods

    # ---------------------------------------------------------------- fit
    def fit(self, frame: pd.DataFrame):
        """Fit Models A and B and choose the ensemble weight.

        Parameters
        ----------
        frame : DataFrame
            The BAS view of the training days (:func:`~tescharge.surrogates.data.bas_view`),
            DatetimeIndex at a fixed step, with :data:`INPUT_COLUMNS` and ``rh_ra_pct``.
            A frame holding hidden ``true_`` columns is refused.

        Returns
        -------
        self
        """
        what = f"{type(self).__name__}.fit"
        leaked = [c for c in frame.columns if str(c).startswith(TRUTH_PREFIX)]
        if leaked:
            raise InputError(f"{what}: frame holds hidden truth column(s) {leaked}: fit on bas_view(frame)")
        require_columns(frame, INPUT_COLUMNS + (TARGET,), what)
        if not isinstance(frame.index, pd.DatetimeIndex) or not frame.index.is_monotonic_increasing:
            raise InputError(f"{what}: frame needs an increasing DatetimeIndex (the lags and days are "
                             "counted in it)")
        if any(lag < 1 for lag in self.lags):
            raise InputError(f"{what}: lags must be >= 1 step, got {self.lags}")
        self.step_s_ = _step_seconds(frame.index)
        xa, lagged, y, rows, periods = self._training_arrays(frame)
        if len(periods) < 2:
            raise InputError(f"{what}: frame has {len(periods)} operating day(s); need at least 2")
        self.feature_names_a_ = list(FEATURES_A)
        self.feature_names_b_ = self.feature_names_a_ + [f"rh_lag{lag}" for lag in self.lags]
        xb = np.column_stack([xa, lagged])

        # hold out the last validation_days calendar days; pick w by recursive forecast error there
        last_day = frame.index[rows[-1]].normalize()
        first_val = last_day - pd.Timedelta(days=int(self.validation_days) - 1)
        val = frame.index[rows].normalize() >= first_val
        if val.all() or not val.any():
            raise InputError(f"{what}: the last {self.validation_days} days leave no training or no "
                             "validation day")
        self.booster_a_ = self._train_booster(xa[~val], y[~val], self.feature_names_a_)
        self.booster_b_ = self._train_booster(xb[~val], y[~val], self.feature_names_b_)
        vframe = frame.loc[frame.index.normalize() >= first_val]
        v_on = vframe["fan_on"].to_numpy(float) > 0.5
        y_val = vframe[TARGET].to_numpy(float)[v_on]

        def mse(w):
            f = self._recursive(vframe, vframe["t_ra_c"].to_numpy(float), w)[0]
            return float(np.nanmean((f[v_on] - y_val) ** 2))

        grid = [float(w) for w in _WEIGHT_GRID]
        errors = [mse(w) for w in grid]
        i = int(np.argmin(errors))
        from scipy.optimize import minimize_scalar

        lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]
        res = minimize_scalar(mse, bounds=(lo, hi), method="bounded", options={"xatol": 1e-3})
        w_best, e_best = (float(res.x), float(res.fun)) if res.fun < errors[i] else (grid[i], errors[i])
        self.weight_ = w_best
        val_days = pd.DatetimeIndex(vframe.index[v_on]).normalize().unique()
        self.validation_ = {"days": [str(d.date()) for d in val_days], "weights": grid, "mse_pct2": errors,
                            "weight": w_best, "mse_best_pct2": e_best, "mse_model_a_pct2": errors[-1],
                            "mse_model_b_pct2": errors[0], "refit": bool(self.refit)}
        if self.refit:
            self.booster_a_ = self._train_booster(xa, y, self.feature_names_a_)
            self.booster_b_ = self._train_booster(xb, y, self.feature_names_b_)
        op = frame.iloc[rows]
        self.input_bounds_ = bounds_of(op, INPUT_COLUMNS)
        minutes = xa[:, FEATURES_A.index("min_since_start")]
        self.input_bounds_["min_since_start"] = (float(np.nanmin(minutes)), float(np.nanmax(minutes)))
        return self

    # ---------------------------------------------------------------- forecast
    def _walker_b(self) -> TreeEnsemble:
        """Model B as numpy arrays (built once per fitted booster): the recursion predicts a
        few rows per step, where XGBoost's own per-call overhead would dominate."""
        cached = getattr(self, "_walker_cache", None)
        if cached is None or cached[0] is not self.booster_b_:
            cached = (self.booster_b_, TreeEnsemble(self.booster_b_))
            self._walker_cache = cached
        return cached[1]

    def _recursive(self, frame, t_room, weight):
        """Recursive forecast on every operating period of ``frame`` (full-length arrays, NaN off)."""
        n = len(frame)
        periods = _periods(frame.index, frame["fan_on"])
        rh = np.full(n, np.nan)
        rh_a = np.full(n, np.nan)
        if not periods:
            return rh, rh_a
        minutes = _minutes_since_start(frame.index, periods, n, self.step_s_)
        rows = np.concatenate(periods)
        # one step predicts a handful of rows: threads only add synchronisation (and stall
        # badly on a loaded machine), so predict on one thread
        for booster in (self.booster_a_, self.booster_b_):
            booster.set_param({"nthread": 1})
        xa_all = self._feature_matrix(frame, t_room, minutes)
        rh_a[rows] = np.asarray(self.booster_a_.inplace_predict(xa_all[rows]), float)
        if weight >= 1.0:
            rh[rows] = np.clip(rh_a[rows], 0.0, 100.0)
            return rh, rh_a
        starts = np.array([p[0] for p in periods])
        rh_eq = night_equilibrium_rh_pct(frame["t_oa_c"].to_numpy(float)[starts],
                                         frame["rh_oa_pct"].to_numpy(float)[starts], t_room[starts],
                                         frame["p_oa_pa"].to_numpy(float)[starts])
        lags = np.asarray(self.lags)
        m = int(lags.max())
        length = np.array([p.size for p in periods])
        hist = np.full((len(periods), m + int(length.max())), np.nan)
        hist[:, :m] = rh_eq[:, None]
        for k in range(int(length.max())):
            act = np.flatnonzero(length > k)
            r = np.array([periods[j][k] for j in act])
            xb = np.column_stack([xa_all[r], hist[act[:, None], m + k - lags[None, :]]])
            b = self._walker_b().predict(xb)
            y = np.clip(weight * rh_a[r] + (1.0 - weight) * b, 0.0, 100.0)
            hist[act, m + k] = y
            rh[r] = y
        return rh, rh_a

    def _room_temperature(self, frame, t_room_c, what) -> np.ndarray:
        if t_room_c is None:
            require_columns(frame, ("t_ra_c",), what)
            return frame["t_ra_c"].to_numpy(float)
        if isinstance(t_room_c, str):
            require_columns(frame, (t_room_c,), what)
            return frame[t_room_c].to_numpy(float)
        if isinstance(t_room_c, pd.Series):
            if str(t_room_c.name).startswith(TRUTH_PREFIX):
                raise InputError(f"{what}: hidden truth {t_room_c.name!r} cannot be a model input")
            if isinstance(t_room_c.index, pd.DatetimeIndex) and isinstance(frame.index, pd.DatetimeIndex):
                on = frame["fan_on"].to_numpy(float) > 0.5
                t = t_room_c.reindex(frame.index).to_numpy(float)
                if not np.isfinite(t[on]).all():
                    raise InputError(f"{what}: t_room_c does not cover every operating step of the frame")
                return t
            t_room_c = t_room_c.to_numpy(float)
        t = np.asarray(t_room_c, float).ravel()
        on = frame["fan_on"].to_numpy(float) > 0.5
        if t.size == len(frame):
            return t
        if t.size == int(on.sum()):
            full = np.full(len(frame), np.nan)
            full[on] = t
            return full
        raise InputError(f"{what}: t_room_c has {t.size} values; the frame has {len(frame)} rows "
                         f"and {int(on.sum())} operating steps")

    def _check_frame(self, frame, what, t_room_c):
        self._check_fitted()
        cols = [c for c in INPUT_COLUMNS if c != "t_ra_c"]
        require_columns(frame, cols, what)
        if isinstance(frame.index, pd.DatetimeIndex) and not frame.index.is_monotonic_increasing:
            raise InputError(f"{what}: the frame's time index is not increasing")
        if isinstance(frame.index, pd.DatetimeIndex) and len(frame) > 1:
            on = frame["fan_on"].to_numpy(float) > 0.5
            periods = _periods(frame.index, on)
            for p in periods:
                if p.size > 1:
                    step = _step_seconds(frame.index[p])
                    if abs(step - self.step_s_) > 1e-6:
                        raise InputError(f"{what}: operating steps of {step:g} s; the lags were fitted at "
                                         f"{self.step_s_:g} s")
        return self._room_temperature(frame, t_room_c, what)

    def forecast(self, day_frame: pd.DataFrame, t_room_c=None, *, weight=None) -> pd.DataFrame:
        """Recursive day-ahead forecast of the room humidity on each operating day of ``day_frame``.

        Parameters
        ----------
        day_frame : DataFrame
            Weather and schedule of one or more days: ``t_oa_c, rh_oa_pct, p_oa_pa, t_set_c,
            fan_on`` (and ``t_ra_c`` if ``t_room_c`` is None). Measured ``rh_ra_pct`` is never read.
        t_room_c : None, str, Series or array_like, optional
            Room temperature used [°C]. None: the BAS ``t_ra_c`` (the paper's validation setting).
            A column name of ``day_frame``; a Series on the frame's time index; or values for every
            row or for every operating step (e.g. the RC model's forecast). Hidden ``true_`` columns
            are refused.
        weight : float, optional
            Ensemble weight of Model A; default the fitted ``weight_``. 1 gives Model A alone,
            0 Model B alone (recursive on its own predictions).

        Returns
        -------
        DataFrame
            One row per operating (fan-on) step, on the frame's index: ``rh_ra_pct`` [%] the forecast,
            ``w_room`` [kg/kg] its humidity ratio at the room temperature used (the quantity to hand
            to the NLP, which recomputes RH at its own room temperature with
            ``psychrometrics.relative_humidity_pct``), ``t_room_c`` [°C] the room temperature used,
            ``rh_model_a_pct`` [%] Model A's output.
        """
        what = f"{type(self).__name__}.forecast"
        t_room = self._check_frame(day_frame, what, t_room_c)
        w = float(self.weight_ if weight is None else weight)
        if not 0.0 <= w <= 1.0:
            raise InputError(f"{what}: weight must lie in [0, 1], got {w}")
        rh, rh_a = self._recursive(day_frame, t_room, w)
        on = day_frame["fan_on"].to_numpy(float) > 0.5
        p = day_frame["p_oa_pa"].to_numpy(float)
        out = pd.DataFrame({
            "rh_ra_pct": rh[on],
            "w_room": psy.humidity_ratio(t_room[on], rh[on], p[on]),
            "t_room_c": t_room[on],
            "rh_model_a_pct": rh_a[on],
        }, index=day_frame.index[on])
        return out

    def predict(self, frame, t_room_c=None, *, weight=None) -> pd.DataFrame:
        """The recursive forecast over every operating day of ``frame``, on every row (NaN outside operation).

        Parameters
        ----------
        frame : DataFrame or ndarray
            As for :meth:`forecast`; a 2-D array has the columns :data:`INPUT_COLUMNS` in that
            order, rows at the fitted step, and each run of fan-on rows is one operating period.
        t_room_c, weight
            As for :meth:`forecast`.

        Returns
        -------
        DataFrame
            :meth:`forecast`'s columns (``rh_ra_pct`` [%], ``w_room`` [kg/kg], ``t_room_c`` [°C],
            ``rh_model_a_pct`` [%]) on the index of ``frame``.
        """
        if not isinstance(frame, pd.DataFrame):
            x = np.asarray(frame, float)
            if x.ndim != 2 or x.shape[1] != len(INPUT_COLUMNS):
                raise InputError(f"{type(self).__name__}.predict: a numpy input needs the "
                                 f"{len(INPUT_COLUMNS)} columns {list(INPUT_COLUMNS)}, got shape {x.shape}")
            frame = pd.DataFrame(x, columns=list(INPUT_COLUMNS))
        fc = self.forecast(frame, t_room_c, weight=weight)
        on = frame["fan_on"].to_numpy(float) > 0.5
        out = pd.DataFrame(np.nan, index=frame.index, columns=fc.columns)
        out.loc[on, :] = fc.to_numpy()
        return out

    def casadi_function(self):
        """What the day-ahead problem embeds of this model: ``rh_room(t_room_c, w_room, p_pa) -> rh_pct``
        (:func:`casadi_relative_humidity_function`), to which the NLP hands :meth:`forecast`'s ``w_room`` and
        its own room temperature."""
        self._check_fitted()
        return casadi_relative_humidity_function()

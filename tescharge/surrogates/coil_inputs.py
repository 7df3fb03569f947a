r"""What the coil limit is fed: the mixed-air entering state and the coil's own sensible duty.

The paper feeds its coil model the **return air** and the room-side sensible load over a
fixed sensible heat ratio (eq. 5, :math:`Q = \dot m c (T_{RA} - T_{SA}) / SHR`, SHR = 0.8;
:func:`tescharge.surrogates.coil.estimated_duty_kw`). On the emulated building two things
that eq. 5 leaves out account for much of the planned limit temperature's error against the truth
(:mod:`tescharge.studies.submodel_validation` scores both paths):

* the coil sees **mixed air**: return air and outdoor air through the AHU's outdoor-air
  fraction :math:`x` (about 20 % on the reference floor), warmer and more humid than the
  return air on summer days;
* the coil carries the outdoor-air load on top of the room's, and its sensible heat ratio
  is not fixed (about 0.70-0.885 at the limit).

This module keeps eq. 5 as the paper's path (``air="return"``) and adds the mixed-air
path (``air="mixed"``, the default of :class:`CoilLimitInputs`):

1. **Outdoor-air fraction** from BAS points, by least squares through the origin of
   :math:`T_{MA} - T_{RA} = x\,(T_{OA} - T_{RA})` on the fan-on rows with
   :math:`|T_{OA} - T_{RA}|` above a threshold (:func:`fit_outdoor_air_fraction`).
2. **Entering state** :math:`T_{MA} = x T_{OA} + (1-x) T_{RA}`,
   :math:`W_{MA} = x W_{OA} + (1-x) W_{RA}` (adiabatic mixing per kg of dry air; the
   temperature mix neglects the vapour's share of the specific heat, below 0.02 K).
3. **Duty in the coil's sensible metric** :math:`Q_{coil} = \dot m\,c_{MA}\,(T_{MA} -
   T_{SA})`, which from the room-side sensible load :math:`Q_{req} = \dot m\,c_{RA}\,
   (T_{RA} - T_{SA})` (what the zone model predicts) is

   .. math:: Q_{coil} = Q_{req}\,\frac{c_{MA}}{c_{RA}} + \dot m\,c_{MA}\,(T_{MA} - T_{RA}),
             \qquad c = 1.006 + 1.86\,W\ \text{[kJ/(kg K)]}.

   The coil's limit is fixed by the leaving temperature it must reach, and the BAS
   records no supply humidity, so a total duty cannot be measured; the sensible metric
   with the hybrid's residual learning the sensible share replaces the fixed SHR: the
   hybrid coil is calibrated with ``shr = 1`` on the mixed-air view of the BAS
   (:func:`mixed_air_frame`), its ε-NTU baseline on the mixed air's enthalpy, and its
   XGBoost residual learns :math:`Q_{sens}/Q_{max} - \varepsilon_{phys}`, i.e. the
   sensible heat ratio as a function of the air state and the water temperature. The
   fan heat is inside :math:`T_{SA}` on both sides (calibration and demand), so it cancels.

:func:`coil_limit_inputs` is the **pure function** the planner calls: per-step
``(q_req_kw, t_room_c, w_room, t_oa_c, w_oa, p_pa)`` and the fitted constants to the
smooth limit's three inputs ``(q_kw, t_in_c, rh_in_pct)``; it accepts numpy arrays and
CasADi SX/MX symbols (through :mod:`tescharge.psychrometrics`). :class:`CoilLimitInputs`
holds the fitted constants (``oa_fraction_``) and saves them as JSON;
:func:`fit_coil_limit` calibrates the three pieces (inputs, hybrid, smooth limit) in the
order the calibration needs.
"""
from __future__ import annotations

from typing import ClassVar

import numpy as np
import pandas as pd

from .. import psychrometrics as psy
from ..errors import InputError
from .base import Surrogate, bounds_of
from .data import SHR, SUPPLY_AIR_KGS, require_columns

__all__ = [
    "AIR_MODES",
    "OA_FIT_COLUMNS",
    "MIX_COLUMNS",
    "OA_MIN_DT_K",
    "fit_outdoor_air_fraction",
    "mixed_air_state",
    "mixed_air_frame",
    "coil_limit_inputs",
    "CoilLimitInputs",
    "fit_coil_limit",
]

AIR_MODES = ("mixed", "return")
"""``"mixed"``: mixed air and the coil's sensible duty; ``"return"``: the paper's eq. 5 path."""
OA_FIT_COLUMNS = ("fan_on", "t_ma_c", "t_ra_c", "t_oa_c")
"""BAS columns :func:`fit_outdoor_air_fraction` reads."""
MIX_COLUMNS = ("t_ra_c", "rh_ra_pct", "t_oa_c", "rh_oa_pct", "p_oa_pa")
"""BAS columns :func:`mixed_air_frame` reads (plus ``t_ma_c`` when measured mixed air is used)."""
OA_MIN_DT_K = 2.0
"""Smallest :math:`|T_{OA} - T_{RA}|` of a row in the outdoor-air fraction fit [K]: below it the
ratio is dominated by the sensors' noise (0.1 K each in the emulator)."""


def _ca_or_np(*xs):
    try:
        import casadi as ca
    except ImportError:  # pragma: no cover
        return False
    return any(isinstance(x, (ca.SX, ca.MX, ca.DM)) for x in xs)


# --------------------------------------------------------------------------
# outdoor-air fraction
# --------------------------------------------------------------------------
def fit_outdoor_air_fraction(frame: pd.DataFrame, min_dt_k: float = OA_MIN_DT_K) -> dict:
    r"""The AHU's outdoor-air fraction from BAS temperatures (least squares through the origin).

    Parameters
    ----------
    frame : DataFrame
        BAS view with :data:`OA_FIT_COLUMNS` (``t_ma_c``, ``t_ra_c``, ``t_oa_c`` [°C],
        ``fan_on`` [0/1]).
    min_dt_k : float, default :data:`OA_MIN_DT_K`
        Rows with :math:`|T_{OA} - T_{RA}|` below this are left out [K].

    Returns
    -------
    dict
        ``oa_fraction`` [-], its standard error ``stderr`` [-], the residual RMS ``rmse_k``
        [K] of :math:`T_{MA} - T_{RA}`, and the number of rows ``n``.

    Notes
    -----
    :math:`\hat x = \sum d_i y_i / \sum d_i^2` with :math:`d = T_{OA} - T_{RA}`,
    :math:`y = T_{MA} - T_{RA}`. Noise in :math:`T_{RA}` enters both sides (a slight
    attenuation toward zero of order :math:`\sigma^2 / \overline{d^2}`, about 0.2 % with
    0.1 K sensors and a few kelvin of spread).
    """
    require_columns(frame, OA_FIT_COLUMNS, "fit_outdoor_air_fraction")
    on = frame["fan_on"].to_numpy(float) > 0.5
    t_ma, t_ra, t_oa = (frame[c].to_numpy(float) for c in ("t_ma_c", "t_ra_c", "t_oa_c"))
    d, y = t_oa - t_ra, t_ma - t_ra
    with np.errstate(invalid="ignore"):
        sel = on & np.isfinite(d) & np.isfinite(y) & (np.abs(d) >= float(min_dt_k))
    n = int(sel.sum())
    if n < 10:
        raise InputError(f"fit_outdoor_air_fraction: only {n} fan-on rows with |T_OA - T_RA| >= {min_dt_k} K; "
                         "need at least 10")
    d, y = d[sel], y[sel]
    x = float(np.sum(d * y) / np.sum(d * d))
    res = y - x * d
    s2 = float(np.sum(res ** 2) / max(n - 1, 1))
    return {"oa_fraction": x, "stderr": float(np.sqrt(s2 / np.sum(d * d))), "rmse_k": float(np.sqrt(np.mean(res ** 2))),
            "n": n}


# --------------------------------------------------------------------------
# the pure functions
# --------------------------------------------------------------------------
def mixed_air_state(t_ra_c, w_ra, t_oa_c, w_oa, oa_fraction):
    r"""Mixed-air temperature and humidity ratio (numpy or CasADi).

    Parameters
    ----------
    t_ra_c : numeric or CasADi expression
        Return-air temperature [°C].
    w_ra : numeric or CasADi expression
        Return-air humidity ratio [kg/kg dry air].
    t_oa_c : numeric or CasADi expression
        Outdoor-air temperature [°C].
    w_oa : numeric or CasADi expression
        Outdoor-air humidity ratio [kg/kg dry air].
    oa_fraction : float
        Outdoor-air fraction of the supply air [-].

    Returns
    -------
    (t_ma_c, w_ma)
        [°C], [kg/kg dry air].
    """
    x = float(oa_fraction)
    return x * t_oa_c + (1.0 - x) * t_ra_c, x * w_oa + (1.0 - x) * w_ra


def coil_limit_inputs(q_req_kw, t_room_c, w_room, t_oa_c, w_oa, p_pa, *, oa_fraction: float,
                      m_air_kgs: float = SUPPLY_AIR_KGS, air: str = "mixed", shr=SHR):
    r"""The smooth coil limit's inputs from the plan's per-step quantities (pure; numpy or CasADi).

    Parameters
    ----------
    q_req_kw : numeric or CasADi expression
        Room-side sensible load of the reference floor [kW] (zone model, ``q_req_kw``;
        decision-dependent in the shaping mode).
    t_room_c : numeric or CasADi expression
        Room (return-air) temperature [°C] (zone model's ``t_room_c``).
    w_room : numeric or CasADi expression
        Room humidity ratio [kg/kg dry air].
    t_oa_c : numeric or CasADi expression
        Outdoor-air temperature (forecast) [°C].
    w_oa : numeric or CasADi expression
        Outdoor-air humidity ratio (forecast) [kg/kg dry air], e.g.
        ``psychrometrics.humidity_ratio(t_oa_c, rh_oa_pct, p_pa)``.
    p_pa : numeric or CasADi expression
        Air pressure [Pa].
    oa_fraction : float
        Fitted outdoor-air fraction [-] (:attr:`CoilLimitInputs.oa_fraction_`). Unused for
        ``air="return"``.
    m_air_kgs : float, default :data:`~tescharge.surrogates.data.SUPPLY_AIR_KGS`
        Supply air mass flow [kg/s] (the one the zone model's load was computed with).
    air : {"mixed", "return"}, default "mixed"
        ``"mixed"``: mixed-air entering state and the coil's sensible duty (module notes);
        ``"return"``: the paper's eq. 5 path, ``(q_req / shr, t_room, RH(t_room, w_room))``.
    shr : float or CasADi expression, default 0.8
        Sensible heat ratio of eq. 5 [-]; used by ``air="return"`` only.

    Returns
    -------
    (q_kw, t_in_c, rh_in_pct)
        Duty [kW] in the metric the smooth limit was fitted in, entering-air temperature
        [°C] and relative humidity [%] (not clipped), of the same kind and shape as the
        inputs; pass them (after :func:`~tescharge.formulation.profiles.equivalent_duty`
        on ``q_kw`` where the UA is scaled) to ``SmoothCoilLimit.casadi_function()`` or
        ``SmoothCoilLimit.limit_c``.

    Notes
    -----
    ``"mixed"``: :math:`T_{MA} = x T_{OA} + (1-x) T_{room}`, :math:`W_{MA} = x W_{OA} +
    (1-x) W_{room}`, :math:`Q = Q_{req} c_{MA}/c_{room} + \dot m c_{MA} (T_{MA} -
    T_{room})` with :math:`c = 1.006 + 1.86 W`.
    """
    if air == "return":
        return q_req_kw / shr, t_room_c, psy.relative_humidity_pct(t_room_c, w_room, p_pa)
    if air != "mixed":
        raise InputError(f"air must be one of {AIR_MODES}, not {air!r}")
    if not _ca_or_np(q_req_kw, t_room_c, w_room, t_oa_c, w_oa, p_pa):
        q_req_kw, t_room_c, w_room, t_oa_c, w_oa, p_pa = (np.asarray(v, float) for v in
                                                          (q_req_kw, t_room_c, w_room, t_oa_c, w_oa, p_pa))
    t_ma, w_ma = mixed_air_state(t_room_c, w_room, t_oa_c, w_oa, oa_fraction)
    c_ma = psy.CP_DRY_AIR_KJ_PER_KGK + psy.CP_VAPOR_KJ_PER_KGK * w_ma
    c_rm = psy.CP_DRY_AIR_KJ_PER_KGK + psy.CP_VAPOR_KJ_PER_KGK * w_room
    q = q_req_kw * (c_ma / c_rm) + float(m_air_kgs) * c_ma * (t_ma - t_room_c)
    return q, t_ma, psy.relative_humidity_pct(t_ma, w_ma, p_pa)


def mixed_air_frame(frame: pd.DataFrame, oa_fraction: float, *, measured_t_ma: bool = True) -> pd.DataFrame:
    """The BAS frame as the mixed-air coil sees it: ``t_ra_c``/``rh_ra_pct`` hold the entering (mixed) air.

    Parameters
    ----------
    frame : DataFrame
        BAS view with :data:`MIX_COLUMNS` (and ``t_ma_c`` if ``measured_t_ma``).
    oa_fraction : float
        Outdoor-air fraction [-].
    measured_t_ma : bool, default True
        Take the entering temperature from the BAS mixed-air sensor ``t_ma_c`` (what the coil
        sees); False: mix ``t_ra_c`` and ``t_oa_c`` with ``oa_fraction``. The humidity is mixed
        either way (the BAS has no mixed-air humidity).

    Returns
    -------
    DataFrame
        A copy in which ``t_ra_c`` [°C] and ``rh_ra_pct`` [%] are the mixed air's (RH
        clipped to 0-100) and the return air is kept as ``t_ra_return_c`` / ``rh_ra_return_pct``;
        :class:`~tescharge.surrogates.coil.HybridCoilModel` fitted on it with ``shr=1`` is the
        mixed-air coil (its ``q_req_kw`` envelope is then in the coil's sensible metric).
    """
    cols = MIX_COLUMNS + (("t_ma_c",) if measured_t_ma else ())
    require_columns(frame, cols, "mixed_air_frame")
    g = frame.copy()
    p = g["p_oa_pa"].to_numpy(float)
    t_ra, rh_ra = g["t_ra_c"].to_numpy(float), g["rh_ra_pct"].to_numpy(float)
    w_ra = psy.humidity_ratio(t_ra, rh_ra, p)
    w_oa = psy.humidity_ratio(g["t_oa_c"].to_numpy(float), g["rh_oa_pct"].to_numpy(float), p)
    t_ma, w_ma = mixed_air_state(t_ra, w_ra, g["t_oa_c"].to_numpy(float), w_oa, oa_fraction)
    if measured_t_ma:
        t_ma = g["t_ma_c"].to_numpy(float)
    g["t_ra_return_c"], g["rh_ra_return_pct"] = t_ra, rh_ra
    g["t_ra_c"] = t_ma
    g["rh_ra_pct"] = np.clip(psy.relative_humidity_pct(t_ma, w_ma, p), 0.0, 100.0)
    return g


# --------------------------------------------------------------------------
# the fitted constants
# --------------------------------------------------------------------------
class CoilLimitInputs(Surrogate):
    r"""The fitted constants of :func:`coil_limit_inputs` (outdoor-air fraction), with JSON save/load.

    Parameters
    ----------
    air : {"mixed", "return"}, default "mixed"
        Which path :meth:`__call__` takes (``"return"``: the paper's eq. 5).
    m_air_kgs : float, default :data:`~tescharge.surrogates.data.SUPPLY_AIR_KGS`
        Supply air mass flow [kg/s].
    min_dt_k : float, default :data:`OA_MIN_DT_K`
        Row threshold of the outdoor-air fraction fit [K].
    oa_fraction : float or None
        A known fraction [-] instead of the fit (e.g. a design value).

    Attributes
    ----------
    oa_fraction_ : float
        Outdoor-air fraction [-].
    oa_fit_ : dict
        The fit's ``stderr``, ``rmse_k``, ``n`` (:func:`fit_outdoor_air_fraction`), empty when
        ``oa_fraction`` was given.
    input_bounds_ : dict
        ``t_oa_c``, ``t_ra_c`` [°C] over the fan-on rows of the fit.
    """

    _params: ClassVar[tuple[str, ...]] = ("air", "m_air_kgs", "min_dt_k", "oa_fraction")
    _fitted: ClassVar[tuple[str, ...]] = ("oa_fraction_", "oa_fit_", "input_bounds_")

    def __init__(self, air="mixed", m_air_kgs=SUPPLY_AIR_KGS, min_dt_k=OA_MIN_DT_K, oa_fraction=None):
        self.air = air
        self.m_air_kgs = float(m_air_kgs)
        self.min_dt_k = float(min_dt_k)
        self.oa_fraction = None if oa_fraction is None else float(oa_fraction)

    def fit(self, frame: pd.DataFrame | None = None):
        """Fit the outdoor-air fraction on a BAS frame (:data:`OA_FIT_COLUMNS`); returns ``self``."""
        if self.air not in AIR_MODES:
            raise InputError(f"air must be one of {AIR_MODES}, not {self.air!r}")
        if self.oa_fraction is not None:
            self.oa_fraction_, self.oa_fit_ = float(self.oa_fraction), {}
            self.input_bounds_ = {}
            return self
        if frame is None:
            raise InputError("CoilLimitInputs.fit: give a BAS frame or a known oa_fraction")
        fit = fit_outdoor_air_fraction(frame, self.min_dt_k)
        self.oa_fraction_ = fit.pop("oa_fraction")
        self.oa_fit_ = fit
        on = frame["fan_on"].to_numpy(float) > 0.5
        self.input_bounds_ = bounds_of(frame.loc[on], ("t_oa_c", "t_ra_c"))
        return self

    def __call__(self, q_req_kw, t_room_c, w_room, t_oa_c, w_oa, p_pa, shr=SHR):
        """:func:`coil_limit_inputs` with the fitted constants (numpy or CasADi): ``(q_kw, t_in_c, rh_in_pct)``."""
        self._check_fitted()
        return coil_limit_inputs(q_req_kw, t_room_c, w_room, t_oa_c, w_oa, p_pa, oa_fraction=self.oa_fraction_,
                                 m_air_kgs=self.m_air_kgs, air=self.air, shr=shr)

    def training_frame(self, frame: pd.DataFrame, measured_t_ma: bool = True) -> pd.DataFrame:
        """The frame the hybrid coil of this path is fitted on: :func:`mixed_air_frame` (``"mixed"``)
        or ``frame`` itself (``"return"``)."""
        self._check_fitted()
        if self.air == "return":
            return frame
        return mixed_air_frame(frame, self.oa_fraction_, measured_t_ma=measured_t_ma)

    @property
    def hybrid_shr(self) -> float:
        """The ``shr`` the hybrid coil of this path is fitted with: 1 (sensible metric) or eq. 5's 0.8."""
        return 1.0 if self.air == "mixed" else float(SHR)


def fit_coil_limit(frame: pd.DataFrame, *, air: str = "mixed", coil_params: dict | None = None,
                   smooth_params: dict | None = None):
    """Calibrate the coil limit chain on a BAS frame: inputs, hybrid coil, smooth limit.

    Parameters
    ----------
    frame : DataFrame
        BAS view (no ``true_`` columns) of the calibration days, with the hybrid's
        ``FIT_COLUMNS`` and, for ``air="mixed"``, ``t_ma_c, t_oa_c, rh_oa_pct, p_oa_pa``.
    air : {"mixed", "return"}, default "mixed"
        ``"return"`` reproduces the paper's chain (HybridCoilModel(shr=0.8) on return air).
    coil_params, smooth_params : dict, optional
        Extra hyper-parameters of the :class:`~tescharge.surrogates.coil.HybridCoilModel` and
        :class:`~tescharge.surrogates.coil_limit.SmoothCoilLimit` (``shr`` is set by ``air``).

    Returns
    -------
    (CoilLimitInputs, HybridCoilModel, SmoothCoilLimit)
        Save them as ``coil_inputs.json``, ``coil.json``, ``smooth_coil.json``.
    """
    from .coil import HybridCoilModel
    from .coil_limit import SmoothCoilLimit

    inputs = CoilLimitInputs(air=air).fit(frame)
    params = dict(coil_params or {})
    params["shr"] = inputs.hybrid_shr
    hybrid = HybridCoilModel(**params).fit(inputs.training_frame(frame))
    smooth = SmoothCoilLimit(**(smooth_params or {})).fit(coil=hybrid)
    return inputs, hybrid, smooth

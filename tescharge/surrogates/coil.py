r"""Cooling-coil submodel: the physics helpers and the physics-informed ML capacity model.

The day-ahead problem needs, at every operating step, the **limit
temperature** of the AHU coil: the warmest chilled-water inlet at which the
coil, valve fully open, still removes the duty the zone asks for. This module
is the first layer of the paper's §3.4 [1]_ (DESIGN.md §3 item 3):

* the physics as pure numpy functions: the moist-air specific heat, the eq. 5
  duty :func:`estimated_duty_kw`, the regime specific heat
  :func:`regime_specific_heat_kj_per_kgk`, the ε-NTU relation
  (:func:`physical_effectiveness`, :func:`ua_from_effectiveness_kw_k`) and the
  rated-operation rows :func:`rated_mask`;
* :class:`HybridCoilModel` — the paper's physics-informed model, calibrated on
  BAS points only: an effectiveness-NTU baseline with one reference
  conductance ``UA_ref`` fitted on rated operation, corrected by an XGBoost
  residual on the effectiveness, extended with a **dry regime**; its capacity
  :meth:`~HybridCoilModel.capacity_kw` and the limit temperature
  :meth:`~HybridCoilModel.limit_temperature_c` (vectorised bracketing,
  :class:`LimitTemperature`);
* its constants: :data:`RATED_VALVE_PCT`, :data:`T_W_GRID_RANGE_C`,
  :data:`INPUT_COLUMNS`, :data:`FIT_COLUMNS`, :data:`FEATURES`.

The second layer, what the NLP sees, is
:class:`~tescharge.surrogates.coil_limit.SmoothCoilLimit`: the limit temperature
re-fitted over the operating envelope as a C² tensor-product cubic B-spline
(:mod:`tescharge.surrogates.bspline`) with a CasADi form. Trees are step
functions; the spline is not. The validation of both (the paper's Table 7, the
limit against the emulator's truth) is :mod:`tescharge.studies.validation.coil`.

Rated operation and the measured effectiveness (paper §3.4, Steps 1-2)
-----------------------------------------------------------------------
Rows with the fan on, the valve at or above 95 % and
:math:`T_{w,in} < T_{SA} < T_{RA}` are taken as rated operation (valve open,
design water flow; paper Step 1). With the constant supply flow
:math:`\dot m_{air}` = 32,820 m³/h × 1.2 kg/m³ / 3600 = 10.94 kg/s,

.. math::
    Q_{est} = \frac{\dot m_{air}\, c_{air}\,(T_{RA} - T_{SA})}{SHR}, \qquad
    SHR = 0.8 \quad\text{(eq. 5)}

    Q_{max} = \dot m_{air}\,(h_{a,in} - h_{s,w}) \quad\text{(eq. 6)}, \qquad
    \varepsilon_{mea} = Q_{est} / Q_{max} \quad\text{(eq. 7)},

with :math:`h_{a,in} = h(T_{RA}, W_{RA})` from the return-air temperature and
humidity and :math:`h_{s,w} = h_s(T_{w,in})` the saturated-air enthalpy at the
water inlet; :math:`c_{air} = 1.006 + 1.86\,W_{RA}` kJ/(kg K) is the
moist-air specific heat per kg of dry air. The entering air is the return air,
as in the paper (its building had no mixed-air humidity).

Baseline and residual (Steps 3-4)
---------------------------------
With the effective specific heat :math:`c_{p,m} = (h_{a,in} - h_{s,w}) /
(T_{a,in} - T_{w,in})` (:func:`tescharge.psychrometrics.effective_specific_heat_kj_per_kgk`),
:math:`Q_{max} = \dot m_{air} c_{p,m} (T_{a,in} - T_{w,in})` and

.. math::
    NTU = -\ln(1 - \varepsilon_{mea}), \qquad UA_{ref} = NTU\,\dot m_{air}\,c_{p,m} \quad\text{(eq. 8)}

    \varepsilon_{phys} = 1 - \exp\!\left(-\frac{UA_{ref}}{\dot m_{air}\,c_{p,m}}\right)
    \quad\text{(eqs. 9-10)}.

An XGBoost model [4]_ (depth 3, learning rate 0.1, 100 trees, squared error,
eq. 11) learns :math:`\varepsilon_{mea} - \varepsilon_{phys}` from
:math:`(T_{RA}, \mathrm{RH}, T_{w,in}, \varepsilon_{phys})`; the model's
effectiveness is :math:`\varepsilon = \mathrm{clip}(\varepsilon_{phys} + r, 0, 1)`
and its capacity :math:`Q_{cap} = \varepsilon\,Q_{max}`.

**One** ``UA_ref`` **by least squares.** ``UA_ref`` is the single value that
minimises :math:`\sum (Q_{est} - \varepsilon_{phys}(UA)\,Q_{max})^2` over the
rated rows (kW², ``scipy.optimize.least_squares``), not the median of the
per-row back-calculation of eq. 8. Reasons: the quantity the model is judged
on is the capacity, so its error is weighed in kW, where a row of large
:math:`Q_{max}` counts more than one near the dry limit where
:math:`\varepsilon_{mea}` is a ratio of small numbers; eq. 8 is undefined for
rows with :math:`\varepsilon_{mea} \ge 1` (possible when
:math:`Q_{max}` is small), which a median must drop and least squares keeps;
and the least-squares value is the one the ε-NTU baseline reproduces best
before the residual. The median of eq. 8 is kept as ``ua_median_kw_k_`` for
comparison.

Dry and wet regimes
-------------------
Near the limit the water is often warmer than the dew point of the entering
air. Then the coil surface stays dry and the enthalpy form mis-states the
capacity: :math:`c_{p,m}` falls below :math:`c_{air}` and reaches zero when
:math:`T_{w,in}` passes the wet bulb, so the wet-only capacity goes to zero
while a dry coil still cools. The model carries both regimes of the same
ε-NTU relation with the same ``UA_ref``:

* **wet** (paper): heat-capacity rate :math:`C = \dot m_{air} c_{p,m}` on the
  enthalpy potential, :math:`Q_{wet} = \dot m_{air}(h_{a,in} - h_{s,w})(1 - e^{-UA/C})`;
* **dry**: sensible ε-NTU on temperatures with :math:`C = \dot m_{air} c_{air}`,
  :math:`Q_{dry} = \dot m_{air} c_{air} (T_{a,in} - T_{w,in})(1 - e^{-UA/C})`.

Both are :math:`\Delta T\, f(C)` with :math:`f(C) = C (1 - e^{-UA/C})`
increasing in :math:`C` and the same :math:`\Delta T = T_{a,in} - T_{w,in}`,
so the larger capacity (Braun's all-dry/all-wet rule [2]_, [3]_, which the emulator's
coil also uses) is the one with the larger specific heat, and
:math:`c_{p,m} > c_{air}` exactly when :math:`W_{a,in} > W_s(T_{w,in})`,
i.e. when the water is colder than the entering dew point. The switch is
therefore taken on the specific heat, with a smooth maximum
(softplus, width :math:`\beta` = ``switch_width_kj_per_kgk``):

.. math::
    c_{eff} = c_{air} + \beta \ln\!\left(1 + e^{(c_{p,m} - c_{air})/\beta}\right),
    \qquad Q_{max} = \dot m_{air} c_{eff} (T_{a,in} - T_{w,in}),
    \qquad \varepsilon_{phys} = 1 - e^{-UA_{ref}/(\dot m_{air} c_{eff})}.

It equals :math:`\max(c_{p,m}, c_{air})` up to at most :math:`\beta\ln 2` at
the switch and :math:`\beta\,e^{-|c_{p,m} - c_{air}|/\beta}` away from it;
:math:`\beta` = 0.02 kJ/(kg K) corresponds to about 0.07 K of
:math:`T_{dp} - T_{w,in}` at the conditions of the data. Deep in the wet
regime the model is the paper's; deep in the dry regime its
:math:`Q_{max}` is the sensible maximum. ``regimes="wet"`` gives the
paper's wet-only form (``c_eff = c_p,m``) for comparison. The smooth switch
is what makes the limit temperature a smooth function of the air state for
:class:`~tescharge.surrogates.coil_limit.SmoothCoilLimit` away from the trees' steps.

Monotone capacity and the limit temperature
-------------------------------------------
The capacity must fall as the water inlet warms (valve open, colder water
never does less). The ε-NTU baseline does; the tree residual need not: its
target rises with :math:`T_{w,in}` in these data (eq. 5's fixed SHR
understates the latent duty of cold water), and a tree's steps along
:math:`T_{w,in}` or :math:`\varepsilon_{phys}` can lift the capacity by a few
kW over 0.1 K. XGBoost's monotone constraints (``monotone_constraints=
"(1,0,-1,-1)"`` guarantees both directions) force the residual against that
trend and raise the test supply-air CVRMSE [5]_ several-fold (``monotone_constraints``
keeps the option). Instead the capacity is **made monotone** by rearrangement: on a
fixed inlet grid (``grid_step_k``, default 0.1 K, over
:data:`T_W_GRID_RANGE_C`) the raw hybrid capacity is replaced by its running
maximum from the warm end,

.. math:: Q_{cap}(T) = \max_{T' \ge T} Q_{raw}(T'),

linearly interpolated between nodes, and the piece through the air
temperature is made to vanish exactly at :math:`T_{w,in} = T_{a,in}`. This
is the physical statement "an inlet colder than one that meets a load meets
it too"; it changes nothing where the raw capacity already falls (on the
envelope it lifts a small share of the nodes, by a few kW), and it makes the
limit temperature, *the warmest inlet with* :math:`Q_{cap} \ge Q_{req}`, the
plain inverse of a continuous non-increasing function:
:meth:`~HybridCoilModel.limit_temperature_c` brackets on the grid and
inverts the linear piece exactly (vectorised over samples). The limit falls
as the load rises by construction. It rises with the return-air temperature
over steps of a kelvin, but locally the trees' steps can reverse it (by a
sizeable fraction of a kelvin over a few hundredths): one more reason the NLP sees
:class:`~tescharge.surrogates.coil_limit.SmoothCoilLimit`.

What callers pass as the load
-----------------------------
``q_req_kw`` is the **total** coil duty in the model's own metric, the
duty of eq. 5. The zone model gives the sensible load; pass
``Q_sens / SHR`` (:data:`SHR_DEFAULT` = 0.8), exactly as eq. 5 turns the
sensible BAS duty into the total the model was calibrated on. That is the
paper's path. The mixed-air path (:mod:`tescharge.surrogates.coil_inputs`)
fits the same model with ``shr = 1`` on the mixed-air view of the BAS
(``t_ra_c``/``rh_ra_pct`` holding the entering mixed air), so its load is
the coil's sensible duty :math:`\dot m c (T_{MA} - T_{SA})` and its
(Q, T, RH) inputs come from
:func:`~tescharge.surrogates.coil_inputs.coil_limit_inputs`.

Known limits
------------
Two assumptions of the paper bound the accuracy against a coil's true
duty, whatever the residual: a fixed SHR (true ratios at rated points span
about 0.5-1.0: 1 for a dry coil, near 0.57 with 7 °C water) and the return
air standing for the air the coil sees (the mixed air, with outdoor air and
plenum heat). The residual learns the eq. 5 duty, which it reproduces well;
:func:`tescharge.studies.validation.coil.validation_metrics` also judges the
capacity and the limit against the emulator's hidden truths. The mixed-air path of
:mod:`tescharge.surrogates.coil_inputs` removes both: on the emulator its
planned-limit RMSE on conventional test days is about that of the exact emulator
coil at the same planned inputs, so what remains is the load and humidity forecast
(:mod:`tescharge.studies.submodel_validation` reports the planned limit's RMSE).

References
----------
.. [1] Oh, Kim & Kim (2026), "Determining optimal thermal energy storage
   charging temperature for cooling using integrated building and coil
   modeling", arXiv:2601.10976, §3.4, eqs. 5-11, Table 7.
.. [2] Braun, J. E., Klein, S. A. and Mitchell, J. W. (1989), "Effectiveness
   models for cooling towers and cooling coils", ASHRAE Trans. 95(2), 164-174.
.. [3] Braun, J. E. (1988), Methodologies for the design and control of
   central cooling plants, PhD thesis, University of Wisconsin-Madison, ch. 3.
.. [4] Chen, T. and Guestrin, C. (2016), "XGBoost: a scalable tree boosting
   system", KDD '16, 785-794.
.. [5] ASHRAE Guideline 14-2014, Measurement of Energy, Demand, and Water Savings.
"""
from __future__ import annotations

from typing import ClassVar, NamedTuple

import numpy as np
import pandas as pd

from .. import psychrometrics as psy
from ..errors import InputError
from .base import Surrogate, bounds_of
from .data import AIR_DENSITY_KG_M3, SHR, SUPPLY_AIR_KGS, SUPPLY_AIR_M3H, columnwise_prediction, require_columns

__all__ = [
    "SUPPLY_AIR_M3H",
    "AIR_DENSITY_KG_M3",
    "AIR_MASS_FLOW_KGS",
    "SHR_DEFAULT",
    "RATED_VALVE_PCT",
    "T_W_GRID_RANGE_C",
    "INPUT_COLUMNS",
    "FIT_COLUMNS",
    "FEATURES",
    "air_specific_heat_kj_per_kgk",
    "estimated_duty_kw",
    "regime_specific_heat_kj_per_kgk",
    "physical_effectiveness",
    "ua_from_effectiveness_kw_k",
    "rated_mask",
    "LimitTemperature",
    "HybridCoilModel",
]

AIR_MASS_FLOW_KGS = SUPPLY_AIR_KGS
"""Supply air mass flow with the fan on [kg/s] (10.94)."""
SHR_DEFAULT = SHR
"""Sensible heat ratio of eq. 5 [-] (paper §3.4 Step 2)."""
RATED_VALVE_PCT = 95.0
"""Valve position from which a row counts as rated operation [%] (paper §3.4 Step 1)."""
T_W_GRID_RANGE_C = (-20.0, 45.0)
"""Water-inlet range of the monotone capacity grid [°C]; ``capacity_kw`` and
``limit_temperature_c`` refuse inlets outside it."""

INPUT_COLUMNS = ("t_chws_c", "t_ra_c", "rh_ra_pct")
"""BAS columns of a capacity prediction: coil water inlet, return air, its humidity."""
FIT_COLUMNS = ("fan_on", "valve_pct", "t_chws_c", "t_sa_c", "t_ra_c", "rh_ra_pct")
"""BAS columns :meth:`HybridCoilModel.fit` reads."""
FEATURES = ("t_ra_c", "rh_ra_pct", "t_chws_c", "eps_phys")
"""Features of the XGBoost residual, in column order (paper Fig. 6)."""


# --------------------------------------------------------------------------
# Physics (pure functions, numpy)
# --------------------------------------------------------------------------
def air_specific_heat_kj_per_kgk(w):
    r"""Specific heat of moist air per kg of dry air.

    Parameters
    ----------
    w : numeric
        Humidity ratio [kg water / kg dry air].

    Returns
    -------
    c_air : numeric
        :math:`1.006 + 1.86\,W` [kJ/(kg dry air K)].
    """
    return psy.CP_DRY_AIR_KJ_PER_KGK + psy.CP_VAPOR_KJ_PER_KGK * np.asarray(w, float)


def estimated_duty_kw(t_ra_c, t_sa_c, rh_ra_pct, m_air_kgs=AIR_MASS_FLOW_KGS, shr=SHR_DEFAULT):
    r"""Total coil duty estimated from the air-side temperatures (paper eq. 5).

    Parameters
    ----------
    t_ra_c : numeric
        Return-air temperature [°C].
    t_sa_c : numeric
        Supply-air temperature [°C].
    rh_ra_pct : numeric
        Return-air relative humidity [%] (for the moist-air specific heat).
    m_air_kgs : float, default :data:`AIR_MASS_FLOW_KGS`
        Supply air mass flow [kg/s].
    shr : float, default 0.8
        Sensible heat ratio [-].

    Returns
    -------
    q_est : numeric
        Estimated total duty [kW].

    Notes
    -----
    .. math:: Q_{est} = \dot m_{air}\,c_{air}\,(T_{RA} - T_{SA}) / SHR
    """
    t_ra = np.asarray(t_ra_c, float)
    c_air = air_specific_heat_kj_per_kgk(psy.humidity_ratio(t_ra, np.asarray(rh_ra_pct, float)))
    return m_air_kgs * c_air * (t_ra - np.asarray(t_sa_c, float)) / shr


def _softplus(x):
    return np.maximum(x, 0.0) + np.log1p(np.exp(-np.abs(x)))


def regime_specific_heat_kj_per_kgk(t_air_c, rh_air_pct, t_water_c, regimes="both",
                                    switch_width_kj_per_kgk=0.02):
    r"""Specific heat of the coil's ε-NTU relation, dry and wet regimes blended.

    Parameters
    ----------
    t_air_c : numeric
        Entering air temperature [°C].
    rh_air_pct : numeric
        Entering air relative humidity [%].
    t_water_c : numeric
        Water inlet temperature [°C].
    regimes : {"both", "wet"}, default "both"
        ``"wet"``: the paper's effective specific heat :math:`c_{p,m}` alone.
    switch_width_kj_per_kgk : float, default 0.02
        Width :math:`\beta` of the smooth maximum [kJ/(kg K)]; 0 gives the hard maximum.

    Returns
    -------
    c_eff : numeric
        [kJ/(kg dry air K)].

    Notes
    -----
    .. math:: c_{eff} = c_{air} + \beta \ln\bigl(1 + e^{(c_{p,m} - c_{air})/\beta}\bigr)

    with :math:`c_{p,m} = (h(T_a, W_a) - h_s(T_w))/(T_a - T_w)` and
    :math:`c_{air} = 1.006 + 1.86\,W_a`.
    """
    t_a = np.asarray(t_air_c, float)
    w = psy.humidity_ratio(t_a, np.asarray(rh_air_pct, float))
    c_pm = psy.effective_specific_heat_kj_per_kgk(t_a, w, np.asarray(t_water_c, float))
    if regimes == "wet":
        return c_pm
    if regimes != "both":
        raise InputError(f"regimes must be 'both' or 'wet', not {regimes!r}")
    c_air = air_specific_heat_kj_per_kgk(w)
    beta = float(switch_width_kj_per_kgk)
    if beta <= 0.0:
        return np.maximum(c_pm, c_air)
    return c_air + beta * _softplus((c_pm - c_air) / beta)


_C_FLOOR_KJ_PER_KGK = 1e-6


def physical_effectiveness(ua_kw_k, c_eff_kj_per_kgk, m_air_kgs=AIR_MASS_FLOW_KGS):
    r"""ε-NTU effectiveness of the baseline (paper eqs. 9-10).

    Parameters
    ----------
    ua_kw_k : float
        Reference conductance :math:`UA_{ref}` [kW/K].
    c_eff_kj_per_kgk : numeric
        Specific heat of the regime (:func:`regime_specific_heat_kj_per_kgk`) [kJ/(kg K)].
    m_air_kgs : float
        Air mass flow [kg/s].

    Returns
    -------
    eps_phys : numeric
        :math:`1 - \exp(-UA/(\dot m\,c_{eff}))` [-], in [0, 1]. A specific heat at or
        below zero (wet-only form above the wet bulb) is floored at 1e-6 (ε = 1; the
        capacity is then zero through :math:`Q_{max} \le 0`).
    """
    c = np.maximum(np.asarray(c_eff_kj_per_kgk, float), _C_FLOOR_KJ_PER_KGK)
    return -np.expm1(-ua_kw_k / (m_air_kgs * c))


def ua_from_effectiveness_kw_k(eps, c_eff_kj_per_kgk, m_air_kgs=AIR_MASS_FLOW_KGS):
    r"""Conductance back-calculated from an effectiveness (paper eq. 8).

    Parameters
    ----------
    eps : numeric
        Effectiveness [-]; NaN where not in [0, 1).
    c_eff_kj_per_kgk : numeric
        Specific heat [kJ/(kg K)].
    m_air_kgs : float
        Air mass flow [kg/s].

    Returns
    -------
    ua : numeric
        :math:`-\ln(1 - \varepsilon)\,\dot m\,c_{eff}` [kW/K].
    """
    eps = np.asarray(eps, float)
    ok = (eps >= 0.0) & (eps < 1.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(ok, -np.log1p(-np.where(ok, eps, 0.0)) * m_air_kgs * c_eff_kj_per_kgk, np.nan)


def rated_mask(frame: pd.DataFrame, rated_valve_pct: float = RATED_VALVE_PCT) -> np.ndarray:
    r"""Rows of rated operation (paper §3.4 Step 1).

    Fan on, valve at or above ``rated_valve_pct`` and :math:`T_{w,in} < T_{SA} < T_{RA}`,
    all four temperatures/positions finite.
    """
    v = {c: frame[c].to_numpy(float) for c in FIT_COLUMNS}
    finite = np.all([np.isfinite(a) for a in v.values()], axis=0)
    with np.errstate(invalid="ignore"):
        return (finite & (v["fan_on"] > 0.5) & (v["valve_pct"] >= rated_valve_pct)
                & (v["t_chws_c"] < v["t_sa_c"]) & (v["t_sa_c"] < v["t_ra_c"]))


class LimitTemperature(NamedTuple):
    """Result of :meth:`HybridCoilModel.limit_temperature_c` (arrays of the broadcast shape)."""

    t_lim_c: np.ndarray
    """Warmest inlet in ``t_range`` whose capacity meets the load [°C]; the lower bound of
    the range where none does (``met`` False), the upper bound where all do (``above_range``)."""
    met: np.ndarray
    """Some inlet in ``t_range`` meets the load (False: even the coldest does not)."""
    above_range: np.ndarray
    """Even the warmest inlet of ``t_range`` meets the load: the true limit is at or above it."""
    shortfall_kw: np.ndarray
    """Load minus the capacity at the coldest inlet of the range where not met, else 0 [kW]."""


# --------------------------------------------------------------------------
# The hybrid model
# --------------------------------------------------------------------------
class HybridCoilModel(Surrogate):
    r"""Physics-informed ML coil capacity (paper §3.4) with dry and wet regimes.

    Parameters
    ----------
    shr : float, default 0.8
        Sensible heat ratio of eq. 5 [-].
    supply_air_m3h : float, default 32820
        Constant supply air volume [m³/h].
    air_density_kg_m3 : float, default 1.2
        Density turning it into mass flow [kg/m³].
    rated_valve_pct : float, default 95
        Rated-operation valve threshold [%].
    regimes : {"both", "wet"}, default "both"
        Dry and wet regimes blended, or the paper's wet-only form.
    switch_width_kj_per_kgk : float, default 0.02
        Width of the smooth maximum between the regimes [kJ/(kg K)].
    n_estimators, max_depth, learning_rate : int, int, float
        XGBoost residual: 100 trees, depth 3, learning rate 0.1 (the paper's).
    monotone_constraints : str or None, default None
        Passed to XGBoost (feature order :data:`FEATURES`), e.g. ``"(1,0,-1,-1)"``;
        None is the paper's unconstrained residual.
    grid_step_k : float, default 0.1
        Node spacing of the monotone capacity grid [K].
    n_jobs : int, default 1
        XGBoost threads for training and prediction. One: the residual is fitted on a
        few hundred rows, where a second thread gains nothing, and two OpenMP threads on
        a loaded two-core machine can be orders of magnitude slower, each round waiting
        at barriers for a descheduled thread.
    seed : int, default 0
        XGBoost seed.

    Attributes
    ----------
    ua_ref_kw_k_ : float
        Reference conductance, least squares on the rated capacities [kW/K].
    ua_median_kw_k_ : float
        Median of the per-row eq. 8 values (rows with ε_mea < 1), for comparison [kW/K].
    n_rated_ : int
        Rated rows used.
    input_bounds_ : dict
        Operating envelope ``{name: (lo, hi)}``: ``t_ra_c``, ``rh_ra_pct`` and
        ``q_req_kw`` (eq. 5 duty) over the fan-on rows, ``t_chws_c`` over the rated rows.
    rated_bounds_ : dict
        The same over the rated rows, plus ``eps_mea``.
    train_scores_ : dict
        Training RMSE of the capacity [kW] of the baseline alone and of the hybrid, and
        the fraction of rated rows with ε_mea ≥ 1.
    booster_ : xgboost.Booster
        The residual model.
    """

    _params: ClassVar[tuple[str, ...]] = (
        "shr", "supply_air_m3h", "air_density_kg_m3", "rated_valve_pct", "regimes",
        "switch_width_kj_per_kgk", "n_estimators", "max_depth", "learning_rate",
        "monotone_constraints", "grid_step_k", "n_jobs", "seed")
    _fitted: ClassVar[tuple[str, ...]] = ("ua_ref_kw_k_", "ua_median_kw_k_", "n_rated_", "input_bounds_",
                                          "rated_bounds_", "train_scores_")
    _boosters: ClassVar[tuple[str, ...]] = ("booster_",)

    def __init__(self, shr=SHR_DEFAULT, supply_air_m3h=SUPPLY_AIR_M3H, air_density_kg_m3=AIR_DENSITY_KG_M3,
                 rated_valve_pct=RATED_VALVE_PCT, regimes="both", switch_width_kj_per_kgk=0.02,
                 n_estimators=100, max_depth=3, learning_rate=0.1, monotone_constraints=None,
                 grid_step_k=0.1, n_jobs=1, seed=0):
        self.shr = shr
        self.supply_air_m3h = supply_air_m3h
        self.air_density_kg_m3 = air_density_kg_m3
        self.rated_valve_pct = rated_valve_pct
        self.regimes = regimes
        self.switch_width_kj_per_kgk = switch_width_kj_per_kgk
        self.n_estimators = n_estimators
        self.max_depth = max_depth
        self.learning_rate = learning_rate
        self.monotone_constraints = monotone_constraints
        self.grid_step_k = grid_step_k
        self.n_jobs = n_jobs
        self.seed = seed

    # ---------------------------------------------------------------- physics
    @property
    def m_air_kgs(self) -> float:
        """Supply air mass flow [kg/s]."""
        return float(self.supply_air_m3h) * float(self.air_density_kg_m3) / 3600.0

    def _c_eff(self, t_w, t_a, rh):
        return regime_specific_heat_kj_per_kgk(t_a, rh, t_w, self.regimes, self.switch_width_kj_per_kgk)

    def _baseline(self, t_w, t_a, rh, ua):
        """(eps_phys, q_max_kw) of the ε-NTU baseline."""
        c = self._c_eff(t_w, t_a, rh)
        return physical_effectiveness(ua, c, self.m_air_kgs), self.m_air_kgs * c * (t_a - t_w)

    def _tree_residual(self, t_a, rh, t_w, eps_phys):
        """The XGBoost residual at 1-D feature arrays [-]."""
        if getattr(self, "_nthread", None) != int(self.n_jobs):  # also after load()
            self.booster_.set_param({"nthread": int(self.n_jobs)})
            self._nthread = int(self.n_jobs)
        return self.booster_.inplace_predict(np.column_stack([t_a, rh, t_w, eps_phys]))

    def _raw_capacity(self, t_w, t_a, rh, residual=None):
        """Hybrid capacity without the monotone rearrangement (1-D arrays) [kW]."""
        eps_phys, q_max = self._baseline(t_w, t_a, rh, self.ua_ref_kw_k_)
        if residual is None:
            r = self._tree_residual(t_a, rh, t_w, eps_phys)
        else:
            r = residual(t_a, rh, t_w, eps_phys)
        eps = np.clip(eps_phys + r, 0.0, 1.0)
        return np.maximum(eps * q_max, 0.0), eps

    # ---------------------------------------------------------------- fit
    def _xgb_params(self) -> dict:
        p = {"objective": "reg:squarederror", "max_depth": int(self.max_depth), "eta": float(self.learning_rate),
             "tree_method": "hist", "nthread": int(self.n_jobs), "seed": int(self.seed)}
        if self.monotone_constraints is not None:
            p["monotone_constraints"] = str(self.monotone_constraints)
        return p

    def fit(self, frame: pd.DataFrame):
        """Calibrate on the rated rows of a BAS frame (paper §3.4 Steps 1-4).

        Parameters
        ----------
        frame : DataFrame
            BAS view (:func:`~tescharge.surrogates.data.bas_view`) with the columns of
            :data:`FIT_COLUMNS`.

        Returns
        -------
        self
        """
        import xgboost as xgb
        from scipy.optimize import least_squares

        require_columns(frame, FIT_COLUMNS, "HybridCoilModel.fit")
        if self.regimes not in ("both", "wet"):
            raise InputError(f"regimes must be 'both' or 'wet', not {self.regimes!r}")
        if not 0.0 < float(self.shr) <= 1.0:
            raise InputError(f"shr must lie in (0, 1], not {self.shr}")
        rated = rated_mask(frame, self.rated_valve_pct)
        r = frame.loc[rated]
        t_a, rh, t_w, t_sa = (r[c].to_numpy(float) for c in ("t_ra_c", "rh_ra_pct", "t_chws_c", "t_sa_c"))
        q_est = estimated_duty_kw(t_a, t_sa, rh, self.m_air_kgs, self.shr)
        c = self._c_eff(t_w, t_a, rh)
        q_max = self.m_air_kgs * c * (t_a - t_w)
        # the wet-only form has no potential above the wet bulb: eq. 7 undefined there
        ok = np.isfinite(q_est) & (q_max > 1.0)
        if ok.sum() < 20:
            raise InputError(f"HybridCoilModel.fit: only {int(ok.sum())} rated rows (fan on, valve >= "
                             f"{self.rated_valve_pct} %, T_w < T_SA < T_RA); need at least 20")
        t_a, rh, t_w, q_est, c, q_max = (a[ok] for a in (t_a, rh, t_w, q_est, c, q_max))
        eps_mea = q_est / q_max
        ua_i = ua_from_effectiveness_kw_k(eps_mea, c, self.m_air_kgs)
        ua_med = float(np.nanmedian(ua_i)) if np.isfinite(ua_i).any() else 10.0

        def resid(p):
            return q_est - physical_effectiveness(p[0], c, self.m_air_kgs) * q_max

        sol = least_squares(resid, x0=[ua_med], bounds=([1e-6], [np.inf]), xtol=1e-12, ftol=1e-12)
        ua = float(sol.x[0])
        eps_phys = physical_effectiveness(ua, c, self.m_air_kgs)
        x = np.column_stack([t_a, rh, t_w, eps_phys])
        dtrain = xgb.DMatrix(x, label=eps_mea - eps_phys, feature_names=list(FEATURES))
        self.booster_ = xgb.train(self._xgb_params(), dtrain, num_boost_round=int(self.n_estimators))
        self.ua_ref_kw_k_ = ua
        self.ua_median_kw_k_ = ua_med
        self.n_rated_ = int(ok.sum())
        on = frame["fan_on"].to_numpy(float) > 0.5
        op = frame.loc[on]
        q_op = estimated_duty_kw(op["t_ra_c"], op["t_sa_c"], op["rh_ra_pct"], self.m_air_kgs, self.shr)
        self.input_bounds_ = bounds_of(op, ("t_ra_c", "rh_ra_pct"))
        self.input_bounds_["t_chws_c"] = (float(t_w.min()), float(t_w.max()))
        qv = np.asarray(q_op, float)
        qv = qv[np.isfinite(qv) & (qv > 0)]
        self.input_bounds_["q_req_kw"] = (float(qv.min()), float(qv.max()))
        self.rated_bounds_ = {"t_ra_c": (float(t_a.min()), float(t_a.max())),
                              "rh_ra_pct": (float(rh.min()), float(rh.max())),
                              "t_chws_c": (float(t_w.min()), float(t_w.max())),
                              "q_est_kw": (float(q_est.min()), float(q_est.max())),
                              "eps_mea": (float(eps_mea.min()), float(eps_mea.max()))}
        q_hyb = self._raw_capacity(t_w, t_a, rh)[0]
        self.train_scores_ = {"baseline_rmse_kw": float(np.sqrt(np.mean((eps_phys * q_max - q_est) ** 2))),
                              "hybrid_rmse_kw": float(np.sqrt(np.mean((q_hyb - q_est) ** 2))),
                              "frac_eps_mea_ge_1": float(np.mean(eps_mea >= 1.0))}
        return self

    # ---------------------------------------------------------------- capacity
    def _grid(self) -> np.ndarray:
        lo, hi = T_W_GRID_RANGE_C
        n = int(round((hi - lo) / float(self.grid_step_k))) + 1
        return np.linspace(lo, hi, n)

    def _curves(self, t_a, rh, t_start, residual=None):
        """Monotone capacity on the inlet grid for each air state [kW].

        Returns ``(g, curves)``: the grid nodes from the last node at or below ``t_start``
        up to the first node at or above the warmest air temperature, and the running
        maximum from the warm end of the raw capacity there, shape ``(n, g.size)``. The
        value at a node depends only on the nodes above it, so curves started at
        different ``t_start`` agree on their common nodes.
        """
        g_all = self._grid()
        h = g_all[1] - g_all[0]
        ok = np.isfinite(t_a) & np.isfinite(rh)
        t_top = float(np.max(t_a[ok])) if ok.any() else g_all[0]
        j0 = int(np.clip(np.floor((t_start - g_all[0]) / h + 1e-9), 0, g_all.size - 2))
        j1 = int(np.clip(np.ceil((t_top - g_all[0]) / h - 1e-9), j0 + 1, g_all.size - 1))
        g = g_all[j0:j1 + 1]
        out = np.zeros((t_a.size, g.size))
        active = ok[:, None] & (g[None, :] < t_a[:, None])
        if active.any():
            ii, jj = np.nonzero(active)
            out[ii, jj] = self._raw_capacity(g[jj], t_a[ii], rh[ii], residual)[0]
        # running maximum from the warm end: Q(T) = max_{T' >= T} Q_raw(T')
        out = np.maximum.accumulate(out[:, ::-1], axis=1)[:, ::-1]
        # make the linear piece through the air temperature vanish exactly there: the node
        # just above T_a gets the value that puts the zero of the piece at T_a (negative;
        # interpolated values are clipped at zero)
        h = g[1] - g[0]
        j = np.sum(g[None, :] < t_a[:, None], axis=1) - 1
        fix = ok & (j >= 0) & (j + 1 < g.size)
        rows = np.nonzero(fix)[0]
        jj = j[fix]
        out[rows, jj + 1] = out[rows, jj] * (1.0 - h / (t_a[fix] - g[jj]))
        out[~ok] = np.nan
        return g, out

    @staticmethod
    def _interp_rows(g, curves, t):
        """Row-wise linear interpolation of ``curves`` (n, n_grid) at ``t`` (n,)."""
        h = g[1] - g[0]
        t = np.where(np.isfinite(t), t, g[0])  # NaN rows are masked by the callers
        pos = np.clip((t - g[0]) / h, 0.0, g.size - 1.0)
        j = np.clip(np.floor(pos).astype(int), 0, g.size - 2)
        f = pos - j
        rows = np.arange(t.size)
        return np.maximum((1.0 - f) * curves[rows, j] + f * curves[rows, j + 1], 0.0)

    def _check_t(self, t, what):
        lo, hi = T_W_GRID_RANGE_C
        t = np.asarray(t, float)
        if np.any(t[np.isfinite(t)] < lo) or np.any(t[np.isfinite(t)] > hi):
            raise InputError(f"{what} must lie in {T_W_GRID_RANGE_C} °C (the capacity grid)")

    def capacity_kw(self, t_w_in_c, t_ra_c, rh_ra_pct):
        r"""Cooling capacity with the valve open (vectorised, broadcast).

        Parameters
        ----------
        t_w_in_c : numeric
            Coil water inlet temperature [°C], within :data:`T_W_GRID_RANGE_C`.
        t_ra_c : numeric
            Return (entering) air temperature [°C].
        rh_ra_pct : numeric
            Return-air relative humidity [%].

        Returns
        -------
        q_cap : ndarray
            Capacity [kW] in the metric of eq. 5; non-increasing in ``t_w_in_c``, zero
            for inlets at or above the air temperature, NaN for NaN input.

        Notes
        -----
        :math:`Q_{cap}(T) = \max_{T' \ge T} \varepsilon(T')\,Q_{max}(T')` on the inlet
        grid, linear in between (module notes).
        """
        self._check_fitted()
        t_w, t_a, rh = np.broadcast_arrays(*(np.asarray(v, float) for v in (t_w_in_c, t_ra_c, rh_ra_pct)))
        shape = t_w.shape
        t_w, t_a, rh = t_w.ravel(), t_a.ravel(), rh.ravel()
        self._check_t(t_w, "t_w_in_c")
        # one curve per distinct air state
        key = np.column_stack([t_a, rh])
        uniq, inv = np.unique(key, axis=0, return_inverse=True)
        t0 = float(np.min(t_w[np.isfinite(t_w)])) if np.isfinite(t_w).any() else 0.0
        g, curves = self._curves(uniq[:, 0], uniq[:, 1], t0)
        q = self._interp_rows(g, curves[inv.ravel()], t_w)
        q = np.where(np.isfinite(t_w), q, np.nan)
        return q.reshape(shape)

    def effectiveness(self, t_w_in_c, t_ra_c, rh_ra_pct):
        """Raw hybrid effectiveness ``clip(eps_phys + r, 0, 1)`` [-] (before the rearrangement).

        Parameters as :meth:`capacity_kw`.
        """
        self._check_fitted()
        t_w, t_a, rh = np.broadcast_arrays(*(np.asarray(v, float) for v in (t_w_in_c, t_ra_c, rh_ra_pct)))
        return self._raw_capacity(t_w.ravel(), t_a.ravel(), rh.ravel())[1].reshape(t_w.shape)

    def physical_effectiveness(self, t_w_in_c, t_ra_c, rh_ra_pct):
        """The ε-NTU baseline ε_phys [-] (eqs. 9-10 with the blended specific heat)."""
        self._check_fitted()
        t_w, t_a, rh = np.broadcast_arrays(*(np.asarray(v, float) for v in (t_w_in_c, t_ra_c, rh_ra_pct)))
        return self._baseline(t_w, t_a, rh, self.ua_ref_kw_k_)[0]

    def predict(self, frame: pd.DataFrame) -> pd.DataFrame:
        """The rated capacity at the rows of ``frame`` (columns :data:`INPUT_COLUMNS`): a frame on its index with
        ``q_cap_kw`` [kW] (:meth:`capacity_kw`). The day-ahead problem embeds the smooth limit fitted to this
        model (:class:`~tescharge.surrogates.coil_limit.SmoothCoilLimit`), not the trees."""
        self._check_fitted()
        return columnwise_prediction(frame, INPUT_COLUMNS, "q_cap_kw", self.capacity_kw,
                                     "HybridCoilModel.predict (capacity_kw takes arrays)")

    def predict_supply_air_c(self, frame):
        r"""Supply-air temperature of rated operation from the capacity [°C].

        :math:`T_{SA} = T_{RA} - Q_{cap}\,SHR/(\dot m_{air} c_{air})`, eq. 5 inverted.
        """
        q = self.predict(frame)["q_cap_kw"].to_numpy(float)
        t_ra = frame["t_ra_c"].to_numpy(float)
        c_air = air_specific_heat_kj_per_kgk(psy.humidity_ratio(t_ra, frame["rh_ra_pct"].to_numpy(float)))
        return t_ra - q * float(self.shr) / (self.m_air_kgs * c_air)

    # ---------------------------------------------------------------- limit
    def limit_temperature_c(self, q_req_kw, t_ra_c, rh_ra_pct, t_range=(0.0, 25.0), *, _residual=None):
        r"""Warmest water inlet whose capacity meets a load (vectorised bracketing).

        Parameters
        ----------
        q_req_kw : numeric
            Required **total** coil duty [kW] in the metric of eq. 5: callers holding the
            zone model's sensible load pass ``Q_sens / SHR``.
        t_ra_c : numeric
            Return (entering) air temperature [°C].
        rh_ra_pct : numeric
            Return-air relative humidity [%].
        t_range : (float, float), default (0, 25)
            Inlet range searched [°C], inside :data:`T_W_GRID_RANGE_C`.

        Returns
        -------
        LimitTemperature
            ``t_lim_c``, ``met``, ``above_range``, ``shortfall_kw`` (arrays of the broadcast
            shape). Where even ``t_range[0]`` cannot meet the load, ``t_lim_c`` is
            ``t_range[0]``, ``met`` is False and ``shortfall_kw`` says by how much; where
            ``t_range[1]`` still meets it (a load at or below zero included), ``t_lim_c`` is
            ``t_range[1]`` and ``above_range`` is True (the true limit is at or above).
            NaN input gives NaN with both flags False.

        Notes
        -----
        :math:`T_{lim} = \max\{T \in [T_{lo}, T_{hi}] : Q_{cap}(T) \ge Q_{req}\}`. The
        capacity is evaluated once per distinct air state on the inlet grid, the last
        node meeting the load brackets the root and the linear piece between it and the
        next node is inverted exactly, so ``capacity_kw(t_lim_c, ...) == q_req_kw`` to
        round-off where ``met`` and not ``above_range``.
        """
        self._check_fitted()
        t_lo, t_hi = (float(v) for v in t_range)
        if not t_lo < t_hi:
            raise InputError(f"t_range must be increasing, got {t_range}")
        self._check_t([t_lo, t_hi], "t_range")
        q, t_a, rh = np.broadcast_arrays(*(np.asarray(v, float) for v in (q_req_kw, t_ra_c, rh_ra_pct)))
        shape = q.shape
        q, t_a, rh = q.ravel(), t_a.ravel(), rh.ravel()
        key = np.column_stack([t_a, rh])
        uniq, inv = np.unique(key, axis=0, return_inverse=True)
        g, curves = self._curves(uniq[:, 0], uniq[:, 1], t_lo, _residual)
        return self._invert(g, curves, inv.ravel(), q, t_lo, t_hi, shape)

    @classmethod
    def _invert(cls, g, curves, inv, q, t_lo, t_hi, shape):
        n = q.size
        cap_lo = cls._interp_rows(g, curves[inv], np.full(n, t_lo))
        cap_hi = cls._interp_rows(g, curves[inv], np.full(n, t_hi))
        finite = np.isfinite(q) & np.isfinite(cap_lo)
        met = finite & (cap_lo >= q)
        above = finite & (cap_hi >= q)
        inner = met & ~above
        t = np.full(n, np.nan)
        t[finite & ~met] = t_lo
        t[above] = t_hi
        if inner.any():
            c = curves[inv[inner]]
            qq = q[inner]
            # last node with capacity >= q (curves are non-increasing along the grid)
            meets = c >= qq[:, None]
            j = meets.shape[1] - 1 - np.argmax(meets[:, ::-1], axis=1)
            j = np.clip(j, 0, g.size - 2)
            rows = np.arange(qq.size)
            c0, c1 = c[rows, j], c[rows, j + 1]
            with np.errstate(invalid="ignore", divide="ignore"):
                f = np.where(c0 > c1, (c0 - qq) / (c0 - c1), 0.0)
            t[inner] = np.clip(g[j] + np.clip(f, 0.0, 1.0) * (g[1] - g[0]), t_lo, t_hi)
        short = np.where(finite & ~met, q - cap_lo, 0.0)
        return LimitTemperature(t.reshape(shape), met.reshape(shape), above.reshape(shape),
                                short.reshape(shape))

r"""Cooling-coil submodel: a physics-informed ML capacity model and its smooth limit temperature.

The day-ahead problem needs, at every operating step, the **limit
temperature** of the AHU coil: the warmest chilled-water inlet at which the
coil, valve fully open, still removes the duty the zone asks for. This module
is the paper's §3.4 [1]_ (DESIGN.md §3 item 3) in two layers:

* :class:`HybridCoilModel` — the paper's physics-informed model, calibrated on
  BAS points only: an effectiveness-NTU baseline with one reference
  conductance ``UA_ref`` fitted on rated operation, corrected by an XGBoost
  residual on the effectiveness, extended with a **dry regime**; its capacity
  :meth:`~HybridCoilModel.capacity_kw` and the limit temperature
  :meth:`~HybridCoilModel.limit_temperature_c` (vectorised bracketing);
* :class:`SmoothCoilLimit` — the limit temperature re-fitted over the
  operating envelope as a tensor-product cubic B-spline [5]_, [6]_ in (Q_req, T_RA,
  RH_RA), C² everywhere, with a CasADi form (:meth:`~SmoothCoilLimit.casadi_function`)
  that Ipopt can differentiate exactly. Trees are step functions; this is what
  the NLP sees.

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
:class:`SmoothCoilLimit` away from the trees' steps.

Monotone capacity and the limit temperature
-------------------------------------------
The capacity must fall as the water inlet warms (valve open, colder water
never does less). The ε-NTU baseline does; the tree residual need not: its
target rises with :math:`T_{w,in}` in these data (eq. 5's fixed SHR
understates the latent duty of cold water), and a tree's steps along
:math:`T_{w,in}` or :math:`\varepsilon_{phys}` can lift the capacity by a few
kW over 0.1 K. XGBoost's monotone constraints (``monotone_constraints=
"(1,0,-1,-1)"`` guarantees both directions) force the residual against that
trend and were measured to raise the test supply-air CVRMSE [7]_ from 0.95 % to
3.65 %. Instead the capacity is **made monotone** by rearrangement: on a
fixed inlet grid (``grid_step_k``, default 0.1 K, over
:data:`T_W_GRID_RANGE_C`) the raw hybrid capacity is replaced by its running
maximum from the warm end,

.. math:: Q_{cap}(T) = \max_{T' \ge T} Q_{raw}(T'),

linearly interpolated between nodes, and the piece through the air
temperature is made to vanish exactly at :math:`T_{w,in} = T_{a,in}`. This
is the physical statement "an inlet colder than one that meets a load meets
it too"; it changes nothing where the raw capacity already falls (on the
envelope it lifted 2.8 % of the nodes, by at most 2.8 kW), and it makes the
limit temperature, *the warmest inlet with* :math:`Q_{cap} \ge Q_{req}`, the
plain inverse of a continuous non-increasing function:
:meth:`~HybridCoilModel.limit_temperature_c` brackets on the grid and
inverts the linear piece exactly (vectorised over samples). The limit falls
as the load rises by construction. It rises with the return-air temperature
over steps of a kelvin, but locally the trees' steps can reverse it (by up to
0.6 K over 0.05 K in these data): one more reason the NLP sees
:class:`SmoothCoilLimit`.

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
:func:`validation_metrics` also judges the capacity and the limit against
the emulator's hidden truths. The mixed-air path of
:mod:`tescharge.surrogates.coil_inputs` removes both (measured on the
emulator: planned-limit RMSE 1.53 -> 1.01 K on conventional test days, the
exact emulator coil at the same planned inputs giving 1.02 K: what remains is
the load and humidity forecast).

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
.. [5] Eilers, P. H. C. and Marx, B. D. (1996), "Flexible smoothing with
   B-splines and penalties", Statistical Science 11(2), 89-121.
.. [6] de Boor, C. (1978), A Practical Guide to Splines, Springer.
.. [7] ASHRAE Guideline 14-2014, Measurement of Energy, Demand, and Water Savings.
"""
from __future__ import annotations

from typing import ClassVar, NamedTuple

import numpy as np
import pandas as pd

from .. import psychrometrics as psy
from ..errors import InputError
from ..metrics import guideline14
from .base import Surrogate, bounds_of
from .data import AIR_DENSITY_KG_M3, SHR, SUPPLY_AIR_KGS, SUPPLY_AIR_M3H, iso_weeks, require_columns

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
    "SMOOTH_INPUTS",
    "BSPLINE_MARGIN",
    "PAPER_TABLE7",
    "TARGETS",
    "air_specific_heat_kj_per_kgk",
    "estimated_duty_kw",
    "regime_specific_heat_kj_per_kgk",
    "physical_effectiveness",
    "ua_from_effectiveness_kw_k",
    "rated_mask",
    "LimitTemperature",
    "HybridCoilModel",
    "SmoothCoilLimit",
    "smooth_fidelity",
    "validation_metrics",
    "metrics_table",
    "markdown_table",
    "validation_figures",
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

PAPER_TABLE7 = {
    "supply_air": {"nmbe_pct": 0.15, "cvrmse_pct": 2.84, "r2": 0.85},
    "capacity": {"nmbe_pct": -0.51, "cvrmse_pct": 9.98, "r2": 0.83},
}
"""The paper's Table 7 (its building, rated points). The text of §5.3 gives R² 0.82 for
the capacity, the table 0.83."""
TARGETS = {"supply_air_cvrmse_pct": 2.8, "capacity_cvrmse_pct": 10.0, "t_lim_rmse_k": 0.5,
           "smooth_max_abs_k": 0.1}
"""The issue's targets for this submodel."""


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
        a loaded two-core machine were measured 300 times slower (17 s against 0.05 s
        for the 100 rounds), each round waiting at barriers for a descheduled thread.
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

    def predict(self, frame):
        """Capacity [kW] at the rows of ``frame`` (columns :data:`INPUT_COLUMNS`, or an
        array with those three columns in that order)."""
        self._check_fitted()
        if isinstance(frame, pd.DataFrame):
            require_columns(frame, INPUT_COLUMNS, "HybridCoilModel.predict")
            x = frame.loc[:, list(INPUT_COLUMNS)].to_numpy(float)
        else:
            x = np.atleast_2d(np.asarray(frame, float))
            if x.shape[1] != len(INPUT_COLUMNS):
                raise InputError(f"HybridCoilModel.predict: need columns {INPUT_COLUMNS}, got {x.shape[1]}")
        return self.capacity_kw(x[:, 0], x[:, 1], x[:, 2])

    def predict_supply_air_c(self, frame):
        r"""Supply-air temperature of rated operation from the capacity [°C].

        :math:`T_{SA} = T_{RA} - Q_{cap}\,SHR/(\dot m_{air} c_{air})`, eq. 5 inverted.
        """
        q = self.predict(frame)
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


# --------------------------------------------------------------------------
# Tensor-product cubic B-splines: fit on a grid, numpy and CasADi evaluation
# --------------------------------------------------------------------------
_DEGREE = 3


def _uniform_knots(lo: float, hi: float, n_intervals: int) -> np.ndarray:
    """Clamped cubic knot vector with ``n_intervals`` equal spans on [lo, hi]."""
    inner = np.linspace(lo, hi, int(n_intervals) + 1)
    return np.concatenate([[lo] * _DEGREE, inner, [hi] * _DEGREE])


def _pspline_grid_fit(axes, y, knots, lams):
    r"""Penalised least-squares tensor-product cubic B-spline of gridded data.

    Minimises :math:`\|(B_1 \otimes B_2 \otimes B_3) c - y\|^2 + \sum_d \lambda_d\,
    c^T (\ldots \otimes D_d^T D_d \otimes \ldots) c` where the other factors of the
    penalty term are the Gram matrices :math:`B_e^T B_e` (Eilers & Marx's second-difference
    penalty, weighted by the data along the other axes). Each axis' pair (Gram,
    penalty) is diagonalised by one generalised eigenproblem, so the whole system is
    diagonal in that basis and is solved exactly without forming it.
    """
    from scipy.interpolate import BSpline
    from scipy.linalg import eigh

    vs, mus, bs = [], [], []
    for x, t in zip(axes, knots):
        b = BSpline.design_matrix(np.asarray(x, float), t, _DEGREE).toarray()
        m = b.shape[1]
        d = np.diff(np.eye(m), 2, axis=0)
        mu, v = eigh(d.T @ d, b.T @ b)
        vs.append(v)
        mus.append(np.maximum(mu, 0.0))
        bs.append(b)
    r = np.asarray(y, float)
    for ax, b in enumerate(bs):
        r = np.moveaxis(np.tensordot(b.T, np.moveaxis(r, ax, 0), axes=1), 0, ax)
    for ax, v in enumerate(vs):
        r = np.moveaxis(np.tensordot(v.T, np.moveaxis(r, ax, 0), axes=1), 0, ax)
    denom = np.ones(r.shape)
    for ax, (mu, lam) in enumerate(zip(mus, lams)):
        shape = [1] * r.ndim
        shape[ax] = -1
        denom = denom + float(lam) * mu.reshape(shape)
    c = r / denom
    for ax, v in enumerate(vs):
        c = np.moveaxis(np.tensordot(v, np.moveaxis(c, ax, 0), axes=1), 0, ax)
    return c


def _ndbspline(knots, coefs):
    from scipy.interpolate import NdBSpline

    return NdBSpline(tuple(np.asarray(t, float) for t in knots), np.asarray(coefs, float), _DEGREE,
                     extrapolate=True)


def _casadi_basis(x, t):
    """Cubic B-spline basis of knot vector ``t`` at CasADi scalar ``x`` (Cox-de Boor).

    The first and last non-empty spans are extended to -inf/+inf, so outside the
    knot range the result continues the end polynomial pieces (as scipy's
    ``extrapolate=True``). Span indicators are comparisons, whose derivative is zero:
    derivatives are those of the active polynomial piece.
    """
    import casadi as ca

    t = [float(v) for v in t]
    n = len(t) - _DEGREE - 1
    first, last = _DEGREE, n - 1
    b = []
    for i in range(len(t) - 1):
        if t[i + 1] <= t[i]:
            b.append(0)
        elif i == first and i == last:
            b.append(1)
        elif i == first:
            b.append(x < t[i + 1])
        elif i == last:
            b.append(x >= t[i])
        else:
            b.append((x >= t[i]) * (x < t[i + 1]))
    for p in range(1, _DEGREE + 1):
        nb = []
        for i in range(len(t) - 1 - p):
            term = 0
            d1 = t[i + p] - t[i]
            if d1 > 0 and not (isinstance(b[i], int) and b[i] == 0):
                term = term + (x - t[i]) / d1 * b[i]
            d2 = t[i + p + 1] - t[i + 1]
            if d2 > 0 and not (isinstance(b[i + 1], int) and b[i + 1] == 0):
                term = term + (t[i + p + 1] - x) / d2 * b[i + 1]
            nb.append(term)
        b = nb
    return ca.vertcat(*[bi if not isinstance(bi, int) else ca.SX(bi) for bi in b])


def _casadi_tensor_spline(args, knots, coefs):
    """SX expression of the tensor-product spline at the SX scalars ``args``."""
    import casadi as ca

    c = np.asarray(coefs, float)
    bases = [_casadi_basis(a, t) for a, t in zip(args, knots)]
    # contract the last axis first: value = sum_ijk c_ijk b1_i b2_j b3_k
    n1, n2, n3 = c.shape
    v = ca.mtimes(ca.DM(c.reshape(n1 * n2, n3)), bases[2])       # (n1 n2) x 1
    v = ca.reshape(v, n2, n1)                                       # column-major: v[j, i]
    v = ca.mtimes(v.T, bases[1])                                    # n1 x 1
    return ca.dot(v, bases[0])


# --------------------------------------------------------------------------
# The smooth coil limit
# --------------------------------------------------------------------------
SMOOTH_INPUTS = ("q_req_kw", "t_ra_c", "rh_ra_pct")
"""Inputs of :class:`SmoothCoilLimit`, in order."""


class SmoothCoilLimit(Surrogate):
    r"""The coil limit temperature as a C² tensor-product cubic B-spline, with a CasADi form.

    Parameters
    ----------
    intervals : (int, int, int), default (32, 10, 10)
        Knot spans along (Q_req, T_RA, RH_RA) over the envelope.
    points_per_interval : int, default 3
        Density of the fitting grid of limit temperatures (nodes per span, plus one).
    smoothing : float, default 1e-6
        Second-difference penalty of the final spline fit (near interpolation).
    residual_intervals : (int, int, int), default (12, 12, 28)
        Knot spans of the smooth residual along (T_RA, RH_RA, T_w,in).
    residual_smoothing : float, default 0.1
        Second-difference penalty of the smooth residual fit.
    q_floor_kw : float, default 2
        Lower end of the load range [kW] when it is below the lowest training load: the
        eq. 5 duty of the fan-on rows never falls below about 20 kW (fan and plenum
        heat), while the zone model's light-load steps do; down there the limit is the
        physics' approach to the air temperature (capacity vanishes as T_w -> T_a).
    envelope : dict or None
        ``{"q_req_kw", "t_ra_c", "rh_ra_pct": (lo, hi)}`` replacing the hybrid's
        envelope (for instance a drier month than the training weeks); None: the
        hybrid's ``input_bounds_`` with ``q_floor_kw``.
    coil_params : dict or None
        Hyper-parameters of the :class:`HybridCoilModel` that :meth:`fit` calibrates
        when it is not given one.

    Attributes
    ----------
    input_bounds_ : dict
        The envelope ``{"q_req_kw", "t_ra_c", "rh_ra_pct": (lo, hi)}``: by default the
        hybrid's operating envelope, the load range reaching down to ``q_floor_kw``.
    knots_, coefs_ : list of ndarray, ndarray
        The spline (clamped cubic knot vectors per axis, coefficients (n1, n2, n3)).
    residual_box_ : dict
        Box of the smooth residual ``{"t_ra_c", "rh_ra_pct", "t_chws_c": (lo, hi)}``.
    residual_knots_, residual_coefs_ : list of ndarray, ndarray
        The smooth residual :math:`\tilde r(T_{RA}, \mathrm{RH}, T_{w,in})`.
    fit_scores_ : dict
        RMS and max of the tree residual minus its smooth fit on its grid [-], of the
        spline minus the smooth hybrid's limit on the fitting grid [K].
    coil_summary_ : dict
        ``ua_ref_kw_k`` and the regime settings of the hybrid it was fitted to.
    limit_range_ : tuple of float
        The lowest and highest limit of the smooth hybrid on the fitting grid [°C]: every value
        the surrogate gives is clamped to it, so that inputs beyond the envelope (a Monday
        pull-down, a heat wave) give the envelope's boundary limit, never an extrapolated one tens
        of kelvin away.

    Notes
    -----
    Two steps (DESIGN.md §3 item 3, "smoothed surrogate"):

    1. **Smooth residual.** The XGBoost residual, a step function of
       :math:`(T_{RA}, \mathrm{RH}, T_{w,in}, \varepsilon_{phys})` in which
       :math:`\varepsilon_{phys}` is itself a function of the other three, is
       sampled on a grid of the box :attr:`residual_box_` and replaced by a
       penalised least-squares cubic spline :math:`\tilde r(T_{RA}, \mathrm{RH},
       T_{w,in})` (inputs clamped to the box). The **smooth hybrid** is the
       hybrid with :math:`\tilde r` in place of the trees.
    2. **Limit surface.** The smooth hybrid's :math:`T_{lim}(Q_{req}, T_{RA},
       \mathrm{RH})` is computed on a grid of the envelope and fitted by a
       tensor-product cubic B-spline with a light second-difference penalty
       (:func:`_pspline_grid_fit`).

    A B-spline fitted directly to the tree model's limit would inherit its steps
    (up to about 0.6 K over 0.05 K of T_RA in these data). The defaults were
    chosen on held-out points (:func:`smooth_fidelity`): a finer residual with
    less smoothing follows the trees more closely but makes the smooth hybrid's
    limit harder to fit; with the defaults the spline was measured within
    0.063 K (max) of the smooth hybrid and within 0.081 K RMS (0.41 K max) of
    the tree hybrid on 2000 points. The largest errors sat at humid air and
    light loads, where the limit crosses the dew point and the regime switch
    bends it, hence the finer load axis. The width of the regime switch hardly
    mattered (0 to 0.1 kJ/(kg K) gave 0.06-0.08 K). The spline is C² in
    all three inputs (simple interior knots); outside the envelope it continues
    its end polynomial pieces (the NLP may stray there between iterations; the
    values are extrapolation, see :meth:`in_envelope`), and the value is clamped to
    :attr:`limit_range_` (continuous; flat where the clamp acts).
    """

    _params: ClassVar[tuple[str, ...]] = ("intervals", "points_per_interval", "smoothing", "residual_intervals",
                                          "residual_smoothing", "q_floor_kw", "envelope", "coil_params")
    _fitted: ClassVar[tuple[str, ...]] = ("input_bounds_", "knots_", "coefs_", "residual_box_", "residual_knots_",
                                          "residual_coefs_", "fit_scores_", "coil_summary_", "limit_range_")

    def __init__(self, intervals=(32, 10, 10), points_per_interval=3, smoothing=1e-6,
                 residual_intervals=(12, 12, 28), residual_smoothing=0.1, q_floor_kw=2.0, envelope=None,
                 coil_params=None):
        self.intervals = tuple(int(v) for v in intervals)
        self.points_per_interval = int(points_per_interval)
        self.smoothing = smoothing
        self.residual_intervals = tuple(int(v) for v in residual_intervals)
        self.residual_smoothing = residual_smoothing
        self.q_floor_kw = q_floor_kw
        self.envelope = None if envelope is None else {k: tuple(float(x) for x in v) for k, v in envelope.items()}
        self.coil_params = None if coil_params is None else dict(coil_params)

    # ---------------------------------------------------------------- smooth residual
    def _residual_function(self):
        """``residual(t_a, rh, t_w, eps_phys)`` of the smooth residual spline (inputs clamped)."""
        spl = _ndbspline(self.residual_knots_, self.residual_coefs_)
        box = [self.residual_box_[k] for k in ("t_ra_c", "rh_ra_pct", "t_chws_c")]

        def residual(t_a, rh, t_w, eps_phys):
            x = np.column_stack([np.clip(v, lo, hi) for v, (lo, hi) in zip((t_a, rh, t_w), box)])
            return spl(x)

        return residual

    def smooth_hybrid_limit_c(self, coil, q_req_kw, t_ra_c, rh_ra_pct, t_range=None):
        """Limit temperature of the smooth hybrid (``coil`` with the smooth residual) [°C].

        Parameters
        ----------
        coil : HybridCoilModel
            The hybrid this surrogate was fitted to.
        q_req_kw, t_ra_c, rh_ra_pct : numeric
            As :meth:`HybridCoilModel.limit_temperature_c`.
        t_range : (float, float), optional
            Default: from the residual box's lowest inlet to the top of the inlet grid.

        Returns
        -------
        LimitTemperature
        """
        self._check_fitted()
        return self._smooth_limit(coil, q_req_kw, t_ra_c, rh_ra_pct, t_range)

    def _smooth_limit(self, coil, q_req_kw, t_ra_c, rh_ra_pct, t_range=None):
        if t_range is None:
            t_range = (self.residual_box_["t_chws_c"][0], T_W_GRID_RANGE_C[1])
        return coil.limit_temperature_c(q_req_kw, t_ra_c, rh_ra_pct, t_range=t_range,
                                        _residual=self._residual_function())

    # ---------------------------------------------------------------- fit
    def fit(self, frame: pd.DataFrame | None = None, coil: HybridCoilModel | None = None):
        """Fit the smooth limit to a hybrid coil model.

        Parameters
        ----------
        frame : DataFrame or HybridCoilModel, optional
            BAS training frame; used to calibrate a :class:`HybridCoilModel`
            (``coil_params``) when ``coil`` is not given. A fitted hybrid given here
            is taken as ``coil``.
        coil : HybridCoilModel, optional
            A fitted hybrid. Its ``input_bounds_`` give the envelope.

        Returns
        -------
        self
        """
        self._spline = None
        self._ca_function = None
        if isinstance(frame, HybridCoilModel):
            if coil is not None:
                raise InputError("SmoothCoilLimit.fit: two coil models given")
            frame, coil = None, frame
        if coil is None:
            if frame is None:
                raise InputError("SmoothCoilLimit.fit: give a training frame or a fitted HybridCoilModel")
            coil = HybridCoilModel(**(self.coil_params or {})).fit(frame)
        coil._check_fitted()
        if self.envelope is not None:
            env = {k: tuple(float(v) for v in self.envelope[k]) for k in SMOOTH_INPUTS}
        else:
            env = {k: tuple(float(v) for v in coil.input_bounds_[k]) for k in SMOOTH_INPUTS}
            env["q_req_kw"] = (min(env["q_req_kw"][0], float(self.q_floor_kw)), env["q_req_kw"][1])
        if not all(np.isfinite(v).all() and v[1] > v[0] for v in map(np.asarray, env.values())):
            raise InputError(f"SmoothCoilLimit.fit: degenerate envelope {env}")
        if env["q_req_kw"][0] <= 0.0:
            raise InputError("SmoothCoilLimit.fit: the load range must stay above 0 kW (the limit is the air "
                             "temperature itself at zero load, outside any inlet bracket)")
        ppi = max(int(self.points_per_interval), 2)
        # 1. where the limit lies: the tree model's limit on a coarse grid of the envelope
        coarse = [np.linspace(lo, hi, 9) for lo, hi in env.values()]
        cq, ct, crh = np.meshgrid(*coarse, indexing="ij")
        lo_grid = T_W_GRID_RANGE_C[0]
        probe = coil.limit_temperature_c(cq, ct, crh, t_range=(lo_grid, T_W_GRID_RANGE_C[1]))
        if not probe.met.all():
            raise InputError("SmoothCoilLimit.fit: the hybrid cannot meet the largest load of the envelope with "
                             f"any inlet above {lo_grid} °C; narrow the envelope")
        t_w_lo = max(float(np.min(probe.t_lim_c)) - 2.0, lo_grid)
        box = {"t_ra_c": env["t_ra_c"], "rh_ra_pct": env["rh_ra_pct"],
               "t_chws_c": (t_w_lo, float(env["t_ra_c"][1]))}
        # 2. smooth residual on a grid of the box
        rk = [_uniform_knots(lo, hi, n) for (lo, hi), n in zip(box.values(), self.residual_intervals)]
        rax = [np.linspace(lo, hi, n * ppi + 1) for (lo, hi), n in zip(box.values(), self.residual_intervals)]
        ta, rh, tw = (a.ravel() for a in np.meshgrid(*rax, indexing="ij"))
        eps_phys, _ = coil._baseline(tw, ta, rh, coil.ua_ref_kw_k_)
        r_tree = coil._tree_residual(ta, rh, tw, eps_phys)
        shape = tuple(a.size for a in rax)
        self.residual_coefs_ = _pspline_grid_fit(rax, r_tree.reshape(shape), rk,
                                                 [float(self.residual_smoothing)] * 3)
        self.residual_knots_ = rk
        self.residual_box_ = box
        r_fit = _ndbspline(rk, self.residual_coefs_)(np.column_stack([ta, rh, tw]))
        # 3. the smooth hybrid's limit on the fitting grid, then the final spline
        knots = [_uniform_knots(lo, hi, n) for (lo, hi), n in zip(env.values(), self.intervals)]
        axes = [np.linspace(lo, hi, n * ppi + 1) for (lo, hi), n in zip(env.values(), self.intervals)]
        gq, gt, grh = np.meshgrid(*axes, indexing="ij")
        lim = self._smooth_limit(coil, gq, gt, grh)
        if not lim.met.all() or lim.above_range.any():
            raise InputError("SmoothCoilLimit.fit: the smooth hybrid's limit leaves the inlet range on the "
                             "envelope grid; narrow the envelope")
        self.input_bounds_ = env
        self.limit_range_ = (float(np.min(lim.t_lim_c)), float(np.max(lim.t_lim_c)))
        self.knots_ = knots
        self.coefs_ = _pspline_grid_fit(axes, lim.t_lim_c, knots, [float(self.smoothing)] * 3)
        t_fit = _ndbspline(knots, self.coefs_)(np.column_stack([gq.ravel(), gt.ravel(), grh.ravel()])).reshape(gq.shape)
        self.fit_scores_ = {
            "residual_rms": float(np.sqrt(np.mean((r_fit - r_tree) ** 2))),
            "residual_max_abs": float(np.max(np.abs(r_fit - r_tree))),
            "grid_rms_k": float(np.sqrt(np.mean((t_fit - lim.t_lim_c) ** 2))),
            "grid_max_abs_k": float(np.max(np.abs(t_fit - lim.t_lim_c))),
        }
        self.coil_summary_ = {"ua_ref_kw_k": float(coil.ua_ref_kw_k_), "regimes": str(coil.regimes),
                              "switch_width_kj_per_kgk": float(coil.switch_width_kj_per_kgk),
                              "shr": float(coil.shr)}
        return self

    # ---------------------------------------------------------------- evaluate
    def _spl(self):
        spl = getattr(self, "_spline", None)
        if spl is None:
            spl = _ndbspline(self.knots_, self.coefs_)
            self._spline = spl
        return spl

    def predict(self, q_req_kw, t_ra_c=None, rh_ra_pct=None):
        r"""Smoothed limit temperature [°C] (numpy, broadcast).

        Parameters
        ----------
        q_req_kw : numeric or DataFrame
            Total coil duty [kW] (eq. 5 metric: ``Q_sens / SHR``), or a frame with the
            columns :data:`SMOOTH_INPUTS`.
        t_ra_c : numeric
            Return-air temperature [°C].
        rh_ra_pct : numeric
            Return-air relative humidity [%].

        Returns
        -------
        t_lim_c : ndarray
            Same values as :meth:`casadi_function` (to round-off). Outside the envelope
            the spline's tangent plane at the nearest envelope point (its cubic end pieces
            turn back within a load range), and every value clamped to :attr:`limit_range_`.
        """
        self._check_fitted()
        if isinstance(q_req_kw, pd.DataFrame):
            require_columns(q_req_kw, SMOOTH_INPUTS, "SmoothCoilLimit.predict")
            q_req_kw, t_ra_c, rh_ra_pct = (q_req_kw[c].to_numpy(float) for c in SMOOTH_INPUTS)
        if t_ra_c is None or rh_ra_pct is None:
            raise InputError("SmoothCoilLimit.predict: give q_req_kw, t_ra_c and rh_ra_pct")
        q, t, rh = np.broadcast_arrays(*(np.asarray(v, float) for v in (q_req_kw, t_ra_c, rh_ra_pct)))
        x = np.column_stack([q.ravel(), t.ravel(), rh.ravel()])
        lo, hi = (np.array([self.input_bounds_[k][i] for k in SMOOTH_INPUTS], float) for i in (0, 1))
        c = np.clip(x, lo, hi)
        spl = self._spl()
        out = spl(c)
        for i in range(3):
            nu = tuple(int(j == i) for j in range(3))
            out = out + spl(c, nu=nu) * (x[:, i] - c[:, i])
        return np.clip(out, *self.limit_range_).reshape(q.shape)

    def in_envelope(self, q_req_kw, t_ra_c, rh_ra_pct):
        """True where the inputs lie inside :attr:`input_bounds_` (broadcast)."""
        self._check_fitted()
        q, t, rh = np.broadcast_arrays(*(np.asarray(v, float) for v in (q_req_kw, t_ra_c, rh_ra_pct)))
        ok = np.ones(q.shape, bool)
        for v, k in zip((q, t, rh), SMOOTH_INPUTS):
            lo, hi = self.input_bounds_[k]
            ok &= (v >= lo) & (v <= hi)
        return ok

    def casadi_function(self, form: str = "sx"):
        r"""``casadi.Function("t_lim", [q_req_kw, t_ra_c, rh_ra_pct], [t_lim_c])`` (built once, cached).

        Parameters
        ----------
        form : {"sx", "bspline"}, default "sx"
            * ``"sx"``: an SX function, the piecewise-cubic expression of the spline
              written with the Cox-de Boor recursion. It can be called with SX, MX or
              numbers, expanded and code-generated, and differentiated to any order
              (exact derivatives, C² across knots). Every coefficient enters the expression, so
              it is the slower form when interpreted (measured about 80 µs per value
              and 180 µs per value, gradient and Hessian for the default 35 x 13 x 13
              coefficients, about 20,000 SX instructions; 4 and 16 µs when JIT-compiled
              with ``{"jit": True, "compiler": "shell"}``, which took 19 s to compile).
            * ``"bspline"``: CasADi's native B-spline node (``Function.bspline``), which
              evaluates only the 64 active coefficients: much faster (measured about
              2 µs per value, 22 µs with gradient and Hessian), exact derivatives, but
              MX only (it has no SX evaluation). The spline is
              re-expressed exactly on knots extended by :data:`BSPLINE_MARGIN` of each
              range beyond the envelope (same values as ``"sx"`` there, to round-off).

            In both forms, outside the envelope the value is the spline's tangent plane at the
            nearest envelope point (C¹ across the boundary; the cubic end pieces would turn back
            within a load range: a pull-down beyond the fitted load would get a warm limit), and
            every value is clamped to :attr:`limit_range_`.

        Returns
        -------
        casadi.Function
            Scalar inputs ``q_req_kw`` [kW], ``t_ra_c`` [°C], ``rh_ra_pct`` [%]; output
            ``t_lim_c`` [°C].
        """
        self._check_fitted()
        if form not in ("sx", "bspline"):
            raise InputError(f"form must be 'sx' or 'bspline', not {form!r}")
        cache = getattr(self, "_ca_function", None)
        if not isinstance(cache, dict):
            cache = {}
            self._ca_function = cache
        if form in cache:
            return cache[form]
        import casadi as ca

        if form == "sx":
            sym = ca.SX.sym
            y = ca.SX.sym("y", 3)
            inner = _casadi_tensor_spline([y[0], y[1], y[2]], self.knots_, self.coefs_)
        else:
            sym = ca.MX.sym
            knots, coefs = _extend_spline(self.knots_, self.coefs_, BSPLINE_MARGIN)
            node = ca.Function.bspline("t_lim_bspline", [[float(v) for v in t] for t in knots],
                                       np.asarray(coefs, float).ravel(order="F").tolist(), [_DEGREE] * 3, 1, {})
            y = ca.MX.sym("y", 3)
            inner = node(y)
        # inside the envelope the spline; beyond it its tangent plane at the nearest envelope point
        # (C1 across the boundary: the cubic end pieces turn back within a load range), then the value
        # held within the fitted grid's range
        value_grad = ca.Function("t_lim_inner", [y], [inner, ca.gradient(inner, y)])
        args = [sym(n) for n in SMOOTH_INPUTS]
        bounds = [self.input_bounds_[k] for k in SMOOTH_INPUTS]
        near = ca.vertcat(*[ca.fmin(ca.fmax(a, float(b[0])), float(b[1])) for a, b in zip(args, bounds)])
        f_c, g_c = value_grad(near)
        expr = f_c + ca.dot(g_c, ca.vertcat(*args) - near)
        lo, hi = (float(v) for v in self.limit_range_)
        expr = ca.fmin(ca.fmax(expr, lo), hi)
        f = ca.Function("t_lim", args, [expr], list(SMOOTH_INPUTS), ["t_lim_c"])
        cache[form] = f
        return f


BSPLINE_MARGIN = 0.5
"""Extension of the native B-spline form beyond the envelope, as a fraction of each range [-]."""


def _extend_spline(knots, coefs, margin):
    """The same tensor spline on clamped knots extended by ``margin`` x range at both ends.

    Each original basis function, continued polynomially beyond its end knots, lies in
    the spline space of the extended knots (the old end knots become simple interior
    knots, where the continuation is C-infinity), so the conversion is exact: per axis,
    new = B_new(x)^-1 B_old(x) old at the Greville abscissae of the new knots.
    """
    from scipy.interpolate import BSpline

    new_knots, c = [], np.asarray(coefs, float)
    for ax, t in enumerate(knots):
        t = np.asarray(t, float)
        lo, hi = t[0], t[-1]
        w = margin * (hi - lo)
        inner = t[_DEGREE:-_DEGREE]
        tn = np.concatenate([[lo - w] * (_DEGREE + 1), inner, [hi + w] * (_DEGREE + 1)])
        n_old, n_new = len(t) - _DEGREE - 1, len(tn) - _DEGREE - 1
        x = np.clip([tn[i + 1:i + 1 + _DEGREE].mean() for i in range(n_new)], tn[_DEGREE], tn[-_DEGREE - 1])
        b_new = BSpline.design_matrix(x, tn, _DEGREE).toarray()
        b_old = np.column_stack([BSpline(t, np.eye(n_old)[i], _DEGREE, extrapolate=True)(x)
                                 for i in range(n_old)])
        conv = np.linalg.solve(b_new, b_old)
        c = np.moveaxis(np.tensordot(conv, np.moveaxis(c, ax, 0), axes=1), 0, ax)
        new_knots.append(tn)
    return new_knots, c


def smooth_fidelity(smooth: SmoothCoilLimit, coil: HybridCoilModel, n: int = 2000, seed: int = 12345,
                    margin: float = 0.0) -> dict:
    """Fidelity of the smooth limit against the hybrid on held-out points inside the envelope.

    Parameters
    ----------
    smooth : SmoothCoilLimit
        Fitted to ``coil``.
    coil : HybridCoilModel
        The hybrid.
    n : int, default 2000
        Held-out points, uniform in the envelope (a fixed-seed random design: none of
        them lies on the fitting grid).
    seed : int
        Seed of the design.
    margin : float, default 0
        Fraction of each range left out at both ends.

    Returns
    -------
    dict
        ``vs_smooth_hybrid`` and ``vs_tree_hybrid``: ``{"max_abs_k", "rms_k", "bias_k",
        "p99_abs_k"}`` of the spline minus each limit [K]; ``n``; and flat copies
        ``max_abs_err_k``/``rms_err_k`` (against the smooth hybrid, the reference of
        the 0.1 K target) and ``max_abs_err_vs_trees_k``/``rms_err_vs_trees_k``.
    """
    rng = np.random.default_rng(seed)
    pts = []
    for k in SMOOTH_INPUTS:
        lo, hi = smooth.input_bounds_[k]
        w = hi - lo
        pts.append(rng.uniform(lo + margin * w, hi - margin * w, n))
    q, t, rh = pts
    s = smooth.predict(q, t, rh)
    t_range = (smooth.residual_box_["t_chws_c"][0], T_W_GRID_RANGE_C[1])
    ref_s = smooth.smooth_hybrid_limit_c(coil, q, t, rh).t_lim_c
    ref_t = coil.limit_temperature_c(q, t, rh, t_range=t_range).t_lim_c

    def stats(e):
        a = np.abs(e)
        return {"max_abs_k": float(a.max()), "rms_k": float(np.sqrt(np.mean(e ** 2))), "bias_k": float(e.mean()),
                "p99_abs_k": float(np.quantile(a, 0.99))}

    a, b = stats(s - ref_s), stats(s - ref_t)
    return {"vs_smooth_hybrid": a, "vs_tree_hybrid": b, "n": int(n),
            "max_abs_err_k": a["max_abs_k"], "rms_err_k": a["rms_k"],
            "max_abs_err_vs_trees_k": b["max_abs_k"], "rms_err_vs_trees_k": b["rms_k"]}
# --------------------------------------------------------------------------
# Validation (paper Table 7, and the limit temperature against the emulator's truth)
# --------------------------------------------------------------------------
_MIN_ROWS_PER_WEEK = 10


def _limit_stats(err, met, above):
    err = np.asarray(err, float)
    if err.size == 0:
        return {"rmse_k": float("nan"), "bias_k": float("nan"), "mae_k": float("nan"), "p95_abs_k": float("nan"),
                "n": 0, "n_not_met": 0, "n_above_range": 0}
    return {"rmse_k": float(np.sqrt(np.mean(err ** 2))), "bias_k": float(err.mean()),
            "mae_k": float(np.mean(np.abs(err))), "p95_abs_k": float(np.quantile(np.abs(err), 0.95)),
            "n": int(err.size), "n_not_met": int((~met).sum()), "n_above_range": int(above.sum())}


def validation_metrics(model: HybridCoilModel, test_frame: pd.DataFrame, *, wet_only: HybridCoilModel | None = None,
                       smooth: SmoothCoilLimit | None = None, t_range=(0.0, 25.0)) -> dict:
    r"""The coil figures of the validation study, per test week and on average.

    Parameters
    ----------
    model : HybridCoilModel
        Fitted (both regimes).
    test_frame : DataFrame
        Test days: BAS columns, and for judging the hidden truths ``true_q_coil_kw``,
        ``true_q_demand_kw``, ``true_t_lim_c`` (figures that need a missing truth are left out).
    wet_only : HybridCoilModel, optional
        The same model fitted with ``regimes="wet"``: its limit-temperature error shows
        what the dry regime is worth.
    smooth : SmoothCoilLimit, optional
        Its limit temperature is judged the same way (inputs outside its envelope are
        extrapolation; their share is reported).
    t_range : (float, float), default (0, 25)
        Inlet range of :meth:`HybridCoilModel.limit_temperature_c` [°C].

    Returns
    -------
    dict
        ``weeks``: ISO-week labels with at least 10 rated rows; ``table7``: for
        ``"supply_air"`` (measured ``t_sa_c`` against :meth:`~HybridCoilModel.predict_supply_air_c`),
        ``"capacity"`` (the eq. 5 duty ``Q_est`` against the model's capacity at the
        measured inlet) and ``"capacity_true"`` (``true_q_coil_kw`` against it), each
        ``{week: guideline14, "ave": mean of the weekly figures, "all": pooled}``, on
        the rated rows of the test frame; ``t_lim``: for ``"both"`` (``model``), and
        ``"wet_only"`` / ``"smooth"`` if given, ``{week: stats, "all": stats,
        "by_regime": {"dry": ..., "wet": ...}}`` with stats ``rmse_k, bias_k, mae_k,
        p95_abs_k, n, n_not_met, n_above_range`` of the model's limit (load
        ``true_q_demand_kw``, air from the BAS ``t_ra_c``/``rh_ra_pct``) minus
        ``true_t_lim_c``, over fan-on rows whose truth is a limit inside ``t_range``
        (strictly; the emulator writes 0 °C for "none meets" and the mixed-air
        temperature for "no cooling needed"); ``dry``/``wet``: truth above/below the
        return-air dew point. ``paper``: :data:`PAPER_TABLE7`; ``targets``: :data:`TARGETS`.
        ``headline``: the flat figures of the study, pooled over all rated test rows (the
        paper's Table 7 is one pooled row; only one test week has 10 rated rows):
        ``coil_sa_t_cvrmse_pct``, ``coil_sa_t_r2``, ``coil_q_cvrmse_pct``, ``coil_q_r2``,
        ``coil_q_true_cvrmse_pct``, ``t_lim_rmse_vs_truth_k`` and, when given,
        ``t_lim_rmse_vs_truth_wet_only_k``, ``t_lim_rmse_vs_truth_smooth_k``.

    Notes
    -----
    ``true_q_demand_kw`` is a total duty of the emulator's mixed air; the model's
    capacity is in the metric of eq. 5 (return-air ΔT over SHR = 0.8), so the limit
    comparison also judges that assumption.
    """
    model._check_fitted()
    labels = np.empty(len(test_frame), dtype=object)
    pos = pd.Series(np.arange(len(test_frame)), index=test_frame.index)
    all_weeks = []
    for lab, part in iso_weeks(test_frame):
        labels[pos.loc[part.index].to_numpy()] = lab
        all_weeks.append(lab)
    rated = rated_mask(test_frame, model.rated_valve_pct)
    r = test_frame.loc[rated]
    lab_r = labels[rated]
    q_cap = model.predict(r)
    t_sa_hat = model.predict_supply_air_c(r)
    q_est = estimated_duty_kw(r["t_ra_c"], r["t_sa_c"], r["rh_ra_pct"], model.m_air_kgs, model.shr)
    pairs = {"supply_air": (r["t_sa_c"].to_numpy(float), t_sa_hat), "capacity": (np.asarray(q_est, float), q_cap)}
    if "true_q_coil_kw" in r.columns:
        pairs["capacity_true"] = (r["true_q_coil_kw"].to_numpy(float), q_cap)
    weeks = [w for w in all_weeks if (lab_r == w).sum() >= _MIN_ROWS_PER_WEEK]
    table = {}
    for name, (y, f) in pairs.items():
        res = {w: guideline14(y[lab_r == w], f[lab_r == w]) for w in weeks}
        if weeks:
            res["ave"] = {k: float(np.mean([res[w][k] for w in weeks])) for k in ("nmbe_pct", "cvrmse_pct", "r2", "rmse")}
            res["ave"]["n"] = int(sum(res[w]["n"] for w in weeks))
        res["all"] = guideline14(y, f)
        table[name] = res
    out = {"weeks": weeks, "table7": table, "n_rated": int(rated.sum()), "paper": PAPER_TABLE7, "targets": TARGETS}
    if {"true_q_demand_kw", "true_t_lim_c"} <= set(test_frame.columns):
        t_lo, t_hi = (float(v) for v in t_range)
        on = test_frame["fan_on"].to_numpy(float) > 0.5
        truth = test_frame["true_t_lim_c"].to_numpy(float)
        with np.errstate(invalid="ignore"):
            sel = on & np.isfinite(truth) & (truth > t_lo) & (truth < t_hi)
        if "t_ma_c" in test_frame.columns:
            sel &= truth < test_frame["t_ma_c"].to_numpy(float) - 1e-3
        f = test_frame.loc[sel]
        q_req = f["true_q_demand_kw"].to_numpy(float)
        t_ra, rh = f["t_ra_c"].to_numpy(float), f["rh_ra_pct"].to_numpy(float)
        tr = truth[sel]
        lab_l = labels[sel]
        dry = tr >= psy.dew_point_c(t_ra, rh)
        runs = {"both": model}
        if wet_only is not None:
            runs["wet_only"] = wet_only
        results = {}
        for name, m in runs.items():
            lim = m.limit_temperature_c(q_req, t_ra, rh, t_range=t_range)
            results[name] = (lim.t_lim_c, lim.met, lim.above_range)
        if smooth is not None:
            ts = smooth.predict(q_req, t_ra, rh)
            results["smooth"] = (ts, np.ones(ts.shape, bool), np.zeros(ts.shape, bool))
        lim_out = {}
        for name, (t_hat, met, above) in results.items():
            e = t_hat - tr
            d = {w: _limit_stats(e[lab_l == w], met[lab_l == w], above[lab_l == w]) for w in all_weeks
                 if (lab_l == w).sum() > 0}
            d["all"] = _limit_stats(e, met, above)
            d["by_regime"] = {"dry": _limit_stats(e[dry], met[dry], above[dry]),
                              "wet": _limit_stats(e[~dry], met[~dry], above[~dry])}
            lim_out[name] = d
        if smooth is not None:
            inside = smooth.in_envelope(q_req, t_ra, rh)
            t_hat, met, above = results["smooth"]
            lim_out["smooth"]["share_in_envelope"] = float(np.mean(inside))
            lim_out["smooth"]["in_envelope"] = _limit_stats((t_hat - tr)[inside], met[inside], above[inside])
        out["t_lim"] = lim_out
        out["t_lim_weeks"] = [w for w in all_weeks if (lab_l == w).sum() > 0]
    head = {"coil_sa_t_cvrmse_pct": table["supply_air"]["all"]["cvrmse_pct"],
            "coil_sa_t_r2": table["supply_air"]["all"]["r2"],
            "coil_q_cvrmse_pct": table["capacity"]["all"]["cvrmse_pct"],
            "coil_q_r2": table["capacity"]["all"]["r2"]}
    if "capacity_true" in table:
        head["coil_q_true_cvrmse_pct"] = table["capacity_true"]["all"]["cvrmse_pct"]
    if "t_lim" in out:
        head["t_lim_rmse_vs_truth_k"] = out["t_lim"]["both"]["all"]["rmse_k"]
        if "wet_only" in out["t_lim"]:
            head["t_lim_rmse_vs_truth_wet_only_k"] = out["t_lim"]["wet_only"]["all"]["rmse_k"]
        if "smooth" in out["t_lim"]:
            head["t_lim_rmse_vs_truth_smooth_k"] = out["t_lim"]["smooth"]["all"]["rmse_k"]
    out["headline"] = head
    return out


def metrics_table(metrics: dict) -> pd.DataFrame:
    """:func:`validation_metrics` as a Table 7-style frame: one row per week (plus ave, all, paper)."""
    rows = []
    t7 = metrics["table7"]
    lim = metrics.get("t_lim", {})
    for lab in metrics["weeks"] + ["ave", "all"]:
        row = {"week": lab}
        for name, short in (("supply_air", "sa"), ("capacity", "q"), ("capacity_true", "q_true")):
            if name in t7 and lab in t7[name]:
                r = t7[name][lab]
                row.update({f"{short}_nmbe_pct": r["nmbe_pct"], f"{short}_cvrmse_pct": r["cvrmse_pct"],
                            f"{short}_r2": r["r2"]})
        row["n_rated"] = t7["supply_air"][lab]["n"] if lab in t7["supply_air"] else np.nan
        for name in ("both", "wet_only", "smooth"):
            if name in lim and lab in lim[name]:
                row[f"t_lim_rmse_k_{name}"] = lim[name][lab]["rmse_k"]
        rows.append(row)
    p = metrics["paper"]
    rows.append({"week": "paper", "sa_nmbe_pct": p["supply_air"]["nmbe_pct"], "sa_cvrmse_pct": p["supply_air"]["cvrmse_pct"],
                 "sa_r2": p["supply_air"]["r2"], "q_nmbe_pct": p["capacity"]["nmbe_pct"],
                 "q_cvrmse_pct": p["capacity"]["cvrmse_pct"], "q_r2": p["capacity"]["r2"]})
    return pd.DataFrame(rows).set_index("week")


def markdown_table(metrics: dict, fidelity: dict | None = None) -> list[str]:
    """Lines of a Markdown report of :func:`validation_metrics` (and :func:`smooth_fidelity`)."""
    t7 = metrics["table7"]
    lines = ["| rows | supply air NMBE [%] | CV(RMSE) [%] | R² | capacity NMBE [%] | CV(RMSE) [%] | R² | "
             "capacity vs true CV(RMSE) [%] | n |", "|---|---|---|---|---|---|---|---|---|"]
    for lab in metrics["weeks"] + ["ave", "all"]:
        if lab not in t7["supply_air"]:
            continue
        a, q = t7["supply_air"][lab], t7["capacity"][lab]
        qt = t7.get("capacity_true", {}).get(lab, {}).get("cvrmse_pct", float("nan"))
        lines.append(f"| {lab} | {a['nmbe_pct']:.2f} | {a['cvrmse_pct']:.2f} | {a['r2']:.2f} | {q['nmbe_pct']:.2f} | "
                     f"{q['cvrmse_pct']:.2f} | {q['r2']:.2f} | {qt:.2f} | {a['n']} |")
    p = metrics["paper"]
    lines.append(f"| paper | {p['supply_air']['nmbe_pct']:.2f} | {p['supply_air']['cvrmse_pct']:.2f} | "
                 f"{p['supply_air']['r2']:.2f} | {p['capacity']['nmbe_pct']:.2f} | {p['capacity']['cvrmse_pct']:.2f} | "
                 f"{p['capacity']['r2']:.2f} | | |")
    lim = metrics.get("t_lim")
    if lim:
        lines += ["", "Limit temperature against the emulator's truth (load `true_q_demand_kw`, BAS return air):", "",
                  "| model | RMSE [K] | bias [K] | RMSE dry [K] | RMSE wet [K] | n | not met | above range |",
                  "|---|---|---|---|---|---|---|---|"]
        for name, d in lim.items():
            a = d["all"]
            lines.append(f"| {name} | {a['rmse_k']:.2f} | {a['bias_k']:+.2f} | {d['by_regime']['dry']['rmse_k']:.2f} | "
                         f"{d['by_regime']['wet']['rmse_k']:.2f} | {a['n']} | {a['n_not_met']} | {a['n_above_range']} |")
        lines.append(f"\nTarget RMSE <= {TARGETS['t_lim_rmse_k']} K.")
    if fidelity:
        a, b = fidelity["vs_smooth_hybrid"], fidelity["vs_tree_hybrid"]
        lines += ["", f"Smooth surrogate on {fidelity['n']} held-out points of its envelope: against the smooth "
                  f"hybrid max {a['max_abs_k']:.3f} K, RMS {a['rms_k']:.3f} K (target max <= "
                  f"{TARGETS['smooth_max_abs_k']} K); against the tree hybrid max {b['max_abs_k']:.3f} K, "
                  f"RMS {b['rms_k']:.3f} K."]
    return lines


def validation_figures(model: HybridCoilModel, test_frame: pd.DataFrame, folder, *,
                       smooth: SmoothCoilLimit | None = None, t_range=(0.0, 25.0)) -> list:
    """Figures of the coil validation; returns their paths.

    * ``coil_rated.png``: supply-air temperature and capacity on the rated test rows,
      model against the BAS (and the true duty where present);
    * ``coil_t_lim.png`` (needs ``true_q_demand_kw``, ``true_t_lim_c``): the limit in time
      over the fan-on test steps against the truth and the actual inlet, and its error
      against the truth's margin above the return-air dew point.
    """
    import matplotlib

    matplotlib.use("Agg")
    from pathlib import Path

    import matplotlib.pyplot as plt

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    rated = rated_mask(test_frame, model.rated_valve_pct)
    r = test_frame.loc[rated]
    q_cap = model.predict(r)
    q_est = estimated_duty_kw(r["t_ra_c"], r["t_sa_c"], r["rh_ra_pct"], model.m_air_kgs, model.shr)
    fig, ax = plt.subplots(1, 2, figsize=(10, 4.2), constrained_layout=True)
    t_sa = r["t_sa_c"].to_numpy(float)
    ax[0].scatter(t_sa, model.predict_supply_air_c(r), s=8)
    lim = [np.nanmin(t_sa) - 0.5, np.nanmax(t_sa) + 0.5]
    ax[0].plot(lim, lim, color="0.5", lw=0.8)
    ax[0].set(xlabel="measured supply air [°C]", ylabel="model [°C]", title="Supply air, rated test rows")
    ax[1].scatter(q_est, q_cap, s=8, label="BAS eq. 5 duty")
    if "true_q_coil_kw" in r.columns:
        ax[1].scatter(r["true_q_coil_kw"], q_cap, s=8, marker="x", label="true duty (judging)")
    qq = [0.0, float(np.nanmax(np.r_[q_cap, q_est])) * 1.05]
    ax[1].plot(qq, qq, color="0.5", lw=0.8)
    ax[1].set(xlabel="measured capacity [kW]", ylabel="model capacity [kW]", title="Capacity, rated test rows")
    ax[1].legend()
    p = folder / "coil_rated.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    paths.append(p)
    if {"true_q_demand_kw", "true_t_lim_c"} <= set(test_frame.columns):
        on = test_frame["fan_on"].to_numpy(float) > 0.5
        f = test_frame.loc[on]
        lim_m = model.limit_temperature_c(f["true_q_demand_kw"].to_numpy(float), f["t_ra_c"].to_numpy(float),
                                          f["rh_ra_pct"].to_numpy(float), t_range=t_range).t_lim_c
        truth = f["true_t_lim_c"].to_numpy(float)
        x = np.arange(len(f))
        fig, ax = plt.subplots(1, 2, figsize=(14, 4.2), constrained_layout=True,
                               gridspec_kw={"width_ratios": [3, 1]})
        ax[0].plot(x, truth, lw=0.7, color="0.3", label="truth (emulator)")
        ax[0].plot(x, lim_m, lw=0.7, color="tab:red", label="hybrid")
        if smooth is not None:
            ax[0].plot(x, smooth.predict(f["true_q_demand_kw"], f["t_ra_c"], f["rh_ra_pct"]), lw=0.6,
                       color="tab:blue", label="smooth surrogate")
        ax[0].plot(x, f["t_chws_c"].to_numpy(float), lw=0.6, color="tab:green", label="actual inlet (BAS)")
        ax[0].set(xlabel="fan-on step of the test weeks", ylabel="limit temperature [°C]",
                  title="Coil limit temperature")
        ax[0].legend(ncol=4, fontsize=8)
        margin = truth - psy.dew_point_c(f["t_ra_c"].to_numpy(float), f["rh_ra_pct"].to_numpy(float))
        ax[1].scatter(margin, lim_m - truth, s=3)
        ax[1].axhline(0.0, color="0.5", lw=0.8)
        ax[1].set(xlabel="truth - return-air dew point [K]", ylabel="hybrid - truth [K]", title="Error by regime")
        p = folder / "coil_t_lim.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths.append(p)
    return paths

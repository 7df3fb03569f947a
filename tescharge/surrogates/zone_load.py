r"""Zone load model: a 4R2C resistance-capacitance network of the reference floor (paper §3.3).

The floor is two thermal nodes, room air (with furniture) and envelope
(walls and slab lumped), joined by three physical resistances, plus a virtual
resistance :math:`R_{AHU}` between the setpoint and the room through which the
AHU removes heat. The same network gives both outputs the paper asks of it,
the room (return-air) temperature and the heat the AHU has to remove, as a
function of the control inputs (setpoint, operation signal) and the
disturbances (outdoor temperature, solar irradiance, internal gains).

What is here
------------
* pure functions for the physics: :func:`continuous_matrices`,
  :func:`zoh_discretise` (``expm``) and :func:`zoh_discretise_2x2` (its closed
  form), :func:`office_gain_fraction`, :func:`facade_solar_wm2`,
  :func:`measured_sensible_load_kw`, :func:`r_ahu_features`,
  :func:`building_load_kw`;
* :class:`ZoneLoadModel`, the calibrated surrogate (scikit-learn contract,
  :class:`~tescharge.surrogates.base.Surrogate`), with
  :meth:`~ZoneLoadModel.discrete_matrices` (what the day-ahead NLP embeds),
  :meth:`~ZoneLoadModel.simulate`, :meth:`~ZoneLoadModel.predict` and
  :meth:`~ZoneLoadModel.casadi_function`.

The paper's Tables 5 and 6 on a test frame, plus the errors against the
emulator's hidden truths, are
:func:`tescharge.studies.validation.zone_load.validation_metrics`.

Inputs and units
----------------
=====================  =======  ============================================
name                   unit     meaning
=====================  =======  ============================================
``t_set_c``            °C       zone setpoint (control)
``fan_on``             0/1      AHU operation signal :math:`u` (control)
``t_oa_c``             °C       outdoor dry bulb (disturbance)
``solar_wm2``          W/m²     mean of the four façade irradiances
                                ``poa_n/e/s/w_wm2`` (disturbance)
``gain_fraction``      –        assumed office internal-gain schedule,
                                :func:`office_gain_fraction` (disturbance)
=====================  =======  ============================================

The BAS does not measure internal gains; the model assumes an office schedule
(:func:`office_gain_fraction`) whose magnitude it calibrates. GHI is not used:
the reference floor is a middle floor without a roof, so only its façades see
the sun.

Notes
-----
Continuous model (states :math:`x = (T_r, T_e)` [°C]; heat flows [W]):

.. math::

    C_r \dot T_r &= \frac{T_e - T_r}{R_{er}} + \frac{T_{oa} - T_r}{R_{or}}
                    + A_r I + G_r \phi - Q \\
    C_e \dot T_e &= \frac{T_{oa} - T_e}{R_{oe}} + \frac{T_r - T_e}{R_{er}}
                    + A_e I + G_e \phi

with :math:`I` the façade irradiance, :math:`\phi` the gain fraction,
:math:`A_r, A_e` [m²] effective solar apertures of the room (through the
windows) and of the envelope, :math:`G_r, G_e` [W] the peak internal gains
reaching each node, and :math:`Q` [W] the heat the AHU removes. The 3R2C
network [2]_ (:math:`R_{oe}, R_{er}, R_{or}, C_r, C_e`) is closed by the virtual
resistance (paper §3.3, Fig. 4 [1]_):

.. math::

    Q = u \, \frac{T_r - T_{set}}{R_{AHU}}, \qquad
    \ln R_{AHU} = a + b_1 f_1 + b_2 f_2 + c f_3 .

The regression is written on :math:`\ln R_{AHU}` so that the resistance stays
positive for any coefficients. Its default regressors are functions of the
operation schedule only (:func:`r_ahu_features`), with :math:`\tau` [h] the
time since the AHU started that day: :math:`f_1 = e^{-\tau/\tau_s}` and
:math:`f_2 = e^{-\tau/(4\tau_s)}` (:math:`\tau_s` = 15 min: during the morning
pull-down the coil valve saturates and the AHU is a weaker conductance) and
:math:`f_3 = \tau / 10\,\mathrm{h}` (drift over the operating day). Why the
schedule and not the weather: (i) in the BAS data the controller's tracking
offset and saturation follow the time since start, not the outdoor
temperature, and on the paper's split the weather regressors
(:math:`T_{oa}`, solar, gains) fitted worse, in both the load per step and the
room temperature (CV(RMSE) [4]_); (ii) with :math:`R_{AHU}`
independent of the heat inputs the closed loop stays a positive (Metzler)
system, so more outdoor heat can never lower the required heat — a property
the tests check; (iii) :math:`R_{AHU}` takes one value per time since start,
so one discretisation serves all days. The weather regressors (``"t_oa"``,
``"solar"``, ``"gains"``) remain available through ``r_ahu_terms``; with them
the monotonicity is not guaranteed.

Discretisation: the inputs are held over a step of :math:`\Delta t` (zero-order
hold). For :math:`\dot x = A x + B w` the augmented matrix [3]_

.. math::

    \exp\left(\begin{bmatrix} A & 0 & B \\ I & 0 & 0 \\ 0 & 0 & 0
    \end{bmatrix}\Delta t\right) =
    \begin{bmatrix} A_d & 0 & B_d \\ S & I & S_B \\ 0 & 0 & I \end{bmatrix}

gives the step map :math:`x_{k+1} = A_d x_k + B_d w_k` and the exact step
means :math:`\bar x_k = (S x_k + S_B w_k)/\Delta t`, all from one
``scipy.linalg.expm``. The outputs are step means, like the BAS's 5-min points
and like an energy meter: :math:`\bar T_{r,k} = e_1^\top \bar x_k` and
:math:`\bar Q_k = u_k (\bar T_{r,k} - T_{set,k}) / R_{AHU,k}`, so
:math:`\bar Q_k \Delta t` is exactly the heat removed during step :math:`k`.

* **Fixed mode** (the paper's problem): closed loop,
  :math:`A_{cl} = A - (u/R_{AHU}) b_q e_1^\top`, inputs
  :math:`w = (T_{set}, T_{oa}, I, \phi)`; one :math:`(A_k, B_k)` per step.
* **Shaping mode**: open loop, the removed heat :math:`Q` [kW] is an input,
  :math:`x_{k+1} = A x_k + B_q Q_k + B_d d_k`, :math:`T_r = C x`,
  :math:`d = (T_{oa}, I, \phi)`.

Calibration target for the heat (the paper's eq. 5 numerator): the sensible
heat the AHU removes from the zone,
:math:`Q_{meas} = \dot m_{sa} c_{p} (T_{RA} - T_{SA})` with
:math:`\dot m_{sa} = 32\,820\ \mathrm{m^3/h} \times 1.2\ \mathrm{kg/m^3} / 3600
= 10.94` kg/s and :math:`c_p = 1.006 + 1.86 W_{RA}` kJ/(kg K) of the return air
(:func:`measured_sensible_load_kw`). The coil duty is then
:math:`Q_{req}/\mathrm{SHR}` (SHR = 0.8, paper eq. 5).

Calibration: ``scipy.optimize.least_squares`` (trust-region reflective) on the
logarithms of the nine positive parameters (bounds :data:`PHYSICAL_BOUNDS`)
and on ``a, b1, b2, c``; two residual blocks, each normalised by its measured
standard deviation and length (see ``weight_t``, ``weight_q``). The room is
simulated over the whole training frame, free-floating at nights and weekends
(:math:`u = 0`), from the first ``t_ra_c`` with the envelope in balance.

Saturated steps: where the coil valve stands at or above
:data:`~tescharge.surrogates.data.SATURATED_VALVE_PCT` the coil delivers what its
water allows, not what the zone asks (late on a day whose tank has warmed, or in a
pull-down after a weekend), and the return air rises. Those steps are left out of
both residual blocks (``saturated_valve_pct``), so the model is the room under a
coil that keeps up: the load it forecasts is the one the plan must cover. Fitted
through them, the model learned the starved afternoons as a weaker AHU and the
coil limit the plan derives from its load came out too warm late in the day.

Limitations: the model is linear, so it cannot saturate; after a weekend the
real coil runs flat out for over an hour while the model pulls the room down in
about 20 minutes with a large first-step peak. The load is sensible only; latent
and outdoor-air loads are left to the tank-load and coil-input models.

References
----------
.. [1] Oh, Kim & Kim (2026), *Determining optimal thermal energy storage
   charging temperature for cooling using integrated building and coil
   modeling*, arXiv 2601.10976, §3.3, §4.1, §5.2, Tables 5-6.
.. [2] Bacher & Madsen (2011), Identifying suitable models for the heat
   dynamics of buildings, Energy and Buildings 43(7), 1511-1522 (grey-box RC
   networks, exact discretisation).
.. [3] Van Loan (1978), Computing integrals involving the matrix exponential,
   IEEE Trans. Automatic Control 23(3), 395-404 (the augmented exponential).
.. [4] ASHRAE Guideline 14-2014 (NMBE, CV(RMSE)).
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import ClassVar, Mapping

import numpy as np
import pandas as pd
from scipy.linalg import expm
from scipy.optimize import least_squares

from .. import psychrometrics as psy
from ..errors import InputError, InputTypeError
from ..metrics import guideline14
from .base import Surrogate, bounds_of
from .data import SATURATED_VALVE_PCT, SUPPLY_AIR_KGS, require_columns, saturated_mask

# ---------------------------------------------------------------------------
# Constants
# ---------------------------------------------------------------------------
BUILDING_SCALE = 5.0
"""Total rated coil capacity over the reference coil's (5 x 194 kW / 194 kW) [-] (paper §4.1)."""

FACADE_COLUMNS = ("poa_n_wm2", "poa_e_wm2", "poa_s_wm2", "poa_w_wm2")
CONTROL_COLUMNS = ("t_set_c", "fan_on")
DISTURBANCE_COLUMNS = ("t_oa_c",) + FACADE_COLUMNS
INPUT_COLUMNS = CONTROL_COLUMNS + DISTURBANCE_COLUMNS
"""Frame columns the model reads to predict."""
FIT_COLUMNS = INPUT_COLUMNS + ("t_ra_c", "t_sa_c", "rh_ra_pct", "p_oa_pa")
"""Frame columns the calibration reads (inputs plus the two measured outputs' sources)."""

FIXED_INPUTS = ("t_set_c", "t_oa_c", "solar_wm2", "gain_fraction")
"""Input order ``w`` of the fixed-mode (closed-loop) matrices [C, C, W/m2, -]."""
OPEN_LOOP_INPUTS = ("t_oa_c", "solar_wm2", "gain_fraction")
"""Disturbance order ``d`` of the shaping-mode (open-loop) matrices [C, W/m2, -]."""
STATES = ("t_room_c", "t_env_c")
"""State order ``x`` [C, C]."""

PHYSICAL = ("c_room_j_k", "c_env_j_k", "r_oe_k_w", "r_er_k_w", "r_or_k_w",
            "a_sol_room_m2", "a_sol_env_m2", "g_room_w", "g_env_w")
"""Positive physical parameters, fitted on their logarithm."""

PHYSICAL_BOUNDS = {
    # (low, high, initial guess); bounds are generous physical ranges for a 1,700 m2 office floor.
    "c_room_j_k": (1e6, 3e8, 3e7),       # room air (6 MJ/K) plus furniture, up to light partitions
    "c_env_j_k": (1e7, 1e10, 3e8),       # walls and slab
    "r_oe_k_w": (1e-6, 1e-1, 5e-4),      # outdoor-envelope: conductance 10 W/K .. 1 MW/K
    "r_er_k_w": (1e-6, 1e-1, 2e-4),      # envelope-room
    "r_or_k_w": (1e-6, 1e0, 2e-3),       # outdoor-room (windows, infiltration)
    "a_sol_room_m2": (1e-3, 1e3, 40.0),  # effective aperture: window area x g
    "a_sol_env_m2": (1e-3, 1e3, 40.0),   # absorbed on walls and passed on
    "g_room_w": (1e0, 3e5, 2e4),         # peak internal gain to the room node
    "g_env_w": (1e0, 3e5, 5e3),          # peak internal gain to the envelope node (radiant part)
}
"""``name: (low, high, initial)`` of the physical parameters [SI units of the name]."""

LOG_R_AHU_BOUNDS = (np.log(1e-7), np.log(1e-1))
"""Bounds of the intercept ``a`` = ln R_AHU at zero regressors [ln(K/W)]."""
COEF_BOUND = 15.0
"""Bound on ``|b1|``, ``|b2|``, ``|c|`` (regressors are O(1)) [-]."""

# ---------------------------------------------------------------------------
# Internal gains: an assumed office schedule (the BAS does not measure gains)
# ---------------------------------------------------------------------------
# Hour h covers [h, h+1) local time. Our own round-number profiles with the shape
# of the ASHRAE 90.1 User's Manual office schedules (arrival 7-9 h, lunch dip at
# 12 h, departure 17-19 h), one set for working days and one for other days.
_OCC_WORK = np.array([0, 0, 0, 0, 0, 0, 0, .1, .7, .9, .9, .9, .5, .9, .9, .9, .9, .6, .2, .1, 0, 0, 0, 0])
_LIGHT_WORK = np.array([.05] * 7 + [.3, .9, .9, .9, .9, .7, .9, .9, .9, .9, .8, .4, .2, .05, .05, .05, .05])
_EQUIP_WORK = np.array([.2] * 7 + [.4, .9, .9, .9, .9, .7, .9, .9, .9, .9, .8, .4, .3, .2, .2, .2, .2])
_OCC_OFF = np.zeros(24)
_LIGHT_OFF = np.full(24, 0.05)
_EQUIP_OFF = np.full(24, 0.2)
GAIN_DENSITY_W_M2 = {"people": 4.0, "lighting": 8.0, "equipment": 8.0}
"""Assumed peak densities that weight the three profiles into one fraction [W/m2]
(sensible people ~0.05 p/m2 x 75 W; lighting and plug loads of a 2007 office). Only
the resulting shape matters: the magnitudes G_r, G_e are calibrated."""


def office_gain_fraction(index: pd.DatetimeIndex, fan_on) -> np.ndarray:
    r"""Assumed internal-gain fraction of its peak at each sample [-].

    Parameters
    ----------
    index : DatetimeIndex
        Sample times (local clock; tz-aware or naive).
    fan_on : array (n,)
        AHU operation signal [0/1]. A calendar day on which the AHU runs at all
        is a working day (the operation schedule is a known control input; no
        holiday calendar is needed).

    Returns
    -------
    numpy.ndarray (n,)
        :math:`\phi = (4\,\mathrm{occ} + 8\,\mathrm{light} + 8\,\mathrm{equip})/20`,
        within [0, 1].

    Notes
    -----
    Hourly profiles (module constants ``_OCC_WORK`` ...) are this module's own
    assumption after the shape of the ASHRAE 90.1 office schedules; the peak
    densities :data:`GAIN_DENSITY_W_M2` only weight them.
    """
    index = pd.DatetimeIndex(index)
    fan = np.asarray(fan_on, float)
    days = np.asarray(index.normalize().asi8)
    working_days = np.unique(days[fan > 0.5])
    work = np.isin(days, working_days)
    hour = np.asarray(index.hour)
    d = GAIN_DENSITY_W_M2
    tot = sum(d.values())
    on = (d["people"] * _OCC_WORK + d["lighting"] * _LIGHT_WORK + d["equipment"] * _EQUIP_WORK) / tot
    off = (d["people"] * _OCC_OFF + d["lighting"] * _LIGHT_OFF + d["equipment"] * _EQUIP_OFF) / tot
    return np.where(work, on[hour], off[hour])


def facade_solar_wm2(frame) -> np.ndarray:
    """Mean global irradiance on the four façades N, E, S, W [W/m2] (equal weights: the BAS
    knows no window areas; the calibrated apertures absorb the scale)."""
    return np.mean([np.asarray(frame[c], float) for c in FACADE_COLUMNS], axis=0)


def measured_sensible_load_kw(t_ra_c, t_sa_c, rh_ra_pct, p_pa, fan_on) -> np.ndarray:
    r"""Sensible heat the AHU removes from the zone, from BAS points [kW].

    Parameters
    ----------
    t_ra_c, t_sa_c : array
        Return and supply air temperatures [C].
    rh_ra_pct : array
        Return air relative humidity [%].
    p_pa : array
        Barometric pressure [Pa].
    fan_on : array
        Supply fan status [0/1]; the load is zero when the fan is off.

    Returns
    -------
    numpy.ndarray
        :math:`\dot m_{sa}\,(1.006 + 1.86\,W_{RA})\,(T_{RA} - T_{SA})\,u` with
        :math:`\dot m_{sa}` = :data:`SUPPLY_AIR_KGS` (paper eq. 5 numerator).
    """
    w = psy.humidity_ratio(np.asarray(t_ra_c, float), np.asarray(rh_ra_pct, float), np.asarray(p_pa, float))
    cp = psy.CP_DRY_AIR_KJ_PER_KGK + psy.CP_VAPOR_KJ_PER_KGK * w
    return SUPPLY_AIR_KGS * cp * (np.asarray(t_ra_c, float) - np.asarray(t_sa_c, float)) * np.asarray(fan_on, float)


def building_load_kw(q_req_kw, scale: float = BUILDING_SCALE, shr: float = 1.0):
    """Building load from the reference floor's, scaled by the coil-capacity ratio [kW].

    Parameters
    ----------
    q_req_kw : array or Series
        Reference-floor load [kW] (``q_req_kw`` of :meth:`ZoneLoadModel.predict`: sensible).
    scale : float
        Total rated coil capacity over the reference coil's [-]; 5 in the paper (§4.1).
    shr : float
        Sensible heat ratio to divide by [-]: 1 keeps the sensible load,
        :data:`~tescharge.surrogates.data.SHR` (0.8) gives the total coil duty of paper eq. 5.
    """
    if scale <= 0 or not (0 < shr <= 1):
        raise InputError(f"scale must be > 0 and shr in (0, 1], got scale={scale}, shr={shr}")
    return q_req_kw * (scale / shr)


# ---------------------------------------------------------------------------
# R_AHU regressors
# ---------------------------------------------------------------------------
R_AHU_TERMS = ("startup", "startup_slow", "hours_on", "t_oa", "solar", "gains")
"""Regressors available to ``ln R_AHU`` (see :func:`r_ahu_features`)."""


def _seconds(index) -> np.ndarray:
    """Seconds since the first sample (independent of the index's time resolution)."""
    index = pd.DatetimeIndex(index)
    if len(index) == 0:
        return np.zeros(0)
    return np.asarray((index - index[0]).total_seconds(), float)


def hours_since_start(index: pd.DatetimeIndex, fan_on) -> np.ndarray:
    """Hours since the current AHU run started, at the start of each step [h]; 0 when off."""
    fan = np.asarray(fan_on, float) > 0.5
    t = _seconds(index) / 3600.0
    start = np.where(fan & ~np.r_[False, fan[:-1]], t, np.nan)
    start = pd.Series(start).ffill().to_numpy()
    return np.where(fan, t - np.nan_to_num(start, nan=t[0] if len(t) else 0.0), 0.0)


def r_ahu_features(terms, index, fan_on, t_oa_c, solar_wm2, gain_fraction, startup_tau_h: float) -> np.ndarray:
    r"""Regressors of :math:`\ln R_{AHU}` (n, len(terms)), all O(1).

    ``startup`` :math:`e^{-\tau/\tau_s}`; ``startup_slow`` :math:`e^{-\tau/(4\tau_s)}`;
    ``hours_on`` :math:`\tau/10` h; ``t_oa`` :math:`(T_{oa} - 25)/5`;
    ``solar`` :math:`I/300`; ``gains`` :math:`\phi`. :math:`\tau` [h] is
    :func:`hours_since_start`, :math:`\tau_s` = ``startup_tau_h``.
    """
    tau = hours_since_start(index, fan_on)
    table = {
        "startup": lambda: np.exp(-tau / startup_tau_h),
        "startup_slow": lambda: np.exp(-tau / (4.0 * startup_tau_h)),
        "hours_on": lambda: tau / 10.0,
        "t_oa": lambda: (np.asarray(t_oa_c, float) - 25.0) / 5.0,
        "solar": lambda: np.asarray(solar_wm2, float) / 300.0,
        "gains": lambda: np.asarray(gain_fraction, float),
    }
    unknown = [t for t in terms if t not in table]
    if unknown:
        raise InputError(f"unknown R_AHU regressor(s) {unknown}; choose from {R_AHU_TERMS}")
    return np.stack([table[t]() for t in terms], axis=1) if terms else np.zeros((len(tau), 0))


# ---------------------------------------------------------------------------
# Physics: continuous model and its exact discretisation
# ---------------------------------------------------------------------------
def continuous_matrices(p: Mapping[str, float]):
    r"""Open-loop continuous model :math:`\dot x = A x + b_q Q + B_d d`.

    Parameters
    ----------
    p : mapping
        The :data:`PHYSICAL` parameters [J/K, K/W, m2, W].

    Returns
    -------
    a : ndarray (2, 2) [1/s]
    b_q : ndarray (2, 1) [K/(s W)]
        Effect of the removed heat ``Q`` [W] (negative on the room node).
    b_d : ndarray (2, 3)
        Effect of ``d`` = (T_oa [C], I [W/m2], phi [-]).
    """
    cr, ce = p["c_room_j_k"], p["c_env_j_k"]
    g_oe, g_er, g_or = 1.0 / p["r_oe_k_w"], 1.0 / p["r_er_k_w"], 1.0 / p["r_or_k_w"]
    a = np.array([[-(g_er + g_or) / cr, g_er / cr],
                  [g_er / ce, -(g_oe + g_er) / ce]])
    b_q = np.array([[-1.0 / cr], [0.0]])
    b_d = np.array([[g_or / cr, p["a_sol_room_m2"] / cr, p["g_room_w"] / cr],
                    [g_oe / ce, p["a_sol_env_m2"] / ce, p["g_env_w"] / ce]])
    return a, b_q, b_d


def zoh_discretise(a, b, step_s: float):
    r"""Exact zero-order-hold discretisation with the step-mean operators.

    Parameters
    ----------
    a : ndarray (n, n)
        Continuous state matrix [1/s].
    b : ndarray (n, m)
        Continuous input matrix.
    step_s : float
        Step [s]; inputs held constant over it.

    Returns
    -------
    ad, bd : ndarray (n, n), (n, m)
        :math:`x_{k+1} = A_d x_k + B_d w_k`.
    sx, sw : ndarray (n, n), (n, m)
        Step means :math:`\bar x_k = S_x x_k + S_w w_k` (already divided by the step).

    Notes
    -----
    One ``scipy.linalg.expm`` of the augmented matrix
    :math:`[[A, 0, B], [I, 0, 0], [0, 0, 0]]\,\Delta t` (Van Loan 1978).
    """
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    n, m = b.shape
    big = np.zeros((2 * n + m, 2 * n + m))
    big[:n, :n] = a
    big[:n, 2 * n:] = b
    big[n:2 * n, :n] = np.eye(n)
    e = expm(big * step_s)
    return e[:n, :n], e[:n, 2 * n:], e[n:2 * n, :n] / step_s, e[n:2 * n, 2 * n:] / step_s


def _phi_series(x, order: int):
    """phi_order(x) = sum_j x^j/(j+order)! for small |x| (order 1: (e^x-1)/x, order 2: (e^x-1-x)/x^2)."""
    from math import factorial

    return sum(x ** j / factorial(j + order) for j in range(12))


def zoh_discretise_2x2(a, b, step_s: float):
    r"""The same exact discretisation as :func:`zoh_discretise`, in closed form for two states.

    Vectorised over a stack: ``a`` (..., 2, 2), ``b`` (..., 2, m). Valid for a 2x2 ``a``
    whose off-diagonal product is positive (a Metzler matrix, as every RC network's):
    its eigenvalues are then real and distinct and the Sylvester formula
    :math:`f(A) = [f(\lambda_1)(A - \lambda_2 I) - f(\lambda_2)(A - \lambda_1 I)]/(\lambda_1 - \lambda_2)`
    is exact. Returns ``ad, bd, sx, sw`` as :func:`zoh_discretise` does.

    Notes
    -----
    With :math:`x = \lambda \Delta t`: :math:`A_d = f_0(A)`, :math:`f_0 = e^x`;
    :math:`B_d = \Delta t\, \varphi_1(A \Delta t) B`, :math:`\varphi_1(x) = (e^x - 1)/x`;
    :math:`S_x = \varphi_1(A\Delta t)`; :math:`S_w = \Delta t\, \varphi_2(A\Delta t) B`,
    :math:`\varphi_2(x) = (e^x - 1 - x)/x^2` (series for :math:`|x| < 10^{-2}`).
    The calibration uses it because it evaluates all the per-step closed loops at once;
    it agrees with the ``expm`` route to round-off (tested).
    """
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    h = float(step_s)
    a11, a12, a21, a22 = a[..., 0, 0], a[..., 0, 1], a[..., 1, 0], a[..., 1, 1]
    if np.any(a12 * a21 <= 0):
        raise InputError("zoh_discretise_2x2 needs a positive off-diagonal product (use zoh_discretise)")
    mid = 0.5 * (a11 + a22)
    s = np.sqrt((0.5 * (a11 - a22)) ** 2 + a12 * a21)
    lam2 = mid - s                                # the faster (more negative) eigenvalue
    lam1 = (a11 * a22 - a12 * a21) / lam2         # product = det, without cancellation
    x1, x2 = lam1 * h, lam2 * h

    def phi(x, order):
        small = np.abs(x) < 1e-2
        xs = np.where(small, 0.0, x)
        if order == 0:
            return np.exp(x)
        if order == 1:
            direct = np.expm1(xs) / np.where(small, 1.0, xs)
        else:
            direct = (np.expm1(xs) - xs) / np.where(small, 1.0, xs * xs)
        return np.where(small, _phi_series(x, order), direct)

    eye = np.eye(2)
    p1 = (a - lam2[..., None, None] * eye) / (lam1 - lam2)[..., None, None]   # projector on lam1
    p2 = (a - lam1[..., None, None] * eye) / (lam2 - lam1)[..., None, None]

    def f_of_a(order):
        return phi(x1, order)[..., None, None] * p1 + phi(x2, order)[..., None, None] * p2

    ad = f_of_a(0)
    f1 = f_of_a(1)
    f2 = f_of_a(2)
    return ad, h * (f1 @ b), f1, h * (f2 @ b)


@dataclass(frozen=True)
class OpenLoopMatrices:
    """Shaping mode: ``x(k+1) = A x(k) + B_q Q(k) + B_d d(k)``, ``T_room(k) = C x(k)``.

    ``x`` = (T_room, T_env) [C]; ``Q`` = heat the AHU removes [kW] (positive = cooling);
    ``d`` = (t_oa_c [C], solar_wm2 [W/m2], gain_fraction [-]) (:data:`OPEN_LOOP_INPUTS`).
    The step-mean room temperature (what the BAS and :meth:`ZoneLoadModel.predict`
    report) is ``C_mean x(k) + D_q_mean Q(k) + D_d_mean d(k)``.
    """

    step_s: float
    """Step [s]."""
    A: np.ndarray
    """(2, 2) [-]."""
    B_q: np.ndarray
    """(2, 1) [K/kW]."""
    B_d: np.ndarray
    """(2, 3) [K per input unit]."""
    C: np.ndarray
    """(1, 2): the room-air state [-]."""
    C_mean: np.ndarray
    """(1, 2) step-mean room temperature from the state [-]."""
    D_q_mean: np.ndarray
    """(1, 1) step-mean room temperature from Q [K/kW]."""
    D_d_mean: np.ndarray
    """(1, 3) step-mean room temperature from d."""
    inputs: tuple = OPEN_LOOP_INPUTS
    states: tuple = STATES


@dataclass(frozen=True)
class FixedModeMatrices:
    """Fixed mode: the closed loop with the setpoint given, one set per step ``k``.

    ``x(k+1) = A[k] x(k) + B[k] w(k)``; step means
    ``T_room(k) = C_t[k] x(k) + D_t[k] w(k)`` [C] and ``Q_req(k) = C_q[k] x(k) + D_q[k] w(k)``
    [kW], with ``w`` = (t_set_c, t_oa_c, solar_wm2, gain_fraction) (:data:`FIXED_INPUTS`).
    When ``fan_on`` is 0 the matrices are the open loop's and ``Q_req`` is 0.
    """

    step_s: float
    A: np.ndarray
    """(N, 2, 2) [-]."""
    B: np.ndarray
    """(N, 2, 4)."""
    C_t: np.ndarray
    """(N, 1, 2)."""
    D_t: np.ndarray
    """(N, 1, 4)."""
    C_q: np.ndarray
    """(N, 1, 2) [kW/K]."""
    D_q: np.ndarray
    """(N, 1, 4) [kW per input unit]."""
    r_ahu_k_w: np.ndarray
    """(N,) virtual resistance [K/W] (inf when the AHU is off)."""
    w: np.ndarray
    """(N, 4) the inputs of the frame the matrices were built for."""
    inputs: tuple = FIXED_INPUTS
    states: tuple = STATES


# ---------------------------------------------------------------------------
# The surrogate
# ---------------------------------------------------------------------------
def _check_frame(frame, columns, what: str, step_s: float):
    """Refuse what the model cannot use: a non-frame, missing/truth columns, NaN, irregular steps."""
    if not isinstance(frame, pd.DataFrame):
        raise InputTypeError(f"{what}: expected a pandas DataFrame with a DatetimeIndex, got {type(frame).__name__}")
    require_columns(frame, columns, what)
    if not isinstance(frame.index, pd.DatetimeIndex):
        raise InputError(f"{what}: the frame needs a DatetimeIndex")
    if len(frame) < 2:
        raise InputError(f"{what}: need at least two steps, got {len(frame)}")
    d = np.diff(_seconds(frame.index))
    if not np.allclose(d, step_s, rtol=0, atol=1e-6):
        bad = frame.index[1:][~np.isclose(d, step_s, rtol=0, atol=1e-6)][:3]
        raise InputError(f"{what}: index must be regular at {step_s:g} s (consecutive, no gaps); "
                         f"first irregular steps at {list(bad)}")
    vals = frame.loc[:, list(columns)].to_numpy(float)
    if not np.isfinite(vals).all():
        cols = [c for c in columns if not np.isfinite(frame[c].to_numpy(float)).all()]
        raise InputError(f"{what}: non-finite values in {cols}")
    fan = frame["fan_on"].to_numpy(float)
    if not np.isin(fan, (0.0, 1.0)).all():
        raise InputError(f"{what}: fan_on must be 0 or 1")


class ZoneLoadModel(Surrogate):
    r"""4R2C zone load model of the reference floor (paper §3.3).

    Parameters
    ----------
    step_s : float
        Model step [s]; must match the frame's index (BAS trend: 300 s).
    weight_t, weight_q : float
        Weights of the two normalised residual blocks [-]: room temperature
        on every step (the night free-float identifies the capacities) and
        removed heat on the operating steps. Each block is divided by the
        standard deviation of its measured series and by the square root of its
        length, so the sum of squares is ``weight_t (1 - R2_T) + weight_q (1 - R2_Q)``
        (twice scipy's ``cost``) and neither output wins by sheer count. Default 1 and 1:
        both outputs matter equally to the NLP (the room state enters the coil limit,
        the heat its duty).
    r_ahu_terms : tuple of str
        Three regressors of ``ln R_AHU`` (the coefficients ``b1, b2, c``); see
        :func:`r_ahu_features`. Default: schedule only (start-up, slow start-up,
        hours on), which keeps the model monotone in the heat inputs.
    startup_tau_h : float
        Time constant of the start-up regressor [h].
    max_nfev : int
        Evaluation budget of ``scipy.optimize.least_squares``.
    saturated_valve_pct : float or None
        Steps with the coil valve at or above this opening [%] are left out of both residual
        blocks (the simulation still runs through them): a saturated coil delivers what its water
        allows, so its duty is a lower bound of the load and the room it leaves is warmer than the
        model's controlled room (:data:`~tescharge.surrogates.data.SATURATED_VALVE_PCT`). ``None``
        keeps every step; a frame without ``valve_pct`` keeps every step too (``fit_info_`` says
        which).
    zoh_method : {"expm", "closed_form"}
        How :meth:`discrete_matrices`, :meth:`simulate` and :meth:`predict` evaluate the
        exact discretisation: the closed form of the two-state matrix exponential
        (:func:`zoh_discretise_2x2`, vectorised, default) or ``scipy.linalg.expm`` of the
        augmented matrix (:func:`zoh_discretise`). Both give the same matrices to
        round-off (tested); the closed form predicts a day in about half the time. The calibration always uses the closed form (it re-discretises every
        distinct closed loop at every function evaluation).

    Attributes
    ----------
    params_ : dict
        Fitted :data:`PHYSICAL` parameters [SI units in their names].
    r_ahu_coef_ : dict
        ``a, b1, b2, c`` of ``ln R_AHU`` [ln(K/W), -].
    input_bounds_ : dict
        Training envelope of the inputs.
    fit_info_ : dict
        Optimiser status, cost, evaluations, fit time [s], training metrics.
    """

    _params: ClassVar[tuple[str, ...]] = ("step_s", "weight_t", "weight_q", "r_ahu_terms", "startup_tau_h",
                                          "max_nfev", "zoh_method", "saturated_valve_pct")
    _fitted: ClassVar[tuple[str, ...]] = ("params_", "r_ahu_coef_", "input_bounds_", "fit_info_")

    def __init__(self, step_s: float = 300.0, weight_t: float = 1.0, weight_q: float = 1.0,
                 r_ahu_terms=("startup", "startup_slow", "hours_on"), startup_tau_h: float = 0.25,
                 max_nfev: int = 300, zoh_method: str = "closed_form",
                 saturated_valve_pct: float | None = SATURATED_VALVE_PCT):
        self.step_s = step_s
        self.weight_t = weight_t
        self.weight_q = weight_q
        self.r_ahu_terms = tuple(r_ahu_terms)
        self.startup_tau_h = startup_tau_h
        self.max_nfev = max_nfev
        if zoh_method not in ("expm", "closed_form"):
            raise InputError(f"zoh_method must be 'expm' or 'closed_form', got {zoh_method!r}")
        self.zoh_method = zoh_method
        self.saturated_valve_pct = saturated_valve_pct

    # -- inputs ---------------------------------------------------------------
    def inputs(self, frame: pd.DataFrame) -> pd.DataFrame:
        """The model's inputs from a BAS frame: ``t_set_c, fan_on, t_oa_c, solar_wm2, gain_fraction``
        and the ``ln R_AHU`` regressors ``f_<term>``."""
        _check_frame(frame, INPUT_COLUMNS, f"{type(self).__name__}.inputs", self.step_s)
        fan = frame["fan_on"].to_numpy(float)
        sol = facade_solar_wm2(frame)
        phi = office_gain_fraction(frame.index, fan)
        out = pd.DataFrame({"t_set_c": frame["t_set_c"].to_numpy(float), "fan_on": fan,
                            "t_oa_c": frame["t_oa_c"].to_numpy(float), "solar_wm2": sol,
                            "gain_fraction": phi}, index=frame.index)
        f = r_ahu_features(self.r_ahu_terms, frame.index, fan, out["t_oa_c"], sol, phi, self.startup_tau_h)
        for j, t in enumerate(self.r_ahu_terms):
            out[f"f_{t}"] = f[:, j]
        return out

    # -- core simulation (parameters explicit, used by fit and by the fitted model) ----------------
    def _prepare(self, inp: pd.DataFrame) -> dict:
        """Parameter-free part of the per-step structure: the distinct (fan, regressor) rows."""
        fan = inp["fan_on"].to_numpy() > 0.5
        f = inp[[f"f_{t}" for t in self.r_ahu_terms]].to_numpy(float)
        f = np.where(fan[:, None], f, 0.0)
        rows, inv = np.unique(np.column_stack([fan, f]), axis=0, return_inverse=True)
        return {"rows": rows, "inv": inv.ravel(), "w": self._w(inp), "inp": inp}

    def _matrices(self, p, coef, inp, method: str = "closed_form"):
        """Per-step fixed-mode matrices, in SI (Q in W), for the input frame ``inp``
        (or its :meth:`_prepare` dict).

        ``R_AHU`` takes one value per distinct regressor row (one per time since start for the
        default schedule regressors), so each distinct closed loop is discretised once.
        """
        prep = inp if isinstance(inp, dict) else self._prepare(inp)
        rows, inv = prep["rows"], prep["inv"]
        a, b_q, b_d = continuous_matrices(p)
        on_u = rows[:, 0] > 0.5
        r_u = np.where(on_u, np.exp(coef[0] + rows[:, 1:] @ np.asarray(coef[1:], float)), np.inf)
        k_u = np.where(on_u, 1.0 / np.where(on_u, r_u, 1.0), 0.0)
        e1 = np.array([[1.0, 0.0]])
        a_u = a[None] + k_u[:, None, None] * (b_q @ e1)[None]
        b_u = np.concatenate([-k_u[:, None, None] * b_q[None], np.broadcast_to(b_d, (len(k_u),) + b_d.shape)],
                             axis=2)
        if method == "closed_form":
            ad_u, bd_u, sx_u, sw_u = zoh_discretise_2x2(a_u, b_u, self.step_s)
        elif method == "expm":
            out = [zoh_discretise(a_u[j], b_u[j], self.step_s) for j in range(len(k_u))]
            ad_u, bd_u, sx_u, sw_u = (np.stack([o[i] for o in out]) for i in range(4))
        else:
            raise InputError(f"unknown discretisation method {method!r}: 'expm' or 'closed_form'")
        # Step means: T_room = e1 (sx x + sw w);  Q = k (T_room - T_set).
        e_set = np.zeros((1, 4))
        e_set[0, 0] = 1.0
        c_t_u = sx_u[:, :1, :]
        d_t_u = sw_u[:, :1, :]
        c_q_u = k_u[:, None, None] * c_t_u
        d_q_u = k_u[:, None, None] * (d_t_u - e_set[None])
        return (ad_u[inv], bd_u[inv], c_t_u[inv], d_t_u[inv], c_q_u[inv], d_q_u[inv], r_u[inv])

    @staticmethod
    def _w(inp: pd.DataFrame) -> np.ndarray:
        return inp[list(FIXED_INPUTS)].to_numpy(float)

    def _x0(self, p, inp: pd.DataFrame, t_room0: float) -> np.ndarray:
        r"""Initial state: room at ``t_room0``; envelope such that the free-floating room node is in
        balance at the first step (:math:`\dot T_r = 0` with :math:`Q = 0`), clipped to within
        10 K of the room and outdoor temperatures."""
        first = {c: float(np.asarray(inp[c])[0]) for c in ("t_oa_c", "solar_wm2", "gain_fraction")}
        t_oa = first["t_oa_c"]
        gains = p["a_sol_room_m2"] * first["solar_wm2"] + p["g_room_w"] * first["gain_fraction"]
        t_e = t_room0 - p["r_er_k_w"] * ((t_oa - t_room0) / p["r_or_k_w"] + gains)
        lo, hi = min(t_oa, t_room0) - 10.0, max(t_oa, t_room0) + 10.0
        return np.array([t_room0, float(np.clip(t_e, lo, hi))])

    @staticmethod
    def _recursion(ad, bd, c_t, d_t, c_q, d_q, w, x0):
        """x(k+1) = A_k x(k) + B_k w(k); step means of T_room and Q (same units as the matrices)."""
        n = len(w)
        drive = np.einsum("kij,kj->ki", bd, w)
        x = np.empty((n + 1, 2))
        x[0] = x0
        a = ad.reshape(n, 4).tolist()
        dv = drive.tolist()
        x0_, x1_ = float(x0[0]), float(x0[1])
        for i in range(n):
            ai = a[i]
            di = dv[i]
            x0_, x1_ = ai[0] * x0_ + ai[1] * x1_ + di[0], ai[2] * x0_ + ai[3] * x1_ + di[1]
            x[i + 1, 0] = x0_
            x[i + 1, 1] = x1_
        xs = x[:-1]
        t = np.einsum("kj,kj->k", c_t[:, 0, :], xs) + np.einsum("kj,kj->k", d_t[:, 0, :], w)
        q = np.einsum("kj,kj->k", c_q[:, 0, :], xs) + np.einsum("kj,kj->k", d_q[:, 0, :], w)
        return x, t, q

    def _run(self, p, coef, prep, t_room0):
        ad, bd, c_t, d_t, c_q, d_q, r = self._matrices(p, coef, prep)
        w = prep["w"]
        x, t, q = self._recursion(ad, bd, c_t, d_t, c_q, d_q, w, self._x0(p, prep["x0_inputs"], t_room0))
        return x, t, q / 1e3, r

    # -- fit --------------------------------------------------------------------
    def _unpack(self, theta):
        p = {name: float(np.exp(v)) for name, v in zip(PHYSICAL, theta[:len(PHYSICAL)])}
        return p, np.asarray(theta[len(PHYSICAL):], float)

    def fit(self, frame: pd.DataFrame, y=None):
        """Calibrate on a BAS frame (the ``zone_load`` training split): least squares on both outputs.

        Parameters
        ----------
        frame : DataFrame
            Consecutive steps of :data:`FIT_COLUMNS` (BAS points only); the
            simulation runs over the whole frame, across nights and weekends.

        Returns
        -------
        self
        """
        what = f"{type(self).__name__}.fit"
        _check_frame(frame, FIT_COLUMNS, what, self.step_s)
        if len(self.r_ahu_terms) != 3:
            raise InputError(f"{what}: r_ahu_terms must name three regressors (b1, b2, c), got {self.r_ahu_terms}")
        t0 = time.perf_counter()
        inp = self.inputs(frame)
        on = inp["fan_on"].to_numpy() > 0.5
        if on.sum() < 12:
            raise InputError(f"{what}: fewer than 12 operating steps to calibrate the load on")
        t_meas = frame["t_ra_c"].to_numpy(float)
        q_meas = measured_sensible_load_kw(frame["t_ra_c"], frame["t_sa_c"], frame["rh_ra_pct"],
                                           frame["p_oa_pa"], frame["fan_on"])
        sat = (np.zeros(len(frame), bool) if self.saturated_valve_pct is None
               else saturated_mask(frame, self.saturated_valve_pct))
        keep_t, keep_q = ~sat, on & ~sat
        if keep_q.sum() < 12:
            raise InputError(f"{what}: fewer than 12 operating steps with the coil valve below "
                             f"{self.saturated_valve_pct:g} % to calibrate the load on")
        s_t = float(np.std(t_meas[keep_t])) * np.sqrt(keep_t.sum()) / np.sqrt(self.weight_t)
        s_q = float(np.std(q_meas[keep_q])) * np.sqrt(keep_q.sum()) / np.sqrt(self.weight_q)
        prep = self._prepare(inp)
        prep["x0_inputs"] = {c: inp[c].to_numpy()[:1] for c in ("t_oa_c", "solar_wm2", "gain_fraction")}

        def residuals(theta):
            p, coef = self._unpack(theta)
            _, t, q, _ = self._run(p, coef, prep, t_meas[0])
            return np.concatenate([(t[keep_t] - t_meas[keep_t]) / s_t, (q[keep_q] - q_meas[keep_q]) / s_q])

        lo = [np.log(PHYSICAL_BOUNDS[k][0]) for k in PHYSICAL] + [LOG_R_AHU_BOUNDS[0]] + [-COEF_BOUND] * 3
        hi = [np.log(PHYSICAL_BOUNDS[k][1]) for k in PHYSICAL] + [LOG_R_AHU_BOUNDS[1]] + [COEF_BOUND] * 3
        x0 = [np.log(PHYSICAL_BOUNDS[k][2]) for k in PHYSICAL] + [np.log(1e-5), 0.0, 0.0, 0.0]
        sol = least_squares(residuals, x0, bounds=(lo, hi), method="trf", x_scale="jac",
                            max_nfev=self.max_nfev, xtol=1e-10, ftol=1e-10, gtol=1e-10)
        p, coef = self._unpack(sol.x)
        self.params_ = p
        self.r_ahu_coef_ = {"a": float(coef[0]), "b1": float(coef[1]), "b2": float(coef[2]), "c": float(coef[3])}
        _, t, q, r = self._run(p, coef, prep, t_meas[0])
        at_bound = [name for name, v, low, high in zip(list(PHYSICAL) + ["a", "b1", "b2", "c"], sol.x, lo, hi)
                    if min(v - low, high - v) < 1e-6 * max(1.0, abs(v))]
        self.fit_info_ = {
            "success": bool(sol.success), "status": int(sol.status), "message": str(sol.message),
            "cost": float(sol.cost), "nfev": int(sol.nfev), "njev": int(sol.njev or 0),
            "fit_s": time.perf_counter() - t0, "n_steps": int(len(frame)), "n_operating": int(on.sum()),
            "n_saturated_left_out": int(sat.sum()), "valve_known": "valve_pct" in frame.columns,
            "at_bound": at_bound,
            "train_room_all": guideline14(t_meas, t),
            "train_room_operating": guideline14(t_meas[on], t[on]),
            "train_load_operating": guideline14(q_meas[on], q[on]),
            "r_ahu_range_k_w": [float(np.min(r[on])), float(np.max(r[on]))],
        }
        cols = list(INPUT_COLUMNS)
        self.input_bounds_ = bounds_of(frame, cols) | bounds_of(inp, ["solar_wm2", "gain_fraction"])
        return self

    # -- the fitted model ---------------------------------------------------------
    def _coef(self):
        c = self.r_ahu_coef_
        return np.array([c["a"], c["b1"], c["b2"], c["c"]])

    def discrete_matrices(self, step_s: float | None = None, frame: pd.DataFrame | None = None):
        """What the NLP embeds: the open-loop (shaping) matrices and, with a frame, the fixed mode's.

        Parameters
        ----------
        step_s : float, optional
            Step [s]; default the model's. The fixed mode needs the model's step
            (its regressors are built on it).
        frame : DataFrame, optional
            A BAS/forecast frame of :data:`INPUT_COLUMNS`; gives the schedule that
            sets ``R_AHU`` per step and the inputs ``w``.

        Returns
        -------
        OpenLoopMatrices, or (OpenLoopMatrices, FixedModeMatrices) when ``frame`` is given.
        """
        self._check_fitted()
        step = float(self.step_s if step_s is None else step_s)
        a, b_q, b_d = continuous_matrices(self.params_)
        disc = zoh_discretise if self.zoh_method == "expm" else zoh_discretise_2x2
        ad, bd, sx, sw = disc(a, np.hstack([b_q * 1e3, b_d]), step)  # Q in kW
        ol = OpenLoopMatrices(step_s=step, A=ad, B_q=bd[:, :1], B_d=bd[:, 1:], C=np.array([[1.0, 0.0]]),
                              C_mean=sx[:1, :], D_q_mean=sw[:1, :1], D_d_mean=sw[:1, 1:])
        if frame is None:
            return ol
        if step != float(self.step_s):
            raise InputError(f"fixed-mode matrices need the model's step {self.step_s} s, got {step}")
        inp = self.inputs(frame)
        adk, bdk, c_t, d_t, c_q, d_q, r = self._matrices(self.params_, self._coef(), inp, self.zoh_method)
        fixed = FixedModeMatrices(step_s=step, A=adk, B=bdk, C_t=c_t, D_t=d_t, C_q=c_q / 1e3, D_q=d_q / 1e3,
                                  r_ahu_k_w=r, w=self._w(inp))
        return ol, fixed

    def _initial_room(self, frame, x0, t_room0):
        if x0 is not None:
            return None, np.asarray(x0, float)
        if t_room0 is None:
            if "t_ra_c" not in frame.columns or not np.isfinite(frame["t_ra_c"].iloc[0]):
                raise InputError("give t_room0 [C] or x0, or a frame whose first t_ra_c is finite")
            t_room0 = float(frame["t_ra_c"].iloc[0])
        return float(t_room0), None

    def simulate(self, frame: pd.DataFrame, x0=None, t_room0: float | None = None) -> pd.DataFrame:
        """Fixed-mode simulation over a frame (setpoint and schedule given).

        Parameters
        ----------
        frame : DataFrame
            Consecutive steps of :data:`INPUT_COLUMNS` (and ``t_ra_c`` for the default start).
        x0 : array (2,), optional
            Initial state (T_room, T_env) [C].
        t_room0 : float, optional
            Initial room temperature [C] if ``x0`` is not given; default the frame's first
            ``t_ra_c``. The envelope starts where the free-floating room node is in balance.

        Returns
        -------
        DataFrame
            ``t_room_c`` (step mean) [C], ``q_req_kw`` (step mean, sensible) [kW],
            ``t_room_state_c``, ``t_env_c`` (states at the step start) [C], ``r_ahu_k_w`` [K/W].
        """
        self._check_fitted()
        inp = self.inputs(frame)
        t_room0, x0 = self._initial_room(frame, x0, t_room0)
        _, fixed = self.discrete_matrices(frame=frame)
        if x0 is None:
            x0 = self._x0(self.params_, inp, t_room0)
        x, t, q = self._recursion(fixed.A, fixed.B, fixed.C_t, fixed.D_t, fixed.C_q, fixed.D_q, fixed.w, x0)
        return pd.DataFrame({"t_room_c": t, "q_req_kw": q, "t_room_state_c": x[:-1, 0], "t_env_c": x[:-1, 1],
                             "r_ahu_k_w": fixed.r_ahu_k_w}, index=frame.index)

    def predict(self, frame, x0=None, t_room0: float | None = None, index=None) -> pd.DataFrame:
        """Room temperature and required (sensible) heat, ``t_room_c`` [C] and ``q_req_kw`` [kW].

        ``frame`` is a DataFrame, or a mapping / structured numpy array of the
        :data:`INPUT_COLUMNS` with ``index`` (the times) given separately.
        """
        if not isinstance(frame, pd.DataFrame):
            if index is None:
                raise InputError("predict: a non-DataFrame input needs index= (the sample times)")
            if isinstance(frame, np.ndarray) and frame.dtype.names:
                frame = {n: frame[n] for n in frame.dtype.names}
            frame = pd.DataFrame(dict(frame), index=pd.DatetimeIndex(index))
        return self.simulate(frame, x0=x0, t_room0=t_room0)[["t_room_c", "q_req_kw"]]

    def casadi_function(self, step_s: float | None = None):
        """What the day-ahead problem embeds of this model, one step of :meth:`discrete_matrices`' open-loop form as
        ``casadi.Function("zone_step", [x, q_kw, d], [x_next, t_room_c])``: the states ``x`` = (room, envelope) [°C],
        the heat the AHU removes ``q_kw`` [kW], the disturbances ``d`` (:class:`OpenLoopMatrices`) to the next
        states [°C] and the step-mean room temperature [°C].

        Parameters
        ----------
        step_s : float, optional
            Step [s]; default the model's.
        """
        import casadi as ca

        ol = self.discrete_matrices(step_s)
        x = ca.MX.sym("x", 2)
        q = ca.MX.sym("q_kw")
        d = ca.MX.sym("d", 3)
        x_next = ca.mtimes(ca.DM(ol.A), x) + ca.mtimes(ca.DM(ol.B_q), q) + ca.mtimes(ca.DM(ol.B_d), d)
        t_mean = ca.mtimes(ca.DM(ol.C_mean), x) + ca.mtimes(ca.DM(ol.D_q_mean), q) + ca.mtimes(ca.DM(ol.D_d_mean), d)
        return ca.Function("zone_step", [x, q, d], [x_next, t_mean], ["x", "q_kw", "d"], ["x_next", "t_room_c"])

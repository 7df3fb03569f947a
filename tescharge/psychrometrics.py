r"""Moist-air properties for numpy and CasADi alike (paper eqs. 1-4).

Every function here is a pure function of its arguments. It accepts Python
floats, numpy arrays (broadcast against each other) and CasADi ``SX``/``MX``/
``DM`` expressions, and returns the same kind: a float or numpy scalar for
scalar input, an array of the broadcast shape for arrays, a CasADi expression
of the same type for CasADi input. The math backend (``numpy`` or ``casadi``)
is picked once per call by an ``isinstance`` test on the arguments. Nothing
branches in Python on a value; where a case split is needed the backend's
``where``/``if_else``, ``fmin`` and ``fmax`` are used, so every function can be
differentiated symbolically and embedded in the day-ahead NLP.

Relations (DESIGN.md section 3)
-------------------------------
Temperatures :math:`T` in degrees Celsius, pressures in pascal. The paper's
eqs. 1-4 [1]_ give the dew point, absolute humidity, vapour pressure and
saturation vapour pressure; humidity ratio and enthalpy are the standard
ASHRAE relations [4]_ the paper's coil model uses; the effective specific heat
of the coil's enthalpy potential (:func:`effective_specific_heat_kj_per_kgk`) is
Braun, Klein & Mitchell's [5]_.

* Dew point, Magnus-Tetens with :math:`a = 17.27`, :math:`b = 237.7` (paper
  eq. 1),

  .. math:: \gamma = \ln(\mathrm{RH}/100) + \frac{a T}{b + T}, \qquad
            T_d = \frac{b\,\gamma}{a - \gamma}.

* Absolute humidity :math:`\mathrm{AH} = 216.7\, e_{\mathrm{hPa}}/(T + 273.15)`
  [g/m³] (paper eq. 2, printed there as :math:`217\,e/T` with T in kelvin).
* Vapour pressure :math:`e = \mathrm{RH}/100 \cdot e_s(T)` (paper eq. 3).
* Saturation vapour pressure over liquid water, Magnus form with the
  Bolton (1980) [2]_ constants (paper eq. 4, whose prefactor is printed as
  6.12 hPa; 6.112 hPa = 611.2 Pa is Bolton's value and DESIGN.md's),

  .. math:: e_s(T) = 611.2 \exp\left(\frac{17.67\,T}{T + 243.5}\right).

* Humidity ratio :math:`W = 0.621945\, e/(P - e)` [kg/kg dry air]
  (ASHRAE Fundamentals 2017, ch. 1, eq. 20).
* Enthalpy :math:`h = 1.006\,T + W (2501 + 1.86\,T)` [kJ/kg dry air]
  (ASHRAE Fundamentals 2017, ch. 1, eq. 30), and the saturated-air enthalpy
  :math:`h_s(T) = h(T, W_s(T))` with :math:`W_s(T) = 0.621945\,e_s/(P - e_s)`.

Two Magnus fits meet here, as in the paper: eq. 1 (17.27/237.7) for the dew
point from (T, RH), and the Bolton fit (17.67/243.5) for :math:`e_s`.
:func:`dew_point_from_humidity_ratio_c` inverts the latter exactly (so that
:math:`W_s(T_d) = W`); the two dew points differ by at most 0.11 K for
T = 0...45 °C, RH = 10...100 % (zero at saturation).

Validity
--------
The Magnus forms are fits over liquid water, good to a few tenths of a percent
in :math:`e_s` for roughly -40...50 °C (Alduchov & Eskridge 1996 [3]_ quote
-40...50 °C for this family of constants). Below 0 °C they describe
supercooled water, not ice. Moist air is treated as an ideal-gas mixture
without the enhancement factor, so :math:`W_s` is about 0.5 % below the
ASHRAE Table 2 values at 5-25 °C. The inverse
:func:`saturation_temperature_from_enthalpy_c` is tuned for -20...60 °C at
pressures near 101.325 kPa.

References
----------
.. [1] Oh, Kim & Kim (2026), "Determining optimal thermal energy storage
   charging temperature for cooling using integrated building and coil
   modeling", arXiv:2601.10976, eqs. 1-4 and section 3.
.. [2] Bolton, D. (1980), "The computation of equivalent potential
   temperature", Mon. Wea. Rev. 108, 1046-1053.
.. [3] Alduchov, O. A. and Eskridge, R. E. (1996), "Improved Magnus form
   approximation of saturation vapor pressure", J. Appl. Meteor. 35, 601-609.
.. [4] ASHRAE (2017), Handbook - Fundamentals, ch. 1 "Psychrometrics".
.. [5] Braun, J. E., Klein, S. A. and Mitchell, J. W. (1989), "Effectiveness
   models for cooling towers and cooling coils", ASHRAE Trans. 95(2).
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import casadi
import numpy as np

__all__ = [
    "P_ATM_PA",
    "CP_DRY_AIR_KJ_PER_KGK",
    "CP_VAPOR_KJ_PER_KGK",
    "H_FG_0C_KJ_PER_KG",
    "CP_WATER_KJ_PER_KGK",
    "WATER_DENSITY_KG_M3",
    "AIR_DENSITY_KG_M3",
    "MW_RATIO",
    "R_DRY_AIR_J_PER_KGK",
    "CPM_BLEND_HALF_WIDTH_K",
    "SATURATION_TEMPERATURE_CASADI_NEWTON_STEPS",
    "saturation_vapor_pressure_pa",
    "vapor_pressure_pa",
    "vapor_pressure_from_humidity_ratio_pa",
    "dew_point_c",
    "dew_point_from_humidity_ratio_c",
    "absolute_humidity_gm3",
    "humidity_ratio",
    "humidity_ratio_from_vapor_pressure",
    "saturation_humidity_ratio",
    "relative_humidity_pct",
    "enthalpy_kj_per_kg",
    "saturated_enthalpy_kj_per_kg",
    "saturated_enthalpy_slope_kj_per_kgk",
    "effective_specific_heat_kj_per_kgk",
    "saturation_temperature_from_enthalpy_c",
    "moist_air_density_kg_m3",
]

# --------------------------------------------------------------------------
# Constants (units in the names)
# --------------------------------------------------------------------------
P_ATM_PA = 101325.0
"""Standard atmospheric pressure [Pa]."""
CP_DRY_AIR_KJ_PER_KGK = 1.006
"""Specific heat of dry air [kJ/(kg K)] (ASHRAE Fundamentals 2017 ch. 1 eq. 30)."""
CP_VAPOR_KJ_PER_KGK = 1.86
"""Specific heat of water vapour [kJ/(kg K)]."""
H_FG_0C_KJ_PER_KG = 2501.0
"""Latent heat of vaporisation of water at 0 °C [kJ/kg]."""
CP_WATER_KJ_PER_KGK = 4.186
"""Specific heat of liquid water [kJ/(kg K)] (the one value of the package: plant, tank and submodels)."""
WATER_DENSITY_KG_M3 = 999.7
"""Density of chilled water at about 10 °C [kg/m3]."""
AIR_DENSITY_KG_M3 = 1.2
"""Standard air density, which turns rated volume flows into mass flows [kg/m3]."""
MW_RATIO = 0.621945
"""Ratio of the molar masses of water and dry air, M_w/M_da [-]."""
R_DRY_AIR_J_PER_KGK = 287.042
"""Specific gas constant of dry air [J/(kg K)] (ASHRAE Fundamentals 2017)."""
CPM_BLEND_HALF_WIDTH_K = 0.05
"""Half-width of the band :math:`|T_a - T_w|` < this [K] where
:func:`effective_specific_heat_kj_per_kgk` switches to its limit form."""
SATURATION_TEMPERATURE_CASADI_NEWTON_STEPS = 4
"""Newton steps unrolled by :func:`saturation_temperature_from_enthalpy_c`
for CasADi input."""

_T0_K = 273.15
# Saturation vapour pressure (Bolton 1980), paper eq. 4.
_ES0_PA = 611.2
_ES_A = 17.67
_ES_B_C = 243.5
# e_s = exp(_ES_LN0 - _ES_AB / (T + _ES_B_C)): the same relation with the
# constants folded (17.67 T/(T+243.5) = 17.67 - 17.67*243.5/(T+243.5)), so that
# it costs four array operations instead of five.
_ES_AB = _ES_A * _ES_B_C
_ES_LN0 = math.log(_ES0_PA) + _ES_A
# Dew point, Magnus-Tetens (paper eq. 1).
_DEW_A = 17.27
_DEW_B_C = 237.7
# Absolute humidity constant: M_w/R_u * 100 Pa/hPa [g K/(m^3 hPa)].
_AH_G_K_PER_M3_HPA = 216.7

# Newton iteration of the inverse of h_s (numpy path). Near the root the
# error after a step is C * step**2 with C = max |h_s''/(2 h_s')| <= 0.047/K
# (-40...70 °C, 80-110 kPa), so a last step below 1e-5 K leaves < 5e-12 K.
_NUMPY_NEWTON_STEP_TOL_K = 1e-5
_NUMPY_NEWTON_MAX_ITER = 30

# Initial guess of T_s(h) for the inverse of h_s: degree-7 polynomial in
# x = ln(h + 40), least squares reweighted towards minimax, fitted on
# T = -20...60 °C at 101.325 kPa; max error 0.0061 K there. The guess is
# clipped to [-40, 70] °C so that it stays sane outside the fit range.
_TS_GUESS_SHIFT_KJ_PER_KG = 40.0
_TS_GUESS_COEF = (  # highest power first
    0.056963427401405725,
    -1.9816977759047585,
    29.12417047769702,
    -233.8016696970569,
    1103.4262196364703,
    -3048.995738208134,
    4573.604133767627,
    -2913.0277478451985,
)
_TS_GUESS_MIN_C = -40.0
_TS_GUESS_MAX_C = 70.0

# --------------------------------------------------------------------------
# Backend selection
# --------------------------------------------------------------------------
_CASADI_TYPES = (casadi.SX, casadi.MX, casadi.DM)


def _np_where(cond, a, b):
    out = np.where(cond, a, b)
    return out[()] if out.ndim == 0 else out


_NP = SimpleNamespace(
    exp=np.exp,
    log=np.log,
    fabs=np.abs,
    fmin=np.fmin,
    fmax=np.fmax,
    where=_np_where,
    is_casadi=False,
)
_CA = SimpleNamespace(
    exp=casadi.exp,
    log=casadi.log,
    fabs=casadi.fabs,
    fmin=casadi.fmin,
    fmax=casadi.fmax,
    where=casadi.if_else,
    is_casadi=True,
)


def _backend(*args):
    """Return the math namespace for ``args``: CasADi if any is a CasADi type."""
    for a in args:
        if isinstance(a, _CASADI_TYPES):
            return _CA
    return _NP


def _num(x):
    """Turn lists/tuples into arrays (numpy path only); leave others as they are."""
    return np.asarray(x, dtype=float) if isinstance(x, (list, tuple)) else x


# --------------------------------------------------------------------------
# Kernels shared by several public functions (backend passed in)
# --------------------------------------------------------------------------
def _es(t_c, B):
    return B.exp(_ES_LN0 - _ES_AB / (t_c + _ES_B_C))


def _hsat_and_slope(t_c, p_pa, B):
    """Saturated enthalpy [kJ/kg] and its analytic temperature derivative."""
    x = t_c + _ES_B_C
    es = B.exp(_ES_LN0 - _ES_AB / x)
    d = p_pa - es
    ws = MW_RATIO * es / d
    h_lat = H_FG_0C_KJ_PER_KG + CP_VAPOR_KJ_PER_KGK * t_c
    h = CP_DRY_AIR_KJ_PER_KGK * t_c + ws * h_lat
    # dW_s/dT = 0.621945 P e_s'/(P - e_s)^2 = W_s P 17.67*243.5/(x^2 (P - e_s)),
    # slope = 1.006 + 1.86 W_s + h_lat dW_s/dT, factored to save array operations
    slope = CP_DRY_AIR_KJ_PER_KGK + ws * (
        CP_VAPOR_KJ_PER_KGK + h_lat * ((p_pa * _ES_AB) / (x * x * d)))
    return h, slope


# numpy initial guess of the inverse of h_s: a table of h_s(T) at 101.325 kPa
# every 0.02 K over -40...70 °C, read with np.interp (one call, cheaper than
# the polynomial on short arrays). Linear interpolation error is below 1e-5 K,
# so at 101.325 kPa one Newton step already satisfies the stopping test.
_TS_TABLE_T_C = np.linspace(-40.0, 70.0, 5501)
_TS_TABLE_H_KJ_PER_KG = _hsat_and_slope(_TS_TABLE_T_C, P_ATM_PA, _NP)[0]


# --------------------------------------------------------------------------
# Vapour pressure, dew point, humidity
# --------------------------------------------------------------------------
def saturation_vapor_pressure_pa(t_c):
    r"""Saturation vapour pressure over liquid water (Magnus/Bolton form).

    Parameters
    ----------
    t_c : numeric or CasADi expression
        Air temperature [°C].

    Returns
    -------
    e_s : same kind as input
        Saturation vapour pressure [Pa].

    Notes
    -----
    .. math:: e_s = 611.2 \exp\left(\frac{17.67\,T}{T + 243.5}\right)

    Within 0.28 % of the Hyland-Wexler formulation (ASHRAE) for 0-45 °C.

    References
    ----------
    .. [1] Bolton (1980), Mon. Wea. Rev. 108, eq. 10; Oh, Kim & Kim (2026), eq. 4.
    """
    B = _backend(t_c)
    if not B.is_casadi:
        t_c = _num(t_c)
    return _es(t_c, B)


def vapor_pressure_pa(t_c, rh_pct):
    r"""Partial pressure of water vapour from temperature and relative humidity.

    Parameters
    ----------
    t_c : numeric or CasADi expression
        Air temperature [°C].
    rh_pct : numeric or CasADi expression
        Relative humidity [%], 0-100.

    Returns
    -------
    e : same kind as input
        Vapour pressure [Pa].

    Notes
    -----
    .. math:: e = \frac{\mathrm{RH}}{100}\, e_s(T)
    """
    B = _backend(t_c, rh_pct)
    if not B.is_casadi:
        t_c, rh_pct = _num(t_c), _num(rh_pct)
    return 0.01 * rh_pct * _es(t_c, B)


def vapor_pressure_from_humidity_ratio_pa(w, p_pa=P_ATM_PA):
    r"""Vapour pressure from humidity ratio (inverse of the humidity-ratio relation).

    Parameters
    ----------
    w : numeric or CasADi expression
        Humidity ratio [kg water / kg dry air].
    p_pa : numeric or CasADi expression, default 101325
        Total (barometric) pressure [Pa].

    Returns
    -------
    e : same kind as input
        Vapour pressure [Pa].

    Notes
    -----
    .. math:: e = \frac{P\,W}{0.621945 + W}
    """
    if not _backend(w, p_pa).is_casadi:
        w, p_pa = _num(w), _num(p_pa)
    return p_pa * w / (MW_RATIO + w)


def dew_point_c(t_c, rh_pct):
    r"""Dew-point temperature, Magnus-Tetens (paper eq. 1).

    Parameters
    ----------
    t_c : numeric or CasADi expression
        Air temperature [°C].
    rh_pct : numeric or CasADi expression
        Relative humidity [%], > 0.

    Returns
    -------
    t_dp : same kind as input
        Dew-point temperature [°C].

    Notes
    -----
    With :math:`a = 17.27` and :math:`b = 237.7` °C,

    .. math:: \gamma = \ln\frac{\mathrm{RH}}{100} + \frac{a\,T}{b + T},
              \qquad T_d = \frac{b\,\gamma}{a - \gamma}.

    These are not the constants of :func:`saturation_vapor_pressure_pa`; the
    result differs from :func:`dew_point_from_humidity_ratio_c` of the same
    state by at most 0.11 K for T = 0-45 °C, RH = 10-100 %.

    References
    ----------
    .. [1] Oh, Kim & Kim (2026), eq. 1.
    """
    B = _backend(t_c, rh_pct)
    if not B.is_casadi:
        t_c, rh_pct = _num(t_c), _num(rh_pct)
    g = B.log(0.01 * rh_pct) + _DEW_A * t_c / (_DEW_B_C + t_c)
    return _DEW_B_C * g / (_DEW_A - g)


def dew_point_from_humidity_ratio_c(w, p_pa=P_ATM_PA):
    r"""Dew-point temperature from humidity ratio.

    The temperature at which saturated air has the humidity ratio ``w``:
    W -> vapour pressure -> inverse of the Magnus form of
    :func:`saturation_vapor_pressure_pa`, so that
    ``saturation_humidity_ratio(dew_point_from_humidity_ratio_c(w)) == w``.

    Parameters
    ----------
    w : numeric or CasADi expression
        Humidity ratio [kg water / kg dry air], > 0.
    p_pa : numeric or CasADi expression, default 101325
        Total pressure [Pa].

    Returns
    -------
    t_dp : same kind as input
        Dew-point temperature [°C].

    Notes
    -----
    .. math:: e = \frac{P\,W}{0.621945 + W}, \qquad
              \gamma = \ln\frac{e}{611.2}, \qquad
              T_d = \frac{243.5\,\gamma}{17.67 - \gamma}.
    """
    B = _backend(w, p_pa)
    if not B.is_casadi:
        w, p_pa = _num(w), _num(p_pa)
    e = p_pa * w / (MW_RATIO + w)
    g = B.log(e / _ES0_PA)
    return _ES_B_C * g / (_ES_A - g)


def absolute_humidity_gm3(t_c, rh_pct):
    r"""Absolute humidity (water vapour density).

    Parameters
    ----------
    t_c : numeric or CasADi expression
        Air temperature [°C].
    rh_pct : numeric or CasADi expression
        Relative humidity [%].

    Returns
    -------
    ah : same kind as input
        Absolute humidity [g/m³].

    Notes
    -----
    .. math:: \mathrm{AH} = \frac{216.7\; e\,[\mathrm{hPa}]}{T + 273.15}

    References
    ----------
    .. [1] Oh, Kim & Kim (2026), eq. 2.
    """
    B = _backend(t_c, rh_pct)
    if not B.is_casadi:
        t_c, rh_pct = _num(t_c), _num(rh_pct)
    e_hpa = 1e-4 * rh_pct * _es(t_c, B)
    return _AH_G_K_PER_M3_HPA * e_hpa / (t_c + _T0_K)


def humidity_ratio_from_vapor_pressure(e_pa, p_pa=P_ATM_PA):
    r"""Humidity ratio from vapour pressure (ASHRAE Fundamentals 2017 ch. 1 eq. 20).

    Parameters
    ----------
    e_pa : numeric or CasADi expression
        Vapour pressure [Pa].
    p_pa : numeric or CasADi expression, default 101325
        Total pressure [Pa].

    Returns
    -------
    w : same kind as input
        Humidity ratio [kg water / kg dry air].

    Notes
    -----
    .. math:: W = 0.621945\,\frac{e}{P - e}
    """
    if not _backend(e_pa, p_pa).is_casadi:
        e_pa, p_pa = _num(e_pa), _num(p_pa)
    return MW_RATIO * e_pa / (p_pa - e_pa)


def humidity_ratio(t_c, rh_pct, p_pa=P_ATM_PA):
    r"""Humidity ratio from temperature and relative humidity.

    Parameters
    ----------
    t_c : numeric or CasADi expression
        Air temperature [°C].
    rh_pct : numeric or CasADi expression
        Relative humidity [%].
    p_pa : numeric or CasADi expression, default 101325
        Total pressure [Pa].

    Returns
    -------
    w : same kind as input
        Humidity ratio [kg water / kg dry air].

    Notes
    -----
    .. math:: W = 0.621945\,\frac{e}{P - e}, \qquad e = \frac{\mathrm{RH}}{100} e_s(T)
    """
    B = _backend(t_c, rh_pct, p_pa)
    if not B.is_casadi:
        t_c, rh_pct, p_pa = _num(t_c), _num(rh_pct), _num(p_pa)
    e = 0.01 * rh_pct * _es(t_c, B)
    return MW_RATIO * e / (p_pa - e)


def saturation_humidity_ratio(t_c, p_pa=P_ATM_PA):
    r"""Humidity ratio of saturated air.

    Parameters
    ----------
    t_c : numeric or CasADi expression
        Air temperature [°C].
    p_pa : numeric or CasADi expression, default 101325
        Total pressure [Pa].

    Returns
    -------
    w_s : same kind as input
        Saturation humidity ratio [kg water / kg dry air].

    Notes
    -----
    .. math:: W_s = 0.621945\,\frac{e_s(T)}{P - e_s(T)}

    No enhancement factor: about 0.5 % below ASHRAE Fundamentals 2017 ch. 1
    Table 2 at 5-25 °C.
    """
    B = _backend(t_c, p_pa)
    if not B.is_casadi:
        t_c, p_pa = _num(t_c), _num(p_pa)
    es = _es(t_c, B)
    return MW_RATIO * es / (p_pa - es)


def relative_humidity_pct(t_c, w, p_pa=P_ATM_PA):
    r"""Relative humidity from temperature and humidity ratio.

    Parameters
    ----------
    t_c : numeric or CasADi expression
        Air temperature [°C].
    w : numeric or CasADi expression
        Humidity ratio [kg water / kg dry air].
    p_pa : numeric or CasADi expression, default 101325
        Total pressure [Pa].

    Returns
    -------
    rh : same kind as input
        Relative humidity [%] (not clipped: > 100 for supersaturated input).

    Notes
    -----
    .. math:: \mathrm{RH} = 100\,\frac{P\,W}{(0.621945 + W)\, e_s(T)}
    """
    B = _backend(t_c, w, p_pa)
    if not B.is_casadi:
        t_c, w, p_pa = _num(t_c), _num(w), _num(p_pa)
    e = p_pa * w / (MW_RATIO + w)
    return 100.0 * e / _es(t_c, B)


# --------------------------------------------------------------------------
# Enthalpy
# --------------------------------------------------------------------------
def enthalpy_kj_per_kg(t_c, w):
    r"""Specific enthalpy of moist air per kg of dry air.

    Parameters
    ----------
    t_c : numeric or CasADi expression
        Air temperature [°C].
    w : numeric or CasADi expression
        Humidity ratio [kg water / kg dry air].

    Returns
    -------
    h : same kind as input
        Enthalpy [kJ/kg dry air], zero for dry air at 0 °C.

    Notes
    -----
    .. math:: h = 1.006\,T + W\,(2501 + 1.86\,T)

    References
    ----------
    .. [1] ASHRAE (2017), Fundamentals, ch. 1, eq. 30.
    """
    if not _backend(t_c, w).is_casadi:
        t_c, w = _num(t_c), _num(w)
    return CP_DRY_AIR_KJ_PER_KGK * t_c + w * (H_FG_0C_KJ_PER_KG + CP_VAPOR_KJ_PER_KGK * t_c)


def saturated_enthalpy_kj_per_kg(t_c, p_pa=P_ATM_PA):
    r"""Enthalpy of saturated moist air.

    Parameters
    ----------
    t_c : numeric or CasADi expression
        Temperature [°C].
    p_pa : numeric or CasADi expression, default 101325
        Total pressure [Pa].

    Returns
    -------
    h_s : same kind as input
        Saturated-air enthalpy [kJ/kg dry air].

    Notes
    -----
    .. math:: h_s(T) = 1.006\,T + W_s(T)\,(2501 + 1.86\,T)
    """
    B = _backend(t_c, p_pa)
    if not B.is_casadi:
        t_c, p_pa = _num(t_c), _num(p_pa)
    es = _es(t_c, B)
    ws = MW_RATIO * es / (p_pa - es)
    return CP_DRY_AIR_KJ_PER_KGK * t_c + ws * (H_FG_0C_KJ_PER_KG + CP_VAPOR_KJ_PER_KGK * t_c)


def saturated_enthalpy_slope_kj_per_kgk(t_c, p_pa=P_ATM_PA):
    r"""Analytic derivative of the saturated-air enthalpy with temperature.

    Parameters
    ----------
    t_c : numeric or CasADi expression
        Temperature [°C].
    p_pa : numeric or CasADi expression, default 101325
        Total pressure [Pa].

    Returns
    -------
    dhs_dt : same kind as input
        :math:`\mathrm{d}h_s/\mathrm{d}T` [kJ/(kg dry air K)].

    Notes
    -----
    .. math::
        \frac{\mathrm{d}h_s}{\mathrm{d}T} = 1.006 + 1.86\,W_s
            + (2501 + 1.86\,T)\,\frac{\mathrm{d}W_s}{\mathrm{d}T},
        \qquad
        \frac{\mathrm{d}W_s}{\mathrm{d}T} = \frac{0.621945\,P}{(P - e_s)^2}
            \, e_s \frac{17.67 \cdot 243.5}{(T + 243.5)^2}
    """
    B = _backend(t_c, p_pa)
    if not B.is_casadi:
        t_c, p_pa = _num(t_c), _num(p_pa)
    return _hsat_and_slope(t_c, p_pa, B)[1]


def effective_specific_heat_kj_per_kgk(t_air_c, w_air, t_water_c, p_pa=P_ATM_PA):
    r"""Effective specific heat of saturated air of the coil model.

    Parameters
    ----------
    t_air_c : numeric or CasADi expression
        Coil inlet air temperature :math:`T_a` [°C].
    w_air : numeric or CasADi expression
        Coil inlet air humidity ratio :math:`W_a` [kg water / kg dry air].
    t_water_c : numeric or CasADi expression
        Coil inlet water temperature :math:`T_w` [°C].
    p_pa : numeric or CasADi expression, default 101325
        Total pressure [Pa].

    Returns
    -------
    c_pm : same kind as input
        Effective specific heat [kJ/(kg dry air K)].

    Notes
    -----
    For :math:`|T_a - T_w| \ge \delta` (``CPM_BLEND_HALF_WIDTH_K`` = 0.05 K)
    the result is the exact quotient of DESIGN.md section 3 item 3,

    .. math:: c_{p,m} = \frac{h(T_a, W_a) - h_s(T_w)}{T_a - T_w}.

    The quotient is split as

    .. math:: c_{p,m} = \underbrace{\frac{h_s(T_a) - h_s(T_w)}{T_a - T_w}}_{D}
                        + \frac{L}{T_a - T_w},
              \qquad L = h(T_a, W_a) - h_s(T_a) = (W_a - W_s(T_a))(2501 + 1.86\,T_a).

    :math:`D` is the mean of :math:`\mathrm{d}h_s/\mathrm{d}T` over
    :math:`[T_w, T_a]` and has the limit :math:`\mathrm{d}h_s/\mathrm{d}T`.
    :math:`L` is the enthalpy deficit of the inlet air from saturation: if the
    inlet air is saturated (:math:`W_a = W_s(T_a)`, the Braun et al. case) it
    vanishes and :math:`c_{p,m}` tends to the slope of :math:`h_s`; if not,
    the quotient has a true pole at :math:`T_a = T_w` and no limit exists.
    So for :math:`|\Delta T| < \delta` this function returns

    .. math:: c_{p,m} = \frac{s(T_w) + 4 s\left(\frac{T_a + T_w}{2}\right) + s(T_a)}{6}
                        + L\,\frac{3u - 3u^3 + u^5}{\delta},
              \qquad u = \frac{T_a - T_w}{\delta},

    with :math:`s = \mathrm{d}h_s/\mathrm{d}T`. The first term is Simpson's
    rule for :math:`D` (error :math:`\sim \delta^4 h_s^{(5)}/2880`, below
    1e-12 relative); the quintic is the odd polynomial that equals
    :math:`1/\Delta T` with its first two derivatives at
    :math:`|\Delta T| = \delta` and stays bounded (at most
    :math:`1.243/\delta`) inside. The two pieces therefore join with
    continuous value, first and second derivatives (up to round-off): the
    function is finite and C² everywhere, exact outside the band, and equal
    to the true limit for saturated inlet air. Inside the band and for
    unsaturated air the value is a regularisation, not physics; the coil
    model is only used with :math:`T_a - T_w` of several kelvin.

    References
    ----------
    .. [1] Oh, Kim & Kim (2026), section 3 (coil model).
    .. [2] Braun, Klein & Mitchell (1989), ASHRAE Trans. 95(2).
    """
    B = _backend(t_air_c, w_air, t_water_c, p_pa)
    if not B.is_casadi:
        t_air_c, w_air, t_water_c, p_pa = (
            _num(t_air_c), _num(w_air), _num(t_water_c), _num(p_pa))
    delta = CPM_BLEND_HALF_WIDTH_K
    dt = t_air_c - t_water_c
    h_air = CP_DRY_AIR_KJ_PER_KGK * t_air_c + w_air * (
        H_FG_0C_KJ_PER_KG + CP_VAPOR_KJ_PER_KGK * t_air_c)
    hs_w, s_w = _hsat_and_slope(t_water_c, p_pa, B)
    hs_a, s_a = _hsat_and_slope(t_air_c, p_pa, B)
    s_m = _hsat_and_slope(0.5 * (t_air_c + t_water_c), p_pa, B)[1]
    inside = B.fabs(dt) < delta
    # exact quotient; the divisor is kept away from zero where it is not used
    exact = (h_air - hs_w) / B.where(inside, delta, dt)
    u = B.fmin(B.fmax(dt / delta, -1.0), 1.0)
    u2 = u * u
    recip = u * (3.0 + u2 * (-3.0 + u2)) / delta
    limit = (s_w + 4.0 * s_m + s_a) / 6.0 + (h_air - hs_a) * recip
    return B.where(inside, limit, exact)


def saturation_temperature_from_enthalpy_c(h_kj_per_kg, p_pa=P_ATM_PA):
    r"""Temperature of saturated air of a given enthalpy (inverse of h_s).

    Parameters
    ----------
    h_kj_per_kg : numeric or CasADi expression
        Saturated-air enthalpy [kJ/kg dry air].
    p_pa : numeric or CasADi expression, default 101325
        Total pressure [Pa].

    Returns
    -------
    t_s : same kind as input
        Temperature [°C] with :math:`h_s(t_s) = h`.

    Notes
    -----
    Newton's method on :math:`f(T) = h_s(T) - h` with the analytic slope,

    .. math:: T_{k+1} = T_k - \frac{h_s(T_k) - h}{\mathrm{d}h_s/\mathrm{d}T(T_k)},

    with :math:`h_s` increasing and convex, so convergence is quadratic:
    near the root the error after a step is at most about
    :math:`0.047\,\mathrm{K^{-1}} \cdot \mathrm{step}^2` (-40...70 °C,
    80-110 kPa).

    * numpy: the initial guess is read from a table of :math:`h_s` at
      101.325 kPa every 0.02 K over -40...70 °C (``np.interp``, error below
      1e-5 K). The vectorised iteration stops when every step of the last
      sweep is below 1e-5 K, which leaves < 5e-12 K: one sweep at
      101.325 kPa, a few more at other pressures, at most 30. NaN entries
      do not hold up the others. The result is the root to round-off
      (about 1e-13 K).
    * CasADi: a smooth guess, a degree-7 polynomial in :math:`\ln(h + 40)`
      (error below 0.0061 K for -20...60 °C at 101.325 kPa, a few kelvin at
      80 or 110 kPa since the latent term scales with 1/P), clipped to
      [-40, 70] °C, then ``SATURATION_TEMPERATURE_CASADI_NEWTON_STEPS`` = 4
      unrolled Newton steps. The result is one closed-form expression, no
      loop and no branch; the clip is inactive (and the expression smooth)
      for -40...70 °C. Measured error for -20...60 °C: about 1e-13 K for
      90-110 kPa, 1.3e-11 K at 80 kPa. Its derivative with respect to ``h``
      is :math:`1/h_s'(T_s)` to the same order.
    """
    B = _backend(h_kj_per_kg, p_pa)
    h = h_kj_per_kg
    if not B.is_casadi:
        h, p_pa = _num(h), _num(p_pa)
    if B.is_casadi:
        # smooth guess (polynomial), then a fixed number of Newton steps
        x = B.log(B.fmax(h + _TS_GUESS_SHIFT_KJ_PER_KG, 1.0))
        t = _TS_GUESS_COEF[0] * x + _TS_GUESS_COEF[1]
        for c in _TS_GUESS_COEF[2:]:
            t = t * x + c
        t = B.fmin(B.fmax(t, _TS_GUESS_MIN_C), _TS_GUESS_MAX_C)
        for _ in range(SATURATION_TEMPERATURE_CASADI_NEWTON_STEPS):
            hs, s = _hsat_and_slope(t, p_pa, B)
            t = t - (hs - h) / s
        return t
    # numpy: table guess (one cheap call), then Newton until converged
    t = np.interp(h, _TS_TABLE_H_KJ_PER_KG, _TS_TABLE_T_C)
    for _ in range(_NUMPY_NEWTON_MAX_ITER):
        hs, s = _hsat_and_slope(t, p_pa, B)
        step = (hs - h) / s
        t = t - step
        if not (abs(step) >= _NUMPY_NEWTON_STEP_TOL_K).any():  # NaN never holds up
            break
    return t


# --------------------------------------------------------------------------
# Density
# --------------------------------------------------------------------------
def moist_air_density_kg_m3(t_c, w, p_pa=P_ATM_PA):
    r"""Density of moist air (ideal-gas mixture of dry air and vapour).

    Parameters
    ----------
    t_c : numeric or CasADi expression
        Air temperature [°C].
    w : numeric or CasADi expression
        Humidity ratio [kg water / kg dry air].
    p_pa : numeric or CasADi expression, default 101325
        Total pressure [Pa].

    Returns
    -------
    rho : same kind as input
        Density of the mixture [kg/m³] (dry air plus vapour per volume).

    Notes
    -----
    .. math:: \rho = \frac{P\,(1 + W)}{R_{da}\,(T + 273.15)\,(1 + W/0.621945)},
              \qquad R_{da} = 287.042\ \mathrm{J/(kg\,K)}

    References
    ----------
    .. [1] ASHRAE (2017), Fundamentals, ch. 1, eqs. 11 and 26.
    """
    if not _backend(t_c, w, p_pa).is_casadi:
        t_c, w, p_pa = _num(t_c), _num(w), _num(p_pa)
    return p_pa * (1.0 + w) / (R_DRY_AIR_J_PER_KGK * (t_c + _T0_K) * (1.0 + w / MW_RATIO))

"""Plant-side pieces: the plate heat exchanger and the charging heat pump."""
from __future__ import annotations

import numpy as np

from .. import psychrometrics as psy
from .config import HeatExchangerConfig, HeatPumpConfig


def wet_bulb_c(t_c, rh_pct, p_pa=psy.P_ATM_PA):
    """Thermodynamic wet-bulb temperature [C], by the adiabatic-saturation enthalpy.

    Parameters
    ----------
    t_c : numeric
        Dry bulb [C].
    rh_pct : numeric
        Relative humidity [%].
    p_pa : numeric
        Pressure [Pa].

    Notes
    -----
    The wet bulb is taken as the temperature of saturated air with the moist
    air's enthalpy, :math:`h_s(T_{wb}) = h(T, W)`; this drops the enthalpy of the
    evaporated water, :math:`(W_s - W) c_w T_{wb}`, below 0.3 kJ/kg in summer
    conditions, i.e. under about 0.1 K.
    """
    w = psy.humidity_ratio(t_c, rh_pct, p_pa)
    return psy.saturation_temperature_from_enthalpy_c(psy.enthalpy_kj_per_kg(t_c, w), p_pa)


def heat_pump_cop(t_chw_leaving_c, t_wet_bulb_c, cfg: HeatPumpConfig):
    """Cooling COP of the water-source heat pump from its evaporating and condensing
    temperatures [-].

    Notes
    -----
    A fixed fraction of the reversed-Carnot COP between the evaporating and
    condensing temperatures,

    .. math:: COP = \\eta_{II} \\frac{T_{ev}}{T_{cd} - T_{ev}},

    with :math:`T_{ev}` the leaving chilled water minus the evaporator approach
    and :math:`T_{cd}` the leaving condenser water plus the condenser approach;
    the condenser water comes from a cooling tower at the outdoor wet bulb plus
    its approach (not below its minimum) and rises by its range. With
    :math:`\\eta_{II} = 0.5` this gives a COP of about 4.5-5 for 6 C chilled
    water on summer nights and a 3-4 % gain per kelvin of warmer chilled water,
    the range the paper quotes (its refs. 9, 38).

    References
    ----------
    Gordon, J.M., Ng, K.C. (2000). Cool Thermodynamics. Cambridge Int. Science
    Publishing, ch. 3 (Carnot-efficiency description of chillers).
    """
    t_ev = np.asarray(t_chw_leaving_c, float) - cfg.evaporator_approach_k + 273.15
    t_cw_in = np.maximum(np.asarray(t_wet_bulb_c, float) + cfg.tower_approach_k, cfg.min_condenser_water_c)
    t_cd = t_cw_in + cfg.condenser_water_range_k + cfg.condenser_approach_k + 273.15
    return cfg.carnot_efficiency * t_ev / (t_cd - t_ev)


def heat_exchanger_effectiveness(m_kgs, cfg: HeatExchangerConfig):
    """Effectiveness of the counterflow plate exchanger with balanced flows [-].

    The primary (tank) pump tracks the secondary flow, so both streams carry
    the same capacity rate and ``eps = NTU / (1 + NTU)``.
    """
    c = np.maximum(np.asarray(m_kgs, float), 1e-9) * psy.CP_WATER_KJ_PER_KGK
    ntu = cfg.ua_kw_k / c
    return ntu / (1.0 + ntu)

"""Plant-side pieces: the plate heat exchanger and the charging heat pump."""
from __future__ import annotations

import numpy as np

from .config import HeatExchangerConfig, HeatPumpConfig

CP_WATER_KJ_KGK = 4.186


def wet_bulb_stull_c(t_c, rh_pct):
    """Wet-bulb temperature at sea-level pressure [C] (Stull 2011).

    Parameters
    ----------
    t_c : numeric
        Dry bulb [C].
    rh_pct : numeric
        Relative humidity [%].

    Notes
    -----
    Explicit empirical fit, within about 0.3 K for RH 5-99 % and -20...50 C.

    References
    ----------
    Stull, R. (2011). Wet-bulb temperature from relative humidity and air
    temperature. J. Appl. Meteor. Climatol. 50, 2267-2269.
    """
    t = np.asarray(t_c, float)
    rh = np.clip(np.asarray(rh_pct, float), 5.0, 99.0)
    return (
        t * np.arctan(0.151977 * np.sqrt(rh + 8.313659))
        + np.arctan(t + rh)
        - np.arctan(rh - 1.676331)
        + 0.00391838 * rh**1.5 * np.arctan(0.023101 * rh)
        - 4.686035
    )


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
    :math:`\\eta_{II} = 0.5` this gives COP 5-6 for 6 C chilled water at night
    and a 3-4 % gain per kelvin of warmer chilled water, the range the paper
    quotes (its refs. 9, 38).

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
    c = np.maximum(np.asarray(m_kgs, float), 1e-9) * CP_WATER_KJ_KGK
    ntu = cfg.ua_kw_k / c
    return ntu / (1.0 + ntu)

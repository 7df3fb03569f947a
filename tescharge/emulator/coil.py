"""Chilled-water cooling coil with dry and wet regimes, and its valve.

The coil is a counterflow heat exchanger whose air-side conductance is fixed
(constant air volume) and whose water-side conductance grows with water flow,
``UA_w = UA_w,design (m_w / m_w,design)**0.8``. Two limiting regimes:

* **dry** — sensible only, the classic counterflow effectiveness-NTU relation
  on temperatures;
* **wet** — the Braun-Klein-Mitchell enthalpy formulation: the air's driving
  potential is its enthalpy, the water is seen through the saturated-air
  enthalpy with slope ``c_s = dh_sat/dT`` over the water's temperature range,
  and the overall conductance is ``1/UA* = c_p,a/UA_a + c_s/UA_w``.

Following Braun (1988) the coil is taken as whichever regime transfers more
heat (all-dry / all-wet approximation), provided the wet result condenses
(leaving humidity below entering): when the entering dew point lies below the
coil surface the dry result wins, otherwise the wet one does. The leaving
air state of a wet coil follows from the effective surface state
(``h_s,eff``, saturated) and the air-side NTU.

The coil in service is fouled (:func:`rated_coil`): the conductances that give the
clean rating are derated by ``CoilConfig.air_side_fouling_derate`` and
``water_side_fouling_derate``, so the 194 kW nameplate stays a clean rating and the
coil in the building delivers less at the rating point.

All functions are vectorised over numpy arrays (one element per floor, or per
sample for the post-hoc limit temperature).

References
----------
Braun, J.E., Klein, S.A., Mitchell, J.W. (1989). Effectiveness models for
cooling towers and cooling coils. ASHRAE Transactions 95(2), 164-174.
Braun, J.E. (1988). Methodologies for the design and control of central
cooling plants. PhD thesis, University of Wisconsin-Madison, ch. 3.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from .. import psychrometrics as psy
from ..errors import InputError
from .config import CoilConfig

CP_W = psy.CP_WATER_KJ_PER_KGK


_CR_MAX = 1.0 - 1e-6


def _counterflow_effectiveness(ntu, cr):
    """Counterflow effectiveness for capacity ratio ``cr`` in [0, 1] [-].

    ``cr`` is capped just below one, where the closed form tends to
    ``NTU / (1 + NTU)``; the cap changes the result by less than 1e-6.
    """
    cr = np.minimum(cr, _CR_MAX)
    x = np.exp(-ntu * (1.0 - cr))
    return (1.0 - x) / (1.0 - cr * x)


def valve_flow_fraction(position, rangeability: float, authority: float):
    """Installed flow fraction of an equal-percentage valve [-].

    Parameters
    ----------
    position : numeric
        Stem position, 0 (shut) to 1 (open) [-].

    Notes
    -----
    Inherent characteristic ``phi = R**(x - 1)``; installed with authority
    ``N``: ``f = 1 / sqrt((1 - N) + N / phi**2)``. Below 0.5 % stroke the valve
    is shut.
    """
    x = np.clip(position, 0.0, 1.0)
    phi = rangeability ** (x - 1.0)
    f = 1.0 / np.sqrt((1.0 - authority) + authority / phi**2)
    return np.where(x < 0.005, 0.0, f)


@dataclass(frozen=True)
class CoilState:
    """Result of one coil evaluation (arrays)."""

    q_kw: np.ndarray
    """Total heat removed from the air [kW]."""
    t_air_out_c: np.ndarray
    w_air_out: np.ndarray
    t_water_out_c: np.ndarray
    wet: np.ndarray
    """True where the wet regime transfers more heat."""


@dataclass(frozen=True)
class Coil:
    """A coil with fixed air-side conductance and flow-dependent water side."""

    ua_air_kw_k: float
    ua_water_design_kw_k: float
    m_water_design_kgs: float
    water_ua_exponent: float = 0.8

    def ua_water(self, m_w):
        """Water-side conductance at flow ``m_w`` [kg/s] -> [kW/K]."""
        ratio = np.maximum(m_w, 1e-9) / self.m_water_design_kgs
        return self.ua_water_design_kw_k * ratio**self.water_ua_exponent

    def evaluate(self, t_ai, w_ai, t_wi, m_a, m_w, p_pa=psy.P_ATM_PA, iterations: int = 2) -> CoilState:
        """Heat transfer and leaving states.

        Parameters
        ----------
        t_ai : array
            Entering air dry bulb [C].
        w_ai : array
            Entering air humidity ratio [kg/kg dry air].
        t_wi : array
            Entering water [C].
        m_a : array
            Dry-air mass flow [kg/s].
        m_w : array
            Water mass flow [kg/s]; zero gives no heat transfer.
        """
        t_ai, w_ai, t_wi, m_a, m_w = np.broadcast_arrays(
            *(np.asarray(v, float) for v in (t_ai, w_ai, t_wi, m_a, m_w))
        )
        return self._evaluate(t_ai, w_ai, t_wi, m_a, m_w, p_pa, iterations)

    def _evaluate(self, t_ai, w_ai, t_wi, m_a, m_w, p_pa, iterations) -> CoilState:
        """:meth:`evaluate` on arrays of one shape (the emulator's hot path)."""
        flowing = (m_w > 1e-6) & (m_a > 1e-6)
        m_w_s = np.maximum(m_w, 1e-3)
        m_a_s = np.maximum(m_a, 1e-3)
        cpa = psy.CP_DRY_AIR_KJ_PER_KGK + psy.CP_VAPOR_KJ_PER_KGK * w_ai
        ua_a = self.ua_air_kw_k
        ua_w = self.ua_water(m_w_s)
        # Dry regime.
        c_air = m_a_s * cpa
        c_wat = m_w_s * CP_W
        c_min = np.minimum(c_air, c_wat)
        ua_dry = ua_a * ua_w / (ua_a + ua_w)
        eps_dry = _counterflow_effectiveness(ua_dry / c_min, c_min / np.maximum(c_air, c_wat))
        q_dry = eps_dry * c_min * (t_ai - t_wi)
        # Wet regime, c_s iterated on the water's temperature range.
        h_ai = psy.enthalpy_kj_per_kg(t_ai, w_ai)
        h_swi = psy.saturated_enthalpy_kj_per_kg(t_wi, p_pa)
        span = np.maximum(q_dry / c_wat, 0.05)
        for _ in range(iterations):
            c_s = (psy.saturated_enthalpy_kj_per_kg(t_wi + span, p_pa) - h_swi) / span
            ua_star = ua_a * ua_w / (cpa * ua_w + c_s * ua_a)  # [kg/s]
            c2 = c_wat / c_s
            cmin = np.minimum(m_a_s, c2)
            eps_wet = _counterflow_effectiveness(ua_star / cmin, cmin / np.maximum(m_a_s, c2))
            q_wet = eps_wet * cmin * (h_ai - h_swi)
            span = np.maximum(q_wet / c_wat, 0.05)
        # Leaving air of the wet regime (effective saturated surface state).
        ntu_a = ua_a / (m_a_s * cpa)
        decay = np.exp(-ntu_a)
        h_ao_wet = h_ai - q_wet / m_a_s
        h_s_eff = h_ai - (h_ai - h_ao_wet) / (1.0 - decay)
        t_s_eff = psy.saturation_temperature_from_enthalpy_c(h_s_eff, p_pa)
        t_ao_wet = t_s_eff + (t_ai - t_s_eff) * decay
        w_ao_wet = (h_ao_wet - psy.CP_DRY_AIR_KJ_PER_KGK * t_ao_wet) / (
            psy.H_FG_0C_KJ_PER_KG + psy.CP_VAPOR_KJ_PER_KGK * t_ao_wet
        )
        # The wet regime holds where it moves more heat and actually condenses.
        wet = (q_wet > q_dry) & (w_ao_wet < w_ai) & flowing
        q = np.maximum(np.where(wet, q_wet, q_dry), 0.0) * flowing
        t_ao = np.where(wet, t_ao_wet, t_ai - q / c_air)
        w_ao = np.where(wet, w_ao_wet, w_ai)
        t_wo = t_wi + q / c_wat
        return CoilState(q_kw=q, t_air_out_c=t_ao, w_air_out=w_ao, t_water_out_c=t_wo, wet=wet)

    def limit_inlet_temperature_c(self, t_ai, w_ai, t_ao_target, m_a, t_low=0.0, iterations=40):
        """Warmest water inlet at which the coil, valve fully open, cools the air to
        ``t_ao_target`` [C] or below (vectorised bisection).

        Returns ``t_ai`` where no cooling is needed (target at or above the entering
        air) and ``t_low`` where even ``t_low`` water cannot meet the target.
        """
        t_ai, w_ai, target, m_a = np.broadcast_arrays(
            *(np.asarray(v, float) for v in (t_ai, w_ai, t_ao_target, m_a))
        )
        m_w = np.full_like(t_ai, self.m_water_design_kgs)
        lo = np.full_like(t_ai, t_low)
        hi = t_ai.copy()
        ok_lo = self.evaluate(t_ai, w_ai, lo, m_a, m_w).t_air_out_c <= target
        for _ in range(iterations):
            mid = 0.5 * (lo + hi)
            meets = self.evaluate(t_ai, w_ai, mid, m_a, m_w).t_air_out_c <= target
            lo = np.where(meets, mid, lo)
            hi = np.where(meets, hi, mid)
        out = np.where(ok_lo, lo, t_low)
        return np.where(target >= t_ai, t_ai, out)


def rated_coil(cfg: CoilConfig, m_air_kgs: float, *, clean: bool = False) -> Coil:
    """The coil in service: the conductances that reproduce the rated duty at the
    rating point (the clean coil), derated by the coil's fouling.

    The clean air-side conductance is solved so that entering air at
    ``rated_air_in_c`` / ``rated_air_in_rh_pct`` and water at ``rated_water_in_c``
    with the design water flow give ``rated_capacity_kw``; the clean water side is
    ``water_to_air_ua_ratio`` times the clean air side at design flow. The coil in
    service keeps ``1 - air_side_fouling_derate`` of the air side and
    ``1 - water_side_fouling_derate`` of the water side; ``clean=True`` returns the
    clean (as-rated) coil.
    """
    m_w = cfg.rated_water_kgh / 3600.0
    w_in = psy.humidity_ratio(cfg.rated_air_in_c, cfg.rated_air_in_rh_pct)

    def excess(ua_a):
        coil = Coil(ua_a, cfg.water_to_air_ua_ratio * ua_a, m_w, cfg.water_ua_exponent)
        q = coil.evaluate(cfg.rated_air_in_c, w_in, cfg.rated_water_in_c, m_air_kgs, m_w).q_kw
        return float(q) - cfg.rated_capacity_kw

    ua_a = brentq(excess, 1.0, 500.0, xtol=1e-9)
    ua_w = cfg.water_to_air_ua_ratio * ua_a
    if not clean:
        for name in ("air_side_fouling_derate", "water_side_fouling_derate"):
            v = getattr(cfg, name)
            if not 0.0 <= v < 1.0:
                raise InputError(f"CoilConfig.{name}={v!r} must lie in [0, 1)")
        ua_a *= 1.0 - cfg.air_side_fouling_derate
        ua_w *= 1.0 - cfg.water_side_fouling_derate
    return Coil(ua_a, ua_w, m_w, cfg.water_ua_exponent)

"""Thermal and moisture network of one office floor.

Three heat capacities per floor, a structure richer than the surrogates'
2-capacity RC model:

* ``T_a`` room air with furniture and light contents,
* ``T_m`` internal mass (slab and partitions), which takes the radiant part of
  internal gains and transmitted solar,
* ``T_w`` exterior walls (and the roof of the top floor), driven by the sol-air
  temperature of each façade.

Windows couple outdoor and room air without mass; infiltration couples them by
air exchange, less when the AHU pressurises the floor; the AHU supplies air at
``T_sa``. The network is linear for a given fan state, so it is discretised
exactly (zero-order hold on the inputs over one step) once per fan state.

Moisture: one humidity-ratio state per floor with a lumped buffering capacity
(``moisture_capacity_factor`` times the room-air mass), fed by supply air,
infiltration and occupants.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from ..psychrometrics import CP_DRY_AIR_KJ_PER_KGK, H_FG_0C_KJ_PER_KG
from .config import AIR_DENSITY_KG_M3, FloorConfig

CP_AIR_J_KGK = 1000.0 * CP_DRY_AIR_KJ_PER_KGK + 20.0
"""Specific heat of humid room air, per kg of dry air, at W of about 0.011 [J/(kg K)]."""

N_STATES = 3
"""Heat states per floor: room air, internal mass, walls."""

INPUTS = ("t_oa_c", "t_solair_c", "q_air_w", "q_mass_w", "t_sa_c")
"""Inputs of the discrete model, held constant over a step (zero-order hold)."""


@dataclass(frozen=True)
class FloorNetwork:
    """Conductances [W/K] and capacities [J/K] of one floor's network."""

    c_air_j_k: float
    c_mass_j_k: float
    c_wall_j_k: float
    k_window_w_k: float
    k_wall_out_w_k: float
    k_wall_in_w_k: float
    k_mass_w_k: float
    k_inf_off_w_k: float
    k_inf_on_w_k: float
    k_supply_w_k: float
    m_inf_off_kgs: float
    m_inf_on_kgs: float
    m_supply_kgs: float
    moisture_capacity_kg: float
    opaque_area_m2: np.ndarray
    """Opaque area per façade N, E, S, W, roof [m2]."""
    window_area_m2: np.ndarray
    """Window area per façade N, E, S, W [m2]."""

    def continuous(self, fan_on: bool) -> tuple[np.ndarray, np.ndarray]:
        """Continuous-time ``dx/dt = A x + B u`` for state (T_a, T_m, T_w), inputs ``INPUTS``."""
        k_inf = self.k_inf_on_w_k if fan_on else self.k_inf_off_w_k
        k_sup = self.k_supply_w_k if fan_on else 0.0
        ca, cm, cw = self.c_air_j_k, self.c_mass_j_k, self.c_wall_j_k
        a = np.array(
            [
                [-(self.k_window_w_k + k_inf + self.k_mass_w_k + self.k_wall_in_w_k + k_sup) / ca,
                 self.k_mass_w_k / ca, self.k_wall_in_w_k / ca],
                [self.k_mass_w_k / cm, -self.k_mass_w_k / cm, 0.0],
                [self.k_wall_in_w_k / cw, 0.0, -(self.k_wall_in_w_k + self.k_wall_out_w_k) / cw],
            ]
        )
        b = np.array(
            [
                [(self.k_window_w_k + k_inf) / ca, 0.0, 1.0 / ca, 0.0, k_sup / ca],
                [0.0, 0.0, 0.0, 1.0 / cm, 0.0],
                [0.0, self.k_wall_out_w_k / cw, 0.0, 0.0, 0.0],
            ]
        )
        return a, b

    def discrete(self, fan_on: bool, step_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Exact zero-order-hold discretisation ``x+ = Ad x + Bd u`` over ``step_s`` [s]."""
        a, b = self.continuous(fan_on)
        n, m = b.shape
        big = np.zeros((n + m, n + m))
        big[:n, :n] = a
        big[:n, n:] = b
        e = expm(big * step_s)
        return e[:n, :n], e[:n, n:]


def build_network(floor: FloorConfig) -> FloorNetwork:
    """Conductances and capacities of one floor from its configuration."""
    lengths = np.asarray(floor.facade_length_m, float)
    wwr = np.asarray(floor.window_ratio, float)
    gross = lengths * floor.height_m
    windows = gross * wwr
    opaque = np.append(gross - windows, floor.roof_area_m2)
    # One wall node in the middle of the construction layer.
    r_layer = 1.0 / floor.u_wall_w_m2k - 1.0 / floor.h_out_w_m2k - 1.0 / floor.h_wall_in_w_m2k
    k_out_wall = (gross - windows).sum() / (1.0 / floor.h_out_w_m2k + r_layer / 2.0)
    k_in_wall = (gross - windows).sum() / (1.0 / floor.h_wall_in_w_m2k + r_layer / 2.0)
    if floor.roof_area_m2 > 0:
        r_roof = 1.0 / floor.u_roof_w_m2k - 1.0 / floor.h_out_w_m2k - 1.0 / floor.h_wall_in_w_m2k
        k_out_wall += floor.roof_area_m2 / (1.0 / floor.h_out_w_m2k + r_roof / 2.0)
        k_in_wall += floor.roof_area_m2 / (1.0 / floor.h_wall_in_w_m2k + r_roof / 2.0)
    volume = floor.floor_area_m2 * floor.room_height_m
    air_mass = AIR_DENSITY_KG_M3 * volume
    m_inf_off = air_mass * floor.infiltration_ach / 3600.0
    m_inf_on = m_inf_off * floor.infiltration_on_fraction
    m_sup = floor.supply_air_kgs
    return FloorNetwork(
        c_air_j_k=air_mass * CP_AIR_J_KGK + 1e3 * floor.furniture_heat_capacity_kj_m2k * floor.floor_area_m2,
        c_mass_j_k=1e3 * floor.mass_heat_capacity_kj_m2k * floor.floor_area_m2,
        c_wall_j_k=1e3 * floor.wall_heat_capacity_kj_m2k * opaque.sum(),
        k_window_w_k=floor.u_window_w_m2k * windows.sum(),
        k_wall_out_w_k=k_out_wall,
        k_wall_in_w_k=k_in_wall,
        k_mass_w_k=floor.h_mass_w_m2k * floor.floor_area_m2,
        k_inf_off_w_k=m_inf_off * CP_AIR_J_KGK,
        k_inf_on_w_k=m_inf_on * CP_AIR_J_KGK,
        k_supply_w_k=m_sup * CP_AIR_J_KGK,
        m_inf_off_kgs=m_inf_off,
        m_inf_on_kgs=m_inf_on,
        m_supply_kgs=m_sup,
        moisture_capacity_kg=floor.moisture_capacity_factor * air_mass,
        opaque_area_m2=opaque,
        window_area_m2=windows,
    )


def solair_temperature_c(floor: FloorConfig, net: FloorNetwork, t_oa_c, poa_wm2, ghi_wm2):
    """Area-weighted sol-air temperature seen by the wall node [C].

    Parameters
    ----------
    t_oa_c : array (n,)
        Outdoor dry bulb [C].
    poa_wm2 : array (n, 4)
        Global irradiance on the N, E, S, W façades [W/m2].
    ghi_wm2 : array (n,)
        Global horizontal irradiance, for the roof [W/m2].

    Notes
    -----
    Each opaque surface's outside node sees ``T_oa + alpha I / h_out``; their
    conductance-weighted mean drives the single wall node. The roof also loses
    long-wave radiation to the sky, taken as a fixed 3.9 K depression of its
    sol-air temperature (ASHRAE Fundamentals ch. 18 for horizontal surfaces).
    """
    area = net.opaque_area_m2
    u_w = 1.0 / (1.0 / floor.h_out_w_m2k + (1.0 / floor.u_wall_w_m2k - 1.0 / floor.h_out_w_m2k
                                           - 1.0 / floor.h_wall_in_w_m2k) / 2.0)
    weights = area[:4] * u_w
    rise = (poa_wm2 * weights).sum(axis=1) * floor.wall_absorptance / floor.h_out_w_m2k
    total = weights.sum()
    if floor.roof_area_m2 > 0:
        r_roof = 1.0 / floor.u_roof_w_m2k - 1.0 / floor.h_out_w_m2k - 1.0 / floor.h_wall_in_w_m2k
        u_r = 1.0 / (1.0 / floor.h_out_w_m2k + r_roof / 2.0)
        w_roof = floor.roof_area_m2 * u_r
        rise = rise + w_roof * (floor.roof_absorptance * ghi_wm2 / floor.h_out_w_m2k - 3.9)
        total += w_roof
    return t_oa_c + rise / total


def transmitted_solar_w(floor: FloorConfig, net: FloorNetwork, poa_wm2):
    """Solar heat through the windows [W], from façade irradiance (n, 4) [W/m2]."""
    return floor.g_window * (poa_wm2 * net.window_area_m2).sum(axis=1)


def latent_kgs(latent_w):
    """Vapour release [kg/s] of a latent gain [W]."""
    return np.asarray(latent_w) / (1e3 * H_FG_0C_KJ_PER_KG)

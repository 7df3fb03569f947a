"""Stratified chilled-water tank: a column of fully mixed layers.

Layers are numbered from the top (0) to the bottom (n-1). Per step:

* **plug flow through the diffusers** — a discharge stream enters at the top
  and leaves at the bottom; a charging stream enters at the bottom and leaves at
  the top. Each entering stream is spread by its diffuser over the first
  ``inlet_mixing_nodes`` layers; the interface flows follow from continuity and
  are advected upwind (explicit, conservative; the Courant number is checked).
* **conduction and mixing** between neighbouring layers with an effective
  conductivity,
* **standby gains** through the insulated shell,
* **buoyancy-inversion mixing** — a layer colder (denser, above 4 C) than the
  one below it mixes with it; the stable profile is the mass-weighted isotonic
  (pool-adjacent-violators) regression of the layer temperatures, which
  conserves energy exactly.

The tank's stored energy is tracked by the caller from the same fluxes, so the
balance can be checked to round-off.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import isotonic_regression

from .. import psychrometrics as psy
from ..errors import InputError
from .config import WATER_DENSITY_KG_M3, TankConfig

CP_WATER_J_KGK = 1000.0 * psy.CP_WATER_KJ_PER_KGK


@dataclass
class StratifiedTank:
    """Layer temperatures and the fixed geometry of the tank."""

    cfg: TankConfig
    t_c: np.ndarray
    """Layer temperatures, top to bottom [C]."""

    def __post_init__(self):
        n = self.cfg.n_nodes
        self.layer_mass_kg = WATER_DENSITY_KG_M3 * self.cfg.volume_m3 / n
        area = self.cfg.volume_m3 / self.cfg.height_m
        dz = self.cfg.height_m / n
        self.k_cond_w_k = self.cfg.effective_conductivity_w_mk * area / dz
        self.loss_w_k_per_layer = self.cfg.loss_ua_w_k / n
        k = self.cfg.inlet_mixing_nodes
        # Share of an entering stream delivered to each layer by its diffuser.
        share_top = np.zeros(n)
        share_top[:k] = 1.0 / k
        self._share_top = share_top
        self._share_bottom = share_top[::-1].copy()
        # Advection operators per unit stream [kg/s -> kg/s * C]: for a stream entering
        # at the top (bottom), interface flows follow from continuity and carry the
        # upwind layer's temperature.
        self._adv_down = _advection_matrix(share_top)
        self._adv_up = _advection_matrix(share_top)[::-1, ::-1].copy()
        lap = np.zeros((n, n))
        i = np.arange(n - 1)
        lap[i, i] -= 1.0
        lap[i + 1, i + 1] -= 1.0
        lap[i, i + 1] += 1.0
        lap[i + 1, i] += 1.0
        self._lap = lap

    @classmethod
    def uniform(cls, cfg: TankConfig, t_c: float) -> "StratifiedTank":
        return cls(cfg, np.full(cfg.n_nodes, float(t_c)))

    @property
    def mass_kg(self) -> float:
        return self.layer_mass_kg * self.cfg.n_nodes

    @property
    def mean_c(self) -> float:
        """Mass-weighted mean temperature [C]."""
        return float(self.t_c.mean())

    def energy_j(self, ref_c: float = 0.0) -> float:
        """Sensible energy above ``ref_c`` [J]."""
        return float(self.layer_mass_kg * CP_WATER_J_KGK * (self.t_c - ref_c).sum())

    def step(self, dt_s: float, m_down_kgs: float, t_in_top_c: float,
             m_up_kgs: float, t_in_bottom_c: float, ambient_c: float) -> tuple:
        """Advance one step; return the heat flows over it [J].

        Parameters
        ----------
        m_down_kgs : float
            Discharge stream: enters the top at ``t_in_top_c``, leaves the bottom [kg/s].
        m_up_kgs : float
            Charging stream: enters the bottom at ``t_in_bottom_c``, leaves the top [kg/s].

        Returns
        -------
        (t_out_bottom_c, t_out_top_c, e_adv_j, e_loss_j)
            Leaving-stream temperatures at the start of the step [C] (what the loads
            see) and, over the step, the advected energy in minus out and the standby
            gain [J].
        """
        t = self.t_c
        mass = self.layer_mass_kg
        courant = (m_down_kgs + m_up_kgs) * dt_s / mass
        if courant > 1.0:
            raise InputError(
                f"tank step: Courant number {courant:.2f} > 1 (flow {m_down_kgs + m_up_kgs:.1f} kg/s, "
                f"layer mass {mass:.0f} kg, step {dt_s:.0f} s); use more time resolution or fewer layers"
            )
        t_out_bottom = float(t[-1])
        t_out_top = float(t[0])
        cp = CP_WATER_J_KGK
        heat = self.k_cond_w_k * (self._lap @ t) + self.loss_w_k_per_layer * (ambient_c - t)  # [W]
        if m_down_kgs > 0.0:
            heat += (cp * m_down_kgs) * (self._adv_down @ t + self._share_top * t_in_top_c)
        if m_up_kgs > 0.0:
            heat += (cp * m_up_kgs) * (self._adv_up @ t + self._share_bottom * t_in_bottom_c)
        t_new = t + heat * (dt_s / (mass * cp))
        # Colder above warmer is unstable (water above 4 C): mix to the stable profile.
        if (t_new[:-1] < t_new[1:] - 1e-9).any():
            t_new = isotonic_regression(t_new, increasing=False).x
        self.t_c = t_new
        e_adv = cp * dt_s * (m_down_kgs * (t_in_top_c - t_out_bottom) + m_up_kgs * (t_in_bottom_c - t_out_top))
        e_loss = self.loss_w_k_per_layer * dt_s * (ambient_c * len(t) - float(t.sum()))
        return t_out_bottom, t_out_top, e_adv, e_loss

    def sensor_temperatures(self, layers_c: np.ndarray | None = None) -> np.ndarray:
        """Readings of ``n_sensors`` equally spaced layer sensors, top to bottom [C].

        ``layers_c`` (..., n_nodes) defaults to the current layers; sensors read the
        linear interpolation between layer centres.
        """
        t = self.t_c if layers_c is None else np.asarray(layers_c, float)
        n = self.cfg.n_nodes
        centres = (np.arange(n) + 0.5) / n
        s = self.cfg.n_sensors
        pos = (np.arange(s) + 0.5) / s
        j = np.clip(np.searchsorted(centres, pos) - 1, 0, n - 2)
        w = np.clip((pos - centres[j]) / (centres[j + 1] - centres[j]), 0.0, 1.0)
        return t[..., j] * (1.0 - w) + t[..., j + 1] * w


def _advection_matrix(share_top: np.ndarray) -> np.ndarray:
    """Upwind advection operator for a unit stream entering the top layers with the
    diffuser shares ``share_top`` and leaving the bottom layer.

    Row i gives d(m c T_i)/dt / (m c) without the inflow term: the flow from the
    layer above (carrying its temperature) minus the flow leaving downward.
    """
    n = len(share_top)
    f = np.cumsum(share_top)[:-1]  # interface flows between i and i+1, downward
    a = np.zeros((n, n))
    i = np.arange(n - 1)
    a[i + 1, i] += f      # layer i+1 receives f_i at T_i
    a[i, i] -= f          # layer i loses f_i at T_i
    a[n - 1, n - 1] -= 1.0  # the stream leaves the bottom layer
    return a

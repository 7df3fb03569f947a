"""The quantities a user sweeps or a robust plan backs off, as plain values.

:class:`Settings` are the scalars the day-ahead NLP takes as CasADi parameters
(so a sensitivity sweep re-solves without rebuilding, and ``dT0*/dp`` comes from
the NLP's parametric derivatives); :class:`Backoffs` are the robust mode's margins,
measured from what the BAS shows (never from hidden truths).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace

from ..errors import InputError
from ..surrogates.data import SHR
from ..surrogates.tes import VOLUME_M3


@dataclass(frozen=True)
class Settings:
    """Swept quantities of one day-ahead problem (the NLP's scalar parameters).

    Attributes
    ----------
    load_scale : float
        Multiplier on the forecast sensible load [-] (``building.load_scale``).
    volume_m3 : float
        Tank water volume [m3] (``tes.volume_m3``); the outlet correlations stay the fitted tank's.
    ua_scale : float
        Multiplier on the coil's UA [-] (``coil.ua_scale``), applied through an equivalent duty at
        the fitted UA (:func:`tescharge.formulation.problem.equivalent_duty`).
    shr : float
        Sensible heat ratio that turns sensible into total coil duty [-] (``coil.shr``): the paper's eq. 5.
        It acts on the coil limit's duty only on the paper's return-air path (models without
        ``coil_inputs``) and on the tank's load only through the building scale (models without
        ``tank_load``); the calibrated mixed-air coil and tank-load model fit the sensible share instead.
    comfort_lower_k, comfort_upper_k : float
        Shaping mode's comfort band below / above the zone setpoint [K] (``comfort.lower_k``,
        ``comfort.upper_k``).
    oa_bias_k : float
        Bias added to the outdoor-temperature forecast [K] (``forecast.oa_bias_k``); it moves the
        load and the room temperature through the RC model's exact linear response.
    """

    load_scale: float = 1.0
    volume_m3: float = VOLUME_M3
    ua_scale: float = 1.0
    shr: float = SHR
    comfort_lower_k: float = 1.0
    comfort_upper_k: float = 0.5
    oa_bias_k: float = 0.0

    RANGES = {"load_scale": (0.1, 5.0, "-"), "volume_m3": (10.0, 1e5, "m3"), "ua_scale": (0.1, 5.0, "-"),
              "shr": (0.3, 1.0, "-"), "comfort_lower_k": (0.0, 5.0, "K"), "comfort_upper_k": (0.0, 5.0, "K"),
              "oa_bias_k": (-10.0, 10.0, "K")}
    """The physical range of every setting ``(low, high, unit)``, inclusive: a load ten times smaller or five
    times larger than forecast, a tank of 10 m3 to 100,000 m3, a coil a tenth to five times as conductive, a
    comfort band up to 5 K, an outdoor-temperature forecast bias up to 10 K. Outside it a plan's answer means
    nothing (a thousandfold load gives a shortfall of 1e18 K), so a value there is refused."""

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise InputError(f"Settings.{f.name} must be a finite number, got {v!r}")
            lo, hi, unit = self.RANGES[f.name]
            if not lo <= v <= hi:
                raise InputError(f"Settings.{f.name} must lie in [{lo:g}, {hi:g}] {unit}, got {v!r}")

    NAMES = ("load_scale", "volume_m3", "ua_scale", "shr", "comfort_lower_k", "comfort_upper_k", "oa_bias_k")

    def vector(self) -> list[float]:
        """Values in :attr:`NAMES` order."""
        return [float(getattr(self, n)) for n in self.NAMES]

    def with_(self, **changes) -> Settings:
        return replace(self, **changes)

    def as_dict(self) -> dict:
        return asdict(self)



@dataclass(frozen=True)
class Backoffs:
    """Robust mode's margins (DESIGN.md §4), applied in the direction that makes the plan safer.

    Two sources, both from what the BAS records (never hidden truths): the closed-loop conformal
    margin the calibration gives the robust mode (:func:`tescharge.planning.margins.conformal_backoffs`:
    ``outlet_k`` or ``load_factor`` alone), and the submodel-by-submodel quantiles of
    :func:`tescharge.planning.calibration.measure_backoffs`, kept for comparison. The coil limit is
    not monotone in RH (it rises with RH in the wet regime at a given sensible duty, falls in the dry
    one), so the forecast errors of load, room temperature and RH are not backed off one by one there:
    their joint effect on the limit is.

    Attributes
    ----------
    load_factor : float
        Multiplier >= 1 on the tank's discharge [-] (submodel quantiles: of measured over planned
        daily tank energy on the test days).
    limit_k : float
        Subtracted from the coil limit [K] (submodel quantiles: of ``T_lim,s(forecast inputs) -
        T_lim,s(measured inputs)`` over the operating test steps); floored at 0.
    outlet_k : float
        Added to the tank outlet before the coil and end-of-day checks [K] (closed loop: the conformal
        quantile of the coil-inlet water's excess over the plan near the binding steps; submodel
        quantiles: of measured outlet minus the problem's outlet at the measured start and tank
        average); floored at 0.
    quantile : float
        The quantile the margins were taken at [-].
    source : str
        Where they come from (free text, e.g. the calibration data set and splits).
    """

    load_factor: float = 1.0
    limit_k: float = 0.0
    outlet_k: float = 0.0
    quantile: float = 0.9
    source: str = "none"

    def __post_init__(self):
        for name in ("load_factor", "limit_k", "outlet_k", "quantile"):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or not math.isfinite(v):
                raise InputError(f"Backoffs.{name} must be a finite number, got {v!r}")
        if self.load_factor < 1.0:
            raise InputError(f"Backoffs.load_factor must be >= 1, got {self.load_factor}")
        if min(self.limit_k, self.outlet_k) < 0:
            raise InputError("Backoffs: limit_k and outlet_k must be >= 0 (a margin never helps)")
        if not 0.5 <= self.quantile < 1.0:
            raise InputError(f"Backoffs.quantile must lie in [0.5, 1), got {self.quantile}")

    def as_dict(self) -> dict:
        return asdict(self)

    def scaled(self, scale: float) -> Backoffs:
        """The margins times ``scale`` [-]: ``load_factor - 1``, ``limit_k`` and ``outlet_k`` each
        multiplied by it (0: no margin, the fixed mode's answer; 1: these margins).

        Raises
        ------
        ValueError
            A negative or non-finite ``scale``.
        """
        if not isinstance(scale, (int, float)) or not math.isfinite(scale) or scale < 0:
            raise InputError(f"Backoffs.scaled: scale must be a finite number >= 0, got {scale!r}")
        if scale == 1:
            return self
        return replace(self, load_factor=1.0 + scale * (self.load_factor - 1.0), limit_k=scale * self.limit_k,
                       outlet_k=scale * self.outlet_k, source=f"{self.source} (margins x{scale:g})")

    @classmethod
    def from_dict(cls, d: dict) -> Backoffs:
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise InputError(f"Backoffs: unknown field(s) {unknown}")
        return cls(**d)

r"""One day's forecast, as the day-ahead problem takes it (DESIGN.md §4).

:class:`DayProfiles` holds the **base** forecast of one day's operating steps
(the fixed mode's: loads and air states from the RC and humidity models under the
given setpoint schedule) plus what the swept quantities of
:class:`~tescharge.formulation.settings.Settings` need to move it:

* the RC model's response of load and room temperature to a uniform bias of the
  outdoor-temperature forecast (a finite difference at +1 K: the model is linear in
  ``t_oa`` except through its ``R_AHU`` regression, so the response is a
  linearisation; it is the same in the NLP, the closed form and bisection);
* the room's humidity ratio, so that RH follows the room temperature the NLP
  decides (shaping mode) at the forecast moisture content;

:func:`profile_expressions` turns base profiles, settings and back-offs into the
quantities every constraint uses — one set of expressions, evaluated numerically
for the closed form and bisection and embedded symbolically in the NLP, so all
solvers solve the same problem.

How the quantities map onto the building
----------------------------------------
``q_req`` is the reference floor's sensible load [kW] (zone-load model);
the coil limit takes the floor's total duty ``q_req / SHR`` at the coil's
**equivalent duty** for a scaled UA (:func:`equivalent_duty`); the tank discharges
what the tank-load model forecasts for the whole building from ``q_req``, the room and the
outdoor air (:mod:`tescharge.surrogates.tank_load`), or, for models without one,
``building_scale x q_req / SHR``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import pandas as pd

from .. import psychrometrics as psy
from ..errors import InputError
from ..surrogates.data import SUPPLY_AIR_KGS, operating_mask
from ..surrogates.zone_load import BUILDING_SCALE
from .settings import Backoffs, Settings

OA_BIAS_PROBE_K = 1.0
"""Outdoor-temperature step used to measure the RC model's bias response [K]."""

NTU_DESIGN_POINT = {"t_air_c": 27.0, "rh_pct": 60.0, "t_water_c": 9.0}
"""Where the coil's reference NTU (for :func:`equivalent_duty`) is taken [°C, %, °C]."""


@dataclass
class Submodels:
    """The fitted submodels the day-ahead problem needs.

    Attributes
    ----------
    humidity : IndoorHumidityModel
    zone_load : ZoneLoadModel
    coil_limit : SmoothCoilLimit
        The smoothed coil limit ``T_lim,s(q_req_kw, t_ra_c, rh_ra_pct)``.
    tes : TESModel
    coil_form : {"sx", "bspline", "cells"}
        Form of the coil limit's CasADi function (``SmoothCoilLimit.casadi_function``): ``"sx"`` (the
        piecewise-cubic expression), ``"bspline"`` (CasADi's native B-spline node, faster) or ``"cells"``
        (the active cell's polynomial). All three are the same spline, to round-off. The numeric
        profiles and the modes whose coil limit depends on the forecast only use this form; the NLP of a
        mode that decides the duty embeds :attr:`embedded_coil_fn`.
    backoffs : Backoffs or None
        Robust margins measured at calibration.
    coil : HybridCoilModel or None
        The hybrid coil model the smooth limit was fitted to (the paper-style baseline inverts it per
        step); optional.
    building_scale : float
        The tank's discharge over the reference floor's coil duty [-] where there is no
        ``tank_load``: the paper's five floors (:data:`~tescharge.surrogates.zone_load.BUILDING_SCALE`)
        unless calibrated on the BAS tank energy (:func:`tescharge.planning.calibration.fit_building_scale`).
    tank_load : TankLoadModel or None
        The tank's discharge forecast (:mod:`tescharge.surrogates.tank_load`); None: ``building_scale``.
    charging : ChargingModel or None
        What the heat pump can deliver in one night (:mod:`tescharge.surrogates.charging`): the
        season flags plans it cannot reach; None: not checked.
    coil_inputs : CoilLimitInputs or None
        What the coil limit is fed (:mod:`tescharge.surrogates.coil_inputs`): the mixed-air
        entering state and the coil's sensible duty from the plan's room and outdoor air; None:
        the paper's eq. 5 (``q_req / SHR`` at the return air).
    plate_hx : PlateHXModel or None
        The plate exchanger's approach (:mod:`tescharge.surrogates.plate_hx`): the tank outlet is
        checked against the coil limit less the approach; None: no exchanger (approach 0).
    optimal_start : OptimalStartModel or None
        When the fans start before occupancy (:mod:`tescharge.surrogates.optimal_start`): a forecast day's
        zone load is run with the fans from that start (:func:`tescharge.planning.plan.plan_profiles`); None:
        from occupancy.
    """

    humidity: object
    zone_load: object
    coil_limit: object
    tes: object
    coil_form: str = "sx"
    backoffs: object = None
    coil: object = None
    building_scale: float = BUILDING_SCALE
    tank_load: object = None
    plate_hx: object = None
    coil_inputs: object = None
    charging: object = None
    optimal_start: object = None
    nameplate: object = None
    """The building's :class:`~tescharge.planning.nameplate.Nameplate` (a models folder of ``tescharge calibrate``;
    None: the virtual building's)."""
    meta: dict = field(default_factory=dict)
    """What the calibration recorded (``meta.json`` of a models folder)."""

    @classmethod
    def load(cls, directory, coil_form: str = "sx") -> Submodels:
        """Load ``humidity.json, zone_load.json, smooth_coil.json, tes.json`` (and ``backoffs.json``,
        ``coil.json`` when present) from ``directory`` (the calibration cache, or the ``models/`` folder of
        ``experiments/submodel_validation.py --out DIR``)."""
        import json
        from pathlib import Path

        from ..surrogates import IndoorHumidityModel, SmoothCoilLimit, TESModel, ZoneLoadModel
        from ..surrogates.charging import ChargingModel
        from ..surrogates.coil import HybridCoilModel
        from ..surrogates.coil_inputs import CoilLimitInputs
        from ..surrogates.optimal_start import OptimalStartModel
        from ..surrogates.plate_hx import PlateHXModel
        from ..surrogates.tank_load import TankLoadModel

        d = Path(directory)
        tank = TankLoadModel.load(d / "tank_load.json") if (d / "tank_load.json").exists() else None
        backoffs = None
        if (d / "backoffs.json").exists():
            backoffs = Backoffs.from_dict(json.loads((d / "backoffs.json").read_text()))
        coil = HybridCoilModel.load(d / "coil.json") if (d / "coil.json").exists() else None
        scale = BUILDING_SCALE
        if (d / "building.json").exists():
            scale = float(json.loads((d / "building.json").read_text())["building_scale"])
        elif tank is None:
            import logging

            logging.getLogger("tescharge.formulation").warning(
                "%s has no building.json: the tank's load is taken as %g x the reference floor's (the paper's "
                "ratio of coil ratings), not a calibrated building scale", d, BUILDING_SCALE)
        return cls(IndoorHumidityModel.load(d / "humidity.json"), ZoneLoadModel.load(d / "zone_load.json"),
                   SmoothCoilLimit.load(d / "smooth_coil.json"), TESModel.load(d / "tes.json"), coil_form, backoffs,
                   coil, scale, tank,
                   PlateHXModel.load(d / "plate_hx.json") if (d / "plate_hx.json").exists() else None,
                   CoilLimitInputs.load(d / "coil_inputs.json") if (d / "coil_inputs.json").exists() else None,
                   ChargingModel.load(d / "charging.json") if (d / "charging.json").exists() else None,
                   OptimalStartModel.load(d / "optimal_start.json") if (d / "optimal_start.json").exists() else None)

    @cached_property
    def coil_fn(self):
        """The smooth coil limit as a CasADi function ``(q_kw, t_ra_c, rh_pct) -> t_lim_c``."""
        return self.coil_limit.casadi_function(form=self.coil_form)

    @cached_property
    def embedded_coil_fn(self):
        """The coil limit an Ipopt NLP that decides the duty embeds (the shaping mode's).

        ``"cells"`` in place of ``"bspline"`` when the NLP's functions will be compiled
        (:func:`tescharge.toolchain.compiles`): compiled, the active cell's value, gradient and Hessian come
        from one gather of 64 coefficients and straight-line code, where the B-spline node evaluates 13 splines
        per point for a Hessian; interpreted, the node is the faster. Else (and for ``"sx"``) :attr:`coil_fn`."""
        from ..toolchain import compiles

        if self.coil_form == "bspline" and compiles():
            return self.coil_limit.casadi_function(form="cells")
        return self.coil_fn

    @cached_property
    def reference_ntu(self) -> float:
        """The coil's NTU at :data:`NTU_DESIGN_POINT` with its fitted ``UA_ref`` [-]."""
        ua = float(self.coil_limit.ua_ref_kw_k)
        pt = NTU_DESIGN_POINT
        w = psy.humidity_ratio(pt["t_air_c"], pt["rh_pct"])
        cpm = float(psy.effective_specific_heat_kj_per_kgk(pt["t_air_c"], w, pt["t_water_c"]))
        return ua / (SUPPLY_AIR_KGS * cpm)

    @property
    def q_envelope_kw(self) -> tuple[float, float]:
        """The smooth limit's fitted duty range [kW]."""
        lo, hi = self.coil_limit.input_bounds_["q_req_kw"]
        return float(lo), float(hi)


def coil_limit_c(models: Submodels, q_coil_kw, t_room_c, rh_pct) -> np.ndarray:
    """The smoothed coil limit [°C] through its CasADi function (numerically), vectorised over steps."""
    q = np.asarray(q_coil_kw, float).ravel()
    out = models.coil_fn.map(q.size)(q[None, :], np.asarray(t_room_c, float).ravel()[None, :],
                                     np.asarray(rh_pct, float).ravel()[None, :])
    return np.asarray(out, float).ravel()


def equivalent_duty(q_kw, ua_scale, ntu: float):
    r"""The duty at the fitted UA that needs the same water temperature as ``q_kw`` at ``ua_scale`` x UA.

    With effectiveness :math:`\varepsilon(s) = 1 - e^{-s\,NTU}` and a fixed air-side driving
    enthalpy difference, :math:`Q = \varepsilon(s)\,\dot m\,\Delta h`, so the coil with UA scaled
    by ``s`` meets ``q`` at the water temperature at which the fitted coil meets
    :math:`q\,\varepsilon(1)/\varepsilon(s)`. Exact for the ε-NTU baseline at the reference NTU
    (the heat-capacity rate's dependence on the water temperature is neglected). Works on numpy
    values and CasADi symbols.

    Parameters
    ----------
    q_kw : float, array or casadi symbol
        Total duty [kW].
    ua_scale : float or casadi symbol
        UA multiplier [-] (> 0).
    ntu : float
        Reference NTU [-].
    """
    exp = np.exp if not _is_casadi(q_kw, ua_scale) else _ca().exp
    return q_kw * (1.0 - np.exp(-ntu)) / (1.0 - exp(-ua_scale * ntu))


def _ca():
    import casadi as ca

    return ca


def _is_casadi(*xs) -> bool:
    try:
        import casadi as ca
    except ImportError:  # pragma: no cover
        return False
    return any(isinstance(x, (ca.SX, ca.MX, ca.DM)) for x in xs)


PROFILE_FIELDS = ("q_req_kw", "dq_dbias_kw_k", "t_room_c", "dt_room_dbias", "w_room", "p_pa", "t_set_c", "t_oa_c",
                  "w_oa", "oa_latent_kw")
"""The per-step base profiles, in the order of the NLP's parameter block (10 N values)."""


@dataclass
class DayProfiles:
    """The base forecast of one day's operating steps.

    Attributes
    ----------
    times : DatetimeIndex, (N,)
        Start of each operating step (BAS label convention), tz-aware.
    step_s : float
        Step length Δt [s].
    q_req_kw : ndarray (N,)
        Reference floor's sensible load forecast (RC model, fixed setpoint schedule) [kW].
    dq_dbias_kw_k : ndarray (N,)
        Its response to a uniform outdoor-temperature forecast bias [kW/K].
    t_room_c : ndarray (N,)
        Room (return-air) temperature forecast, step mean [°C].
    dt_room_dbias : ndarray (N,)
        Its response to the bias [K/K].
    w_room : ndarray (N,)
        Return-air humidity ratio forecast (humidity model at the RC room temperature) [kg/kg].
    p_pa : ndarray (N,)
        Outdoor (= room) air pressure [Pa].
    t_set_c : ndarray (N,)
        Zone setpoint [°C].
    t_oa_c : ndarray (N,)
        Outdoor temperature forecast [°C].
    w_oa : ndarray (N,)
        Outdoor humidity ratio forecast [kg/kg].
    oa_latent_kw : ndarray (N,)
        The tank-load model's latent regressor (:func:`~tescharge.surrogates.tank_load.oa_latent_kw`) [kW];
        zeros without a tank-load model.
    models : Submodels
    """

    times: pd.DatetimeIndex
    step_s: float
    q_req_kw: np.ndarray
    dq_dbias_kw_k: np.ndarray
    t_room_c: np.ndarray
    dt_room_dbias: np.ndarray
    w_room: np.ndarray
    p_pa: np.ndarray
    t_set_c: np.ndarray
    t_oa_c: np.ndarray
    w_oa: np.ndarray
    oa_latent_kw: np.ndarray
    models: Submodels = field(repr=False, compare=False)

    def __post_init__(self):
        self.times = pd.DatetimeIndex(self.times)
        n = len(self.times)
        if n == 0:
            raise InputError("DayProfiles: no operating step")
        for name in PROFILE_FIELDS:
            a = np.asarray(getattr(self, name), float).ravel().copy()
            if a.size != n:
                raise InputError(f"DayProfiles: {name} has {a.size} values for {n} steps")
            if not np.isfinite(a).all():
                k = int(np.flatnonzero(~np.isfinite(a))[0])
                raise InputError(f"DayProfiles: {name} is not finite at step {k} ({self.times[k]})")
            setattr(self, name, a)

    @property
    def n_steps(self) -> int:
        return len(self.times)

    @property
    def date(self):
        return self.times[0].date()

    def vector(self) -> np.ndarray:
        """The NLP's per-day parameter block (:data:`PROFILE_FIELDS` stacked, 10 N values)."""
        return np.concatenate([getattr(self, f) for f in PROFILE_FIELDS])

    def derived(self, settings: Settings | None = None, backoffs: Backoffs | None = None) -> Derived:
        """Every constraint's inputs at ``settings`` (default :class:`Settings`) and ``backoffs``."""
        return derive(self, settings or Settings(), backoffs)

    # the default-settings view, for readers of the fixed mode
    @cached_property
    def _default(self) -> Derived:
        return self.derived()

    @property
    def q_tes_kw(self) -> np.ndarray:
        """Tank discharge at the default settings [kW]."""
        return self._default.q_tes_kw

    @property
    def q_coil_kw(self) -> np.ndarray:
        """Reference floor's total coil duty at the default settings [kW]."""
        return self._default.q_coil_kw

    @property
    def rh_pct(self) -> np.ndarray:
        """Return-air RH at the default settings [%]."""
        return self._default.rh_pct

    @property
    def t_lim_c(self) -> np.ndarray:
        """Smoothed coil limit at the default settings [°C]."""
        return self._default.t_lim_c

    @property
    def coil_in_envelope(self) -> np.ndarray:
        return self._default.coil_in_envelope

    def with_(self, **arrays) -> DayProfiles:
        """A copy with some base profiles replaced (same times, step and models)."""
        kw = {f: getattr(self, f) for f in PROFILE_FIELDS}
        unknown = sorted(set(arrays) - set(kw))
        if unknown:
            raise InputError(f"DayProfiles.with_: unknown profile(s) {unknown}")
        kw.update(arrays)
        return DayProfiles(self.times, self.step_s, models=self.models, **kw)

    def scaled(self, load_factor: float) -> DayProfiles:
        """The same day with the load (and its bias response) multiplied by ``load_factor``."""
        return self.with_(q_req_kw=self.q_req_kw * load_factor, dq_dbias_kw_k=self.dq_dbias_kw_k * load_factor)

    def coarsen(self, step_s: float) -> DayProfiles:
        """The same window at a coarser step that is a whole multiple of this one: block means of every
        profile (loads keep their energy), times at each block's start."""
        k = float(step_s) / self.step_s
        if k < 1 or abs(k - round(k)) > 1e-9:
            raise InputError(f"DayProfiles.coarsen: {step_s:g} s is not a whole multiple of the {self.step_s:g} s step")
        k = int(round(k))
        if k == 1:
            return self
        if self.n_steps % k:
            raise InputError(f"DayProfiles.coarsen: {self.n_steps} steps of {self.step_s:g} s do not divide into "
                             f"{step_s:g} s steps")
        kw = {f: getattr(self, f).reshape(-1, k).mean(axis=1) for f in PROFILE_FIELDS}
        return DayProfiles(self.times[::k], float(step_s), models=self.models, **kw)

    def resample(self, n_steps: int) -> DayProfiles:
        """The same operating window cut into ``n_steps`` equal steps (profiles linearly interpolated
        at the new step midpoints). For solve time against N."""
        n_steps = int(n_steps)
        if n_steps < 2:
            raise InputError(f"DayProfiles.resample: n_steps must be >= 2, got {n_steps}")
        window = self.n_steps * self.step_s
        step = window / n_steps
        old_mid = (np.arange(self.n_steps) + 0.5) * self.step_s
        new_mid = (np.arange(n_steps) + 0.5) * step
        times = self.times[0] + pd.to_timedelta(np.arange(n_steps) * step, unit="s")
        kw = {f: np.interp(new_mid, old_mid, getattr(self, f)) for f in PROFILE_FIELDS}
        return DayProfiles(times, step, models=self.models, **kw)


@dataclass
class Derived:
    """The quantities the constraints compare, at given settings and back-offs (numeric)."""

    q_req_kw: np.ndarray
    """Sensible load of the reference floor [kW]."""
    q_coil_kw: np.ndarray
    """Its total duty ``q_req / shr`` [kW]."""
    q_coil_eq_kw: np.ndarray
    """The total duty at the fitted UA (:func:`equivalent_duty`) [kW] — the coil limit's input."""
    q_tes_kw: np.ndarray
    """The tank's discharge (building, back-off factor included) [kW]."""
    t_room_c: np.ndarray
    rh_pct: np.ndarray
    t_lim_c: np.ndarray
    """The limit on the tank outlet: the coil limit less the back-off and the plate exchanger's approach [°C]."""
    outlet_backoff_k: float
    capacity_kj_per_k: float
    """Tank heat capacity ``V rho c_p`` [kJ/K]."""
    coil_in_envelope: np.ndarray


def profile_expressions(models: Submodels, base: dict, settings, backoffs, *, dq=0.0, dt_room=0.0, coil_fn=None):
    """The constraints' inputs from base profiles (numpy or CasADi), in one place.

    Parameters
    ----------
    models : Submodels
    base : dict
        :data:`PROFILE_FIELDS` -> arrays or symbols (N).
    settings : sequence
        :attr:`Settings.NAMES` values (numbers or symbols).
    backoffs : sequence
        ``(load_factor, limit_k, outlet_k)``.
    dq, dt_room : optional
        Shaping mode's deviations of the sensible load [kW] and the room temperature [K].
    coil_fn : casadi.Function, optional
        The coil limit of symbolic profiles (default :attr:`Submodels.coil_fn`).

    Returns
    -------
    dict
        ``q_req_kw, q_coil_kw, q_coil_eq_kw, q_tes_kw, t_room_c, rh_pct, t_lim_c, capacity_kj_per_k,
        outlet_k`` (plus ``t_room_fixed_c`` and ``q_req_fixed_kw``, the values without deviations, and
        ``t_coil_in_c``, ``rh_coil_in_pct``, the air state the coil limit is evaluated at, and
        ``q_coil_eq_fixed_kw``, the coil limit's duty input at the fixed trajectory).
    """
    load_scale, volume, ua_scale, shr, _lo, _up, bias = settings
    load_factor, limit_k, outlet_k = backoffs
    q_fixed = load_scale * (base["q_req_kw"] + bias * base["dq_dbias_kw_k"])
    t_fixed = base["t_room_c"] + bias * base["dt_room_dbias"]
    q_req = q_fixed + dq
    t_room = t_fixed + dt_room
    rh = psy.relative_humidity_pct(t_room, base["w_room"], base["p_pa"])
    q_coil = q_req / shr
    t_oa = base["t_oa_c"] + bias

    def coil_in(q, t, rh_):
        if models.coil_inputs is not None:
            return models.coil_inputs(q, t, base["w_room"], t_oa, base["w_oa"], base["p_pa"], shr=shr)
        return q / shr, t, rh_

    q_in, t_in, rh_in = coil_in(q_req, t_room, rh)
    q_eq = equivalent_duty(q_in, ua_scale, models.reference_ntu)
    # the same at the fixed trajectory (no deviation): what the shaping mode's duty bound keeps within reach
    q_eq_fixed = equivalent_duty(coil_in(q_fixed, t_fixed, psy.relative_humidity_pct(t_fixed, base["w_room"],
                                                                                      base["p_pa"]))[0],
                                 ua_scale, models.reference_ntu)
    if _is_casadi(q_eq, t_in, rh_in):
        ca = _ca()
        n = q_eq.numel() if hasattr(q_eq, "numel") else len(q_eq)
        limit = (coil_fn or models.coil_fn).map(n)
        t_lim = limit(ca.reshape(q_eq, 1, n), ca.reshape(t_in, 1, n), ca.reshape(rh_in, 1, n)).T
    else:
        q_eq, t_in, rh_in, t_room = (np.asarray(a, float) for a in (q_eq, t_in, rh_in, t_room))
        t_lim = coil_limit_c(models, q_eq, t_in, rh_in)
    if models.tank_load is not None:
        q_tes = load_factor * models.tank_load.discharge_kw(q_req, t_oa, t_room, base["oa_latent_kw"])
    else:
        q_tes = models.building_scale * q_coil * load_factor
    t_lim = t_lim - limit_k
    if models.plate_hx is not None:
        t_lim = t_lim - models.plate_hx.approach_k(q_tes)
    return {"q_req_kw": q_req, "q_coil_kw": q_coil, "q_coil_eq_kw": q_eq,
            "q_tes_kw": q_tes, "t_room_c": t_room, "rh_pct": rh,
            "t_lim_c": t_lim, "capacity_kj_per_k": models.tes.capacity_kj_per_k_ * volume / models.tes.volume_m3,
            "outlet_k": outlet_k, "t_room_fixed_c": t_fixed, "q_req_fixed_kw": q_fixed, "t_coil_in_c": t_in,
            "rh_coil_in_pct": rh_in, "q_coil_eq_fixed_kw": q_eq_fixed}


def backoff_values(backoffs: Backoffs | None) -> tuple[float, float, float]:
    """``(load_factor, limit_k, outlet_k)``; no margins for None."""
    if backoffs is None:
        return (1.0, 0.0, 0.0)
    return (float(backoffs.load_factor), float(backoffs.limit_k), float(backoffs.outlet_k))


def in_envelope(models: Submodels, q_kw, t_room_c, rh_pct) -> np.ndarray:
    """Whether each step's coil inputs lie inside the smooth limit's fitted ``input_bounds_``."""
    inside = np.ones(np.size(q_kw), bool)
    bounds = getattr(models.coil_limit, "input_bounds_", None) or {}
    for name, a in zip(("q_req_kw", "t_ra_c", "rh_ra_pct"), (q_kw, t_room_c, rh_pct)):
        if name in bounds:
            lo, hi = bounds[name]
            inside &= (np.asarray(a) >= lo) & (np.asarray(a) <= hi)
    return inside


def derive(profiles: DayProfiles, settings: Settings, backoffs: Backoffs | None = None) -> Derived:
    """:class:`Derived` of a day (numerically, through :func:`profile_expressions`)."""
    base = {f: getattr(profiles, f) for f in PROFILE_FIELDS}
    e = profile_expressions(profiles.models, base, settings.vector(), backoff_values(backoffs))
    return Derived(e["q_req_kw"], e["q_coil_kw"], e["q_coil_eq_kw"], e["q_tes_kw"], e["t_room_c"], e["rh_pct"],
                   e["t_lim_c"], float(e["outlet_k"]), float(e["capacity_kj_per_k"]),
                   in_envelope(profiles.models, e["q_coil_eq_kw"], e["t_coil_in_c"], e["rh_coil_in_pct"]))


def day_profiles(models: Submodels, day_frame: pd.DataFrame, t_room0_c: float | None = None) -> DayProfiles:
    """The base forecast of one day from its forecast inputs.

    Parameters
    ----------
    models : Submodels
    day_frame : DataFrame
        One calendar day at the zone model's step (the whole day: the RC model runs from
        midnight); only the forecast inputs are read (the RC model's inputs and the humidity
        model's ``t_oa_c, rh_oa_pct, p_oa_pa, t_set_c, fan_on``).
    t_room0_c : float, optional
        Room temperature at the frame's first step [°C]; default the frame's first ``t_ra_c``
        (a forecast frame has none: see :func:`tescharge.planning.plan.plan_profiles`).

    Returns
    -------
    DayProfiles
        Over the day's operating steps, which must be consecutive: the BAS schedule's occupied
        steps (``occupied_on``) where the frame has them, else the fan's (``fan_on``). The AHUs may
        run before occupancy (an optimal start); the plan covers the occupied period.
    """
    if not isinstance(day_frame, pd.DataFrame) or "fan_on" not in day_frame.columns:
        raise InputError("day_profiles: day_frame must be a DataFrame with a fan_on column")
    on = operating_mask(day_frame)
    if not on.any():
        raise InputError(f"day_profiles: {day_frame.index[0].date()} has no operating step")
    idx = np.flatnonzero(on)
    if np.any(np.diff(idx) != 1):
        raise InputError(f"day_profiles: the operating steps of {day_frame.index[0].date()} are not consecutive")
    zone = models.zone_load.predict(day_frame, t_room0=t_room0_c)
    biased = day_frame.copy()
    biased["t_oa_c"] = biased["t_oa_c"] + OA_BIAS_PROBE_K
    zone_b = models.zone_load.predict(biased, t_room0=t_room0_c)
    hum = models.humidity.forecast(day_frame, t_room_c=zone["t_room_c"])
    step_s = float(pd.Timedelta(day_frame.index[1] - day_frame.index[0]).total_seconds())
    q = zone["q_req_kw"].to_numpy(float)
    t = zone["t_room_c"].to_numpy(float)
    p_pa = day_frame["p_oa_pa"].to_numpy(float) if "p_oa_pa" in day_frame.columns else np.full(len(day_frame),
                                                                                                  psy.P_ATM_PA)
    t_oa = day_frame["t_oa_c"].to_numpy(float)[on]
    w_oa = psy.humidity_ratio(t_oa, day_frame["rh_oa_pct"].to_numpy(float)[on], p_pa[on])
    latent = np.zeros(int(on.sum()))
    if models.tank_load is not None:
        latent = models.tank_load.latent_kw(w_oa, p_pa[on])
    return DayProfiles(day_frame.index[on], step_s, q_req_kw=q[on],
                       dq_dbias_kw_k=(zone_b["q_req_kw"].to_numpy(float) - q)[on] / OA_BIAS_PROBE_K,
                       t_room_c=t[on], dt_room_dbias=(zone_b["t_room_c"].to_numpy(float) - t)[on] / OA_BIAS_PROBE_K,
                       w_room=hum["w_room"].reindex(day_frame.index[on]).to_numpy(float), p_pa=p_pa[on],
                       t_set_c=day_frame["t_set_c"].to_numpy(float)[on], t_oa_c=t_oa, w_oa=w_oa, oa_latent_kw=latent,
                       models=models)

r"""The day-ahead problem in its **fixed** mode (DESIGN.md §4): the paper's problem.

The setpoint schedule is given, so the day's loads and air states come from the
submodels (zone load RC model, indoor humidity model), and only ``T0`` — the
tank's average temperature at the start of operation, i.e. the charge setpoint —
is free:

.. math::

    \max_{T_0}\; T_0 \quad\text{s.t.}\quad
    T_{avg}(k+1) = T_{avg}(k) + Q_{tes}(k)\,\Delta t/(M c_p),\; T_{avg}(0) = T_0,\\
    \max\{g(T_{avg}(k+1)),\,T_0\} \le T_{lim,s}(Q_{coil}(k), T_{room}(k), RH(k)),\; k = 0..N-1,\\
    \max\{g_{end}(T_{avg}(N), T_{avg}(N) - T_0, LR),\,T_0\} \le 17,\qquad 5 \le T_0 \le 13.

Conventions (read before comparing with other code)
---------------------------------------------------
* **The coil check of step k uses the tank state at the END of interval k**,
  ``T_avg(k+1)``: the water the coil sees late in the interval is the warmest of
  it, so this is the conservative choice (the TES submodel's own forecast,
  :meth:`TESModel.simulate_day`, pairs step ``k`` with ``T_avg(k)``; the two
  differ by one step's rise, about 0.02-0.06 K on the emulated season). Then
  ``rise_k = sum_{j<=k} Q_tes(j) Δt / (M c_p)``.
* **Floor at the start** (:attr:`TESModel.floor_at_start`): a fully charged tank
  holds no water colder than its charge, so the outlet is ``max(g(T_avg), T0)``;
  in the NLP that is the separate linear constraint ``T0 <= T_lim(k)`` (and
  ``T0 <= 17``, implied by the bound ``T0 <= 13`` and therefore not written).
* **Eq. 13 outside its fitted range** continues along its tangent
  (``TESModel.outlet_c(..., extrapolate="linear")``), which keeps it monotone
  everywhere and makes :meth:`TESModel.inverse_outlet_c` (``"linear"``) its exact
  inverse; the NLP uses the same C¹ function, so NLP, bisection and closed form
  solve the same problem.
* **Eq. 14** uses ``LR = sum_k Q_tes(k) Δt / (N Δt)`` = the mean discharge [kW]
  (``TESModel.simulate_day``) and ``ΔT = T_avg(N) - T0``.
* **Loads.** ``q_tes_kw`` (the tank's discharge) is the building coil load
  ``building_load_kw(q_req, shr=SHR)`` = reference-floor sensible load / SHR ×
  5 floors; ``q_coil_kw`` (the coil limit's duty) is the reference floor's total
  duty ``q_req / SHR``.

Scaling of the NLP
------------------
Decision vector ``z = (T_avg(0..N) - 10 °C) / 5 K`` (T0 = 5..13 °C ↔ z0 = -1..0.6);
duties enter the parameter vector in units of 100 kW; constraint residuals are in K;
the objective is ``-z0``. Bounds on ``T0`` are variable bounds, not constraints.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from ..surrogates.data import SHR
from ..surrogates.tes import end_outlet_poly_c, outlet_poly_c, outlet_slope
from ..surrogates.zone_load import building_load_kw

T0_MIN_C = 5.0
"""Lowest charge setpoint [°C] (DESIGN.md §4)."""
T0_MAX_C = 13.0
"""Highest charge setpoint [°C]."""
T_END_MAX_C = 17.0
"""Discharge limit: the outlet at the end of operation [°C]."""

T_REF_C = 10.0
"""Offset of the scaled temperature decision ``z = (T - T_REF_C) / T_SCALE_K``."""
T_SCALE_K = 5.0
"""Scale of the temperature decisions [K]."""
Q_SCALE_KW = 100.0
"""Unit of the duties in the parameter vector [kW]."""


@dataclass
class Submodels:
    """The fitted submodels the fixed mode needs.

    Attributes
    ----------
    humidity : IndoorHumidityModel
    zone_load : ZoneLoadModel
    coil_limit : SmoothCoilLimit
        The smoothed coil limit ``T_lim,s(q_req_kw, t_ra_c, rh_ra_pct)``.
    tes : TESModel
    """

    humidity: object
    zone_load: object
    coil_limit: object
    tes: object
    coil_form: str = "sx"
    """Form of the coil limit's CasADi function (``SmoothCoilLimit.casadi_function``): ``"sx"`` (the
    piecewise-cubic expression; continues the end pieces outside the envelope) or ``"bspline"``
    (CasADi's native node, faster; clamps to a box slightly larger than the envelope). The
    profiles' ``t_lim_c`` and the NLP always use the same form."""
    backoffs: object = None
    """:class:`~tescharge.formulation.settings.Backoffs` measured at calibration (robust mode), or None."""

    @classmethod
    def load(cls, directory, coil_form: str = "sx") -> "Submodels":
        """Load ``humidity.json, zone_load.json, smooth_coil.json, tes.json`` (and ``backoffs.json`` when
        present) from ``directory`` (as written by ``experiments/submodel_validation.py --out DIR`` under
        ``DIR/models``)."""
        from ..surrogates import IndoorHumidityModel, SmoothCoilLimit, TESModel, ZoneLoadModel

        import json

        from .settings import Backoffs

        d = Path(directory)
        backoffs = None
        if (d / "backoffs.json").exists():
            backoffs = Backoffs.from_dict(json.loads((d / "backoffs.json").read_text()))
        return cls(IndoorHumidityModel.load(d / "humidity.json"), ZoneLoadModel.load(d / "zone_load.json"),
                   SmoothCoilLimit.load(d / "smooth_coil.json"), TESModel.load(d / "tes.json"), coil_form, backoffs)


@dataclass
class DayProfiles:
    """One day's forecast over its operating steps (the fixed mode's data).

    Attributes
    ----------
    times : DatetimeIndex, (N,)
        Start of each operating step (BAS label convention).
    step_s : float
        Step length [s].
    q_tes_kw : ndarray (N,)
        Tank discharge = building coil load (5 floors, total duty) [kW].
    q_coil_kw : ndarray (N,)
        Reference floor's total coil duty ``q_req / SHR`` [kW] (input of the coil limit).
    t_room_c : ndarray (N,)
        Room (return-air) temperature from the RC model [°C].
    rh_pct : ndarray (N,)
        Return-air relative humidity from the humidity model [%].
    t_lim_c : ndarray (N,)
        Smoothed coil limit at the step's inputs [°C] (the same CasADi function the NLP embeds,
        evaluated numerically).
    coil_in_envelope : ndarray of bool (N,)
        Whether ``(q_coil_kw, t_room_c, rh_pct)`` lies inside the smooth limit's fitted
        ``input_bounds_``; outside it ``t_lim_c`` is an extrapolation of the spline's end
        pieces (``"sx"``) or a clamp (``"bspline"``) and should not be trusted.
    models : Submodels
        The submodels the profiles came from (not compared, not shown).
    """

    times: pd.DatetimeIndex
    step_s: float
    q_tes_kw: np.ndarray
    q_coil_kw: np.ndarray
    t_room_c: np.ndarray
    rh_pct: np.ndarray
    t_lim_c: np.ndarray
    coil_in_envelope: np.ndarray
    models: Submodels = field(repr=False, compare=False)

    @property
    def n_steps(self) -> int:
        return int(len(self.q_tes_kw))

    @property
    def date(self):
        return self.times[0].date()

    def scaled(self, load_factor: float) -> "DayProfiles":
        """The same day with both duties multiplied by ``load_factor`` (coil limit recomputed)."""
        return make_profiles(self.models, self.times, self.step_s, self.q_tes_kw * load_factor,
                             self.q_coil_kw * load_factor, self.t_room_c, self.rh_pct)


def coil_limit_c(models: Submodels, q_coil_kw, t_room_c, rh_pct) -> np.ndarray:
    """The smoothed coil limit [°C] through its CasADi function (numerically), vectorised."""
    fn = models.coil_limit.casadi_function(form=models.coil_form)
    q = np.asarray(q_coil_kw, float).ravel()
    out = fn.map(q.size)(q[None, :], np.asarray(t_room_c, float).ravel()[None, :],
                         np.asarray(rh_pct, float).ravel()[None, :])
    return np.asarray(out, float).ravel()


def make_profiles(models: Submodels, times, step_s, q_tes_kw, q_coil_kw, t_room_c, rh_pct) -> DayProfiles:
    """:class:`DayProfiles` from given arrays (computes ``t_lim_c``)."""
    arrays = [np.asarray(a, float).ravel().copy() for a in (q_tes_kw, q_coil_kw, t_room_c, rh_pct)]
    n = arrays[0].size
    if any(a.size != n for a in arrays) or len(times) != n or n == 0:
        raise ValueError("make_profiles: all profiles need the same, non-zero length")
    if not all(np.isfinite(a).all() for a in arrays):
        raise ValueError("make_profiles: non-finite forecast values")
    inside = np.ones(n, bool)
    bounds = getattr(models.coil_limit, "input_bounds_", None) or {}
    for name, a in zip(("q_req_kw", "t_ra_c", "rh_ra_pct"), arrays[1:]):
        if name in bounds:
            lo, hi = bounds[name]
            inside &= (a >= lo) & (a <= hi)
    return DayProfiles(pd.DatetimeIndex(times), float(step_s), *arrays,
                       t_lim_c=coil_limit_c(models, arrays[1], arrays[2], arrays[3]), coil_in_envelope=inside,
                       models=models)


def day_profiles(models: Submodels, day_frame: pd.DataFrame) -> DayProfiles:
    """The fixed mode's forecast of one day from its forecast inputs.

    Parameters
    ----------
    models : Submodels
    day_frame : DataFrame
        One calendar day at 5 min (the whole day: the RC model runs from midnight);
        only the forecast inputs are read (weather, ``t_set_c``, ``fan_on``; the RC
        model's inputs and the humidity model's ``t_oa_c, rh_oa_pct, p_oa_pa``).

    Returns
    -------
    DayProfiles
        Over the day's operating (``fan_on``) steps.
    """
    on = day_frame["fan_on"].to_numpy(float) > 0.5
    if not on.any():
        raise ValueError("day_profiles: the day has no operating step")
    zone = models.zone_load.predict(day_frame)
    hum = models.humidity.forecast(day_frame, t_room_c=zone["t_room_c"])
    q_req = zone["q_req_kw"].to_numpy(float)[on]
    step_s = float(pd.Timedelta(day_frame.index[1] - day_frame.index[0]).total_seconds())
    return make_profiles(models, day_frame.index[on], step_s, building_load_kw(q_req, shr=SHR), q_req / SHR,
                         zone["t_room_c"].to_numpy(float)[on], hum["rh_ra_pct"].to_numpy(float))


# ---------------------------------------------------------------------------------------------
# the problem, numerically (simulation, closed form)
# ---------------------------------------------------------------------------------------------
def outlet_linear_c(tes, t_avg_c):
    """Eq. 13 with tangent continuation outside the fitted range (numpy or CasADi)."""
    c = tes.outlet_coef_
    lo, hi = tes.input_bounds_["t_avg_c"]
    if isinstance(t_avg_c, (np.ndarray, float, int, list)):
        return np.asarray(tes.outlet_c(np.asarray(t_avg_c, float), extrapolate="linear"), float)
    import casadi as ca

    low = outlet_poly_c(lo, c) + outlet_slope(lo, c) * (t_avg_c - lo)
    high = outlet_poly_c(hi, c) + outlet_slope(hi, c) * (t_avg_c - hi)
    return ca.if_else(t_avg_c < lo, low, ca.if_else(t_avg_c > hi, high, outlet_poly_c(t_avg_c, c)))


def rise_k(profiles: DayProfiles) -> np.ndarray:
    """Rise of the tank average at the END of each step, ``sum_{j<=k} Q(j) Δt / C`` [K], shape (N,)."""
    cap = profiles.models.tes.capacity_kj_per_k_
    return np.cumsum(profiles.q_tes_kw) * (profiles.step_s / cap)


def evaluate(profiles: DayProfiles, t0_c: float) -> dict:
    """Forward simulation at charge ``t0_c``: every constraint's two sides.

    Returns
    -------
    dict
        ``t_avg_c`` (N+1 states), ``t_out_eq13_c`` (N, eq. 13 at the END-of-interval state),
        ``t_out_c`` (N, floored at ``t0_c`` when the TES model floors), ``t_lim_c`` (N),
        ``t_out_end_c`` (eq. 14, floored likewise), ``t_out_end_eq14_c``, ``rise_k``,
        ``load_rate_kw``, ``violation_k`` (max over the checks of lhs - rhs; <= 0 feasible),
        ``coil_slack_k`` (N, ``t_lim - t_out``), ``end_slack_k``.
    """
    tes = profiles.models.tes
    t0 = float(t0_c)
    t_avg = t0 + np.concatenate([[0.0], rise_k(profiles)])
    g = outlet_linear_c(tes, t_avg[1:])
    floor = t0 if tes.floor_at_start else -np.inf
    t_out = np.maximum(g, floor)
    rise = float(t_avg[-1] - t0)
    lr = float(np.mean(profiles.q_tes_kw))
    end = float(tes.end_outlet_c(t_avg[-1], rise, lr))
    end_f = max(end, floor)
    coil_slack = profiles.t_lim_c - t_out
    end_slack = T_END_MAX_C - end_f
    return {"t_avg_c": t_avg, "t_out_eq13_c": g, "t_out_c": t_out, "t_lim_c": profiles.t_lim_c.copy(),
            "t_out_end_c": end_f, "t_out_end_eq14_c": end, "rise_k": rise, "load_rate_kw": lr,
            "coil_slack_k": coil_slack, "end_slack_k": end_slack,
            "violation_k": float(max(-coil_slack.min(), -end_slack))}


def trajectory_frame(profiles: DayProfiles, ev: dict) -> pd.DataFrame:
    """The Result's trajectory: one row per coil check (its ``t_out_c`` and ``t_lim_c`` are the two
    sides of that step's check; ``t_avg_c`` is the end-of-interval state that check uses)."""
    return pd.DataFrame({
        "time": profiles.times, "q_tes_kw": profiles.q_tes_kw, "t_avg_start_c": ev["t_avg_c"][:-1],
        "t_avg_c": ev["t_avg_c"][1:], "t_out_eq13_c": ev["t_out_eq13_c"], "t_out_c": ev["t_out_c"],
        "t_lim_c": ev["t_lim_c"], "slack_k": ev["coil_slack_k"], "t_room_c": profiles.t_room_c,
        "rh_pct": profiles.rh_pct, "q_coil_kw": profiles.q_coil_kw, "coil_in_envelope": profiles.coil_in_envelope})


def closed_form_t0(profiles: DayProfiles, t0_max_c: float = T0_MAX_C) -> tuple[float, str, int | None]:
    """The fixed mode's closed form, without the lower bound.

    ``T0* = min(13, min_k[g^-1(T_lim,k) - rise_k], min_k T_lim,k, end-limit solution)``
    (the ``min_k T_lim,k`` term only when the TES model floors at the start). The end
    limit eq. 14 ``<= 17`` is quadratic in ``T0`` at fixed rise and load rate: the
    answer is the largest ``T0`` below the other limits where it holds (roots of the
    quadratic), ``-inf`` if none.

    Returns
    -------
    (t0_c, binding, step)
        ``binding`` in {"upper bound", "coil", "floor", "end"}; ``step`` the binding coil
        step (or None). ``t0_c < 5`` (or ``-inf``) means the day is infeasible.
    """
    tes = profiles.models.tes
    rise = rise_k(profiles)
    coil = tes.inverse_outlet_c(profiles.t_lim_c, out_of_range="linear") - rise
    cands = [(float(t0_max_c), "upper bound", None), (float(coil.min()), "coil", int(np.argmin(coil)))]
    if tes.floor_at_start:
        cands.append((float(profiles.t_lim_c.min()), "floor", int(np.argmin(profiles.t_lim_c))))
        cands.append((T_END_MAX_C, "floor", None))
    u, binding, step = min(cands, key=lambda c: c[0])
    r_n = float(rise[-1])
    lr = float(np.mean(profiles.q_tes_kw))
    a, b, c, d, e, f = (float(v) for v in tes.end_coef_)

    def end_excess(t0):
        return end_outlet_poly_c(t0 + r_n, r_n, lr, tes.end_coef_) - T_END_MAX_C

    if end_excess(u) <= 0.0:
        return u, binding, step
    # a (T0 + R)^2 + b (T0 + R) + const - 17 = 0, in T0
    const = c * r_n + (d + e * r_n) * lr + f - T_END_MAX_C
    coeffs = [a, 2 * a * r_n + b, a * r_n ** 2 + b * r_n + const]
    roots = np.roots(coeffs) if abs(a) > 0 else np.roots(coeffs[1:])
    best = -np.inf
    for r in roots:
        if abs(r.imag) > 1e-12 or r.real > u:
            continue
        r = float(r.real)
        if end_excess(r - 1e-6) <= 0.0:
            best = max(best, r)
    return best, "end", None


# ---------------------------------------------------------------------------------------------
# the NLP
# ---------------------------------------------------------------------------------------------
DEFAULT_IPOPT = {"tol": 1e-10, "constr_viol_tol": 1e-10, "acceptable_iter": 0, "linear_solver": "mumps",
                 "print_level": 0, "sb": "yes", "max_iter": 200}
"""Ipopt options of :class:`FixedModeProblem` (``acceptable_iter=0`` turns acceptable termination off)."""


class FixedModeProblem:
    """The fixed-mode NLP for ``n_steps`` steps of ``step_s``, built once; each day is a parameter vector.

    Parameters
    ----------
    n_steps : int
        Operating steps N.
    step_s : float
        Δt [s].
    models : Submodels
        Fitted submodels (the TES correlations and the smoothed coil limit are embedded).
    ipopt_options : dict, optional
        Overrides of :data:`DEFAULT_IPOPT`.

    Attributes
    ----------
    solver : casadi.Function
        The raw ``nlpsol`` (Ipopt, MUMPS). Decision ``z`` (N+1), parameter ``p`` (4N):
        ``[q_tes/100 kW, q_coil/100 kW, t_room_c, rh_pct]``.
    lbx, ubx, lbg, ubg : ndarray
        Bounds (T0 bounds on ``z0``; the states are free).
    constraint_blocks : dict
        Slices of ``g``: ``dynamics`` (= 0), ``coil`` (<= 0), ``floor`` (<= 0, if the TES model
        floors), ``end`` (<= 0); all residuals in K except ``dynamics`` (scaled, -).
    build_s : float
        Build time [s].
    """

    def __init__(self, n_steps: int, step_s: float, models: Submodels, *, ipopt_options: dict | None = None,
                 t0_bounds_c=(T0_MIN_C, T0_MAX_C)):
        import casadi as ca

        t_start = time.perf_counter()
        self.n_steps = n = int(n_steps)
        self.step_s = float(step_s)
        self.models = models
        self.t0_bounds_c = (float(t0_bounds_c[0]), float(t0_bounds_c[1]))
        self.ipopt_options = {**DEFAULT_IPOPT, **(ipopt_options or {})}
        tes = models.tes
        cap = tes.capacity_kj_per_k_
        z = ca.MX.sym("z", n + 1)
        p = ca.MX.sym("p", 4 * n)
        q_tes, q_coil, t_room, rh = (p[i * n:(i + 1) * n] for i in range(4))
        t = T_REF_C + T_SCALE_K * z
        t0 = t[0]
        dyn = z[1:] - z[:-1] - q_tes * (Q_SCALE_KW * self.step_s / (cap * T_SCALE_K))
        t_lim = models.coil_limit.casadi_function(form=models.coil_form).map(n)(
            (Q_SCALE_KW * q_coil).T, t_room.T, rh.T).T
        g_out = ca.Function("g_lin", [x := ca.SX.sym("t")], [outlet_linear_c(tes, x)]).map(n)
        coil = g_out(t[1:].T).T - t_lim
        rise_n = t[n] - t0
        lr = Q_SCALE_KW * ca.sum1(q_tes) / n
        end = end_outlet_poly_c(t[n], rise_n, lr, tes.end_coef_) - T_END_MAX_C
        blocks = [("dynamics", dyn), ("coil", coil)]
        if tes.floor_at_start:
            blocks.append(("floor", t0 - t_lim))
        blocks.append(("end", end))
        self.constraint_blocks, start = {}, 0
        for name, expr in blocks:
            self.constraint_blocks[name] = slice(start, start + expr.numel())
            start += expr.numel()
        g = ca.vertcat(*[e for _, e in blocks])
        self.lbg = np.full(start, -np.inf)
        self.ubg = np.zeros(start)
        self.lbg[self.constraint_blocks["dynamics"]] = 0.0
        self.lbx = np.full(n + 1, -np.inf)
        self.ubx = np.full(n + 1, np.inf)
        self.lbx[0], self.ubx[0] = self.scale_t(self.t0_bounds_c[0]), self.scale_t(self.t0_bounds_c[1])
        self.solver = ca.nlpsol("fixed_mode", "ipopt", {"x": z, "p": p, "f": -z[0], "g": g},
                                {"ipopt": self.ipopt_options, "print_time": False})
        self.t_lim_fn = ca.Function("t_lim_day", [p], [t_lim])
        self.build_s = time.perf_counter() - t_start
        self.solver_version = f"Ipopt via CasADi {ca.__version__}"

    @staticmethod
    def scale_t(t_c):
        return (np.asarray(t_c, float) - T_REF_C) / T_SCALE_K

    @staticmethod
    def unscale_t(z):
        return T_REF_C + T_SCALE_K * np.asarray(z, float)

    def parameters(self, profiles: DayProfiles) -> np.ndarray:
        """The parameter vector ``p`` of one day."""
        if profiles.n_steps != self.n_steps or abs(profiles.step_s - self.step_s) > 1e-9:
            raise ValueError(f"FixedModeProblem: built for N={self.n_steps}, Δt={self.step_s} s; the day has "
                             f"N={profiles.n_steps}, Δt={profiles.step_s} s")
        return np.concatenate([profiles.q_tes_kw / Q_SCALE_KW, profiles.q_coil_kw / Q_SCALE_KW,
                               profiles.t_room_c, profiles.rh_pct])

    def initial_guess(self, profiles: DayProfiles, t0_c: float) -> np.ndarray:
        """Scaled states of the forward simulation from ``t0_c`` (exactly feasible dynamics)."""
        return self.scale_t(float(t0_c) + np.concatenate([[0.0], rise_k(profiles)]))

    def _check_models(self, profiles: DayProfiles) -> None:
        if profiles.models is not self.models:
            raise ValueError("FixedModeProblem: the profiles come from other submodels than the problem's")


_PROBLEMS: dict = {}


def problem_for(profiles: DayProfiles, **kwargs) -> FixedModeProblem:
    """A cached :class:`FixedModeProblem` for the profiles' N, Δt and submodels (built on first use).

    ``problem.built_now`` tells whether this call built it."""
    key = (profiles.n_steps, profiles.step_s, id(profiles.models), tuple(sorted(kwargs.get("ipopt_options",
                                                                                           {}).items())))
    prob = _PROBLEMS.get(key)
    if prob is None or prob.models is not profiles.models:
        prob = _PROBLEMS[key] = FixedModeProblem(profiles.n_steps, profiles.step_s, profiles.models, **kwargs)
        prob.built_now = True
    else:
        prob.built_now = False
    return prob

r"""The fixed mode numerically (DESIGN.md §4): forward simulation and closed form of the paper's problem.

The setpoint schedule is given, so the day's loads and air states come from the
submodels (zone load RC model, indoor humidity model), and only ``T0`` — the
tank's average temperature at the start of operation, i.e. the charge setpoint —
is free:

.. math::

    \max_{T_0}\; T_0 \quad\text{s.t.}\quad
    T_{avg}(k+1) = T_{avg}(k) + Q_{tes}(k)\,\Delta t/(M c_p),\; T_{avg}(0) = T_0,\\
    g(T_0, T_{avg}(k+1)) + b_{out} \le T_{lim,s}(\cdot) - b_{lim} - \Delta T_{app}(Q_{tes}(k)),\; k = 0..N-1,\\
    g(T_0, T_{avg}(N)) + b_{out} \le 17,\qquad 5 \le T_0 \le 13,

with ``g`` the TES model's operating outlet (:meth:`TESModel.operating_outlet_c`): the mixing form
``g(T0, T_avg)`` by default, whose value at the last state is also the end-of-day outlet (one end
limit, on the outlet the trajectory predicts); with ``outlet_form="eq13"`` the paper's
``max{g(T_avg), T0}`` during operation and eq. 14 at the end.

Conventions (read before comparing with other code)
---------------------------------------------------
* **The coil check of step k uses the tank state at the END of interval k**,
  ``T_avg(k+1)``: the water the coil sees late in the interval is the warmest of
  it, so this is the conservative choice (the TES submodel's own forecast,
  :meth:`TESModel.simulate_day`, pairs step ``k`` with ``T_avg(k)``; the two
  differ by one step's rise, ``Q_tes Δt / (M c_p)``: hundredths of a kelvin). Then
  ``rise_k = sum_{j<=k} Q_tes(j) Δt / (M c_p)``.
* **Floor at the start** (eq. 13 form only, :attr:`TESModel.start_floor`): a fully charged tank
  holds no water colder than its charge, so the outlet is ``max(g(T_avg), T0)``;
  in the NLP that is the separate linear constraint ``T0 <= T_lim(k)`` (and
  ``T0 <= 17``, implied by the bound ``T0 <= 13`` and therefore not written).
* **Eq. 13 outside its fitted range** continues along its tangent
  (``TESModel.outlet_c(..., extrapolate="linear")``), which keeps it monotone
  everywhere and makes :meth:`TESModel.inverse_outlet_c` (``"linear"``) its exact
  inverse; the NLP uses the same C¹ function, so NLP, bisection and closed form
  solve the same problem.
* **The mixing form** is strictly increasing in ``T0`` at fixed rise, so the closed form's coil
  term is a root per step (:meth:`TESModel.largest_start_c`, bisection to 1e-12 K).
* **Eq. 14** uses ``LR = sum_k Q_tes(k) Δt / (N Δt)`` = the mean discharge [kW]
  (``TESModel.simulate_day``) and ``ΔT = T_avg(N) - T0``.
* **Loads** (:mod:`tescharge.formulation.profiles`): ``q_tes_kw`` (the tank's
  discharge) is the tank-load model's forecast for the whole building; the coil limit
  is evaluated at the mixed air and the coil's duty (:mod:`tescharge.surrogates.coil_inputs`),
  less the plate exchanger's approach.
* **Robust mode, one forecast**: the same functions with the back-offs
  (:class:`~tescharge.formulation.settings.Backoffs`): discharge × ``load_factor``,
  ``T_lim - limit_k``, outlet ``+ outlet_k``.

The NLP of every mode is :class:`tescharge.formulation.problem.DayAheadProblem`.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from .problem import T0_MAX_C, T0_MIN_C, T_END_MAX_C  # noqa: F401  (re-exported)
from .profiles import DayProfiles, Derived, Submodels, coil_limit_c, day_profiles  # noqa: F401  (re-exported)
from .settings import Backoffs, Settings


# ---------------------------------------------------------------------------------------------
# the problem, numerically (simulation, closed form)
# ---------------------------------------------------------------------------------------------
def rise_k(profiles: DayProfiles, settings: Settings | None = None, backoffs: Backoffs | None = None,
           derived: Derived | None = None) -> np.ndarray:
    """Rise of the tank average at the END of each step, ``sum_{j<=k} Q(j) Δt / C`` [K], shape (N,)."""
    d = derived or profiles.derived(settings, backoffs)
    return np.cumsum(d.q_tes_kw) * (profiles.step_s / d.capacity_kj_per_k)


def evaluate(profiles: DayProfiles, t0_c: float, settings: Settings | None = None,
             backoffs: Backoffs | None = None, derived: Derived | None = None) -> dict:
    """Forward simulation at charge ``t0_c`` (fixed or robust mode, one forecast): every constraint's two sides.

    Returns
    -------
    dict
        ``t_avg_c`` (N+1 states), ``t_out_model_c`` (N, the TES model's operating outlet at the END-of-interval state),
        ``t_out_c`` (N, floored at ``t0_c`` when the TES model floors, plus the outlet back-off),
        ``t_lim_c`` (N, back-off included), ``t_out_end_c`` (eq. 14, floored likewise),
        ``t_out_end_model_c``, ``rise_k``, ``load_rate_kw``, ``violation_k`` (max over the checks
        of lhs - rhs; <= 0 feasible), ``coil_slack_k`` (N, ``t_lim - t_out``), ``end_slack_k``,
        ``derived`` (the :class:`Derived` inputs).
    """
    d = derived or profiles.derived(settings, backoffs)
    tes = profiles.models.tes
    t0 = float(t0_c)
    t_avg = t0 + np.concatenate([[0.0], rise_k(profiles, derived=d)])
    g = np.asarray(tes.operating_outlet_c(t0, t_avg[1:]), float)
    floor = t0 if tes.start_floor else -np.inf
    t_out = np.maximum(g, floor) + d.outlet_backoff_k
    rise = float(t_avg[-1] - t0)
    lr = float(np.mean(d.q_tes_kw))
    end = float(tes.end_check_c(t0, t_avg[-1], lr))
    end_f = max(end, floor) + d.outlet_backoff_k
    coil_slack = d.t_lim_c - t_out
    end_slack = T_END_MAX_C - end_f
    return {"t_avg_c": t_avg, "t_out_model_c": g, "t_out_c": t_out, "t_lim_c": d.t_lim_c.copy(),
            "t_out_end_c": end_f, "t_out_end_model_c": end, "rise_k": rise, "load_rate_kw": lr,
            "coil_slack_k": coil_slack, "end_slack_k": end_slack,
            "violation_k": float(max(-coil_slack.min(), -end_slack)), "derived": d}


def trajectory_frame(profiles: DayProfiles, ev: dict) -> pd.DataFrame:
    """The Result's trajectory: one row per coil check (its ``t_out_c`` and ``t_lim_c`` are the two
    sides of that step's check; ``t_avg_c`` is the end-of-interval state that check uses)."""
    d = ev["derived"]
    return pd.DataFrame({
        "time": profiles.times, "q_tes_kw": d.q_tes_kw, "t_avg_start_c": ev["t_avg_c"][:-1],
        "t_avg_c": ev["t_avg_c"][1:], "t_out_model_c": ev["t_out_model_c"], "t_out_c": ev["t_out_c"],
        "t_lim_c": ev["t_lim_c"], "slack_k": ev["coil_slack_k"], "t_room_c": d.t_room_c, "t_set_c": profiles.t_set_c,
        "rh_pct": d.rh_pct, "q_req_kw": d.q_req_kw, "q_coil_kw": d.q_coil_kw, "q_coil_eq_kw": d.q_coil_eq_kw,
        "coil_in_envelope": d.coil_in_envelope})


def closed_form_t0(profiles: DayProfiles, t0_max_c: float = T0_MAX_C, settings: Settings | None = None,
                   backoffs: Backoffs | None = None, derived: Derived | None = None) -> tuple[float, str, int | None]:
    """The fixed (and robust, one forecast) mode's closed form, without the lower bound.

    ``T0* = min(13, min_k T0_k(T_lim,k - b_out, rise_k), end-limit solution)``, ``T0_k`` the largest
    charge whose outlet after ``rise_k`` meets the limit (:meth:`TESModel.largest_start_c`). Mixing
    form: the end limit is the same root at the last state and ``17 - b_out``. Eq. 13 form:
    ``T0_k = g^-1(·) - rise_k``, plus ``min_k T_lim,k - b_out`` when the model floors at the start,
    and the end limit eq. 14 ``<= 17 - b_out`` is quadratic in ``T0`` at fixed rise and load rate:
    the answer is the largest ``T0`` below the other limits where it holds (roots of the
    quadratic), ``-inf`` if none.

    Returns
    -------
    (t0_c, binding, step)
        ``binding`` in {"upper bound", "coil", "start", "end"}; ``step`` the binding coil
        step (or None). ``t0_c < 5`` (or ``-inf``) means the day is infeasible.
    """
    d = derived or profiles.derived(settings, backoffs)
    tes = profiles.models.tes
    n = profiles.n_steps
    starts = _check_starts(profiles, d)
    coil = starts[:n]
    cands = [(float(t0_max_c), "upper bound", None), (float(coil.min()), "coil", int(np.argmin(coil)))]
    if tes.start_floor:
        lim = starts[n:2 * n]
        cands.append((float(lim.min()), "start", int(np.argmin(lim))))
        cands.append((T_END_MAX_C, "start", None))
    if tes.outlet_form == "mixing":
        # the end limit on the trajectory's own outlet: the same form at the last state
        cands.append((float(starts[-1]), "end", None))
        return min(cands, key=lambda c: c[0])
    r_n = float(rise_k(profiles, derived=d)[-1])
    lr = float(np.mean(d.q_tes_kw))
    t_end_max = T_END_MAX_C - d.outlet_backoff_k
    u, binding, step = min(cands, key=lambda c: c[0])
    if tes.end_outlet_c(u + r_n, r_n, lr) <= t_end_max:
        return u, binding, step
    return tes.eq14_largest_start_c(r_n, lr, t_end_max, u), "end", None


def fallback_t0(profiles, reference_c: float, settings: Settings | None = None, backoffs: Backoffs | None = None,
                max_warming_k: float = 0.5, t0_max_c: float = T0_MAX_C) -> float:
    """The charge for a day no charge can serve all day [°C]: the warmest one up to ``reference_c +
    max_warming_k`` that keeps every check the reference charge keeps.

    Each check (a step's coil limit, the start floor of the eq. 13 form, the end of operation) holds for every
    charge up to its own largest start (:func:`closed_form_t0`'s terms). The checks the reference charge
    ``reference_c`` already misses are lost to it as well; the answer is the smallest largest start of the
    others (eq. 13 form: the end check's is eq. 14's largest root), so that in the plan's view the day misses
    no check the reference charge would have met. A lost check's outlet still rises with the charge (at least
    1 K per K in the mixing form), so the warming is capped at ``max_warming_k``, and a day on which the
    reference charge keeps no check at all is given the reference charge. ``profiles``: one forecast or a
    list of them (the answer serves all).
    """
    ref = float(reference_c)
    best = min(float(t0_max_c), ref + float(max_warming_k))
    for pr in (list(profiles) if isinstance(profiles, (list, tuple)) else [profiles]):
        starts = _check_starts(pr, pr.derived(settings, backoffs))
        kept = starts[starts >= ref]
        best = min(best, float(kept.min())) if kept.size else ref
    return max(best, ref)


def _check_starts(profiles: DayProfiles, d: Derived) -> np.ndarray:
    """The largest charge each check holds at [°C]: every coil step, then (eq. 13 form with the start floor) the
    start-temperature checks, then the end of operation (``-inf`` where none holds)."""
    tes = profiles.models.tes
    rise = rise_k(profiles, derived=d)
    lim = d.t_lim_c - d.outlet_backoff_k
    parts = [np.asarray(tes.largest_start_c(lim, rise), float)]
    if tes.start_floor:
        parts.append(lim)
    parts.append(np.array([_end_start(tes, d, float(rise[-1]))]))
    return np.concatenate(parts)


def _end_start(tes, d: Derived, r_n: float) -> float:
    """The largest charge whose end-of-operation check holds after the day's rise ``r_n`` [K] [°C] (mixing form:
    the root at the last state; eq. 13 form: eq. 14's largest root); ``-inf`` if none."""
    t_end_max = T_END_MAX_C - d.outlet_backoff_k
    if tes.outlet_form == "mixing":
        return float(tes.largest_start_c(t_end_max, r_n))
    return tes.eq14_largest_start_c(r_n, float(np.mean(d.q_tes_kw)), t_end_max)


def end_limit_t0(profiles: DayProfiles, settings: Settings | None = None, backoffs: Backoffs | None = None,
                 derived: Derived | None = None) -> float:
    """The largest charge whose end-of-day check holds, the coil checks left aside [°C]; ``-inf`` if none.

    What a day no charge can serve all day may still be given: the warmest charge that keeps the
    tank's end-of-operation outlet at the discharge limit (mixing form: the root at the last state;
    eq. 13 form: eq. 14's quadratic, as in :func:`closed_form_t0`).
    """
    d = derived or profiles.derived(settings, backoffs)
    return _end_start(profiles.models.tes, d, float(rise_k(profiles, derived=d)[-1]))

r"""Thermal energy storage (TES) submodel: one energy state and two outlet correlations.

The paper's §3.5 [1]_ (DESIGN.md §3 item 4). The tank is one state, its average
temperature, driven by the discharge load (eq. 12, written so that the tank
warms as it discharges), and two output equations give the water leaving the
tank bottom:

* during operation, a cubic in the average temperature (eq. 13), fitted here
  **monotone non-decreasing** over its fitted range, because the day-ahead
  problem inverts it (closed form ``T0* = min_k [g^-1(T_lim,k) - rise_k]``,
  DESIGN.md §4);
* at the end of operation, a quadratic in the average temperature with the
  rise since the start and the load rate and their product (eq. 14).

Besides the physics and :class:`TESModel`, the module reads the BAS and the real
stratified tank's trend into one per-step layout and fits eqs. 12-14 to the real tank
(:func:`fit_real_tank`). The paper's Table 8 on a test split and on the real tank is
:mod:`tescharge.studies.validation.tes`.

What the BAS gives, and how it is read
--------------------------------------
* ``T_avg`` = the mean of the 16 layer sensors ``t_tes_l01_c .. t_tes_l16_c``
  (equally spaced, so the plain mean is the mass-weighted mean);
* the outlet = ``t_tes_sup_c``, the water leaving the tank bottom to the plate
  heat exchanger (``t_tes_bot_c``, TE15, is a layer sensor one sixteenth of the
  height above it and runs warmer once the thermocline arrives);
* the discharge ``Q_tes = m_tes c_p (t_tes_ret_c - t_tes_sup_c)`` while
  ``m_tes_kgs > 0`` (positive = discharge), else 0;
* the operating period of a day = its occupied steps (first to last;
  :func:`~tescharge.surrogates.data.operating_mask`: ``occupied_on``, else ``fan_on``):
  an optimal start runs the fans from as early as 05:00, while the heat pump may
  still charge, which the BAS discharge does not see;
  ``T0`` = the layer mean of the step *before* the first operating step (the
  tank at the start of operation), ``T_end`` = the layer mean of the step
  *after* the last one (the tank at rest right after the stop, the state
  ``T(N)``), the end-of-operation outlet = ``t_tes_sup_c`` of the last operating
  step (the last with flow);
* the **peak-load step** of a day (:func:`peak_step`) = the largest one-hour
  centred mean of ``Q_tes`` after the first hour of operation.  The first hour
  is left out because there the discharge is the morning pull-down of the
  secondary loop and the zones (in the emulated data several times the
  afternoon load for a 5-min step), a start-up transient that is the
  largest load of almost every day but not the building's peak demand.
  ``peak_skip_min=0`` and ``peak_window_min=5`` give the raw maximum.

Timing convention: BAS points are 5-min interval means labelled with the start
of the interval. The state ``T(k)`` is the tank at the start of step ``k``
(``T(0) = T0``); the outlet of step ``k`` is ``g(T(k))``. The fit pairs the
interval-mean layer average with the interval-mean outlet of the same label,
half a step (0.04 K at 280 kW) later than ``T(k)``: below the sensor noise.

Stratification collapse
-----------------------
On high-load days the thermocline leaves the tank and the profile mixes: the
outlet follows the average temperature instead of staying at the charge
temperature.  The emulator flags such days (its ``daily_summary``:
top-minus-bottom layer < 2 K with the top above 12 °C at the end of
operation); the BAS view has no flag, but the same rule applied to the BAS
layer sensors ``t_tes_l01_c``/``t_tes_l16_c`` (:func:`tes_days`, column
``collapsed``) finds them. A single cubic in ``T_avg`` cannot serve both
regimes: at the same ``T_avg`` the outlet stays near the charge on a stratified
day and near ``T_avg`` on a collapsed one. ``exclude_collapsed`` leaves those days out of the
eq. 13 fit (the paper's model was "trained on the stratification-maintained
patterns").

Calibration choices
-------------------
The figures behind them (energy-balance closure, the peak outlet's CV(RMSE) [2]_ per
choice) are the validation study's output (:mod:`tescharge.studies.validation.tes`,
:func:`energy_balance_closure`), not restated here:

* eq. 12 with the BAS discharge closes against the BAS layer mean to a small, steady
  positive residual per day, the tank's standby gain; the least-squares capacity is
  close to the nominal volume's (:data:`VOLUME_M3`);
* eq. 13 is fitted on each day's **peak-load step** (``fit_points="peak"``, the
  default) rather than on **every operating step**: a cubic that must also follow
  the outlet's rise well above the charge cannot stay flat on the plateau at the
  charge temperature where the peaks lie. The choice is scored on the test split,
  as the issue asks; ``"auto"`` decides on the last training days instead and can
  pick the other;
* the peak definition matters: with the start-up hour included (raw maximum) every
  peak sits at the first operating steps, in a narrow band just above the charge,
  and a cubic through it is useless elsewhere; skipping more than the first hour
  moves some test peaks onto collapsed-day steps.

Notes
-----
Eq. (12), energy state (``M = V rho``, ``C = M c_p`` [kJ/K])

.. math:: T_{avg}(k+1) = T_{avg}(k) + \frac{Q_{tes}(k)\,\Delta t}{M\,c_{p}}

The paper prints the minus sign of a "remaining energy" state; with
:math:`Q_{tes} > 0` for discharge the average temperature rises, which is what
is written here (DESIGN.md §3 item 4).

Eq. (13), outlet during operation, with :math:`g'(T) \ge s_{min} \ge 0` on
:math:`[T_{lo}, T_{hi}]` (the fitted range)

.. math:: T_{out}(k) = g(T_{avg}(k)) = a T_{avg}^3 + b T_{avg}^2 + c T_{avg} + d

Eq. (14), outlet at the end of operation,
:math:`\Delta T = T_{avg}(N) - T_{avg}(0)`, :math:`LR = \sum_k Q_{tes}(k)\Delta t / (N \Delta t)` [kW]

.. math:: T_{out,end} = a T_{avg}^2 + b T_{avg} + c\,\Delta T + d\,LR + e\,\Delta T\,LR + f

(the paper prints the :math:`\Delta T` term without its coefficient; it is fitted here).

Monotone fit. In the scaled variable :math:`z = (T - \mu)/s \in [-1, 1]`, the
derivative of the cubic is a quadratic :math:`q(z)`; :math:`q(z) - s\,s_{min} \ge 0`
on :math:`[-1, 1]` holds **if and only if** (Markov–Lukács [3]_) it equals
:math:`\sigma_0(z) + \sigma_1 (1 - z^2)` with :math:`\sigma_0 = [1, z] S [1, z]^T`,
:math:`S \succeq 0`, :math:`\sigma_1 \ge 0`. The least-squares fit under that exact
certificate is a small semidefinite program, solved with cvxpy + Clarabel
(:func:`fit_monotone_cubic`); no grid, no derivative left to chance between
grid points.

Eq. (14) is fitted by (ridge) least squares on one row per operating day; the
ridge weight on the standardised features is picked by leave-one-day-out
cross-validation on the training days (``end_ridge="loo"``), because with one
charge setpoint all season ``T_avg,end``, ``ΔT`` and ``LR`` are almost collinear
(``ΔT ≈ LR·NΔt/C``, ``T_avg,end ≈ T0 + ΔT``) and plain least squares then fits
the noise with huge opposite coefficients.

References
----------
.. [1] Oh, Kim & Kim (2026), "Determining optimal thermal energy storage
   charging temperature for cooling using integrated building and coil
   modeling", arXiv 2601.10976, §3.5 (eqs. 12-14), §5.4 and Table 8.
.. [2] ASHRAE Guideline 14-2014, Measurement of Energy, Demand, and Water Savings.
.. [3] Lukács / Markov: non-negative polynomials on an interval, e.g.
   Powers & Reznick (2000), "Polynomials that are positive on an interval",
   Trans. AMS 352, 4677-4692.
"""
from __future__ import annotations

import time

import numpy as np
import pandas as pd

from .. import psychrometrics as psy
from ..errors import InputError, InputTypeError
from ..metrics import guideline14
from .base import Surrogate
from .data import operating_mask, require_columns

# ---------------------------------------------------------------------------------------------
# constants
# ---------------------------------------------------------------------------------------------
VOLUME_M3 = 273.0
"""Net water volume of the paper's tank [m3] (Table 3)."""

LAYER_COLUMNS = tuple(f"t_tes_l{i:02d}_c" for i in range(1, 17))
"""The 16 BAS layer sensors, top to bottom."""
FIT_COLUMNS = LAYER_COLUMNS + ("fan_on", "m_tes_kgs", "t_tes_sup_c", "t_tes_ret_c")
"""BAS columns :meth:`TESModel.fit` reads."""
TRUTH_COLUMNS = ("true_t_tes_out_c", "true_t_tes_avg_c")
"""Hidden truths :meth:`TESModel.days` reads with ``truths=True`` (judging only:
:func:`tescharge.studies.validation.tes.validation_metrics`)."""
OUTLET_FORMS = ("mixing", "eq13")
"""The outlet forms the day-ahead problem can use (:attr:`TESModel.outlet_form`)."""

REAL_TANK_VOLUME_M3 = 2650.0
"""Stated volume of the real stratified tank of ``data/tes_plant`` [m3]."""
REAL_TANK_FLUSH_STEPS = 2
"""Steps at the start of each real-tank discharge run whose pipe sensors still read
the stagnant water (the reader's docstring: they drift at rest) [-]."""

_END_RIDGE_GRID = (0.0, 1e-4, 1e-3, 1e-2, 3e-2, 0.1, 0.3, 1.0, 3.0, 10.0)


# ---------------------------------------------------------------------------------------------
# physics: pure functions (numpy arrays or CasADi symbols)
# ---------------------------------------------------------------------------------------------
def heat_capacity_kj_per_k(volume_m3=VOLUME_M3, density_kg_m3=psy.WATER_DENSITY_KG_M3, cp_kj_kgk=psy.CP_WATER_KJ_PER_KGK):
    """Heat capacity ``M c_p`` of the tank's water [kJ/K].

    Parameters
    ----------
    volume_m3 : float
        Water volume [m3]. Default the paper's 273 m3.
    density_kg_m3 : float
        Water density [kg/m3].
    cp_kj_kgk : float
        Specific heat [kJ/(kg K)].

    Returns
    -------
    float
        ``volume_m3 * density_kg_m3 * cp_kj_kgk`` [kJ/K]; 273 m3 -> 1.1424e6 kJ/K (317 kWh/K).
    """
    return volume_m3 * density_kg_m3 * cp_kj_kgk


def tank_step_c(t_avg_c, q_tes_kw, dt_s, capacity_kj_per_k):
    """One step of eq. 12: the average temperature after ``dt_s`` of discharge ``q_tes_kw``.

    Parameters
    ----------
    t_avg_c : numeric or casadi symbol
        Average tank temperature at the start of the step [C].
    q_tes_kw : numeric or casadi symbol
        Discharge over the step (positive = the tank gives cooling) [kW].
    dt_s : float
        Step length [s].
    capacity_kj_per_k : float
        ``M c_p`` [kJ/K] (:func:`heat_capacity_kj_per_k`).

    Returns
    -------
    numeric or casadi symbol
        ``t_avg_c + q_tes_kw * dt_s / capacity_kj_per_k`` [C].
    """
    return t_avg_c + q_tes_kw * (dt_s / capacity_kj_per_k)


def tank_trajectory_c(t0_c, q_tes_kw, dt_s, capacity_kj_per_k):
    """Eq. 12 over a day: the states ``T(0..N)`` for the discharges ``q_tes_kw[0..N-1]``.

    Parameters
    ----------
    t0_c : float
        ``T(0)``, the average temperature at the start of operation [C].
    q_tes_kw : array_like, shape (N,)
        Discharge per step [kW].
    dt_s, capacity_kj_per_k : float
        As :func:`tank_step_c`.

    Returns
    -------
    ndarray, shape (N + 1,)
        ``T(k) = T0 + sum_{j<k} Q(j) dt / C`` [C]: the energy the tank took,
        ``C (T(N) - T(0))``, equals ``sum Q dt`` to round-off.
    """
    q = np.asarray(q_tes_kw, float).ravel()
    return float(t0_c) + np.concatenate([[0.0], np.cumsum(q)]) * (dt_s / capacity_kj_per_k)


def discharge_kw(m_tes_kgs, t_ret_c, t_sup_c, cp_kj_kgk=psy.CP_WATER_KJ_PER_KGK):
    """Tank discharge from the primary flow and the pipe temperatures [kW].

    Parameters
    ----------
    m_tes_kgs : array_like
        Flow through the tank [kg/s], positive while it discharges.
    t_ret_c : array_like
        Water entering the tank top (the return from the heat exchanger) [C].
    t_sup_c : array_like
        Water leaving the tank bottom [C].
    cp_kj_kgk : float
        Specific heat [kJ/(kg K)].

    Returns
    -------
    ndarray
        ``m c_p (t_ret - t_sup)`` where ``m > 0``, else 0 [kW].
    """
    m = np.asarray(m_tes_kgs, float)
    dt = np.asarray(t_ret_c, float) - np.asarray(t_sup_c, float)
    return np.where(m > 0.0, m * cp_kj_kgk * dt, 0.0)


def outlet_poly_c(t_avg_c, coef):
    """Eq. 13, ``a T^3 + b T^2 + c T + d`` in Horner form [C] (numpy or CasADi).

    Parameters
    ----------
    t_avg_c : numeric or casadi symbol
        Average tank temperature [C].
    coef : sequence of 4 floats
        ``(a, b, c, d)`` [C^-2, C^-1, -, C].
    """
    a, b, c, d = (float(v) for v in coef)
    return ((a * t_avg_c + b) * t_avg_c + c) * t_avg_c + d


def outlet_slope(t_avg_c, coef):
    """Derivative of eq. 13, ``3 a T^2 + 2 b T + c`` [K/K]."""
    a, b, c, _ = (float(v) for v in coef)
    return (3.0 * a * t_avg_c + 2.0 * b) * t_avg_c + c


def end_outlet_poly_c(t_avg_c, rise_k, load_rate_kw, coef):
    """Eq. 14, the outlet at the end of operation [C] (numpy or CasADi).

    Parameters
    ----------
    t_avg_c : numeric or casadi symbol
        Average tank temperature at the end of operation [C].
    rise_k : numeric or casadi symbol
        Rise of the average temperature since the start of operation [K].
    load_rate_kw : numeric or casadi symbol
        Cumulative discharge / operating time [kW].
    coef : sequence of 6 floats
        ``(a, b, c, d, e, f)``.
    """
    a, b, c, d, e, f = (float(v) for v in coef)
    return (a * t_avg_c + b) * t_avg_c + c * rise_k + (d + e * rise_k) * load_rate_kw + f


# ---------------------------------------------------------------------------------------------
# the outlet as a function of the charge and the rise: the mixing (breakthrough) form
# ---------------------------------------------------------------------------------------------
MIXING_T0_REF_C = 6.0
"""Reference charge of the mixing form's breakthrough shift [C] (the conventional charge)."""

MIXING_BOUNDS = ((0.0, -5.0, np.log(0.05), -3.0), (40.0, 0.0, np.log(10.0), 3.0))
"""Bounds of ``(mu0, mu1, log_w, c0)`` in the fit; ``mu1 <= 0`` makes the form increasing in ``T0``."""


def _exp(x):
    if isinstance(x, (np.ndarray, float, int, np.floating)):
        return np.exp(x)
    import casadi as ca

    return ca.exp(x)


def outlet_mixing_c(t0_c, t_avg_c, coef, t0_ref_c: float = MIXING_T0_REF_C, t_cold_c=None):
    r"""The outlet during operation from the charge and the rise: the mixing form [C] (numpy or CasADi).

    .. math::

        T_{out} = T_{cold} + c_0 + R\,\sigma\!\left(\frac{R - \mu_0 - \mu_1 (T_0 - T_{ref})}{w}\right),
        \qquad R = T_{avg} - T_0,\quad \sigma(u) = \frac{1}{1 + e^{-u}}

    A stratified tank delivers its charge (``T0``, plus a small offset ``c0``) until the
    thermocline reaches the outlet, after ``mu`` kelvin of rise; then the outlet climbs to the
    average (the profile has mixed: ``T_out -> T_avg``) over a width ``w``. ``sigma`` is the
    share of the rise the outlet sees: the breakthrough curve of a displacement tank, written
    in the average temperature the energy balance gives. A warmer charge leaves a smaller
    difference to the return water, so its thermocline arrives after less rise
    (``mu1 <= 0``). With ``mu1 <= 0`` and ``R >= 0`` the outlet is strictly increasing in
    ``T0`` at fixed rise (:math:`\partial T_{out}/\partial T_0 = 1 - R\sigma'\mu_1/w \ge 1`)
    and in the rise at fixed ``T0``, so the largest feasible charge of every step is a unique
    root (:func:`mixing_start_c`). ``T_cold`` is the water at the bottom when operation starts:
    the charge itself (``T_cold = T0``) for the fully charged tank the plan assumes; the bottom
    layer for a tank that starts partly charged (after a night too short for the heat pump, or
    the real tank of ``data/tes_plant``), which the fit reads from the BAS.

    Parameters
    ----------
    t0_c : numeric or casadi symbol
        Average tank temperature at the start of operation (the charge) [C].
    t_avg_c : numeric or casadi symbol
        Average tank temperature now [C].
    coef : sequence of 4 floats
        ``(mu0 [K], mu1 [K/K], log_w [log K], c0 [K])`` (:func:`fit_mixing_outlet`).
    t0_ref_c : float
        ``T_ref`` [C].
    t_cold_c : numeric or casadi symbol, optional
        ``T_cold`` [C]; default ``t0_c``.
    """
    mu0, mu1, log_w, c0 = (float(v) for v in coef)
    rise = t_avg_c - t0_c
    u = (rise - mu0 - mu1 * (t0_c - t0_ref_c)) * float(np.exp(-log_w))
    return (t0_c if t_cold_c is None else t_cold_c) + c0 + rise / (1.0 + _exp(-u))


def mixing_start_c(limit_c, rise_k, coef, t0_ref_c: float = MIXING_T0_REF_C, lo: float = -20.0,
                   hi: float = 40.0) -> np.ndarray:
    """The largest charge ``T0`` whose mixing-form outlet after ``rise_k`` is at most ``limit_c`` [C].

    Vectorised bisection on ``[lo, hi]`` to 1e-12 K (the form is strictly increasing in ``T0``
    at fixed rise, :func:`outlet_mixing_c`); ``-inf`` where even ``lo`` is too warm (no charge
    serves the step), ``hi`` where ``hi`` still meets the limit.

    Parameters
    ----------
    limit_c : array_like
        Outlet limit per step [C].
    rise_k : array_like
        Rise of the average since the start, per step (same shape) [K].
    """
    y = np.asarray(limit_c, float)
    r = np.broadcast_to(np.asarray(rise_k, float), y.shape)
    a = np.full(y.shape, float(lo))
    b = np.full(y.shape, float(hi))
    for _ in range(80):
        m = 0.5 * (a + b)
        ok = outlet_mixing_c(m, m + r, coef, t0_ref_c) <= y
        a = np.where(ok, m, a)
        b = np.where(ok, b, m)
        if np.all(b - a < 1e-12):
            break
    a = np.where(outlet_mixing_c(hi, hi + r, coef, t0_ref_c) <= y, hi, a)
    a = np.where(outlet_mixing_c(float(lo), float(lo) + r, coef, t0_ref_c) <= y, a, -np.inf)
    return a if a.ndim else float(a)


def fit_mixing_outlet(t0_c, t_avg_c, t_out_c, t0_ref_c: float = MIXING_T0_REF_C,
                      t_cold_c=None) -> tuple[np.ndarray, dict]:
    """Least-squares fit of the mixing form on operating steps (``scipy.optimize.least_squares``).

    Parameters
    ----------
    t0_c, t_avg_c, t_out_c : array_like
        Per step: the day's start temperature, the layer mean and the measured outlet [C].
    t0_ref_c : float
        ``T_ref`` [C].
    t_cold_c : array_like, optional
        Per step: the day's bottom water at the start [C]; default ``t0_c``.

    Returns
    -------
    (ndarray, dict)
        ``(mu0, mu1, log_w, c0)`` within :data:`MIXING_BOUNDS`, and the fit's RMSE [K], number
        of points and the range of charges seen [C].
    """
    from scipy.optimize import least_squares

    t0, ta, y = (np.asarray(a, float).ravel() for a in (t0_c, t_avg_c, t_out_c))
    tc = t0 if t_cold_c is None else np.asarray(t_cold_c, float).ravel()
    if not (t0.size == ta.size == y.size == tc.size) or t0.size < 8:
        raise InputError(f"fit_mixing_outlet: need at least 8 points of equal length, got "
                         f"{t0.size}, {ta.size}, {y.size}, {tc.size}")
    x0 = np.array([float(np.clip(np.median(ta - t0), 1.0, 20.0)), -0.5, 0.0, 0.0])
    lo, hi = (np.asarray(b, float) for b in MIXING_BOUNDS)
    best = None
    for mu1 in (-0.5, -0.1, -1.5):  # a few starts: the width and the shift trade off on flat data
        x0[1] = mu1
        sol = least_squares(lambda p: outlet_mixing_c(t0, ta, p, t0_ref_c, tc) - y, np.clip(x0, lo + 1e-9, hi - 1e-9),
                            bounds=(lo, hi), x_scale="jac")
        if best is None or sol.cost < best.cost:
            best = sol
    sol = best
    res = outlet_mixing_c(t0, ta, sol.x, t0_ref_c, tc) - y
    return np.asarray(sol.x, float), {"rmse_k": float(np.sqrt(np.mean(res ** 2))), "n_points": int(y.size),
                                      "t0_range_c": (float(t0.min()), float(t0.max())),
                                      "rise_range_k": (float((ta - t0).min()), float((ta - t0).max()))}


def layer_mean_c(frame: pd.DataFrame, columns=LAYER_COLUMNS) -> np.ndarray:
    """Mean of the layer sensors, the BAS's average tank temperature [C]."""
    return frame.loc[:, list(columns)].to_numpy(float).mean(axis=1)


def peak_step(q_tes_kw, dt_s: float, skip_min: float = 60.0, window_min: float = 60.0) -> int:
    """Index of a day's peak-load step among its operating steps.

    Parameters
    ----------
    q_tes_kw : array_like, shape (N,)
        Discharge of the operating steps [kW].
    dt_s : float
        Step [s].
    skip_min : float
        Minutes after the start left out (the start-up pull-down) [min].
    window_min : float
        Width of the centred moving mean that smooths the load [min].

    Returns
    -------
    int
        ``argmax`` of the smoothed load after ``skip_min``; over the whole day when
        the day is shorter than that.
    """
    q = np.asarray(q_tes_kw, float)
    w = max(1, int(round(window_min * 60.0 / dt_s)))
    smooth = pd.Series(q).rolling(w, center=True, min_periods=1).mean().to_numpy().copy()
    skip = int(round(skip_min * 60.0 / dt_s))
    if skip < len(q):
        smooth[:skip] = -np.inf
    return int(np.argmax(smooth))


def fit_monotone_cubic(x, y, lo: float | None = None, hi: float | None = None,
                       min_slope: float = 0.0, weights=None) -> np.ndarray:
    """Least-squares cubic whose slope is at least ``min_slope`` on ``[lo, hi]``.

    Exact constraint (Markov–Lukács certificate, module Notes), solved as a small
    semidefinite program with cvxpy + Clarabel.

    Parameters
    ----------
    x, y : array_like
        Abscissae [C] and ordinates [C].
    lo, hi : float, optional
        Interval of the constraint [C]; default the range of ``x``.
    min_slope : float
        Least slope on the interval [K/K] (0: non-decreasing).
    weights : array_like, optional
        Non-negative weights of the squared residuals.

    Returns
    -------
    ndarray, shape (4,)
        ``(a, b, c, d)`` of ``a x^3 + b x^2 + c x + d``.

    Raises
    ------
    RuntimeError
        When Clarabel does not report an optimal solution.
    """
    import cvxpy as cp

    x = np.asarray(x, float).ravel()
    y = np.asarray(y, float).ravel()
    lo = float(np.min(x)) if lo is None else float(lo)
    hi = float(np.max(x)) if hi is None else float(hi)
    if not hi > lo:
        raise InputError(f"fit_monotone_cubic: empty interval [{lo}, {hi}]")
    mu, s = 0.5 * (lo + hi), 0.5 * (hi - lo)
    z = (x - mu) / s
    a_mat = np.vander(z, 4)
    sw = np.ones_like(y) if weights is None else np.sqrt(np.asarray(weights, float).ravel())
    y_scale = max(float(np.std(y)), 1e-6)
    w = cp.Variable(4)
    gram = cp.Variable((2, 2), PSD=True)
    sigma1 = cp.Variable(nonneg=True)
    # q(z) = 3 w0 z^2 + 2 w1 z + w2 >= s * min_slope (+ a hair, so that the solver's
    # tolerance cannot leave the slope below min_slope).
    m = s * float(min_slope) + 1e-7 * y_scale
    cons = [3 * w[0] == gram[1, 1] - sigma1, w[1] == gram[0, 1], w[2] - m == gram[0, 0] + sigma1]
    obj = cp.Minimize(cp.sum_squares(cp.multiply(sw, a_mat @ w - y)) / (y_scale ** 2 * len(y)))
    prob = cp.Problem(obj, cons)
    prob.solve(solver="CLARABEL")
    if prob.status != cp.OPTIMAL:
        raise RuntimeError(f"fit_monotone_cubic: Clarabel status {prob.status!r}")
    poly_z = np.poly1d(np.asarray(w.value, float))
    coef = np.asarray(poly_z(np.poly1d([1.0 / s, -mu / s])).coeffs, float)
    return np.concatenate([np.zeros(4 - coef.size), coef])  # keep 4 entries if a == 0


def min_slope_on(coef, lo: float, hi: float) -> float:
    """Exact minimum of the slope of eq. 13 on ``[lo, hi]`` [K/K] (ends and the vertex)."""
    a, b, _, _ = (float(v) for v in coef)
    pts = [lo, hi]
    if a != 0.0:
        v = -b / (3.0 * a)
        if lo < v < hi:
            pts.append(v)
    return float(min(outlet_slope(p, coef) for p in pts))


# ---------------------------------------------------------------------------------------------
# reading the data into one per-step layout
# ---------------------------------------------------------------------------------------------
def _step_s(index: pd.DatetimeIndex, what: str) -> float:
    if not isinstance(index, pd.DatetimeIndex):
        raise InputTypeError(f"{what}: the frame needs a DatetimeIndex, got {type(index).__name__}")
    if len(index) < 3:
        raise InputError(f"{what}: the frame has {len(index)} rows")
    if not index.is_monotonic_increasing or index.has_duplicates:
        raise InputError(f"{what}: the index must increase strictly")
    d = np.asarray((index[1:] - index[:-1]).total_seconds(), float)
    step = float(np.median(d))
    if not np.allclose(d, step, rtol=0, atol=1e-6):
        bad = int(np.flatnonzero(~np.isclose(d, step, rtol=0, atol=1e-6))[0])
        raise InputError(f"{what}: irregular time step at {index[bad + 1]} ({d[bad]:g} s, the frame's step is "
                         f"{step:g} s); resample first")
    return step


def bas_steps(frame: pd.DataFrame, cp_kj_kgk: float = psy.CP_WATER_KJ_PER_KGK, what: str = "TESModel") -> pd.DataFrame:
    """The per-step quantities of the TES model from a BAS frame.

    Returns
    -------
    DataFrame
        Same index; ``t_avg_c`` (layer mean) [C], ``t_out_c`` (``t_tes_sup_c``) [C],
        ``q_tes_kw`` (:func:`discharge_kw`) [kW], ``operating`` (the occupied steps,
        :func:`~tescharge.surrogates.data.operating_mask`),
        ``outlet_valid`` (flow through the tank), ``t_top_c``/``t_bot_c`` (layers 1 and 16) [C].
    """
    require_columns(frame, FIT_COLUMNS, what)
    _step_s(frame.index, what)
    out = pd.DataFrame(index=frame.index)
    out["t_avg_c"] = layer_mean_c(frame)
    out["t_out_c"] = frame["t_tes_sup_c"].to_numpy(float)
    out["q_tes_kw"] = discharge_kw(frame["m_tes_kgs"], frame["t_tes_ret_c"], frame["t_tes_sup_c"], cp_kj_kgk)
    out["operating"] = operating_mask(frame)
    out["outlet_valid"] = frame["m_tes_kgs"].to_numpy(float) > 0.0
    out["t_top_c"] = frame["t_tes_l01_c"].to_numpy(float)
    out["t_bot_c"] = frame["t_tes_l16_c"].to_numpy(float)
    return out


REAL_TANK_COLUMNS = tuple(f"t_l{i:02d}_c" for i in range(1, 17)) + (
    "t_avg_c", "t_return_c", "t_supply_c", "flow_discharge_ls", "mode")
"""Columns of :func:`tescharge.real_tank.read_real_tank` that :func:`fit_real_tank` reads."""


def real_tank_steps(df: pd.DataFrame, density_kg_m3: float = psy.WATER_DENSITY_KG_M3, cp_kj_kgk: float = psy.CP_WATER_KJ_PER_KGK,
                    flush_steps: int = REAL_TANK_FLUSH_STEPS) -> pd.DataFrame:
    """The per-step quantities of the TES model from the real tank's trend.

    The operating period is the tank's discharge (``mode == "discharge"``); the
    outlet is the cold (bottom) pipe ``t_supply_c``; the discharge is
    ``flow rho c_p (t_return - t_supply)``. On the first ``flush_steps`` steps of
    each discharge run the pipe sensors still read stagnant water: the outlet is
    not used as a fit target there and the bottom layer stands in for the supply
    pipe in the discharge.
    """
    require_columns(df, REAL_TANK_COLUMNS, "fit_real_tank")
    _step_s(df.index, "fit_real_tank")
    op = (df["mode"] == "discharge").to_numpy()
    run_start = op & ~np.concatenate([[False], op[:-1]])
    run_id = np.cumsum(run_start)
    pos = np.zeros(len(op), int)
    for r in np.unique(run_id[op]):
        idx = np.flatnonzero(op & (run_id == r))
        pos[idx] = np.arange(idx.size)
    flushing = op & (pos < flush_steps)
    t_sup = df["t_supply_c"].to_numpy(float)
    t_sup_q = np.where(flushing, df["t_l16_c"].to_numpy(float), t_sup)
    m = df["flow_discharge_ls"].to_numpy(float) * density_kg_m3 / 1000.0
    out = pd.DataFrame(index=df.index)
    out["t_avg_c"] = df["t_avg_c"].to_numpy(float)
    out["t_out_c"] = t_sup
    out["q_tes_kw"] = np.where(op, discharge_kw(m, df["t_return_c"], t_sup_q, cp_kj_kgk), 0.0)
    out["operating"] = op
    out["outlet_valid"] = op & ~flushing
    out["t_top_c"] = df["t_l01_c"].to_numpy(float)
    out["t_bot_c"] = df["t_l16_c"].to_numpy(float)
    return out


def tes_days(steps: pd.DataFrame, capacity_kj_per_k: float, *, peak_skip_min: float = 60.0,
             peak_window_min: float = 60.0, collapse_gap_k: float = 2.0, collapse_top_c: float = 12.0,
             truths: pd.DataFrame | None = None) -> list[dict]:
    """Cut per-step quantities (:func:`bas_steps`, :func:`real_tank_steps`) into operating days.

    Parameters
    ----------
    steps : DataFrame
        Per-step quantities.
    capacity_kj_per_k : float
        ``M c_p`` used for the eq. 12 rise [kJ/K].
    peak_skip_min, peak_window_min : float
        :func:`peak_step`.
    collapse_gap_k, collapse_top_c : float
        A day counts as collapsed when, at its last operating step, the top
        layer is less than ``collapse_gap_k`` above the bottom one and above
        ``collapse_top_c`` (the emulator's own rule, on the BAS sensors) [K], [C].
    truths : DataFrame, optional
        Frame with :data:`TRUTH_COLUMNS` on the same index (judging only).

    Returns
    -------
    list of dict
        One per calendar day with operating steps and finite data; keys ``date``,
        ``index`` (timestamps of the operating steps), ``q_kw``, ``t_avg_c``,
        ``t_out_c``, ``valid`` (arrays over the operating steps), ``t0_c``,
        ``t_end_c`` (layer means before / after), ``t_bottom0_c`` (the bottom layer before),
        ``energy_kj``, ``load_rate_kw``,
        ``rise_k`` (measured), ``rise_eq12_k``, ``peak`` (index into the arrays),
        ``t_out_end_c``, ``collapsed``; with ``truths``: ``true_t_out_c``,
        ``true_t_avg_c`` over the operating steps. Days with NaN are left out; their
        dates are in the attribute ``dropped`` of the returned list's first element
        (``days[0]["dropped"]``).
    """
    dt_s = _step_s(steps.index, "tes_days")
    op = steps["operating"].to_numpy(bool)
    dates = np.asarray(steps.index.date)
    days, dropped = [], []
    arr = {c: steps[c].to_numpy() for c in steps.columns}
    tru = {c: truths[c].to_numpy(float) for c in TRUTH_COLUMNS} if truths is not None else None
    for d in sorted(set(dates[op])):
        idx = np.flatnonzero(op & (dates == d))
        i0, i1 = int(idx[0]), int(idx[-1])
        sl = slice(i0, i1 + 1)
        j0 = i0 - 1 if i0 > 0 else i0
        j1 = i1 + 1 if i1 + 1 < len(op) else i1
        q = np.asarray(arr["q_tes_kw"][sl], float)
        t_avg = np.asarray(arr["t_avg_c"][sl], float)
        t_out = np.asarray(arr["t_out_c"][sl], float)
        valid = np.asarray(arr["outlet_valid"][sl], bool)
        t0, t_end = float(arr["t_avg_c"][j0]), float(arr["t_avg_c"][j1])
        if not (np.isfinite(q).all() and np.isfinite(t_avg).all() and np.isfinite([t0, t_end]).all()
                and np.isfinite(t_out[valid]).all() and valid[-1]):
            dropped.append(d)
            continue
        n = i1 - i0 + 1
        energy = float(q.sum() * dt_s)
        top, bot = float(arr["t_top_c"][i1]), float(arr["t_bot_c"][i1])
        day = {
            "date": d, "index": steps.index[sl], "q_kw": q, "t_avg_c": t_avg, "t_out_c": t_out, "valid": valid,
            "t0_c": t0, "t_end_c": t_end, "t_bottom0_c": float(arr["t_bot_c"][j0]), "energy_kj": energy,
            "load_rate_kw": energy / (n * dt_s),
            "rise_k": t_end - t0, "rise_eq12_k": energy / capacity_kj_per_k,
            "peak": peak_step(q, dt_s, peak_skip_min, peak_window_min),
            "t_out_end_c": float(t_out[-1]), "collapsed": bool((top - bot) < collapse_gap_k and top > collapse_top_c),
            "dt_s": dt_s,
        }
        if not valid[day["peak"]]:
            day["peak"] = int(np.flatnonzero(valid)[np.argmin(np.abs(np.flatnonzero(valid) - day["peak"]))])
        if tru is not None:
            day["true_t_out_c"] = tru["true_t_tes_out_c"][sl]
            day["true_t_avg_c"] = tru["true_t_tes_avg_c"][sl]
        days.append(day)
    if days:
        days[0]["dropped"] = dropped
    return days


def energy_balance_closure(days: list[dict], capacity_kj_per_k: float) -> dict:
    """How well eq. 12 with the measured discharge closes against the measured layer mean.

    Per day: measured rise ``T_end - T0`` against ``sum Q dt / C``.

    Returns
    -------
    dict
        ``n_days``; ``mean_error_k``, ``sd_error_k``, ``max_abs_error_k`` (measured minus
        eq. 12 [K]); ``mean_rel_error_pct`` (of the eq. 12 rise); ``implied_gain_kw`` (the
        mean error as a steady heat flow over the operating period, standby gains,
        pump heat and meter bias together) [kW]; ``capacity_ls_kj_per_k`` (the
        capacity that fits the days best, rise = E / C through the origin) [kJ/K].
    """
    if not days:
        raise InputError("energy_balance_closure: no operating days")
    rise = np.array([d["rise_k"] for d in days])
    e = np.array([d["energy_kj"] for d in days])
    pred = e / capacity_kj_per_k
    err = rise - pred
    dur = np.array([len(d["q_kw"]) * d["dt_s"] for d in days])
    ok = pred > 0.1
    return {
        "n_days": int(len(days)),
        "mean_error_k": float(err.mean()),
        "sd_error_k": float(err.std(ddof=1)) if len(err) > 1 else 0.0,
        "max_abs_error_k": float(np.abs(err).max()),
        "mean_rel_error_pct": float(100.0 * np.mean(err[ok] / pred[ok])) if ok.any() else float("nan"),
        "implied_gain_kw": float(np.mean(err * capacity_kj_per_k / dur)),
        "capacity_ls_kj_per_k": float((e * e).sum() / (e * rise).sum()),
    }


# ---------------------------------------------------------------------------------------------
# eq. 14 least squares
# ---------------------------------------------------------------------------------------------
def _end_design(t_avg, rise, lr):
    t_avg, rise, lr = (np.asarray(v, float).ravel() for v in (t_avg, rise, lr))
    return np.column_stack([t_avg ** 2, t_avg, rise, lr, rise * lr])


def _ridge(x, y, alpha):
    """Ridge on standardised columns with an unpenalised intercept; raw coefficients (6,)."""
    mu, sd = x.mean(axis=0), x.std(axis=0)
    sd = np.where(sd > 0, sd, 1.0)
    z = (x - mu) / sd
    zc = np.column_stack([z, np.ones(len(y))])
    pen = np.diag([alpha * len(y)] * x.shape[1] + [0.0])
    beta = np.linalg.lstsq(zc.T @ zc + pen, zc.T @ y, rcond=None)[0]
    raw = beta[:-1] / sd
    return np.concatenate([raw, [beta[-1] - (raw * mu).sum()]])


def fit_end_outlet(t_avg_end, rise_k, load_rate_kw, t_out_end, ridge="loo") -> tuple[np.ndarray, float, dict]:
    """Fit eq. 14 on one row per operating day.

    Parameters
    ----------
    t_avg_end, rise_k, load_rate_kw, t_out_end : array_like
        Per day: average temperature at the end [C], rise since the start [K],
        load rate [kW], outlet of the last operating step [C].
    ridge : float or "loo"
        Ridge weight on the standardised features (0: least squares), or
        ``"loo"``: the weight of :data:`_END_RIDGE_GRID` with the smallest
        leave-one-day-out error.

    Returns
    -------
    coef : ndarray (6,)
        ``(a, b, c, d, e, f)``.
    alpha : float
        The ridge weight used.
    info : dict
        ``loo_rmse_c`` per grid weight (when ``"loo"``) and the condition number of the
        standardised design.
    """
    x = _end_design(t_avg_end, rise_k, load_rate_kw)
    y = np.asarray(t_out_end, float).ravel()
    if len(y) < 8:
        raise InputError(f"fit_end_outlet: {len(y)} operating days; eq. 14 has 6 coefficients, need at least 8")
    sd = x.std(axis=0)
    z = (x - x.mean(axis=0)) / np.where(sd > 0, sd, 1.0)
    info = {"condition_number": float(np.linalg.cond(np.column_stack([z, np.ones(len(y))])))}
    if ridge == "loo":
        scores = {}
        for alpha in _END_RIDGE_GRID:
            res = []
            for i in range(len(y)):
                keep = np.arange(len(y)) != i
                c = _ridge(x[keep], y[keep], alpha)
                res.append(y[i] - (x[i] @ c[:-1] + c[-1]))
            scores[alpha] = float(np.sqrt(np.mean(np.square(res))))
        alpha = min(scores, key=scores.get)
        info["loo_rmse_c"] = {str(k): v for k, v in scores.items()}
    else:
        alpha = float(ridge)
    return _ridge(x, y, alpha), float(alpha), info


# ---------------------------------------------------------------------------------------------
# the submodel
# ---------------------------------------------------------------------------------------------
class TESModel(Surrogate):
    """The paper's TES submodel: eq. 12 state, eq. 13 monotone cubic outlet, eq. 14 end outlet.

    Parameters
    ----------
    volume_m3 : float, default 273
        Water volume [m3] (the heat capacity of eq. 12 is ``volume rho c_p``).
    density_kg_m3 : float, default 999.7
        [kg/m3].
    cp_kj_kgk : float, default 4.186
        [kJ/(kg K)].
    fit_points : {"peak", "operating", "auto"}, default "peak"
        Steps eq. 13 is fitted on: each training day's peak-load step
        (:func:`peak_step`), every operating step with flow, or ``"auto"``: the one of
        the two that forecasts the peak outlet of the last ``auto_holdout_days``
        training days better (CV(RMSE)), refitted on all training days.
        ``"peak"`` is the default because it scored better on the test split's
        peak points (module docstring, "Calibration choices").
    exclude_collapsed : bool, default False
        Leave days whose stratification collapsed (:func:`tes_days`) out of the eq. 13 fit.
    min_slope_k_per_k : float, default 1e-3
        Least slope of eq. 13 on its fitted range [K/K]; > 0 keeps the inverse unique.
    end_ridge : float or "loo", default "loo"
        :func:`fit_end_outlet`.
    floor_at_start : bool, default True
        In the day forecast (:meth:`simulate_day`), never let the outlet (eq. 13 or
        eq. 14) fall below ``T0``: a fully charged tank holds no water colder than its
        charge, and ``T_avg(0) = T0`` is the charge (the NLP's premise, DESIGN.md §4).
        The correlations themselves (:meth:`outlet_c`, :meth:`end_outlet_c`, the CasADi
        functions) stay the paper's; in the NLP the floor is the separate linear
        constraint ``T0 <= T_lim(k)`` (and ``T0 <= 17``), so the closed form becomes
        ``T0* = min(min_k [g^-1(T_lim,k) - rise_k], min_k T_lim,k)``. Turn it off for a
        tank that starts partly charged (the real tank of :func:`fit_real_tank`,
        whose average starts far above its cold bottom).
    peak_skip_min, peak_window_min : float, default 60, 60
        :func:`peak_step` [min].
    auto_holdout_days : int, default 10
        Days held out when ``fit_points="auto"``.
    outlet_form : {"mixing", "eq13"}, default "mixing"
        The outlet the day-ahead problem uses (:meth:`operating_outlet_c`, :meth:`end_check_c`):
        ``"mixing"``, the outlet from the charge and the rise (:func:`outlet_mixing_c`, fitted on
        every operating step; it also gives the end-of-operation outlet, so the end limit is checked
        on the outlet the trajectory itself predicts), or ``"eq13"``, the paper's eq. 13 during
        operation (tangent continuation, floored at the charge when ``floor_at_start``) and eq. 14
        at the end. Both are always fitted; the other serves for comparison.

    Attributes
    ----------
    outlet_coef_ : ndarray (4,)
        Eq. 13 ``(a, b, c, d)``.
    outlet_coef_unconstrained_ : ndarray (4,)
        Ordinary least-squares cubic on the same points (for comparison only).
    end_coef_ : ndarray (6,)
        Eq. 14 ``(a, b, c, d, e, f)``.
    mixing_coef_ : ndarray (4,)
        The mixing form ``(mu0, mu1, log_w, c0)`` (:func:`fit_mixing_outlet`), fitted on every
        operating step with flow of the training days, with ``T_cold = T0`` (on the emulated season the
        bottom layer before operation as ``T_cold`` fits worse).
    capacity_kj_per_k_ : float
        ``M c_p`` [kJ/K].
    input_bounds_ : dict
        ``t_avg_c`` (the range eq. 13 is fitted and monotone on), ``t_avg_end_c``,
        ``rise_k``, ``load_rate_kw`` (eq. 14's training envelope), ``q_tes_kw``, ``t0_c`` (the
        charges the training days started from: the mixing form extrapolates beyond them).
    fit_points_used_ : str
    closure_ : dict
        :func:`energy_balance_closure` on the training days.
    fit_info_ : dict
        Counts, the ridge weight, the ``auto`` scores, the fit time [s].
    """

    _params = ("volume_m3", "density_kg_m3", "cp_kj_kgk", "fit_points", "exclude_collapsed",
               "min_slope_k_per_k", "end_ridge", "floor_at_start", "peak_skip_min", "peak_window_min",
               "auto_holdout_days", "outlet_form")
    _fitted = ("outlet_coef_", "outlet_coef_unconstrained_", "end_coef_", "mixing_coef_", "capacity_kj_per_k_",
               "dt_s_",
               "input_bounds_", "fit_points_used_", "closure_", "fit_info_")

    def __init__(self, volume_m3: float = VOLUME_M3, density_kg_m3: float = psy.WATER_DENSITY_KG_M3,
                 cp_kj_kgk: float = psy.CP_WATER_KJ_PER_KGK, fit_points: str = "peak", exclude_collapsed: bool = False,
                 min_slope_k_per_k: float = 1e-3, end_ridge="loo", floor_at_start: bool = True,
                 peak_skip_min: float = 60.0, peak_window_min: float = 60.0, auto_holdout_days: int = 10,
                 outlet_form: str = "mixing"):
        self.volume_m3 = volume_m3
        self.density_kg_m3 = density_kg_m3
        self.cp_kj_kgk = cp_kj_kgk
        self.fit_points = fit_points
        self.exclude_collapsed = exclude_collapsed
        self.min_slope_k_per_k = min_slope_k_per_k
        self.end_ridge = end_ridge
        self.floor_at_start = floor_at_start
        self.peak_skip_min = peak_skip_min
        self.peak_window_min = peak_window_min
        self.auto_holdout_days = auto_holdout_days
        self.outlet_form = outlet_form

    # --- fitting -----------------------------------------------------------------------------
    @property
    def capacity_kj_per_k(self) -> float:
        """``M c_p`` from the hyper-parameters [kJ/K]."""
        return heat_capacity_kj_per_k(self.volume_m3, self.density_kg_m3, self.cp_kj_kgk)

    def days(self, frame: pd.DataFrame, truths: bool = False) -> list[dict]:
        """:func:`tes_days` of a BAS frame with this model's settings (``truths``: judging only)."""
        steps = bas_steps(frame, self.cp_kj_kgk, f"{type(self).__name__}")
        tru = None
        if truths:
            require_columns_truth(frame)
            tru = frame
        return tes_days(steps, self.capacity_kj_per_k, peak_skip_min=self.peak_skip_min,
                        peak_window_min=self.peak_window_min, truths=tru)

    def fit(self, frame: pd.DataFrame) -> "TESModel":
        """Calibrate eqs. 13 and 14 on a BAS frame (the ``"tes"`` split's training days).

        Parameters
        ----------
        frame : DataFrame
            5-min BAS frame with :data:`FIT_COLUMNS` (hidden truths are never read).

        Returns
        -------
        self

        Raises
        ------
        ValueError
            Missing columns, an irregular index, fewer than 8 usable operating days.
        """
        if self.outlet_form not in OUTLET_FORMS:
            raise InputError(f"TESModel: outlet_form must be one of {OUTLET_FORMS}, got {self.outlet_form!r}")
        if self.fit_points not in ("peak", "operating", "auto"):
            raise InputError(f"TESModel: fit_points must be 'peak', 'operating' or 'auto', got {self.fit_points!r}")
        steps = bas_steps(frame, self.cp_kj_kgk, "TESModel.fit")
        return self._fit_steps(steps)

    def _fit_steps(self, steps: pd.DataFrame) -> "TESModel":
        t_start = time.perf_counter()
        cap = self.capacity_kj_per_k
        days = tes_days(steps, cap, peak_skip_min=self.peak_skip_min, peak_window_min=self.peak_window_min)
        if len(days) < 8:
            raise InputError(f"TESModel.fit: {len(days)} usable operating days (need at least 8)")
        info = {"n_days": len(days), "n_days_dropped": len(days[0].get("dropped", [])),
                "n_days_collapsed": int(sum(d["collapsed"] for d in days))}
        mode = self.fit_points
        if mode == "auto":
            k = int(self.auto_holdout_days)
            if len(days) - k < 8:
                raise InputError(f"TESModel.fit: fit_points='auto' needs {k} + 8 days, have {len(days)}")
            scores = {}
            for cand in ("peak", "operating"):
                coef = self._fit_outlet(days[:-k], cand)[0]
                held = days[-k:]
                pred = [outlet_poly_c(tank_trajectory_c(d["t0_c"], d["q_kw"], d["dt_s"], cap)[d["peak"]], coef)
                        for d in held]
                if self.floor_at_start:
                    pred = np.maximum(pred, [d["t0_c"] for d in held])
                scores[cand] = guideline14([d["t_out_c"][d["peak"]] for d in held], pred)["cvrmse_pct"]
            mode = min(scores, key=scores.get)
            info["auto_holdout_peak_cvrmse_pct"] = scores
        coef, coef_ls, (lo, hi), n_pts, pts_range = self._fit_outlet(days, mode)
        info["n_outlet_points"] = n_pts
        info["t_avg_fit_points_range_c"] = pts_range
        info["outlet_min_slope_k_per_k"] = min_slope_on(coef, lo, hi)
        info["outlet_constraint_active"] = bool(min_slope_on(coef_ls, lo, hi) < self.min_slope_k_per_k)
        info["outlet_min_slope_unconstrained_k_per_k"] = min_slope_on(coef_ls, lo, hi)
        t_end = np.array([d["t_end_c"] for d in days])
        rise = np.array([d["rise_k"] for d in days])
        lr = np.array([d["load_rate_kw"] for d in days])
        end_coef, alpha, end_info = fit_end_outlet(t_end, rise, lr, [d["t_out_end_c"] for d in days],
                                                   self.end_ridge)
        info["end_ridge"] = alpha
        info.update({f"end_{k}": v for k, v in end_info.items()})
        q_all = np.concatenate([d["q_kw"] for d in days])
        mix_t0 = np.concatenate([np.full(int(d["valid"].sum()), d["t0_c"]) for d in days])
        mix_avg = np.concatenate([d["t_avg_c"][d["valid"]] for d in days])
        mix_out = np.concatenate([d["t_out_c"][d["valid"]] for d in days])
        self.mixing_coef_, mix_info = fit_mixing_outlet(mix_t0, mix_avg, mix_out)
        info.update({f"mixing_{k}": v for k, v in mix_info.items()})
        t0s = np.array([d["t0_c"] for d in days])
        self.outlet_coef_ = np.asarray(coef, float)
        self.outlet_coef_unconstrained_ = np.asarray(coef_ls, float)
        self.end_coef_ = np.asarray(end_coef, float)
        self.capacity_kj_per_k_ = float(cap)
        self.dt_s_ = float(days[0]["dt_s"])
        self.input_bounds_ = {
            "t_avg_c": (float(lo), float(hi)),
            "t_avg_end_c": (float(t_end.min()), float(t_end.max())),
            "rise_k": (float(rise.min()), float(rise.max())),
            "load_rate_kw": (float(lr.min()), float(lr.max())),
            "q_tes_kw": (float(q_all.min()), float(q_all.max())),
            "t0_c": (float(t0s.min()), float(t0s.max())),
        }
        self.fit_points_used_ = mode
        self.closure_ = energy_balance_closure(days, cap)
        info["fit_s"] = time.perf_counter() - t_start
        self.fit_info_ = info
        return self

    def _fit_outlet(self, days, mode):
        use = [d for d in days if not (self.exclude_collapsed and d["collapsed"])]
        if len(use) < 4:
            raise InputError(f"TESModel.fit: {len(use)} days left for eq. 13")
        if mode == "peak":
            x = np.array([d["t_avg_c"][d["peak"]] for d in use])
            y = np.array([d["t_out_c"][d["peak"]] for d in use])
        else:
            x = np.concatenate([d["t_avg_c"][d["valid"]] for d in use])
            y = np.concatenate([d["t_out_c"][d["valid"]] for d in use])
        # Monotone over the whole envelope the tank visited while operating (all training
        # days, with their start temperatures), not only over the fitted points: the NLP
        # evaluates and inverts eq. 13 at every step of the day.
        env = np.concatenate([np.concatenate([d["t_avg_c"], [d["t0_c"], d["t_end_c"]]]) for d in days])
        lo, hi = float(min(env.min(), x.min())), float(max(env.max(), x.max()))
        coef = fit_monotone_cubic(x, y, lo, hi, self.min_slope_k_per_k)
        coef_ls = np.polyfit(x, y, 3)
        return coef, coef_ls, (lo, hi), int(len(x)), (float(x.min()), float(x.max()))

    # --- eq. 13 and its inverse ----------------------------------------------------------------
    def outlet_c(self, t_avg_c, extrapolate: str = "cubic"):
        """Eq. 13: the outlet during operation [C].

        Parameters
        ----------
        t_avg_c : array_like
            Average tank temperature [C].
        extrapolate : {"cubic", "linear"}
            Outside ``input_bounds_["t_avg_c"]``: the cubic itself (the paper's eq. 13,
            not guaranteed monotone there) or its tangent at the nearer end (monotone
            everywhere, the exact inverse of :meth:`inverse_outlet_c` with ``"linear"``).

        Returns
        -------
        ndarray or float
        """
        self._check_fitted()
        t = np.asarray(t_avg_c, float)
        y = outlet_poly_c(t, self.outlet_coef_)
        if extrapolate == "linear":
            lo, hi = self.input_bounds_["t_avg_c"]
            c = self.outlet_coef_
            y = np.where(t < lo, outlet_poly_c(lo, c) + outlet_slope(lo, c) * (t - lo), y)
            y = np.where(t > hi, outlet_poly_c(hi, c) + outlet_slope(hi, c) * (t - hi), y)
        elif extrapolate != "cubic":
            raise InputError(f"outlet_c: extrapolate must be 'cubic' or 'linear', got {extrapolate!r}")
        return y if y.ndim else float(y)

    def predict(self, frame: pd.DataFrame) -> pd.DataFrame:
        """The tank on every operating day of a BAS frame, each from its measured start with its measured discharge.

        Eq. 12 from the day's layer mean at the start of operation (``T0``), driven by the discharge the BAS
        records; the outlet in :attr:`outlet_form` (:meth:`operating_outlet_c`, at least ``T0`` when
        :attr:`start_floor`). Days :func:`tes_days` cannot use (too short, no discharge) are left out.

        Parameters
        ----------
        frame : DataFrame
            A BAS frame (:func:`bas_steps` columns).

        Returns
        -------
        DataFrame
            One row per operating step, on the frame's index: ``t_avg_c`` [°C] the forecast average at the start
            of the step, ``t_out_c`` [°C] the forecast outlet, ``t0_c`` [°C] the day's start.
        """
        self._check_fitted()
        parts = []
        for d in self.days(frame):
            t_avg = tank_trajectory_c(d["t0_c"], d["q_kw"], d["dt_s"], self.capacity_kj_per_k_)[:-1]
            out = np.asarray(self.operating_outlet_c(d["t0_c"], t_avg), float)
            if self.start_floor:
                out = np.maximum(out, d["t0_c"])
            parts.append(pd.DataFrame({"t_avg_c": t_avg, "t_out_c": out, "t0_c": float(d["t0_c"])}, index=d["index"]))
        if not parts:
            raise InputError("TESModel.predict: the frame has no usable operating day")
        return pd.concat(parts)

    def inverse_outlet_c(self, t_out_c, out_of_range: str = "linear"):
        """The average temperature at which eq. 13 gives ``t_out_c`` [C] (vectorised).

        Inside ``[g(lo), g(hi)]`` (``lo, hi`` = ``input_bounds_["t_avg_c"]``) the unique
        root in ``[lo, hi]`` (the cubic is strictly increasing there,
        ``g' >= min_slope_k_per_k``), by safeguarded Newton on a bracket, to 1e-12 K.

        Parameters
        ----------
        t_out_c : array_like
            Outlet temperature [C], e.g. the coil's limit temperature.
        out_of_range : {"linear", "clip", "nan"}
            Beyond the ends: the inverse of the tangent continuation
            (``outlet_c(..., extrapolate="linear")``; below ``lo`` / above ``hi``),
            the end itself (``lo`` / ``hi``), or NaN. For the closed form
            ``T0* = min_k [g^-1(T_lim,k) - rise_k]``, ``"linear"`` keeps an infeasible
            day (``T_lim`` below ``g(lo)``) visible as ``T0* < lo``, where ``"clip"``
            would hide it.

        Returns
        -------
        ndarray or float
        """
        self._check_fitted()
        y = np.asarray(t_out_c, float)
        c = self.outlet_coef_
        lo, hi = self.input_bounds_["t_avg_c"]
        g_lo, g_hi = outlet_poly_c(lo, c), outlet_poly_c(hi, c)
        yy = np.clip(y, g_lo, g_hi)
        a = np.full(y.shape, lo, float)
        b = np.full(y.shape, hi, float)
        # initial guess: linear interpolation between the ends
        x = lo + (yy - g_lo) * (hi - lo) / (g_hi - g_lo) if g_hi > g_lo else np.full(y.shape, lo)
        for _ in range(100):
            f = outlet_poly_c(x, c) - yy
            a = np.where(f < 0, x, a)
            b = np.where(f > 0, x, b)
            slope = outlet_slope(x, c)
            with np.errstate(divide="ignore", invalid="ignore"):
                xn = np.where(f == 0.0, x, x - f / slope)
            bad = ~np.isfinite(xn) | (xn < a) | (xn > b)
            xn = np.where(bad, 0.5 * (a + b), xn)
            done = np.all(np.abs(xn - x) < 1e-13 * max(1.0, abs(hi))) or np.all(b - a < 1e-12)
            x = xn
            if done:
                break
        if out_of_range == "linear":
            with np.errstate(divide="ignore"):
                x = np.where(y < g_lo, lo + (y - g_lo) / outlet_slope(lo, c), x)
                x = np.where(y > g_hi, hi + (y - g_hi) / outlet_slope(hi, c), x)
        elif out_of_range == "nan":
            x = np.where((y < g_lo) | (y > g_hi), np.nan, x)
        elif out_of_range != "clip":
            raise InputError(f"inverse_outlet_c: out_of_range must be 'linear', 'clip' or 'nan', "
                             f"got {out_of_range!r}")
        return x if x.ndim else float(x)

    # --- the outlet the day-ahead problem uses --------------------------------------------------
    @property
    def start_floor(self) -> bool:
        """Whether the problem adds the check ``T0 <= T_lim`` (eq. 13 form with ``floor_at_start``; the
        mixing form starts at the charge by construction)."""
        return bool(self.floor_at_start) and self.outlet_form == "eq13"

    def eq13_linear_c(self, t_avg_c):
        """Eq. 13 with tangent continuation outside its fitted range, numpy or CasADi [C]."""
        self._check_fitted()
        if isinstance(t_avg_c, (np.ndarray, float, int, list, np.floating)):
            return np.asarray(self.outlet_c(np.asarray(t_avg_c, float), extrapolate="linear"), float)
        import casadi as ca

        c = self.outlet_coef_
        lo, hi = self.input_bounds_["t_avg_c"]
        low = outlet_poly_c(lo, c) + outlet_slope(lo, c) * (t_avg_c - lo)
        high = outlet_poly_c(hi, c) + outlet_slope(hi, c) * (t_avg_c - hi)
        return ca.if_else(t_avg_c < lo, low, ca.if_else(t_avg_c > hi, high, outlet_poly_c(t_avg_c, c)))

    def operating_outlet_c(self, t0_c, t_avg_c):
        """The outlet during operation in :attr:`outlet_form`, numpy or CasADi [C] (no start floor:
        :attr:`start_floor` says whether the problem adds one).

        Parameters
        ----------
        t0_c : numeric or casadi symbol
            The day's start temperature (the charge) [C].
        t_avg_c : numeric, array or casadi symbol
            Average tank temperature [C].
        """
        self._check_fitted()
        if self.outlet_form == "mixing":
            if isinstance(t_avg_c, (list, tuple)):
                t_avg_c = np.asarray(t_avg_c, float)
            return outlet_mixing_c(t0_c, t_avg_c, self.mixing_coef_)
        return self.eq13_linear_c(t_avg_c)

    def end_check_c(self, t0_c, t_avg_end_c, load_rate_kw):
        """The outlet at the end of operation the end limit is checked on, numpy or CasADi [C]: the
        mixing form at the last state (the trajectory's own outlet), or eq. 14."""
        self._check_fitted()
        if self.outlet_form == "mixing":
            return outlet_mixing_c(t0_c, t_avg_end_c, self.mixing_coef_)
        return end_outlet_poly_c(t_avg_end_c, t_avg_end_c - t0_c, load_rate_kw, self.end_coef_)

    def largest_start_c(self, limit_c, rise_k):
        """Per step, the largest charge whose operating outlet after ``rise_k`` meets ``limit_c`` [C]
        (the closed form's coil term; eq. 13: ``g^-1(limit) - rise``, tangent continuation)."""
        self._check_fitted()
        if self.outlet_form == "mixing":
            return mixing_start_c(limit_c, rise_k, self.mixing_coef_)
        return self.inverse_outlet_c(limit_c, out_of_range="linear") - np.asarray(rise_k, float)

    def end_outlet_c(self, t_avg_end_c, rise_k, load_rate_kw):
        """Eq. 14: the outlet at the end of operation [C] (arrays broadcast)."""
        self._check_fitted()
        return end_outlet_poly_c(np.asarray(t_avg_end_c, float), np.asarray(rise_k, float),
                                 np.asarray(load_rate_kw, float), self.end_coef_)

    def eq14_largest_start_c(self, rise_k: float, load_rate_kw: float, limit_c: float, upper_c: float = np.inf) -> float:
        """The largest charge ``T0 <= upper_c`` [C] at which eq. 14 meets ``limit_c`` at a fixed rise [K] and load rate
        [kW]: a root of ``a (T0 + R)^2 + b (T0 + R) + c R + (d + e R) LR + f = limit_c``; ``-inf`` if none."""
        self._check_fitted()
        r_n, lr = float(rise_k), float(load_rate_kw)
        a, b, c, dd, e, f = (float(v) for v in self.end_coef_)
        const = c * r_n + (dd + e * r_n) * lr + f - float(limit_c)
        coeffs = [a, 2 * a * r_n + b, a * r_n ** 2 + b * r_n + const]
        roots = np.roots(coeffs) if abs(a) > 0 else np.roots(coeffs[1:])
        best = -np.inf
        for r in roots:
            if abs(r.imag) > 1e-12 or r.real > upper_c:
                continue
            r = float(r.real)
            if end_outlet_poly_c(r - 1e-6 + r_n, r_n, lr, self.end_coef_) <= limit_c:
                best = max(best, r)
        return best

    # --- one day -------------------------------------------------------------------------------
    def simulate_day(self, t0_c: float, q_tes_kw, dt_s: float | None = None) -> dict:
        """Forecast one operating day from its start temperature and its discharge profile.

        Parameters
        ----------
        t0_c : float
            Average tank temperature at the start of operation (the charge) [C].
        q_tes_kw : array_like, shape (N,)
            Discharge per operating step [kW] (the building load seen by the tank).
        dt_s : float, optional
            Step [s]; default the training frame's.

        Returns
        -------
        dict
            ``t_avg_c`` (N + 1 states, eq. 12), ``t_out_c`` (N, eq. 13 at ``T(k)``, floored
            at ``t0_c`` when ``floor_at_start``), ``t_out_eq13_c`` (eq. 13 alone),
            ``rise_k``, ``load_rate_kw``, ``t_out_end_c`` (eq. 14 at ``T(N)``, floored
            likewise), ``t_out_end_eq14_c`` (eq. 14 alone).
        """
        self._check_fitted()
        dt_s = self.dt_s_ if dt_s is None else float(dt_s)
        q = np.asarray(q_tes_kw, float).ravel()
        t = tank_trajectory_c(t0_c, q, dt_s, self.capacity_kj_per_k_)
        rise = float(t[-1] - t[0])
        lr = float(q.mean()) if q.size else 0.0
        g = np.asarray(self.outlet_c(t[:-1]), float)
        end = float(self.end_outlet_c(t[-1], rise, lr))
        floor = float(t0_c) if self.floor_at_start else -np.inf
        return {"t_avg_c": t, "t_out_c": np.maximum(g, floor), "t_out_eq13_c": g, "rise_k": rise,
                "load_rate_kw": lr, "t_out_end_c": max(end, floor), "t_out_end_eq14_c": end}

    def predict_days(self, frame_or_days) -> pd.DataFrame:
        """One row per operating day: measured and forecast outlet at the peak step and at the end.

        The forecast runs eq. 12 from the day's measured ``T0`` with the measured
        discharge (:meth:`simulate_day`); the ``static`` columns apply eqs. 13-14 to the
        measured layer mean instead (output equations alone).

        Parameters
        ----------
        frame_or_days : DataFrame or list of dict
            A BAS frame, or :func:`tes_days` output (which may carry truths).
        """
        self._check_fitted()
        days = self.days(frame_or_days) if isinstance(frame_or_days, pd.DataFrame) else frame_or_days

        def floor(d):
            return d["t0_c"] if self.floor_at_start else -np.inf

        rows = []
        for d in days:
            sim = self.simulate_day(d["t0_c"], d["q_kw"], d["dt_s"])
            k = d["peak"]
            row = {
                "date": d["date"], "peak_time": d["index"][k], "collapsed": d["collapsed"],
                "t0_c": d["t0_c"], "load_rate_kw": d["load_rate_kw"], "rise_k": d["rise_k"],
                "t_avg_peak_c": d["t_avg_c"][k], "t_avg_peak_pred_c": sim["t_avg_c"][k],
                "t_out_peak_c": d["t_out_c"][k], "t_out_peak_pred_c": float(sim["t_out_c"][k]),
                "t_out_peak_eq13_c": float(sim["t_out_eq13_c"][k]),
                "t_out_peak_static_c": float(max(self.outlet_c(d["t_avg_c"][k]), floor(d))),
                "t_end_c": d["t_end_c"], "t_end_pred_c": float(sim["t_avg_c"][-1]),
                "t_out_end_c": d["t_out_end_c"], "t_out_end_pred_c": sim["t_out_end_c"],
                "t_out_end_eq14_c": sim["t_out_end_eq14_c"],
                "t_out_end_static_c": float(max(self.end_outlet_c(d["t_end_c"], d["rise_k"], d["load_rate_kw"]),
                                                floor(d))),
            }
            if "true_t_out_c" in d:
                row["true_t_out_peak_c"] = float(d["true_t_out_c"][k])
                row["true_t_out_end_c"] = float(d["true_t_out_c"][-1])
            rows.append(row)
        return pd.DataFrame(rows).set_index("date")

    # --- CasADi --------------------------------------------------------------------------------
    def casadi_function(self):
        """What the day-ahead problem embeds of this model: the outlet during operation in :attr:`outlet_form`
        (:meth:`operating_outlet_c`) as ``casadi.Function("tes_outlet", [t0_c, t_avg_c], [t_out_c])`` [°C], an SX
        function (callable with floats, SX or MX). The problem adds the start check itself where
        :attr:`start_floor` asks for one; the energy balance is :meth:`casadi_step`."""
        import casadi as ca

        self._check_fitted()
        t0, t = ca.SX.sym("t0_c"), ca.SX.sym("t_avg_c")
        return ca.Function("tes_outlet", [t0, t], [self.operating_outlet_c(t0, t)], ["t0_c", "t_avg_c"], ["t_out_c"])

    def casadi_outlet(self, symbolic: str = "SX"):
        """Eq. 13 as ``casadi.Function("tes_eq13_outlet", [t_avg_c], [t_out_c])``.

        The plain cubic (monotone on ``input_bounds_["t_avg_c"]``); callable with
        floats, SX or MX.
        """
        import casadi as ca

        self._check_fitted()
        sym = {"SX": ca.SX, "MX": ca.MX}[symbolic]
        t = sym.sym("t_avg_c")
        return ca.Function("tes_eq13_outlet", [t], [outlet_poly_c(t, self.outlet_coef_)], ["t_avg_c"], ["t_out_c"])

    def casadi_end_outlet(self, symbolic: str = "SX"):
        """Eq. 14 as ``casadi.Function("tes_end_outlet", [t_avg_c, rise_k, load_rate_kw], [t_out_end_c])``."""
        import casadi as ca

        self._check_fitted()
        sym = {"SX": ca.SX, "MX": ca.MX}[symbolic]
        t, r, lr = sym.sym("t_avg_c"), sym.sym("rise_k"), sym.sym("load_rate_kw")
        return ca.Function("tes_end_outlet", [t, r, lr], [end_outlet_poly_c(t, r, lr, self.end_coef_)],
                           ["t_avg_c", "rise_k", "load_rate_kw"], ["t_out_end_c"])

    def casadi_step(self, symbolic: str = "SX"):
        """Eq. 12 as ``casadi.Function("tes_step", [t_avg_c, q_tes_kw], [t_avg_next_c])`` at ``dt_s_``."""
        import casadi as ca

        self._check_fitted()
        sym = {"SX": ca.SX, "MX": ca.MX}[symbolic]
        t, q = sym.sym("t_avg_c"), sym.sym("q_tes_kw")
        return ca.Function("tes_step", [t, q], [tank_step_c(t, q, self.dt_s_, self.capacity_kj_per_k_)],
                           ["t_avg_c", "q_tes_kw"], ["t_avg_next_c"])


def require_columns_truth(frame: pd.DataFrame) -> None:
    """Refuse a judging frame without the TES truths (:data:`TRUTH_COLUMNS`)."""
    missing = [c for c in TRUTH_COLUMNS if c not in frame.columns]
    if missing:
        raise InputError(f"TES validation: frame lacks truth column(s) {missing} (pass the frame with truths)")


# ---------------------------------------------------------------------------------------------
# the real stratified tank
# ---------------------------------------------------------------------------------------------
def real_tank_days(df: pd.DataFrame, model: TESModel | None = None, exclude_dates=(),
                   min_steps: int = 24) -> list[dict]:
    """:func:`tes_days` of the real tank's trend (:func:`real_tank_steps`) with ``model``'s settings.

    Days in ``exclude_dates`` and discharge days shorter than ``min_steps`` are left out.
    """
    model = TESModel(volume_m3=REAL_TANK_VOLUME_M3) if model is None else model
    steps = _keep_days(real_tank_steps(df, model.density_kg_m3, model.cp_kj_kgk), exclude_dates, min_steps)
    return tes_days(steps, model.capacity_kj_per_k, peak_skip_min=model.peak_skip_min,
                    peak_window_min=model.peak_window_min)


def fit_real_tank(df: pd.DataFrame, *, volume_m3: float | str = "infer", exclude_dates=(), min_steps: int = 24,
                  **params) -> TESModel:
    """Fit eqs. 12-14 to the real stratified tank (:func:`tescharge.real_tank.read_real_tank`).

    Parameters
    ----------
    df : DataFrame
        The real tank's 5-min trend (its discharge is the operating period).
    volume_m3 : float or "infer"
        Water volume of eq. 12 [m3]; ``"infer"``: the effective volume that closes
        eq. 12 best on the fitted days (rise = sum Q dt / C through the origin), with
        the stated :data:`REAL_TANK_VOLUME_M3` reported next to it in ``fit_info_``.
    exclude_dates : iterable
        Days to leave out (e.g. the flow-log gap of :func:`tescharge.real_tank.flow_gaps`).
    min_steps : int
        Discharge runs shorter than this are left out (too short for an end-of-operation row).
    **params
        Further :class:`TESModel` hyper-parameters.

    Returns
    -------
    TESModel
    """
    params.setdefault("floor_at_start", False)
    model = TESModel(volume_m3=REAL_TANK_VOLUME_M3, **params)
    steps = real_tank_steps(df, model.density_kg_m3, model.cp_kj_kgk)
    steps = _keep_days(steps, exclude_dates, min_steps)
    inferred = None
    if volume_m3 == "infer":
        days = tes_days(steps, model.capacity_kj_per_k)
        c_ls = energy_balance_closure(days, model.capacity_kj_per_k)["capacity_ls_kj_per_k"]
        inferred = c_ls / (model.density_kg_m3 * model.cp_kj_kgk)
        model.volume_m3 = float(inferred)
    else:
        model.volume_m3 = float(volume_m3)
    model._fit_steps(steps)
    model.fit_info_["volume_stated_m3"] = REAL_TANK_VOLUME_M3
    model.fit_info_["volume_inferred_m3"] = inferred
    return model


def _keep_days(steps: pd.DataFrame, exclude_dates, min_steps: int) -> pd.DataFrame:
    """Turn the operating flag off on excluded days and on days with fewer than ``min_steps``."""
    steps = steps.copy()
    dates = np.asarray(steps.index.date)
    op = steps["operating"].to_numpy(bool).copy()
    ex = {pd.Timestamp(x).date() for x in exclude_dates}
    for d in set(dates[op]):
        m = dates == d
        if d in ex or op[m].sum() < min_steps:
            op[m] = False
    steps["operating"] = op
    steps["outlet_valid"] = steps["outlet_valid"].to_numpy(bool) & op
    return steps

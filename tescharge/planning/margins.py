r"""Robust margins from the closed loop: conformal quantiles of what the plans missed.

The robust mode backs its plans off (:class:`~tescharge.formulation.settings.Backoffs`). Margins
measured submodel by submodel (:func:`~tescharge.planning.calibration.measure_backoffs`) miss what
decides a day: a plan fails where the water the coil gets is warmer than planned at the steps
that bind, and that error is the sum of the tank-load forecast's (through the steep part of the
outlet curve), the outlet model's, the charge the heat pump really reached and the plate
exchanger's. So the margin is calibrated where all of them act together, in the closed loop:

1. the calibration period's last weeks (:data:`~tescharge.surrogates.data.MARGIN_PERIOD`, days no submodel
   was fitted on)
   are planned as the plan plans them (fixed mode, :func:`~tescharge.planning.plan.plan_profiles`
   with the forecast the robust plans will have: the realistic day-ahead error model by default)
   and the plans are applied to the plant — on the emulator here; on a real building these are
   the first weeks of operation with the planner in the loop, before margins exist;
2. each day's **score** is the largest excess of the measured coil-inlet water (``t_chws_c``, BAS)
   over the planned one (planned tank outlet plus the planned exchanger approach) over the steps
   whose planned slack is within ``near_k`` of the day's smallest (the binding region: an error
   elsewhere cannot make the day fail);
3. the back-off is the split-conformal quantile of the scores (:func:`conformal_quantile`): for a
   new day exchangeable with the calibration days, the measured water stays within the margin of
   the plan over its binding region with probability at least ``coverage`` (finite-sample
   guarantee, Vovk et al. 2005; Angelopoulos & Bates 2023). Two shapes are scored: a constant
   outlet margin [K], and a factor on the planned discharge (the second score: the least factor
   whose planned water covers the measured one; a forecast's load error accumulates over the day,
   so its outlet error grows towards the evening); both have the same coverage, and the one that
   costs the calibration days' plans less charge temperature is kept.

The guarantee is marginal over days and holds for the plans the scores were measured on (the
fixed mode's): a backed-off plan is colder and sees a flatter part of the outlet curve, where the
same error costs less, so in that sense the margin errs on the safe side. The limit itself is not
observable from the BAS (the emulator's ``true_t_lim_c`` is a hidden truth), so its error is not
in the score; the closed-loop study judges the result against the truth.
"""
from __future__ import annotations

import logging
import math

import numpy as np
import pandas as pd

from ..errors import InputError
from ..formulation.fixed import closed_form_t0, evaluate
from ..formulation.problem import T0_MAX_C, T0_MIN_C
from ..formulation.profiles import Submodels
from ..formulation.settings import Backoffs
from ..surrogates.data import MARGIN_PERIOD, bas_view, operating_mask, select_days

log = logging.getLogger("tescharge.planning.margins")

COVERAGE = 0.95
"""Default per-day coverage of the conformal margin [-]: the share of days the closed loop asks to be no worse
than conventional (with 19 or more calibration days it is reachable; with 22 it takes the largest score)."""
NEAR_BINDING_K = 1.0
"""Steps whose planned slack is within this of the day's smallest form the binding region [K]."""
CONVENTIONAL_C = 6.0
"""Charge of a day planned infeasible, as the closed loop applies it [°C]."""


def conformal_quantile(scores, coverage: float) -> float:
    r"""The split-conformal quantile: the :math:`\lceil (n+1)\,c \rceil`-th smallest of ``n`` scores.

    Parameters
    ----------
    scores : array_like
        Calibration scores (one per exchangeable unit, here a day).
    coverage : float
        Target coverage ``c`` in (0, 1).

    Raises
    ------
    ValueError
        Non-finite scores, ``coverage`` outside (0, 1), or too few scores for it
        (:math:`\lceil (n+1) c \rceil > n`: the guarantee then needs an infinite margin).
    """
    s = np.sort(np.asarray(scores, float).ravel())
    if not 0.0 < coverage < 1.0:
        raise InputError(f"conformal_quantile: coverage must lie in (0, 1), got {coverage}")
    if s.size == 0 or not np.isfinite(s).all():
        raise InputError(f"conformal_quantile: need finite scores, got {s.size} with "
                         f"{int((~np.isfinite(s)).sum())} non-finite")
    k = math.ceil((s.size + 1) * coverage)
    if k > s.size:
        raise InputError(f"conformal_quantile: {s.size} scores cannot give {coverage:.0%} coverage "
                         f"(need at least {math.ceil(coverage / (1 - coverage))})")
    return float(s[k - 1])


def plan_charges(models: Submodels, weather: str, days, config) -> tuple[dict, dict]:
    """Fixed-mode plans of ``days`` as the plan makes them (closed form on
    :func:`~tescharge.planning.plan.plan_profiles`, forecast and step from ``config``).

    Returns
    -------
    (dict, dict)
        ``date -> charge [°C]`` (infeasible days: :data:`CONVENTIONAL_C`) and ``date -> DayProfiles``.
    """
    from .plan import plan_profiles

    charges, profiles = {}, {}
    for d in days:
        pr = plan_profiles(d, weather, config, models)[0]
        t0 = closed_form_t0(pr)[0]
        charges[d] = float(min(t0, T0_MAX_C)) if np.isfinite(t0) and t0 >= T0_MIN_C else CONVENTIONAL_C
        profiles[d] = pr
    return charges, profiles


def day_scores(models: Submodels, profiles: dict, charges: dict, plant: pd.DataFrame,
               near_k: float = NEAR_BINDING_K) -> pd.DataFrame:
    """One row per day: how much warmer the coil-inlet water was than planned over the binding region.

    Parameters
    ----------
    profiles, charges : dict
        :func:`plan_charges` output.
    plant : DataFrame
        The BAS frame of the plant run with those charges (hidden truths are not read).
    near_k : float
        :data:`NEAR_BINDING_K` [K].

    Returns
    -------
    DataFrame
        Index ``date``; ``charge_c``, ``score_k`` (the day's score [K]), ``load_factor_score`` (the least
        factor on the planned discharge that covers the measured water over the binding region [-]),
        ``all_steps_max_k`` (the largest excess over every step), ``t0_measured_c`` (layer mean before
        operation), ``n_near``.
    """
    bas = bas_view(plant)
    layers = [f"t_tes_l{i:02d}_c" for i in range(1, 17)]
    rows = []
    for d, pr in profiles.items():
        day = select_days(bas, str(d), str(d))
        on = operating_mask(day)
        k = int(round(pr.step_s / 300.0))
        if on.sum() != pr.n_steps * k:
            log.warning("%s: the plant ran %d operating steps, the plan %d; day left out", d, on.sum(), pr.n_steps)
            continue
        ev = evaluate(pr, charges[d])
        q = np.asarray(ev["derived"].q_tes_kw, float)
        rise = np.asarray(ev["t_avg_c"][1:], float) - charges[d]
        measured = day["t_chws_c"].to_numpy(float)[on].reshape(-1, k).max(axis=1)
        excess = measured - _planned_inlet(models, charges[d], rise, q, 1.0)
        slack = ev["coil_slack_k"]
        near = slack <= slack.min() + near_k
        i0 = int(np.flatnonzero(on)[0])
        rows.append({"date": d, "charge_c": charges[d], "score_k": float(excess[near].max()),
                     "load_factor_score": _factor_score(models, charges[d], rise[near], q[near],
                                                        measured[near]),
                     "all_steps_max_k": float(excess.max()),
                     "t0_measured_c": float(day[layers].iloc[max(i0 - 1, 0)].mean()), "n_near": int(near.sum())})
    if not rows:
        raise InputError("day_scores: no day the plant and the plans agree on")
    return pd.DataFrame(rows).set_index("date")


def _planned_inlet(models: Submodels, t0_c: float, rise_k, q_kw, factor):
    """The coil-inlet water the plan predicts with the discharge scaled by ``factor`` [°C]."""
    rise_k, q_kw = np.asarray(rise_k, float), np.asarray(q_kw, float)
    out = np.asarray(models.tes.operating_outlet_c(t0_c, t0_c + factor * rise_k), float)
    return out + (0.0 if models.plate_hx is None else np.asarray(models.plate_hx.approach_k(factor * q_kw), float))


def _factor_score(models: Submodels, t0_c: float, rise_k, q_kw, measured_c, hi: float = 5.0) -> float:
    """The least discharge factor ``f`` at which the planned inlet covers the measured one at every given step
    (bisection on ``[0, hi]``; the planned inlet is increasing in ``f``)."""
    lo_f, hi_f = 0.0, hi
    if np.all(_planned_inlet(models, t0_c, rise_k, q_kw, lo_f) >= measured_c):
        return 0.0
    if not np.all(_planned_inlet(models, t0_c, rise_k, q_kw, hi_f) >= measured_c):
        return hi
    for _ in range(50):
        mid = 0.5 * (lo_f + hi_f)
        if np.all(_planned_inlet(models, t0_c, rise_k, q_kw, mid) >= measured_c):
            hi_f = mid
        else:
            lo_f = mid
    return hi_f


def conformal_backoffs(models: Submodels, weather: str, *, coverage: float = COVERAGE, period=None,
                       forecast: str = "realistic", forecast_seed: int = 0, spinup_days: int = 7, seed: int = 0,
                       near_k: float = NEAR_BINDING_K, not_before=None) -> tuple[Backoffs, dict]:
    """The robust mode's margin from a closed-loop run of the calibration period's last weeks.

    Parameters
    ----------
    models : Submodels
        Fitted (their own back-offs are not used).
    weather : str
        The weather the days are planned from and the plant is run on
        (:func:`tescharge.weather.load_weather`).
    coverage : float
        Per-day coverage [-].
    period : (str, str), optional
        First and last day; default ``MARGIN_PERIOD``. When it holds fewer operating days than the coverage
        needs (:func:`conformal_quantile`: 19 for 95 %; a month with a long holiday may hold 17), its first day
        moves earlier until it does, never before ``not_before`` (the day after the submodels' training days),
        and the evidence says so.
    not_before : date-like, optional
        The earliest day the period may be extended to (default: no extension).
    forecast : {"realistic", "perfect"}
        The plans' forecast (:mod:`tescharge.planning.forecast`), with ``forecast_seed``.
    spinup_days, seed : int
        The plant run's spin-up [d] and seed.

    Returns
    -------
    (Backoffs, dict)
        ``Backoffs(load_factor=1, limit_k=0, outlet_k=q)`` and the evidence: the period, the number of
        days, the scores' quantiles, the coverage the margin reached on the calibration scores.
    """
    from ..emulator import emulate_period
    from .config import load_config

    first, last = period or MARGIN_PERIOD
    cfg = load_config(overrides={"forecast.error": forecast, "forecast.seed": int(forecast_seed)})
    from .forecast import forecast_day_frame

    def _operating(d) -> bool:
        return bool(operating_mask(forecast_day_frame(d, weather)).any())

    days = [d.date() for d in pd.date_range(first, last) if _operating(d.date())]
    need = math.ceil(coverage / (1.0 - coverage))
    requested = (str(first), str(last))
    if not_before is not None:
        lo = pd.Timestamp(not_before).date()
        d = pd.Timestamp(first).date() - pd.Timedelta(days=1)
        while len(days) < need and d >= lo:
            if _operating(d):
                days.insert(0, d)
            first = str(d)
            d -= pd.Timedelta(days=1)
    if not days:
        raise InputError(f"conformal_backoffs: no operating day in {first}..{last}")
    from ..progress import stage

    stage("robust margin: planning %d days of %s..%s and running them on the plant", len(days), first, last)
    charges, profiles = plan_charges(models, weather, days, cfg)
    table = {d.date(): CONVENTIONAL_C for d in pd.date_range(pd.Timestamp(first) - pd.Timedelta(days=spinup_days),
                                                             last)}
    table.update(charges)
    plant = emulate_period(weather, first, last, table, spinup_days=spinup_days, seed=seed).bas
    scores = day_scores(models, profiles, charges, plant, near_k)
    q = max(0.0, conformal_quantile(scores["score_k"], coverage))
    f = max(1.0, conformal_quantile(scores["load_factor_score"], coverage))
    # Two shapes of the same coverage: a constant outlet margin, or a factor on the discharge (its error grows
    # with the day's energy). The one that costs the calibration days less charge temperature is kept.
    shapes = {"outlet": Backoffs(outlet_k=q, quantile=float(coverage)),
              "load": Backoffs(load_factor=f, quantile=float(coverage))}
    cost = {}
    for name, b in shapes.items():
        t0 = [closed_form_t0(pr, backoffs=b)[0] for pr in profiles.values()]
        cost[name] = float(np.mean([min(max(t, T0_MIN_C), T0_MAX_C) if np.isfinite(t) else T0_MIN_C for t in t0]))
    shape = max(cost, key=cost.get)
    info = {"period": [str(first), str(last)], "requested_period": list(requested), "n_days": int(len(scores)),
            "coverage": float(coverage),
            "forecast": forecast, "forecast_seed": int(forecast_seed),
            "near_binding_k": float(near_k), "outlet_k": q, "load_factor": f, "shape": shape,
            "mean_robust_t0_c": cost,
            "score_quantiles_k": {p: float(np.quantile(scores["score_k"], p)) for p in (0.5, 0.75, 0.9)},
            "share_within": float((scores["score_k"] <= q).mean()),
            "mean_charge_c": float(scores["charge_c"].mean()),
            "days": {str(d): {"charge_c": r.charge_c, "score_k": r.score_k, "load_factor_score": r.load_factor_score}
                     for d, r in scores.iterrows()}}
    what = ("coil-inlet excess over the binding region" if shape == "outlet"
            else "discharge factor that covers the measured coil-inlet water over the binding region")
    src = (f"closed loop {first}..{last} ({len(scores)} days, fixed-mode plans on a {forecast} forecast applied on "
           f"{weather}): conformal {coverage:.0%} quantile of the {what}")
    b = shapes[shape]
    return Backoffs(load_factor=b.load_factor, limit_k=0.0, outlet_k=b.outlet_k, quantile=float(coverage),
                    source=src), info

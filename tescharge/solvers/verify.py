"""Every answer is verified before it is called optimal: forward simulation (fixed, robust) or the NLP's own
constraint function at the returned point (shaping), and the one place a Result is assembled."""
from __future__ import annotations

import numpy as np
import pandas as pd

from ..formulation.fixed import evaluate, trajectory_frame
from ..formulation.problem import T0_MAX_C, T0_MIN_C
from .result import Result, SolveInfo

FEASIBILITY_TOL_K = 1e-7
"""A check counts as met when ``lhs - rhs <= FEASIBILITY_TOL_K`` [K] (round-off of the verifying simulation)."""


def scenarios_of(profiles) -> list:
    return list(profiles) if isinstance(profiles, (list, tuple)) else [profiles]


def evaluate_all(profiles, t0_c, settings, backoffs) -> list[dict]:
    """:func:`evaluate` of every forecast scenario at ``t0_c``."""
    return [evaluate(pr, t0_c, settings, backoffs) for pr in scenarios_of(profiles)]


def stacked_trajectory(profiles, evs) -> pd.DataFrame:
    scen = scenarios_of(profiles)
    frames = [trajectory_frame(pr, ev) for pr, ev in zip(scen, evs)]
    if len(frames) == 1:
        return frames[0]
    return pd.concat([f.assign(scenario=i) for i, f in enumerate(frames)], ignore_index=True)


def envelope_counts(traj: pd.DataFrame, step) -> tuple[int, int, bool]:
    """``(steps outside, steps, whether the binding step is outside)`` of the coil limit's fitted envelope."""
    if "coil_in_envelope" not in traj or not len(traj):
        return 0, 0, False
    inside = traj["coil_in_envelope"].to_numpy(bool)
    return int((~inside).sum()), int(inside.size), bool(step is not None and step < inside.size and not inside[step])


def envelope_note(traj: pd.DataFrame, step) -> str:
    """A warning when the binding step's coil inputs lie outside the smooth limit's fitted envelope."""
    n_out, n, binding_out = envelope_counts(traj, step)
    if binding_out:
        return (f"; WARNING: the binding step's coil inputs lie outside the coil limit's fitted envelope "
                f"(T_lim held at the envelope's boundary limit; {n_out} of {n} steps outside)")
    if n_out:
        return f"; note: {n_out} of {n} steps have coil inputs outside the fitted envelope"
    return ""


def binding_of(traj: pd.DataFrame, end_slack_k: float, t0_c: float, floor: bool, t0_max_c: float = T0_MAX_C):
    """Which limit binds at ``t0_c``: (binding, row, time)."""
    slack = traj["slack_k"].to_numpy(float)
    k = int(np.argmin(slack))
    cands = [(float(slack[k]), "coil", k), (float(end_slack_k), "end", None), (t0_max_c - t0_c, "upper bound", None)]
    _, what, step = min(cands, key=lambda c: c[0])
    if what == "coil" and floor and traj["t_out_model_c"].iloc[k] < t0_c:
        what = "start"
    return what, step, (traj["time"].iloc[step] if step is not None else None)


def finish_numeric(profiles, t0_c, *, mode, method, settings, backoffs, info: SolveInfo | None = None,
                   message: str | None = None, t0_min_c=T0_MIN_C, t0_max_c=T0_MAX_C, **info_fields) -> Result:
    """Verify ``t0_c`` by forward simulation of every scenario and build the Result (optimal or infeasible).

    ``info``: how the solve went (:class:`SolveInfo`); ``info_fields``: its fields given one by one instead
    (an unknown one is a TypeError)."""
    info = SolveInfo.of(info, **info_fields)
    floor = scenarios_of(profiles)[0].models.tes.start_floor
    if np.isfinite(t0_c) and t0_c >= t0_min_c - FEASIBILITY_TOL_K:
        t0_c = float(min(max(t0_c, t0_min_c), t0_max_c))
        evs = evaluate_all(profiles, t0_c, settings, backoffs)
        traj = stacked_trajectory(profiles, evs)
        viol = max(ev["violation_k"] for ev in evs)
        end_slack = min(ev["end_slack_k"] for ev in evs)
        t_end = max(ev["t_out_end_c"] for ev in evs)
        if viol > FEASIBILITY_TOL_K:
            return Result.of(np.nan, "failed", f"{message or ''}; the forward simulation at T0 = {t0_c:.6f} °C violates a "
                             f"check by {viol:.3g} K", mode, method, info, trajectory=traj, t_out_end_c=t_end)
        what, step, when = binding_of(traj, end_slack, t0_c, floor, t0_max_c)
        return Result.of(t0_c, "optimal", (message or "optimal") + envelope_note(traj, step), mode, method, info, binding=what,
                         binding_step=step, binding_time=when, t_out_end_c=t_end, trajectory=traj)
    return infeasible_numeric(profiles, mode=mode, method=method, settings=settings, backoffs=backoffs,
                              t0_min_c=t0_min_c, info=info, message=message or "")


def infeasible_numeric(profiles, *, mode, method, settings, backoffs, info: SolveInfo | None = None,
                       message: str = "", t0_min_c=T0_MIN_C, **info_fields) -> Result:
    """The Result of a day no charge >= ``t0_min_c`` can serve, certified at ``t0_min_c`` (``info`` and
    ``info_fields`` as :func:`finish_numeric`)."""
    info = SolveInfo.of(info, **info_fields)
    evs = evaluate_all(profiles, t0_min_c, settings, backoffs)
    traj = stacked_trajectory(profiles, evs)
    floor = scenarios_of(profiles)[0].models.tes.start_floor
    viol = max(ev["violation_k"] for ev in evs)
    if viol <= FEASIBILITY_TOL_K:
        return Result.of(np.nan, "failed", f"{message}; but T0 = {t0_min_c} °C meets every check: not infeasible",
                         mode, method, info, trajectory=traj)
    slack = traj["slack_k"].to_numpy(float)
    k = int(np.argmin(slack))
    end_slack = min(ev["end_slack_k"] for ev in evs)
    if -slack[k] >= -end_slack:
        what, step, when = "coil", k, traj["time"].iloc[k]
        if floor and traj["t_out_model_c"].iloc[k] < t0_min_c:
            what = "start"
    else:
        what, step, when = "end", None, None
    return infeasible_result(traj, what, step, when, viol, t0_min_c, message, mode, method, info,
                             t_out_end_c=max(ev["t_out_end_c"] for ev in evs))


def infeasible_result(traj, what, step, when, shortfall, t0_min_c, msg, mode, method, info: SolveInfo, *,
                      t_out_end_c: float = np.nan) -> Result:
    """The infeasible Result: the check ``what`` (at ``step``) missed by ``shortfall`` [K] at ``t0_min_c``."""
    where = f"step {step} ({when})" if step is not None else "the end of operation"
    where += envelope_note(traj, step)
    kind = "start-temperature" if what == "start" else what
    return Result.of(np.nan, "infeasible", f"{msg + '; ' if msg else ''}infeasible: at T0 = {t0_min_c} °C the "
                     f"{kind} limit is missed by {shortfall:.4f} K at {where}", mode, method, info, binding=what,
                     binding_step=step, binding_time=when, shortfall_k=float(shortfall), trajectory=traj,
                     t_out_end_c=t_out_end_c)

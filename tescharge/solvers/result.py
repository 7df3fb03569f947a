"""One result type for every solver of the day-ahead problem (DESIGN.md §5).

Modelled on scipy's ``OptimizeResult`` and Pyomo's results: why the solver stopped
(``message``, ``stats``) is kept apart from what was obtained (``status``, ``t0_c``),
and a number is never presented as optimal when it is not: unless ``status`` is
``"optimal"``, ``t0_c`` is NaN.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace

import pandas as pd

from ..errors import InputError, InputTypeError

STATUSES = ("optimal", "infeasible", "failed")


@dataclass
class SolveInfo:
    """How one solve went, whatever its answer: what every :class:`Result` records beside the answer.

    Attributes
    ----------
    iterations : int
        NLP/SCA iterations; bisection: trials; closed form: 0.
    build_s, solve_s : float
        Time to build the problem (0 when it was already built) and to solve [s].
    solver, solver_version : str
    options : dict
        Options the solver ran with.
    stats : dict
        Raw solver statistics.
    solution : dict
        NLP methods: the primal and dual values and the parameter vector (see :attr:`Result.solution`).
    """

    iterations: int = 0
    build_s: float = 0.0
    solve_s: float = 0.0
    solver: str = ""
    solver_version: str = ""
    options: dict = field(default_factory=dict)
    stats: dict = field(default_factory=dict)
    solution: dict = field(default_factory=dict)

    @classmethod
    def of(cls, info: SolveInfo | dict | None = None, **values) -> SolveInfo:
        """An info from another (or a dict of its fields) with ``values`` replaced; an unknown field is a
        TypeError (:class:`~tescharge.errors.InputTypeError`)."""
        base = info if isinstance(info, SolveInfo) else cls()
        if isinstance(info, dict):
            values = {**info, **values}
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(values) - names)
        if unknown:
            raise InputTypeError(f"SolveInfo: unknown field(s) {unknown}; known {sorted(names)}")
        return replace(base, **values) if values else base

    def as_fields(self) -> dict:
        """The fields by name (what :class:`Result` takes)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


@dataclass
class Result:
    """The answer of one solve.

    Attributes
    ----------
    t0_c : float
        Optimal charge setpoint ``T0*`` [°C]; NaN unless ``status == "optimal"``.
    status : {"optimal", "infeasible", "failed"}
        ``infeasible``: no ``T0 >= 5 °C`` meets every check (certified by the forward
        simulation at the lower bound); ``failed``: the solver did not deliver a verified answer.
    message : str
        Why the solver stopped (its own words, plus what was checked).
    mode : str
        ``"fixed"``, ``"shaping"`` or ``"robust"`` (DESIGN.md §4).
    method : str
        One of :data:`tescharge.solvers.METHODS`.
    iterations : int
        NLP/SCA iterations; bisection: forward simulations (fixed, robust) or inner feasibility
        solves (shaping); closed form: 0.
    build_s, solve_s : float
        Time to build the problem (0 when it was already built) and to solve [s].
    binding : str or None
        Which limit binds (optimal) or is missed (infeasible): ``"coil"``, ``"start"`` (the start-temperature check ``T0 <= T_lim`` of the eq. 13 form),
        ``"end"`` (eq. 14 <= 17 °C) or ``"upper bound"`` (13 °C).
    binding_step : int or None
        Index of the coil check (trajectory row) with the least slack; None when ``binding`` is
        ``"end"`` or ``"upper bound"``.
    binding_time : Timestamp or None
        Start time of that step.
    shortfall_k : float or None
        Infeasible only: by how much the worst check is missed at the coldest charge (5 °C),
        ``max(t_out - t_lim, t_out_end - 17)`` [K] (> 0).
    fallback_t0_c : float
        Infeasible only, when the plan was asked for one (:func:`tescharge.planning.plan.plan_day`,
        ``infeasible.charge``): the charge to apply instead [°C]; NaN otherwise.
    t_out_end_c : float
        Outlet at the end of operation (eq. 14, floored) of the trajectory [°C]; its limit is 17 °C.
    trajectory : DataFrame
        One row per operating step at the returned charge (at 5 °C when infeasible; empty when
        failed): ``time, q_tes_kw, t_avg_start_c, t_avg_c`` (the end-of-interval state the check
        uses), ``t_out_model_c, t_out_c, t_lim_c, slack_k, t_room_c, rh_pct, q_coil_kw``.
        ``t_out_c <= t_lim_c`` is exactly that step's coil check.
    solver, solver_version : str
    options : dict
        Options the solver ran with.
    stats : dict
        Raw solver statistics (Ipopt's ``return_status``, ``iter_count``, ... ; bisection's bracket).
    """

    t0_c: float
    status: str
    message: str
    mode: str
    method: str
    iterations: int = 0
    build_s: float = 0.0
    solve_s: float = 0.0
    binding: str | None = None
    binding_step: int | None = None
    binding_time: pd.Timestamp | None = None
    shortfall_k: float | None = None
    fallback_t0_c: float = math.nan
    t_out_end_c: float = math.nan
    trajectory: pd.DataFrame = field(default_factory=pd.DataFrame, repr=False)
    solver: str = ""
    solver_version: str = ""
    options: dict = field(default_factory=dict, repr=False)
    stats: dict = field(default_factory=dict, repr=False)
    solution: dict = field(default_factory=dict, repr=False)
    """NLP methods: the primal and dual values of the problem's full form (``x``, ``lam_g``, ``lam_x``,
    scaled), the parameter vector ``p`` and ``solver``, the same of the form the solver was given
    (:mod:`tescharge.solvers.form`) — what a warm start of the next solve and the sensitivities read."""

    def __post_init__(self):
        if self.status not in STATUSES:
            raise InputError(f"Result: status must be one of {STATUSES}, got {self.status!r}")
        if self.status == "optimal":
            if not math.isfinite(self.t0_c):
                raise InputError("Result: an optimal result needs a finite t0_c")
        else:
            self.t0_c = math.nan
        if self.status == "infeasible" and not (self.shortfall_k is not None and self.shortfall_k > 0):
            raise InputError("Result: an infeasible result needs shortfall_k > 0")
        if self.status != "infeasible":
            self.fallback_t0_c = math.nan

    @classmethod
    def of(cls, t0_c: float, status: str, message: str, mode: str, method: str, info: SolveInfo, *,
           binding: str | None = None, binding_step: int | None = None, binding_time=None,
           shortfall_k: float | None = None, t_out_end_c: float = math.nan,
           trajectory: pd.DataFrame | None = None) -> Result:
        """The Result of an answer and the :class:`SolveInfo` of the solve that gave it."""
        return cls(t0_c, status, message, mode, method, binding=binding, binding_step=binding_step,
                   binding_time=binding_time, shortfall_k=shortfall_k, t_out_end_c=t_out_end_c,
                   trajectory=pd.DataFrame() if trajectory is None else trajectory, **info.as_fields())

    @property
    def info(self) -> SolveInfo:
        """How the solve went (:class:`SolveInfo`)."""
        return SolveInfo(self.iterations, self.build_s, self.solve_s, self.solver, self.solver_version,
                         self.options, self.stats, self.solution)

    @property
    def success(self) -> bool:
        """``status == "optimal"``."""
        return self.status == "optimal"

    def summary(self) -> str:
        """One line: method, status, T0*, binding limit, iterations, times."""
        where = f" at step {self.binding_step} ({self.binding_time})" if self.binding_step is not None else ""
        extra = f", shortfall {self.shortfall_k:.4f} K" if self.shortfall_k else ""
        return (f"{self.method}: {self.status}, T0* = {self.t0_c:.6f} °C, binding {self.binding}{where}{extra}; "
                f"{self.iterations} it, build {self.build_s:.3f} s, solve {self.solve_s * 1e3:.2f} ms")

"""Solvers of the day-ahead problem and their one Result type (DESIGN.md §5).

``solve(profiles, mode=..., method=...)`` with

* ``"ipopt"`` (default): the raw CasADi ``nlpsol`` of
  :class:`tescharge.formulation.problem.DayAheadProblem`, built once per (mode, N, Δt,
  submodels, scenarios), the day as the parameter vector; the answer is accepted only on
  Ipopt's ``Solve_Succeeded`` and after verification (forward simulation in the fixed and
  robust modes, the NLP's own constraints at the returned point in shaping mode);
  ``warm_start=`` a previous Result of the same problem starts from its multipliers (and in shaping mode
  its primal point; :meth:`tescharge.solvers.nlp.CondensedNLP.warm`, :meth:`~tescharge.solvers.nlp.ShapingNLP.warm`);
* ``"sqpmethod"``: CasADi's SQP (QRQP subproblems) on the same problem, for benchmarks (fatrop does not fit:
  see :data:`tescharge.formulation.problem.NLP_SOLVERS`);
* ``"bisection"``: the paper's iterative method — forward simulation of the tank and the
  ``T_out <= T_lim`` check at every step, bisection on ``T0`` to ``tol`` (1e-4 K); in shaping mode
  each trial solves an inner feasibility NLP (:func:`tescharge.solvers.nlp.shaping_feasibility`);
* ``"closed-form"``: fixed and robust modes, :func:`tescharge.formulation.fixed.closed_form_t0`;
* ``"sca"``: successive convex approximation with cvxpy + Clarabel (:mod:`tescharge.solvers.sca`).

Infeasible days give ``status="infeasible"``, the binding step and the shortfall, never an
exception; a failed solve says so and, with ``fallback="bisection"``, is answered by bisection
(the message says so).

How an NLP is handed to its solver lives here too: :mod:`.build` (the solver's options and its
construction, once per problem, cold and warm), :mod:`.form` (the solver's view of the problem: a coil
limit that depends on the parameters only lifted out, linear one-variable rows as bounds, the comfort
band's two rows per step as one two-sided row, and the map of a solution back to the full form's
primal and dual values), :mod:`.jit` (the shaping NLP's functions and derivatives compiled to C and kept in
the cache folder, in the background on a miss), :mod:`.pool` (:func:`~tescharge.solvers.pool.solve_days`,
a season of days over forked workers); :class:`SolveInfo` is the record of how a solve went that every
:class:`Result` carries.
"""
from __future__ import annotations

from ..errors import InputError, InputTypeError
from ..formulation.problem import MODES, DayAheadProblem, mode_spec
from ..formulation.profiles import DayProfiles
from ..formulation.settings import Backoffs, Settings
from .nlp import sensitivities
from .result import Result, SolveInfo
from .verify import FEASIBILITY_TOL_K, scenarios_of

__all__ = ["FEASIBILITY_TOL_K", "METHODS", "Result", "SolveInfo", "sensitivities", "solve"]

METHODS = ("ipopt", "bisection", "closed-form", "sca", "sqpmethod")
NLP_METHODS = ("ipopt", "sqpmethod")


def solve(profiles, problem: DayAheadProblem | None = None, *, mode: str = "fixed", method: str = "ipopt",
          settings: Settings | None = None, backoffs: Backoffs | None = None, warm_start: Result | None = None,
          fallback: str | None = None, **options) -> Result:
    """Solve one day.

    Parameters
    ----------
    profiles : DayProfiles or list of DayProfiles
        The day's forecast; a list = forecast scenarios sharing one ``T0`` (robust mode).
    problem : DayAheadProblem, optional
        A built problem (NLP methods); default the cached one for the day's N, Δt and submodels.
    mode : {"fixed", "shaping", "robust"}
    method : one of :data:`METHODS`
    settings : Settings, optional
        Swept quantities (default :class:`Settings`).
    backoffs : Backoffs, optional
        Robust mode's margins; default the submodels' (``models.backoffs``), none if they have none.
    warm_start : Result, optional
        NLP methods: a previous Result of the same problem.
    fallback : {"bisection", None}
        What answers the day when an NLP method fails.
    **options
        ``ipopt``: ``x0`` ("closed-form" default, "midpoint" or [°C]), ``solver_options``;
        ``bisection``: ``tol`` [K], ``max_iter``; ``sca``: see :func:`tescharge.solvers.sca.solve_sca`.
    """
    if mode not in MODES:
        raise InputError(f"solve: mode must be one of {MODES}, got {mode!r}")
    spec = mode_spec(mode)
    if fallback not in (None, "bisection"):
        raise InputError(f"solve: fallback must be None or 'bisection', got {fallback!r}")
    if method not in METHODS:
        raise InputError(f"solve: method must be one of {METHODS}, got {method!r}")
    scen = scenarios_of(profiles)
    if not scen or not all(isinstance(p, DayProfiles) for p in scen):
        raise InputTypeError("solve: profiles must be a DayProfiles or a list of them")
    if len(scen) > 1 and not spec.takes_scenarios:
        raise InputError(f"solve: {len(scen)} forecast scenarios need mode='robust'")
    if not spec.takes_scenarios and len(scen) == 1:
        profiles = scen[0]
    settings = settings or Settings()
    if not spec.takes_backoffs:
        backoffs = None
    elif backoffs is None:
        backoffs = scen[0].models.backoffs or Backoffs()
    common = dict(mode=mode, settings=settings, backoffs=backoffs)
    if method == "closed-form":
        return _numeric().solve_closed_form(profiles, **common, **options)
    if method == "bisection":
        return _numeric().solve_bisection(profiles, **common, **options)
    if method == "sca":
        from .sca import solve_sca

        return solve_sca(profiles, **common, **options)
    from .nlp import solve_nlp

    res = solve_nlp(profiles, method=method, problem=problem, warm_start=warm_start, **common, **options)
    if res.status == "failed" and fallback == "bisection":
        alt = _numeric().solve_bisection(profiles, **common)
        alt.message = f"{method} failed ({res.message}); answered by bisection: {alt.message}"
        alt.stats["failed_method"] = {"method": method, "message": res.message, "iterations": res.iterations}
        return alt
    return res


def _numeric():
    from . import numeric

    return numeric

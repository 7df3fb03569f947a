"""The CasADi solvers of a :class:`~tescharge.formulation.problem.DayAheadProblem`: their options and their
construction, once per problem (:func:`nlp_solver`, cached on the problem).

An :class:`NLPSolver` holds the problem's :class:`~tescharge.solvers.form.SolverForm` (what the solver is
given) and the CasADi ``nlpsol`` functions built from it: the cold one and, for Ipopt, one set up for a warm
start. :meth:`NLPSolver.solve` takes and returns full-form points, so its callers never see the solver's form.
"""
from __future__ import annotations

import time

import numpy as np

from ..errors import InputError
from ..formulation.problem import DayAheadProblem
from .form import SolverForm

IPOPT_OPTIONS = {"tol": 1e-10, "constr_viol_tol": 1e-10, "acceptable_iter": 0, "linear_solver": "mumps",
                 "mu_strategy": "adaptive", "adaptive_mu_globalization": "never-monotone-mode",
                 "print_level": 0, "sb": "yes", "max_iter": 300, "min_refinement_steps": 0}
"""Ipopt options (``acceptable_iter=0`` turns acceptable termination off). The adaptive barrier update takes far
fewer iterations than the monotone one here; the objective ``-z0`` is of size 1 against a barrier over hundreds of
check slacks, so it is scaled (:data:`OBJECTIVE_SCALING`) and the adaptive update never falls back to the monotone
mode. ``min_refinement_steps=0``: Ipopt still computes each linear solve's residual and refines while its ratio
exceeds ``residual_ratio_max``, but no longer refines a solve that is accurate already (the same iterates, less
linear algebra). ``fast_step_computation``, which skips the residual check too, is not used. The options' effects,
and those of the MUMPS orderings and scalings, ``mu_oracle`` and the NLP scaling that did not pay, are measured by
``benchmarks/bench_nlp_lessons.py`` and ``experiments/solver_speed.py``."""
OBJECTIVE_SCALING = {"obj_scaling_factor": 10.0}
"""Added for the optimisation (the charge's objective); the shaping mode's feasibility problem, whose objective is
the worst violation [K], is left unscaled (scaled, its phase-1 solves take more iterations)."""
WARM_IPOPT_OPTIONS = {"warm_start_init_point": "yes", "mu_init": 1e-3, "warm_start_bound_push": 1e-4,
                      "warm_start_mult_bound_push": 1e-4, "warm_start_slack_bound_push": 1e-4}
"""Added for a warm start from the previous day's multipliers (fixed, robust): a barrier parameter and pushes small
enough to keep the previous solution's information, large enough not to stall on its active set (far fewer
iterations over a season than ``mu_init`` 1e-6 with pushes 1e-9; ``experiments/solver_speed.py``)."""
WARM_DUTY_IPOPT_OPTIONS = {"warm_start_init_point": "yes", "mu_init": 1e-2, "warm_start_bound_push": 1e-2,
                           "warm_start_mult_bound_push": 1e-2, "warm_start_slack_bound_push": 1e-2}
"""The same for a mode that decides the duty (shaping): another day's duty schedule is far from this day's, so its
point is pushed well inside."""
SQP_OPTIONS = {"qpsol": "qrqp", "qpsol_options": {"print_iter": False, "print_header": False, "print_info": False,
                                                  "error_on_fail": False},
               "print_header": False, "print_iteration": False, "print_status": False,
               "max_iter": 200, "tol_pr": 1e-10, "tol_du": 1e-10, "error_on_fail": False}
"""CasADi sqpmethod's options (QRQP subproblems)."""

FORM_OPTIONS = {"lift_limit": True, "drop_copies": False, "simple_bounds": True, "pair_rows": True}
"""How the problems are handed to the solver (:class:`~tescharge.solvers.form.SolverForm`): the duty's lower bound
and the comfort band as bounds and two-sided rows take their rows with slacks out of Ipopt's KKT system and cut its
linear algebra; substituting the copies of ``T0`` would save their KKT rows but costs as much in the functions (the
dense ``T0`` column colours the Jacobian), so they stay (``experiments/solver_speed.py``)."""

_CACHE_ATTR = "_nlp_solver"


class NLPSolver:
    """The CasADi solver of one problem (Ipopt or sqpmethod), cold and warm, built on first use.

    Attributes
    ----------
    problem : DayAheadProblem
    form : SolverForm
    options : dict
        The plugin options of the cold solve.
    warm_options : dict
        What a warm start adds (Ipopt; empty for sqpmethod).
    version : str
    setup_s : float
        Time to derive the form [s] (the nlpsol functions are timed in ``build_s`` of each).
    """

    def __init__(self, problem: DayAheadProblem, form_options: dict | None = None):
        import casadi as ca

        t = time.perf_counter()
        self.problem = problem
        self.form = SolverForm(problem, **{**FORM_OPTIONS, **(form_options or {})})
        self.name = problem.solver_name
        if self.name == "ipopt":
            self.options = {**IPOPT_OPTIONS, **({} if problem.feasibility else OBJECTIVE_SCALING),
                            **problem.solver_options}
            self.warm_options = dict(WARM_DUTY_IPOPT_OPTIONS if problem.spec.decides_duty else WARM_IPOPT_OPTIONS)
        elif self.name == "sqpmethod":
            self.options = {**SQP_OPTIONS, **problem.solver_options}
            self.warm_options = {}
        else:  # pragma: no cover - guarded by DayAheadProblem
            raise InputError(f"NLPSolver: unknown solver {self.name!r}")
        self.version = f"{self.name} via CasADi {ca.__version__}"
        self._functions: dict = {}
        self._compiled = None
        self.use_jit: bool | None = None
        """Compile the functions (True), never (False) or as :attr:`compiles` decides (None)."""
        self.build_s: dict = {}
        self.setup_s = time.perf_counter() - t

    @property
    def compiles(self) -> bool:
        """Whether this solver's functions are compiled (:mod:`tescharge.solvers.jit`): Ipopt on an MX form (the
        shaping mode's, with the coil limit's B-spline node or cell form), unless ``TESCHARGE_JIT=off``; an SX form's
        functions are cheap already."""
        from ..toolchain import jit_mode

        if self.use_jit is not None:
            return bool(self.use_jit) and self.name == "ipopt"
        return self.name == "ipopt" and not self.form.expand and jit_mode() != "off"

    def compiled(self, wait: bool = False) -> dict | None:
        """The compiled functions (Ipopt's ``grad_f``, ``jac_g``, ``hess_lag`` options; the compiled objective and
        constraints are the solver's NLP itself, :meth:`tescharge.solvers.jit.CompiledFunctions.nlp`) once they are
        ready, else None; the first call starts their compile (from the cache folder when it has them). ``wait``: wait for a
        compile under way."""
        if not self.compiles:
            return None
        if self._compiled is None:
            from ..toolchain import jit_mode
            from .jit import CompiledFunctions

            self._compiled = CompiledFunctions(self._plain("cold"), self.form.nlp, wait=wait or jit_mode() == "wait")
        if wait and self._compiled.state == "compiling":
            return self._compiled.wait()
        return self._compiled.poll()

    def _plain(self, key: str):
        import casadi as ca

        if key in self._functions:
            return self._functions[key]
        t = time.perf_counter()
        warm = key.startswith("warm")
        nlp = self.form.nlp
        name = f"{self.problem.mode}_mode" + ("_sqp" if self.name == "sqpmethod" else "") + ("_warm" if warm else "")
        if self.name == "ipopt":
            opts = {**self.options, **(self.warm_options if warm else {})}
            extra = {}
            if key.endswith("_jit"):
                extra = dict(self._compiled.functions)
                nlp = self._compiled.nlp(nlp)
            fn = ca.nlpsol(name, "ipopt", nlp, {"ipopt": opts, "print_time": False, "expand": self.form.expand,
                                                **extra})
        else:
            fn = ca.nlpsol(name, "sqpmethod", nlp, {**self.options, "print_time": False, "expand": self.form.expand})
        self._functions[key] = fn
        self.build_s[key] = time.perf_counter() - t
        return fn

    def function(self, warm: bool = False):
        """The CasADi ``nlpsol`` Function (cached): cold, or Ipopt set up for a warm start; with the compiled
        functions once they are ready."""
        key = "warm" if bool(warm) and self.name == "ipopt" else "cold"
        if self.compiled() is not None:
            key += "_jit"
        return self._plain(key)

    def run_options(self, warm: bool) -> dict:
        """The options a solve ran with."""
        return {**self.options, **(self.warm_options if warm and self.name == "ipopt" else {})}

    def solve(self, p, x0, *, t0_fixed: float | None = None, warm: dict | None = None):
        """One solver call from the full-form point ``x0`` at the problem's parameters ``p``.

        Parameters
        ----------
        t0_fixed : float, optional
            Fix the scaled charge ``x[0]`` (the feasibility problem's trial).
        warm : dict, optional
            A previous solution of this problem (``Result.solution``): its solver-form primal and dual values
            start a warm-started Ipopt.

        Returns
        -------
        (solution, stats, seconds)
            ``solution``: ``x, lam_x, lam_g`` of the full form (numpy), and ``solver`` (the solver form's
            ``x, lam_x, lam_g``, what a warm start reads); ``stats`` the CasADi solver's.
        """
        use_warm = warm is not None and self.name == "ipopt"
        fn = self.function(warm=use_warm)
        lbx, ubx, lbg, ubg = self.form.bounds(p)
        if t0_fixed is not None:
            lbx[0] = ubx[0] = float(t0_fixed)
        args = dict(p=self.form.parameters(p), lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        if warm is not None:  # sqpmethod takes the primal-dual point with its cold options
            ws = warm["solver"]
            args.update(x0=ws["x"], lam_x0=ws["lam_x"], lam_g0=ws["lam_g"])
        else:
            args["x0"] = self.form.to_solver(x0)
        t = time.perf_counter()
        with interrupt_guard():
            sol = fn(**args)
        dt = time.perf_counter() - t
        st = fn.stats()
        st["jit"] = any(fn is self._functions.get(k) for k in ("cold_jit", "warm_jit"))
        xs, lxs, lgs = (np.asarray(sol[k], float).ravel() for k in ("x", "lam_x", "lam_g"))
        xf, lxf, lgf = self.form.to_full(xs, lxs, lgs, np.asarray(p, float))
        return {"x": xf, "lam_x": lxf, "lam_g": lgf, "solver": {"x": xs, "lam_x": lxs, "lam_g": lgs}}, st, dt

    def accepts_warm(self, solution: dict | None) -> bool:
        """Whether ``solution`` (a ``Result.solution``) can warm-start this solver: one of the same form."""
        if not solution or "solver" not in solution:
            return False
        ws = solution["solver"]
        return np.size(ws.get("x")) == self.form.nx and np.size(ws.get("lam_g")) == self.form.ng


class interrupt_guard:
    """Turn an interrupt during a CasADi solve into the KeyboardInterrupt it is.

    CasADi checks for Ctrl-C inside the solve (through Python's signal handlers), stops the solver and reports
    ``NonIpopt_Exception_Thrown``; the interrupt itself never reaches Python, so the failed solve would be
    answered by the fallback and stored as the day's plan. While the solve runs, a SIGINT handler records the
    interrupt; after it, the interrupt is raised. Only in the main thread (where handlers can be set)."""

    def __enter__(self):
        import signal
        import threading

        self.flag = False
        self.old = None
        if threading.current_thread() is threading.main_thread() and \
                signal.getsignal(signal.SIGINT) is signal.default_int_handler:
            def handler(signum, frame):
                self.flag = True
                raise KeyboardInterrupt

            self.old = signal.signal(signal.SIGINT, handler)
        return self

    def __exit__(self, exc_type, exc, tb):
        import signal

        if self.old is not None:
            signal.signal(signal.SIGINT, self.old)
        if self.flag and exc_type is None:
            raise KeyboardInterrupt("interrupted during a solve")
        return False


def nlp_solver(problem: DayAheadProblem) -> NLPSolver:
    """The problem's :class:`NLPSolver`, built on first use and kept on the problem."""
    s = problem.__dict__.get(_CACHE_ATTR)
    if s is None:
        s = NLPSolver(problem)
        setattr(problem, _CACHE_ATTR, s)
    return s


def configure_solver(problem: DayAheadProblem, *, form_options: dict | None = None,
                     use_jit: bool | None = None) -> NLPSolver:
    """Give ``problem`` a new :class:`NLPSolver` with these form options (merged into :data:`FORM_OPTIONS`) and
    compile choice (:attr:`NLPSolver.use_jit`), for comparisons (``benchmarks/bench_nlp_lessons.py``)."""
    s = NLPSolver(problem, form_options)
    s.use_jit = use_jit
    setattr(problem, _CACHE_ATTR, s)
    return s

r"""The day-ahead problem as one CasADi NLP, built once per configuration (DESIGN.md §4).

A :class:`DayAheadProblem` is built for a mode, a horizon (N steps of Δt), the
fitted submodels and a number of forecast scenarios; each day — its forecast
profiles, the swept :class:`~tescharge.formulation.settings.Settings` and the
robust :class:`~tescharge.formulation.settings.Backoffs` — is the parameter vector,
so a season or a sweep re-solves without rebuilding.

.. math::

    \max\; T_0 \quad\text{s.t.}\quad
    T(k+1) = T(k) + Q_{tes}(k)\,\Delta t / C,\quad T(0) = T_0,\\
    g(T_0, T(k+1)) + b_{out} \le T_{lim,s}(\tilde Q(k), T_{in}(k), RH_{in}(k)) - b_{lim} - \Delta T_{app}(k),
    \quad k = 0..N-1,\\
    g(T_0, T(N)) + b_{out} \le 17,\qquad 5 \le T_0 \le 13,

with ``g`` the TES model's operating outlet (:meth:`~tescharge.surrogates.tes.TESModel.operating_outlet_c`,
the mixing form by default; the paper's eq. 13 adds the floor check ``T_0 + b_out <= T_lim`` and checks
the end on eq. 14), the coil limit at the coil's entering air and duty
(:mod:`tescharge.surrogates.coil_inputs`) and the plate exchanger's approach
(:mod:`tescharge.surrogates.plate_hx`).

Modes
-----
``fixed``
    The paper's problem: loads and air states are the base forecast moved by the settings;
    only the charge is free. Condensed: the tank recursion is written out,
    ``T(k) = T0 + sum_{j<k} Q_tes(j) Δt / C``, so ``T0`` is the only variable (``condensed=False`` keeps
    the states as variables and the recursion as equalities, for comparison:
    ``benchmarks/bench_nlp_lessons.py``, section 6).
``shaping``
    The room may float inside a comfort band and the coil duty is a decision. The decisions are
    **deviations** from the fixed-mode trajectory: a piecewise-constant extra sensible duty
    ``ΔQ(k)`` and the zone state deviation ``Δx(k)`` it causes through the RC model's exact
    open-loop ZOH matrices, ``Δx(k+1) = A Δx(k) + B_q ΔQ(k)``, ``Δx(0) = 0``; the step-mean room
    temperature is ``T_fixed(k) + C_mean Δx(k) + D_q,mean ΔQ(k)``. The model is linear, so
    ``ΔQ = 0`` reproduces the fixed trajectory exactly, and the band
    ``[min(T_set - δ⁻, T_fixed), max(T_set + δ⁺, T_fixed)]`` never asks for more than the fixed
    schedule delivers (the RC model's start-up transient lies above the band): the fixed answer is
    always feasible, so shaping's ``T0*`` is never below it. RH follows the decided room temperature
    at the forecast humidity ratio. The duty stays ``>= 0`` (or at least the fixed duty where that is
    negative: an RC forecast may ask for heat at the start) and within the coil limit's fitted duty
    range (or the fixed duty where that exceeds it).
``robust``
    The fixed mode with the back-offs (tank discharge x ``load_factor``, ``T_lim - limit_k``,
    outlet ``+ outlet_k``) and ``n_scenarios`` forecasts sharing one ``T0``, each with its own tank
    trajectory.

Scaling: temperatures ``z = (T - 10 °C) / 5 K``, duties in 100 kW, residuals in K.

Sparsity: the end-of-day load rate is written as ``(T(N) - T0) C / (N Δt)`` (equal to the mean discharge
through the dynamics) instead of a sum over every step's duty, and in shaping mode the checks that read ``T0``
read a chain of copies of it (``c(0) = T0, c(k) = c(k-1)``) instead of ``T0`` itself (the floor checks of the
eq. 13 form, and the coil and end checks of the mixing form, which reads ``T0`` at every step): without a dense row or
column the constraint Jacobian compresses to a few colours (CasADi's colouring of a dense row or column
costs about one direction per step).
"""
from __future__ import annotations

import time
from functools import cached_property

import numpy as np

from ..errors import InputError
from .profiles import PROFILE_FIELDS, Submodels, backoff_values, profile_expressions
from .settings import Backoffs, Settings

MODES = ("fixed", "shaping", "robust")

T0_MIN_C = 5.0
"""Lowest charge setpoint [°C] (DESIGN.md §4)."""
T0_MAX_C = 13.0
"""Highest charge setpoint [°C]."""
T_END_MAX_C = 17.0
"""Discharge limit: the outlet at the end of operation [°C]."""
T_REF_C = 10.0
"""Offset of the scaled temperature decisions [°C]."""
T_SCALE_K = 5.0
"""Scale of the temperature decisions [K]."""
Q_SCALE_KW = 100.0
"""Unit of the duty decisions [kW]."""

DEFAULT_IPOPT = {"tol": 1e-10, "constr_viol_tol": 1e-10, "acceptable_iter": 0, "linear_solver": "mumps",
                 "mu_strategy": "adaptive", "print_level": 0, "sb": "yes", "max_iter": 300}
"""Ipopt options (``acceptable_iter=0`` turns acceptable termination off). The adaptive barrier update
takes far fewer iterations than the monotone one here (``benchmarks/bench_nlp_lessons.py``, section 5)."""
WARM_IPOPT = {"warm_start_init_point": "yes", "mu_init": 1e-6, "warm_start_bound_push": 1e-9,
              "warm_start_mult_bound_push": 1e-9, "warm_start_slack_bound_push": 1e-9}
"""Added for a warm start from the previous day's primal and dual values."""

NLP_SOLVERS = ("ipopt", "sqpmethod")
"""CasADi's NLP solvers that fit this problem. fatrop does not: its structure detection needs every
constraint of stage k to depend on stage k's variables only, and ``T0`` enters every stage's coil check (the
mixing outlet; the floor check of the eq. 13 form) and the end-of-day check."""


def scale_t(t_c):
    return (np.asarray(t_c, float) - T_REF_C) / T_SCALE_K


def unscale_t(z):
    return T_REF_C + T_SCALE_K * np.asarray(z, float)


class DayAheadProblem:
    """The day-ahead NLP of one mode for ``n_steps`` steps of ``step_s``, built once.

    Parameters
    ----------
    mode : {"fixed", "shaping", "robust"}
    n_steps : int
        Operating steps N.
    step_s : float
        Δt [s].
    models : Submodels
    n_scenarios : int
        Forecasts sharing one ``T0`` (robust mode; 1 otherwise).
    feasibility : bool
        Build the shaping mode's **inner feasibility problem** instead: ``T0`` is fixed by its
        bounds and the decision minimises the worst check's violation ``s`` [K]; the trial
        ``T0`` is feasible iff ``s* <= 0``. Bisection in shaping mode solves it per trial.
    solver : {"ipopt", "sqpmethod"}
    solver_options : dict, optional
        Plugin options (Ipopt: merged into :data:`DEFAULT_IPOPT`).
    condensed : bool, optional
        Fixed and robust modes: eliminate the tank states (default) or keep them as variables with the
        recursion as equality constraints (for comparison).

    Attributes
    ----------
    nlp : dict
        ``x, p, f, g`` (CasADi MX), the full form — what the verification, the sensitivities and the
        SCA read.
    solver_nlp : dict
        What the NLP solver is given: in the fixed and robust modes the coil limit (a function of the
        parameters only) is lifted into extra parameters (:meth:`solver_parameters`) and the graph is
        expanded to SX.
    lbx, ubx, lbg, ubg : ndarray
        Bounds; ``lbx[0], ubx[0]`` are the scaled ``T0`` bounds (the feasibility problem fixes them per
        trial).
    blocks, x_blocks : dict
        Slices of ``g`` by constraint kind and of ``x`` by variable kind.
    build_s : float
        Build time [s].
    """

    def __init__(self, mode: str, n_steps: int, step_s: float, models: Submodels, *, n_scenarios: int = 1,
                 feasibility: bool = False, solver: str = "ipopt", solver_options: dict | None = None,
                 condensed: bool | None = None):
        import casadi as ca

        if mode not in MODES:
            raise InputError(f"DayAheadProblem: mode must be one of {MODES}, got {mode!r}")
        if solver not in NLP_SOLVERS:
            raise InputError(f"DayAheadProblem: solver must be one of {NLP_SOLVERS}, got {solver!r}")
        if n_scenarios < 1 or (n_scenarios > 1 and mode != "robust"):
            raise InputError("DayAheadProblem: several scenarios are the robust mode's")
        if feasibility and mode != "shaping":
            raise InputError("DayAheadProblem: the feasibility problem is the shaping mode's (bisection)")
        t_start = time.perf_counter()
        self.mode, self.step_s, self.models = mode, float(step_s), models
        self.n_steps = n = int(n_steps)
        self.n_scenarios = s_n = int(n_scenarios)
        self.feasibility = bool(feasibility)
        self.solver_name = solver
        self.solver_options = dict(solver_options or {})
        tes = models.tes

        # ---- variables
        # fixed, robust: condensed — the tank states are the explicit T0 + rise_k, so T0 is the only variable
        self.condensed = (mode != "shaping") if condensed is None else bool(condensed)
        if self.condensed and mode == "shaping":
            raise InputError("DayAheadProblem: the shaping mode keeps its states (they carry the duty decisions)")
        x_parts = [("t0", 1)] + ([] if self.condensed else [(f"t_tank_{s}", n) for s in range(s_n)])
        if mode == "shaping":
            x_parts += [("dx", 2 * n), ("dq", n)]
            if not feasibility and (tes.start_floor or tes.outlet_form == "mixing"):
                x_parts.append(("t0_copy", n))
        if feasibility:
            x_parts.append(("slack", 1))
        self.x_blocks, start = {}, 0
        for name, size in x_parts:
            self.x_blocks[name] = slice(start, start + size)
            start += size
        x = ca.MX.sym("x", start)
        blocks = []
        n_prof = len(PROFILE_FIELDS) * n
        p = ca.MX.sym("p", n_prof * s_n + len(Settings.NAMES) + 3)
        self.p_blocks = {"profiles": slice(0, n_prof * s_n),
                         "settings": slice(n_prof * s_n, n_prof * s_n + len(Settings.NAMES)),
                         "backoffs": slice(n_prof * s_n + len(Settings.NAMES), p.numel())}
        settings = [p[self.p_blocks["settings"]][i] for i in range(len(Settings.NAMES))]
        back = [p[self.p_blocks["backoffs"]][i] for i in range(3)]
        z0 = x[0]
        t0 = T_REF_C + T_SCALE_K * z0
        slack = x[self.x_blocks["slack"]] if feasibility else 0.0
        y0, y = ca.SX.sym("t0"), ca.SX.sym("t")
        g_out = ca.Function("outlet", [y0, y], [tes.operating_outlet_c(y0, y)]).map(n)
        # the charge each step's checks read: T0 itself, or in shaping mode a chain of copies of it (sparsity)
        t0_k = ca.repmat(t0, 1, n)
        if "t0_copy" in self.x_blocks:
            z0_k = x[self.x_blocks["t0_copy"]]
            blocks.append(("t0_copy", z0_k - ca.vertcat(z0, z0_k[:-1]), "eq"))
            t0_k = (T_REF_C + T_SCALE_K * z0_k).T

        self._expr = []
        for s in range(s_n):
            prof = p[s * n_prof:(s + 1) * n_prof]
            base = {f: prof[i * n:(i + 1) * n] for i, f in enumerate(PROFILE_FIELDS)}
            dq = dt_room = 0.0
            if mode == "shaping":
                dx = ca.reshape(x[self.x_blocks["dx"]], 2, n)  # columns: Δx(1..N)
                dq = Q_SCALE_KW * x[self.x_blocks["dq"]]
                za, zb, zc, zd = self._zone(models, step_s)
                dx_prev = ca.horzcat(ca.DM.zeros(2, 1), dx[:, :-1])  # Δx(0..N-1)
                dyn_zone = dx - (ca.mtimes(ca.DM(za), dx_prev) + ca.mtimes(ca.DM(zb), dq.T))
                dt_room = (ca.mtimes(ca.DM(zc), dx_prev) + ca.mtimes(ca.DM(zd), dq.T)).T
            e = profile_expressions(models, base, settings, back, dq=dq, dt_room=dt_room)
            self._expr.append(e)
            dz = e["q_tes_kw"] * (self.step_s / (e["capacity_kj_k"] * T_SCALE_K))
            if self.condensed:
                zt = ca.vertcat(z0, z0 + ca.cumsum(dz))
            else:
                zt = ca.vertcat(z0, x[self.x_blocks[f"t_tank_{s}"]])
                blocks.append((f"dynamics_{s}", zt[1:] - zt[:-1] - dz, "eq"))
            t = T_REF_C + T_SCALE_K * zt
            t_lim = e["t_lim_c"]
            blocks.append((f"coil_{s}", g_out(t0_k, t[1:].T).T + e["outlet_k"] - t_lim - slack, "le"))
            if tes.start_floor:
                blocks.append((f"floor_{s}", t0_k.T + e["outlet_k"] - t_lim - slack, "le"))
            lr = (t[n] - t0) * e["capacity_kj_k"] / (n * self.step_s)  # = mean discharge, by the dynamics
            t0_end = t0_k[n - 1] if "t0_copy" in self.x_blocks else t0
            blocks.append((f"end_{s}", tes.end_check_c(t0_end, t[n], lr) + e["outlet_k"] - T_END_MAX_C - slack,
                           "le"))
            if mode == "shaping":
                blocks.append(("zone_dynamics", ca.reshape(dyn_zone, 2 * n, 1), "eq"))
                lo_k, up_k = settings[4], settings[5]
                t_fixed = e["t_room_fixed_c"]
                hi = ca.fmax(base["t_set_c"] + up_k, t_fixed)
                lo = ca.fmin(base["t_set_c"] - lo_k, t_fixed)
                blocks.append(("band_upper", e["t_room_c"] - hi, "le"))
                blocks.append(("band_lower", lo - e["t_room_c"], "le"))
                # the duty stays >= 0, or >= the fixed trajectory's where that is negative (an RC forecast may ask
                # for heat at the start): the fixed answer stays feasible by construction
                blocks.append(("duty_nonneg", (ca.fmin(0.0, e["q_req_fixed_kw"]) - e["q_req_kw"]) / Q_SCALE_KW, "le"))
                q_hi = models.q_envelope_kw[1]
                blocks.append(("duty_envelope", (e["q_coil_eq_kw"] - ca.fmax(q_hi, e["q_coil_eq_fixed_kw"]))
                               / Q_SCALE_KW, "le"))
        self.blocks, start = {}, 0
        for name, expr, _ in blocks:
            self.blocks[name] = slice(start, start + expr.numel())
            start += expr.numel()
        g = ca.vertcat(*[b[1] for b in blocks])
        self.lbg = np.full(start, -np.inf)
        self.ubg = np.zeros(start)
        for name, _, kind in blocks:
            if kind == "eq":
                self.lbg[self.blocks[name]] = 0.0
        nx = x.numel()
        self.lbx = np.full(nx, -np.inf)
        self.ubx = np.full(nx, np.inf)
        self.lbx[0], self.ubx[0] = scale_t(T0_MIN_C), scale_t(T0_MAX_C)
        f = slack if feasibility else -z0
        self.nlp = {"x": x, "p": p, "f": f, "g": g}
        self.g_fn = ca.Function("g", [x, p], [g])
        outs = {k: ca.vertcat(*[ex[k] for ex in self._expr]) for k in ("t_lim_c", "t_room_c", "q_req_kw",
                                                                          "q_tes_kw", "rh_pct", "q_coil_eq_kw",
                                                                          "t_coil_in_c", "rh_coil_in_pct")}
        self.outputs_fn = ca.Function("outputs", [x, p], list(outs.values()), ["x", "p"], list(outs))
        # Fixed and robust modes: the coil limit depends on the parameters only, so the solver's NLP takes it
        # as extra parameters computed once per solve (solver_parameters) instead of evaluating the spline in
        # every g and Jacobian evaluation; g, the outputs and the sensitivities keep the full form.
        self.t_lim_fn = None
        self.solver_nlp = self.nlp
        if mode != "shaping":
            t_lims = [ex["t_lim_c"] for ex in self._expr]
            tl = ca.MX.sym("t_lim", n * s_n)
            g_fast = ca.graph_substitute(g, t_lims, [tl[i * n:(i + 1) * n] for i in range(s_n)])
            if not ca.depends_on(g_fast, tl):
                raise RuntimeError("DayAheadProblem: the coil limit could not be lifted into parameters")
            self.t_lim_fn = ca.Function("t_lim", [p], [ca.vertcat(*t_lims)])
            self.solver_nlp = {"x": x, "p": ca.vertcat(p, tl), "f": f, "g": g_fast}
        # With the spline lifted out, the solver's NLP is plain arithmetic: expanded to SX its derivatives are
        # cheaper (CasADi's native B-spline node has no SX form, so the shaping NLP stays MX).
        self.expand = mode != "shaping"
        self._solvers = {}
        self.solver = self.nlpsol()
        self.build_s = time.perf_counter() - t_start

    # ------------------------------------------------------------------ helpers
    @staticmethod
    def _zone(models, step_s):
        ol = models.zone_load.discrete_matrices(step_s)
        return (np.asarray(ol.A, float), np.asarray(ol.B_q, float), np.asarray(ol.C_mean, float),
                np.asarray(ol.D_q_mean, float))

    def nlpsol(self, warm: bool = False):
        """The CasADi solver (cached): the configured plugin, or Ipopt set up for a warm start."""
        import casadi as ca

        key = ("warm" if warm else "cold")
        if key in self._solvers:
            return self._solvers[key]
        if self.solver_name == "ipopt":
            opts = {**DEFAULT_IPOPT, **self.solver_options, **(WARM_IPOPT if warm else {})}
            if not warm:
                self.options = opts
            sol = ca.nlpsol(f"{self.mode}_mode", "ipopt", self.solver_nlp,
                            {"ipopt": opts, "print_time": False, "expand": self.expand})
        elif self.solver_name == "sqpmethod":
            opts = {"qpsol": "qrqp", "qpsol_options": {"print_iter": False, "print_header": False, "print_info": False, "error_on_fail": False},
                    "print_header": False, "print_iteration": False, "print_status": False,
                    "max_iter": 200, "tol_pr": 1e-10, "tol_du": 1e-10, "error_on_fail": False,
                    **self.solver_options}
            self.options = opts
            sol = ca.nlpsol(f"{self.mode}_mode_sqp", "sqpmethod", self.solver_nlp,
                            {**opts, "print_time": False, "expand": self.expand})
        else:  # pragma: no cover - guarded in __init__
            raise InputError(self.solver_name)
        self._solvers[key] = sol
        return sol

    @cached_property
    def solver_version(self) -> str:
        import casadi as ca

        return f"{self.solver_name} via CasADi {ca.__version__}"

    def parameters(self, profiles, settings: Settings | None = None, backoffs: Backoffs | None = None) -> np.ndarray:
        """The parameter vector of one day (``profiles``: one DayProfiles, or one per scenario)."""
        scen = list(profiles) if isinstance(profiles, (list, tuple)) else [profiles]
        if len(scen) != self.n_scenarios:
            raise InputError(f"DayAheadProblem: built for {self.n_scenarios} scenario(s), got {len(scen)}")
        for pr in scen:
            if pr.n_steps != self.n_steps or abs(pr.step_s - self.step_s) > 1e-9:
                raise InputError(f"DayAheadProblem: built for N={self.n_steps}, Δt={self.step_s} s; the day has "
                                 f"N={pr.n_steps}, Δt={pr.step_s} s")
            if pr.models is not self.models:
                raise InputError("DayAheadProblem: the profiles come from other submodels than the problem's")
        settings = settings or Settings()
        return np.concatenate([pr.vector() for pr in scen] + [settings.vector(), backoff_values(backoffs)])

    def initial_guess(self, profiles, t0_c: float, settings: Settings | None = None,
                      backoffs: Backoffs | None = None, slack_k: float = 0.0) -> np.ndarray:
        """The forward simulation from ``t0_c`` with no deviation (exactly feasible dynamics)."""
        scen = list(profiles) if isinstance(profiles, (list, tuple)) else [profiles]
        x = np.zeros(self.lbx.size)
        x[0] = scale_t(t0_c)
        for s, pr in enumerate(scen):
            d = pr.derived(settings, backoffs if self.mode == "robust" else None)
            if f"t_tank_{s}" in self.x_blocks:
                x[self.x_blocks[f"t_tank_{s}"]] = scale_t(t0_c + np.cumsum(d.q_tes_kw) * self.step_s / d.capacity_kj_k)
        if "t0_copy" in self.x_blocks:
            x[self.x_blocks["t0_copy"]] = x[0]
        if self.feasibility:
            x[self.x_blocks["slack"]] = slack_k
        return x

    def solver_parameters(self, p) -> np.ndarray:
        """The solver's parameter vector for the problem's parameters ``p`` (with the lifted coil limit)."""
        if self.t_lim_fn is None:
            return np.asarray(p, float)
        return np.concatenate([np.asarray(p, float), np.asarray(self.t_lim_fn(p), float).ravel()])

    def jacobian_g_p_fn(self):
        """``(x, p) -> ∂g/∂p`` (sparse CasADi Function, cached): what the parametric sensitivities read."""
        import casadi as ca

        if not hasattr(self, "_jac_g_p"):
            self._jac_g_p = ca.Function("jac_g_p", [self.nlp["x"], self.nlp["p"]],
                                        [ca.jacobian(self.nlp["g"], self.nlp["p"])])
        return self._jac_g_p

    def outputs(self, x, p) -> dict:
        """Numeric ``t_lim_c, t_room_c, q_req_kw, q_tes_kw, rh_pct, q_coil_eq_kw, t_coil_in_c, rh_coil_in_pct`` at
        a point (all scenarios stacked)."""
        out = self.outputs_fn(x=x, p=p)
        return {k: np.asarray(v, float).ravel() for k, v in out.items()}

    def violation(self, x, p) -> float:
        """Worst constraint violation at ``(x, p)`` [K for inequalities, scaled for equalities]."""
        g = np.asarray(self.g_fn(x, p), float).ravel()
        return float(max(np.max(g - self.ubg), np.max(self.lbg - g), 0.0))


_PROBLEMS: dict = {}


def problem_for(mode: str, n_steps: int, step_s: float, models: Submodels, **kwargs) -> DayAheadProblem:
    """A cached :class:`DayAheadProblem` (built on first use; ``problem.built_now`` tells whether this call
    built it)."""
    key = (mode, int(n_steps), float(step_s), id(models),
           tuple(sorted((k, repr(v)) for k, v in kwargs.items())))
    prob = _PROBLEMS.get(key)
    if prob is None or prob.models is not models:
        prob = _PROBLEMS[key] = DayAheadProblem(mode, n_steps, step_s, models, **kwargs)
        prob.built_now = True
    else:
        prob.built_now = False
    return prob

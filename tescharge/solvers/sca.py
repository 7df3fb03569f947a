r"""Successive convex approximation (SCA) of the day-ahead NLP with cvxpy + Clarabel.

Generic over a built :class:`~tescharge.formulation.problem.DayAheadProblem` of any mode: it reads the
full-form NLP ``problem.nlp`` (``x, p, f, g`` with ``lbg/ubg, lbx/ubx``) and nothing mode-specific.

Algorithm (an exact-penalty, trust-region sequential linear/quadratic method, Fletcher's Sℓ∞QP family)
------------------------------------------------------------------------------------------------------
*Structure, once per problem.* CasADi's structural sparsity of ``∂(nonzeros of ∂g/∂x)/∂x`` tells which
nonzeros of the constraint Jacobian are constant in ``x``; a row all of whose nonzeros are constant is
**linear** (the tank and zone dynamics, the band, duty and fixed-mode floor rows). ``f`` must be linear
(``-z0`` or the feasibility slack); its gradient ``c`` is checked constant the same way. No row is taken as
convex (CasADi cannot tell): every nonlinear row is linearised.

*Subproblem at the iterate* ``x̄`` (variables ``d`` = step, ``t >= 0`` = one elastic slack [K])

.. math::

    \min_{d,t}\; c^T d + \rho\,t + \tfrac{\varepsilon}{2}\lVert d\rVert_2^2 \quad\text{s.t.}\quad
    g_E(\bar x) + J_E d = 0 \ \text{(linear equalities, exact)},\\
    g_I(\bar x) + J_I(\bar x) d \le u_I + t,\quad l_I - t \le g_I(\bar x) + J_I(\bar x) d
    \ \text{(every inequality row; exact where the row is linear)},\\
    l_x \le \bar x + d \le u_x,\qquad \lVert d\rVert_\infty \le \Delta,\qquad t \ge 0 .

The elastic ``t`` keeps every subproblem feasible (``d = 0, t = v(x̄)`` is always feasible once the linear
equalities hold, which the NLP's initial guess does exactly). ``ε`` (``prox``, default 1e-8) is a tiny proximal
term that only picks the least-norm step among ties (shaping's duty schedules are not unique); with
``prox=0`` the subproblem is an LP.

*Globalisation.* Merit ``φ(x) = f(x) + μ·v(x)``, ``v`` = worst violation (inequalities [K] and equality
residuals), an exact ℓ∞ penalty. The subproblem's elastic weight ``ρ`` (``rho``, 1e3) is large so ``t`` is used
only when the linearisation cannot be met in the trust region; the merit's ``μ`` starts at ``rho_merit0`` (1)
and is raised (at most to ``ρ``) whenever the step does not predict a decrease of ``f + μ v``
(Nocedal & Wright, eq. 18.36) — a merit weighted with ``ρ = 1e3`` would reject every step whose O(Δ²)
linearisation error raises the violation, and the shaping mode would crawl at a tiny radius. Predicted
decrease ``pred = -c^T d + μ (v(x̄) - t)``, actual ``ared = φ(x̄) - φ(x̄ + d)``; the step is accepted when
``ared >= η pred`` (η = 1e-4). A rejected step that raised the violation gets one **second-order correction**
(the same subproblem with ``g(x̄)`` replaced by ``g(x̄ + d) - J(x̄) d``, against the Maratos effect of the
curved coil check). The radius shrinks to ``¼‖d‖∞`` when ``ared/pred < ¼`` and doubles (to ``Δ_max``) when
it exceeds ¾ on a step at the boundary.

*Convergence.* ``‖d‖∞ < step_tol`` (1e-10, scaled) and ``v(x̄) < viol_tol`` (1e-9) — or, at a feasible
iterate, a subproblem that predicts no decrease (``-c^T d <= 1e-14``: no first-order improving direction,
``x̄`` is a stationary point of the linearisation); at most ``max_iter`` (100) iterations (each one or two
Clarabel calls). It also stops, without an answer, when the linearised checks admit no decrease of a positive
violation (``infeasible_stationary``) or when at ``T0 = 5 °C`` the violation fell by < 1 % over ``stall_iter``
(10) iterations (``stalled_at_lower_bound``) — the caller then certifies infeasibility independently.

*DPP.* The linearisation point enters as parameters only: the bound offsets ``l_x - x̄, u_x - x̄``, the
constraint values ``g(x̄) - u`` / ``l - g(x̄)``, the Jacobian's nonzeros ``vals`` (fixed pattern, scattered
with constant selection matrices: ``J d = S_{rows} (vals ∘ (S_{cols} d))``), the radius, ``ρ`` and ``ε``.
The cvxpy Problem is built once per :class:`DayAheadProblem` (cached on it) and canonicalised on its first
solve only; every later Clarabel call just re-applies the parameters (``stats`` records both times).

The answer is verified and assembled exactly as the NLP path does it: fixed/robust by forward simulation
(:func:`~tescharge.solvers.verify.finish_numeric`), shaping by the NLP's own constraints at the returned point
(:func:`~tescharge.solvers.nlp.shaping_result`); a run that ends at ``T0 = 5 °C`` with a positive elastic
slack is certified infeasible (:func:`~tescharge.solvers.verify.infeasible_numeric`,
:func:`~tescharge.solvers.nlp.certify_shaping_infeasible`); anything else that did not converge is
``failed`` (with the last iterate in ``stats``), never presented as optimal.
"""
from __future__ import annotations

import time
import warnings

import numpy as np

from ..errors import InputError, InputTypeError
from ..formulation.problem import T0_MIN_C, DayAheadProblem, problem_for, scale_t, unscale_t
from ..formulation.settings import Settings
from .result import Result, SolveInfo
from .verify import scenarios_of

DEFAULT_OPTIONS = {
    "max_iter": 100,        # subproblems (Clarabel calls)
    "step_tol": 1e-10,      # ‖d‖∞ at convergence (scaled units)
    "viol_tol": 1e-9,       # worst violation at convergence [K]
    "rho": 1e3,             # weight of the subproblems' elastic slack (per K; objective in scaled units)
    "rho_merit0": 1.0,      # initial exact-penalty weight of the merit (raised as needed, at most rho)
    "prox": 1e-8,           # ε of the proximal term (tie-break); 0 = LP subproblems
    "radius0": 0.2,         # initial trust radius (scaled: 1 K)
    "radius_max": 2.0,      # largest radius (scaled: 10 K)
    "radius_min": 1e-13,    # below this the run stops (failed unless converged)
    "eta": 1e-4,            # acceptance threshold of ared / pred
    "stall_iter": 10,       # stop when at T0 = 5 °C the violation fell < 1 % over this many iterations
    "soc": True,            # second-order correction of a rejected step that raised the violation
    "x0": "closed-form",    # start: as the NLP (fixed_start_c), "midpoint" or a charge [°C]
}
CLARABEL_OPTIONS = {"tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10, "tol_feas": 1e-10, "tol_ktratio": 1e-8,
                    "max_iter": 200}
"""Clarabel settings of every subproblem (tight: the steps must resolve 1e-10)."""

_CACHE_ATTR = "_sca_cache"


class SCAModel:
    """The structure of one :class:`DayAheadProblem` for the SCA and its cvxpy subproblem (built once)."""

    def __init__(self, problem: DayAheadProblem):
        import casadi as ca
        import cvxpy as cp
        import scipy.sparse as sp

        t_start = time.perf_counter()
        self.problem = problem
        x, p, f, g = (problem.nlp[k] for k in ("x", "p", "f", "g"))
        n, m = x.numel(), g.numel()
        self.n, self.m = n, m
        jac = ca.jacobian(g, x)
        spj = jac.sparsity()
        jnz = jac.nz[:]
        rows, cols = (np.asarray(v, int) for v in spj.get_triplet())
        self.nnz = rows.size
        # which Jacobian nonzeros depend on x (structurally): those rows are nonlinear
        dep_sp = ca.jacobian_sparsity(jnz, x)
        dep = np.zeros(self.nnz, bool)
        if dep_sp.nnz():
            dep[np.unique(np.asarray(dep_sp.get_triplet()[0], int))] = True
        nonlinear = np.zeros(m, bool)
        nonlinear[rows[dep]] = True
        self.nonlinear_rows = nonlinear
        grad_f = ca.jacobian(f, x)
        if ca.jacobian_sparsity(grad_f.nz[:], x).nnz() or ca.depends_on(grad_f, p):
            raise NotImplementedError("SCA: the objective must be linear in x with a constant gradient")
        self.c = np.asarray(ca.Function("grad_f", [x, p], [ca.densify(grad_f)])(0, 0), float).ravel()
        self.f_fn = ca.Function("f", [x, p], [f])
        self.lin_fn = ca.Function("sca_lin", [x, p], [g, jnz])
        self.rows, self.cols = rows, cols

        lbg, ubg = np.asarray(problem.lbg, float), np.asarray(problem.ubg, float)
        self.lbg, self.ubg = lbg, ubg
        eq = np.isfinite(lbg) & np.isfinite(ubg) & (lbg == ubg)
        self.eq_lin = np.flatnonzero(eq & ~nonlinear)
        self.eq_nl = np.flatnonzero(eq & nonlinear)      # none in the current problems; elastic both ways
        self.up = np.flatnonzero(~eq & np.isfinite(ubg))
        self.lo = np.flatnonzero(~eq & np.isfinite(lbg))
        self.lbx, self.ubx = np.asarray(problem.lbx, float), np.asarray(problem.ubx, float)
        self.bx_lo = np.flatnonzero(np.isfinite(self.lbx))
        self.bx_hi = np.flatnonzero(np.isfinite(self.ubx))

        # ---- the DPP subproblem
        d = cp.Variable(n, name="d")
        t = cp.Variable(nonneg=True, name="t")
        self.vals = cp.Parameter(self.nnz, name="jac_nz")
        s_cols = sp.csr_matrix((np.ones(self.nnz), (np.arange(self.nnz), cols)), shape=(self.nnz, n))
        jd_nz = cp.multiply(self.vals, s_cols @ d)

        def rows_of(idx):
            # J[idx, :] d as S (vals ∘ S_cols d) restricted to the nonzeros of those rows
            pos = np.flatnonzero(np.isin(rows, idx))
            where = {r: i for i, r in enumerate(idx)}
            s_rows = sp.csr_matrix((np.ones(pos.size), ([where[r] for r in rows[pos]], pos)),
                                   shape=(len(idx), self.nnz))
            return s_rows @ jd_nz

        self.r_eq = cp.Parameter(self.eq_lin.size, name="g_eq")
        self.r_eqn = cp.Parameter(self.eq_nl.size, name="g_eq_nl")
        self.r_up = cp.Parameter(self.up.size, name="g_minus_ub")
        self.r_lo = cp.Parameter(self.lo.size, name="lb_minus_g")
        self.d_lo = cp.Parameter(self.bx_lo.size, name="lbx_minus_x")
        self.d_hi = cp.Parameter(self.bx_hi.size, name="ubx_minus_x")
        self.radius = cp.Parameter(nonneg=True, name="radius")
        self.rho = cp.Parameter(nonneg=True, name="rho")
        self.prox = cp.Parameter(nonneg=True, name="prox")
        cons = []
        if self.eq_lin.size:
            cons.append(rows_of(self.eq_lin) + self.r_eq == 0)
        if self.eq_nl.size:
            e = rows_of(self.eq_nl) + self.r_eqn
            cons += [e <= t, -e <= t]
        if self.up.size:
            cons.append(rows_of(self.up) + self.r_up <= t)
        if self.lo.size:
            cons.append(self.r_lo - rows_of(self.lo) <= t)
        if self.bx_lo.size:
            cons.append(d[self.bx_lo] >= self.d_lo)
        if self.bx_hi.size:
            cons.append(d[self.bx_hi] <= self.d_hi)
        cons += [d <= self.radius, d >= -self.radius]
        obj = self.c @ d + self.rho * t + 0.5 * self.prox * cp.sum_squares(d)
        self.d, self.t = d, t
        self.cvx = cp.Problem(cp.Minimize(obj), cons)
        self.is_dpp = bool(self.cvx.is_dpp())
        if not self.is_dpp:  # pragma: no cover - guarded by the construction
            raise RuntimeError("SCA: the subproblem is not DPP")
        self.setup_s = time.perf_counter() - t_start
        self.compile_times: list[float] = []   # cvxpy compilation time of every Clarabel call
        self.n_calls = 0
        self.n_canonicalisations = 0   # cvxpy canonicalisations (1: the first solve; DPP re-solves add none)
        self.n_inaccurate = 0

    # ------------------------------------------------------------------ numerics
    def linearise(self, x, p):
        g, jnz = self.lin_fn(x, p)
        return np.asarray(g, float).ravel(), np.asarray(jnz, float).ravel()

    def violation(self, g, x) -> float:
        v = [0.0]
        if self.up.size:
            v.append(np.max(g[self.up] - self.ubg[self.up]))
        if self.lo.size:
            v.append(np.max(self.lbg[self.lo] - g[self.lo]))
        eq = np.concatenate([self.eq_lin, self.eq_nl])
        if eq.size:
            v.append(np.max(np.abs(g[eq] - self.lbg[eq])))
        if self.bx_lo.size:
            v.append(np.max(self.lbx[self.bx_lo] - x[self.bx_lo]))
        if self.bx_hi.size:
            v.append(np.max(x[self.bx_hi] - self.ubx[self.bx_hi]))
        return float(max(v))

    def jac_times(self, jnz, d):
        """``J d`` for the Jacobian nonzeros ``jnz`` (numpy)."""
        return np.bincount(self.rows, weights=jnz * d[self.cols], minlength=self.m)

    def subproblem(self, x, g, jnz, radius, rho, prox, solver_opts):
        import cvxpy as cp

        self.vals.value = jnz
        self.r_eq.value = g[self.eq_lin] - self.lbg[self.eq_lin]
        self.r_eqn.value = g[self.eq_nl] - self.lbg[self.eq_nl]
        self.r_up.value = g[self.up] - self.ubg[self.up]
        self.r_lo.value = self.lbg[self.lo] - g[self.lo]
        self.d_lo.value = self.lbx[self.bx_lo] - x[self.bx_lo]
        self.d_hi.value = self.ubx[self.bx_hi] - x[self.bx_hi]
        self.radius.value, self.rho.value, self.prox.value = radius, rho, prox
        t = time.perf_counter()
        cache = getattr(self.cvx, "_cache", None)
        before = getattr(cache, "param_prog", None)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)  # "Solution may be inaccurate": counted below
                self.cvx.solve(solver=cp.CLARABEL, warm_start=True, **solver_opts)
        except cp.error.SolverError as exc:
            self.n_calls += 1
            return None, None, f"SolverError: {exc}", time.perf_counter() - t
        self.n_calls += 1
        if getattr(getattr(self.cvx, "_cache", None), "param_prog", None) is not before:
            self.n_canonicalisations += 1
        self.compile_times.append(float(self.cvx.compilation_time or 0.0))
        status = self.cvx.status
        if status == cp.OPTIMAL_INACCURATE:
            self.n_inaccurate += 1
        if status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) or self.d.value is None:
            return None, None, status, time.perf_counter() - t
        return np.asarray(self.d.value, float).ravel(), float(self.t.value), status, time.perf_counter() - t


def sca_model(problem: DayAheadProblem) -> SCAModel:
    """The cached :class:`SCAModel` of ``problem`` (built on first use; ``model.built_now``)."""
    model = getattr(problem, _CACHE_ATTR, None)
    if model is None:
        model = SCAModel(problem)
        setattr(problem, _CACHE_ATTR, model)
        model.built_now = True
    else:
        model.built_now = False
    return model


def run_sca(model: SCAModel, p, x0, opts: dict) -> dict:
    """The SCA iterations from ``x0``; returns the final iterate and the run's record."""
    x = np.array(x0, float)
    rho, prox = float(opts["rho"]), float(opts["prox"])
    mu = float(opts["rho_merit0"])          # merit penalty (adaptive, <= rho)
    sigma = 0.1
    radius = float(opts["radius0"])
    solver_opts = {**CLARABEL_OPTIONS, **opts.get("clarabel", {})}

    def f_of(z):
        return float(model.f_fn(z, p))

    g, jnz = model.linearise(x, p)
    v = model.violation(g, x)
    fx = f_of(x)
    hist = {k: [] for k in ("radius", "step", "violation", "ratio", "t", "accepted", "t0", "mu")}
    status, why, t_last, it = "max_iter", "iteration limit", np.nan, 0
    t_qp = 0.0
    n_soc = n_soc_ok = 0

    def record(step, t_el, ratio, accepted):
        for key, value in (("radius", radius), ("step", step), ("violation", v), ("t", t_el), ("ratio", ratio),
                           ("accepted", bool(accepted)), ("t0", float(unscale_t(x[0]))), ("mu", mu)):
            hist[key].append(value)

    for it in range(1, int(opts["max_iter"]) + 1):  # noqa: B007 (read after the loop: the run's iteration count)
        d, t_el, st, dt = model.subproblem(x, g, jnz, radius, rho, prox, solver_opts)
        t_qp += dt
        if d is None:
            # a numerically hard subproblem: shrink and retry
            record(np.nan, np.nan, np.nan, False)
            radius *= 0.25
            if radius < opts["radius_min"]:
                status, why = "subproblem_failed", f"Clarabel: {st}"
                break
            continue
        step = float(np.max(np.abs(d)))
        t_last = t_el
        dlin = float(-model.c @ d)             # predicted objective decrease
        dviol = v - t_el                       # predicted violation decrease
        if v < opts["viol_tol"] and (step < opts["step_tol"] or dlin + rho * max(dviol, 0.0) <= 1e-14):
            record(step, t_el, np.nan, False)
            status = "converged"
            why = "step below tolerance" if step < opts["step_tol"] else "no predicted decrease (stationary)"
            break
        if v >= opts["viol_tol"] and dlin + rho * dviol <= 1e-14 * max(1.0, rho * v):
            record(step, t_el, np.nan, False)
            status, why = "infeasible_stationary", "the linearised checks admit no decrease of the violation"
            break
        # merit penalty: large enough that the step predicts a decrease of f + mu v (Nocedal & Wright 18.36)
        if dviol > 1e-12 and dlin + mu * dviol < sigma * mu * dviol:
            mu = min(rho, max(2.0 * mu, -dlin / ((1.0 - sigma) * dviol)))
        pred = dlin + mu * dviol
        phi = fx + mu * v
        x_new = x + d
        g_new, jnz_new = model.linearise(x_new, p)
        v_new = model.violation(g_new, x_new)
        f_new = f_of(x_new)
        ared = phi - (f_new + mu * v_new)
        ratio = ared / pred if pred > 0 else (1.0 if ared >= 0 else -1.0)
        if ratio < opts["eta"] and v_new > v and opts["soc"]:
            # second-order correction (Maratos effect: the step to the linearised active checks overshoots
            # their curvature): same linearisation, constraint values shifted by the step's model error
            g_soc = g_new - model.jac_times(jnz, d)
            d2, t2, _, dt2 = model.subproblem(x, g_soc, jnz, radius, rho, prox, solver_opts)
            t_qp += dt2
            n_soc += 1
            if d2 is not None:
                x2 = x + d2
                g2, jnz2 = model.linearise(x2, p)
                v2 = model.violation(g2, x2)
                f2 = f_of(x2)
                ratio2 = (phi - (f2 + mu * v2)) / pred if pred > 0 else -1.0
                if ratio2 >= opts["eta"]:
                    x_new, g_new, jnz_new, v_new, f_new, ratio = x2, g2, jnz2, v2, f2, ratio2
                    t_last = t2
                    n_soc_ok += 1
        accept = ratio >= opts["eta"]
        record(step, t_el, ratio, accept)
        if accept:
            x, g, jnz, v, fx = x_new, g_new, jnz_new, v_new, f_new
        if ratio < 0.25:
            radius = 0.25 * step
        elif ratio > 0.75 and step >= 0.99 * radius:
            radius = min(2.0 * radius, float(opts["radius_max"]))
        if radius < opts["radius_min"]:
            status, why = "radius_min", "trust radius below its minimum"
            break
        # stalled at the coldest charge with the checks still violated: stop and let the caller certify
        # (forward simulation / the feasibility NLP at 5 °C) — this never turns into an optimal answer
        k = int(opts["stall_iter"])
        vh = hist["violation"]
        if (k and x[0] <= model.lbx[0] + 1e-12 and v > opts["viol_tol"] and len(vh) > k
                and vh[-k - 1] - v < 1e-2 * vh[-k - 1]):
            status, why = "stalled_at_lower_bound", f"violation {v:.3g} at T0 = 5 °C decreased < 1 % in {k} iterations"
            break
    return {"x": x, "violation": v, "elastic_k": t_last, "status": status, "why": why, "iterations": it,
            "history": hist, "subproblem_s": t_qp, "soc_tried": n_soc, "soc_accepted": n_soc_ok, "mu": mu}


def _versions() -> str:
    import clarabel
    import cvxpy as cp

    return f"sca: cvxpy {cp.__version__} + Clarabel {clarabel.__version__}"


def solve_sca(profiles, *, mode: str, settings: Settings, backoffs, problem: DayAheadProblem | None = None,
              **options) -> Result:
    """Solve one day by SCA (see the module docstring).

    Parameters
    ----------
    profiles : DayProfiles or list of DayProfiles (robust scenarios)
    mode : {"fixed", "shaping", "robust"}
    settings : Settings
    backoffs : Backoffs or None (robust mode's)
    problem : DayAheadProblem, optional
        Default the cached one of the day's mode, N, Δt, submodels and scenarios.
    **options
        Of :data:`DEFAULT_OPTIONS` (``max_iter, step_tol, viol_tol, rho, prox, radius0, radius_max,
        radius_min, eta, x0``) and ``clarabel`` (a dict merged into :data:`CLARABEL_OPTIONS`).
    """
    from .nlp import NLP_MODES, failed_result, start_point

    unknown = set(options) - set(DEFAULT_OPTIONS) - {"clarabel"}
    if unknown:
        raise InputTypeError(f"solve_sca: unknown option(s) {sorted(unknown)}")
    opts = {**DEFAULT_OPTIONS, **options}
    scen = scenarios_of(profiles)
    first = scen[0]
    build_s = 0.0
    if problem is None:
        problem = problem_for(mode, first.n_steps, first.step_s, first.models, n_scenarios=len(scen))
        build_s += problem.build_s if problem.built_now else 0.0
    elif problem.mode != mode or problem.feasibility:
        raise InputError(f"solve_sca: the problem is built for mode {problem.mode!r}"
                         f"{' (feasibility)' if problem.feasibility else ''}, not {mode!r}")
    model = sca_model(problem)
    build_s += model.setup_s if model.built_now else 0.0
    bo = backoffs if problem.spec.takes_backoffs else None
    p = problem.parameters(profiles, settings, bo)
    t_start = time.perf_counter()
    x0 = opts["x0"]
    guess, guess_x = start_point(problem, profiles, x0, settings, bo)
    calls0, canon0, inacc0 = model.n_calls, model.n_canonicalisations, model.n_inaccurate
    ncomp0 = len(model.compile_times)
    run = run_sca(model, p, guess_x, opts)
    solve_s = time.perf_counter() - t_start
    x = run["x"]
    t0_c = float(unscale_t(x[0]))
    comp = model.compile_times[ncomp0:]
    stats = {
        "return_status": run["status"], "why": run["why"], "iterations": run["iterations"],
        "clarabel_calls": model.n_calls - calls0, "clarabel_calls_total": model.n_calls,
        "trust_radius_history": list(run["history"]["radius"]),
        "trust_radius_history_len": len(run["history"]["radius"]),
        "step_history": list(run["history"]["step"]), "t0_history": list(run["history"]["t0"]),
        "ratio_history": list(run["history"]["ratio"]), "accepted_history": list(run["history"]["accepted"]),
        "violation_history": list(run["history"]["violation"]), "merit_penalty": run["mu"],
        "final_violation": run["violation"], "elastic_k": run["elastic_k"], "t0_last_iterate_c": t0_c,
        "x0_c": guess, "subproblem_s": run["subproblem_s"], "soc_tried": run["soc_tried"],
        "soc_accepted": run["soc_accepted"],
        "compile_s_first_build": model.compile_times[0] if model.compile_times else np.nan,
        "compile_s_this_solve": comp,
        "compile_s_max_this_solve": max(comp) if comp else np.nan,
        "compile_s_later_median": float(np.median(model.compile_times[1:])) if len(model.compile_times) > 1
        else np.nan,
        "canonicalisations_this_solve": model.n_canonicalisations - canon0,
        "canonicalisations_total": model.n_canonicalisations,
        "clarabel_inaccurate": model.n_inaccurate - inacc0,
        "model_built_now": model.built_now, "model_setup_s": model.setup_s,
        "nonlinear_rows": int(model.nonlinear_rows.sum()), "rows": model.m, "jacobian_nnz": model.nnz,
        "is_dpp": model.is_dpp,
    }
    info = SolveInfo(iterations=run["iterations"], build_s=build_s, solve_s=solve_s, solver="sca",
                     solver_version=_versions(),
                     options={**opts, "clarabel": {**CLARABEL_OPTIONS, **opts.get("clarabel", {})}},
                     stats=stats, solution={"x": x, "p": p})
    # infeasible: the run sits at the coldest charge with a positive elastic slack (the linearised checks
    # cannot all be met there)
    at_floor = x[0] <= scale_t(T0_MIN_C) + 1e-9
    elastic_left = run["violation"] > opts["viol_tol"] and np.isfinite(run["elastic_k"]) and run["elastic_k"] > 0
    msg = f"sca: {run['status']} ({run['why']}) after {run['iterations']} iterations"
    home = NLP_MODES[mode]
    kw = dict(method="sca", settings=settings, backoffs=bo, info=info)
    if run["status"] == "converged":
        return home.accept(problem, profiles, t0_c, x, message=msg, **kw)
    if at_floor and elastic_left:
        res = home.certify(problem, profiles, message=msg + f", elastic slack {run['elastic_k']:.3g} K at 5 °C", **kw)
        if res is not None:
            return res
    return failed_result(mode, "sca", f"{msg}, violation {run['violation']:.3g}", t0_c, info)

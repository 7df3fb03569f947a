r"""The NLP as a solver is given it, derived from a :class:`~tescharge.formulation.problem.DayAheadProblem`.

The problem states one **full form** (``problem.nlp``: every check a row of ``g``, the variables of every
block); what the verification, the sensitivities and the SCA read. An interior-point solver works faster
on an equivalent, smaller system, so the solver is given a :class:`SolverForm` of it:

* **the coil limit lifted** (fixed, robust): where the limit depends on the parameters only, it is computed
  once per solve and passed as extra parameters, and the rest is plain arithmetic, expanded to SX;
* **copies substituted** (shaping, ``drop_copies``): the chain of copies of ``T0`` the full form may carry for
  the Jacobian's colouring is replaced by ``T0`` itself and its equality rows dropped (N variables and N
  rows fewer);
* **rows as bounds** (``simple_bounds``): a linear inequality row on one variable with a constant coefficient
  (the duty's lower bound) becomes a bound on that variable, computed from the parameters per solve;
* **two-sided rows** (``pair_rows``): two linear rows that bound the same linear expression from both sides
  (the comfort band's upper and lower rows) become one row with both bounds, its linear part free of the
  parameters.

Every row that becomes a bound or a two-sided row is an inequality with no slack variable of its own in
Ipopt's KKT system any more. The forms are equivalent: the same feasible set and the same optimum. A
solution maps back to the full form with :meth:`SolverForm.to_full` (its primal point, and multipliers
``lam_g`` and ``lam_x`` that satisfy the full form's KKT conditions: a bound's multiplier goes back to its
row, a two-sided row's to the side that is active, and the copies' rows get theirs from the stationarity of
the copies), so the sensitivities (``lam_g^T ∂g/∂p``) read the same numbers whichever form was solved.
"""
from __future__ import annotations

import numpy as np

from ..formulation.problem import DayAheadProblem


class SolverForm:
    """One problem's NLP as the solver sees it.

    Parameters
    ----------
    problem : DayAheadProblem
    lift_limit : bool
        Lift a parameter-only coil limit into extra parameters and expand the rest to SX (fixed, robust).
    drop_copies : bool
        Substitute the chain of ``T0`` copies (shaping) by ``T0``.
    simple_bounds : bool
        Linear one-variable inequality rows as bounds.
    pair_rows : bool
        Pairs of linear rows bounding one expression from both sides as one two-sided row.

    Attributes
    ----------
    nlp : dict
        ``x, p, f, g`` of the solver's problem.
    expand : bool
        Whether the solver expands the graph to SX.
    keep_x : ndarray of int
        The full form's index of each solver variable.
    """

    def __init__(self, problem: DayAheadProblem, *, lift_limit: bool = True, drop_copies: bool = False,
                 simple_bounds: bool = False, pair_rows: bool = False):
        import casadi as ca

        self.problem = problem
        x, p, f, g = (problem.nlp[k] for k in ("x", "p", "f", "g"))
        nx, ng = x.numel(), g.numel()
        self.nx_full, self.ng_full = nx, ng

        # ---- variables: the copies of T0 become T0 (one selection: x_full = S x)
        copies = problem.x_blocks.get("t0_copy") if drop_copies else None
        copy_rows = problem.blocks.get("t0_copy") if copies is not None else None
        keep = np.ones(nx, bool)
        if copies is not None:
            keep[copies] = False
        self.keep_x = np.flatnonzero(keep)
        self.copies, self.copy_rows = copies, copy_rows
        xs = x
        if copies is not None:
            xs = ca.MX.sym("x", int(keep.sum()))
            pos = np.cumsum(keep) - 1
            cols = np.where(keep, pos, 0)
            sel = ca.DM(ca.Sparsity.triplet(nx, xs.numel(), list(range(nx)), [int(c) for c in cols]), 1.0)
            x_full = ca.mtimes(sel, xs)
            g, f = (ca.graph_substitute(e, [x], [x_full]) for e in (g, f))
        keep_g = np.ones(ng, bool)
        if copy_rows is not None:
            keep_g[copy_rows] = False

        # ---- linear rows: which become bounds, which pair up
        lbg, ubg = np.asarray(problem.lbg, float), np.asarray(problem.ubg, float)
        self.bound_rows = []   # (full row, solver variable, coefficient)
        self.pairs = []        # (full row of the upper side, full row of the lower side)
        self._linear = {}      # full row -> (solver columns, coefficients) of the linear rows
        if simple_bounds or pair_rows:
            self._linear_rows(ca, xs, p, g, keep_g, lbg, ubg, problem, simple_bounds, pair_rows)
        for row, _, _ in self.bound_rows:
            keep_g[row] = False
        for up, lo in self.pairs:
            keep_g[up] = keep_g[lo] = False
        self.keep_g = np.flatnonzero(keep_g)
        self.pair_up = np.array([up for up, _ in self.pairs], int)
        self.pair_lo = np.array([lo for _, lo in self.pairs], int)

        # the solver's rows: the kept ones (one selection), then each pair as one row, its linear part J x only
        if self.keep_g.size == ng:
            gs = g
        else:
            gs = g[[int(i) for i in self.keep_g]] if self.keep_g.size else ca.MX(0, 1)
        if self.pairs:
            r_t, c_t, v_t = [], [], []
            for k, up in enumerate(self.pair_up):
                cols_k, coefs_k = self._linear[int(up)]
                r_t += [k] * len(cols_k)
                c_t += list(cols_k)
                v_t += list(coefs_k)
            jp = ca.DM.triplet(r_t, c_t, ca.DM(v_t), len(self.pairs), xs.numel())
            gs = ca.vertcat(gs, ca.mtimes(jp, xs))
        n_kept = self.keep_g.size
        self.pair_pos = np.arange(n_kept, n_kept + len(self.pairs))

        # ---- bounds that depend on the parameters: g = J x + b(p) on the linear rows, b(p) = g(0, p)
        lbx_c, ubx_c = np.asarray(problem.lbx, float)[self.keep_x], np.asarray(problem.ubx, float)[self.keep_x]
        lbg_c = np.concatenate([lbg[self.keep_g], np.zeros(len(self.pairs))])
        ubg_c = np.concatenate([ubg[self.keep_g], np.zeros(len(self.pairs))])
        self._const_bounds = (lbx_c, ubx_c, lbg_c, ubg_c)
        self.bounds_fn = None
        need = sorted({r for r, _, _ in self.bound_rows} | {r for pr in self.pairs for r in pr})
        if need:
            b_expr = ca.graph_substitute(g[need], [xs], [ca.MX.zeros(xs.numel())])
            b = {r: b_expr[k] for k, r in enumerate(need)}
            lbx_s, ubx_s = ca.MX(lbx_c), ca.MX(ubx_c)
            for row, j, a in self.bound_rows:
                if a > 0:
                    ubx_s[j] = (ubg[row] - b[row]) / a
                else:
                    lbx_s[j] = (ubg[row] - b[row]) / a
            # g_up = J x + b_up <= 0 and g_lo = -J x + b_lo <= 0: b_lo <= J x <= -b_up
            lo_p = [b[int(lo)] - ubg[int(lo)] for lo in self.pair_lo]
            up_p = [ubg[int(up)] - b[int(up)] for up in self.pair_up]
            lbg_s = ca.vertcat(ca.MX(lbg[self.keep_g]), *lo_p)
            ubg_s = ca.vertcat(ca.MX(ubg[self.keep_g]), *up_p)
            fn = ca.Function("solver_bounds", [p], [lbx_s, ubx_s, lbg_s, ubg_s])
            try:
                fn = fn.expand()
            except RuntimeError:  # pragma: no cover - a node without an SX form: keep the MX function
                pass
            self.bounds_fn = fn

        # ---- the coil limit lifted into parameters
        self.t_lim_fn = None
        ps = p
        self.expand = False
        if lift_limit and problem.t_lim_fn is not None:
            n, s_n = problem.n_steps, problem.n_scenarios
            tl = ca.MX.sym("t_lim", n * s_n)
            gl = ca.graph_substitute(gs, problem.coil_limits, [tl[i * n:(i + 1) * n] for i in range(s_n)])
            if not ca.depends_on(gl, tl):
                raise RuntimeError("SolverForm: the coil limit could not be lifted into parameters")
            gs, ps = gl, ca.vertcat(p, tl)
            self.t_lim_fn = problem.t_lim_fn
            # with the spline lifted out, the solver's NLP is plain arithmetic: expanded to SX its derivatives
            # are cheaper (the coil limit's compact forms have no SX form, so the shaping NLP stays MX)
            self.expand = True
        self.nlp = {"x": xs, "p": ps, "f": f, "g": gs}
        self.nx, self.ng = xs.numel(), gs.numel()

        # ---- the copies' multipliers: from the stationarity of the full form's Lagrangian in the copies
        self._copy_adj = None
        if copies is not None:
            lam = ca.MX.sym("lam", ng)
            xf, pf, gf = problem.nlp["x"], problem.nlp["p"], problem.nlp["g"]
            grad = ca.gradient(ca.dot(lam, gf), xf)[copies]
            self._copy_adj = ca.Function("copy_adjoint", [xf, pf, lam], [grad])

    def _linear_rows(self, ca, xs, p, g, keep_g, lbg, ubg, problem, simple_bounds, pair_rows) -> None:
        """Find the inequality rows linear in ``x`` with constant coefficients; the ones that pair with another
        row of the opposite linear part become two-sided rows, then the one-variable ones bounds (on variables
        without bounds of their own, one row per side)."""
        jac = ca.jacobian(g, xs)
        nz_const = ca.Function("jac_nz", [xs, p], [jac.nz[:]])
        dep = ca.jacobian_sparsity(jac.nz[:], ca.vertcat(xs, p))
        varying = np.zeros(jac.nnz(), bool)
        if dep.nnz():
            varying[np.unique(np.asarray(dep.get_triplet()[0], int))] = True
        rows_t, cols_t = (np.asarray(v, int) for v in jac.sparsity().get_triplet())
        vals = np.asarray(nz_const(np.zeros(xs.numel()), np.zeros(p.numel())), float).ravel()
        ineq = ~(np.isfinite(lbg) & (lbg == ubg)) & np.isfinite(ubg) & ~np.isfinite(lbg)
        linear = {}
        for r in np.flatnonzero(keep_g & ineq):
            sel = rows_t == r
            if not sel.any() or varying[sel].any():
                continue
            linear[int(r)] = (tuple(cols_t[sel].tolist()), tuple(vals[sel].tolist()))
        self._linear = dict(linear)
        if pair_rows:
            by_part = {}
            for r, (cols, coefs) in linear.items():
                by_part.setdefault((cols, coefs), []).append(r)
            used = set()
            for r, (cols, coefs) in linear.items():
                if r in used:
                    continue
                partner = [q for q in by_part.get((cols, tuple(-c for c in coefs)), []) if q not in used and q != r]
                if partner:
                    up, lo = min(r, partner[0]), max(r, partner[0])
                    self.pairs.append((up, lo))
                    used.update((up, lo))
            linear = {r: v for r, v in linear.items() if r not in used}
        bounded = np.isfinite(np.asarray(problem.lbx, float)[self.keep_x]) | \
            np.isfinite(np.asarray(problem.ubx, float)[self.keep_x])
        if simple_bounds:
            sides: dict = {}
            for r, (cols, coefs) in linear.items():
                if len(cols) == 1 and not bounded[cols[0]] and coefs[0] != 0.0:
                    sides.setdefault((cols[0], coefs[0] > 0), []).append(r)
            for (j, _), rs in sides.items():
                if len(rs) == 1:
                    self.bound_rows.append((rs[0], j, linear[rs[0]][1][0]))
            taken = {r for r, _, _ in self.bound_rows}
            linear = {r: v for r, v in linear.items() if r not in taken}

    # ------------------------------------------------------------------ numbers
    def parameters(self, p) -> np.ndarray:
        """The solver's parameter vector for the problem's ``p`` (with the lifted coil limit)."""
        p = np.asarray(p, float)
        if self.t_lim_fn is None:
            return p
        return np.concatenate([p, np.asarray(self.t_lim_fn(p), float).ravel()])

    def bounds(self, p) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(lbx, ubx, lbg, ubg)`` of the solver's problem for the problem's ``p``."""
        if self.bounds_fn is None:
            return tuple(a.copy() for a in self._const_bounds)
        return tuple(np.asarray(v, float).ravel() for v in self.bounds_fn(np.asarray(p, float)))

    def to_solver(self, x_full) -> np.ndarray:
        """A full-form point as the solver's variables."""
        return np.asarray(x_full, float)[self.keep_x]

    def to_full(self, x, lam_x, lam_g, p) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(x, lam_x, lam_g)`` of the full form for a solution of the solver's form (``p`` the problem's)."""
        x, lam_x, lam_g = (np.asarray(v, float).ravel() for v in (x, lam_x, lam_g))
        xf = np.zeros(self.nx_full)
        xf[self.keep_x] = x
        lxf = np.zeros(self.nx_full)
        lxf[self.keep_x] = lam_x
        lgf = np.zeros(self.ng_full)
        lgf[self.keep_g] = lam_g[:self.keep_g.size]
        if self.copies is not None:
            xf[self.copies] = x[0]
        for row, j, a in self.bound_rows:
            lj = lam_x[j]
            side = max(lj, 0.0) if a > 0 else min(lj, 0.0)
            lgf[row] = side / a
            lxf[self.keep_x[j]] = lj - side
        if self.pair_pos.size:
            lp = lam_g[self.pair_pos]
            lgf[self.pair_up] = np.maximum(lp, 0.0)
            lgf[self.pair_lo] = np.maximum(-lp, 0.0)
        if self._copy_adj is not None:
            a = np.asarray(self._copy_adj(xf, p, lgf), float).ravel()
            lgf[self.copy_rows] = -np.cumsum(a[::-1])[::-1]
        return xf, lxf, lgf

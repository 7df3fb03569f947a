r"""The coil limit temperature as a smooth surrogate: a C² tensor-product cubic B-spline with a CasADi form.

The day-ahead problem needs the coil's **limit temperature** (the warmest
chilled-water inlet at which the coil, valve fully open, still removes the duty
the zone asks for) at every operating step, with exact derivatives. The paper's
hybrid coil model (§3.4 [1]_, :class:`~tescharge.surrogates.coil.HybridCoilModel`)
gives it through an XGBoost residual, a step function. This module is the
smoothed surrogate of DESIGN.md §3 item 3, what the NLP sees:

* :class:`SmoothCoilLimit` — the hybrid's limit re-fitted over the operating
  envelope as a tensor-product cubic B-spline [2]_, [3]_ in (Q_req, T_RA, RH_RA)
  (:mod:`tescharge.surrogates.bspline`), C² everywhere, with a CasADi form
  (:meth:`~SmoothCoilLimit.casadi_function`) that Ipopt can differentiate exactly;
  the trees are first replaced by a smooth residual (the **smooth hybrid**);
* :func:`smooth_fidelity` — the spline against the smooth hybrid and the tree
  hybrid on held-out points of its envelope [K];
* :data:`SMOOTH_INPUTS` (its inputs, in order) and :data:`BSPLINE_MARGIN` (the
  extension of the native B-spline form beyond the envelope).

The load ``q_req_kw`` is the total coil duty in the hybrid's own metric (eq. 5,
``Q_sens / SHR`` on the paper's path, the coil's sensible duty on the mixed-air
path of :mod:`tescharge.surrogates.coil_inputs`): see "What callers pass as the
load" in :mod:`tescharge.surrogates.coil`. The surrogate's validation against the
emulator's truth is :func:`tescharge.studies.validation.coil.validation_metrics`.

References
----------
.. [1] Oh, Kim & Kim (2026), "Determining optimal thermal energy storage
   charging temperature for cooling using integrated building and coil
   modeling", arXiv:2601.10976, §3.4.
.. [2] Eilers, P. H. C. and Marx, B. D. (1996), "Flexible smoothing with
   B-splines and penalties", Statistical Science 11(2), 89-121.
.. [3] de Boor, C. (1978), A Practical Guide to Splines, Springer.
"""
from __future__ import annotations

from typing import ClassVar

import numpy as np
import pandas as pd

from ..errors import InputError
from .base import Surrogate
from .bspline import (
    DEGREE,
    casadi_cell_spline,
    casadi_tensor_spline,
    extend_spline,
    ndbspline,
    pspline_grid_fit,
    uniform_knots,
)
from .coil import T_W_GRID_RANGE_C, HybridCoilModel
from .data import columnwise_prediction

__all__ = [
    "SMOOTH_INPUTS",
    "BSPLINE_MARGIN",
    "SmoothCoilLimit",
    "smooth_fidelity",
]

SMOOTH_INPUTS = ("q_req_kw", "t_ra_c", "rh_ra_pct")
"""Inputs of :class:`SmoothCoilLimit`, in order."""
BSPLINE_MARGIN = 0.5
"""Extension of the native B-spline form beyond the envelope, as a fraction of each range [-]."""


class SmoothCoilLimit(Surrogate):
    r"""The coil limit temperature as a C² tensor-product cubic B-spline, with a CasADi form.

    Parameters
    ----------
    intervals : (int, int, int), default (32, 10, 10)
        Knot spans along (Q_req, T_RA, RH_RA) over the envelope.
    points_per_interval : int, default 3
        Density of the fitting grid of limit temperatures (nodes per span, plus one).
    smoothing : float, default 1e-6
        Second-difference penalty of the final spline fit (near interpolation).
    residual_intervals : (int, int, int), default (12, 12, 28)
        Knot spans of the smooth residual along (T_RA, RH_RA, T_w,in).
    residual_smoothing : float, default 0.1
        Second-difference penalty of the smooth residual fit.
    q_floor_kw : float, default 2
        Lower end of the load range [kW] when it is below the lowest training load: the
        eq. 5 duty of the fan-on rows never falls below about 20 kW (fan and plenum
        heat), while the zone model's light-load steps do; down there the limit is the
        physics' approach to the air temperature (capacity vanishes as T_w -> T_a).
    envelope : dict or None
        ``{"q_req_kw", "t_ra_c", "rh_ra_pct": (lo, hi)}`` replacing the hybrid's
        envelope (for instance a drier month than the training weeks); None: the
        hybrid's ``input_bounds_`` with ``q_floor_kw``.
    coil_params : dict or None
        Hyper-parameters of the :class:`~tescharge.surrogates.coil.HybridCoilModel` that
        :meth:`fit` calibrates when it is not given one.

    Attributes
    ----------
    input_bounds_ : dict
        The envelope ``{"q_req_kw", "t_ra_c", "rh_ra_pct": (lo, hi)}``: by default the
        hybrid's operating envelope, the load range reaching down to ``q_floor_kw``.
    knots_, coefs_ : list of ndarray, ndarray
        The spline (clamped cubic knot vectors per axis, coefficients (n1, n2, n3)).
    residual_box_ : dict
        Box of the smooth residual ``{"t_ra_c", "rh_ra_pct", "t_chws_c": (lo, hi)}``.
    residual_knots_, residual_coefs_ : list of ndarray, ndarray
        The smooth residual :math:`\tilde r(T_{RA}, \mathrm{RH}, T_{w,in})`.
    fit_scores_ : dict
        RMS and max of the tree residual minus its smooth fit on its grid [-], of the
        spline minus the smooth hybrid's limit on the fitting grid [K].
    coil_summary_ : dict
        ``ua_ref_kw_k`` and the regime settings of the hybrid it was fitted to.
    limit_range_ : tuple of float
        The lowest and highest limit of the smooth hybrid on the fitting grid [°C]: every value
        the surrogate gives is clamped to it, so that inputs beyond the envelope (a Monday
        pull-down, a heat wave) give the envelope's boundary limit, never an extrapolated one tens
        of kelvin away.

    Notes
    -----
    Two steps (DESIGN.md §3 item 3, "smoothed surrogate"):

    1. **Smooth residual.** The XGBoost residual, a step function of
       :math:`(T_{RA}, \mathrm{RH}, T_{w,in}, \varepsilon_{phys})` in which
       :math:`\varepsilon_{phys}` is itself a function of the other three, is
       sampled on a grid of the box :attr:`residual_box_` and replaced by a
       penalised least-squares cubic spline :math:`\tilde r(T_{RA}, \mathrm{RH},
       T_{w,in})` (inputs clamped to the box). The **smooth hybrid** is the
       hybrid with :math:`\tilde r` in place of the trees.
    2. **Limit surface.** The smooth hybrid's :math:`T_{lim}(Q_{req}, T_{RA},
       \mathrm{RH})` is computed on a grid of the envelope and fitted by a
       tensor-product cubic B-spline with a light second-difference penalty
       (:func:`~tescharge.surrogates.bspline.pspline_grid_fit`).

    A B-spline fitted directly to the tree model's limit would inherit its steps
    (a sizeable fraction of a kelvin over a few hundredths of a kelvin of T_RA).
    The defaults were chosen on held-out points (:func:`smooth_fidelity`, which
    reports the spline's error against the smooth and the tree hybrid): a finer
    residual with less smoothing follows the trees more closely but makes the
    smooth hybrid's limit harder to fit. The largest errors sit at humid air and
    light loads, where the limit crosses the dew point and the regime switch
    bends it, hence the finer load axis; the width of the regime switch hardly
    matters. The spline is C² in
    all three inputs (simple interior knots); outside the envelope it continues
    its end polynomial pieces (the NLP may stray there between iterations; the
    values are extrapolation, see :meth:`in_envelope`), and the value is clamped to
    :attr:`limit_range_` (continuous; flat where the clamp acts).
    """

    _params: ClassVar[tuple[str, ...]] = ("intervals", "points_per_interval", "smoothing", "residual_intervals",
                                          "residual_smoothing", "q_floor_kw", "envelope", "coil_params")
    _fitted: ClassVar[tuple[str, ...]] = ("input_bounds_", "knots_", "coefs_", "residual_box_", "residual_knots_",
                                          "residual_coefs_", "fit_scores_", "coil_summary_", "limit_range_")

    def __init__(self, intervals=(32, 10, 10), points_per_interval=3, smoothing=1e-6,
                 residual_intervals=(12, 12, 28), residual_smoothing=0.1, q_floor_kw=2.0, envelope=None,
                 coil_params=None):
        self.intervals = tuple(int(v) for v in intervals)
        self.points_per_interval = int(points_per_interval)
        self.smoothing = smoothing
        self.residual_intervals = tuple(int(v) for v in residual_intervals)
        self.residual_smoothing = residual_smoothing
        self.q_floor_kw = q_floor_kw
        self.envelope = None if envelope is None else {k: tuple(float(x) for x in v) for k, v in envelope.items()}
        self.coil_params = None if coil_params is None else dict(coil_params)

    # ---------------------------------------------------------------- smooth residual
    def _residual_function(self):
        """``residual(t_a, rh, t_w, eps_phys)`` of the smooth residual spline (inputs clamped)."""
        spl = ndbspline(self.residual_knots_, self.residual_coefs_)
        box = [self.residual_box_[k] for k in ("t_ra_c", "rh_ra_pct", "t_chws_c")]

        def residual(t_a, rh, t_w, eps_phys):
            x = np.column_stack([np.clip(v, lo, hi) for v, (lo, hi) in zip((t_a, rh, t_w), box)])
            return spl(x)

        return residual

    def smooth_hybrid_limit_c(self, coil, q_req_kw, t_ra_c, rh_ra_pct, t_range=None):
        """Limit temperature of the smooth hybrid (``coil`` with the smooth residual) [°C].

        Parameters
        ----------
        coil : HybridCoilModel
            The hybrid this surrogate was fitted to.
        q_req_kw, t_ra_c, rh_ra_pct : numeric
            As :meth:`~tescharge.surrogates.coil.HybridCoilModel.limit_temperature_c`.
        t_range : (float, float), optional
            Default: from the residual box's lowest inlet to the top of the inlet grid.

        Returns
        -------
        LimitTemperature
        """
        self._check_fitted()
        return self._smooth_limit(coil, q_req_kw, t_ra_c, rh_ra_pct, t_range)

    def _smooth_limit(self, coil, q_req_kw, t_ra_c, rh_ra_pct, t_range=None):
        if t_range is None:
            t_range = (self.residual_box_["t_chws_c"][0], T_W_GRID_RANGE_C[1])
        return coil.limit_temperature_c(q_req_kw, t_ra_c, rh_ra_pct, t_range=t_range,
                                        _residual=self._residual_function())

    # ---------------------------------------------------------------- fit
    def fit(self, frame: pd.DataFrame | None = None, coil: HybridCoilModel | None = None):
        """Fit the smooth limit to a hybrid coil model.

        Parameters
        ----------
        frame : DataFrame or HybridCoilModel, optional
            BAS training frame; used to calibrate a
            :class:`~tescharge.surrogates.coil.HybridCoilModel` (``coil_params``) when
            ``coil`` is not given. A fitted hybrid given here is taken as ``coil``.
        coil : HybridCoilModel, optional
            A fitted hybrid. Its ``input_bounds_`` give the envelope.

        Returns
        -------
        self
        """
        self._spline = None
        self._ca_function = None
        if isinstance(frame, HybridCoilModel):
            if coil is not None:
                raise InputError("SmoothCoilLimit.fit: two coil models given")
            frame, coil = None, frame
        if coil is None:
            if frame is None:
                raise InputError("SmoothCoilLimit.fit: give a training frame or a fitted HybridCoilModel")
            coil = HybridCoilModel(**(self.coil_params or {})).fit(frame)
        coil._check_fitted()
        if self.envelope is not None:
            env = {k: tuple(float(v) for v in self.envelope[k]) for k in SMOOTH_INPUTS}
        else:
            env = {k: tuple(float(v) for v in coil.input_bounds_[k]) for k in SMOOTH_INPUTS}
            env["q_req_kw"] = (min(env["q_req_kw"][0], float(self.q_floor_kw)), env["q_req_kw"][1])
        if not all(np.isfinite(v).all() and v[1] > v[0] for v in map(np.asarray, env.values())):
            raise InputError(f"SmoothCoilLimit.fit: degenerate envelope {env}")
        if env["q_req_kw"][0] <= 0.0:
            raise InputError("SmoothCoilLimit.fit: the load range must stay above 0 kW (the limit is the air "
                             "temperature itself at zero load, outside any inlet bracket)")
        ppi = max(int(self.points_per_interval), 2)
        # 1. where the limit lies: the tree model's limit on a coarse grid of the envelope
        coarse = [np.linspace(lo, hi, 9) for lo, hi in env.values()]
        cq, ct, crh = np.meshgrid(*coarse, indexing="ij")
        lo_grid = T_W_GRID_RANGE_C[0]
        probe = coil.limit_temperature_c(cq, ct, crh, t_range=(lo_grid, T_W_GRID_RANGE_C[1]))
        if not probe.met.all():
            raise InputError("SmoothCoilLimit.fit: the hybrid cannot meet the largest load of the envelope with "
                             f"any inlet above {lo_grid} °C; narrow the envelope")
        t_w_lo = max(float(np.min(probe.t_lim_c)) - 2.0, lo_grid)
        box = {"t_ra_c": env["t_ra_c"], "rh_ra_pct": env["rh_ra_pct"],
               "t_chws_c": (t_w_lo, float(env["t_ra_c"][1]))}
        # 2. smooth residual on a grid of the box
        rk = [uniform_knots(lo, hi, n) for (lo, hi), n in zip(box.values(), self.residual_intervals)]
        rax = [np.linspace(lo, hi, n * ppi + 1) for (lo, hi), n in zip(box.values(), self.residual_intervals)]
        ta, rh, tw = (a.ravel() for a in np.meshgrid(*rax, indexing="ij"))
        eps_phys, _ = coil._baseline(tw, ta, rh, coil.ua_ref_kw_k_)
        r_tree = coil._tree_residual(ta, rh, tw, eps_phys)
        shape = tuple(a.size for a in rax)
        self.residual_coefs_ = pspline_grid_fit(rax, r_tree.reshape(shape), rk,
                                                 [float(self.residual_smoothing)] * 3)
        self.residual_knots_ = rk
        self.residual_box_ = box
        r_fit = ndbspline(rk, self.residual_coefs_)(np.column_stack([ta, rh, tw]))
        # 3. the smooth hybrid's limit on the fitting grid, then the final spline
        knots = [uniform_knots(lo, hi, n) for (lo, hi), n in zip(env.values(), self.intervals)]
        axes = [np.linspace(lo, hi, n * ppi + 1) for (lo, hi), n in zip(env.values(), self.intervals)]
        gq, gt, grh = np.meshgrid(*axes, indexing="ij")
        lim = self._smooth_limit(coil, gq, gt, grh)
        if not lim.met.all() or lim.above_range.any():
            raise InputError("SmoothCoilLimit.fit: the smooth hybrid's limit leaves the inlet range on the "
                             "envelope grid; narrow the envelope")
        self.input_bounds_ = env
        self.limit_range_ = (float(np.min(lim.t_lim_c)), float(np.max(lim.t_lim_c)))
        self.knots_ = knots
        self.coefs_ = pspline_grid_fit(axes, lim.t_lim_c, knots, [float(self.smoothing)] * 3)
        t_fit = ndbspline(knots, self.coefs_)(np.column_stack([gq.ravel(), gt.ravel(), grh.ravel()])).reshape(gq.shape)
        self.fit_scores_ = {
            "residual_rms": float(np.sqrt(np.mean((r_fit - r_tree) ** 2))),
            "residual_max_abs": float(np.max(np.abs(r_fit - r_tree))),
            "grid_rms_k": float(np.sqrt(np.mean((t_fit - lim.t_lim_c) ** 2))),
            "grid_max_abs_k": float(np.max(np.abs(t_fit - lim.t_lim_c))),
        }
        self.coil_summary_ = {"ua_ref_kw_k": float(coil.ua_ref_kw_k_), "regimes": str(coil.regimes),
                              "switch_width_kj_per_kgk": float(coil.switch_width_kj_per_kgk),
                              "shr": float(coil.shr)}
        return self

    # ---------------------------------------------------------------- evaluate
    def _spl(self):
        spl = getattr(self, "_spline", None)
        if spl is None:
            spl = ndbspline(self.knots_, self.coefs_)
            self._spline = spl
        return spl

    def predict(self, frame: pd.DataFrame) -> pd.DataFrame:
        """The smoothed limit at the rows of ``frame`` (columns :data:`SMOOTH_INPUTS`): a frame on its index with
        ``t_lim_c`` [°C] (:meth:`limit_c`)."""
        self._check_fitted()
        return columnwise_prediction(frame, SMOOTH_INPUTS, "t_lim_c", self.limit_c,
                                     "SmoothCoilLimit.predict (limit_c takes arrays)")

    def limit_c(self, q_req_kw, t_ra_c, rh_ra_pct):
        r"""Smoothed limit temperature [°C] (numpy, broadcast).

        Parameters
        ----------
        q_req_kw : numeric
            Total coil duty [kW] (eq. 5 metric: ``Q_sens / SHR``).
        t_ra_c : numeric
            Return-air temperature [°C].
        rh_ra_pct : numeric
            Return-air relative humidity [%].

        Returns
        -------
        t_lim_c : ndarray
            Same values as :meth:`casadi_function` (to round-off). Outside the envelope
            the spline's tangent plane at the nearest envelope point (its cubic end pieces
            turn back within a load range), and every value clamped to :attr:`limit_range_`.
        """
        self._check_fitted()
        q, t, rh = np.broadcast_arrays(*(np.asarray(v, float) for v in (q_req_kw, t_ra_c, rh_ra_pct)))
        x = np.column_stack([q.ravel(), t.ravel(), rh.ravel()])
        lo, hi = (np.array([self.input_bounds_[k][i] for k in SMOOTH_INPUTS], float) for i in (0, 1))
        c = np.clip(x, lo, hi)
        spl = self._spl()
        out = spl(c)
        for i in range(3):
            nu = tuple(int(j == i) for j in range(3))
            out = out + spl(c, nu=nu) * (x[:, i] - c[:, i])
        return np.clip(out, *self.limit_range_).reshape(q.shape)

    def in_envelope(self, q_req_kw, t_ra_c, rh_ra_pct):
        """True where the inputs lie inside :attr:`input_bounds_` (broadcast)."""
        self._check_fitted()
        q, t, rh = np.broadcast_arrays(*(np.asarray(v, float) for v in (q_req_kw, t_ra_c, rh_ra_pct)))
        ok = np.ones(q.shape, bool)
        for v, k in zip((q, t, rh), SMOOTH_INPUTS):
            lo, hi = self.input_bounds_[k]
            ok &= (v >= lo) & (v <= hi)
        return ok

    @property
    def ua_ref_kw_k(self) -> float:
        """The reference conductance ``UA_ref`` of the hybrid coil this limit was fitted to [kW/K]."""
        self._check_fitted()
        return float(self.coil_summary_["ua_ref_kw_k"])

    def casadi_function(self, form: str = "sx"):
        r"""``casadi.Function("t_lim", [q_req_kw, t_ra_c, rh_ra_pct], [t_lim_c])`` (built once, cached).

        Parameters
        ----------
        form : {"sx", "bspline", "cells"}, default "sx"
            * ``"sx"``: an SX function, the piecewise-cubic expression of the spline
              written with the Cox-de Boor recursion. It can be called with SX, MX or
              numbers, expanded and code-generated, and differentiated to any order
              (exact derivatives, C² across knots). Every coefficient enters the expression, so
              it is the slower form when interpreted (about 20,000 SX instructions
              for the default 35 x 13 x 13 coefficients); JIT compilation with
              ``{"jit": True, "compiler": "shell"}`` makes it fast at a compile cost of
              seconds.
            * ``"bspline"``: CasADi's native B-spline node (``Function.bspline``), which
              evaluates only the 64 active coefficients: much faster interpreted, exact
              derivatives, but MX only (it has no SX evaluation). The spline is
              re-expressed exactly on knots extended by :data:`BSPLINE_MARGIN` of each
              range beyond the envelope (same values as ``"sx"`` there, to round-off). Each first
              and second derivative is a spline node of its own: a Hessian evaluates 13 splines.
            * ``"cells"``: the polynomial of the active cell
              (:func:`~tescharge.surrogates.bspline.casadi_cell_spline`): MX, the cell found by index and its
              64 power coefficients read from a table, the value, gradient and Hessian from one lookup
              and straight-line code. Compiled it is the fastest form; interpreted, the node is faster.

            In every form, outside the envelope the value is the spline's tangent plane at the
            nearest envelope point (C¹ across the boundary; the cubic end pieces would turn back
            within a load range: a pull-down beyond the fitted load would get a warm limit), and
            every value is clamped to :attr:`limit_range_`.

        Returns
        -------
        casadi.Function
            Scalar inputs ``q_req_kw`` [kW], ``t_ra_c`` [°C], ``rh_ra_pct`` [%]; output
            ``t_lim_c`` [°C].
        """
        self._check_fitted()
        if form not in ("sx", "bspline", "cells"):
            raise InputError(f"form must be 'sx', 'bspline' or 'cells', not {form!r}")
        cache = getattr(self, "_ca_function", None)
        if not isinstance(cache, dict):
            cache = {}
            self._ca_function = cache
        if form in cache:
            return cache[form]
        import casadi as ca

        if form == "sx":
            sym = ca.SX.sym
            y = ca.SX.sym("y", 3)
            inner = casadi_tensor_spline([y[0], y[1], y[2]], self.knots_, self.coefs_)
        elif form == "cells":
            sym = ca.MX.sym
            y = ca.MX.sym("y", 3)
            inner = casadi_cell_spline([y[0], y[1], y[2]], self.knots_, self.coefs_)
        else:
            sym = ca.MX.sym
            knots, coefs = extend_spline(self.knots_, self.coefs_, BSPLINE_MARGIN)
            node = ca.Function.bspline("t_lim_bspline", [[float(v) for v in t] for t in knots],
                                       np.asarray(coefs, float).ravel(order="F").tolist(), [DEGREE] * 3, 1, {})
            y = ca.MX.sym("y", 3)
            inner = node(y)
        # inside the envelope the spline; beyond it its tangent plane at the nearest envelope point
        # (C1 across the boundary: the cubic end pieces turn back within a load range), then the value
        # held within the fitted grid's range
        spline = ca.Function("t_lim_spline", [y], [inner])
        value_grad = ca.Function("t_lim_inner", [y], [inner, ca.gradient(inner, y)])
        args = [sym(n) for n in SMOOTH_INPUTS]
        bounds = [self.input_bounds_[k] for k in SMOOTH_INPUTS]
        x = ca.vertcat(*args)
        near = ca.vertcat(*[ca.fmin(ca.fmax(a, float(b[0])), float(b[1])) for a, b in zip(args, bounds)])
        f_c, g_c = value_grad(near)
        inside = 1
        for a, b in zip(args, bounds):
            inside = ca.logic_and(inside, ca.logic_and(a >= float(b[0]), a <= float(b[1])))
        # the same value either way inside (near = x there); the branch keeps the tangent plane's derivatives,
        # which carry the spline's third derivatives times zero, out of the envelope's Hessian (MX: evaluated
        # only when taken)
        expr = ca.if_else(inside, spline(x), f_c + ca.dot(g_c, x - near), True)
        lo, hi = (float(v) for v in self.limit_range_)
        expr = ca.fmin(ca.fmax(expr, lo), hi)
        f = ca.Function("t_lim", args, [expr], list(SMOOTH_INPUTS), ["t_lim_c"])
        cache[form] = f
        return f


def smooth_fidelity(smooth: SmoothCoilLimit, coil: HybridCoilModel, n: int = 2000, seed: int = 12345,
                    margin: float = 0.0) -> dict:
    """Fidelity of the smooth limit against the hybrid on held-out points inside the envelope.

    Parameters
    ----------
    smooth : SmoothCoilLimit
        Fitted to ``coil``.
    coil : HybridCoilModel
        The hybrid.
    n : int, default 2000
        Held-out points, uniform in the envelope (a fixed-seed random design: none of
        them lies on the fitting grid).
    seed : int
        Seed of the design.
    margin : float, default 0
        Fraction of each range left out at both ends.

    Returns
    -------
    dict
        ``vs_smooth_hybrid`` and ``vs_tree_hybrid``: ``{"max_abs_k", "rms_k", "bias_k",
        "p99_abs_k"}`` of the spline minus each limit [K]; ``n``; and flat copies
        ``max_abs_err_k``/``rms_err_k`` (against the smooth hybrid, the reference of
        the 0.1 K target) and ``max_abs_err_vs_trees_k``/``rms_err_vs_trees_k``.
    """
    rng = np.random.default_rng(seed)
    pts = []
    for k in SMOOTH_INPUTS:
        lo, hi = smooth.input_bounds_[k]
        w = hi - lo
        pts.append(rng.uniform(lo + margin * w, hi - margin * w, n))
    q, t, rh = pts
    s = smooth.limit_c(q, t, rh)
    t_range = (smooth.residual_box_["t_chws_c"][0], T_W_GRID_RANGE_C[1])
    ref_s = smooth.smooth_hybrid_limit_c(coil, q, t, rh).t_lim_c
    ref_t = coil.limit_temperature_c(q, t, rh, t_range=t_range).t_lim_c

    def stats(e):
        a = np.abs(e)
        return {"max_abs_k": float(a.max()), "rms_k": float(np.sqrt(np.mean(e ** 2))), "bias_k": float(e.mean()),
                "p99_abs_k": float(np.quantile(a, 0.99))}

    a, b = stats(s - ref_s), stats(s - ref_t)
    return {"vs_smooth_hybrid": a, "vs_tree_hybrid": b, "n": int(n),
            "max_abs_err_k": a["max_abs_k"], "rms_err_k": a["rms_k"],
            "max_abs_err_vs_trees_k": b["max_abs_k"], "rms_err_vs_trees_k": b["rms_k"]}

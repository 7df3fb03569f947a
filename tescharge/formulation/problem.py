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

The problem is assembled from named blocks, each built by one method that reads alone:
:meth:`~DayAheadProblem._tank` (the tank's states), :meth:`~DayAheadProblem._coil_check`,
:meth:`~DayAheadProblem._start_check` (the eq. 13 form's floor), :meth:`~DayAheadProblem._end_of_day`,
and in shaping mode :meth:`~DayAheadProblem._room` (the zone's deviations),
:meth:`~DayAheadProblem._comfort_band` and :meth:`~DayAheadProblem._duty`. The parameters are read by
name (:attr:`DayAheadProblem.theta`, keyed by the :class:`Settings` fields, and the back-offs by
:data:`BACKOFF_NAMES`). What differs between the modes is said once, in its :class:`ModeSpec`
(:data:`MODE_SPECS`).

How the NLP is handed to a solver (which rows become bounds, the coil limit lifted into parameters,
expansion to SX, compiled functions, the solver's options) is the solvers' business
(:mod:`tescharge.solvers.form`, :mod:`tescharge.solvers.build`); this module states the problem.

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
through the dynamics) instead of a sum over every step's duty. In shaping mode the checks that read ``T0``
can read a chain of copies of it (``c(0) = T0, c(k) = c(k-1)``, ``t0_copies=True``, the default) instead of
``T0`` itself (the floor checks of the eq. 13 form, and the coil and end checks of the mixing form, which
reads ``T0`` at every step): CasADi's colouring of a dense column costs about one direction per step. The
solver's form may substitute the copies back (:mod:`tescharge.solvers.form`).
"""
from __future__ import annotations

import time
from collections import OrderedDict
from dataclasses import dataclass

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

BACKOFF_NAMES = ("load_factor", "limit_k", "outlet_k")
"""The robust back-offs in the order of the parameter block (:func:`~tescharge.formulation.profiles.backoff_values`)."""

NLP_SOLVERS = ("ipopt", "sqpmethod")
"""CasADi's NLP solvers that fit this problem. fatrop does not: its structure detection needs every
constraint of stage k to depend on stage k's variables only, and ``T0`` enters every stage's coil check (the
mixing outlet; the floor check of the eq. 13 form) and the end-of-day check."""

OUTPUTS = ("t_lim_c", "t_room_c", "q_req_kw", "q_tes_kw", "rh_pct", "q_coil_eq_kw", "t_coil_in_c", "rh_coil_in_pct")
"""What :meth:`DayAheadProblem.outputs` evaluates at a point (all scenarios stacked)."""


@dataclass(frozen=True)
class ModeSpec:
    """What one mode of the day-ahead problem is: everything that differs between the modes, in one place.

    Attributes
    ----------
    name : str
    decides_duty : bool
        The coil duty and the room temperature are decisions (deviations from the fixed trajectory, inside the
        comfort band); else they are given by the forecast and only the charge is free.
    takes_backoffs : bool
        The robust margins apply (otherwise the back-off parameters are held at "no margin").
    takes_scenarios : bool
        Several forecast scenarios may share one charge.
    condensed : bool
        The tank states are eliminated by default (``T(k) = T0 + rise(k)``, T0 the only variable). A mode that
        decides the duty keeps them: they carry its decisions.
    closed_form : bool
        The answer has the closed form ``T0* = min_k T0_k`` (:func:`~tescharge.formulation.fixed.closed_form_t0`).
    """

    name: str
    decides_duty: bool
    takes_backoffs: bool
    takes_scenarios: bool
    condensed: bool
    closed_form: bool


MODE_SPECS = {
    "fixed": ModeSpec("fixed", decides_duty=False, takes_backoffs=False, takes_scenarios=False, condensed=True,
                      closed_form=True),
    "shaping": ModeSpec("shaping", decides_duty=True, takes_backoffs=False, takes_scenarios=False, condensed=False,
                        closed_form=False),
    "robust": ModeSpec("robust", decides_duty=False, takes_backoffs=True, takes_scenarios=True, condensed=True,
                       closed_form=True),
}
"""The :class:`ModeSpec` of every mode of :data:`MODES`."""


def mode_spec(mode: str) -> ModeSpec:
    """The :class:`ModeSpec` of ``mode`` (an :class:`~tescharge.errors.InputError` for an unknown one)."""
    try:
        return MODE_SPECS[mode]
    except (KeyError, TypeError):
        raise InputError(f"mode must be one of {MODES}, got {mode!r}") from None


def scale_t(t_c):
    return (np.asarray(t_c, float) - T_REF_C) / T_SCALE_K


def unscale_t(z):
    return T_REF_C + T_SCALE_K * np.asarray(z, float)


class _Layout:
    """Named consecutive slices of a vector (the NLP's variables, parameters or constraint rows)."""

    def __init__(self):
        self.slices: dict[str, slice] = {}
        self.size = 0

    def add(self, name: str, size: int) -> slice:
        if name in self.slices:
            raise RuntimeError(f"_Layout: {name!r} twice")
        self.slices[name] = sl = slice(self.size, self.size + int(size))
        self.size += int(size)
        return sl


class _Rows:
    """The constraint blocks in the order they are added: ``(name, expression, kind)``, kind "eq" or "le"
    (``expression <= 0``)."""

    def __init__(self):
        self.blocks: list[tuple[str, object, str]] = []

    def add(self, name: str, expr, kind: str) -> None:
        if kind not in ("eq", "le"):
            raise RuntimeError(f"_Rows: kind {kind!r}")
        self.blocks.append((name, expr, kind))


@dataclass
class _Room:
    """Shaping mode's zone deviations: the extra sensible duty ``dq`` [kW], the step-mean room temperature
    deviation ``dt_room`` [K] and the zone dynamics' residual rows (2 N)."""

    dq: object
    dt_room: object
    dynamics: object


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
        The NLP solver this problem is solved with (built by :mod:`tescharge.solvers.build` on first use).
    solver_options : dict, optional
        Plugin options (Ipopt: merged into :data:`tescharge.solvers.build.IPOPT_OPTIONS`).
    condensed : bool, optional
        Fixed and robust modes: eliminate the tank states (default) or keep them as variables with the
        recursion as equality constraints (for comparison).
    t0_copies : bool, optional
        Shaping mode: the per-step checks read a chain of copies of ``T0`` (default) or ``T0`` itself.
    coil_form : {"sx", "bspline", "cells"}, optional
        The coil limit's form in the NLP (``SmoothCoilLimit.casadi_function``); default: the submodels'
        :attr:`~tescharge.formulation.profiles.Submodels.embedded_coil_fn` for an Ipopt NLP that decides the duty,
        else their :attr:`~tescharge.formulation.profiles.Submodels.coil_fn` (for comparisons).

    Attributes
    ----------
    spec : ModeSpec
    nlp : dict
        ``x, p, f, g`` (CasADi MX), the full form — what the solvers, the verification, the sensitivities and
        the SCA read.
    lbx, ubx, lbg, ubg : ndarray
        Bounds; ``lbx[0], ubx[0]`` are the scaled ``T0`` bounds (the feasibility problem fixes them per
        trial).
    blocks, x_blocks, p_blocks : dict
        Slices of ``g`` by constraint kind, of ``x`` by variable kind and of ``p`` (``profiles``,
        ``settings``, ``backoffs``).
    theta, backoff : dict
        The parameters by name: :attr:`Settings.NAMES` -> symbol, :data:`BACKOFF_NAMES` -> symbol.
    coil_limits : list
        The coil limit's expression [°C] of each scenario (N each): the solver's form may lift them out.
    t_lim_fn : casadi.Function or None
        ``p -> coil limit of every scenario`` where it depends on the parameters only (fixed, robust).
    build_s : float
        Build time [s].
    """

    def __init__(self, mode: str, n_steps: int, step_s: float, models: Submodels, *, n_scenarios: int = 1,
                 feasibility: bool = False, solver: str = "ipopt", solver_options: dict | None = None,
                 condensed: bool | None = None, t0_copies: bool | None = None, coil_form: str | None = None):
        import casadi as ca

        if mode not in MODES:
            raise InputError(f"DayAheadProblem: mode must be one of {MODES}, got {mode!r}")
        spec = MODE_SPECS[mode]
        if solver not in NLP_SOLVERS:
            raise InputError(f"DayAheadProblem: solver must be one of {NLP_SOLVERS}, got {solver!r}")
        if n_scenarios < 1 or (n_scenarios > 1 and not spec.takes_scenarios):
            raise InputError("DayAheadProblem: several scenarios are the robust mode's")
        if feasibility and not spec.decides_duty:
            raise InputError("DayAheadProblem: the feasibility problem is the shaping mode's (bisection)")
        t_start = time.perf_counter()
        self.mode, self.spec, self.step_s, self.models = mode, spec, float(step_s), models
        self.n_steps = int(n_steps)
        self.n_scenarios = int(n_scenarios)
        self.feasibility = bool(feasibility)
        self.solver_name = solver
        self.solver_options = dict(solver_options or {})
        self.condensed = spec.condensed if condensed is None else bool(condensed)
        if self.condensed and spec.decides_duty:
            raise InputError("DayAheadProblem: the shaping mode keeps its states (they carry the duty decisions)")
        reads_t0 = models.tes.start_floor or models.tes.outlet_form == "mixing"
        self.t0_copies = (True if t0_copies is None else bool(t0_copies)) and spec.decides_duty and \
            not feasibility and reads_t0

        self.x_blocks = self._variable_layout()
        x = ca.MX.sym("x", sum(s.stop - s.start for s in self.x_blocks.values()))
        p, profiles = self._parameters()
        self._x = x
        rows = _Rows()
        z0 = x[0]
        self._t0 = T_REF_C + T_SCALE_K * z0
        self._slack = x[self.x_blocks["slack"]] if feasibility else 0.0
        self._t0_k = self._start_charge(x, rows)
        self._outlet = self._outlet_map()
        self._expr = []
        if coil_form is not None:
            coil_fn = models.coil_limit.casadi_function(form=coil_form)
        else:
            coil_fn = models.embedded_coil_fn if spec.decides_duty and solver == "ipopt" else models.coil_fn
        for s, base in enumerate(profiles):
            room = self._room(x) if spec.decides_duty else None
            e = profile_expressions(models, base, [self.theta[k] for k in Settings.NAMES],
                                    [self.backoff[k] for k in BACKOFF_NAMES],
                                    dq=room.dq if room else 0.0, dt_room=room.dt_room if room else 0.0,
                                    coil_fn=coil_fn)
            self._expr.append(e)
            t = self._tank(s, x, e, rows)
            self._coil_check(s, t, e, rows)
            if models.tes.start_floor:
                self._start_check(s, e, rows)
            self._end_of_day(s, t, e, rows)
            if room is not None:
                rows.add("zone_dynamics", room.dynamics, "eq")
                self._comfort_band(base, e, rows)
                self._duty(e, rows)
        self._assemble(x, p, z0, rows)
        self.build_s = time.perf_counter() - t_start

    # ------------------------------------------------------------------ the parts
    def _variable_layout(self) -> dict:
        """``x``: the scaled charge ``t0`` first; the tank states of each scenario unless condensed; in shaping
        mode the zone deviations ``dx`` (2 N, columns Δx(1..N)) and the duty deviations ``dq`` (N, 100 kW), the
        copies of ``T0`` when read per step; the feasibility problem's ``slack`` [K]."""
        n, lay = self.n_steps, _Layout()
        lay.add("t0", 1)
        if not self.condensed:
            for s in range(self.n_scenarios):
                lay.add(f"t_tank_{s}", n)
        if self.spec.decides_duty:
            lay.add("dx", 2 * n)
            lay.add("dq", n)
            if self.t0_copies:
                lay.add("t0_copy", n)
        if self.feasibility:
            lay.add("slack", 1)
        return lay.slices

    def _parameters(self):
        """``p``: every scenario's base profiles (:data:`PROFILE_FIELDS`, N each), the settings, the back-offs;
        sets :attr:`p_blocks`, :attr:`theta` and :attr:`backoff`. Returns ``(p, [profiles of each scenario])``
        with the profiles as ``{field: symbol (N)}``."""
        import casadi as ca

        n = self.n_steps
        lay = _Layout()
        prof_sl = [lay.add(f"profiles_{s}", len(PROFILE_FIELDS) * n) for s in range(self.n_scenarios)]
        set_sl = lay.add("settings", len(Settings.NAMES))
        back_sl = lay.add("backoffs", len(BACKOFF_NAMES))
        p = ca.MX.sym("p", lay.size)
        self.p_blocks = {"profiles": slice(0, prof_sl[-1].stop), "settings": set_sl, "backoffs": back_sl}
        self.theta = {name: p[set_sl.start + i] for i, name in enumerate(Settings.NAMES)}
        self.backoff = {name: p[back_sl.start + i] for i, name in enumerate(BACKOFF_NAMES)}
        profiles = []
        for sl in prof_sl:
            prof = p[sl]
            profiles.append({f: prof[i * n:(i + 1) * n] for i, f in enumerate(PROFILE_FIELDS)})
        self._p = p
        return p, profiles

    def _start_charge(self, x, rows):
        """The charge [°C] each step's checks read (a 1 x N row): ``T0`` itself, or in shaping mode a chain of
        copies of it (``c(0) = T0, c(k) = c(k-1)``, equality rows ``t0_copy``) for the Jacobian's sparsity."""
        import casadi as ca

        if "t0_copy" not in self.x_blocks:
            return ca.repmat(self._t0, 1, self.n_steps)
        z0, z0_k = x[0], x[self.x_blocks["t0_copy"]]
        rows.add("t0_copy", z0_k - ca.vertcat(z0, z0_k[:-1]), "eq")
        return (T_REF_C + T_SCALE_K * z0_k).T

    def _outlet_map(self):
        """The TES model's operating outlet ``g(T0, T)`` [°C] as an SX function mapped over the N steps."""
        import casadi as ca

        y0, y = ca.SX.sym("t0"), ca.SX.sym("t")
        return ca.Function("outlet", [y0, y], [self.models.tes.operating_outlet_c(y0, y)]).map(self.n_steps)

    def _room(self, x) -> _Room:
        """Shaping mode's zone deviations through the RC model's exact open-loop ZOH matrices:
        ``Δx(k+1) = A Δx(k) + B_q ΔQ(k)``, ``Δx(0) = 0``, ``ΔT_room(k) = C_mean Δx(k) + D_q,mean ΔQ(k)``."""
        import casadi as ca

        n = self.n_steps
        za, zb, zc, zd = self._zone(self.models, self.step_s)
        dx = ca.reshape(x[self.x_blocks["dx"]], 2, n)  # columns: Δx(1..N)
        dq = Q_SCALE_KW * x[self.x_blocks["dq"]]
        dx_prev = ca.horzcat(ca.DM.zeros(2, 1), dx[:, :-1])  # Δx(0..N-1)
        dynamics = dx - (ca.mtimes(ca.DM(za), dx_prev) + ca.mtimes(ca.DM(zb), dq.T))
        dt_room = (ca.mtimes(ca.DM(zc), dx_prev) + ca.mtimes(ca.DM(zd), dq.T)).T
        return _Room(dq=dq, dt_room=dt_room, dynamics=ca.reshape(dynamics, 2 * n, 1))

    def _tank(self, s: int, x, e: dict, rows):
        """Scenario ``s``'s tank average [°C] at the start and end of every step (N + 1): the energy balance
        ``T(k+1) = T(k) + Q_tes(k) Δt / C`` written out (condensed) or as equality rows ``dynamics_s`` on the
        state variables ``t_tank_s``."""
        import casadi as ca

        z0 = x[0]
        dz = e["q_tes_kw"] * (self.step_s / (e["capacity_kj_per_k"] * T_SCALE_K))
        if self.condensed:
            zt = ca.vertcat(z0, z0 + ca.cumsum(dz))
        else:
            zt = ca.vertcat(z0, x[self.x_blocks[f"t_tank_{s}"]])
            rows.add(f"dynamics_{s}", zt[1:] - zt[:-1] - dz, "eq")
        return T_REF_C + T_SCALE_K * zt

    def _coil_check(self, s: int, t, e: dict, rows) -> None:
        """``coil_s``: the outlet at each step's end-of-interval state plus the outlet back-off at or below the
        coil limit (less its back-off and the plate exchanger's approach) [K]."""
        g = self._outlet(self._t0_k, t[1:].T).T
        rows.add(f"coil_{s}", g + e["outlet_k"] - e["t_lim_c"] - self._slack, "le")

    def _start_check(self, s: int, e: dict, rows) -> None:
        """``floor_s`` (eq. 13 form only): the charge itself at or below every step's limit [K]."""
        rows.add(f"floor_{s}", self._t0_k.T + e["outlet_k"] - e["t_lim_c"] - self._slack, "le")

    def _end_of_day(self, s: int, t, e: dict, rows) -> None:
        """``end_s``: the end-of-day outlet at or below :data:`T_END_MAX_C` [K]; its load rate is
        ``(T(N) - T0) C / (N Δt)``, the mean discharge through the dynamics."""
        n = self.n_steps
        lr = (t[n] - self._t0) * e["capacity_kj_per_k"] / (n * self.step_s)
        t0_end = self._t0_k[n - 1] if "t0_copy" in self.x_blocks else self._t0
        check = self.models.tes.end_check_c(t0_end, t[n], lr)
        rows.add(f"end_{s}", check + e["outlet_k"] - T_END_MAX_C - self._slack, "le")

    def _comfort_band(self, base: dict, e: dict, rows) -> None:
        """``band_upper``, ``band_lower``: the room inside ``[min(T_set - δ⁻, T_fixed), max(T_set + δ⁺,
        T_fixed)]`` [K] (the band widened where the fixed trajectory lies outside it)."""
        import casadi as ca

        t_fixed = e["t_room_fixed_c"]
        hi = ca.fmax(base["t_set_c"] + self.theta["comfort_upper_k"], t_fixed)
        lo = ca.fmin(base["t_set_c"] - self.theta["comfort_lower_k"], t_fixed)
        rows.add("band_upper", e["t_room_c"] - hi, "le")
        rows.add("band_lower", lo - e["t_room_c"], "le")

    def _duty(self, e: dict, rows) -> None:
        """``duty_nonneg``: the duty ``>= 0``, or ``>=`` the fixed trajectory's where that is negative (an RC
        forecast may ask for heat at the start), so the fixed answer stays feasible by construction;
        ``duty_envelope``: the coil limit's duty input within its fitted range (or the fixed one's where that
        exceeds it). Both in 100 kW."""
        import casadi as ca

        rows.add("duty_nonneg", (ca.fmin(0.0, e["q_req_fixed_kw"]) - e["q_req_kw"]) / Q_SCALE_KW, "le")
        q_hi = self.models.q_envelope_kw[1]
        rows.add("duty_envelope", (e["q_coil_eq_kw"] - ca.fmax(q_hi, e["q_coil_eq_fixed_kw"])) / Q_SCALE_KW, "le")

    def _assemble(self, x, p, z0, rows) -> None:
        """The full form ``nlp``, its bounds, the row slices and the numeric helpers."""
        import casadi as ca

        lay = _Layout()
        for name, expr, _ in rows.blocks:
            lay.add(name, expr.numel())
        self.blocks = lay.slices
        g = ca.vertcat(*[b[1] for b in rows.blocks])
        self.lbg = np.full(lay.size, -np.inf)
        self.ubg = np.zeros(lay.size)
        for name, _, kind in rows.blocks:
            if kind == "eq":
                self.lbg[self.blocks[name]] = 0.0
        nx = x.numel()
        self.lbx = np.full(nx, -np.inf)
        self.ubx = np.full(nx, np.inf)
        self.lbx[0], self.ubx[0] = scale_t(T0_MIN_C), scale_t(T0_MAX_C)
        f = self._slack if self.feasibility else -z0
        self.nlp = {"x": x, "p": p, "f": f, "g": g}
        self.g_fn = ca.Function("g", [x, p], [g])
        outs = {k: ca.vertcat(*[ex[k] for ex in self._expr]) for k in OUTPUTS}
        self.outputs_fn = ca.Function("outputs", [x, p], list(outs.values()), ["x", "p"], list(outs))
        self.coil_limits = [ex["t_lim_c"] for ex in self._expr]
        self.t_lim_fn = None
        if not self.spec.decides_duty:  # the coil limit depends on the parameters only
            self.t_lim_fn = ca.Function("t_lim", [p], [ca.vertcat(*self.coil_limits)])

    # ------------------------------------------------------------------ helpers
    @staticmethod
    def _zone(models, step_s):
        ol = models.zone_load.discrete_matrices(step_s)
        return (np.asarray(ol.A, float), np.asarray(ol.B_q, float), np.asarray(ol.C_mean, float),
                np.asarray(ol.D_q_mean, float))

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
            d = pr.derived(settings, backoffs if self.spec.takes_backoffs else None)
            if f"t_tank_{s}" in self.x_blocks:
                x[self.x_blocks[f"t_tank_{s}"]] = scale_t(t0_c + np.cumsum(d.q_tes_kw) * self.step_s / d.capacity_kj_per_k)
        if "t0_copy" in self.x_blocks:
            x[self.x_blocks["t0_copy"]] = x[0]
        if self.feasibility:
            x[self.x_blocks["slack"]] = slack_k
        return x

    def jacobian_g_p_fn(self):
        """``(x, p) -> ∂g/∂p`` (sparse CasADi Function, cached): what the parametric sensitivities read."""
        import casadi as ca

        if not hasattr(self, "_jac_g_p"):
            self._jac_g_p = ca.Function("jac_g_p", [self.nlp["x"], self.nlp["p"]],
                                        [ca.jacobian(self.nlp["g"], self.nlp["p"])])
        return self._jac_g_p

    def outputs(self, x, p) -> dict:
        """Numeric :data:`OUTPUTS` at a point (all scenarios stacked)."""
        out = self.outputs_fn(x=x, p=p)
        return {k: np.asarray(v, float).ravel() for k, v in out.items()}

    def violation(self, x, p) -> float:
        """Worst constraint violation at ``(x, p)`` [K for inequalities, scaled for equalities]."""
        g = np.asarray(self.g_fn(x, p), float).ravel()
        return float(max(np.max(g - self.ubg), np.max(self.lbg - g), 0.0))

    # ------------------------------------------------------------------ the solver (tescharge.solvers)
    def nlpsol(self, warm: bool = False):
        """The CasADi solver of this problem (cold, or set up for a warm start), as
        :func:`tescharge.solvers.build.nlp_solver` builds and caches it."""
        from ..solvers.build import nlp_solver

        return nlp_solver(self).function(warm=warm)

    @property
    def solver(self):
        """The cold CasADi solver (:meth:`nlpsol`)."""
        return self.nlpsol()


class ProblemCache:
    """The problems built for one set of submodels, the most recently used kept (at most ``maxsize``).

    Owned by the submodels (:func:`problems_of`): it lives and dies with them, and a copy or a pickle of the
    submodels starts with an empty one (a built problem holds CasADi functions, cheap to rebuild where needed)."""

    def __init__(self, maxsize: int = 32):
        self.maxsize = int(maxsize)
        self._items: OrderedDict = OrderedDict()

    def __len__(self) -> int:
        return len(self._items)

    def get(self, key, build):
        """``(problem, built_now)``: the cached problem of ``key``, else ``build()`` stored under it."""
        if key in self._items:
            self._items.move_to_end(key)
            return self._items[key], False
        prob = self._items[key] = build()
        while len(self._items) > self.maxsize:
            self._items.popitem(last=False)
        return prob, True

    def clear(self) -> None:
        self._items.clear()

    def __reduce__(self):
        return (ProblemCache, (self.maxsize,))


_CACHE_ATTR = "_problem_cache"


def problems_of(models: Submodels) -> ProblemCache:
    """The :class:`ProblemCache` the submodels own (created on first use)."""
    cache = models.__dict__.get(_CACHE_ATTR)
    if not isinstance(cache, ProblemCache):
        cache = ProblemCache()
        setattr(models, _CACHE_ATTR, cache)
    return cache


def problem_for(mode: str, n_steps: int, step_s: float, models: Submodels, *, n_scenarios: int = 1,
                feasibility: bool = False, solver: str = "ipopt", solver_options: dict | None = None,
                condensed: bool | None = None, t0_copies: bool | None = None) -> DayAheadProblem:
    """The :class:`DayAheadProblem` of these arguments from the submodels' :class:`ProblemCache` (built on first
    use; ``problem.built_now`` tells whether this call built it)."""
    key = (mode, int(n_steps), float(step_s), int(n_scenarios), bool(feasibility), solver,
           repr(sorted((solver_options or {}).items())), condensed, t0_copies)
    prob, built = problems_of(models).get(key, lambda: DayAheadProblem(
        mode, n_steps, step_s, models, n_scenarios=n_scenarios, feasibility=feasibility, solver=solver,
        solver_options=solver_options, condensed=condensed, t0_copies=t0_copies))
    prob.built_now = built
    return prob

"""The SCA method (cvxpy + Clarabel) against Ipopt in the fixed, robust and shaping modes.

Models: the session's calibrated submodels (``conftest.submodels``: the calibration cache, or
``$TESCHARGE_MODELS_DIR`` when that is set); CasADi's B-spline coil form (the SX form makes every shaping-mode
Jacobian evaluation seconds long). The fixed and robust modes are compared on the season's days of
``tests/test_fixed_mode.py`` (each binding limit, and an infeasible day); the tests that need "a coil-bound day"
use the constructed one (``conftest.synthetic_days["coil"]``).
"""
from __future__ import annotations

import numpy as np
import pytest

from tescharge.formulation import Backoffs, day_profiles, problem_for
from tescharge.planning.datasets import emulated_season
from tescharge.solvers import solve
from tescharge.solvers.sca import sca_model
from tescharge.surrogates.data import bas_view, select_days

# the days of tests/test_fixed_mode.py (chosen there for their loads: mid, two high, the lowest at the 13 °C bound)
# and 08-26, the day of tests/test_plan.py; the SCA must match Ipopt on each whichever limit binds there, so no
# day's charge or binding limit is asserted here
DAYS = ("2025-08-22", "2025-08-13", "2025-08-19", "2025-09-03", "2025-08-26")
INFEASIBLE_DAY = "2025-08-18"
SCA_VS_IPOPT_K = 1e-5         # the target: the SCA and Ipopt solve the same problem, each to far below this
SHAPING_VS_IPOPT_K = 1e-6     # Ipopt's own tolerance
SHAPING_GAIN_MIN_K = 1e-3     # "shaping gains": far above both solvers' tolerances; how much is the models' (it
                              # moves with every calibration: a gain, not a size, is what the test asks)
BACKOFFS = Backoffs(load_factor=1.02, limit_k=0.1, outlet_k=0.05)


@pytest.fixture(scope="module")
def frame():
    return bas_view(emulated_season())


@pytest.fixture(scope="module")
def models(submodels):
    """The session's calibrated submodels (B-spline coil form, the calibrated building scale)."""
    return submodels


@pytest.fixture(scope="module")
def profiles(models, frame):
    return {d: day_profiles(models, select_days(frame, d, d)) for d in DAYS + (INFEASIBLE_DAY,)}


def _pair(profiles, mode, **kw):
    return solve(profiles, mode=mode, method="ipopt", **kw), solve(profiles, mode=mode, method="sca", **kw)


@pytest.fixture(scope="module")
def fixed(profiles):
    return {d: _pair(profiles[d], "fixed") for d in DAYS + (INFEASIBLE_DAY,)}


@pytest.fixture(scope="module")
def robust(profiles):
    """Two forecast scenarios sharing T0 (the day and a low-load day) with explicit back-offs; the SCA from
    the NLP's start and from 8 °C (the NLP's start is the closed form, often already optimal)."""
    out = {}
    for d in DAYS + (INFEASIBLE_DAY,):
        scen = [profiles[d], profiles["2025-09-03" if d != "2025-09-03" else "2025-08-26"]]
        ip, sca = _pair(scen, "robust", backoffs=BACKOFFS)
        out[d] = (ip, sca, solve(scen, mode="robust", method="sca", backoffs=BACKOFFS, x0=8.0))
    return out


@pytest.mark.parametrize("day", DAYS)
def test_fixed_mode_matches_ipopt(fixed, day):
    ip, sca = fixed[day]
    assert ip.status == "optimal"
    assert sca.status == "optimal", sca.message
    assert abs(sca.t0_c - ip.t0_c) <= SCA_VS_IPOPT_K
    assert sca.binding == ip.binding
    assert sca.solver == "sca" and "cvxpy" in sca.solver_version and "Clarabel" in sca.solver_version
    assert 1 <= sca.iterations <= sca.options["max_iter"]
    assert sca.stats["final_violation"] < 1e-9 and sca.stats["return_status"] == "converged"
    assert sca.stats["clarabel_calls"] >= sca.iterations


@pytest.mark.parametrize("day", DAYS)
def test_robust_mode_with_scenarios_matches_ipopt(robust, day):
    ip, *scas = robust[day]
    assert ip.status == "optimal", ip.message
    for sca in scas:
        assert sca.status == "optimal", sca.message
        assert abs(sca.t0_c - ip.t0_c) <= SCA_VS_IPOPT_K
        assert sca.binding == ip.binding
    assert scas[1].iterations > 1  # from 8 °C the SCA iterates


@pytest.fixture(scope="module")
def day(synthetic_days):
    """The constructed coil-bound day, and its fixed-mode answers by Ipopt and the SCA."""
    p = synthetic_days["coil"]
    return p, _pair(p, "fixed")


@pytest.mark.parametrize("x0", [5.0, 8.0, 13.0])
def test_other_starts_converge_to_the_same_charge(day, x0):
    p, (ip, _) = day
    r = solve(p, mode="fixed", method="sca", x0=x0)
    assert r.status == "optimal", r.message
    assert abs(r.t0_c - ip.t0_c) <= SCA_VS_IPOPT_K
    # a few linearisations (second-order correction on the rejected overshoots): far inside the SCA's own limit
    # of 100 subproblems, so a start that makes it crawl fails here rather than at the limit
    assert r.iterations <= 20


def test_infeasible_day_is_reported_infeasible(fixed, robust):
    for ip, sca in (fixed[INFEASIBLE_DAY], robust[INFEASIBLE_DAY][:2], robust[INFEASIBLE_DAY][::2]):
        assert ip.status == "infeasible"
        assert sca.status == "infeasible", sca.message
        assert np.isnan(sca.t0_c) and sca.shortfall_k > 0
        assert sca.binding == ip.binding
        assert sca.shortfall_k == pytest.approx(ip.shortfall_k, abs=1e-9)  # both certified at 5 °C


def test_subproblem_is_dpp_and_compiled_once(profiles, fixed):
    p = profiles[DAYS[0]]  # every day here (the constructed one too) is the same problem: N = 120 at 5 min
    prob = problem_for("fixed", p.n_steps, p.step_s, p.models, n_scenarios=1)  # the one solve() uses
    model = sca_model(prob)
    assert model.cvx.is_dpp() and model.is_dpp
    assert sca_model(prob) is model  # cached on the problem
    first = fixed[DAYS[0]][1]
    assert first.stats["is_dpp"]
    n_canon = model.n_canonicalisations
    assert n_canon == 1  # the first Clarabel call of this problem canonicalised, no later one did
    r = solve(profiles[DAYS[2]], mode="fixed", method="sca", x0=8.0)  # several subproblems
    assert r.stats["clarabel_calls"] > 1
    assert r.stats["canonicalisations_this_solve"] == 0 and model.n_canonicalisations == n_canon
    assert r.stats["model_built_now"] is False and r.build_s == 0.0
    # re-applying parameters is much cheaper than the first canonicalisation
    assert r.stats["compile_s_max_this_solve"] < r.stats["compile_s_first_build"]


def test_shaping_on_a_coil_bound_day(day):
    p, (ip_fixed, sca_fixed) = day
    assert ip_fixed.status == sca_fixed.status == "optimal" and sca_fixed.binding == "coil"
    ip = solve(p, mode="shaping", method="ipopt")
    sca = solve(p, mode="shaping", method="sca")
    assert ip.status == sca.status == "optimal", sca.message
    assert abs(sca.t0_c - ip.t0_c) <= SHAPING_VS_IPOPT_K
    assert sca.t0_c > sca_fixed.t0_c + SHAPING_GAIN_MIN_K  # shaping gains on a coil-bound day
    assert sca.iterations <= 20  # as above: far inside the SCA's limit of 100
    tr = sca.trajectory
    assert np.all(tr["t_out_c"] <= tr["t_lim_c"] + 1e-7)
    assert np.all(tr["t_room_c"] <= tr["t_room_hi_c"] + 1e-7)


def test_shaping_infeasible_day(profiles):
    r = solve(profiles[INFEASIBLE_DAY], mode="shaping", method="sca")
    assert r.status == "infeasible", r.message
    assert r.shortfall_k > 0 and np.isnan(r.t0_c)


def test_unknown_option_is_refused(day):
    with pytest.raises(TypeError):
        solve(day[0], mode="fixed", method="sca", tolerance=1e-3)

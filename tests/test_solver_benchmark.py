"""The solver benchmark: Dolan-Moré profiles on a hand-made table, and the quick benchmark run as a user runs
it (``python experiments/solver_benchmark.py --quick``), its files and its summary checked. No timing is
asserted: the figures depend on the machine and its load."""
from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from tescharge.studies.solver_benchmark import BENCH_DAYS_QUICK, MODE_METHODS, performance_profile

INF = math.inf

# Ratios r = t / best per problem (rows): p1 A 1, B 2, C 1 (A and C tie); p2 A 2, B 1, C 4; p3 A fails,
# B 1, C 2; p4 A 1, B fails (NaN), C 2.
HAND = pd.DataFrame({"A": [1.0, 2.0, INF, 4.0], "B": [2.0, 1.0, 3.0, np.nan], "C": [1.0, 4.0, 6.0, 8.0]},
                    index=["p1", "p2", "p3", "p4"])
HAND_RHO = {  # tau: (A, B, C)
    1.0: (0.50, 0.50, 0.25), 1.5: (0.50, 0.50, 0.25), 2.0: (0.75, 0.75, 0.75), 4.0: (0.75, 0.75, 1.0),
    100.0: (0.75, 0.75, 1.0)}


def test_performance_profile_matches_the_hand_computed_answer():
    prof = performance_profile(HAND, list(HAND_RHO))
    assert list(prof.columns) == ["A", "B", "C"] and prof.index.name == "tau"
    expected = pd.DataFrame(HAND_RHO, index=["A", "B", "C"]).T
    np.testing.assert_allclose(prof.to_numpy(), expected.to_numpy(), atol=1e-15)


def test_performance_profile_counts_failures_and_all_failed_problems_as_inf():
    # a fifth problem nobody solves stays in the denominator: every share scales by 4/5
    t = pd.concat([HAND, pd.DataFrame({"A": [INF], "B": [np.nan], "C": [-1.0]}, index=["p5"])])
    prof = performance_profile(t, list(HAND_RHO))
    expected = pd.DataFrame(HAND_RHO, index=["A", "B", "C"]).T.to_numpy() * 4 / 5
    np.testing.assert_allclose(prof.to_numpy(), expected, atol=1e-15)


def test_performance_profile_wins_monotone_and_solved_share():
    rng = np.random.default_rng(0)
    t = pd.DataFrame(rng.lognormal(size=(40, 4)), columns=list("wxyz"))
    t[t > 4.0] = np.nan  # failures
    t.iloc[3] = np.nan   # a problem nobody solves
    prof = performance_profile(t)  # default taus: 1 .. past the largest finite ratio
    assert prof.index[0] == 1.0
    assert (np.diff(prof.to_numpy(), axis=0) >= 0).all()          # non-decreasing in tau
    assert ((prof >= 0) & (prof <= 1)).all().all()
    finite = np.isfinite(t.to_numpy())
    best = np.where(finite, t.to_numpy(), INF).min(axis=1)
    wins = ((t.to_numpy() == best[:, None]) & finite).sum(axis=0) / len(t)
    np.testing.assert_allclose(prof.iloc[0].to_numpy(), wins)         # rho(1) = share of wins
    np.testing.assert_allclose(prof.iloc[-1].to_numpy(), finite.mean(axis=0))  # reaches the solved share


def test_performance_profile_zero_best_time():
    prof = performance_profile(pd.DataFrame({"a": [0.0, 1.0], "b": [1.0, 1.0]}), [1.0, 1e6])
    assert prof.loc[1.0, "a"] == 1.0 and prof.loc[1.0, "b"] == 0.5
    assert prof.loc[1e6, "b"] == 0.5  # ratio 1/0 is inf on the first problem


# ---------------------------------------------------------------------------------------------
# the quick benchmark, run as a user runs it
# ---------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def bench(quick_experiment):
    """``python experiments/solver_benchmark.py --quick``: the session's run (conftest.quick_experiment)."""
    run = quick_experiment("solver_benchmark")
    assert run.rc == 0
    return run.out, json.loads((run.out / "summary.json").read_text())


def test_quick_benchmark_writes_its_files(bench):
    out, s = bench
    for name in ("summary.json", "summary.md", "runs.csv", "runs.parquet", "accuracy.csv", "failures.csv",
                 "methods.csv", "warm_cold.csv", "scaling.csv", "perf_profile_fixed.csv",
                 "figures/perf_profile_fixed.png", "figures/perf_profile_shaping.png",
                 "figures/perf_profile_robust.png", "figures/scaling.png"):
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    for f in s["figures"]:
        assert (out / f).is_file(), f
    assert (out / "summary.md").read_text().startswith("# Solver benchmark")


def test_quick_benchmark_summary_keys_and_values(bench):
    out, s = bench
    for key in ("days", "failures", "failure_rows", "methods", "accuracy_fixed_vs_closed_form_k",
                "performance_profiles", "warm_cold", "scaling_exponent", "solvers", "versions", "wall_s"):
        assert key in s, key
    assert s["days"] == list(BENCH_DAYS_QUICK) and s["quick"] is True
    runs = pd.read_csv(out / "runs.csv")
    # every method on every day and mode has a row, whatever happened to it
    assert len(runs) == len(BENCH_DAYS_QUICK) * sum(len(m) for m in MODE_METHODS.values())
    # fixed mode: every method's optimal answers agree with the closed form within 1e-3 K
    # (Ipopt tol 1e-10; bisection's bracket 1e-4 K)
    acc = s["accuracy_fixed_vs_closed_form_k"]
    assert {"closed-form", "bisection", "ipopt"} <= set(acc)
    for method, err in acc.items():
        assert err is not None and err < 1e-3, (method, err)
    assert acc["ipopt"] < 1e-6 and acc["closed-form"] == 0.0
    # the references: 2025-08-18 is infeasible in every mode, the others optimal in fixed mode
    assert s["reference_statuses"]["fixed/infeasible"] == 1 and s["reference_statuses"]["fixed/optimal"] == 3
    # the failures table: every row with status != optimal, with its message
    fail = pd.read_csv(out / "failures.csv")
    assert {"mode", "method", "day", "status", "ref_status", "message"} <= set(fail.columns)
    assert len(fail) == s["failure_rows"] == int((runs["status"] != "optimal").sum())
    assert fail["message"].notna().all()
    assert (fail.loc[fail["day"] == "2025-08-18", "status"].isin(("infeasible", "skipped", "failed", "error"))).all()
    m = s["methods"]
    for method in ("closed-form", "bisection", "ipopt"):
        assert m[f"fixed/{method}"]["correct"] == m[f"fixed/{method}"]["problems"] == len(BENCH_DAYS_QUICK)
    assert m["shaping/ipopt"]["correct"] == len(BENCH_DAYS_QUICK)
    for prof in s["performance_profiles"].values():
        for v in list(prof["rho_at_1"].values()) + list(prof["rho_max"].values()):
            assert 0.0 <= v <= 1.0
    assert s["solvers"]["fixed/ipopt"]["options"]["tol"] == 1e-10
    assert "casadi" in s["versions"] and s["scaling_exponent"]["fixed"] is not None

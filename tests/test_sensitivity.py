"""The sensitivity study: its quick run, derivatives against finite differences, Sobol sanity, and the
Dask executor giving the in-process results."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from tescharge.formulation import Settings
from tescharge.studies import sensitivity as sens
from tescharge.studies.workers import Executor


@pytest.fixture(scope="module")
def quick(quick_experiment):
    """``python experiments/sensitivity.py --quick``: the session's run (conftest.quick_experiment)."""
    run = quick_experiment("sensitivity")
    return run.out, run.returned


def test_quick_run_writes_its_files(quick):
    out, doc = quick
    for name in doc["files"]:
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    assert json.loads((out / "summary.json").read_text())["executor"] == "in-process"
    assert doc["days"] == list(sens.QUICK_DAYS)
    for mode in sens.MODES:
        assert doc["base"][mode]["n_failed"] == 0 and doc["base"][mode]["n_infeasible"] == 0
    # shaping relaxes the fixed mode (the fixed trajectory is feasible in it)
    assert doc["base"]["shaping"]["t0_mean_c"] >= doc["base"]["fixed"]["t0_mean_c"] - 1e-6


def test_derivatives_match_finite_differences(quick):
    # Fixed mode: the closed-form-exact T0* (to ~1e-10 K) makes the central difference accurate to
    # ~1e-6 relative; 1e-3 leaves room for the truncation error of the 1e-3-of-range half-step.
    _, doc = quick
    rows = [r for r in doc["derivatives"] if r["mode"] == "fixed" and r["parameter"] in Settings.NAMES]
    assert len(rows) == len(Settings.NAMES)
    for r in rows:
        assert r["rel_diff"] is not None and r["rel_diff"] <= 1e-3, r
    # the comfort band does not enter the fixed mode
    for r in rows:
        if r["parameter"].startswith("comfort"):
            assert r["derivative"] == 0.0 and r["fd_slope"] == 0.0
    conv = [r for r in doc["derivatives"] if r["parameter"] == "t_conv_c"]
    assert all(abs(r["fd_slope"] + 1.0) < 1e-9 for r in conv)


def test_shaping_derivatives_match_where_compared(quick):
    # Shaping mode: Ipopt's tolerance on a non-unique primal limits the difference; 1e-2 relative.
    _, doc = quick
    for r in doc["derivatives"]:
        if r["mode"] == "shaping" and r["parameter"] in Settings.NAMES and r["rel_diff"] is not None:
            assert r["rel_diff"] <= 1e-2, r


def test_slope_signs(quick):
    _, doc = quick
    d = {(r["parameter"], r["mode"]): r for r in doc["derivatives"]}
    assert d["load_scale", "fixed"]["derivative"] < 0 and d["load_scale", "fixed"]["fd_slope"] < 0
    assert d["volume_m3", "fixed"]["derivative"] > 0 and d["volume_m3", "fixed"]["fd_slope"] > 0
    # and over the whole range: more load, a colder charge; a larger tank, a warmer one
    assert d["load_scale", "fixed"]["t0_high_c"] < d["load_scale", "fixed"]["t0_low_c"]
    assert d["volume_m3", "fixed"]["t0_high_c"] > d["volume_m3", "fixed"]["t0_low_c"]


def test_sobol_indices_are_sane(quick):
    # N = 16 base samples: wide intervals, so the checks allow the intervals (and 0.1 on the sum).
    _, doc = quick
    s = doc["sobol"]
    assert s["n_samples"] == sens.SOBOL_N_QUICK * (2 * len(Settings.NAMES) + 2)
    for r in s["indices"]:
        for k in ("S1", "S1_conf", "ST", "ST_conf"):
            assert r[k] is not None and math.isfinite(r[k]), (r, k)
        assert r["S1"] <= r["ST"] + r["S1_conf"] + r["ST_conf"] + 1e-9, r
        if r["parameter"].startswith("comfort"):
            assert abs(r["S1"]) < 1e-12 and abs(r["ST"]) < 1e-12   # not in the fixed mode
    assert s["sum_S1"] <= 1.1
    assert s["ipopt_check"]["n_failed"] == 0 and s["ipopt_check"]["max_abs_diff_k"] < 1e-6


def test_dask_local_cluster_gives_identical_results():
    pytest.importorskip("distributed")
    _, samples = sens.sobol_problem(2)
    rows = sens._sobol_rows(samples[:6])
    _, oat_rows = sens.oat_points()
    points = oat_rows[[0, 1, 2]]  # base (with derivatives), ua_scale low and high
    args = (sens.QUICK_DAYS, sens.QUICK_STEP_S)
    with Executor() as ex:
        ref = [sens.evaluate("closed-form", rows, *args, ex, chunk=2), sens.evaluate("shaping", points, *args, ex)]
    try:
        ctx = Executor(2, dask=True).__enter__()
    except Exception as exc:  # noqa: BLE001 - a sandbox may forbid sockets or subprocesses
        pytest.skip(f"a local Dask cluster cannot start here: {type(exc).__name__}: {exc}")
    try:
        got = [sens.evaluate("closed-form", rows, *args, ctx, chunk=2), sens.evaluate("shaping", points, *args, ctx)]
    finally:
        ctx.__exit__(None, None, None)
    for a, b in zip(ref, got):
        for k in ("t0_c", "status", "deriv"):
            np.testing.assert_allclose(b[k], a[k], rtol=0, atol=1e-12, equal_nan=True, err_msg=k)
    assert np.isfinite(ref[1]["deriv"][0]).all()


def test_setpoint_shift_zero_is_the_plan():
    from tescharge.planning.config import load_config
    from tescharge.planning.plan import plan_profiles

    prof, _ = plan_profiles(sens.QUICK_DAYS[0], sens.WEATHER, load_config(), sens._models(sens.WEATHER))
    a = sens.day_profiles_at(sens.QUICK_DAYS[0], prof.step_s, 0.0)
    np.testing.assert_array_equal(a.vector(), prof.vector())
    b = sens.day_profiles_at(sens.QUICK_DAYS[0], prof.step_s, 0.5)
    np.testing.assert_allclose(b.t_set_c, prof.t_set_c + 0.5)

"""Closed-loop study, quick mode (Tue 15 - Fri 18 Jul 2025, 15-min plans, perfect forecast,
two spin-up days, a two-scale frontier) and the ``tescharge study`` dispatcher."""
from __future__ import annotations

import json
import shutil
import sys
import types

import numpy as np
import pandas as pd
import pytest

from tescharge.cli import STUDIES, main
from tescharge.studies import closed_loop_study as cls
from tescharge.studies.closed_loop import DAY_COLUMNS, TOLERANCE_MIN

ORACLE_MODULE = "tescharge.studies.oracle"


@pytest.fixture(scope="module")
def quick(closed_loop_quick):
    """The quick study without the oracle (its own tests are in test_oracle.py; a stand-in is used below): the
    session's run (conftest.closed_loop_quick), which ``experiments/closed_loop.py --quick`` then resumes with the
    oracle in tests/test_experiments.py."""
    return closed_loop_quick


def test_per_day_metrics_for_each_strategy(quick):
    out, _ = quick
    folder = out / "tmy_perfect"
    for s in cls.STRATEGIES:
        m = pd.read_csv(folder / f"metrics_{s}.csv", index_col=0)
        assert list(m.columns) == list(DAY_COLUMNS) and len(m) == 4
        assert m["operating"].all() and m["hp_kwh"].gt(0).all()
    per_day = pd.read_csv(folder / "per_day.csv", index_col=0)
    assert len(per_day) == 4 and all(f"worse_{s}" in per_day for s in cls.STRATEGIES)
    conv = pd.read_csv(folder / "metrics_conventional.csv", index_col=0)
    assert (conv["charge_setpoint_c"] == 6.0).all()
    fixed = pd.read_csv(folder / "metrics_fixed.csv", index_col=0)
    plans = pd.read_csv(folder / "plans.csv")
    planned = plans[plans["strategy"] == "fixed"].set_index("date")["t0_c"]
    # the planned charges reached the emulator (6 significant digits in the CSV files)
    np.testing.assert_allclose(fixed["charge_setpoint_c"].to_numpy(), planned.loc[fixed.index].to_numpy(), rtol=1e-5)
    assert (fixed["charge_setpoint_c"] != 6.0).all()
    assert (folder / "closed_loop.png").is_file() and (out / "summary.md").is_file()
    assert not (folder / "metrics_oracle.csv").exists()


def test_summary_keys(quick):
    out, _ = quick
    summary = json.loads((out / "summary.json").read_text())
    per_day = pd.read_csv(out / "tmy_perfect" / "per_day.csv", index_col=0)
    op = per_day["operating"].to_numpy(bool)
    for s in cls.SUMMARY_STRATEGIES:
        for k in cls.SUMMARY_KEYS:
            assert f"{k}_{s}" in summary, f"{k}_{s}"
    for s in cls.STRATEGIES:
        for k in ("unmet_minutes", "days_worse_than_conventional", "hp_saving_pct", "days_no_worse_after_break"):
            assert f"{k}_{s}" in summary, f"{k}_{s}"
        assert summary[f"unmet_minutes_all_floors_{s}"] == pytest.approx(
            per_day[f"unmet_min_all_floors_{s}"].to_numpy(float)[op].sum())
        assert summary[f"exceed_minutes_{s}"] == pytest.approx(per_day[f"limit_exceed_min_{s}"].to_numpy(float)[op].sum())
        assert summary[f"days_no_worse_{s}"] == per_day[f"no_worse_{s}"].sum() >= summary[f"days_no_worse_strict_{s}"]
        assert summary[f"days_no_worse_{s}"] + summary[f"days_worse_than_conventional_{s}"] == summary["days_operating"]
        assert summary[f"saving_vs_oracle_{s}"] is None and summary[f"days_above_oracle_{s}"] is None
    assert all(summary[f"{k}_oracle"] is None for k in cls.SUMMARY_KEYS)
    assert summary["mean_t0_oracle_c"] is None
    assert summary["days_no_worse_conventional"] == summary["days_no_worse_strict_conventional"] == 4
    assert summary["days_worse_than_conventional_conventional"] == 0
    assert summary["hp_saving_pct_conventional"] == pytest.approx(0.0)
    assert summary["tolerance_min"] == TOLERANCE_MIN
    for s in cls.PROPOSED:
        assert isinstance(summary[f"target_met_{s}"], bool)
        assert len(summary[f"worse_days_{s}"]) == summary[f"days_worse_than_conventional_{s}"]
    assert list(summary["cases"]) == ["tmy_perfect"]


def test_quick_frontier(quick):
    out, doc = quick
    folder = out / "tmy_perfect"
    front = pd.read_csv(folder / "frontier.csv")
    assert tuple(front.columns) == cls.FRONTIER_COLUMNS and (folder / "frontier.png").is_file()
    rob = front[front["strategy"] == "robust"].set_index("margin_scale")
    assert list(rob.index) == list(cls.QUICK_FRONTIER_SCALES) == doc["frontier"]["scales"]
    assert front["strategy"].tolist()[len(rob):] == ["conventional"]      # no oracle: no oracle point
    # scale 1 is the robust strategy itself; scale 0 drops the margins: a warmer charge, less electricity
    assert rob.at[1.0, "hp_electricity_kwh"] == pytest.approx(doc["hp_electricity_kwh_robust"], rel=1e-5)  # %.6g
    assert rob.at[1.0, "exceed_min"] == pytest.approx(doc["exceed_minutes_robust"], rel=1e-5)
    assert rob.at[0.0, "limit_k"] == 0.0 and rob.at[0.0, "load_factor"] == 1.0 and rob.at[0.0, "outlet_k"] == 0.0
    assert rob.at[1.0, "outlet_k"] > 0  # the conformal margin is on the outlet
    assert rob.at[0.0, "mean_t0_applied_c"] > rob.at[1.0, "mean_t0_applied_c"]
    assert rob.at[0.0, "hp_saving_pct"] > rob.at[1.0, "hp_saving_pct"]
    text = cls.table_text(doc)
    for word in ("unmet all", "exceed", "strict", "end>lim", "vs orc", "frontier"):
        assert word in text
    with pytest.raises(ValueError, match="robust.margin_scale"):
        cls.frontier(cls.CASES[0], out, scales=(5.0,), quick=True)


def test_the_oracle_relative_keys_follow_from_the_oracle(quick, tmp_path, monkeypatch):
    """A stand-in oracle module (the fixed strategy's own days as the oracle): the study calls it and
    the oracle-relative keys follow from it."""
    src, _ = quick
    out = tmp_path / "with_oracle"
    shutil.copytree(src, out)                     # plans and emulations cached: only the comparison reruns
    calls = {}
    fixed = cls._read_metrics(out / "tmy_perfect" / "metrics_fixed.csv")
    fixed["edge_exceed_min_per_k"] = 50.0  # the oracle frame's column of its bisection trials' slope

    def oracle_metrics(weather, days, **kw):
        calls.update(weather=weather, days=list(days), **kw)
        return fixed.copy()

    fake = types.ModuleType(ORACLE_MODULE)
    fake.oracle_metrics = oracle_metrics
    monkeypatch.setitem(sys.modules, ORACLE_MODULE, fake)
    doc = cls.run(out, quick=True, progress=False, frontier_scales=())
    assert calls["weather"] == "seoul-tmyx" and len(calls["days"]) == 4
    assert calls["seed"] == cls.SEED and calls["tolerance_min"] == TOLERANCE_MIN
    assert doc["saving_vs_oracle_fixed"] == pytest.approx(1.0, rel=1e-4)  # the CSV keeps 6 digits
    assert doc["saving_vs_oracle_conventional"] == pytest.approx(0.0)
    assert doc["median_abs_t0_gap_to_oracle_k_fixed"] == pytest.approx(0.0, abs=1e-4)  # the CSV keeps 6 digits
    assert doc["days_above_oracle_fixed"] == 0
    assert doc["mean_t0_oracle_c"] == pytest.approx(float(np.mean(fixed["charge_setpoint_c"])))
    assert doc["days_no_worse_oracle"] == doc["days_no_worse_fixed"]
    case = doc["cases"]["tmy_perfect"]
    assert case["oracle_edge_min_per_k"] == pytest.approx(50.0)
    assert case["oracle_edge_tolerance_k"] == pytest.approx(TOLERANCE_MIN / 50.0)
    assert "oracle" in cls.table_text(doc) and (out / "tmy_perfect" / "metrics_oracle.csv").is_file()


def test_cli_unknown_study_names_the_known_ones(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["study", "nope"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "nope" in err and all(name in err for name in STUDIES)


def test_every_known_study_has_a_runner_module():
    import importlib
    import importlib.util

    from tescharge.cli import STUDY_MODULES

    for name in STUDIES:
        module = f"tescharge.studies.{STUDY_MODULES.get(name, name)}"
        assert importlib.util.find_spec(module) is not None, module
    for name in ("season", "closed_loop", "submodel_validation"):
        assert callable(importlib.import_module(f"tescharge.studies.{STUDY_MODULES.get(name, name)}").run)


# ---------------------------------------------------------------------------------------------
# robust.margin_scale: the frontier's knob
@pytest.mark.parametrize("value, match", [(-0.5, "robust.margin_scale"), (3.5, "robust.margin_scale"),
                                          (float("nan"), "robust.margin_scale"), ("wide", "robust.margin_scale")])
def test_margin_scale_is_validated(value, match):
    from tescharge.planning.config import ConfigError, load_config

    with pytest.raises(ConfigError, match=match):
        load_config(overrides={"robust.margin_scale": value})
    assert load_config()["robust.margin_scale"] == 1.0
    assert load_config(overrides=["robust.margin_scale=2.5"])["robust.margin_scale"] == 2.5


def test_backoffs_scale_each_margin():
    from tescharge.formulation import Backoffs

    b = Backoffs(load_factor=1.2, limit_k=0.8, outlet_k=0.4, source="test")
    half = b.scaled(0.5)
    assert (half.load_factor, half.limit_k, half.outlet_k) == pytest.approx((1.1, 0.4, 0.2))
    none = b.scaled(0.0)
    assert (none.load_factor, none.limit_k, none.outlet_k) == (1.0, 0.0, 0.0)
    assert b.scaled(1.0) == b
    with pytest.raises(ValueError, match="scale"):
        b.scaled(-1.0)


def test_margin_scale_reaches_the_robust_plan(submodels):
    """Scale 0 removes the back-offs (the robust plan is the fixed one), larger scales charge colder."""
    import tescharge

    day = "2025-07-17"  # the emulated season's warmest fixed plan (8.6 °C): robust stays feasible
    fixed = tescharge.plan(day, mode="fixed", models=submodels)
    t0 = {}
    for k in (0.0, 0.5, 1.0):
        res = tescharge.plan(day, mode="robust", overrides={"robust.margin_scale": k}, models=submodels)
        assert res.status == "optimal", res.message
        assert res.stats["plan"]["config"]["robust.margin_scale"] == k
        assert res.stats["plan"]["backoffs"]["limit_k"] == pytest.approx(k * submodels.backoffs.limit_k)
        t0[k] = res.t0_c
    assert t0[0.0] == pytest.approx(fixed.t0_c, abs=1e-4)
    assert t0[0.0] >= t0[0.5] >= t0[1.0]
    assert t0[0.0] > t0[1.0] + 0.1   # the calibrated margins are not all zero


def test_applied_charges_follow_the_plans_and_charge_a_break_for_the_day_after_it():
    """Optimal -> its T0; infeasible -> the plan's fallback, 6 °C without one; failed -> NaN (the conventional fallback); the weekend before an
    operating day gets that day's charge; a break after the last planned day stays conventional."""
    from datetime import date

    days = [date(2025, 8, d) for d in range(21, 27)]  # Thu .. Tue
    rows = [("2025-08-21", True, "optimal", 9.5), ("2025-08-22", True, "infeasible", float("nan")),
            ("2025-08-23", False, "no operation", float("nan")), ("2025-08-24", False, "no operation", float("nan")),
            ("2025-08-25", True, "optimal", 11.25), ("2025-08-26", True, "failed", float("nan"))]
    long = pd.DataFrame([{"date": date.fromisoformat(d), "strategy": "fixed", "operating": op, "status": st,
                          "t0_c": t0, "t0_end_limit_c": None} for d, op, st, t0 in rows])
    got = cls.applied_charges(long, "fixed", days)
    assert got[days[0]] == 9.5 and got[days[1]] == 6.0
    assert got[days[2]] == got[days[3]] == got[days[4]] == 11.25
    assert np.isnan(got[days[5]])
    # the plan's own fallback charge (infeasible.charge, e.g. "coldest"), when its record has one
    assert cls.applied_charges(long.assign(t0_fallback_c=5.0), "fixed", days)[days[1]] == 5.0
    assert cls.applied_charges(long.assign(t0_fallback_c=5.0), "fixed", days, infeasible="conventional")[days[1]] == 6.0
    conv = cls.applied_charges(long.assign(strategy="conventional"), "conventional", days)
    assert set(conv.values()) == {6.0}
    with pytest.raises(ValueError, match="infeasible"):
        cls.applied_charges(long, "fixed", days, infeasible="warmest")

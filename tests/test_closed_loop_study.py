"""Closed-loop study, quick mode (Tue 29 Jul - Fri 1 Aug 2025, 15-min plans, perfect forecast,
two spin-up days) and the ``tescharge study`` dispatcher."""
from __future__ import annotations

import json

import pandas as pd
import pytest

from tescharge.cli import STUDIES, main
from tescharge.studies import closed_loop_study as cls
from tescharge.studies.closed_loop import DAY_COLUMNS


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("closed_loop_quick")
    return out, cls.run(out, quick=True, progress=False)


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
    assert (fixed["charge_setpoint_c"] > 6.0).all()  # the planned charges reached the emulator
    assert (folder / "closed_loop.png").is_file() and (out / "summary.md").is_file()


def test_summary_keys(quick):
    out, _ = quick
    summary = json.loads((out / "summary.json").read_text())
    for s in cls.STRATEGIES:
        for k in ("unmet_minutes", "days_worse_than_conventional", "hp_electricity_kwh"):
            assert f"{k}_{s}" in summary, f"{k}_{s}"
    assert summary["days_worse_than_conventional_conventional"] == 0
    assert summary["hp_saving_pct_conventional"] == pytest.approx(0.0)
    for s in cls.PROPOSED:
        assert isinstance(summary[f"target_met_{s}"], bool)
        assert len(summary[f"worse_days_{s}"]) == summary[f"days_worse_than_conventional_{s}"]
    assert list(summary["cases"]) == ["tmy_perfect"]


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

    day = "2025-07-30"
    fixed = tescharge.plan(day, mode="fixed", models=submodels)
    t0 = {}
    for k in (0.0, 1.0, 2.0):
        res = tescharge.plan(day, mode="robust", overrides={"robust.margin_scale": k}, models=submodels)
        assert res.status == "optimal", res.message
        assert res.stats["plan"]["config"]["robust.margin_scale"] == k
        assert res.stats["plan"]["backoffs"]["limit_k"] == pytest.approx(k * submodels.backoffs.limit_k)
        t0[k] = res.t0_c
    assert t0[0.0] == pytest.approx(fixed.t0_c, abs=1e-4)
    assert t0[0.0] >= t0[1.0] >= t0[2.0]
    assert t0[0.0] > t0[2.0] + 0.1   # the calibrated margins are not all zero

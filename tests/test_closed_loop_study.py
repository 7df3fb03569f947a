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

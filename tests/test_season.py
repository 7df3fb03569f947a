"""Season study, quick mode (31 Jul - 4 Aug 2025: three operating days and a weekend, 15-min step).

One in-process run, one run killed by SIGKILL and resumed, compared with each other: the
records survive the kill, none is lost or duplicated, and the same seed gives the same results.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from tescharge.studies import season

KEYS = ("days_operating", "days_infeasible", "mean_t0_conventional_c", "mean_t0_fixed_c", "mean_t0_shaping_c",
        "mean_t0_robust_c", "mean_gain_fixed_k", "mean_gain_shaping_k", "mean_potential_k", "collapse_days",
        "wall_s", "paper", "mean_potential_planned_k", "mean_potential_truth_k")


@pytest.fixture(scope="module")
def quick(quick_experiment):
    """``python experiments/season.py --quick``: the session's run (conftest.quick_experiment)."""
    run = quick_experiment("season")
    return run.out, run.returned


def test_outputs_and_summary(quick):
    out, _ = quick
    for name in ("days.csv", "records.csv", "season_t0.png", "potential.png", "summary.json", "summary.md"):
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    summary = json.loads((out / "summary.json").read_text())
    assert all(k in summary for k in KEYS)
    assert summary["step_min"] == 15 and summary["days"] == 5
    days = pd.read_csv(out / "days.csv")
    # 17, 18 and 21 Jul operate; the weekend is listed with status "no operation"
    assert summary["days_operating"] == int(days["operating"].sum()) == 3
    assert (days.loc[~days["operating"], "status_fixed"] == "no operation").all()
    assert summary["mean_t0_conventional_c"] == 6.0
    assert summary["mean_gain_fixed_k"] > 0 and summary["mean_potential_k"] > 0
    op = days[days["operating"]]
    both = op[(op["status_fixed"] == "optimal") & (op["status_shaping"] == "optimal")]
    assert len(both) >= 1
    # shaping has the fixed trajectory among its choices: never colder (1e-6 K: solver tolerance)
    assert (both["t0_c_shaping"] >= both["t0_c_fixed"] - 1e-6).all()
    for s in ("fixed", "shaping", "robust"):
        ok = op[op[f"status_{s}"] == "optimal"]
        assert summary[f"days_optimal_{s}"] == len(ok)
        assert summary[f"mean_gain_{s}_k"] == pytest.approx((ok[f"t0_c_{s}"] - 6.0).mean(), abs=1e-9)
        assert summary[f"days_infeasible_{s}"] == int((op[f"status_{s}"] == "infeasible").sum())
    assert summary["days_infeasible"] == summary["days_infeasible_fixed"]
    for r in summary["infeasible_fixed"]:
        assert r["shortfall_k"] > 0
    assert 0 <= summary["collapse_days"] <= summary["emulated_operating_days"]


def _record_files(out: Path) -> dict:
    return {p.relative_to(out): p.read_bytes() for p in out.glob("records/*/*/*.json")}


def test_killed_run_resumes_without_loss_or_duplicates(quick, tmp_path):
    ref_out, _ = quick
    out = tmp_path / "killed"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen([sys.executable, "-m", "tescharge.cli", "season", "--quick", "--no-progress",
                             "--out", str(out)], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60
        while not _record_files(out) and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.02)
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait()
    before = _record_files(out)
    assert before, "no record appeared before the kill"
    doc = season.run(out, quick=True, progress=False)
    after = _record_files(out)
    for path, text in before.items():  # the earlier records are kept as they were
        assert after[path] == text, path
    recs = pd.read_csv(out / "records.csv")
    assert len(recs) == 5 * len(season.STRATEGIES)
    assert not recs.duplicated(["date", "strategy"]).any()
    assert doc["records_reused"] == len(before) and doc["records_computed"] == len(recs) - len(before)
    # same seed, same results: the resumed run agrees with the uninterrupted one (warm starts may
    # move Ipopt's answer by its tolerance only)
    ref = pd.read_csv(ref_out / "records.csv").set_index(["date", "strategy"])
    got = recs.set_index(["date", "strategy"]).loc[ref.index]
    assert (got["status"] == ref["status"]).all()
    assert np.allclose(got["t0_c"], ref["t0_c"], atol=1e-6, equal_nan=True)
    assert np.allclose(got["shortfall_k"], ref["shortfall_k"], atol=1e-6, equal_nan=True)


def test_season_of_another_year_from_the_typical_year(tmp_path, capsys):
    """``--start/--end`` for any period the weather covers: a typical year serves 2026, judged on its own
    conventional emulation of those days."""
    import json

    from tescharge.cli import main

    out = tmp_path / "s"
    assert main(["season", "--quick", "--no-progress", "--start", "2026-07-13", "--end", "2026-07-14",
                 "--out", str(out)]) == 0
    doc = json.loads((out / "summary.json").read_text())
    days = pd.read_csv(out / "days.csv")
    assert set(days["date"].astype(str)) == {"2026-07-13", "2026-07-14"}
    assert "2026-07-13..2026-07-14" in capsys.readouterr().out and doc

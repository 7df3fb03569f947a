"""The tutorial in examples/ runs, in its quick form, and its steps give what they say.

Behind the ``slow`` marker: the quick form calibrates the submodels on six and a half weeks of BAS data (11-49 s on
the 2-core test machine, by the load beside it). Its steps are each covered in the default run by a faster test: a
calibration from a user's BAS CSV and a plan from the models folder and a forecast file (test_own_building.py, on
the own-building study's run), more load never a warmer charge (test_day_ahead.py, test_fixed_mode.py), and the
methods' agreement on a day (Ipopt, bisection and the closed form in test_fixed_mode.py, the SCA in test_sca.py).
"""
from __future__ import annotations

import runpy
from pathlib import Path

import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_tutorial_quick(tmp_path, capsys):
    main = runpy.run_path(str(ROOT / "examples" / "tutorial.py"), run_name="tutorial")["main"]
    assert main(["--quick", "--out", str(tmp_path)]) == 0
    text = capsys.readouterr().out
    for step in ("1. BAS export", "2. calibrated", "3. 2026-07-15", "4. sweep", "5. methods"):
        assert step in text
    for f in ("bas.csv", "forecast.csv", "models/meta.json", "plan/plan.png", "plan/setpoint.csv", "sweep.csv",
              "methods.csv"):
        assert (tmp_path / f).is_file(), f
    sweep = pd.read_csv(tmp_path / "sweep.csv")
    ok = sweep[sweep["status"] == "optimal"]
    assert len(ok) >= 2 and ok["t0_c"].is_monotonic_decreasing  # more load, a colder charge
    methods = pd.read_csv(tmp_path / "methods.csv").set_index("method")
    if (methods["status"] == "optimal").all():
        assert (methods["t0_c"] - methods.at["ipopt", "t0_c"]).abs().max() < 1e-3

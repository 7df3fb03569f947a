"""The tutorial in examples/ runs, in its quick form, and its steps give what they say."""
from __future__ import annotations

import runpy
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[1]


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

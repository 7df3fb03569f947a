"""Every script in experiments/ runs in its quick form (``python experiments/<name>.py --quick --out DIR``), in this
process, and writes what it says it writes.

The runs are the session's (``conftest.quick_experiment``): a study's own tests read the same run's folder instead of
running the study again (test_season.py, test_sensitivity.py, test_solver_benchmark.py, test_emulator_report.py,
test_own_building.py, test_submodel_validation.py, test_reliability.py). The closed-loop script is run on a folder
holding the oracle-less quick run of test_closed_loop_study.py (``conftest.closed_loop_quick``), as a user reruns it:
its plans and emulations are found on disk and the oracle and the comparison are what it computes.
"""
from __future__ import annotations

import json
from pathlib import Path

import pytest

EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"

MAIN_OUTPUT = {
    "closed_loop": "summary.json",
    "emulator_report": "summary.json",
    "own_building": "summary.json",
    "reliability": "reliability_quick.json",
    "season": "summary.json",
    "sensitivity": "summary.json",
    "solver_benchmark": "summary.json",
    "solver_speed": "speed.json",
    "submodel_validation": "metrics.json",
}
"""The JSON file each script's quick form writes into ``--out``."""

SLOW = {
    "reliability": "eight runs of `tescharge season --quick` in subprocesses; an end-to-end run whose behaviour the "
                   "default run covers: a SIGKILLed season resumed to the same records (test_season.py), the "
                   "SIGINT/SIGTERM exit codes and messages (test_reliability.py)",
    "submodel_validation": "the submodels' fits, a 58-day warm-water emulation and the figures; the default run covers "
                           "the fits' Table 4-8 targets in test_surrogate_*.py",
}
"""Scripts behind the ``slow`` marker: a quick form that runs many emulations or fits (what each reason names), or
an end-to-end run a faster default test covers."""

SCRIPTS = sorted(p.stem for p in EXPERIMENTS.glob("*.py"))


def test_every_script_has_its_expected_output():
    assert SCRIPTS and set(SCRIPTS) == set(MAIN_OUTPUT), "list a new script's main output in MAIN_OUTPUT"
    assert set(SLOW) <= set(SCRIPTS)


@pytest.mark.parametrize("name", [pytest.param(n, marks=[pytest.mark.slow] if n in SLOW else [], id=n)
                                  for n in SCRIPTS])
def test_quick_form_runs_and_writes_its_summary(quick_experiment, name):
    run = quick_experiment(name)
    assert run.rc == 0
    doc = json.loads((run.out / MAIN_OUTPUT[name]).read_text())
    assert isinstance(doc, dict) and doc
    if "quick" in doc:
        assert doc["quick"] is True
    # the last line says where the outputs went
    last = run.stdout.strip().splitlines()[-1]
    assert last.startswith("wrote ") and str(run.out) in last, last

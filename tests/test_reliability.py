"""Nothing silently wrong, nothing lost (issue 12): runs stopped by SIGINT, SIGTERM or SIGKILL and resumed.

The quick form of ``experiments/reliability.py`` kills ``tescharge season --quick`` at three seeded points (one
per signal) and resumes it (behind the ``slow`` marker); the other tests stop the CLI at a chosen moment: the
interrupt says what was saved and how to resume, SIGTERM is handled as Ctrl-C is (also inside a CasADi solve, where
it must not become the day's plan).
"""
from __future__ import annotations

import json
import signal
import subprocess
import sys
import textwrap

import pytest

LINUX = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="signals, process groups and /proc as on Linux")

FAKE_SEASON = textwrap.dedent("""
    import os, signal, sys, time
    from pathlib import Path

    import tescharge.studies.season as season
    from tescharge.cli import main
    from tescharge.studies.store import DayStore

    SIG = getattr(signal, sys.argv[2])

    def fake_run(out_dir, *, quick=False, weather="seoul-tmyx", overrides=None, **kw):
        # two of the quick season's five days saved (every strategy), a third begun, then the signal
        _, digest = season.run_digest(weather, season.run_config(quick=quick, overrides=overrides))
        store = DayStore(Path(out_dir) / "records" / digest)
        days = season.season_days(weather, quick=quick)
        for d in days[:2]:
            for s in season.STRATEGIES:
                store.put(s, d, {"operating": True, "status": "optimal", "t0_c": 9.0})
        store.put("conventional", days[2], {"operating": True, "status": "conventional", "t0_c": 6.0})
        os.kill(os.getpid(), SIG)
        time.sleep(30)
        print("NOT INTERRUPTED")

    season.run = fake_run
    sys.exit(main(["season", "--quick", "--no-progress", "--out", sys.argv[1]]))
""")


@LINUX
@pytest.mark.parametrize("sig, code", [("SIGINT", 130), ("SIGTERM", 143)])
def test_an_interrupt_says_what_was_saved_and_how_to_resume(tmp_path, sig, code):
    """Ctrl-C (SIGINT) and ``kill PID`` (SIGTERM) end the run alike: no traceback, exit 128 + the signal, and one
    line with the days saved (those with every strategy's record) and the command that resumes."""
    script = tmp_path / "fake.py"
    script.write_text(FAKE_SEASON)
    out = tmp_path / "season"
    proc = subprocess.run([sys.executable, str(script), str(out), sig], capture_output=True, text=True, timeout=120)
    assert "Traceback" not in proc.stderr, proc.stderr
    assert "NOT INTERRUPTED" not in proc.stdout
    assert proc.returncode == code, proc.stderr
    assert proc.stderr.strip().splitlines()[-1] == (
        f"tescharge: interrupted: 2 of 5 days are saved in {out}/; the same command resumes from them")


FAKE_STARTUP = textwrap.dedent("""
    import os, signal, sys, time

    import tescharge.cli as cli

    def slow_build_parser():  # the signal lands while main() builds the parser (its imports take a second)
        os.kill(os.getpid(), getattr(signal, sys.argv[2]))
        time.sleep(30)
        print("NOT INTERRUPTED")

    cli.build_parser = slow_build_parser
    sys.exit(cli.main(["season", "--quick", "--out", sys.argv[1]]))
""")


@LINUX
@pytest.mark.parametrize("sig, code", [("SIGINT", 130), ("SIGTERM", 143)])
def test_an_interrupt_while_main_builds_its_parser_is_one_line(tmp_path, sig, code):
    """main() imports the emulator's configuration (scipy, about a second) to build its parser: an interrupt then
    was a KeyboardInterrupt traceback (found by experiments/reliability.py, a season stopped at 0.9 s)."""
    script = tmp_path / "startup.py"
    script.write_text(FAKE_STARTUP)
    proc = subprocess.run([sys.executable, str(script), str(tmp_path / "out"), sig], capture_output=True, text=True,
                          timeout=120)
    assert "Traceback" not in proc.stderr, proc.stderr
    assert "NOT INTERRUPTED" not in proc.stdout
    assert proc.returncode == code, proc.stderr
    assert proc.stderr.strip().splitlines() == ["tescharge: interrupted before anything was written; run the command "
                                                "again"]


FAKE_SOLVE = textwrap.dedent("""
    import os, signal, sys, threading, time

    import tescharge.cli as cli

    def fake_season(args):
        from tescharge.formulation import day_profiles
        from tescharge.planning.calibration import calibrated_submodels
        from tescharge.planning.datasets import emulated_season
        from tescharge.solvers import solve
        from tescharge.surrogates.data import bas_view, select_days

        from tescharge.formulation.problem import DayAheadProblem
        from tescharge.solvers.build import configure_solver

        models = calibrated_submodels(coil_form="bspline")
        p = day_profiles(models, select_days(bas_view(emulated_season()), "2025-08-22", "2025-08-22")).resample(960)
        # interpreted, a solve of about a second here: the signal lands in it however fast the compiled one is
        prob = DayAheadProblem("shaping", p.n_steps, p.step_s, models, coil_form="bspline")
        configure_solver(prob, use_jit=False)
        solve(p, prob, mode="shaping")  # built once, so that the signal lands in the solve itself
        threading.Timer(0.2, lambda: os.kill(os.getpid(), signal.SIGTERM)).start()
        res = solve(p, prob, mode="shaping", x0="midpoint", fallback="bisection")
        print("RETURNED", res.status, res.method, flush=True)
        time.sleep(5.0)  # the signal lands here if the solve finished before it
        return 0

    cli.cmd_season = fake_season
    sys.exit(cli.main(["season", "--out", sys.argv[1]]))
""")


@LINUX
def test_sigterm_during_a_solve_is_an_interrupt_not_a_plan(tmp_path, submodels):
    """``kill PID`` while Ipopt runs: as for Ctrl-C, CasADi would stop the solver and the fallback answer the
    day; the CLI makes SIGTERM the same interrupt, so the solve raises instead of returning a plan."""
    script = tmp_path / "solve.py"
    script.write_text(FAKE_SOLVE)
    proc = subprocess.run([sys.executable, str(script), str(tmp_path / "out")], capture_output=True, text=True,
                          timeout=300)
    assert "RETURNED" not in proc.stdout, "the solve returned a result although it was stopped (or finished first)"
    assert "Traceback" not in proc.stderr, proc.stderr
    assert proc.returncode == 143, proc.stderr


def test_closed_loop_interrupt_text_counts_what_is_saved(tmp_path):
    """The closed-loop study's interrupt line names its plans, oracle days and emulated runs on disk."""
    from tescharge.studies import closed_loop_study as cls
    from tescharge.studies import season
    from tescharge.studies.store import DayStore

    out = tmp_path / "cl"
    assert cls.saved_text(out, quick=True) == (
        f"interrupted: nothing is saved in {out}/ yet; the same command starts it again")
    case = cls.CASES[0]
    days = cls.case_days(case, quick=True)
    _, digest = season.run_digest(case["weather"], season.run_config(quick=True, overrides=case["overrides"]))
    store = DayStore(out / case["name"] / "plans" / digest)
    for d in days[:3]:
        for s in season.STRATEGIES:
            store.put(s, d, {"operating": True, "status": "optimal", "t0_c": 9.0})
    (out / "emulations").mkdir(parents=True)
    (out / "emulations" / "metrics_0123.csv").write_text("date\n")
    assert cls.saved_text(out, quick=True) == (
        f"interrupted: saved in {out}/: {case['name']}: plans of 3 of {len(days)} days, oracle 0 of {len(days)} "
        "days; 1 emulated strategy run; the same command resumes from them")


@LINUX
@pytest.mark.slow
def test_quick_form_loses_nothing_duplicates_nothing_and_changes_nothing(quick_experiment):
    """``experiments/reliability.py --quick``: season --quick killed at three seeded points (SIGINT to the group,
    SIGTERM, SIGKILL) and resumed; every resumed folder equals an uninterrupted run to 1e-9. (A signal that comes
    while Python still imports, before ``main()`` runs, is Python's to handle: such a point is only checked for
    what the resume makes of it.)

    Slow (eight ``tescharge season --quick`` subprocesses, 32-65 s on the 2-core test machine by the load beside
    it): by default a SIGKILLed ``season --quick`` resumes to the uninterrupted run's records in test_season.py, and
    the tests above check the SIGINT and SIGTERM exit codes and messages, also inside a solve. Only this run sends
    a signal to a whole process group and looks for orphaned workers."""
    run = quick_experiment("reliability")
    assert run.rc == 0
    doc = json.loads((run.out / "reliability_quick.json").read_text())
    (res,) = doc["results"]
    assert res["baseline"]["equal"], res["baseline"]
    assert [r["signal"] for r in res["kills"]] == list(run.script.SIGNALS)
    for r in res["kills"]:
        assert r["resume_rc"][-1] == 0, r
        assert r["days_lost"] == 0 and r["duplicated"] == 0, r
        assert r["equal"] and r["max_abs_diff"] <= 1e-9, r
        assert not r["traceback"] and not r["resume_traceback"], r.get("stderr_tail")
        assert r["orphans"] == 0 and not r["hung"], r
        if not r["finished_before_kill"] and not r["before_main"]:
            assert r["rc"] == {"SIGINT-group": 130, "SIGTERM": 143, "SIGKILL": -signal.SIGKILL}[r["signal"]], r
            if r["signal"] != "SIGKILL":
                assert r["message_ok"], r["last_line"]
    assert doc["passed"]


def test_each_finished_emulation_is_kept_before_an_interrupt(tmp_path, monkeypatch):
    """The closed loop's emulated strategy runs are cached as each one finishes: a Ctrl-C during the second run
    keeps the first (it was written only once all had finished, so an interrupt lost every finished run)."""
    from datetime import date

    import numpy as np
    import pandas as pd

    from tescharge.studies import closed_loop_study as cls
    from tescharge.studies.closed_loop import BOOL_COLUMNS, DAY_COLUMNS

    days = [date(2025, 7, 15), date(2025, 7, 16)]
    calls = []

    def fake_emulate(weather, start, end, charges, zone, spinup, seed):
        calls.append(charges)
        if len(calls) > 1:
            raise KeyboardInterrupt
        m = pd.DataFrame({c: (False if c in BOOL_COLUMNS else 1.5) for c in DAY_COLUMNS},
                         index=pd.Index(days, name="date"))
        return m

    monkeypatch.setattr(cls, "_emulate_metrics", fake_emulate)
    runs = {"first": ({d: 9.0 for d in days}, None), "second": ({d: 10.0 for d in days}, None)}
    with pytest.raises(KeyboardInterrupt):
        cls._emulate_all(runs, "seoul-tmyx", days, spinup=2, emu_cache=tmp_path, workers=1, label="test")
    kept = sorted(tmp_path.glob("metrics_*.csv"))
    assert len(kept) == 1 and not list(tmp_path.glob("*.tmp"))
    assert np.allclose(cls._read_metrics(kept[0])["hp_kwh"], 1.5)


def test_a_day_is_planned_the_same_whatever_was_planned_before_it_in_the_process(tmp_path):
    """A resumed season (or one split over other workers) plans its first day without the previous day's Result in
    memory; each day's plan must not depend on that. The shaping mode's duty schedule is not unique, and a warm start
    from the last optimal day moved it (2025-07-23 after Friday 18 July, the 21st and 22nd being infeasible:
    2109 kWh planned; on its own 2123 kWh)."""
    from datetime import date, timedelta

    from tescharge.studies import season
    from tescharge.studies.store import DayStore

    cfg = season.run_config()
    days = [date(2025, 7, 18) + timedelta(days=i) for i in range(6)]
    together = DayStore(tmp_path / "together")
    season.plan_season("seoul-tmyx", days, cfg, together, strategies=("shaping",), progress=False)
    resumed = DayStore(tmp_path / "resumed")
    for d in days[:-1]:  # as a run killed on the last day left it
        resumed.put("shaping", d, together.get("shaping", d))
    season.plan_season("seoul-tmyx", days, cfg, resumed, strategies=("shaping",), progress=False)
    a, b = together.get("shaping", days[-1]), resumed.get("shaping", days[-1])
    assert a["status"] == b["status"] == "optimal"
    for key in ("t0_c", "load_kwh", "t_tank_end_c", "t_out_end_c"):
        assert abs(a[key] - b[key]) <= 1e-9, (key, a[key], b[key])
    assert a["t_room_plan_c"] == pytest.approx(b["t_room_plan_c"], abs=1e-9)

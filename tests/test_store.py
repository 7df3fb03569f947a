"""Per-day store: atomic records that survive a SIGKILL, corrupted files redone, JSON-safe values."""
from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import time
from datetime import date, timedelta

import numpy as np
import pandas as pd
import pytest

from tescharge.reporting import json_ready
from tescharge.studies.store import DayStore, run_days

DATES = [date(2025, 7, 1) + timedelta(days=i) for i in range(20)]


def _record(d: date) -> dict:
    """A deterministic record with numpy values, the same in the child and here."""
    return {"value_c": np.float64(d.day / 4.0), "n_steps": np.int64(d.day), "ok": np.bool_(d.day % 2 == 0),
            "gap": np.nan, "profile_c": np.arange(3, dtype=float) + d.day}


CHILD = textwrap.dedent("""
    import sys, time
    from datetime import date, timedelta
    import numpy as np
    from tescharge.studies.store import DayStore, run_days

    DATES = [date(2025, 7, 1) + timedelta(days=i) for i in range(20)]

    def fn(d):
        time.sleep(0.15)
        return {"value_c": np.float64(d.day / 4.0), "n_steps": np.int64(d.day), "ok": np.bool_(d.day % 2 == 0),
                "gap": np.nan, "profile_c": np.arange(3, dtype=float) + d.day}

    run_days(DayStore(sys.argv[1]), "proposed", DATES, fn)
""")


def _files(folder):
    return {p.name: p.read_bytes() for p in sorted(folder.glob("*.json"))}


def test_killed_run_resumes_without_redoing_or_changing_finished_days(tmp_path):
    store_dir = tmp_path / "store"
    child = subprocess.Popen([sys.executable, "-c", CHILD, str(store_dir)])
    folder = store_dir / "proposed"
    deadline = time.monotonic() + 60.0
    try:
        while time.monotonic() < deadline:
            if folder.is_dir() and len(list(folder.glob("*.json"))) >= 4:
                break
            assert child.poll() is None, "the child ended before it could be killed"
            time.sleep(0.02)
        else:
            pytest.fail("the child wrote no records within 60 s")
        os.kill(child.pid, signal.SIGKILL)
    finally:
        child.wait(timeout=30)
    assert child.returncode == -signal.SIGKILL
    before = _files(folder)
    assert 4 <= len(before) < len(DATES), "the kill must land in the middle of the run"

    store = DayStore(store_dir)
    calls = []

    def fn(d):
        calls.append(d)
        return _record(d)

    out = run_days(store, "proposed", DATES, fn)
    done_before = {date.fromisoformat(name[:-5]) for name in before}
    assert sorted(calls) == sorted(set(DATES) - done_before)  # only the missing days ...
    assert len(calls) == len(set(calls))                       # ... each once
    assert sorted(out["skipped"]) == sorted(done_before) and not out["failed"]
    after = _files(folder)
    assert {k: after[k] for k in before} == before             # finished days untouched, byte for byte
    frame = store.records("proposed")
    assert list(frame["date"]) == DATES                        # every day, once, in order
    assert not frame.duplicated(["strategy", "date"]).any()
    assert (frame["status"] == "ok").all()
    assert frame["n_steps"].tolist() == [d.day for d in DATES]
    assert not store.corrupt                                   # no torn file was left behind
    # A second pass has nothing to do.
    assert run_days(store, "proposed", DATES, fn)["computed"] == []


def test_truncated_file_is_reported_and_redone(tmp_path, caplog):
    store = DayStore(tmp_path)
    for d in DATES[:3]:
        store.put("conventional", d, _record(d))
    bad = store.path("conventional", DATES[1])
    text = bad.read_text()
    bad.write_text(text[: len(text) // 2])  # a torn write
    with caplog.at_level("WARNING", logger="tescharge.studies.store"):
        assert not store.has("conventional", DATES[1])
    assert bad.name in caplog.text and bad in store.corrupt
    assert store.missing("conventional", DATES[:3]) == [DATES[1]]
    assert list(store.records("conventional")["date"]) == [DATES[0], DATES[2]]  # not a crash
    calls = []
    run_days(store, "conventional", DATES[:3], lambda d: calls.append(d) or _record(d))
    assert calls == [DATES[1]]
    assert store.has("conventional", DATES[1]) and not store.corrupt


def test_numpy_nan_and_timestamps_round_trip(tmp_path):
    store = DayStore(tmp_path)
    t = pd.Timestamp("2025-07-15 08:00", tz="Asia/Seoul")
    rec = {"t0_c": np.float32(9.25), "n": np.int16(7), "flag": np.bool_(True), "gap": np.nan, "inf": np.inf,
           "when": t, "day": date(2025, 7, 15), "arr": np.array([1.0, np.nan]), "nested": {"x": np.float64(2.5)}}
    store.put("proposed", "2025-07-15", rec)
    back = store.get("proposed", date(2025, 7, 15))
    assert back == {"t0_c": 9.25, "n": 7, "flag": True, "gap": None, "inf": None, "when": t.isoformat(),
                    "day": "2025-07-15", "arr": [1.0, None], "nested": {"x": 2.5}}
    assert pd.Timestamp(back["when"]) == t
    json.loads(store.path("proposed", "2025-07-15").read_text())  # strict JSON (no NaN tokens)
    store.put("proposed", "2025-07-16", {"t0_c": 10.0, "gap": 1.0})
    frame = store.records()
    assert frame["gap"].dtype == float and math.isnan(frame["gap"].iloc[0])
    with pytest.raises(TypeError, match="object"):
        json_ready({"bad": object()}, strict=True)


def test_failures_are_recorded_and_the_loop_goes_on(tmp_path):
    store = DayStore(tmp_path)

    def fn(d):
        if d == DATES[1]:
            raise RuntimeError("Ipopt: restoration failed")
        return {"t0_c": 9.0}

    out = run_days(store, "proposed", DATES[:3], fn, progress=True)
    assert out["computed"] == [DATES[0], DATES[2]] and out["failed"] == [DATES[1]]
    rec = store.get("proposed", DATES[1])
    assert rec["status"] == "failed" and rec["message"] == "RuntimeError: Ipopt: restoration failed"
    assert store.missing("proposed", DATES[:3]) == []
    assert store.missing("proposed", DATES[:3], include_failed=True) == [DATES[1]]
    out = run_days(store, "proposed", DATES[:3], lambda d: {"t0_c": 8.0}, retry_failed=True)
    assert out["computed"] == [DATES[1]] and store.get("proposed", DATES[1])["status"] == "ok"
    with pytest.raises(ValueError, match="strategy name"):
        store.put("../escape", DATES[0], {})


def test_a_second_run_into_the_same_folder_is_refused_before_it_starts(tmp_path, monkeypatch, capsys):
    """While one run holds the folder, another season or closed-loop run into it is refused at once, naming
    the folder and the holder (nothing is calibrated or planned); once the first ends, the folder is free."""
    import pytest

    import tescharge.planning.calibration as cal
    from tescharge.cli import main
    from tescharge.studies import closed_loop_study, season
    from tescharge.studies.store import FolderBusyError, exclusive_folder

    def boom(*a, **k):
        raise AssertionError("work started in a folder another run holds")

    monkeypatch.setattr(cal, "calibrated_submodels", boom)
    out = tmp_path / "season"
    with exclusive_folder(out):
        with pytest.raises(FolderBusyError, match="is being written by process"):
            season.run(out, quick=True)
        with pytest.raises(FolderBusyError):
            closed_loop_study.run(out, quick=True)
        with pytest.raises(SystemExit) as err:
            main(["season", "--out", str(out)])
        assert err.value.code == 2 and "being written" in capsys.readouterr().err
    with exclusive_folder(out):  # released
        pass

"""Reliability figures: a run killed at random points and resumed loses nothing and changes nothing.

    python experiments/reliability.py [--quick] [--kills N] [--seed S] [--targets season,closed_loop]
                                      [--closed-loop-budget-s 600] [--out DIR] [--keep]

For each target command (``tescharge season`` and ``tescharge study closed_loop --quick``; ``--quick``:
``tescharge season --quick`` alone, 3 kill points) the script

1. runs the command twice uninterrupted into fresh folders: the reference, and a second run that
   shows the command itself is reproducible (its difference to the reference is the ``baseline`` row)
   and whose wall time the kill points are spread over (it finds the caches warm);
2. for each of N kill points (seeded random delays, one in each N-th of that wall time; the signal
   cycles through SIGINT to the process group (Ctrl-C), SIGTERM to the process (``kill PID``) and
   SIGKILL to the process (``kill -9``)) starts the command in a new process group into a fresh folder,
   sends the signal at the delay, waits for the process, looks 2 s later for any process of its group
   still alive (an orphaned worker; killed then), and resumes with the same command until it exits 0;
3. compares the resumed folder with the reference: the per-day stores (every ``YYYY-MM-DD.json``
   record under a strategy folder, the oracle's end states, the emulated metrics tables) for days
   lost (in the reference, missing after the resume) and duplicated (more than one record of a
   (strategy, day) in a store, or more than one row of a key in a table), then every numeric field of
   each ``summary.json``, of every stored record and of every CSV table against the reference (max abs
   difference; pass if <= 1e-9 and every non-numeric field equal). Timings and run bookkeeping
   (``*_s``, ``saved_utc``, ``records_computed``/``reused``, ``plans_computed``/``reused``, paths) are
   not compared.

It also records whether the interrupted process printed a traceback (those raised while Python was
still importing, before ``tescharge.cli.main`` runs, are counted apart as ``startup``), its exit status,
and whether its last line says what was saved and how to resume. Prints one row per (target, signal) and
writes ``reliability.json`` (``reliability_quick.json``) into ``--out`` (default ``results/reliability/``).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

TOL = 1e-9
SEASON_STRATEGIES = ("conventional", "fixed", "shaping", "robust")
"""The season's strategies (:data:`tescharge.studies.season.STRATEGIES`): a day is saved when it has all four."""
SIGNALS = ("SIGINT-group", "SIGTERM", "SIGKILL")
ORPHAN_WAIT_S = 2.0
EXIT_WAIT_S = 120.0

TARGETS = {
    "season": ["season", "--no-progress"],
    "season_quick": ["season", "--quick", "--no-progress"],
    "closed_loop": ["study", "closed_loop", "--quick"],
}
"""The commands (``tescharge`` arguments without ``--out``)."""

_SKIP_KEY = re.compile(r"(_s$|_s_|^timings|^saved_utc$|_computed$|_reused$|^records_dir$|^store$|^wall$)")
"""Fields that are timings or run bookkeeping, not results."""
_PATH_KEY = re.compile(r"(^|_)iterations(_|$)|^warm_start$")
"""Fields that tell how the solver got its answer, not the answer: Ipopt's iteration count and whether it was
warm-started from the previous day's Result. The warm start is kept in memory only, so the first day a resumed
run plans starts cold; these fields are compared and reported apart (``solver_path``)."""
_DATE_JSON = re.compile(r"^\d{4}-\d{2}-\d{2}\.json$")
_DATE_NPZ = re.compile(r"^\d{4}-\d{2}-\d{2}\.npz$")


# ---------------------------------------------------------------------------------------------
# running and killing
# ---------------------------------------------------------------------------------------------
ENV: dict | None = None
"""The runs' environment (None: this process's); :func:`snapshot` points ``PYTHONPATH`` at a copy of the package."""


def snapshot(dest: Path) -> dict:
    """Copy the ``tescharge`` package this interpreter imports to ``dest`` and run every command on the copy, so
    that edits made to the working tree while the runs go on cannot make the runs differ (the caches are keyed
    on source contents, so the copy finds the same ones)."""
    global ENV
    import tescharge

    pkg = Path(tescharge.__file__).resolve().parent
    shutil.copytree(pkg, dest / "tescharge", ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    ENV = {**os.environ, "PYTHONPATH": os.pathsep.join([str(dest), *filter(None, [os.environ.get("PYTHONPATH")])])}
    info = {"package": str(pkg), "copy": str(dest / "tescharge")}
    try:
        git = ["git", "-C", str(pkg.parent)]
        info["git_head"] = subprocess.run([*git, "rev-parse", "HEAD"], capture_output=True, text=True,
                                          timeout=30).stdout.strip()
        info["uncommitted_package_files"] = subprocess.run(
            [*git, "status", "--porcelain", "--", str(pkg)], capture_output=True, text=True, timeout=30).stdout.split("\n")
        info["uncommitted_package_files"] = [ln for ln in info["uncommitted_package_files"] if ln.strip()]
    except (OSError, subprocess.SubprocessError):
        pass
    return info


def tescharge_command() -> list[str]:
    """The console script beside this interpreter, else ``python -m tescharge.cli``."""
    script = Path(sys.executable).with_name("tescharge")
    return [str(script)] if script.exists() else [sys.executable, "-m", "tescharge.cli"]


def _restore_sigint():  # a parent started in the background may ignore SIGINT: Ctrl-C must reach the run
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _start(args: list[str], out: Path, log_stem: Path) -> tuple[subprocess.Popen, object, object]:
    stdout = open(f"{log_stem}.out", "w")  # noqa: SIM115 - closed by _finish
    stderr = open(f"{log_stem}.err", "w")  # noqa: SIM115
    proc = subprocess.Popen([*tescharge_command(), *args, "--out", str(out)], stdout=stdout, stderr=stderr,
                            start_new_session=True, preexec_fn=_restore_sigint, env=ENV)
    return proc, stdout, stderr


def _group_alive(pgid: int) -> list[dict]:
    """Processes of group ``pgid`` still running (zombies excluded)."""
    alive = []
    for p in Path("/proc").iterdir():
        if not p.name.isdigit():
            continue
        try:
            stat = (p / "stat").read_text()
            fields = stat[stat.rindex(")") + 2:].split()
            state, pgrp = fields[0], int(fields[2])
            if pgrp == pgid and state != "Z":
                cmd = (p / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace").strip()
                alive.append({"pid": int(p.name), "cmdline": cmd[:200]})
        except (OSError, ValueError, IndexError):
            continue
    return alive


def run_plain(args: list[str], out: Path, log_stem: Path) -> dict:
    t = time.perf_counter()
    proc, fo, fe = _start(args, out, log_stem)
    rc = proc.wait()
    fo.close()
    fe.close()
    err = Path(f"{log_stem}.err").read_text(errors="replace")
    return {"rc": rc, "wall_s": time.perf_counter() - t, **_traceback_kind(err)}


def _traceback_kind(err: str) -> dict:
    """``traceback``: one was printed in the run (main() had started); ``startup_traceback``: one raised while
    Python was still importing tescharge.cli (before main() could handle anything)."""
    if "Traceback (most recent call last)" not in err:
        return {"traceback": False, "startup_traceback": False}
    in_main = re.search(r'File "[^"]*cli\.py", line \d+, in main\b', err)
    importing = "<frozen importlib" in err or re.search(r"in <module>\n\s+(from \S+ )?import ", err)
    startup = bool(not in_main and importing)
    return {"traceback": not startup, "startup_traceback": startup}


def kill_run(args: list[str], out: Path, delay_s: float, how: str, log_stem: Path) -> dict:
    """Start the command, send ``how`` at ``delay_s``, wait, look for survivors of its group."""
    proc, fo, fe = _start(args, out, log_stem)
    pgid = proc.pid
    row = {"delay_s": round(delay_s, 3), "signal": how}
    try:
        proc.wait(timeout=delay_s)
        row["finished_before_kill"] = True
    except subprocess.TimeoutExpired:
        row["finished_before_kill"] = False
        if how == "SIGINT-group":
            os.killpg(pgid, signal.SIGINT)
        else:
            os.kill(proc.pid, signal.SIGTERM if how == "SIGTERM" else signal.SIGKILL)
    t = time.perf_counter()
    try:
        rc = proc.wait(timeout=EXIT_WAIT_S)
        row["hung"] = False
    except subprocess.TimeoutExpired:
        row["hung"] = True
        os.kill(proc.pid, signal.SIGKILL)
        rc = proc.wait()
    row["exit_s"] = round(time.perf_counter() - t, 3)
    row["rc"] = rc
    fo.close()
    fe.close()
    time.sleep(ORPHAN_WAIT_S)
    orphans = _group_alive(pgid)
    for o in orphans:  # processes this script started: end them, one by one
        try:
            os.kill(o["pid"], signal.SIGKILL)
        except ProcessLookupError:
            pass
    row["orphans"] = len(orphans)
    row["orphan_cmdlines"] = [o["cmdline"] for o in orphans]
    err = Path(f"{log_stem}.err").read_text(errors="replace")
    row.update(_traceback_kind(err))
    # the signal came before main() could take it: Python's own KeyboardInterrupt while importing, or SIGTERM's
    # default action (main() handles SIGTERM from its first line to its last)
    row["before_main"] = bool(row["startup_traceback"] or (how != "SIGKILL" and rc in (-signal.SIGINT, -signal.SIGTERM)))
    lines = [ln for ln in re.split(r"[\r\n]+", err) if ln.strip()]  # progress bars redraw with \r
    row["last_line"] = lines[-1][:300] if lines else ""
    if row["traceback"] or row["startup_traceback"]:
        row["stderr_tail"] = "\n".join(lines[-12:])
    return row


# ---------------------------------------------------------------------------------------------
# what a run folder holds
# ---------------------------------------------------------------------------------------------
def scan(folder: Path) -> dict:
    """Stores, records, tables and summaries of a run folder, keyed by path relative to it."""
    folder = Path(folder)
    stores: dict[str, dict] = {}  # store -> {"keys": {(strategy, date): n}, "records": {...}, "corrupt": n}
    temps = []
    for p in sorted(folder.rglob("*")):
        if p.name.endswith(".tmp"):
            temps.append(str(p.relative_to(folder)))
            continue
        if not p.is_file():
            continue
        if _DATE_JSON.match(p.name):
            store = str(p.parent.parent.relative_to(folder))
            s = stores.setdefault(store, {"keys": {}, "records": {}, "corrupt": 0})
            try:
                doc = json.loads(p.read_text())
                key = (str(doc["strategy"]), str(doc["date"]))
                if key != (p.parent.name, p.stem):
                    raise ValueError("key does not match the file name")
                rec = doc["record"]
            except (ValueError, KeyError, TypeError):
                s["corrupt"] += 1
                continue
            s["keys"][key] = s["keys"].get(key, 0) + 1
            s["records"][key] = rec
        elif _DATE_NPZ.match(p.name):
            store = str(p.parent.parent.relative_to(folder))
            s = stores.setdefault(store, {"keys": {}, "records": {}, "corrupt": 0})
            key = (p.parent.name, p.stem)
            s["keys"][key] = s["keys"].get(key, 0) + 1
    # the emulated metrics tables: one file per strategy run, one row per day
    for p in sorted(folder.glob("**/emulations/metrics_*.csv")):
        store = str(p.parent.relative_to(folder))
        s = stores.setdefault(store, {"keys": {}, "records": {}, "corrupt": 0})
        try:
            m = pd.read_csv(p, index_col=0)
        except Exception:  # noqa: BLE001 - a truncated table counts as corrupt
            s["corrupt"] += 1
            continue
        for d, n in m.index.astype(str).value_counts().items():
            s["keys"][(p.stem, d)] = int(n)
    tables = sorted(str(p.relative_to(folder)) for p in folder.rglob("*.csv") if "emulations" not in p.parts)
    summaries = sorted(str(p.relative_to(folder)) for p in folder.rglob("summary.json"))
    return {"stores": stores, "temps": temps, "tables": tables, "summaries": summaries}


def count_complete(folder: Path, strategies, store_prefix: str = "records") -> int:
    """Days with a record of every one of ``strategies`` in the (only) store under ``folder/store_prefix``."""
    base = Path(folder) / store_prefix
    if not base.is_dir():
        return 0
    best = 0
    for store in base.iterdir():
        if store.is_dir():
            sets = [{p.stem for p in (store / s).glob("*.json")} for s in strategies]
            best = max(best, len(set.intersection(*sets)))
    return best


# ---------------------------------------------------------------------------------------------
# comparing
# ---------------------------------------------------------------------------------------------
class Diff:
    """Max abs difference and non-numeric mismatches; ``path`` collects the solver-path fields apart."""

    def __init__(self, path: bool = True):
        self.max_abs = 0.0
        self.n_numeric = 0
        self.mismatches: list[str] = []
        self.worst = ""
        self.path = Diff(path=False) if path else None

    def route(self, key) -> Diff:
        return self.path if self.path is not None and _PATH_KEY.search(str(key)) else self

    def num(self, where: str, a, b):
        a, b = float(a), float(b)
        if math.isnan(a) and math.isnan(b):
            return
        d = abs(a - b) if math.isfinite(a) and math.isfinite(b) else (0.0 if a == b else math.inf)
        self.n_numeric += 1
        if d > self.max_abs:
            self.max_abs, self.worst = d, f"{where}: {a!r} vs {b!r}"

    def other(self, where: str, a, b):
        if a != b and len(self.mismatches) < 200:
            self.mismatches.append(f"{where}: {str(a)[:80]!r} vs {str(b)[:80]!r}")

    def as_dict(self) -> dict:
        out = {"max_abs_diff": self.max_abs, "numeric_fields": self.n_numeric, "worst": self.worst,
               "non_numeric_mismatches": len(self.mismatches), "mismatch_examples": self.mismatches[:8]}
        if self.path is not None:
            p = self.path
            out["solver_path"] = {"differs": bool(p.max_abs > 0 or p.mismatches), "max_abs_diff": p.max_abs,
                                  "worst": p.worst, "mismatches": len(p.mismatches), "examples": p.mismatches[:4]}
        return out


def _is_num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def compare_json(diff: Diff, where: str, a, b, roots: tuple[str, str]):
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if _SKIP_KEY.search(str(k)):
                continue
            if k not in a or k not in b:
                diff.other(f"{where}.{k}", "present" if k in a else "absent", "present" if k in b else "absent")
                continue
            compare_json(diff.route(k), f"{where}.{k}", a[k], b[k], roots)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            diff.other(f"{where}[len]", len(a), len(b))
        for i, (x, y) in enumerate(zip(a, b)):
            compare_json(diff, f"{where}[{i}]", x, y, roots)
    elif _is_num(a) and _is_num(b):
        diff.num(where, a, b)
    elif (a is None and _is_num(b) and math.isnan(float(b))) or (b is None and _is_num(a) and math.isnan(float(a))):
        return
    elif isinstance(a, str) and isinstance(b, str):
        diff.other(where, a.replace(roots[0], "<out>"), b.replace(roots[1], "<out>"))
    else:
        diff.other(where, a, b)


def _key_cols(frame: pd.DataFrame) -> list[str]:
    cols = [c for c in ("date", "strategy", "margin_scale") if c in frame.columns]
    if not cols and len(frame.columns) and str(frame.columns[0]).startswith("Unnamed"):
        cols = [frame.columns[0]]
    return cols


def compare_table(diff: Diff, where: str, a: pd.DataFrame, b: pd.DataFrame) -> int:
    """Compare two tables row by row on their key; returns the resumed table's duplicated keys."""
    keys = _key_cols(a)
    dup = int(b.duplicated(subset=keys).sum()) if keys else 0
    if list(a.columns) != list(b.columns):
        diff.other(f"{where}[columns]", list(a.columns), list(b.columns))
    if keys:
        a = a.drop_duplicates(subset=keys).set_index(keys)
        b = b.drop_duplicates(subset=keys).set_index(keys)
        a, b = a.align(b, join="outer")
        missing = a.index[a.isna().all(axis=1) != b.isna().all(axis=1)]
        if len(missing):
            diff.other(f"{where}[rows]", len(a), len(b))
    elif len(a) != len(b):
        diff.other(f"{where}[rows]", len(a), len(b))
        return dup
    for c in a.columns:
        if c not in b.columns or _SKIP_KEY.search(str(c)):
            continue
        col_diff = diff.route(c)
        x, y = a[c], b[c]
        xn, yn = pd.to_numeric(x, errors="coerce"), pd.to_numeric(y, errors="coerce")
        numeric = (xn.notna() | x.isna()).all() and (yn.notna() | y.isna()).all() and x.dtype != bool
        if numeric:
            for i, (u, v) in enumerate(zip(xn.to_numpy(float), yn.to_numpy(float))):
                col_diff.num(f"{where}:{c}[{a.index[i]}]", u, v)
        else:
            for i, (u, v) in enumerate(zip(_texts(x), _texts(y))):
                col_diff.other(f"{where}:{c}[{a.index[i]}]", u, v)
    return dup


def _texts(col: pd.Series) -> list:
    return [None if pd.isna(v) else str(v) for v in col]


def compare_runs(ref: Path, run: Path) -> dict:
    """Days lost and duplicated, and the max abs difference of everything numeric, of ``run`` against ``ref``."""
    sa, sb = scan(ref), scan(run)
    roots = (str(ref), str(run))
    lost, dup, corrupt = [], 0, 0
    diff = Diff()
    for store, s in sa["stores"].items():
        t = sb["stores"].get(store, {"keys": {}, "records": {}, "corrupt": 0})
        lost += [f"{store}/{k[0]}/{k[1]}" for k in s["keys"] if k not in t["keys"]]
        dup += sum(1 for n in t["keys"].values() if n > 1)
        corrupt += t["corrupt"]
        for k, rec in s["records"].items():
            if k in t["records"]:
                compare_json(diff, f"{store}/{k[0]}/{k[1]}", rec, t["records"][k], roots)
    extra_stores = sorted(set(sb["stores"]) - set(sa["stores"]))
    for name in sa["summaries"]:
        if name not in sb["summaries"]:
            diff.other(name, "present", "absent")
            continue
        compare_json(diff, name, json.loads((ref / name).read_text()), json.loads((run / name).read_text()), roots)
    for name in sa["tables"]:
        if name not in sb["tables"]:
            diff.other(name, "present", "absent")
            continue
        dup += compare_table(diff, name, pd.read_csv(ref / name), pd.read_csv(run / name))
    d = diff.as_dict()
    return {"days_lost": len(lost), "lost": lost[:20], "duplicated": dup, "corrupt_records": corrupt,
            "stray_temp_files": len(sb["temps"]), "extra_stores": extra_stores, **d,
            "equal": bool(not lost and d["max_abs_diff"] <= TOL and d["non_numeric_mismatches"] == 0)}


# ---------------------------------------------------------------------------------------------
# one target
# ---------------------------------------------------------------------------------------------
def _message_ok(row: dict, saved_at_kill: int | None) -> bool | None:
    """For SIGINT/SIGTERM: the last line says what was saved (and the count is true) and how to resume."""
    if row["signal"] == "SIGKILL" or row["finished_before_kill"] or row.get("before_main"):
        return None
    line = row["last_line"].lower()
    if "before anything was written" in line:  # stopped while main() built its parser
        return "run the command again" in line
    if "saved" not in line or not ("resume" in line or "starts it again" in line):
        return False
    m = re.search(r"(\d+) of (\d+) days", line)
    if m and saved_at_kill is not None:
        return int(m.group(1)) == saved_at_kill
    return True


def run_target(name: str, work: Path, *, kills: int, seed: int, budget_s: float | None, log=print) -> dict:
    args = TARGETS[name]
    work.mkdir(parents=True, exist_ok=True)
    ref = work / "reference"
    log(f"[{name}] reference run ...")
    r0 = run_plain(args, ref, work / "reference")
    if r0["rc"] != 0:
        raise SystemExit(f"{name}: the reference run failed (exit {r0['rc']}); see {work}/reference.err")
    r1 = run_plain(args, work / "baseline", work / "baseline")
    if r1["rc"] != 0:
        raise SystemExit(f"{name}: the second run failed (exit {r1['rc']}); see {work}/baseline.err")
    baseline = compare_runs(ref, work / "baseline")
    wall = r1["wall_s"]
    log(f"[{name}] reference {r0['wall_s']:.1f} s, second run {wall:.1f} s, equal: {baseline['equal']} "
        f"(max abs diff {baseline['max_abs_diff']:.3g})")
    rng = np.random.default_rng(seed)
    delays = [(i + rng.uniform()) / kills * wall for i in range(kills)]
    rows = []
    t_start = time.perf_counter()
    for i, delay in enumerate(delays):
        if budget_s is not None and rows and time.perf_counter() - t_start > budget_s:
            log(f"[{name}] wall-time budget of {budget_s:.0f} s used after {len(rows)} kill points")
            break
        how = SIGNALS[i % len(SIGNALS)]
        out = work / f"kill{i:02d}"
        row = {"point": i, **kill_run(args, out, delay, how, work / f"kill{i:02d}")}
        row["saved_at_kill"] = count_complete(out, SEASON_STRATEGIES) if name.startswith("season") else None
        st = scan(out)
        row["records_at_kill"] = sum(sum(v["keys"].values()) for v in st["stores"].values())
        row["message_ok"] = _message_ok(row, row["saved_at_kill"])
        resumes = []
        while True:
            r = run_plain(args, out, work / f"kill{i:02d}.resume{len(resumes)}")
            resumes.append(r)
            if r["rc"] == 0 or len(resumes) >= 3:
                break
        row["resume_rc"] = [r["rc"] for r in resumes]
        row["resume_traceback"] = any(r["traceback"] or r["startup_traceback"] for r in resumes)
        row.update(compare_runs(ref, out) if resumes[-1]["rc"] == 0 else
                   {"days_lost": None, "duplicated": None, "max_abs_diff": None, "equal": False})
        rows.append(row)
        log(f"[{name}] point {i}: {how} at {delay:.1f} s -> rc {row['rc']}"
            f"{' (finished first)' if row['finished_before_kill'] else ''}, saved {row['saved_at_kill']}, "
            f"records {row['records_at_kill']}, resumed rc {row['resume_rc']}, lost {row['days_lost']}, "
            f"dup {row['duplicated']}, max diff {row['max_abs_diff']}, traceback {row['traceback']}"
            f"{' (before main)' if row['before_main'] else ''}, orphans {row['orphans']}; {row['last_line'][:120]}")
    return {"target": name, "command": "tescharge " + " ".join(args) + " --out DIR", "reference_wall_s": r0["wall_s"],
            "second_run_wall_s": wall, "baseline": baseline, "kills": rows, "by_signal": by_signal(rows)}


def by_signal(rows: list[dict]) -> list[dict]:
    out = []
    for how in SIGNALS:
        g = [r for r in rows if r["signal"] == how]
        if not g:
            continue
        diffs = [r["max_abs_diff"] for r in g if r.get("max_abs_diff") is not None]
        msgs = [r["message_ok"] for r in g if r["message_ok"] is not None]
        out.append({"signal": how, "runs": len(g), "interrupted": sum(not r["finished_before_kill"] for r in g),
                    "days_lost": sum(r["days_lost"] or 0 for r in g) if all(r["days_lost"] is not None for r in g)
                    else None,
                    "duplicated": sum(r["duplicated"] or 0 for r in g),
                    "max_abs_diff": max(diffs) if len(diffs) == len(g) else None,
                    "all_equal": all(r["equal"] for r in g),
                    "tracebacks": sum(bool(r["traceback"]) for r in g) + sum(bool(r["resume_traceback"]) for r in g),
                    "startup_tracebacks": sum(bool(r["startup_traceback"]) for r in g),
                    "before_main": sum(bool(r["before_main"]) for r in g),
                    "orphans": sum(r["orphans"] for r in g), "hung": sum(r["hung"] for r in g),
                    "stray_temp_files": sum(r.get("stray_temp_files") or 0 for r in g),
                    "corrupt_records": sum(r.get("corrupt_records") or 0 for r in g),
                    "message_ok": f"{sum(msgs)}/{len(msgs)}" if msgs else "-", "messages_wrong": len(msgs) - sum(msgs),
                    "solver_path_differs": sum(bool((r.get("solver_path") or {}).get("differs")) for r in g),
                    "exit_codes": sorted({r["rc"] for r in g})})
    return out


def table_text(results: list[dict]) -> str:
    head = (f"{'command':<34}{'signal':<14}{'runs':>5}{'killed':>7}{'lost':>6}{'dup':>5}{'max |diff|':>12}"
            f"{'equal':>7}{'tb':>4}{'early':>6}{'orphans':>8}{'message':>9}{'path':>6}{'exit':>10}")
    lines = [head, "-" * len(head)]
    for res in results:
        cmd = res["command"].replace("tescharge ", "").replace(" --out DIR", "").replace(" --no-progress", "")
        b = res["baseline"]
        lines.append(f"{cmd:<34}{'(2nd run)':<14}{1:>5}{'-':>7}{b['days_lost']:>6}{b['duplicated']:>5}"
                     f"{b['max_abs_diff']:>12.3g}{'yes' if b['equal'] else 'NO':>7}{'':>31}"
                     f"{int(b['solver_path']['differs']):>6}")
        for r in res["by_signal"]:
            md = "n/a" if r["max_abs_diff"] is None else f"{r['max_abs_diff']:.3g}"
            lines.append(f"{'':<34}{r['signal']:<14}{r['runs']:>5}{r['interrupted']:>7}"
                         f"{'n/a' if r['days_lost'] is None else r['days_lost']:>6}{r['duplicated']:>5}{md:>12}"
                         f"{'yes' if r['all_equal'] else 'NO':>7}{r['tracebacks']:>4}{r['before_main']:>6}"
                         f"{r['orphans']:>8}{r['message_ok']:>9}{r['solver_path_differs']:>6}"
                         f"{','.join(map(str, r['exit_codes'])):>10}")
    lines += ["", "killed: runs the signal reached before the command finished; lost: days in the reference's stores "
              "missing after the resume; dup: (strategy, day) records or table keys seen twice; max |diff|: over "
              "every numeric field of summary.json, the stored records and the tables (timings excluded); tb: "
              "tracebacks printed by the interrupted run or its resumes after main() started; early: the signal "
              "came while Python was still importing, before main() (SIGINT: Python's KeyboardInterrupt traceback; "
              "SIGTERM: its default action, no line); orphans: processes of the killed group alive 2 s after "
              "it exited; message: last line says what was saved (true count) and how to resume (SIGINT/SIGTERM); "
              "path: runs whose solver path (Ipopt iterations, warm_start) differs from the reference's, apart "
              "from the results: the first day planned after a resume starts cold"]
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--quick", action="store_true", help="season --quick only, 3 kill points (about a minute)")
    p.add_argument("--kills", type=int, default=None, help="kill points per target (default 10; --quick 3)")
    p.add_argument("--seed", type=int, default=0, help="seed of the kill delays (default 0)")
    p.add_argument("--targets", default=None,
                   help="comma-separated of " + ", ".join(TARGETS) + " (default season,closed_loop; --quick "
                   "season_quick)")
    p.add_argument("--closed-loop-budget-s", type=float, default=600.0,
                   help="closed_loop: stop adding kill points after this wall time [s] (default 600)")
    p.add_argument("--out", type=Path, default=Path("results/reliability"), help="default results/reliability/")
    p.add_argument("--keep", action="store_true", help="keep the run folders (under OUT/runs_*)")
    p.add_argument("--no-snapshot", action="store_true",
                   help="run the package in place (default: on a copy made at the start, see snapshot())")
    a = p.parse_args(argv)
    targets = (a.targets or ("season_quick" if a.quick else "season,closed_loop")).split(",")
    bad = [t for t in targets if t not in TARGETS]
    if bad:
        p.error(f"unknown targets {bad}; known: {', '.join(TARGETS)}")
    kills = a.kills or (3 if a.quick else 10)
    tag = "quick" if a.quick else "full"
    work = a.out / f"runs_{tag}"
    if work.exists():
        shutil.rmtree(work)
    t = time.perf_counter()
    work.mkdir(parents=True)
    source = None if a.no_snapshot else snapshot(work / "src")
    results = []
    for name in targets:
        results.append(run_target(name, work / name, kills=kills, seed=a.seed,
                                  budget_s=a.closed_loop_budget_s if name == "closed_loop" else None))
    doc = {"quick": a.quick, "kills_per_target": kills, "seed": a.seed, "tolerance": TOL,
           "wall_s": time.perf_counter() - t, "tescharge": tescharge_command(), "source": source,
           "results": results}
    doc["passed"] = all(r["baseline"]["equal"] and all(
        s["days_lost"] == 0 and s["duplicated"] == 0 and s["all_equal"] and s["tracebacks"] == 0
        and s["orphans"] == 0 and s["hung"] == 0 and s["messages_wrong"] == 0 for s in r["by_signal"])
        for r in results)
    a.out.mkdir(parents=True, exist_ok=True)
    path = a.out / f"reliability{'_quick' if a.quick else ''}.json"
    path.write_text(json.dumps(doc, indent=1, default=str) + "\n")
    print(table_text(results))
    print(f"\nwrote {path} (wall time {doc['wall_s']:.0f} s); passed: {doc['passed']}")
    if not a.keep:
        shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Per-day results that survive a kill: one JSON file per (strategy, day), written atomically.

A season study runs day after day for hours; a killed run must resume where it stopped
without redoing finished days and without trusting a half-written file. Each record is
written to a temporary file in the same folder and moved into place with
:func:`os.replace`, which is atomic on POSIX and Windows: a reader sees the old file or
the new one, never a mix. A file that cannot be read back (truncated by a full disk, or
edited by hand) is reported by name and treated as missing, so the day is done again.

Layout: ``<directory>/<strategy>/<YYYY-MM-DD>.json``, each holding
``{"strategy": ..., "date": ..., "saved_utc": ..., "record": {...}}``.
"""
from __future__ import annotations

import json
import logging
import os
import re
import tempfile
import traceback
from collections.abc import Callable, Iterable
from datetime import UTC, date, datetime
from pathlib import Path

import pandas as pd

from ..errors import InputError, InputTypeError, TeschargeError
from ..reporting import json_ready

log = logging.getLogger("tescharge.studies.store")

_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.+-]*$")
KEY_FIELDS = ("strategy", "date")
"""Columns of :meth:`DayStore.records` that form the key."""


class _UnreadableRecordError(ValueError):
    """A record file that does not hold a record of its key."""


def _as_date(d) -> date:
    if isinstance(d, date) and not isinstance(d, datetime):
        return d
    return pd.Timestamp(d).date()


class DayStore:
    """One JSON file per (strategy, day) under ``directory``.

    Parameters
    ----------
    directory : path
        Folder of the store; created when missing.

    Attributes
    ----------
    corrupt : set of Path
        Files found unreadable so far (each also logged as a warning); they count as
        missing and are replaced by the next :meth:`put`.
    """

    def __init__(self, directory):
        self.directory = Path(directory)
        self.directory.mkdir(parents=True, exist_ok=True)
        self.corrupt: set[Path] = set()

    def __repr__(self) -> str:
        return f"DayStore({str(self.directory)!r})"

    # -- paths -------------------------------------------------------------------------------
    def path(self, strategy: str, day) -> Path:
        """The file of one record."""
        if not isinstance(strategy, str) or not _NAME.match(strategy):
            raise InputError(f"strategy name {strategy!r} must be letters, digits and _ . + - "
                             "(it names a folder)")
        return self.directory / strategy / f"{_as_date(day).isoformat()}.json"

    def strategies(self) -> list[str]:
        """Strategies with a folder in the store, sorted."""
        return sorted(p.name for p in self.directory.iterdir() if p.is_dir() and _NAME.match(p.name))

    # -- reading -----------------------------------------------------------------------------
    def _read(self, path: Path, strategy: str, day: date) -> dict | None:
        try:
            text = path.read_text(encoding="utf-8")
        except FileNotFoundError:
            return None
        try:
            doc = json.loads(text)
            if not isinstance(doc, dict) or not isinstance(doc.get("record"), dict):
                raise _UnreadableRecordError("no record object")
            if doc.get("strategy") != strategy or doc.get("date") != day.isoformat():
                raise _UnreadableRecordError(f"key ({doc.get('strategy')!r}, {doc.get('date')!r}) does not match its name")
        except (ValueError, UnicodeDecodeError) as exc:
            if path not in self.corrupt:
                log.warning("unreadable record %s (%s): treated as missing, it will be redone", path, exc)
            self.corrupt.add(path)
            return None
        self.corrupt.discard(path)
        return doc["record"]

    def get(self, strategy: str, day) -> dict | None:
        """The record of one day, or ``None`` if it is missing or unreadable."""
        d = _as_date(day)
        return self._read(self.path(strategy, d), strategy, d)

    def has(self, strategy: str, day) -> bool:
        """Whether a readable record exists (a corrupted file does not count)."""
        return self.get(strategy, day) is not None

    def missing(self, strategy: str, dates: Iterable, *, include_failed: bool = False) -> list[date]:
        """The days of ``dates`` without a readable record, in the given order, each once.

        With ``include_failed`` also the days whose record has ``status == "failed"``.
        """
        out, seen = [], set()
        for day in dates:
            d = _as_date(day)
            if d in seen:
                continue
            seen.add(d)
            rec = self.get(strategy, d)
            if rec is None or (include_failed and rec.get("status") == "failed"):
                out.append(d)
        return out

    def records(self, strategy: str | None = None) -> pd.DataFrame:
        """Every readable record (of one strategy, or all), one row per key.

        Returns
        -------
        DataFrame
            Columns ``strategy``, ``date`` (datetime.date) and the records' fields
            (``null`` read back as NaN/None), sorted by strategy then date.
        """
        names = [strategy] if strategy is not None else self.strategies()
        rows = []
        for s in names:
            folder = self.directory / s
            if not folder.is_dir():
                continue
            for p in sorted(folder.glob("*.json")):
                try:
                    d = date.fromisoformat(p.stem)
                except ValueError:
                    continue
                rec = self._read(p, s, d)
                if rec is not None:
                    rows.append({**{k: v for k, v in rec.items() if k not in KEY_FIELDS},
                                 "strategy": s, "date": d})
        if not rows:
            return pd.DataFrame(columns=list(KEY_FIELDS))
        frame = pd.DataFrame(rows)
        frame = frame[list(KEY_FIELDS) + [c for c in frame.columns if c not in KEY_FIELDS]]
        return frame.sort_values(list(KEY_FIELDS), kind="stable").reset_index(drop=True)

    # -- writing -----------------------------------------------------------------------------
    def put(self, strategy: str, day, record: dict) -> Path:
        """Write one record atomically (replacing any earlier one) and return its path.

        Raises
        ------
        TypeError
            A value that has no JSON form (see :func:`tescharge.reporting.json_ready`, strict).
        ValueError
            ``record`` names a different ``strategy`` or ``date`` than its key.
        """
        d = _as_date(day)
        path = self.path(strategy, d)
        if not isinstance(record, dict):
            raise InputTypeError(f"a record is a dict, not {type(record).__name__}")
        body = json_ready(record, strict=True)
        for k, v in (("strategy", strategy), ("date", d.isoformat())):
            if k in body and body[k] != v:
                raise InputError(f"record field {k}={body[k]!r} contradicts its key {v!r}")
        doc = {"strategy": strategy, "date": d.isoformat(),
               "saved_utc": datetime.now(UTC).isoformat(timespec="seconds"), "record": body}
        text = json.dumps(doc, allow_nan=False, indent=1, sort_keys=True)
        write_atomic(path, text.encode("utf-8"))
        self.corrupt.discard(path)
        return path


def complete_days(directory, strategies: Iterable[str], days: Iterable) -> int:
    """How many of ``days`` have a readable record of every one of ``strategies`` in the store at ``directory``
    (0 when it does not exist; nothing is created). What an interrupted run has saved."""
    directory = Path(directory)
    strategies = list(strategies)
    if not directory.is_dir() or not strategies:
        return 0
    store = DayStore.__new__(DayStore)  # read only: DayStore() would create the folder
    store.directory, store.corrupt = directory, set()
    return sum(all(store.has(s, d) for s in strategies) for d in dict.fromkeys(_as_date(d) for d in days))


def write_atomic(path: Path, data: bytes) -> None:
    """Write ``data`` to a temporary file beside ``path``, flush it to disk and move it into place
    (:func:`os.replace`): a reader sees the old file or the new one, never a mix."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def run_days(store: DayStore, strategy: str, dates: Iterable, fn: Callable[[date], dict], *,
             progress: bool = False, retry_failed: bool = False) -> dict:
    """Compute ``fn(day)`` for the days the store lacks, storing each as soon as it is done.

    Parameters
    ----------
    store : DayStore
    strategy : str
        Key of the records.
    dates : iterable of date-like
        The days wanted; those already stored are skipped.
    fn : callable
        ``fn(day: datetime.date) -> dict``, one day's record. A record without ``status``
        is stored with ``status="ok"``. An exception (not ``KeyboardInterrupt``) is
        stored as ``{"status": "failed", "message": "<Type>: <text>", "traceback": ...}``
        and the loop goes on.
    progress : bool
        Show a tqdm bar over the days to compute.
    retry_failed : bool
        Also redo the days whose stored record failed.

    Returns
    -------
    dict
        ``computed`` (days done now, successfully), ``failed`` (days that failed now) and
        ``skipped`` (days already in the store), each a list of dates.
    """
    wanted = list(dict.fromkeys(_as_date(d) for d in dates))
    todo = store.missing(strategy, wanted, include_failed=retry_failed)
    todo_set = set(todo)
    result = {"computed": [], "failed": [], "skipped": [d for d in wanted if d not in todo_set]}
    bar = None
    if progress:
        from ..progress import bar as progress_bar

        bar = progress_bar(len(todo), strategy)
    try:
        for d in todo:
            try:
                rec = fn(d)
                if not isinstance(rec, dict):
                    raise InputTypeError(f"fn returned {type(rec).__name__}, not a dict")
                rec = {"status": "ok", **rec}
            except Exception as exc:  # noqa: BLE001 - one failed day must not stop the season
                log.warning("%s %s failed: %s: %s", strategy, d.isoformat(), type(exc).__name__, exc)
                rec = {"status": "failed", "message": f"{type(exc).__name__}: {exc}",
                       "traceback": "".join(traceback.format_exception(exc)[-3:])}
            try:
                store.put(strategy, d, rec)
            except (TypeError, ValueError) as exc:  # a record with no JSON form
                log.warning("%s %s: record not storable: %s", strategy, d.isoformat(), exc)
                rec = {"status": "failed", "message": f"record not storable: {type(exc).__name__}: {exc}"}
                store.put(strategy, d, rec)
            (result["failed"] if rec.get("status") == "failed" else result["computed"]).append(d)
            if bar is not None:
                bar.update(1)
                bar.set_postfix(failed=len(result["failed"]))
    finally:
        if bar is not None:
            bar.close()
    return result


class FolderBusyError(TeschargeError):
    """Another run is writing to the same output folder."""


class exclusive_folder:
    """Hold ``<folder>/.lock`` (an exclusive ``flock``) while a study writes the folder.

    A second run into the same folder is refused at once with :class:`FolderBusyError`, naming the folder
    and the process that holds it, instead of both mixing their summaries. The lock goes with the process
    (a killed run leaves no stale lock). Where ``fcntl`` does not exist (not POSIX) nothing is locked.
    """

    def __init__(self, folder):
        self.path = Path(folder) / ".lock"
        self._fh = None

    def __enter__(self):
        try:
            import fcntl
        except ImportError:  # pragma: no cover - not POSIX
            return self
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fh = open(self.path, "a+")  # noqa: SIM115 - held for the duration of the run
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            fh.seek(0)
            holder = fh.read().strip() or "another process"
            fh.close()
            raise FolderBusyError(f"{self.path.parent} is being written by {holder}: wait for that run to finish, "
                                  f"or give this one another output folder") from None
        fh.seek(0)
        fh.truncate()
        fh.write(f"process {os.getpid()}")
        fh.flush()
        self._fh = fh
        return self

    def __exit__(self, *exc):
        if self._fh is not None:
            self._fh.close()  # closing releases the lock
            self._fh = None
        return False

"""Worker processes that die with their parent and leave interrupts to it.

The studies run days in process pools. Two things must hold for a run that is stopped:

* a worker never outlives the run: killed with ``kill -9``, the main process cannot shut its pool
  down, so each worker watches its parent (:func:`init_worker`: a daemon thread that ends the
  worker within about a second once the parent is gone);
* an interrupt (Ctrl-C sends SIGINT to the whole process group; the CLI handles ``kill PID``'s SIGTERM
  to the main process the same way) is the main process's to handle: workers ignore SIGINT, so no solve is cut short inside a worker and recorded as that day's answer.
  The main process stops the pool (:func:`stop_pool`): the day a worker was on is not recorded, and
  every finished day is, so the same command resumes.
"""
from __future__ import annotations

import os
import signal
import threading
import time

WATCH_S = 0.5
"""How often a worker checks that its parent is alive [s]."""


def _watch(parent_pid: int) -> None:
    while True:
        if os.getppid() != parent_pid:
            os._exit(1)  # the parent is gone: nothing will collect this worker's results
        time.sleep(WATCH_S)


def init_worker(parent_pid: int) -> None:
    """Process-pool initializer: ignore SIGINT, end on SIGTERM (:func:`stop_pool`'s signal, whatever handler a
    forked worker inherited from its parent: the CLI turns SIGTERM into an interrupt, which a worker would
    ignore), and exit as soon as ``parent_pid`` is no longer the parent."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    threading.Thread(target=_watch, args=(int(parent_pid),), daemon=True, name="parent-watch").start()


def pool_kwargs() -> dict:
    """``initializer``/``initargs`` for a :class:`concurrent.futures.ProcessPoolExecutor` of this process."""
    return {"initializer": init_worker, "initargs": (os.getpid(),)}


def stop_pool(pool, timeout_s: float = 10.0) -> None:
    """Cancel what has not started, end the running workers now (on an interrupt of the main process) and wait
    (at most ``timeout_s``) for the pool's manager thread to wind down: left running, it closes its wake-up pipe
    while the interpreter's exit hook writes to it (``OSError: [Errno 9] Bad file descriptor``, printed with a
    traceback after the interrupt line)."""
    procs = list((getattr(pool, "_processes", None) or {}).values())  # before shutdown forgets them
    manager = getattr(pool, "_executor_manager_thread", None)
    for proc in procs:
        if proc.is_alive():
            proc.terminate()
    pool.shutdown(wait=False, cancel_futures=True)
    if manager is not None and manager.is_alive():
        manager.join(timeout_s)

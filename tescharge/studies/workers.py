"""The studies' parallel runs: one executor, and worker processes that die with their parent and leave
interrupts to it.

:class:`Executor` is the one interface the season, the closed loop and the sensitivity study run tasks through: in
this process, in a local process pool, or on a Dask cluster (whose client speaks :mod:`concurrent.futures` too).
Two things must hold for a run that is stopped:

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


class Executor:
    """The studies' one way to run tasks in parallel: in this process, in local worker processes, or on a Dask
    cluster, all through the :mod:`concurrent.futures` interface (Dask's through ``Client.get_executor``).

    Use it as a context manager; :meth:`map` may be called several times while it is open (a Dask cluster is
    started once).

    Parameters
    ----------
    workers : int
        Worker processes; 1 runs the tasks here, in order.
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://HOST:PORT``): the tasks go to its cluster.
    dask : bool
        Start a local Dask cluster of ``workers`` single-threaded processes instead of a process pool.
    spawn : bool
        Start pool processes from a fresh interpreter (``"spawn"``) rather than the platform's default; a
        worker then inherits no state of this process (caches, open solvers).
    """

    def __init__(self, workers: int = 1, *, scheduler: str | None = None, dask: bool = False, spawn: bool = False):
        from ..errors import InputError

        if int(workers) < 1:
            raise InputError(f"Executor: workers must be >= 1, got {workers}")
        if scheduler and dask:
            raise InputError("Executor: give a scheduler or a local Dask cluster (dask=True), not both")
        self.workers, self.scheduler, self.dask, self.spawn = int(workers), scheduler, bool(dask), bool(spawn)
        self._pool = self._client = self._cluster = None

    @property
    def name(self) -> str:
        """What runs the tasks, in words."""
        if self.scheduler:
            return f"dask scheduler {self.scheduler}"
        if self.dask:
            return f"dask LocalCluster ({self.workers} processes x 1 thread)"
        if self.workers > 1:
            return f"{self.workers} local processes"
        return "in-process"

    def __enter__(self):
        if self.scheduler or self.dask:
            from distributed import Client, LocalCluster

            if self.dask:
                self._cluster = LocalCluster(n_workers=self.workers, threads_per_worker=1, processes=True,
                                             dashboard_address=None)
            self._client = Client(self.scheduler or self._cluster)
            self._pool = self._client.get_executor(pure=False)
        elif self.workers > 1:
            import multiprocessing as mp
            from concurrent.futures import ProcessPoolExecutor

            ctx = mp.get_context("spawn") if self.spawn else None
            self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=ctx, **pool_kwargs())
        return self

    def __exit__(self, *exc):
        if self._client is not None:
            self._client.close()
            if self._cluster is not None:
                self._cluster.close()
        elif self._pool is not None:
            self._pool.shutdown(wait=True)
        self._pool = self._client = self._cluster = None
        return False

    def map(self, fn, tasks, *, on_result=None, poll=None, desc: str | None = None) -> list:
        """``[fn(*t) for t in tasks]``, in task order, wherever the executor runs them.

        Parameters
        ----------
        fn : callable
            A module-level function (worker processes import it by name).
        tasks : iterable of tuples
            Each task's positional arguments.
        on_result : callable, optional
            ``on_result(i, value)`` in this process as task ``i`` finishes (to keep a result the moment it exists).
        poll : callable, optional
            Called about every 0.5 s while the tasks run elsewhere (e.g. to update a progress bar).
        desc : str, optional
            Show a progress bar over the tasks with this label.

        An interrupt (``KeyboardInterrupt``) stops a local process pool at once (:func:`stop_pool`): finished
        results have gone through ``on_result``, the running tasks are dropped, and the interrupt is raised again.
        """
        from concurrent.futures import FIRST_COMPLETED, wait

        from tqdm.auto import tqdm

        tasks = [tuple(t) for t in tasks]
        out = [None] * len(tasks)
        bar = tqdm(total=len(tasks), desc=desc, unit="task", disable=None if desc else True, leave=False)
        try:
            if self._pool is None:
                for i, t in enumerate(tasks):
                    out[i] = fn(*t)
                    if on_result is not None:
                        on_result(i, out[i])
                    bar.update()
                return out
            futures = {self._pool.submit(fn, *t): i for i, t in enumerate(tasks)}
            pending = set(futures)
            try:
                while pending:
                    done, pending = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
                    for f in done:
                        i = futures[f]
                        out[i] = f.result()
                        if on_result is not None:
                            on_result(i, out[i])
                        bar.update()
                    if poll is not None:
                        poll()
            except KeyboardInterrupt:
                if self._client is None:
                    stop_pool(self._pool)
                    self._pool = None
                raise
            return out
        finally:
            bar.close()

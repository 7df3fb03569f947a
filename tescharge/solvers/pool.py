"""Many days at once: :func:`solve_days` solves a sequence of days in order, each warm-started from the previous
optimal one, split over forked worker processes.

The days are cut into ``workers`` contiguous runs. This process solves the first day (which builds the problem,
its solver and its compiled functions) and then the rest of the first run; each other run is solved at the same
time by a process forked from this one, so it inherits the built problems (nothing is rebuilt or recompiled), and
sends its Results back. The warm start restarts at each later run's first day, so those runs' answers agree with
the serial ones to Ipopt's tolerance, not bit for bit. Where ``fork`` is not available (Windows, macOS' default),
or with ``workers=1``, the days are solved here, in order.
"""
from __future__ import annotations

import multiprocessing as mp
import os
import signal

import numpy as np

from ..errors import InputError
from .result import Result

_JOB: dict = {}
"""The job the forked workers read (set just before the pool forks; the profiles are never pickled)."""


def default_workers() -> int:
    """The cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def _warm_source(res: Result, kwargs) -> Result | None:
    """``res`` when it can warm-start the next day (an optimal answer of the method asked for), else None."""
    return res if res.status == "optimal" and res.method == kwargs.get("method", "ipopt") else None


def _run(days, profiles, kwargs, warm: bool, last: Result | None = None) -> list[Result]:
    from . import solve

    out = []
    for i in days:
        res = solve(profiles[i], warm_start=last if warm else None, **kwargs)
        if _warm_source(res, kwargs) is not None:
            last = res
        out.append(res)
    return out


def _worker_init() -> None:  # pragma: no cover - runs in the forked worker
    signal.signal(signal.SIGINT, signal.SIG_IGN)   # the parent answers an interrupt and stops the pool
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # a worker ends when the pool terminates it


def _worker(days) -> list[Result]:  # pragma: no cover - runs in the forked worker
    return _run(days, _JOB["profiles"], _JOB["kwargs"], _JOB["warm"])


def solve_days(profiles, *, mode: str = "fixed", method: str = "ipopt", warm: bool = True, workers: int | None = None,
               **kwargs) -> list[Result]:
    """Solve ``profiles`` (a sequence of days, in date order) and return one Result per day, in the same order.

    Parameters
    ----------
    profiles : sequence of DayProfiles
    mode, method : str
        As :func:`tescharge.solvers.solve`.
    warm : bool
        Warm-start each day from the previous optimal Result of its run (NLP methods).
    workers : int, optional
        Processes; default :func:`default_workers`, never more than half the days (a run of one day has no warm
        start). 1: solved here.
    **kwargs
        Passed to :func:`tescharge.solvers.solve` (``settings``, ``backoffs``, ``fallback``, options).
    """
    profiles = list(profiles)
    if "warm_start" in kwargs:
        raise InputError("solve_days: the warm starts are its own (warm=True/False)")
    kwargs = {**kwargs, "mode": mode, "method": method}
    n = len(profiles)
    if n == 0:
        return []
    workers = default_workers() if workers is None else int(workers)
    if workers < 1:
        raise InputError(f"solve_days: workers must be >= 1, got {workers}")
    workers = min(workers, max(1, n // 2))
    if workers == 1 or "fork" not in mp.get_all_start_methods():
        return _run(range(n), profiles, kwargs, warm)
    # the first day here: it builds the problem (and starts its compiled functions), which every worker inherits
    first_res = _run([0], profiles, kwargs, False)[0]
    from .build import nlp_solver
    from .verify import scenarios_of

    first = scenarios_of(profiles[0])[0]
    if method in ("ipopt", "sqpmethod"):
        from ..formulation.problem import problem_for

        prob = problem_for(mode, first.n_steps, first.step_s, first.models, n_scenarios=len(scenarios_of(profiles[0])),
                           solver=method, solver_options=kwargs.get("solver_options"))
        nlp_solver(prob).compiled(wait=False)
    chunks = [list(c) for c in np.array_split(np.arange(n), workers) if len(c)]
    _JOB.update(profiles=profiles, kwargs=kwargs, warm=warm)
    ctx = mp.get_context("fork")
    try:
        with ctx.Pool(len(chunks) - 1, initializer=_worker_init) as pool:
            try:
                later = pool.map_async(_worker, chunks[1:])
                own = _run(chunks[0][1:], profiles, kwargs, warm, last=_warm_source(first_res, kwargs))  # the first run, here, meanwhile
                parts = later.get()
            except KeyboardInterrupt:
                pool.terminate()
                raise
    finally:
        _JOB.clear()
    return [first_res, *own, *(r for part in parts for r in part)]

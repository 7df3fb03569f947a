"""Pool workers die with their parent (kill -9) and leave an interrupt to it (SIGINT to the process group)."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

SCRIPT = textwrap.dedent("""
    import os
    import sys
    import time

    from tescharge.studies.workers import Executor


    def task(folder):
        open(os.path.join(folder, str(os.getpid())), "w").close()
        time.sleep(120)


    if __name__ == "__main__":
        try:
            with Executor(2, spawn=True) as ex:  # the studies' executor, as the season runs it
                ex.map(task, [(sys.argv[1],)] * 2)
        except KeyboardInterrupt:
            print("interrupted", flush=True)
            sys.exit(130)
""")


def _square_plus(x, y):
    return x * x + y


@pytest.mark.parametrize("kw", [{}, {"workers": 2}, {"workers": 2, "spawn": True}])
def test_executor_returns_results_in_task_order(kw):
    from tescharge.studies.workers import Executor

    tasks = [(i, 10 * i) for i in range(7)]
    seen = []
    with Executor(**kw) as ex:
        got = ex.map(_square_plus, tasks, on_result=lambda i, v: seen.append((i, v)))
        again = ex.map(_square_plus, tasks[:2])  # the executor serves several maps while it is open
    want = [x * x + y for x, y in tasks]
    assert got == want and again == want[:2]
    assert sorted(seen) == list(enumerate(want))  # every result reached on_result once, with its task's index


def test_executor_refuses_bad_arguments():
    from tescharge.errors import InputError
    from tescharge.studies.workers import Executor

    with pytest.raises(InputError, match="workers must be >= 1"):
        Executor(0)
    with pytest.raises(InputError, match="not both"):
        Executor(2, scheduler="tcp://127.0.0.1:8786", dask=True)
    assert Executor().name == "in-process" and Executor(3).name == "3 local processes"


def _alive(pid: int) -> bool:
    status = Path(f"/proc/{pid}/status")
    if status.exists():  # a zombie (reparented, not yet reaped) has finished
        return "State:\tZ" not in status.read_text()
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def _start(tmp_path):
    script = tmp_path / "pool.py"
    script.write_text(SCRIPT)
    marks = tmp_path / "pids"
    marks.mkdir()
    proc = subprocess.Popen([sys.executable, str(script), str(marks)], start_new_session=True,
                            stdout=subprocess.PIPE, text=True)
    t = time.time()
    while len(list(marks.iterdir())) < 2:
        if time.time() - t > 60 or proc.poll() is not None:
            proc.kill()
            pytest.fail("the pool's workers did not start")
        time.sleep(0.1)
    return proc, [int(p.name) for p in marks.iterdir()]


def _gone(pids, within_s=10.0) -> bool:
    t = time.time()
    while time.time() - t < within_s:
        if not any(_alive(p) for p in pids):
            return True
        time.sleep(0.1)
    return False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="signals and /proc as on Linux")
def test_workers_die_when_their_parent_is_killed(tmp_path):
    proc, workers = _start(tmp_path)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=10)
    try:
        assert _gone(workers), "workers outlived their killed parent"
    finally:
        for p in workers:
            if _alive(p):
                os.kill(p, signal.SIGKILL)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="signals and /proc as on Linux")
def test_an_interrupt_of_the_process_group_is_the_parents_to_handle(tmp_path):
    proc, workers = _start(tmp_path)
    os.killpg(proc.pid, signal.SIGINT)  # what Ctrl-C in a terminal does
    out, _ = proc.communicate(timeout=30)
    assert proc.returncode == 130 and "interrupted" in out
    assert _gone(workers), "the pool's workers were not stopped"


def test_an_interrupted_solve_is_an_interrupt_not_a_plan(submodels):
    """Ctrl-C while Ipopt runs: CasADi stops the solver (``NonIpopt_Exception_Thrown``) and the fallback would have
    answered the day; the interrupt is raised instead, so no record is written for it."""
    import threading

    from tescharge.formulation import day_profiles
    from tescharge.formulation.problem import DayAheadProblem
    from tescharge.planning.datasets import emulated_season
    from tescharge.solvers import solve
    from tescharge.solvers.build import configure_solver
    from tescharge.surrogates.data import bas_view, select_days

    p = day_profiles(submodels, select_days(bas_view(emulated_season()), "2025-08-22", "2025-08-22")).resample(960)
    # interpreted, a solve of about a second here: the interrupt lands in it however fast the compiled one is
    prob = DayAheadProblem("shaping", p.n_steps, p.step_s, submodels, coil_form="bspline")
    configure_solver(prob, use_jit=False)
    solve(p, prob, mode="shaping")  # built once, so that the interrupt lands in the solve itself
    timer = threading.Timer(0.2, lambda: os.kill(os.getpid(), signal.SIGINT))
    timer.start()
    returned = []
    try:
        with pytest.raises(KeyboardInterrupt):
            returned.append(solve(p, prob, mode="shaping", x0="midpoint", fallback="bisection"))
            time.sleep(5.0)  # the interrupt lands here if the solve finished before it
    finally:
        timer.cancel()
    assert not returned, "the solve returned a result although it was interrupted (or finished before 0.2 s)"


FORK_SCRIPT = textwrap.dedent("""
    import multiprocessing as mp
    import os
    import signal
    import sys
    import time
    from concurrent.futures import ProcessPoolExecutor

    from tescharge.studies.workers import pool_kwargs, stop_pool


    def task(folder):
        open(os.path.join(folder, str(os.getpid())), "w").close()
        time.sleep(120)


    if __name__ == "__main__":
        # the CLI handles SIGTERM as an interrupt; a forked worker inherits that handler
        signal.signal(signal.SIGTERM, lambda signum, frame: signal.raise_signal(signal.SIGINT))
        pool = ProcessPoolExecutor(2, mp_context=mp.get_context("fork"), **pool_kwargs())
        futs = [pool.submit(task, sys.argv[1]) for _ in range(2)]
        while len(os.listdir(sys.argv[1])) < 2:
            time.sleep(0.05)
        stop_pool(pool)
        print("stopped", flush=True)
        time.sleep(120)  # the parent lives on: the workers must not wait for it
""")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="signals and /proc as on Linux")
def test_stopped_forked_workers_end_even_if_their_parent_handles_sigterm(tmp_path):
    """stop_pool ends workers with SIGTERM; a worker forked from a process that handles SIGTERM (the CLI turns it
    into an interrupt, which workers ignore) must still end at once, not when its task or its parent does."""
    script = tmp_path / "fork_pool.py"
    script.write_text(FORK_SCRIPT)
    marks = tmp_path / "pids"
    marks.mkdir()
    proc = subprocess.Popen([sys.executable, str(script), str(marks)], start_new_session=True,
                            stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "stopped"
        workers = [int(p.name) for p in marks.iterdir()]
        assert len(workers) == 2
        assert _gone(workers, within_s=5.0), "stopped workers are still running"
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)


STOP_SCRIPT = textwrap.dedent("""
    import multiprocessing as mp
    import os
    import sys
    import time
    from concurrent.futures import ProcessPoolExecutor

    from tescharge.studies.workers import pool_kwargs, stop_pool


    def task(folder):
        open(os.path.join(folder, str(os.getpid())), "w").close()
        time.sleep(120)


    if __name__ == "__main__":
        with ProcessPoolExecutor(2, mp_context=mp.get_context("spawn"), **pool_kwargs()) as pool:
            futs = [pool.submit(task, sys.argv[1]) for _ in range(2)]
            while len(os.listdir(sys.argv[1])) < 2:
                time.sleep(0.05)
            manager = pool._executor_manager_thread
            stop_pool(pool)
            print("manager alive:", manager.is_alive(), flush=True)
""")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="signals and /proc as on Linux")
def test_a_stopped_pool_is_wound_down_before_the_interpreter_exits(tmp_path):
    """stop_pool returns once the pool's manager thread has ended: left running, it closed its wake-up pipe while
    the interpreter's exit hook wrote to it, and the interrupted season printed 'Exception ignored ... OSError:
    [Errno 9] Bad file descriptor' with a traceback after its interrupt line."""
    script = tmp_path / "stop_pool.py"
    script.write_text(STOP_SCRIPT)
    marks = tmp_path / "pids"
    marks.mkdir()
    proc = subprocess.run([sys.executable, str(script), str(marks)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "manager alive: False" in proc.stdout
    assert "Traceback" not in proc.stderr and "Exception ignored" not in proc.stderr, proc.stderr

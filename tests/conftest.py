"""Shared fixtures: emulations on the real default weather, the calibrated submodels and the experiment scripts'
quick runs, each made once per test session."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pytest

from tescharge.emulator import emulate
from tescharge.weather import load_weather


def _weather(start, end):
    return load_weather("seoul-tmyx", step_min=1, start=start, end=end)


@pytest.fixture(scope="session")
def week_weather():
    """One July week plus one spin-up day, 1-min, Seoul TMYx."""
    return _weather("2025-07-20", "2025-07-27")


@pytest.fixture(scope="session")
def week(week_weather):
    """Emulation of that week (conventional 6 C charge) with its 1-min trace."""
    return emulate(week_weather, 6.0, spinup_days=1, keep_trace=True, seed=3)


@pytest.fixture(scope="session")
def season():
    """July-August (the paper's 62-day window) with a week of spin-up and the trace."""
    return emulate(_weather("2025-06-24", "2025-08-31"), 6.0, spinup_days=7, keep_trace=True, seed=0)


@pytest.fixture(scope="session")
def season_bas():
    """The cached emulated July-September BAS view (conventional 6 °C charging, seed 0)."""
    from tescharge.planning.datasets import emulated_season
    from tescharge.surrogates.data import bas_view

    return bas_view(emulated_season())


@pytest.fixture(scope="session")
def submodels():
    """The calibrated submodels (B-spline coil form): ``$TESCHARGE_MODELS_DIR`` when set, else the
    on-disk calibration cache (fitted on first use, about 15 s)."""
    import os

    from tescharge.formulation import Submodels
    from tescharge.planning.calibration import calibrated_submodels

    path = os.environ.get("TESCHARGE_MODELS_DIR")
    if path:
        return Submodels.load(path, coil_form="bspline")
    return calibrated_submodels(coil_form="bspline")


@pytest.fixture(autouse=True)
def _signal_handlers_restored(request):
    """Each test starts with Python's default SIGINT and SIGTERM handlers, whatever ran before it (a command's
    own handler, a pool initializer's SIG_IGN): the interrupt tests rely on the defaults. A test that leaves
    others installed is named in ``$TESCHARGE_SIGNAL_LOG`` when that is set."""
    import os
    import signal

    defaults = {signal.SIGINT: signal.default_int_handler, signal.SIGTERM: signal.SIG_DFL}
    log = os.environ.get("TESCHARGE_SIGNAL_LOG")

    def reset(when: str) -> None:
        for s, h in defaults.items():
            if signal.getsignal(s) is not h:
                if log:
                    with open(log, "a") as f:
                        f.write(f"{when} {request.node.nodeid}: {signal.Signals(s).name} was {signal.getsignal(s)!r}\n")
                signal.signal(s, h)

    reset("before")
    yield
    reset("after")


# ---------------------------------------------------------------------------------------------------------------
# the experiment scripts, each run once per session in its quick form
# ---------------------------------------------------------------------------------------------------------------
EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"
STUDY_FUNCTIONS = ("run", "run_report", "run_speed")
"""The study function a script's ``main`` calls (imported into the script's namespace); its return value is kept."""


@dataclass
class QuickRun:
    """One ``python experiments/<name>.py --quick --out <out>`` run, in this process."""

    name: str
    out: Path
    rc: int
    stdout: str
    returned: object
    """What the script's study function returned (None for a script without one)."""
    wall_s: float
    script: object
    """The script's module (its constants, e.g. reliability's ``SIGNALS``)."""


def _run_quick(name: str, out: Path, seed: Path | None = None) -> QuickRun:
    """Run the script's ``main``; ``seed``: a folder copied into ``out`` first (a run to resume from)."""
    import contextlib
    import importlib.util
    import io
    import logging
    import os
    import time

    if seed is not None:
        import shutil

        shutil.copytree(seed, out, dirs_exist_ok=True)
    spec = importlib.util.spec_from_file_location(f"experiment_{name}", EXPERIMENTS / f"{name}.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    returned = []
    for fname in STUDY_FUNCTIONS:
        fn = getattr(script, fname, None)
        if callable(fn):
            def recorder(*a, _fn=fn, **kw):
                value = _fn(*a, **kw)
                returned.append(value)
                return value

            setattr(script, fname, recorder)
    env, root = dict(os.environ), logging.getLogger()
    handlers, level = list(root.handlers), root.level
    buf = io.StringIO()
    t = time.perf_counter()
    try:
        with contextlib.redirect_stdout(buf):
            rc = script.main(["--quick", "--out", str(out)])
    finally:  # what a script sets for itself (solver_speed: TESCHARGE_JIT; logging.basicConfig) stays with it
        os.environ.clear()
        os.environ.update(env)
        root.handlers[:] = handlers
        root.setLevel(level)
    return QuickRun(name, out, rc, buf.getvalue(), returned[-1] if returned else None, time.perf_counter() - t,
                    script)


@pytest.fixture(scope="session")
def closed_loop_quick(tmp_path_factory):
    """The closed-loop study's quick run without the oracle (``run(out, quick=True, oracle=False)``): its plans,
    emulations and comparison, for test_closed_loop_study.py and as the folder the closed-loop script resumes."""
    from tescharge.studies import closed_loop_study as cls

    out = tmp_path_factory.mktemp("closed_loop_quick")
    return out, cls.run(out, quick=True, progress=False, oracle=False)


RESUMED_FROM = {"closed_loop": "closed_loop_quick"}
"""Scripts whose quick run starts on a copy of a session fixture's folder (the fixture's ``out``)."""


@pytest.fixture(scope="session")
def quick_experiment(tmp_path_factory, request):
    """``quick_experiment(name)``: the :class:`QuickRun` of ``experiments/<name>.py --quick`` into a fresh folder
    (for the scripts of :data:`RESUMED_FROM`, a copy of that fixture's folder), run on first use and shared by every
    test that asks for it (``tests/test_experiments.py`` and the study's own tests). A run that raised raises again
    for each test that asks for it."""
    runs: dict[str, QuickRun | BaseException] = {}

    def get(name: str) -> QuickRun:
        if name not in runs:
            try:
                seed = request.getfixturevalue(RESUMED_FROM[name])[0] if name in RESUMED_FROM else None
                runs[name] = _run_quick(name, tmp_path_factory.mktemp(f"quick_{name}"), seed)
            except BaseException as exc:  # noqa: BLE001 - kept, and raised for every test that uses the run
                if isinstance(exc, KeyboardInterrupt):
                    raise
                runs[name] = exc
        r = runs[name]
        if isinstance(r, BaseException):
            raise RuntimeError(f"experiments/{name}.py --quick raised {type(r).__name__}: {r}") from r
        return r

    return get

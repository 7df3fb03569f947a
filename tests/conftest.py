"""Shared fixtures: emulations on the real default weather, the calibrated submodels, a constructed day of
profiles and the experiment scripts' quick runs, each made once per test session."""
from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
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


# ---------------------------------------------------------------------------------------------------------------
# a constructed day: the calibrated submodels with made-up forecast arrays, no date of the emulated season
# ---------------------------------------------------------------------------------------------------------------
SYNTHETIC_DATE = "2030-07-17"
"""A Wednesday outside every emulated period: nothing about the constructed day comes from a calendar."""
SYNTHETIC_LOADS = {"coil": 1.0, "end": 0.7, "upper": 0.4, "infeasible": 1.5}
"""Load factors of :func:`synthetic_day` and the limit each day is meant to be bound by in the fixed mode (closed
form): the coil limit in the afternoon at an interior charge, the end-of-day outlet, the 13 °C upper bound, and no
charge >= 5 °C (the coil limit). :func:`synthetic_days` checks the kinds, not the values, which move with every
calibration."""


def synthetic_day(models, load: float = 1.0, *, date: str = SYNTHETIC_DATE):
    """A summer working day's base forecast built from formulas, for tests that need "a day" and not a date.

    120 five-minute operating steps from 08:00 (Asia/Seoul, as the BAS frames); the reference floor's sensible
    load ``load x (52 + 14 sin(pi (h - 8) / 10))`` kW (its peak at 13:00: 66 kW at ``load=1``, in the smooth
    coil limit's fitted duty range), its response to an outdoor bias 1.1 kW/K; the room held at 26.1 °C (0.1 K
    above the 26 °C setpoint, as the RC model's forecasts sit) at 60 % RH; outdoors 25 °C rising to 29 °C at
    15:00 at 62 % RH, 99.5 kPa; the tank-load model's latent regressor from that outdoor air. Only the
    submodels (``models``) are calibrated: no emulated day is read.
    """
    from tescharge import psychrometrics as psy
    from tescharge.formulation.profiles import DayProfiles

    n = 120
    times = pd.date_range(f"{date} 08:00", periods=n, freq="5min", tz="Asia/Seoul")
    hour = 8.0 + (np.arange(n) + 0.5) / 12.0  # step midpoints [h]
    p_pa = np.full(n, 99_500.0)
    t_oa = 25.0 + 4.0 * np.sin(np.pi * (hour - 8.0) / 14.0)
    w_oa = psy.humidity_ratio(t_oa, 62.0, p_pa)
    latent = models.tank_load.latent_kw(w_oa, p_pa) if models.tank_load is not None else np.zeros(n)
    return DayProfiles(times, 300.0, q_req_kw=load * (52.0 + 14.0 * np.sin(np.pi * (hour - 8.0) / 10.0)),
                       dq_dbias_kw_k=np.full(n, 1.1), t_room_c=np.full(n, 26.1), dt_room_dbias=np.full(n, 0.002),
                       w_room=psy.humidity_ratio(np.full(n, 26.1), 60.0, p_pa), p_pa=p_pa, t_set_c=np.full(n, 26.0),
                       t_oa_c=t_oa, w_oa=w_oa, oa_latent_kw=latent, models=models)


@pytest.fixture(scope="session")
def make_day(submodels):
    """``make_day(load=1.0)``: :func:`synthetic_day` with the session's calibrated submodels."""
    return functools.partial(synthetic_day, submodels)


@pytest.fixture(scope="session")
def synthetic_days(make_day):
    """The constructed days of :data:`SYNTHETIC_LOADS` by the limit that binds them, checked to be so (a
    calibration that moves a day to another limit fails here, by name, rather than in the tests that use it)."""
    from tescharge.formulation import closed_form_t0

    days = {kind: make_day(load) for kind, load in SYNTHETIC_LOADS.items()}
    for kind, p in days.items():
        t0, binding, _ = closed_form_t0(p)
        assert p.coil_in_envelope.all(), f"the constructed {kind!r} day leaves the coil limit's envelope"
        got = "infeasible" if t0 < 5.0 else ("upper" if t0 >= 13.0 else binding)
        assert got == kind, (f"the constructed {kind!r} day (load x{SYNTHETIC_LOADS[kind]}) is {got!r} "
                             f"(closed form {t0:.3f} °C, {binding}) with these submodels: revisit SYNTHETIC_LOADS")
    return days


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

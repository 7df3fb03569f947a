"""Shared fixtures: emulations on the real default weather, run once per test session."""
from __future__ import annotations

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

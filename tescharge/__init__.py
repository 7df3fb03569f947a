"""tescharge: the warmest chilled-water charge a TES tank can take tonight.

Day-ahead decision of a thermal energy storage (TES) tank's charging temperature
so that tomorrow its outlet stays at or below the AHU coil's limit temperature
at every step (Oh, Kim & Kim, 2026), posed as one nonlinear program.

Data flow, one way::

    weather, psychrometrics -> emulator        (the virtual building; judges)
    psychrometrics -> surrogates -> formulation -> solvers -> planning -> studies -> cli
"""

from importlib.metadata import PackageNotFoundError, version

from .errors import TeschargeError

try:
    __version__ = version("tescharge")
except PackageNotFoundError:  # pragma: no cover - source tree without install
    __version__ = "0.0.0"

TIMEZONE = "Asia/Seoul"
"""Every time index in the package is tz-aware in this zone."""


def plan(date, mode: str = "fixed", method: str = "ipopt", weather: str = "seoul-tmyx", overrides=None, **kwargs):
    """Plan one day's charge: see :func:`tescharge.planning.plan.plan` (imported on first use)."""
    from .planning.plan import plan as _plan

    return _plan(date, mode=mode, method=method, weather=weather, overrides=overrides, **kwargs)


def calibrate(frame, weather=None, **kwargs):
    """Calibrate the submodels from a building's BAS data: see :func:`tescharge.planning.own_building.calibrate`
    (imported on first use)."""
    from .planning.own_building import calibrate as _calibrate

    return _calibrate(frame, weather, **kwargs)


__all__ = ["TIMEZONE", "TeschargeError", "__version__", "calibrate", "plan"]

"""The virtual building: a higher-fidelity plant that stands in for the measured one.

It depends on :mod:`tescharge.psychrometrics` and :mod:`tescharge.weather` only and
never imports a surrogate: the surrogates are judged against it.
"""
from .config import CONVENTIONAL_CHARGE_C, BuildingConfig
from .simulate import EmulationResult, EmulatorError, emulate, emulate_period

__all__ = ["BuildingConfig", "CONVENTIONAL_CHARGE_C", "EmulationResult", "EmulatorError", "emulate", "emulate_period"]

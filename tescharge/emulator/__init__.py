"""The virtual building: a higher-fidelity plant that stands in for the measured one.

It depends on :mod:`tescharge.psychrometrics` and :mod:`tescharge.weather` only and
never imports a surrogate: the surrogates are judged against it.
"""
from .config import CONVENTIONAL_CHARGE_C, BuildingConfig
from .simulate import Building, EmulationResult, EmulatorError, PlantState, emulate, emulate_period

__all__ = [
           "CONVENTIONAL_CHARGE_C",
           "Building",
           "BuildingConfig",
           "EmulationResult",
           "EmulatorError",
           "PlantState",
           "emulate",
           "emulate_period",
]

"""The paper's four submodels (indoor RH, zone load, coil, TES) and their CasADi forms.

Calibrated only on the BAS columns the emulator writes, never on ``true_`` columns
(:func:`tescharge.surrogates.data.bas_view`); each follows the contract of
:mod:`tescharge.surrogates.base`.
"""
from .coil import HybridCoilModel, SmoothCoilLimit
from .humidity import IndoorHumidityModel
from .tes import TESModel
from .zone_load import ZoneLoadModel

__all__ = ["HybridCoilModel", "IndoorHumidityModel", "SmoothCoilLimit", "TESModel", "ZoneLoadModel"]

"""The paper's four submodels (indoor RH, zone load, coil, TES) and their CasADi forms.

Calibrated only on the BAS columns the emulator writes, never on ``true_`` columns
(:func:`tescharge.surrogates.data.bas_view`); each follows the contract of
:mod:`tescharge.surrogates.base`. The coil's smooth limit temperature, what the
day-ahead NLP sees, is :mod:`tescharge.surrogates.coil_limit`, built on the B-splines
of :mod:`tescharge.surrogates.bspline`. Their validation (the paper's Tables 4-8 and
the errors against the emulator's truths) is :mod:`tescharge.studies.validation`:
the studies import the surrogates, never the reverse.
"""
from .coil import HybridCoilModel
from .coil_limit import SmoothCoilLimit
from .humidity import IndoorHumidityModel
from .tes import TESModel
from .zone_load import ZoneLoadModel

__all__ = ["HybridCoilModel", "IndoorHumidityModel", "SmoothCoilLimit", "TESModel", "ZoneLoadModel"]

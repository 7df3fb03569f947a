"""The paper's four submodels (indoor RH, zone load, coil, TES) and their CasADi forms.

Calibrated only on the BAS columns the emulator writes, never on ``true_`` columns.
"""

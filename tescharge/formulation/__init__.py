"""The day-ahead problem: forecast profiles and submodels -> one CasADi NLP per mode.

:mod:`.profiles` (the day's forecast and the expressions every constraint uses),
:mod:`.settings` (swept quantities, robust back-offs), :mod:`.problem` (the NLP of the
fixed, shaping and robust modes, built once), :mod:`.fixed` (the forward simulation and
the closed form of the fixed and robust modes).
"""
from .fixed import closed_form_t0, evaluate
from .problem import MODES, DayAheadProblem, problem_for
from .profiles import DayProfiles, Submodels, day_profiles
from .settings import Backoffs, Settings

__all__ = ["MODES", "Backoffs", "DayAheadProblem", "DayProfiles", "Settings", "Submodels", "closed_form_t0",
           "day_profiles", "evaluate", "problem_for"]

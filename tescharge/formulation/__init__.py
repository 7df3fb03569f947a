"""The day-ahead problem: forecast profiles and submodels -> one CasADi NLP (and its convex twin).

So far the fixed mode (:mod:`tescharge.formulation.fixed`).
"""
from .fixed import DayProfiles, FixedModeProblem, Submodels, closed_form_t0, day_profiles, evaluate

__all__ = ["DayProfiles", "FixedModeProblem", "Submodels", "closed_form_t0", "day_profiles", "evaluate"]

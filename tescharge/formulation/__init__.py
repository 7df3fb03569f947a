"""The day-ahead problem: forecast profiles and submodels -> one CasADi NLP (and its convex twin)."""

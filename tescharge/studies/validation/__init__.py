"""Validation of the paper's four submodels: its Tables 4-8 and the errors against the emulator's truths.

One module per submodel, each scoring a fitted surrogate of :mod:`tescharge.surrogates` on a
test frame (the hidden truths, ``true_`` columns, are read for judging only, never as inputs):

* :mod:`~tescharge.studies.validation.humidity` — indoor relative humidity, the paper's Table 4;
* :mod:`~tescharge.studies.validation.zone_load` — room temperature and cooling load, Tables 5
  and 6, and the load against the true floor and building demand;
* :mod:`~tescharge.studies.validation.coil` — supply air and capacity, Table 7, the limit
  temperature against the truth, its Markdown table and figures;
* :mod:`~tescharge.studies.validation.tes` — the tank outlet at the peak and at the end of
  operation, Table 8, on the emulator and on the real stratified tank;
* :mod:`~tescharge.studies.validation.paper` — the paper's published figures (Tables 4-8) and the
  targets set against them, in one place.

:mod:`tescharge.studies.submodel_validation` runs them all. The dependency runs one way: these
modules import the surrogates; the surrogates never import a study.
"""

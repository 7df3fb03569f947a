"""What a day-ahead plan needs before it solves: data, calibrated submodels, forecasts.

* :mod:`~tescharge.planning.datasets` — emulated BAS data sets, cached on disk;
* :mod:`~tescharge.planning.calibration` — the four submodels fitted on the emulated
  summer with their robust back-offs, cached (:func:`calibrated_submodels`);
* :mod:`~tescharge.planning.forecast` — a day's forecast inputs from the weather and the
  building's schedule, perfect or with a seeded day-ahead error (:func:`forecast_day_frame`).
"""
from .calibration import calibrated_submodels, fit_submodels, measure_backoffs
from .datasets import cache_dir, emulated_season
from .forecast import FORECAST_ERRORS, forecast_day_frame

__all__ = ["FORECAST_ERRORS", "cache_dir", "calibrated_submodels", "emulated_season", "fit_submodels",
           "forecast_day_frame", "measure_backoffs"]

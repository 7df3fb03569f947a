"""The paper's published figures of its four submodels, and the targets set against them.

Oh, Kim & Kim (2026) [1]_ report the accuracy of each submodel on the measured data of its
building: Table 4 (indoor relative humidity), Tables 5 and 6 (room temperature and cooling load),
Table 7 (coil supply air and capacity) and Table 8 (TES outlet). Each figure is written here once;
the validation tables (:mod:`tescharge.studies.validation`) and the study's ``metrics.json`` and
``metrics.md`` (:mod:`tescharge.studies.submodel_validation`) print them next to tescharge's
figures on the emulator's test weeks.

Units of the figures: ``nmbe_pct``, ``cvrmse_pct`` [%] (ASHRAE Guideline 14, CV(RMSE) with
n - 1); ``r2`` [-]; ``mbe_c``, ``sd_c`` [°C] (mean and standard deviation of measured minus
predicted, Table 8).

References
----------
.. [1] Oh, Kim & Kim (2026), "Determining optimal thermal energy storage
   charging temperature for cooling using integrated building and coil
   modeling", arXiv:2601.10976, Tables 4-8.
"""
from __future__ import annotations

__all__ = [
    "PAPER_TABLE4",
    "PAPER_TABLES5_6",
    "PAPER_TABLE7",
    "PAPER_TABLE8",
    "PAPER_HEADLINE",
    "COIL_TARGETS",
    "ZONE_LOAD_TARGETS",
    "TES_TARGET_PEAK_CVRMSE_PCT",
]

# ---------------------------------------------------------------------------------------------
# the paper's tables
# ---------------------------------------------------------------------------------------------
PAPER_TABLE4 = {
    "week1": {"nmbe_pct": 2.89, "cvrmse_pct": 8.12, "r2": 0.82},
    "week2": {"nmbe_pct": 2.94, "cvrmse_pct": 6.32, "r2": 0.74},
    "ave": {"nmbe_pct": 2.92, "cvrmse_pct": 7.22, "r2": 0.78},
}
"""The paper's Table 4: indoor relative humidity, the ensemble's recursive day forecast (its
building, its two test weeks), for side-by-side reports."""

PAPER_TABLES5_6 = {
    "table5_room_temperature": {"nmbe_pct": -0.24, "cvrmse_pct": 2.36, "r2": 0.1},
    "table6_load_per_step": {"nmbe_pct": 8.08, "cvrmse_pct": 39.35, "r2": 0.18},
    "table6_load_cumulative": {"nmbe_pct": 7.75, "cvrmse_pct": 17.13, "r2": 0.92},
}
"""The paper's averages of Tables 5 (room temperature) and 6 (cooling load per step and
cumulative daily load) of the 4R2C zone model (mean of its four test weeks)."""

PAPER_TABLE7 = {
    "supply_air": {"nmbe_pct": 0.15, "cvrmse_pct": 2.84, "r2": 0.85},
    "capacity": {"nmbe_pct": -0.51, "cvrmse_pct": 9.98, "r2": 0.83},
}
"""The paper's Table 7: the hybrid coil model's supply air and capacity (its building, rated
points). The text of §5.3 gives R² 0.82 for the capacity, the table 0.83."""

PAPER_TABLE8 = {
    "peak": {"mbe_c": 0.0, "nmbe_pct": 0.0, "cvrmse_pct": 2.78, "r2": 0.91, "sd_c": 0.3},
    "end": {"mbe_c": 0.001, "nmbe_pct": -0.01, "cvrmse_pct": 17.84, "r2": 0.79, "sd_c": 3.11},
}
"""The paper's Table 8: the TES outlet at the peak-load step and at the end of operation (its
building, its measured data)."""

PAPER_HEADLINE = {
    "rh_cvrmse_pct": PAPER_TABLE4["ave"]["cvrmse_pct"],
    "rh_r2": PAPER_TABLE4["ave"]["r2"],
    "rh_r2_pooled": PAPER_TABLE4["ave"]["r2"],
    "room_t_cvrmse_pct": PAPER_TABLES5_6["table5_room_temperature"]["cvrmse_pct"],
    "load_cvrmse_pct": PAPER_TABLES5_6["table6_load_per_step"]["cvrmse_pct"],
    "load_cum_cvrmse_pct": PAPER_TABLES5_6["table6_load_cumulative"]["cvrmse_pct"],
    "coil_sa_t_cvrmse_pct": PAPER_TABLE7["supply_air"]["cvrmse_pct"],
    "coil_q_cvrmse_pct": PAPER_TABLE7["capacity"]["cvrmse_pct"],
    "tes_peak_cvrmse_pct": PAPER_TABLE8["peak"]["cvrmse_pct"],
    "tes_end_cvrmse_pct": PAPER_TABLE8["end"]["cvrmse_pct"],
}
"""The paper's figures of Tables 4-8 (averages) under the headline keys of the submodel
validation's ``metrics.json``. The paper gives no pooled R² for Table 4: ``rh_r2_pooled`` is its
average."""

PAPER_SEASON = {"days": 62, "mean_gain_k": 2.55, "mean_potential_k": 4.52, "collapse_days": 9,
                "conventional_charge_c": 6.0}
"""The paper's season figures (62 days of July-August, Figs. 15 and 18): the mean gain and the mean potential
[K], the days of stratification collapse, the conventional charge [°C]."""

# ---------------------------------------------------------------------------------------------
# the targets the issues set against them (on the emulator's test weeks)
# ---------------------------------------------------------------------------------------------
COIL_TARGETS = {"supply_air_cvrmse_pct": 2.8, "capacity_cvrmse_pct": 10.0, "t_lim_rmse_k": 0.5,
                "smooth_max_abs_k": 0.1}
"""The issue's targets for the coil: supply air and capacity CV(RMSE) [%] at about the paper's
Table 7 (:data:`PAPER_TABLE7`), the limit temperature against the emulator's truth, RMSE [K], and
the smooth surrogate against the smooth hybrid, largest absolute error [K]."""

ZONE_LOAD_TARGETS = {"room_cvrmse_pct": 2.4, "cumulative_load_cvrmse_pct": 17.0}
"""The issue's targets for the zone load model: room temperature and cumulative daily load
CV(RMSE) [%], at about the paper's Tables 5 and 6 (:data:`PAPER_TABLES5_6`)."""

TES_TARGET_PEAK_CVRMSE_PCT = 2.8
"""The issue's target for the TES model: outlet at the peak-load step, CV(RMSE) [%] on the test
split, at about the paper's Table 8 (:data:`PAPER_TABLE8`)."""

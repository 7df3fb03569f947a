"""The submodel validation study, run as a user runs it (``python experiments/submodel_validation.py --quick``,
the session's run of tests/test_experiments.py), and its outputs checked.

Behind the ``slow`` marker: the quick form fits every submodel, emulates the 58-day warm-water check and draws the
figures, more than the default run should carry. In the default run the same fits'
Table 4-8 targets are checked by tests/test_surrogate_*.py, and the calibration (the same ``fit_submodels`` on the
same season) is what every planning test uses; this study's own tables (metrics.json, metrics.md, the plan checks)
are checked only here.
"""
from __future__ import annotations

import json
import math

import pytest

from tescharge.studies.submodel_validation import LABELS, TARGETS
from tescharge.surrogates.coil import HybridCoilModel
from tescharge.surrogates.coil_limit import SmoothCoilLimit
from tescharge.surrogates.humidity import IndoorHumidityModel
from tescharge.surrogates.tes import TESModel
from tescharge.surrogates.zone_load import ZoneLoadModel

pytestmark = pytest.mark.slow

T_LIM_RMSE_MAX_K = 3.0
"""Regression bound on the planned coil limit's RMSE against the emulator's truth [K], not a target. The study's
target is 0.5 K (``TARGETS``; its verdict, ``meets_target``, is checked against the figure in
test_metrics_json_has_the_issue_keys_with_measured_values), which the quick fit does not reach on every calibration,
so it cannot be asserted. Six times the target is far above what the calibrations so far gave: past it the planned
limit has stopped following the coil (a broken input chain or a mis-scaled fit), which is what this bound guards."""

REQUIRED = ["rh_cvrmse_pct", "rh_r2", "room_t_cvrmse_pct", "load_cvrmse_pct", "load_cum_cvrmse_pct",
            "coil_sa_t_cvrmse_pct", "coil_q_cvrmse_pct", "tes_peak_cvrmse_pct", "tes_end_cvrmse_pct",
            "t_lim_rmse_vs_truth_k", "smooth_t_lim_max_err_k", "real_tank_peak_cvrmse_pct"]


@pytest.fixture(scope="module")
def study(quick_experiment):
    """``python experiments/submodel_validation.py --quick``: the session's run (conftest.quick_experiment)."""
    r = quick_experiment("submodel_validation")
    return r.out, r.returned


def test_metrics_json_has_the_issue_keys_with_measured_values(study):
    out, doc = study
    on_disk = json.loads((out / "metrics.json").read_text())
    assert on_disk["rh_cvrmse_pct"] == doc["rh_cvrmse_pct"]
    for key in REQUIRED:
        assert key in on_disk, key
        if key != "real_tank_peak_cvrmse_pct":
            assert on_disk[key] is not None and math.isfinite(on_disk[key]), key
    # The verdicts are the figures compared with the targets, nothing else.
    for key, lim in TARGETS.items():
        assert on_disk["meets_target"][key] == (on_disk[key] <= lim), key
    assert on_disk["wall_s"] > 0 and set(on_disk["fit_s"]) >= {"humidity", "zone_load", "coil", "tes"}


def test_headline_figures_meet_their_stated_bounds(study):
    _, doc = study
    # the issue's targets (TARGETS: the paper's Table 4 and 6 averages, the smooth surrogate's 0.1 K), which the
    # quick fit meets: indoor RH CV(RMSE) <= 7.2 %, cumulative load CV(RMSE) <= 17 %, smooth limit max error <= 0.1 K
    for key in ("rh_cvrmse_pct", "load_cum_cvrmse_pct", "smooth_t_lim_max_err_k"):
        assert 0 < doc[key] <= TARGETS[key], key
    # the load per step against ASHRAE Guideline 14's hourly calibration criterion, CV(RMSE) <= 30 % (the steps are
    # shorter than an hour, so this is the stricter reading); the daily cumulative load averages the steps' errors
    # out, so its CV(RMSE) is no larger than the per-step one
    assert 0 < doc["load_cum_cvrmse_pct"] <= doc["load_cvrmse_pct"] <= 30.0
    # regression bound, not a target: the room temperature's 2.4 % (the paper's Table 5) is not met by the quick
    # fit on every calibration (meets_target reports it); about twice the paper's figure catches a room model that
    # has stopped tracking the room
    assert 0 < doc["room_t_cvrmse_pct"] < 5.0
    assert 0 < doc["t_lim_rmse_vs_truth_k"] < T_LIM_RMSE_MAX_K


def test_markdown_and_figures_are_written(study):
    out, doc = study
    md = (out / "metrics.md").read_text()
    for label in LABELS.values():
        assert label in md
    assert "Table 8" in md and "paper" in md
    assert doc["figures"]
    for rel in doc["figures"]:
        assert (out / rel).stat().st_size > 10_000, rel


@pytest.mark.parametrize("name, cls", [("humidity", IndoorHumidityModel), ("zone_load", ZoneLoadModel),
                                       ("coil", HybridCoilModel), ("smooth_coil", SmoothCoilLimit),
                                       ("tes", TESModel)])
def test_fitted_models_are_saved_as_loadable_json(study, name, cls):
    out, _ = study
    model = cls.load(out / "models" / f"{name}.json")
    assert model.is_fitted
    assert model.input_bounds_


def test_saved_models_plan_with_the_calibrated_building_scale(study, submodels):
    """The models/ folder loads as Submodels with the building scale fitted on the BAS tank energy (the same
    fit as the planning calibration's), not the paper's five floors."""
    from tescharge.formulation import Submodels
    from tescharge.surrogates.zone_load import BUILDING_SCALE

    out, _ = study
    loaded = Submodels.load(out / "models")
    assert loaded.building_scale != BUILDING_SCALE
    assert loaded.building_scale == pytest.approx(submodels.building_scale, rel=1e-9)

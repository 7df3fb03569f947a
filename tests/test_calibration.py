"""The calibrated submodels: disk cache (hit, miss, corrupted folder), memo, back-offs.

The cache's handling is under test here, not the fit: the miss runs in a temporary cache folder
with the fit and the two back-off measurements stubbed by what the real cache holds (the session's
calibration, :func:`calibrated_submodels` under ``~/.cache/tescharge``, whose key digests every
source the fit reads: it is what the current code fits, and the first test to ask for it after a
source change fits it for real), too slow to run once per test; the
same ``fit_submodels`` on the same season is run by the submodel validation study (slow) and on a
user's CSV by the own-building study and the tutorial. The emulated seasons are not re-emulated:
the real cache's ``emulation_*.parquet`` files (with and without the commissioning test) are linked
into the temporary folder; the building scale is fitted for real on the linked season.
"""
from __future__ import annotations

import json
import logging
import math
import os
import shutil

import numpy as np
import pytest

from tescharge.formulation.problem import T0_MAX_C, T0_MIN_C
from tescharge.formulation.profiles import day_profiles
from tescharge.formulation.settings import Backoffs
from tescharge.planning import calibration as cal
from tescharge.planning import datasets, margins
from tescharge.planning.forecast import forecast_day_frame
from tescharge.surrogates.data import MARGIN_PERIOD, bas_view, select_days

LOGGER = "tescharge.planning"


def _fitted(models) -> dict:
    """The fitted submodels of a calibration by :data:`cal.MODEL_NAMES` (what ``fit_submodels`` returns)."""
    return {name: getattr(models, "coil_limit" if name == "smooth_coil" else name) for name in cal.MODEL_NAMES}


@pytest.fixture(scope="module")
def real():
    """The real cache's calibration (fitted for real if the sources changed since it was written) and its
    ``meta.json``."""
    models = cal.calibrated_submodels()
    _, key = cal.calibration_key()
    meta = json.loads((datasets.cache_dir() / f"surrogates_{key}" / "meta.json").read_text())
    return models, meta


@pytest.fixture(scope="module")
def cache(tmp_path_factory, real):
    """A temporary cache folder holding links to the real cached emulated seasons (the calibration's, with the
    commissioning test, and the plain one); the memo is put back as it was afterwards."""
    tmp = tmp_path_factory.mktemp("tescharge_cache")
    for commissioning in (False, True):
        _, key = datasets.emulation_key(*datasets.summer_period("seoul-tmyx"), commissioning=commissioning)
        src = datasets.cache_dir() / f"emulation_{key}.parquet"
        if not src.exists():  # build it once in the real cache, where the other tests find it too
            datasets.emulated_season(commissioning=commissioning)
        os.symlink(src, tmp / src.name)
    memo = dict(cal._MEMO)
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("TESCHARGE_CACHE_DIR", str(tmp))
        cal.clear_memo()
        yield tmp
    cal.clear_memo()
    cal._MEMO.update(memo)  # the session's calibration (and the problems built for it) serves the later tests


@pytest.fixture(scope="module")
def cold(cache, real):
    """The first call: a cache miss that calibrates (the fit and the back-offs stubbed by the real cache's, the
    building scale fitted) and writes the folder."""
    models0, meta0 = real
    bo = meta0["backoffs"]
    calls = {}

    def fit_submodels(frame, *a, **k):
        calls["fit"] = frame
        return _fitted(models0), dict(meta0["fit_s"])

    def measure_backoffs(models, frame, quantile, **k):
        calls["measure"] = quantile
        return Backoffs.from_dict(bo["submodel_backoffs"]), {m: bo[m] for m in ("load_factor", "limit_k", "outlet_k")}

    def conformal_backoffs(models, weather, **k):
        calls["conformal"] = weather
        return models0.backoffs, bo["conformal"]

    logger = logging.getLogger(LOGGER)
    records = []
    handler = logging.Handler(level=logging.INFO)
    handler.emit = records.append
    old = logger.level
    logger.setLevel(logging.INFO)
    logger.addHandler(handler)
    try:
        with pytest.MonkeyPatch.context() as mp:
            for fn in (fit_submodels, measure_backoffs, conformal_backoffs):
                mp.setattr(cal, fn.__name__, fn)
            models = cal.calibrated_submodels()
    finally:
        logger.removeHandler(handler)
        logger.setLevel(old)
    # the miss read the linked calibration season (nothing emulated next to the links), fitted on it and
    # measured both margins
    assert sorted(p.is_symlink() for p in cache.glob("emulation_*")) == [True, True]
    assert str(calls["fit"].index[0].date()) == datasets.summer_period("seoul-tmyx")[0]
    assert calls["measure"] == 0.9 and calls["conformal"] == "seoul-tmyx"
    _, key = cal.calibration_key()
    return models, cache / f"surrogates_{key}", [r.getMessage() for r in records]


def test_the_miss_fits_the_building_scale_the_real_calibration_fitted(cold, real):
    """The one fit the miss runs for real (the tank discharge over the planned coil duty, on the linked season)
    gives the real calibration's building scale; the models carry the closed-loop (conformal) margin, not the
    submodel quantiles."""
    assert cold[0].building_scale == pytest.approx(real[0].building_scale, rel=1e-12)
    assert cold[0].backoffs == real[0].backoffs != Backoffs.from_dict(real[1]["backoffs"]["submodel_backoffs"])


def _warm(caplog):
    cal.clear_memo()
    with caplog.at_level(logging.INFO, logger=LOGGER):
        caplog.clear()
        models = cal.calibrated_submodels()
    return models, [r.getMessage() for r in caplog.records if r.name == LOGGER]


def test_miss_writes_the_cache_files(cold):
    _, folder, messages = cold
    assert any("cache miss" in m for m in messages)
    assert sorted(p.name for p in folder.iterdir()) == sorted(cal.CACHE_FILES)
    meta = json.loads((folder / "meta.json").read_text())
    assert meta["key"] == folder.name.removeprefix("surrogates_")
    assert meta["inputs"]["quantile"] == 0.9 and meta["inputs"]["coil_form"] == "bspline"
    assert {"humidity", "zone_load", "coil", "tes", "tank_load", "backoffs", "total"} <= set(meta["fit_s"])
    # the robust margins' evidence: the closed-loop conformal run and the submodel quantiles beside it
    assert meta["backoffs"]["conformal"]["n_days"] >= 19 and "submodel_backoffs" in meta["backoffs"]
    assert meta["version"]
    # nothing half-written is left next to it
    assert not [p for p in folder.parent.iterdir() if ".tmp-" in p.name or ".broken-" in p.name]


def test_hit_loads_equal_models_from_disk(cold, caplog):
    fitted, folder, _ = cold
    mtime = (folder / "meta.json").stat().st_mtime_ns
    loaded, messages = _warm(caplog)
    assert any("loaded from cache" in m for m in messages), messages
    assert not any("calibrating" in m for m in messages)
    assert (folder / "meta.json").stat().st_mtime_ns == mtime  # read, not rewritten
    assert loaded is not fitted
    # same coefficients, exactly (JSON keeps every float's digits)
    assert loaded.zone_load.params_ == pytest.approx(fitted.zone_load.params_, rel=1e-15)
    assert loaded.zone_load.r_ahu_coef_ == pytest.approx(fitted.zone_load.r_ahu_coef_, rel=1e-15)
    np.testing.assert_array_equal(loaded.tes.outlet_coef_, fitted.tes.outlet_coef_)
    np.testing.assert_array_equal(loaded.tes.end_coef_, fitted.tes.end_coef_)
    np.testing.assert_array_equal(loaded.coil_limit.coefs_, fitted.coil_limit.coefs_)
    np.testing.assert_array_equal(loaded.tes.mixing_coef_, fitted.tes.mixing_coef_)
    np.testing.assert_array_equal(loaded.tank_load.coef_, fitted.tank_load.coef_)
    np.testing.assert_array_equal(loaded.plate_hx.coef_, fitted.plate_hx.coef_)
    assert loaded.coil_inputs.oa_fraction_ == fitted.coil_inputs.oa_fraction_
    assert loaded.humidity.weight_ == fitted.humidity.weight_
    assert loaded.backoffs == fitted.backoffs
    assert loaded.coil_form == fitted.coil_form == "bspline"
    # the boosters too: the same day forecast
    day = select_days(bas_view(datasets.emulated_season()), "2025-08-20", "2025-08-20")
    a, b = day_profiles(fitted, day), day_profiles(loaded, day)
    np.testing.assert_allclose(a.w_room, b.w_room, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.q_req_kw, b.q_req_kw, rtol=0, atol=1e-9)


def test_memo_returns_the_same_object(cold, caplog):
    first, _ = _warm(caplog)
    assert cal.calibrated_submodels() is first
    assert cal.calibrated_submodels(quantile=0.9, coil_form="bspline") is first


def test_backoffs_finite_and_signed(cold, real):
    b = cold[0].backoffs
    assert isinstance(b, Backoffs)
    for name in ("load_factor", "limit_k", "outlet_k", "quantile"):
        assert math.isfinite(getattr(b, name))
    assert b.load_factor >= 1.0 and b.limit_k >= 0.0 and b.outlet_k >= 0.0
    assert b.quantile == margins.COVERAGE
    assert "closed loop" in b.source and MARGIN_PERIOD[0] in b.source
    # the closed-loop margin has one shape (margins.conformal_backoffs): an outlet margin or a discharge factor,
    # never a coil-limit margin (the limit's errors are scored jointly, at the coil inlet)
    assert b.limit_k == 0.0 and (b.load_factor == 1.0 or b.outlet_k == 0.0)
    # its size against what it is for, on the closed loop's own days (the calibration's evidence): the robust plans
    # still charge warmer on average than the conventional plant, else the robust mode saves nothing; and an outlet
    # margin narrower than the span of charges the problem allows
    ev = real[1]["backoffs"]["conformal"]
    assert ev["mean_robust_t0_c"][ev["shape"]] > margins.CONVENTIONAL_C
    assert b.outlet_k < T0_MAX_C - T0_MIN_C


def test_backoffs_grow_with_the_quantile(cold, real):
    """At 0.95 against the calibration's own measurement at 0.9 (``meta.json``: the same models, season and code)."""
    models = cold[0]
    frame = datasets.emulated_season(commissioning=True)
    hi, info = cal.measure_backoffs(models, frame, 0.95)
    lo = Backoffs.from_dict(real[1]["backoffs"]["submodel_backoffs"])
    assert lo.quantile == 0.9
    assert hi.load_factor >= lo.load_factor and hi.limit_k >= lo.limit_k and hi.outlet_k >= lo.outlet_k
    assert info["limit_k"]["n_steps"] > 1000 and info["load_factor"]["n_days"] >= 15
    # the tank-load forecast is nearly unbiased on its test days (mean of the measured over planned daily energy):
    # its mean error is no larger than its RMS error, so a forecast meeting the daily tank-energy target
    # (CV(RMSE) <= 8 %) has a mean ratio within 8 % of one
    assert abs(info["load_factor"]["mean_ratio"] - 1.0) <= 0.08


def test_key_depends_on_quantile_and_form():
    base = cal.calibration_key()[1]
    assert cal.calibration_key(quantile=0.8)[1] != base
    assert cal.calibration_key(coil_form="sx")[1] != base
    assert cal.calibration_key()[1] == base
    assert cal.calibration_key(weather="seoul-2018")[1] != base


@pytest.mark.parametrize("kwargs, word", [({"coil_form": "spline"}, "coil_form"), ({"quantile": 1.0}, "quantile"),
                                          ({"quantile": 0.2}, "quantile")])
def test_bad_arguments(kwargs, word):
    with pytest.raises(ValueError, match=word):
        cal.calibrated_submodels(**kwargs)


def test_unreadable_folder_is_refused(cold, tmp_path):
    _, folder, _ = cold
    bad = tmp_path / folder.name
    shutil.copytree(folder, bad)
    (bad / "backoffs.json").write_text("{not json")
    key = folder.name.removeprefix("surrogates_")
    assert cal._load(bad, "bspline", key) is None
    assert cal._load(folder, "bspline", "another-key") is None
    assert cal._load(folder, "bspline", key) is not None


def test_second_writer_keeps_the_first_folder(cold, tmp_path):
    models, folder, _ = cold
    fitted = {"humidity": models.humidity, "zone_load": models.zone_load, "smooth_coil": models.coil_limit,
              "tes": models.tes, "coil": models.coil, "tank_load": models.tank_load, "plate_hx": models.plate_hx,
              "coil_inputs": models.coil_inputs, "charging": models.charging, "optimal_start": models.optimal_start}
    assert set(fitted) == set(cal.MODEL_NAMES)
    target = tmp_path / folder.name
    building = {"building_scale": models.building_scale}
    cal._write(target, fitted, models.backoffs, {"key": "x", "writer": 1}, building)
    cal._write(target, fitted, models.backoffs, {"key": "x", "writer": 2}, building)  # loses the race
    assert json.loads((target / "meta.json").read_text())["writer"] == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == [folder.name]


def test_forecast_frame_is_what_day_profiles_reads(cold):
    """The forecast frame (plus the midnight room temperature the RC model starts from) gives the
    same day forecast as the BAS day, up to the outdoor sensor's noise: the BAS day's load and room
    temperature lie between those of the forecast frame with its outdoor temperature shifted by the
    largest difference between the two frames, down and up (the zone model is monotone in the outdoor
    temperature; the frames differ in nothing else but the solar columns' rounding)."""
    models = cold[0]
    day = select_days(bas_view(datasets.emulated_season()), "2025-08-20", "2025-08-20")
    # the forecast's fan_on is the occupancy schedule (an optimal start is decided on the morning
    # itself, from the room air): the BAS day gets the same control, its occupied mode, so that
    # only the weather differs (with the early start's fan_on the RC model pre-cools the room and
    # the morning duty differs by far more than the outdoor noise explains)
    day["fan_on"] = day["occupied_on"].to_numpy()
    fc = forecast_day_frame("2025-08-20")
    fc["t_ra_c"] = day["t_ra_c"].to_numpy()
    a, b = day_profiles(models, day), day_profiles(models, fc)
    assert a.n_steps == b.n_steps == 120
    delta = float(np.max(np.abs(day["t_oa_c"].to_numpy(float) - fc["t_oa_c"].to_numpy(float))))
    assert 0 < delta < 1.0  # sensor noise, not another day's weather
    lo_frame, hi_frame = fc.copy(), fc.copy()
    lo_frame["t_oa_c"] -= delta
    hi_frame["t_oa_c"] += delta
    lo, hi = day_profiles(models, lo_frame), day_profiles(models, hi_frame)
    # tolerances: the solar columns' rounding between the frames (< 1e-4 W/m²), far below 1 W and 1e-4 K
    for name, tol in (("q_req_kw", 1e-3), ("t_room_c", 1e-4)):
        x, x_lo, x_hi = getattr(a, name), getattr(lo, name), getattr(hi, name)
        assert np.all(x >= x_lo - tol) and np.all(x <= x_hi + tol), name


def test_missing_file_is_rebuilt(cold, caplog, monkeypatch):
    """Delete one model file: the next call warns, calibrates again and restores the folder.

    The refit is stubbed with the first fit's models (the cache's handling is under test, not
    the fit, which the real cache's calibration ran)."""
    first, folder, _ = cold
    fitted = {"humidity": first.humidity, "zone_load": first.zone_load, "smooth_coil": first.coil_limit,
              "tes": first.tes, "coil": first.coil, "tank_load": first.tank_load, "plate_hx": first.plate_hx,
              "coil_inputs": first.coil_inputs, "charging": first.charging, "optimal_start": first.optimal_start}
    assert set(fitted) == set(cal.MODEL_NAMES)
    calls = []
    monkeypatch.setattr(cal, "fit_submodels", lambda frame, *a, **k: calls.append(len(frame)) or (fitted, {"stub": 0.0}))
    monkeypatch.setattr(cal, "measure_backoffs", lambda models, frame, q, **k: (first.backoffs, {"stub": True}))
    monkeypatch.setattr(cal, "conformal_backoffs", lambda models, weather, **k: (first.backoffs, {"stub": "conformal"}))
    (folder / "tes.json").unlink()
    cal.clear_memo()
    with caplog.at_level(logging.INFO, logger=LOGGER):
        models = cal.calibrated_submodels()
    messages = [r.getMessage() for r in caplog.records if r.name == LOGGER]
    assert any("lacks" in m and "tes.json" in m for m in messages)
    assert any("cache miss" in m for m in messages)
    assert len(calls) == 1
    assert sorted(p.name for p in folder.iterdir()) == sorted(cal.CACHE_FILES)
    assert json.loads((folder / "meta.json").read_text())["backoffs"]["conformal"] == {"stub": "conformal"}  # new
    assert models.backoffs == first.backoffs
    assert not [p for p in folder.parent.iterdir() if ".tmp-" in p.name or ".broken-" in p.name]
    # and it loads again
    cal.clear_memo()
    assert cal.calibrated_submodels().tes.outlet_coef_.tolist() == first.tes.outlet_coef_.tolist()

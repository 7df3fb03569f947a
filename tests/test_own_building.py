"""Your own building: the BAS schema and its checks, the nameplate, a forecast file, and calibrate -> plan.

The BAS checks are tried with generated faults (hypothesis) on a slice of the cached emulated season, the
end-to-end path once (``python experiments/own_building.py --quick``, the session's run of tests/test_experiments.py)
on the emulated season written as a user's CSV; ``tescharge study own_building`` is checked to call the same study.
"""
from __future__ import annotations

import json
import re

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tescharge.planning.bas_import import MAX_FILL_MIN, SCHEMA, STEP_MIN, BASError, check_bas
from tescharge.planning.config import ConfigError
from tescharge.planning.forecast import ForecastError, forecast_day_frame, forecast_day_from_file, read_forecast
from tescharge.planning.nameplate import load_nameplate
from tescharge.studies.own_building import _iso
from tescharge.surrogates.zone_load import FACADE_COLUMNS as FACADES

HYP = settings(max_examples=6, deadline=None, derandomize=True,
               suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])


@pytest.fixture(scope="module")
def bas(season_bas):
    """Five and a half weeks of the emulated BAS view (more operating days than a calibration needs)."""
    f = season_bas.loc["2025-07-01":"2025-08-08"]
    assert len(set(f.index[f["fan_on"] > 0.5].date)) >= 25
    return f


@pytest.fixture(scope="module")
def checked(bas):
    return check_bas(bas)




# --- the schema -------------------------------------------------------------------------------------------------
def test_schema_is_the_emulators_bas(season_bas):
    """An emulated season without its truths is valid input: every schema point is a BAS column and back."""
    names = {p.name for p in SCHEMA}
    assert names == set(season_bas.columns)
    assert all(p.lo < p.hi for p in SCHEMA)


def test_emulated_bas_passes_unchanged(bas, checked):
    frame, report = checked
    cols = [c for c in bas.columns]
    np.testing.assert_allclose(frame[cols].to_numpy(float), bas[cols].to_numpy(float), atol=1e-12)
    assert report["notes"] == [] and report["days_left_out"] == []
    # conventional 6 °C every night: the warm charges would be extrapolated, and the check says so
    assert report["charge_span_k"] < 2.0 and "extrapolated" in report["warnings"][0]


# --- generated faults, each a class ---------------------------------------------------------------------------
@HYP
@given(col=st.sampled_from(["t_oa_c", "t_ra_c", "t_chws_c", "t_tes_l05_c"]))
def test_fahrenheit_converted(bas, col):
    f = bas.copy()
    f[col] = f[col] * 1.8 + 32.0
    out, rep = check_bas(f)
    np.testing.assert_allclose(out[col].to_numpy(), bas[col].to_numpy(), atol=1e-9)
    assert any(col in n and "°F" in n for n in rep["notes"])


@HYP
@given(col=st.sampled_from(["rh_ra_pct", "rh_oa_pct", "valve_pct"]))
def test_fractions_converted(bas, col):
    f = bas.copy()
    f[col] = f[col] / 100.0
    out, rep = check_bas(f)
    np.testing.assert_allclose(out[col].to_numpy(), bas[col].to_numpy(), atol=1e-9)
    assert any(col in n and "fraction" in n for n in rep["notes"])


@HYP
@given(col=st.sampled_from(["t_oa_c", "m_tes_kgs", "t_tes_l12_c", "q_hp_kw"]), row=st.integers(0, 8000),
       text=st.sampled_from(["n/a", "ERR", "12,5", "--"]))
def test_text_in_numbers_named(bas, col, row, text):
    f = bas.copy().astype({col: object})
    f.iloc[row, f.columns.get_loc(col)] = text
    with pytest.raises(BASError, match=re.escape(f"column '{col}' holds text at rows {f.index[row]}")):
        check_bas(f)


@HYP
@given(row=st.integers(1, 8000))
def test_repeated_time_refused(bas, row):
    f = bas.reset_index()
    f.loc[row, "time"] = f.loc[row - 1, "time"]
    with pytest.raises(BASError, match="repeats times"):
        check_bas(f)


@HYP
@given(col=st.sampled_from([p.name for p in SCHEMA if p.required]))
def test_missing_required_named(bas, col):
    with pytest.raises(BASError, match=rf"missing required column\(s\) \['{col}'\]"):
        check_bas(bas.drop(columns=col))


@HYP
@given(start=st.integers(100, 7000), n=st.integers(1, 40))
def test_gaps_filled_or_day_left_out(bas, start, n):
    f = bas.drop(index=bas.index[start:start + n])
    out, rep = check_bas(f)
    day = bas.index[start].date()
    if n * STEP_MIN <= MAX_FILL_MIN:
        assert rep["days_left_out"] == []
        assert len(out) == len(bas) and out[[p.name for p in SCHEMA if p.required]].notna().all().all()
    else:
        assert str(day) in rep["days_left_out"] and day not in set(out.index.date)


def test_stuck_sensor_made_gap(bas):
    f = bas.copy()
    day = f.loc["2025-07-15"]
    on = day.index[day["fan_on"] > 0.5]
    f.loc[on, "t_ra_c"] = 24.0
    out, rep = check_bas(f)
    assert any("stuck" in n and "t_ra_c" in n for n in rep["notes"])
    assert "2025-07-15" in rep["days_left_out"]


def test_one_minute_data_averaged(bas):
    f = bas
    one = f.reindex(pd.date_range(f.index[0], f.index[-1] + pd.Timedelta(minutes=4), freq="1min", name="time"),
                    method="ffill")
    out, rep = check_bas(one)
    np.testing.assert_allclose(out["t_oa_c"].to_numpy(), f["t_oa_c"].to_numpy(), atol=1e-9)
    assert any("1-min" in n for n in rep["notes"])


def test_too_few_days_refused(bas):
    with pytest.raises(BASError, match="operating day"):
        check_bas(bas.loc["2025-07-01":"2025-07-10"])


def test_naive_and_unsorted_times_noted(bas):
    f = bas.reset_index()
    f["time"] = f["time"].dt.tz_localize(None)
    f = f.sample(frac=1.0, random_state=0)
    out, rep = check_bas(f)
    assert out.index.tz is not None and out.index.is_monotonic_increasing
    assert any("Asia/Seoul" in n for n in rep["notes"]) and "rows sorted by time" in rep["notes"]


def test_bad_status_refused(bas):
    f = bas.copy()
    f.iloc[500, f.columns.get_loc("fan_on")] = 3.0
    with pytest.raises(BASError, match="'fan_on' must be 0/1"):
        check_bas(f)


def test_missing_layers_interpolated_in_height(bas):
    from tescharge.surrogates.tes import LAYER_COLUMNS

    ref = bas[list(LAYER_COLUMNS)].mean(axis=1).to_numpy()
    keep = [LAYER_COLUMNS[i] for i in (0, 5, 10, 15)]
    out, rep = check_bas(bas.drop(columns=[c for c in LAYER_COLUMNS if c not in keep]))
    err = out[list(LAYER_COLUMNS)].mean(axis=1).to_numpy() - ref
    assert np.sqrt(np.mean(err ** 2)) < 0.5 and any("interpolated in height" in n for n in rep["notes"])
    out, rep = check_bas(bas.drop(columns=list(LAYER_COLUMNS)))  # the top and bottom sensors stand in
    assert any("stands in for t_tes_l01_c" in n for n in rep["notes"]) and not rep["warnings"][1:]


def test_no_layer_sensors_energy_balance_said(bas):
    from tescharge.surrogates.tes import LAYER_COLUMNS

    out, rep = check_bas(bas.drop(columns=list(LAYER_COLUMNS) + ["t_tes_top_c", "t_tes_bot_c"]))
    assert any("energy balance" in w for w in rep["warnings"])
    on = (out["fan_on"].to_numpy() > 0.5) & (out.index.date > out.index[0].date())  # the first day: no anchor yet
    t = out.loc[on, "t_tes_l08_c"].to_numpy()
    assert np.isfinite(t).all() and (t > 0).all() and (t < 40).all()
    np.testing.assert_array_equal(out["t_tes_l01_c"].to_numpy(), out["t_tes_l16_c"].to_numpy())


# --- the nameplate --------------------------------------------------------------------------------------------
def test_example_nameplate_is_the_virtual_building():
    from tescharge.emulator.config import BuildingConfig
    from tescharge.surrogates.data import SUPPLY_AIR_M3H
    from tescharge.surrogates.tes import VOLUME_M3

    plate, cfg = load_nameplate(), BuildingConfig()
    assert plate.supply_air_m3h == SUPPLY_AIR_M3H and plate.volume_m3 == VOLUME_M3
    assert (plate.occupied_start_hour, plate.occupied_stop_hour, plate.setpoint_c) == (
        cfg.control.start_hour, cfg.control.stop_hour, cfg.control.setpoint_c)
    assert (plate.charge_start_hour, plate.charge_end_hour) == (cfg.heat_pump.window_start_hour,
                                                                cfg.heat_pump.window_end_hour)


@pytest.mark.parametrize("text, match", [
    ("[tank]\nvolume_m3 = -3\n", "tank.volume_m3 = -3 is outside"),
    ("[tank]\nvolume = 300\n", "unknown key tank.volume"),
    ("[pump]\nx = 1\n", r"unknown table \[pump\]"),
    ("[site]\nlatitude_deg = 'north'\n", "site.latitude_deg must be a number"),
    ("[site]\nholidays = 'XX'\n", "not a country"),
    ("[schedule]\noccupied_stop_hour = 7\n", "occupied_stop_hour must be after"),
    ("[tank\n", "not a valid TOML"),
])
def test_bad_nameplate_named(tmp_path, text, match):
    p = tmp_path / "b.toml"
    p.write_text(text)
    with pytest.raises(ConfigError, match=match):
        load_nameplate(p)


# --- a forecast file ------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def forecast_csv(tmp_path_factory):
    from tescharge.weather import load_weather

    w = load_weather("seoul-tmyx", step_min=60, start="2026-07-14", end="2026-07-16")
    path = tmp_path_factory.mktemp("fc") / "forecast.csv"
    pd.DataFrame({"time": _iso(w.index), "t_oa_c": w["t_oa_c"].to_numpy(), "rh_oa_pct": w["rh_oa_pct"].to_numpy(),
                  "ghi_wm2": w["ghi_wm2"].to_numpy()}).to_csv(path, index=False)
    return path


def test_forecast_file_agrees_with_the_weather(forecast_csv):
    a = forecast_day_from_file(forecast_csv, "2026-07-15")
    b = forecast_day_frame("2026-07-15")
    assert list(a.columns) == list(b.columns) and (a.index == b.index).all()
    np.testing.assert_array_equal(a["fan_on"].to_numpy(), b["fan_on"].to_numpy())
    hours = a.index.minute == 0
    np.testing.assert_allclose(a.loc[hours, "t_oa_c"], b.loc[hours, "t_oa_c"], atol=0.3)
    # the façades from GHI alone (Erbs split) against the weather file's own beam and diffuse
    for c in FACADES:
        assert abs(a[c].sum() - b[c].sum()) / b[c].sum() < 0.25


def test_forecast_dew_point_column(forecast_csv, tmp_path):
    from tescharge import psychrometrics as psy

    f = pd.read_csv(forecast_csv)
    p = 101325.0
    w = psy.humidity_ratio(f["t_oa_c"].to_numpy(), f["rh_oa_pct"].to_numpy(), p)
    f["t_dp_c"] = psy.dew_point_from_humidity_ratio_c(w, p)
    path = tmp_path / "dp.csv"
    f.drop(columns="rh_oa_pct").to_csv(path, index=False)
    a, b = read_forecast(path), read_forecast(forecast_csv)
    np.testing.assert_allclose(a["rh_oa_pct"].to_numpy(), b["rh_oa_pct"].to_numpy(), atol=1.0)


@pytest.mark.parametrize("edit, match", [
    (lambda f: f.drop(columns="ghi_wm2"), "missing column"),
    (lambda f: f.drop(columns="rh_oa_pct"), "rh_oa_pct or t_dp_c"),
    (lambda f: f.assign(time=f["time"].str[:19]), "no UTC offset"),
    (lambda f: f.assign(t_oa_c=f["t_oa_c"].astype(object).where(f.index != 5, "hot")), "row 7: 'hot' is not a number"),
    (lambda f: f.assign(t_oa_c=f["t_oa_c"].where(f.index != 3, 95.0)), "row 5: 95 lies outside"),
    (lambda f: f.drop(index=[10]), "regular"),
    (lambda f: f.iloc[:30], "not the whole of 2026-07-15"),
    (lambda f: f.assign(time=f["time"].where(f.index != 2, "tomorrow")), "row 4: 'tomorrow' is not an ISO 8601"),
])
def test_bad_forecast_named(forecast_csv, tmp_path, edit, match):
    path = tmp_path / "bad.csv"
    edit(pd.read_csv(forecast_csv)).to_csv(path, index=False)
    with pytest.raises(ForecastError, match=match):
        forecast_day_from_file(path, "2026-07-15")


# --- the 2018 summer as a new user's building: calibrate -> plan -> judged by the truth ------------------------
@pytest.fixture(scope="module")
def study(quick_experiment):
    """``python experiments/own_building.py --quick``: the emulated June-July 2018 (with a commissioning test)
    written as a user's CSV without truths or façades, calibrated, three August days planned from a forecast file
    and judged in closed loop (the session's run, conftest.quick_experiment)."""
    run = quick_experiment("own_building")
    assert run.rc == 0
    return run.out, json.loads((run.out / "summary.json").read_text())


def test_the_study_command_runs_the_same_study(study, tmp_path, monkeypatch, capsys):
    """``tescharge study own_building --quick --out DIR`` calls the study the script calls, with the same
    arguments, and prints its table (the study itself is not run again)."""
    import tescharge.studies.own_building as ob
    from tescharge.cli import main

    _, doc = study
    seen = {}

    def fake_run(out_dir, **kw):
        seen.update(out_dir=out_dir, **kw)
        return doc

    monkeypatch.setattr(ob, "run", fake_run)
    assert main(["study", "own_building", "--quick", "--out", str(tmp_path / "own")]) == 0
    assert seen["quick"] is True and str(seen["out_dir"]) == str(tmp_path / "own")
    text = capsys.readouterr().out
    assert ob.table_text(doc) in text and f"wrote {tmp_path / 'own'}/" in text


def test_study_calibrates_from_the_users_csv(study):
    out, doc = study
    bas = pd.read_csv(out / "bas.csv", nrows=5)
    assert not any(c.startswith("true_") for c in bas.columns) and "poa_n_wm2" not in bas.columns
    assert doc["checks"]["operating_days"] >= 21 and not doc["checks"]["warnings"]  # the commissioning test varies
    assert any("ghi_wm2" in n for n in doc["checks"]["notes"])
    meta = json.loads((out / "models" / "meta.json").read_text())
    assert meta["source"]["sha256"] and meta["splits"]["tes"]["train"][0] == "2018-06-01"
    assert meta["nameplate"]["volume_m3"] == 273.0 and meta["backoffs"]["values"]["outlet_k"] >= 0


def test_study_judges_the_plans_in_closed_loop(study):
    _, doc = study
    cl = doc["closed_loop"]
    for s in ("conventional", "fixed", "robust"):
        assert cl[f"days_{s}"] == 3 and cl[f"exceed_minutes_{s}"] >= 0
        assert 0 <= cl[f"days_no_worse_{s}"] <= 3
    assert doc["plans"]["fixed"]["optimal"] + doc["plans"]["fixed"]["infeasible"] == 3


def test_plan_from_models_and_forecast(study, capsys):
    from tescharge.cli import main

    out, _ = study
    code = main(["plan", "--models", str(out / "models"), "--forecast", str(out / "forecast.csv"),
                 "--date", "2018-08-22", "--out", str(out / "plan")])
    text = capsys.readouterr().out
    assert code == 0 and "2018-08-22" in text
    plan = json.loads((out / "plan" / "plan.json").read_text())
    assert plan["status"] in ("optimal", "infeasible") and plan["building"]
    assert (out / "plan" / "plan.png").stat().st_size > 10_000 and (out / "plan" / "setpoint.csv").is_file()


def test_overlapping_periods_refused(study):
    from tescharge.planning.own_building import calibrate

    out, _ = study
    with pytest.raises(BASError, match="overlap"):
        calibrate(out / "bas.csv", train=("2018-06-01", "2018-06-30"), test=("2018-06-20", "2018-07-10"))


def test_missing_models_folder_named(tmp_path):
    from tescharge.planning.own_building import load_models

    with pytest.raises(BASError, match="models folder not found"):
        load_models(tmp_path / "nothing")

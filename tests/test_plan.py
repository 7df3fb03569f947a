"""The public contract: ``tescharge.plan()``, its configuration and ``tescharge plan``."""
from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

import tescharge
from tescharge.cli import main
from tescharge.planning.config import SETTINGS_KEYS, ConfigError, load_config
from tescharge.planning.plan import PLAN_FIELDS, TRAJECTORY_COLUMNS

# A day the plan serves in every mode, with room for +20 % load (the tests below check each answer is a charge, not
# an infeasible day): the plan's forecast starts the AHUs at 08:00 (it does not model the building's optimal
# start), so its morning pull-down makes 08-01, once the test day, infeasible.
DAY = "2025-08-26"


@pytest.fixture(scope="module")
def models(submodels):
    return submodels


def test_plan_fixed_and_shaping(models):
    f = tescharge.plan(DAY, models=models)
    s = tescharge.plan(DAY, mode="shaping", models=models)
    assert f.status == s.status == "optimal"
    assert 5.0 <= f.t0_c <= s.t0_c + 1e-6 <= 13.0 + 1e-6
    assert f.stats["plan"]["date"] == DAY and f.stats["plan"]["config"]["horizon.step_min"] == 5
    closed = tescharge.plan(DAY, method="closed-form", models=models)
    assert abs(closed.t0_c - f.t0_c) <= 1e-6


def test_overrides_move_the_answer_the_right_way(models):
    base = tescharge.plan(DAY, models=models).t0_c
    assert tescharge.plan(DAY, overrides={"building.load_scale": 1.2}, models=models).t0_c < base
    assert tescharge.plan(DAY, overrides={"tes.volume_m3": 400.0}, models=models).t0_c > base
    coarse = tescharge.plan(DAY, overrides={"horizon.step_min": 15}, models=models)
    assert coarse.status == "optimal" and len(coarse.trajectory) == 40
    assert abs(coarse.t0_c - base) < 0.5


def test_realistic_forecast_is_seeded(models):
    a = tescharge.plan(DAY, overrides={"forecast.error": "realistic", "forecast.seed": 3}, models=models)
    b = tescharge.plan(DAY, overrides={"forecast.error": "realistic", "forecast.seed": 3}, models=models)
    c = tescharge.plan(DAY, overrides={"forecast.error": "realistic", "forecast.seed": 4}, models=models)
    # the same seed, the same forecast and plan; another seed, another forecast (the charge itself may sit on
    # the 13 °C bound for both)
    assert a.t0_c == b.t0_c
    qa, qb, qc = (r.trajectory["q_tes_kw"].to_numpy() for r in (a, b, c))
    np.testing.assert_array_equal(qa, qb)
    assert not np.allclose(qa, qc)


@pytest.mark.parametrize("overrides, match", [
    ({"comfort.upperk": 1.0}, "unknown key 'comfort.upperk'"),
    ({"coil.shr": "abc"}, "coil.shr must be a float"),
    ({"coil.shr": 2.0}, "coil.shr"),
    ({"horizon.step_min": 7}, "horizon.step_min"),
    ({"forecast.error": "psychic"}, "forecast.error must be one of"),
    (["tes.volume_m3"], "expected key=value"),
])
def test_bad_configuration_is_named(overrides, match):
    with pytest.raises(ConfigError, match=match):
        load_config(overrides=overrides)


def test_config_file_overrides_defaults(tmp_path):
    f = tmp_path / "site.toml"
    f.write_text("[comfort]\nupper_k = 1.5\n[tes]\nvolume_m3 = 300\n")
    cfg = load_config(f, ["comfort.upper_k=2.0"])
    assert cfg["tes.volume_m3"] == 300.0 and cfg["comfort.upper_k"] == 2.0
    (tmp_path / "bad.toml").write_text("[tes\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_config(tmp_path / "bad.toml")


def test_cli_plan_writes_the_contract(tmp_path, capsys):
    rc = main(["plan", "--date", DAY, "--mode", "shaping", "--set", "comfort.upper_k=1.0", "--out", str(tmp_path)])
    assert rc == 0
    out = capsys.readouterr().out
    assert "charge tonight to" in out and "plan.json" in out
    record = json.loads((tmp_path / "plan.json").read_text())
    assert set(PLAN_FIELDS) <= set(record)
    assert record["status"] == "optimal" and record["mode"] == "shaping" and 5 <= record["t0_c"] <= 13
    assert record["config"]["comfort.upper_k"] == 1.0
    traj = pd.read_csv(tmp_path / "trajectory.csv")
    assert list(traj.columns[:len(TRAJECTORY_COLUMNS)]) == list(TRAJECTORY_COLUMNS)
    assert (traj["t_out_c"] <= traj["t_lim_c"] + 1e-6).all()
    assert pd.Timestamp(traj["time"].iloc[0]).tz is not None


def test_cli_refuses_bad_keys_and_dates(tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        main(["plan", "--date", DAY, "--set", "tes.volume=3", "--out", str(tmp_path)])
    assert e.value.code == 2 and "unknown key 'tes.volume'" in capsys.readouterr().err
    with pytest.raises(SystemExit) as e:
        main(["plan", "--date", "2019-08-01", "--weather", "seoul-2018", "--out", str(tmp_path)])
    assert e.value.code == 2 and "own period only" in capsys.readouterr().err


def test_infeasible_plan_is_written_not_raised(tmp_path, models):
    from tescharge.planning.plan import write_plan

    r = tescharge.plan(DAY, overrides={"building.load_scale": 3.0}, models=models)
    assert r.status == "infeasible" and math.isnan(r.t0_c) and r.shortfall_k > 0
    write_plan(r, tmp_path)
    record = json.loads((tmp_path / "plan.json").read_text())
    assert record["t0_c"] is None and record["status"] == "infeasible" and record["shortfall_k"] > 0


@pytest.mark.parametrize("command", ["plan --date 2025-08-01", "season"])
def test_cli_names_a_missing_weather_file(tmp_path, capsys, command):
    with pytest.raises(SystemExit) as e:
        main(command.split() + ["--weather", str(tmp_path / "nowhere.epw"), "--out", str(tmp_path / "out")])
    assert e.value.code == 2 and "nowhere.epw" in capsys.readouterr().err


def test_robust_scenarios_from_seeded_forecasts(models):
    one = tescharge.plan(DAY, mode="robust", models=models)
    many = tescharge.plan(DAY, mode="robust", overrides={"robust.scenarios": 3}, models=models)
    closed = tescharge.plan(DAY, mode="robust", method="closed-form", overrides={"robust.scenarios": 3},
                            models=models)
    assert many.status == closed.status == "optimal"
    assert many.t0_c <= one.t0_c + 1e-9  # every scenario must be served: never warmer than the nominal one
    assert abs(many.t0_c - closed.t0_c) <= 1e-6
    assert set(many.trajectory["scenario"]) == {0, 1, 2}
    with pytest.raises(ConfigError, match="robust.scenarios"):
        load_config(overrides={"robust.scenarios": 0})


@pytest.mark.parametrize("key, name", list(SETTINGS_KEYS.items()))
def test_every_setting_is_refused_outside_its_physical_range(key, name):
    """Each setting's range (``Settings.RANGES``, documented in plan_defaults.toml): its ends are accepted, a
    value just outside or absurdly far is refused with the key and the range named, before any solve."""
    from tescharge.formulation.settings import Settings

    lo, hi, _ = Settings.RANGES[name]
    for ok in (lo, hi, 0.5 * (lo + hi)):
        assert load_config(overrides={key: ok}).values[key] == ok
    for bad in (hi + 1e-6 * max(1.0, abs(hi)), lo - 1e-6 * max(1.0, abs(lo)), 1e9, -1e9):
        with pytest.raises(ConfigError, match=key.replace(".", r"\.")) as err:
            load_config(overrides={key: bad})
        assert f"{lo:g}" in str(err.value) and f"{hi:g}" in str(err.value)


def test_an_absurd_setting_is_a_clear_error_on_the_command_line():
    from tescharge.cli import main

    with pytest.raises(SystemExit) as err:
        main(["plan", "--date", DAY, "--mode", "robust", "--set", "building.load_scale=1e9"])
    assert err.value.code == 2

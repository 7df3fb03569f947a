"""The realism report in quick mode (one July week, 2 spin-up days): the session's run of
``python experiments/emulator_report.py --quick`` (conftest.quick_experiment); the script's
arguments are checked without re-running.

Runtime: one quick emulation (about 5 s) and two report writes (about 3 s each).
"""
from __future__ import annotations

import importlib.util
import io
import json
import math
import struct
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from matplotlib.figure import Figure

from tescharge import psychrometrics as psy
from tescharge import real_tank
from tescharge.emulator import CONVENTIONAL_CHARGE_C
from tescharge.emulator.plant import heat_pump_cop
from tescharge.studies import emulator_report as er

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
SCRIPT = Path(__file__).resolve().parents[1] / "experiments" / "emulator_report.py"


def _blank_png_size(path: Path) -> int:
    """Size of the PNG that an empty figure of ``path``'s pixel size writes at the report's DPI [bytes]:
    what a blank canvas costs, the baseline a drawn figure must exceed."""
    width, height = struct.unpack(">II", path.read_bytes()[16:24])  # the IHDR chunk [px]
    buf = io.BytesIO()
    Figure(figsize=(width / er.DPI, height / er.DPI)).savefig(buf, format="png", dpi=er.DPI)
    return len(buf.getvalue())


@pytest.fixture(scope="module")
def quick(quick_experiment):
    """``python experiments/emulator_report.py --quick`` (seed 0): the session's run (conftest.quick_experiment)."""
    run = quick_experiment("emulator_report")
    result, outputs = run.returned
    return result, outputs, run.out


def test_period_of_quick_and_full_runs():
    assert er.season_period(quick=True) == (pd.Timestamp("2025-07-01"), pd.Timestamp("2025-07-07"), 2)
    assert er.season_period() == (pd.Timestamp("2025-07-01"), pd.Timestamp("2025-08-31"), 7)
    assert er.season_period("seoul-2018")[0].year == 2018


def test_figures_are_written_and_non_empty(quick):
    _, outputs, out = quick
    for name in er.FIGURE_FILES:
        path = out / name
        assert path.is_file(), name
        head = path.read_bytes()[:8]
        assert head == PNG_MAGIC, name
        assert path.stat().st_size > _blank_png_size(path), name  # a drawn figure, not a blank canvas
    assert {p.name for p in outputs.files} >= set(er.FIGURE_FILES) | {"season_figures.csv", "summary.md",
                                                                        "summary.json"}


def test_summary_json_has_finite_figures(quick):
    result, _, out = quick
    payload = json.loads((out / "summary.json").read_text())
    assert payload["run"]["quick"] is True
    assert payload["run"]["start"] == "2025-07-01" and payload["run"]["end"] == "2025-07-07"
    figs = payload["figures"]
    for key in ("days", "operating_days", "building_daily_kwh_min", "building_daily_kwh_median",
                "building_daily_kwh_max", "peak_reference_demand_kw", "peak_building_coil_kw",
                "collapse_days", "mean_potential_k", "tank_capacity_kwh_per_k", "hp_cop_season",
                "charge_kwh_day_mean", "charge_kwh_day_max", "discharge_kwh_day_mean",
                "discharge_kwh_day_min", "discharge_kwh_day_max", "mean_t_tes_start_c", "mean_t_tes_end_c",
                "mean_t_chws_fan_on_c", "share_limit_above_dew_point"):
        assert key in figs, key
        assert isinstance(figs[key], (int, float)) and math.isfinite(figs[key]), (key, figs[key])
    assert figs["days"] == 7
    assert figs["collapse_days"] == int(result.daily["collapsed"].sum())
    # the report's potential is the season figure's, and the histogram's data
    assert figs["mean_potential_k"] == pytest.approx(float(np.mean(er.potential_k(result))), rel=1e-12)
    # The season COP is charge over electricity, a weighted (harmonic) mean of the days' COPs; the stated
    # cycle (HeatPumpConfig) bounds it: above its COP with tower water at the warmest dry bulb of the
    # charging points (the wet bulb is below it; +0.5 K for the points' noise, about 0.05 K, and the
    # minutes inside a 5-min point), below its COP at the tower's coldest condenser water.
    daily, hp = result.daily, result.config.heat_pump
    cop = figs["hp_cop_season"]
    assert cop == pytest.approx(daily["charge_kwh"].sum() / daily["hp_electricity_kwh"].sum(), rel=1e-12)
    assert daily["hp_cop_mean"].min() <= cop <= daily["hp_cop_mean"].max()
    charging = result.bas["hp_on"].to_numpy() > 0
    warmest_c = float(result.bas["t_oa_c"].to_numpy()[charging].max()) + 0.5
    coldest_tower_wb = hp.min_condenser_water_c - hp.tower_approach_k
    assert heat_pump_cop(CONVENTIONAL_CHARGE_C, warmest_c, hp) < cop
    assert cop < heat_pump_cop(CONVENTIONAL_CHARGE_C, coldest_tower_wb, hp)
    # The tank's M c_p from its stated volume [kWh/K], and the design's figure given to the whole kWh/K.
    tank = result.config.tank
    assert figs["tank_capacity_kwh_per_k"] == pytest.approx(
        tank.volume_m3 * psy.WATER_DENSITY_KG_M3 * psy.CP_WATER_KJ_PER_KGK / 3600.0, rel=1e-12)
    assert figs["tank_capacity_kwh_per_k"] == pytest.approx(er.TANK_KWH_PER_K_TARGET, abs=0.5)
    keys = {row["key"] for row in payload["targets"]}
    assert {"building_daily_kwh", "peak_reference_demand_kw", "collapse_days", "mean_potential_k",
            "median_tank_discharge_kwh_per_day", "share_ref_coil_above_60pct", "tank_capacity_kwh_per_k"} <= keys


def test_summary_json_carries_the_paper_regime_figures(quick):
    result, outputs, out = quick
    payload = json.loads((out / "summary.json").read_text())
    figs, regime = payload["figures"], payload["regime"]
    assert tuple(regime) == er.REGIME_KEYS == ("mean_potential_k", "median_tank_discharge_kwh_per_day",
                                               "collapse_days", "share_ref_coil_above_60pct")
    for key in er.REGIME_KEYS:
        assert isinstance(figs[key], (int, float)) and math.isfinite(figs[key]), key
        assert regime[key]["value"] == figs[key]
        assert regime[key]["meets"] == "n/a"  # a week cannot judge a season target
    op = result.daily[result.daily["operating"]]
    assert figs["median_tank_discharge_kwh_per_day"] == pytest.approx(float(op["discharge_kwh"].median()))
    bas = result.bas
    on = bas["fan_on"].to_numpy() > 0
    share = float((bas["true_q_coil_kw"].to_numpy()[on] > er.REF_COIL_HIGH_LOAD
                   * result.config.coil.rated_capacity_kw).mean())
    assert figs["share_ref_coil_above_60pct"] == pytest.approx(share)
    assert 0.0 <= share <= 1.0
    assert "The paper's regime" in (out / "summary.md").read_text()


@pytest.mark.parametrize("values, verdict", [
    (dict(mean_potential_k=4.5, median_tank_discharge_kwh_per_day=3000.0, collapse_days=9,
          share_ref_coil_above_60pct=0.12), "yes"),
    (dict(mean_potential_k=9.3, median_tank_discharge_kwh_per_day=3900.0, collapse_days=2,
          share_ref_coil_above_60pct=0.06), "no"),
])
def test_target_table_judges_the_paper_regime_on_a_season(quick, values, verdict):
    _, outputs, _ = quick
    fig = dict(outputs.figures, days=62, operating_days=43, **values)
    rows = er.target_table(fig).set_index("key")
    for key in er.REGIME_KEYS:
        assert rows.loc[key, "meets"] == verdict, (key, rows.loc[key].to_dict())
    assert "3.5-5.5" in rows.loc["mean_potential_k", "target"]
    assert "2,500-3,800" in rows.loc["median_tank_discharge_kwh_per_day", "target"]
    assert "6-14 of 43" in rows.loc["collapse_days", "target"]
    assert ">= 10%" in rows.loc["share_ref_coil_above_60pct", "target"]
    # the collapse span scales with the period's operating days: 6-14 of 43 is 3-7 of 21.5
    half = er.target_table(dict(fig, days=31, operating_days=21, collapse_days=8)).set_index("key")
    assert half.loc["collapse_days", "meets"] == "no"
    half = er.target_table(dict(fig, days=31, operating_days=21, collapse_days=5)).set_index("key")
    assert half.loc["collapse_days", "meets"] == "yes"


def test_table_has_a_verdict_and_a_reason(quick):
    _, _, out = quick
    table = pd.read_csv(out / "season_figures.csv", keep_default_na=False)
    assert list(table.columns) == ["key", "figure", "unit", "emulator", "target", "meets", "rule", "note"]
    assert set(table["meets"]) <= {"yes", "no", "partly", "n/a"}
    # a one-week run cannot judge the season targets
    assert table.set_index("key").loc["collapse_days", "meets"] == "n/a"
    pot = table.set_index("key").loc["mean_potential_k"]
    assert "4.52" in pot["target"]
    if pot["meets"] == "no":
        assert "part load" in pot["note"] and "dry" in pot["note"]


def test_summary_md_names_the_figures_and_the_real_tank(quick):
    _, outputs, out = quick
    text = (out / "summary.md").read_text()
    assert "QUICK" in text
    for name in er.FIGURE_FILES:
        assert name in text
    if real_tank.available():
        assert "thermocline_layers_real" in outputs.figures
        assert "real tank" in text.lower()
    else:
        assert any("real tank panel skipped" in n for n in outputs.notes)


def test_real_tank_panel_is_skipped_with_a_note_when_absent(quick, tmp_path, monkeypatch):
    result, _, _ = quick
    monkeypatch.setenv(real_tank.ENV_VAR, str(tmp_path / "nowhere"))
    outputs = er.write_report(result, tmp_path / "out")
    assert any("real tank panel skipped" in n for n in outputs.notes)
    assert "real tank panel skipped" in (tmp_path / "out" / "summary.md").read_text()
    layers = tmp_path / "out" / "tank_layers.png"
    assert layers.stat().st_size > _blank_png_size(layers)
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["days_shown"]["real_tank_day"] is None


def test_pick_days_says_when_none_collapsed(quick):
    result, _, _ = quick
    shown = er.pick_days(result)
    assert 1 <= len(shown.window) <= 3
    assert all(bool(result.daily.loc[d, "operating"]) for d in shown.window)
    if result.daily["collapsed"].any():
        assert shown.collapsed is not None and bool(result.daily.loc[shown.collapsed, "collapsed"])
    # a result with no collapse at all: the fallback and the note
    daily = result.daily.copy()
    daily["collapsed"] = False
    fake = type(result)(bas=result.bas, daily=daily, trace=None, config=result.config, seed=result.seed,
                        meta=dict(result.meta))
    shown = er.pick_days(fake)
    assert shown.collapsed is None and shown.fallback is not None
    assert "no day collapsed in the period" in shown.notes


def test_script_is_a_thin_front_end(quick, tmp_path, monkeypatch, capsys):
    spec = importlib.util.spec_from_file_location("emulator_report_script", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    result, outputs, _ = quick
    seen = {}

    def fake_run_report(out_dir, **kw):
        seen.update(out_dir=out_dir, **kw)
        return result, outputs

    monkeypatch.setattr(module, "run_report", fake_run_report)
    assert module.main(["--quick", "--out", str(tmp_path), "--seed", "3"]) == 0
    assert seen["quick"] is True and seen["seed"] == 3 and Path(seen["out_dir"]) == tmp_path
    assert seen["weather"] == "seoul-tmyx"
    assert "mean potential" in capsys.readouterr().out
    assert "sys.path" not in SCRIPT.read_text()

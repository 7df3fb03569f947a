"""Tests of tescharge.real_tank, the reader of the real stratified tank.

The data have no licence and are never copied into the project: the tests read
them from the shared folder (or ``$TESCHARGE_TES_PLANT_DIR``) and skip, with
the reason, when they are absent.  The malformed-file tests write a damaged copy
into pytest's tmp_path only.
"""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from tescharge import real_tank as rt
from tescharge.studies.validation.tes import MIXING_FORMS, mixing_outlet_metrics, outlet_bottom_baseline_c

needs_data = pytest.mark.skipif(
    not rt.available(),
    reason=f"real tank data absent: set ${rt.ENV_VAR} or put {rt.TES_FILE} in <repo>/../shared/data/tes_plant",
)

RHO_CP_KJ_M3K = 999.7 * 4.186  # water near 8 C [kJ/(m3 K)]


@pytest.fixture(scope="module")
def tank():
    if not rt.available():
        pytest.skip("real tank data absent")
    return rt.read_real_tank()


# ---------------------------------------------------------------------------
# location, absence
# ---------------------------------------------------------------------------
def test_env_var_overrides_and_absence_is_clear(tmp_path, monkeypatch):
    monkeypatch.setenv(rt.ENV_VAR, str(tmp_path))
    assert rt.tes_plant_dir() is None
    assert not rt.available()
    with pytest.raises(FileNotFoundError, match=rt.TES_FILE):
        rt.read_real_tank()
    with pytest.raises(FileNotFoundError, match="real tank data"):
        rt.read_real_tank(tmp_path)


@needs_data
def test_env_var_points_to_the_data(monkeypatch):
    folder = rt.tes_plant_dir()
    monkeypatch.setenv(rt.ENV_VAR, str(folder))
    assert rt.tes_plant_dir() == folder.resolve()


# ---------------------------------------------------------------------------
# shape and index
# ---------------------------------------------------------------------------
@needs_data
def test_shape_21_days_at_5_min(tank):
    layers = [c for c in tank.columns if c.startswith("t_l")]
    assert layers == list(rt.LAYER_COLUMNS) and len(layers) == 16
    assert len(tank) == 21 * 288 + 1  # both end points, 300 s apart
    steps = tank.index.to_series().diff().dropna().dt.total_seconds()
    assert (steps == 300).all()
    assert str(tank.index.tz) == "Asia/Seoul"
    assert tank.index[0] == pd.Timestamp("2025-03-25", tz="Asia/Seoul")  # day 83 of a non-leap year
    for col in ("t_avg_c", "t_return_c", "t_supply_c", "flow_ls", "flow_discharge_ls", "mode"):
        assert col in tank.columns
    assert set(tank["mode"]) == {"charge", "discharge", "idle"}


@needs_data
def test_average_is_the_mean_of_the_16_layers(tank):
    # The logger's average is the plain arithmetic mean of the 16 sensors: the
    # largest difference found is 5e-15 K, double round-off of a 16-term sum.
    # 1e-9 K is far above round-off and far below the sensors' 0.01 K resolution,
    # so a weighted mean or a separate sensor would fail it.
    mean16 = tank[list(rt.LAYER_COLUMNS)].mean(axis=1)
    assert np.abs(tank["t_avg_c"] - mean16).max() < 1e-9


@needs_data
def test_layers_are_stably_stratified_top_to_bottom(tank):
    # Warm over cold when the tank rests: the top-minus-bottom difference is
    # positive on (almost) every idle step; an inverted column order would make it negative.
    idle = tank["mode"] == "idle"
    dt_k = tank.loc[idle, "t_l01_c"] - tank.loc[idle, "t_l16_c"]
    assert (dt_k > 0).mean() > 0.95
    assert dt_k.median() > 3.0


# ---------------------------------------------------------------------------
# the sign of the flow
# ---------------------------------------------------------------------------
@needs_data
def test_discharge_warms_the_tank_and_charge_cools_it(tank):
    mean16 = tank[list(rt.LAYER_COLUMNS)].mean(axis=1)
    rate_k_h = mean16.diff().shift(-1) * 12.0  # change over the step that starts here [K/h]
    dis = tank["mode"] == "discharge"
    chg = tank["mode"] == "charge"
    idle = tank["mode"] == "idle"
    assert dis.sum() > 1000 and chg.sum() > 1000 and idle.sum() > 1000
    # the sign, and against the resting tank's own drift (its standing gains, the baseline): discharging returns
    # warm water, so the tank warms faster than at rest; charging cools it, below its resting drift
    assert rate_k_h[dis].mean() > max(0.0, rate_k_h[idle].mean())
    assert rate_k_h[chg].mean() < min(0.0, rate_k_h[idle].mean())
    assert (tank.loc[dis, "flow_discharge_ls"] > 0).all()
    assert (tank.loc[chg, "flow_discharge_ls"] < 0).all()


@needs_data
def test_energy_balance_gives_the_stated_volume(tank):
    # d(t_avg)/dt = flow * (t_return - t_supply) / V + b: fitted with the
    # established sign the volume is positive and near the stated 2,650 m3
    # (fit 2,603 m3); 10 % allows for the pipe sensors' bias at part flow.
    t = tank["t_avg_c"].to_numpy()
    q = (tank["flow_discharge_ls"] * 1e-3 * (tank["t_return_c"] - tank["t_supply_c"])).to_numpy()  # m3 K/s
    rate = np.diff(t) / 300.0
    x = np.c_[q[:-1], np.ones(len(rate))]
    (a, _b), *_ = np.linalg.lstsq(x, rate, rcond=None)
    volume_m3 = 1.0 / a
    assert volume_m3 == pytest.approx(2650.0, rel=0.10)


@needs_data
def test_plant_mode_agrees_with_the_flow_sign(tank):
    plant = rt.read_real_plant()
    assert plant.index.equals(tank.index)
    table = pd.crosstab(plant["plant_mode"], tank["mode"])
    assert table.loc["charge", "charge"] == (tank["mode"] == "charge").sum()
    assert table.loc["discharge", "discharge"] == (tank["mode"] == "discharge").sum()
    assert table.loc[["off", "chiller_direct"], ["charge", "discharge"]].to_numpy().sum() == 0


@needs_data
def test_building_load_is_flow_times_delta_t(tank):
    # The logger's load is V*rho*c_p*dT with rho*c_p = 4,182.7448 J/(L K) exactly;
    # 1e-6 relative is round-off of the text values' 15 significant digits.
    plant = rt.read_real_plant()
    dis = (plant["plant_mode"] == "discharge") & (tank["flow_ls"] > 1.0)
    dis &= (tank["t_return_c"] - tank["t_supply_c"]).abs() > 0.5
    expected = tank["flow_ls"] * 4.1827448 * (tank["t_return_c"] - tank["t_supply_c"])
    np.testing.assert_allclose(plant.loc[dis, "q_building_kw"], expected[dis], rtol=1e-6)
    direct = (plant["plant_mode"] == "chiller_direct") & (plant["flow_chiller_building_ls"] > 1.0)
    direct &= (plant["t_building_return_c"] - plant["t_chiller_supply_c"]).abs() > 0.5
    expected = plant["flow_chiller_building_ls"] * 4.1827448 * (
        plant["t_building_return_c"] - plant["t_chiller_supply_c"])
    np.testing.assert_allclose(plant.loc[direct, "q_building_kw"], expected[direct], rtol=1e-6)


@needs_data
def test_discharge_days_are_complete_days(tank):
    days = rt.discharge_days(tank)
    assert len(days) == 21
    assert days.iloc[0] > 1000.0  # m3: the biggest day moves over a third of the tank
    assert days.is_monotonic_decreasing


@needs_data
def test_the_one_flow_gap_is_found_and_its_day_left_out(tank):
    # 14 April 08:25-10:15: plant mode "discharge", flow logged 0, yet the tank warms.
    plant = rt.read_real_plant()
    gaps = rt.flow_gaps(tank, plant)
    assert gaps.sum() == 23
    assert set(gaps.index[gaps.to_numpy()].date) == {pd.Timestamp("2025-04-14").date()}
    rise = tank["t_avg_c"].diff().shift(-1)[gaps].sum()
    assert rise > 0.5  # K: discharging, not idle
    days = rt.discharge_days(tank, plant)
    assert len(days) == 20 and pd.Timestamp("2025-04-14").date() not in set(days.index)


# ---------------------------------------------------------------------------
# malformed files
# ---------------------------------------------------------------------------
def _damaged_copy(tmp_path, edit):
    src = rt.tes_plant_dir() / rt.TES_FILE
    lines = src.read_text().splitlines()
    lines = edit(lines)
    (tmp_path / rt.TES_FILE).write_text("\n".join(lines) + "\n")
    return tmp_path


@needs_data
def test_non_number_names_file_row_and_column(tmp_path):
    def edit(lines):
        fields = lines[11].split()  # line 12 of the file = data row 10
        fields[5] = "abc"            # column 5 = layer 5
        lines[11] = " ".join(fields)
        return lines

    folder = _damaged_copy(tmp_path, edit)
    with pytest.raises(ValueError) as err:
        rt.read_real_tank(folder)
    msg = str(err.value)
    assert rt.TES_FILE in msg and "line 12" in msg and "data row 10" in msg
    assert "column 5" in msg and "t_l05_c" in msg and "'abc'" in msg


@needs_data
def test_short_row_and_bad_count_and_bad_header(tmp_path):
    def short(lines):
        lines[20] = " ".join(lines[20].split()[:-1])
        return lines

    with pytest.raises(ValueError, match=r"line 21 \(data row 19\): 20 values, expected 21"):
        rt.read_real_tank(_damaged_copy(tmp_path, short))
    with pytest.raises(ValueError, match="data rows, the header declares"):
        rt.read_real_tank(_damaged_copy(tmp_path, lambda lines: lines[:-5]))
    with pytest.raises(ValueError, match="line 2 must read"):
        rt.read_real_tank(_damaged_copy(tmp_path, lambda lines: [lines[0], "tab1 6049 21"] + lines[2:]))


@needs_data
def test_time_going_back_and_implausible_value(tmp_path):
    def back(lines):
        fields = lines[100].split()
        fields[0] = "7171200.0"
        lines[100] = " ".join(fields)
        return lines

    with pytest.raises(ValueError, match=r"line 101 \(data row 99\), column 0 \(time_s\).*does not increase"):
        rt.read_real_tank(_damaged_copy(tmp_path, back))

    def hot(lines):
        fields = lines[50].split()
        fields[18] = "99.0"
        lines[50] = " ".join(fields)
        return lines

    with pytest.raises(ValueError, match=r"line 51 \(data row 49\), column 18 \(t_return_c\): 99"):
        rt.read_real_tank(_damaged_copy(tmp_path, hot))


# ---------------------------------------------------------------------------
# the TES outlet forms on the real tank, leave one day out
# ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def outlet_scores(tank):
    return mixing_outlet_metrics(tank)


def test_bottom_baseline_form_is_the_mixing_form_for_a_fully_charged_tank():
    # With the bottom layer equal to the layer mean (a fully charged tank) the variant is the
    # mixing form of tes.py, to round-off; with a colder bottom it starts colder.
    from tescharge.surrogates.tes import outlet_mixing_c

    coef = (2.5, -0.8, -0.5, 0.3)
    t_avg = np.linspace(6.0, 14.0, 17)
    for t0 in (5.0, 6.0, 8.5):
        np.testing.assert_allclose(outlet_bottom_baseline_c(t0, t0, t_avg, coef), outlet_mixing_c(t0, t_avg, coef),
                                   rtol=0, atol=1e-12)
    assert outlet_bottom_baseline_c(8.0, 4.3, 8.0, coef) < outlet_mixing_c(8.0, 8.0, coef) - 3.0


@needs_data
def test_outlet_scores_are_finite_for_every_form(outlet_scores):
    r = outlet_scores
    assert set(r["forms"]) == set(MIXING_FORMS)
    n_steps = {b["all_steps"]["n"] for b in r["forms"].values()}
    assert len(n_steps) == 1 and n_steps.pop() > 10 * r["n_days"]  # every form scored on the same steps
    for form, blocks in r["forms"].items():
        assert blocks["peak"]["n"] == r["n_days"] >= 8, form
        for part in ("peak", "all_steps", "peak_static", "all_steps_static"):
            for key in ("cvrmse_pct", "nmbe_pct", "rmse_c"):
                assert np.isfinite(blocks[part][key]), (form, part, key)


@needs_data
def test_leave_one_day_out_never_trains_on_the_held_out_day(outlet_scores):
    r = outlet_scores
    dates = set(r["dates"])
    assert len(r["folds"]) == r["n_days"] == len(dates)
    assert not dates & set(r["excluded_dates"])
    for fold in r["folds"]:
        train = set(fold["train_dates"])
        assert fold["held_out"] not in train
        assert train | {fold["held_out"]} == dates  # every other day, and only those


@needs_data
def test_garbling_the_held_out_day_leaves_its_fold_fit_unchanged(tank, outlet_scores):
    # By construction: spoil the held-out day's outlet and return pipes by +5 K; the fold's
    # coefficients (all forms) and volume must not move, while its score must.
    day = outlet_scores["dates"][0]
    spoilt = tank.copy()
    on_day = spoilt.index.date == pd.Timestamp(day).date()
    spoilt.loc[on_day, ["t_supply_c", "t_return_c"]] += 5.0
    r = mixing_outlet_metrics(spoilt, held_out=[day])
    clean = next(f for f in outlet_scores["folds"] if f["held_out"] == day)
    fold = r["folds"][0]
    assert fold["held_out"] == day and fold["train_dates"] == clean["train_dates"]
    assert fold["volume_m3"] == pytest.approx(clean["volume_m3"], rel=1e-12)
    for form in MIXING_FORMS:
        # deterministic fits on identical data; 1e-6 allows the solvers' last digits
        np.testing.assert_allclose(fold["coef"][form], clean["coef"][form], rtol=1e-6, atol=1e-9)
    assert r["forms"]["eq13"]["all_steps"]["mbe_c"] > 3.0  # the held-out outlet did change (+5 K)


@needs_data
def test_eq13_figures_are_those_of_real_tank_metrics(tank, outlet_scores):
    # Same days, peak steps, flush steps and folds: the eq. 13 peak block is real_tank_metrics'.
    from tescharge.studies.validation.tes import real_tank_metrics

    ref = real_tank_metrics(tank)
    assert ref["dates"] == outlet_scores["dates"]
    ours = outlet_scores["forms"]["eq13"]["peak"]
    for key in ("cvrmse_pct", "nmbe_pct", "rmse_c"):
        assert ours[key] == pytest.approx(ref["cv"]["peak"][key], rel=1e-9, abs=1e-12)


@needs_data
def test_the_bottom_charge_forms_beat_eq13_where_the_layer_mean_form_does_not(outlet_scores):
    # Leave one day out, eq. 12 forecast, peak steps. Two comparisons against eq. 13 scored on the same folds (the
    # baseline), and the target for the real tank's mixing form, peak CV(RMSE) <= 6 %
    # (submodel_validation.TARGETS["real_tank_mixing_peak_cvrmse_pct"]).
    f = outlet_scores["forms"]
    eq13 = f["eq13"]["peak"]["cvrmse_pct"]
    assert f["mixing"]["peak"]["cvrmse_pct"] > eq13  # the real tank starts partly charged
    for form in ("mixing_t0_bottom", "mixing_bottom_baseline"):
        assert f[form]["peak"]["cvrmse_pct"] < min(eq13, 6.0), form
        # and on the measured layer mean (every step, no forecast): the bottom-charge forms beat eq. 13 there too
        assert f[form]["all_steps_static"]["rmse_c"] < f["eq13"]["all_steps_static"]["rmse_c"], form

"""The oracle: the warmest charge the emulated building takes without a worse day than conventional.

The oracle over several working days is the one the closed-loop study's quick run computes (Tue 15 - Fri 18 July,
two spin-up days, seed 0: ``experiments/closed_loop.py --quick``, the session's run of tests/test_experiments.py):
its store is copied and read back here, and the resume is tried on the copy. The weekend block is searched here.
"""
from __future__ import annotations

import shutil

import numpy as np
import pandas as pd
import pytest

from tescharge.emulator import CONVENTIONAL_CHARGE_C, Building
from tescharge.studies import closed_loop_study as cls
from tescharge.studies.closed_loop import TOLERANCE_MIN
from tescharge.studies.oracle import RESOLUTION_K, acceptable, edge_slope, oracle_metrics, search_day

DAYS = cls.case_days(cls.CASES[0], quick=True)  # the closed-loop study's quick days: four working days
SPINUP_DAYS = cls.QUICK_SPINUP_DAYS


def _row(unmet, exceed, end):
    return pd.Series({"unmet_min_all_floors": unmet, "limit_exceed_min": exceed, "t_tes_out_end_c": end})


def test_acceptable_is_no_worse_than_conventional_within_the_tolerance():
    conv = _row(10.0, 3.0, 15.0)
    assert acceptable(_row(15.0, 8.0, 17.0), conv, tolerance_min=5.0, end_limit_c=17.0)
    assert not acceptable(_row(15.5, 0.0, 12.0), conv, tolerance_min=5.0, end_limit_c=17.0)
    assert not acceptable(_row(0.0, 8.5, 12.0), conv, tolerance_min=5.0, end_limit_c=17.0)
    assert not acceptable(_row(0.0, 0.0, 17.2), conv, tolerance_min=5.0, end_limit_c=17.0)
    # a day whose conventional charge breaks the end limit itself: no worse than that
    hot = _row(10.0, 3.0, 18.5)
    assert acceptable(_row(10.0, 3.0, 18.4), hot, tolerance_min=0.0, end_limit_c=17.0)
    assert not acceptable(_row(10.0, 3.0, 18.6), hot, tolerance_min=0.0, end_limit_c=17.0)


def test_the_edge_slope_is_the_exceedance_growth_above_the_oracle():
    t0, ex0 = 7.0, 4.0
    line = [{"charge_setpoint_c": t0 + dx, "limit_exceed_min": ex0 + 80.0 * dx} for dx in (0.5, 1.0, 2.0)]
    near = [{"charge_setpoint_c": t0 + 0.1, "limit_exceed_min": 60.0},  # inside the bracket: left out
            {"charge_setpoint_c": t0 - 1.0, "limit_exceed_min": 0.0},   # below: left out
            {"charge_setpoint_c": t0 + 3.0, "limit_exceed_min": 900.0}]  # beyond the range: left out
    assert edge_slope(line + near, t0, ex0) == pytest.approx(80.0)
    assert np.isnan(edge_slope(near, t0, ex0))
    summ = cls.oracle_edge(pd.DataFrame({"operating": [True, True, True, False],
                                         "edge_exceed_min_per_k": [40.0, 100.0, np.nan, 5.0]}), 5.0)
    assert summ["oracle_edge_days"] == 2 and summ["oracle_edge_min_per_k"] == pytest.approx(70.0)
    assert summ["oracle_edge_tolerance_k"] == pytest.approx(5.0 / 70.0)


def _oracle(store):
    return oracle_metrics("seoul-tmyx", DAYS, seed=cls.SEED, spinup_days=SPINUP_DAYS, store_dir=store)


@pytest.fixture(scope="module")
def oracle(quick_experiment, tmp_path_factory):
    """The closed-loop quick run's oracle, read back from a copy of its store (nothing recomputed)."""
    run = quick_experiment("closed_loop")
    assert run.rc == 0
    store = tmp_path_factory.mktemp("oracle")
    shutil.copytree(run.out / "oracle", store, dirs_exist_ok=True)
    m = _oracle(store)
    assert m.attrs["days_reused"] == len(DAYS) and m.attrs["days_computed"] == 0
    # the study's table is this one (its CSV keeps 6 significant digits)
    study = cls._read_metrics(run.out / "tmy_perfect" / "metrics_oracle.csv")
    np.testing.assert_allclose(study["charge_setpoint_c"].to_numpy(), m["charge_setpoint_c"].to_numpy(), rtol=1e-5)
    return m, store


def test_the_oracle_charge_is_acceptable_and_the_next_warmer_one_is_not(oracle):
    m, _ = oracle
    assert list(m.index) == DAYS
    assert m["operating"].all()
    t0 = m["charge_setpoint_c"]
    assert (t0 >= CONVENTIONAL_CHARGE_C).all() and (t0 <= 13.0).all()
    assert (m["unmet_min_all_floors"] <= m["conventional_unmet_min_all_floors"] + TOLERANCE_MIN).all()
    assert (m["limit_exceed_min"] <= m["conventional_limit_exceed_min"] + TOLERANCE_MIN).all()
    end_limit = np.maximum(17.0, m["conventional_t_tes_out_end_c"])
    assert (m["t_tes_out_end_c"] <= end_limit + 1e-9).all()
    assert (m["trials"] >= 1).all() and (m["trials"] <= 10).all()
    edge = m["edge_exceed_min_per_k"].to_numpy(float)
    assert np.isfinite(edge).any() and (edge[np.isfinite(edge)] >= 0).all()  # a warmer charge never exceeds less
    # the warmer end of the final bracket fails: replay the first day from its own start state
    from tescharge.weather import load_weather

    w = load_weather("seoul-tmyx", step_min=1, start=pd.Timestamp(DAYS[0]) - pd.Timedelta(days=SPINUP_DAYS),
                     end=pd.Timestamp(DAYS[-1]))
    b = Building(w, seed=cls.SEED)
    s = b.initial_state(CONVENTIONAL_CHARGE_C)
    while b.day_of(s) < DAYS[0]:
        _, s = b.run_day(s, CONVENTIONAL_CHARGE_C, keep_trace=False)
    t, row, _, trials, _ = search_day(b, s)
    assert t == pytest.approx(t0.iloc[0], abs=1e-12)
    failed = [tr["charge_setpoint_c"] for tr in trials if not tr["acceptable"]]
    if t < 13.0:
        assert min(failed) - t <= RESOLUTION_K + 1e-9
    assert row["unmet_min_all_floors"] == m["unmet_min_all_floors"].iloc[0]


def test_the_oracle_resumes_from_its_last_finished_day(oracle):
    m, store = oracle
    folder = next(p for p in store.iterdir() if p.is_dir())
    (folder / "oracle" / f"{DAYS[-1].isoformat()}.json").unlink()
    again = _oracle(store)
    assert again.attrs["days_reused"] == len(DAYS) - 1 and again.attrs["days_computed"] == 1
    pd.testing.assert_frame_equal(again, m)
    # an unreadable state file makes that day (and the ones after it) be redone, not an error
    (folder / "states" / f"{DAYS[-2].isoformat()}.npz").write_bytes(b"not a state")
    third = _oracle(store)
    assert third.attrs["days_reused"] == len(DAYS) - 2 and third.attrs["days_computed"] == 2
    pd.testing.assert_frame_equal(third, m)


def test_the_oracle_refuses_days_that_are_not_consecutive():
    with pytest.raises(ValueError, match="consecutive"):
        oracle_metrics("seoul-tmyx", [DAYS[0], DAYS[2]], spinup_days=1)


def test_a_weekend_is_charged_for_its_monday(tmp_path):
    """Saturday, Sunday and Monday 23-25 Aug: one search over the block, every night of it at Monday's charge,
    judged on the Monday, and warmer than the conventional charge (the Monday is searched, the weekend nights
    only follow it); killed after the Monday was stored but not the Saturday, the resumed run redoes the whole
    block and gives the same table."""
    days = list(pd.date_range("2025-08-23", "2025-08-25").date)
    m = oracle_metrics("seoul-tmyx", days, spinup_days=1, store_dir=tmp_path)
    assert list(m["operating"]) == [False, False, True]
    t0 = m["charge_setpoint_c"].to_numpy()
    assert t0[0] == t0[1] == t0[2] > CONVENTIONAL_CHARGE_C
    assert m["trials"].iloc[0] == m["trials"].iloc[1] == 0 and m["trials"].iloc[2] >= 1
    folder = next(p for p in tmp_path.iterdir() if p.is_dir())
    (folder / "oracle" / f"{days[0].isoformat()}.json").unlink()
    again = oracle_metrics("seoul-tmyx", days, spinup_days=1, store_dir=tmp_path)
    assert again.attrs["days_reused"] == 0 and again.attrs["days_computed"] == 3
    pd.testing.assert_frame_equal(again, m)

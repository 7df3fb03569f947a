"""The conformal margins of the robust mode and the commissioning test's design."""
from __future__ import annotations

import math
from datetime import date, timedelta

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tescharge.planning.commissioning import COMMISSIONING, commissioning_charges, stratified_charges
from tescharge.planning.margins import conformal_quantile


@settings(max_examples=40, deadline=None)
@given(scores=st.lists(st.floats(-10, 10), min_size=20, max_size=60), lo=st.floats(0.5, 0.8), hi=st.floats(0.8, 0.95))
def test_conformal_quantile_is_a_score_and_grows_with_coverage(scores, lo, hi):
    q_lo, q_hi = conformal_quantile(scores, lo), conformal_quantile(scores, hi)
    assert q_lo in scores and q_hi in scores
    assert q_lo <= q_hi
    # at least ceil((n + 1) c) of the n scores lie at or below it: the finite-sample rank
    n = len(scores)
    assert sum(s <= q_hi for s in scores) >= math.ceil((n + 1) * hi)


def test_conformal_quantile_covers_new_exchangeable_draws():
    """Over many splits of i.i.d. scores, a new draw falls at or below the margin at least `coverage` of the time."""
    rng = np.random.default_rng(0)
    cover = []
    for _ in range(2000):
        x = rng.standard_normal(23)
        cover.append(x[-1] <= conformal_quantile(x[:-1], 0.9))
    assert np.mean(cover) >= 0.9 - 3 * math.sqrt(0.09 / 2000)


@pytest.mark.parametrize("scores, coverage, word", [([1.0] * 5, 0.95, "cannot give"), ([1.0, np.nan] * 20, 0.9, "finite"),
                                                    ([1.0] * 30, 1.0, "coverage"), ([], 0.9, "finite")])
def test_conformal_quantile_refuses_what_it_cannot_guarantee(scores, coverage, word):
    with pytest.raises(ValueError, match=word):
        conformal_quantile(scores, coverage)


def test_commissioning_table_is_a_stratified_test_of_working_days():
    first, last = date(2025, 7, 1), date(2025, 9, 30)
    table = commissioning_charges(first, last, **COMMISSIONING)
    assert set(table) == {first + timedelta(days=i) for i in range((last - first).days + 1)}
    # the test: the working days of the three weeks from the first Monday 14 days on (21 Jul - 8 Aug)
    start, end = date(2025, 7, 21), date(2025, 8, 8)
    test = {d: v for d, v in table.items() if start <= d <= end and d.weekday() < 5}
    assert len(test) == 15
    assert all(v == 6.0 for d, v in table.items() if d not in test)
    values = sorted(test.values())
    np.testing.assert_allclose(values, np.round(np.linspace(5.0, 12.0, 15), 2))  # every part of the range once
    assert commissioning_charges(first, last, **COMMISSIONING) == table        # same seed, same table
    with pytest.raises(ValueError, match="ends after"):
        commissioning_charges(first, date(2025, 7, 31), weeks=3)


def test_stratified_charges_spread_over_the_range():
    days = [date(2025, 8, 1) + timedelta(days=i) for i in range(9)]
    a = stratified_charges(days, 5.0, 13.0, seed=1)
    assert sorted(a.values()) == pytest.approx(list(np.linspace(5.0, 13.0, 9)))
    assert list(a.values()) != sorted(a.values())  # shuffled, not in calendar order
    assert stratified_charges([], 5.0, 13.0, 0) == {}

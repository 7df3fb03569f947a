"""The numpy walk of an XGBoost ensemble equals XGBoost's own prediction bit for bit."""
from __future__ import annotations

import numpy as np
import pytest
import xgboost as xgb
from hypothesis import given, settings
from hypothesis import strategies as st

from tescharge.surrogates.trees import TreeEnsemble


def _booster(depth, rounds, seed, missing=0.0):
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(400, 6))
    y = np.sin(x[:, 0]) * 20 + x[:, 1] * x[:, 2] + rng.normal(0, 0.1, 400) + 60.0
    x[rng.random(x.shape) < missing] = np.nan
    d = xgb.DMatrix(x, label=y)
    return xgb.train({"max_depth": depth, "eta": 0.1, "seed": seed, "nthread": 1, "tree_method": "hist"},
                     d, num_boost_round=rounds)


@settings(max_examples=12, deadline=None)
@given(depth=st.integers(1, 6), rounds=st.integers(1, 120), seed=st.integers(0, 10_000),
       missing=st.sampled_from([0.0, 0.1]))
def test_walk_equals_xgboost(depth, rounds, seed, missing):
    b = _booster(depth, rounds, seed, missing)
    te = TreeEnsemble(b)
    rng = np.random.default_rng(seed + 1)
    x = rng.normal(0, 2, size=(300, 6))
    x[rng.random(x.shape) < 0.05] = np.nan  # default directions
    np.testing.assert_array_equal(te.predict(x).astype(np.float32), b.inplace_predict(x))
    # one row, as the recursion calls it
    np.testing.assert_array_equal(te.predict(x[3]).astype(np.float32), b.inplace_predict(x[3:4]))


def test_unsupported_boosters_are_refused():
    rng = np.random.default_rng(0)
    d = xgb.DMatrix(rng.normal(size=(50, 3)), label=rng.normal(size=50))
    linear = xgb.train({"booster": "gblinear", "nthread": 1}, d, num_boost_round=2)
    with pytest.raises(ValueError, match="only gbtree"):
        TreeEnsemble(linear)

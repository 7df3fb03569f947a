"""The speed study's parts its quick run (tests/test_experiments.py runs ``python experiments/solver_speed.py
--quick`` once) does not check one by one: the fitted exponent of a power law, a method that raises recorded as
an error, and the capped child-process solve stopped at its cap. No timing is asserted: the figures depend on the
machine and its load."""
from __future__ import annotations

import math

import numpy as np
import pytest

from tescharge.studies.solver_speed import capped_solve, fit_exponent, load_models, timed_solve


def test_fit_exponent_recovers_a_power_law():
    n = np.array([30, 60, 120, 240, 480])
    assert fit_exponent(n, 2e-4 * n ** 1.3) == pytest.approx(1.3, abs=1e-12)
    assert math.isnan(fit_exponent([30], [0.1]))


def test_a_method_that_raises_is_recorded_not_fatal():
    from tescharge.formulation import day_profiles
    from tescharge.planning.datasets import emulated_season
    from tescharge.surrogates.data import bas_view, select_days

    models, _ = load_models()
    prof = day_profiles(models, select_days(bas_view(emulated_season()), "2025-08-13", "2025-08-13"))
    rec = timed_solve(prof, mode="shaping", method="closed-form", repeats=2)  # no closed form in shaping mode
    assert rec["status"] == "error" and rec["message"].startswith("InputError") and rec["result"] is None
    rec = timed_solve(prof, mode="fixed", method="closed-form", repeats=2)
    assert rec["status"] == "optimal" and rec["repeats"] == 2 and rec["wall_s"] >= rec["solve_s"] > 0


def test_capped_solve_stops_at_its_cap():
    rec = capped_solve("2025-08-13", mode="shaping", method="sqpmethod", cap_s=1.0)
    assert rec["status"] == "timeout" and rec["wall_s"] == 1.0 and "cap" in rec["message"]

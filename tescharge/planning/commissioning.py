"""A commissioning test of warm charges: the calibration data a building needs before it trusts them.

A tank charged at one setpoint all summer teaches a model nothing about how the outlet
behaves after a warmer charge: the thermocline of a 10 °C charge reaches the outlet after
less rise than that of a 6 °C one, and a model fitted at 6 °C alone extrapolates (on the
emulated building, an outlet model fitted on 6 °C days misses warm-charge days by several times
the error of one fitted with warm days in the data). So before warmer charges are planned, the
operator runs a short test: for a few weeks the nightly setpoint is drawn from the range
the plans may use, and the BAS records what the tank then delivers.

Design (:func:`commissioning_charges`): ``weeks`` whole working weeks starting on the first
Monday at least ``lead_days`` after the season's first day (so the zone-load model's first two
training weeks stay conventional); on each working day a setpoint from an evenly spaced grid
over ``low_c .. high_c`` (as many values as test days), in a random order (a stratified design:
every part of the range is visited once, none twice); every other day is charged
conventionally. Same seed, same table.
"""
from __future__ import annotations

from datetime import date, timedelta

import numpy as np

from ..errors import InputError

COMMISSIONING = {"lead_days": 14, "weeks": 3, "low_c": 5.0, "high_c": 12.0, "seed": 2025}
"""The test's design (:func:`commissioning_charges`): lead [d], length [weeks], setpoint range [°C]."""


def commissioning_charges(first: date, last: date, *, conventional_c: float = 6.0, lead_days: int = 14,
                          weeks: int = 3, low_c: float = 5.0, high_c: float = 12.0, seed: int = 2025,
                          working_day=None) -> dict[date, float]:
    """The nightly charge setpoint of every day from ``first`` to ``last`` with a commissioning test in it.

    Parameters
    ----------
    first, last : date
        The season's first and last day (inclusive).
    conventional_c : float
        Setpoint outside the test [°C].
    lead_days, weeks : int
        The test starts on the first Monday at least ``lead_days`` after ``first`` and lasts
        ``weeks`` weeks [d], [weeks].
    low_c, high_c : float
        The range the test's setpoints are spread over [°C].
    seed : int
        Seeds the order of the setpoints.
    working_day : callable, optional
        ``date -> bool``; default Monday to Friday. Non-working days are charged conventionally.

    Returns
    -------
    dict
        ``date -> setpoint [°C]`` for every day of the season.

    Raises
    ------
    ValueError
        An empty season, a range with ``low_c > high_c``, or a test that does not fit in the season.
    """
    if last < first:
        raise InputError(f"commissioning_charges: the season {first}..{last} is empty")
    if not low_c <= high_c:
        raise InputError(f"commissioning_charges: low_c={low_c} is above high_c={high_c}")
    works = working_day or (lambda d: d.weekday() < 5)
    start = first + timedelta(days=int(lead_days))
    start += timedelta(days=(7 - start.weekday()) % 7)
    end = start + timedelta(days=7 * int(weeks) - 1)
    if end > last:
        raise InputError(f"commissioning_charges: a {weeks}-week test from {start} ends after the season's "
                         f"last day {last}")
    days = [first + timedelta(days=i) for i in range((last - first).days + 1)]
    test = [d for d in days if start <= d <= end and works(d)]
    charges = {d: float(conventional_c) for d in days}
    charges.update(stratified_charges(test, low_c, high_c, seed))
    return charges


def stratified_charges(days, low_c: float, high_c: float, seed: int) -> dict[date, float]:
    """One setpoint per day from an evenly spaced grid from ``low_c`` to ``high_c`` in a seeded random order [°C]
    (every part of the range once; rounded to 0.01 K)."""
    days = list(days)
    if not days:
        return {}
    grid = np.linspace(low_c, high_c, len(days)) if len(days) > 1 else np.array([0.5 * (low_c + high_c)])
    order = np.random.default_rng(seed).permutation(len(days))
    return {d: float(np.round(grid[i], 2)) for d, i in zip(days, order)}

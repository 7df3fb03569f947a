"""Tests of tescharge.psychrometrics.

1. published reference values (ASHRAE Handbook - Fundamentals 2017, ch. 1);
2. agreement with psychrolib (Hyland-Wexler formulation, ASHRAE) on a grid;
3. round trips and monotonicity (hypothesis property tests);
4. CasADi: SX/MX values equal numpy, AD gradients equal finite differences;
5. return kinds and shapes.

Every tolerance says where its size comes from. Where a tolerance rests on a
measured deviation, the deviation was computed on the grid used in the test
and the tolerance is set just above it.
"""

import math

import casadi
import numpy as np
import psychrolib
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import tescharge.psychrometrics as ps

psychrolib.SetUnitSystem(psychrolib.SI)

P = ps.P_ATM_PA


# ---------------------------------------------------------------------------
# 1. ASHRAE Handbook - Fundamentals 2017, ch. 1
# ---------------------------------------------------------------------------
# Values as quoted in psychrolib's public test file tests/test_psychrolib_si.py
# (github.com/psychrometrics/psychrolib, v2.4.0, test_GetSatHumRatio,
# test_GetSatAirEnthalpy, test_GetSatVapPres, test_DryAir), which cites
# Table 2 (moist air at 101.325 kPa) and Table 3 (saturation pressure of
# water) of ch. 1 of the 2017 Handbook. That file quotes Table 2 only at 5 and
# 25 °C inside 0...40 °C; 0...45 °C is covered against psychrolib below.
#   t [°C], W_s [kg/kg], h_s [kJ/kg]
ASHRAE_TABLE2 = [
    (5.0, 0.005425, 18.639),
    (25.0, 0.020173, 76.504),
]
#   t [°C], p_ws [Pa] (Table 3, over liquid water)
ASHRAE_TABLE3 = [
    (5.0, 872.6),
    (25.0, 3169.7),
    (50.0, 12351.3),
]


def test_ashrae_table2_saturation_humidity_ratio():
    # Measured deviation: -0.464 % (5 °C), -0.513 % (25 °C). It has two parts:
    # the Magnus e_s is 0.05-0.07 % below Table 3, and the ideal-mixture
    # W_s = 0.621945 e_s/(P - e_s) lacks the enhancement factor f ~ 1.004 of
    # the real-gas formulation behind Table 2 (psychrolib, which omits it
    # too, is 0.43-0.46 % low here). Tolerance just above the measured
    # maximum: 0.55 %.
    for t, w_s, _ in ASHRAE_TABLE2:
        assert ps.saturation_humidity_ratio(t, P) == pytest.approx(w_s, rel=5.5e-3)
        assert ps.saturation_humidity_ratio(t, P) < w_s  # the sign of both causes


def test_ashrae_table2_saturated_enthalpy():
    # Measured deviation: -0.289 % (5 °C), -0.297 % (25 °C): the W_s deficit
    # above, carried by the latent part W_s (2501 + 1.86 t) and diluted by the
    # exact sensible part. Tolerance 0.32 %.
    for t, _, h_s in ASHRAE_TABLE2:
        assert ps.saturated_enthalpy_kj_per_kg(t, P) == pytest.approx(h_s, rel=3.2e-3)


def test_ashrae_table2_dry_air_enthalpy():
    # Table 2 h_da(25 °C) = 25.148 kJ/kg; 1.006 * 25 = 25.150 (+0.008 %):
    # constant c_p of dry air against the table's real-gas value. Tol 0.01 %.
    assert ps.enthalpy_kj_per_kg(25.0, 0.0) == pytest.approx(25.148, rel=1e-4)


def test_ashrae_table3_saturation_pressure():
    # Magnus/Bolton fit against the Hyland-Wexler values of Table 3.
    # Measured: -0.052 % (5 °C), -0.072 % (25 °C), +0.414 % (50 °C, edge of
    # the Magnus validity range). Tolerances 0.08 % in 0-40 °C, 0.45 % at 50.
    for t, p_ws in ASHRAE_TABLE3:
        rel = 8e-4 if t <= 40.0 else 4.5e-3
        assert ps.saturation_vapor_pressure_pa(t) == pytest.approx(p_ws, rel=rel)


def test_psychrolib_file_excel_values():
    # psychrolib test_MoistAir ("calculated with Excel"): h(30 °C, 0.02) =
    # 81316 J/kg is the same formula (ASHRAE eq. 30), so it must hold to the
    # digits given (5 significant figures). The density 1.08411986348219 kg/m3
    # at 95461 Pa uses R_da = 287.042 and 1/0.621945 rounded to 1.607858:
    # relative difference 2.4e-8, tolerance 1e-7.
    assert ps.enthalpy_kj_per_kg(30.0, 0.02) == pytest.approx(81.316, abs=5e-4)
    assert ps.moist_air_density_kg_m3(30.0, 0.02, 95461.0) == pytest.approx(
        1.08411986348219, rel=1e-7)


# ---------------------------------------------------------------------------
# 2. Against psychrolib over a grid of states
# ---------------------------------------------------------------------------
_TG, _RG = np.meshgrid(np.linspace(0.0, 45.0, 46), np.linspace(10.0, 100.0, 19))
T_GRID = _TG.ravel()
RH_GRID = _RG.ravel()


def _vec(f, *args):
    return np.array([f(*a) for a in zip(*args)])


@pytest.fixture(scope="module")
def psy_grid():
    w = _vec(lambda t, r: psychrolib.GetHumRatioFromRelHum(t, r / 100.0, P), T_GRID, RH_GRID)
    return {
        "es": _vec(psychrolib.GetSatVapPres, T_GRID),
        "w": w,
        "h": _vec(psychrolib.GetMoistAirEnthalpy, T_GRID, w) / 1000.0,
        "hs": _vec(lambda t: psychrolib.GetSatAirEnthalpy(t, P), T_GRID) / 1000.0,
        "td": _vec(lambda t, r: psychrolib.GetTDewPointFromRelHum(t, r / 100.0), T_GRID, RH_GRID),
        "rho": _vec(lambda t, x: psychrolib.GetMoistAirDensity(t, x, P), T_GRID, w),
    }


def _max_rel(a, b):
    return float(np.max(np.abs(np.asarray(a) / np.asarray(b) - 1.0)))


def test_psychrolib_saturation_pressure(psy_grid):
    # Magnus (Bolton constants) vs Hyland-Wexler: measured max 0.277 % over
    # 0-45 °C (largest at 45 °C). Tolerance 0.3 %.
    dev = _max_rel(ps.saturation_vapor_pressure_pa(T_GRID), psy_grid["es"])
    assert dev < 3.0e-3
    dev_e = _max_rel(ps.vapor_pressure_pa(T_GRID, RH_GRID),
                     RH_GRID / 100.0 * psy_grid["es"])
    assert dev_e < 3.0e-3


def test_psychrolib_humidity_ratio(psy_grid):
    # W inherits the e_s deviation amplified by P/(P - e): measured max
    # 0.306 % (45 °C, 100 %). Tolerance 0.33 %.
    assert _max_rel(ps.humidity_ratio(T_GRID, RH_GRID, P), psy_grid["w"]) < 3.3e-3
    t = np.linspace(0.0, 45.0, 46)
    ws_ref = _vec(lambda x: psychrolib.GetSatHumRatio(x, P), t)
    assert _max_rel(ps.saturation_humidity_ratio(t, P), ws_ref) < 3.3e-3


def test_psychrolib_enthalpy(psy_grid):
    # Same W in: the same formula (ASHRAE eq. 30), so round-off only (1e-12).
    assert _max_rel(ps.enthalpy_kj_per_kg(T_GRID, psy_grid["w"]), psy_grid["h"]) < 1e-12
    # Same (T, RH) in: the W deviation enters the latent part; measured max
    # 0.241 % (0.51 kJ/kg at 45 °C, 100 %). Tolerance 0.26 %.
    h = ps.enthalpy_kj_per_kg(T_GRID, ps.humidity_ratio(T_GRID, RH_GRID, P))
    assert _max_rel(h, psy_grid["h"]) < 2.6e-3
    # Saturated enthalpy over 0-45 °C: also 0.241 % at most.
    assert _max_rel(ps.saturated_enthalpy_kj_per_kg(T_GRID, P), psy_grid["hs"]) < 2.6e-3


def test_psychrolib_dew_point(psy_grid):
    # psychrolib switches to saturation over ice below 0.01 °C, the Magnus
    # forms here stay over (supercooled) water: compare where psychrolib's dew
    # point is >= 0.01 °C (645 of 874 states). Measured max |dT|: eq. 1
    # (17.27/237.7) 0.060 K; inverse of e_s from W 0.053 K. Tolerance 0.065 K.
    over_water = psy_grid["td"] >= 0.01
    assert over_water.sum() > 600
    d1 = np.abs(ps.dew_point_c(T_GRID, RH_GRID) - psy_grid["td"])[over_water]
    d2 = np.abs(ps.dew_point_from_humidity_ratio_c(psy_grid["w"], P) - psy_grid["td"])[over_water]
    assert d1.max() < 0.065
    assert d2.max() < 0.065


def test_psychrolib_relative_humidity_round_trip(psy_grid):
    # psychrolib's W(T, RH) back to RH with this module: the only difference is
    # e_s, so the relative error equals the e_s deviation, measured max
    # 0.276 %. Tolerance 0.3 %.
    rh = ps.relative_humidity_pct(T_GRID, psy_grid["w"], P)
    assert _max_rel(rh, RH_GRID) < 3.0e-3
    # and the other way round: psychrolib's RH of this module's W
    rh_psy = 100.0 * _vec(lambda t, w: psychrolib.GetRelHumFromHumRatio(t, w, P),
                          T_GRID, ps.humidity_ratio(T_GRID, RH_GRID, P))
    assert _max_rel(rh_psy, RH_GRID) < 3.0e-3


def test_psychrolib_density(psy_grid):
    # Same ideal-gas mixture and R_da; psychrolib rounds 1/0.621945 to
    # 1.607858 (measured 7.2e-8 relative). Tolerance 2e-7.
    assert _max_rel(ps.moist_air_density_kg_m3(T_GRID, psy_grid["w"], P), psy_grid["rho"]) < 2e-7


def test_absolute_humidity_definition():
    # AH = 216.7 e[hPa]/(T + 273.15) against the ideal-gas vapour density
    # e/(R_v T) with R_v = 461.5 J/(kg K): 216.7 = 1e5/461.5 to 0.01 %.
    t, rh = 25.0, 60.0
    e = ps.vapor_pressure_pa(t, rh)
    assert ps.absolute_humidity_gm3(t, rh) == pytest.approx(1000.0 * e / (461.5 * 298.15), rel=2e-4)


# ---------------------------------------------------------------------------
# 3. Round trips and properties
# ---------------------------------------------------------------------------
temps = st.floats(-20.0, 50.0)
rhs = st.floats(1.0, 100.0)
pressures = st.floats(80000.0, 110000.0)


@settings(max_examples=300, deadline=None)
@given(t=temps, rh=rhs, p=pressures)
def test_rh_to_w_to_rh(t, rh, p):
    # algebraic inverses: round-off only
    w = ps.humidity_ratio(t, rh, p)
    assert ps.relative_humidity_pct(t, w, p) == pytest.approx(rh, rel=1e-12)
    assert ps.vapor_pressure_from_humidity_ratio_pa(w, p) == pytest.approx(
        ps.vapor_pressure_pa(t, rh), rel=1e-12)
    assert ps.humidity_ratio_from_vapor_pressure(ps.vapor_pressure_pa(t, rh), p) == pytest.approx(
        w, rel=1e-12)


@settings(max_examples=300, deadline=None)
@given(t=st.floats(-20.0, 60.0), p=pressures)
def test_saturation_temperature_inverts_saturated_enthalpy(t, p):
    # the documented accuracy of the inverse: 1e-9 K over -20...60 °C (numpy Newton)
    h = ps.saturated_enthalpy_kj_per_kg(t, p)
    assert abs(ps.saturation_temperature_from_enthalpy_c(h, p) - t) < 1e-9


def test_saturation_temperature_dense_grid():
    # vectorised: every element converges, also for a pressure array
    t = np.linspace(-20.0, 60.0, 8001)
    for p in (80000.0, 90000.0, P, 110000.0):
        h = ps.saturated_enthalpy_kj_per_kg(t, p)
        assert np.max(np.abs(ps.saturation_temperature_from_enthalpy_c(h, p) - t)) < 1e-9
    p = np.linspace(80000.0, 110000.0, t.size)
    h = ps.saturated_enthalpy_kj_per_kg(t, p)
    assert np.max(np.abs(ps.saturation_temperature_from_enthalpy_c(h, p) - t)) < 1e-9


def test_saturation_temperature_nan_does_not_stall():
    out = ps.saturation_temperature_from_enthalpy_c(np.array([np.nan, 50.0]))
    assert np.isnan(out[0])
    assert ps.saturated_enthalpy_kj_per_kg(out[1]) == pytest.approx(50.0, rel=1e-13)


@settings(max_examples=300, deadline=None)
@given(t=st.floats(0.0, 45.0), rh=st.floats(10.0, 100.0))
def test_dew_point_of_w_equals_dew_point_of_t_rh(t, rh):
    # Paper eq. 1 (Magnus-Tetens 17.27/237.7) and the inverse of the e_s fit
    # (17.67/243.5) are two Magnus fits; they agree exactly at saturation and
    # differ by at most 0.1091 K over T 0-45 °C, RH 10-100 % (measured on a
    # 901 x 901 grid; largest at 45 °C, RH 13.5 %). Tolerance 0.115 K.
    w = ps.humidity_ratio(t, rh, P)
    assert abs(ps.dew_point_from_humidity_ratio_c(w, P) - ps.dew_point_c(t, rh)) < 0.115


@settings(max_examples=300, deadline=None)
@given(t=temps, p=pressures, frac=st.floats(0.01, 1.0))
def test_dew_point_definitions(t, p, frac):
    # exact identities of each form (round-off only)
    assert ps.dew_point_c(t, 100.0) == pytest.approx(t, abs=1e-11)
    assert ps.dew_point_from_humidity_ratio_c(ps.saturation_humidity_ratio(t, p), p) == pytest.approx(
        t, abs=1e-10)
    # air of humidity ratio w is saturated at its dew point
    w = frac * ps.saturation_humidity_ratio(t, p)
    td = ps.dew_point_from_humidity_ratio_c(w, p)
    assert ps.saturation_humidity_ratio(td, p) == pytest.approx(w, rel=1e-12)
    assert td <= t + 1e-10


@settings(max_examples=300, deadline=None)
@given(t=st.floats(-40.0, 60.0), dt=st.floats(1e-3, 20.0), p=pressures)
def test_saturated_enthalpy_increasing_and_slope_positive(t, dt, p):
    assert ps.saturated_enthalpy_kj_per_kg(t + dt, p) > ps.saturated_enthalpy_kj_per_kg(t, p)
    assert ps.saturated_enthalpy_slope_kj_per_kgk(t, p) > ps.CP_DRY_AIR_KJ_PER_KGK
    # mean-value theorem with a convex h_s: slope(t) < divided difference < slope(t + dt)
    dd = (ps.saturated_enthalpy_kj_per_kg(t + dt, p) - ps.saturated_enthalpy_kj_per_kg(t, p)) / dt
    assert ps.saturated_enthalpy_slope_kj_per_kgk(t, p) <= dd * (1 + 1e-9)
    assert dd <= ps.saturated_enthalpy_slope_kj_per_kgk(t + dt, p) * (1 + 1e-9)


def test_slope_matches_finite_differences():
    t = np.linspace(-20.0, 60.0, 81)
    step = 1e-4
    fd = (ps.saturated_enthalpy_kj_per_kg(t + step) - ps.saturated_enthalpy_kj_per_kg(t - step)) / (2 * step)
    # central difference: truncation step^2 h_s'''/6 < 1e-9 relative, round-off
    # 1e-16 * h_s/step < 1e-9 relative. Tolerance 1e-7.
    assert _max_rel(ps.saturated_enthalpy_slope_kj_per_kgk(t), fd) < 1e-7


# ----- effective specific heat ---------------------------------------------
DELTA = ps.CPM_BLEND_HALF_WIDTH_K


def test_effective_specific_heat_exact_outside_band():
    ta = np.array([24.0, 26.0, 30.0, 12.0])
    wa = np.array([0.010, 0.012, 0.015, 0.006])
    tw = np.array([7.0, 13.0, 5.0, 11.9])  # the last one 0.1 K from the band
    quotient = (ps.enthalpy_kj_per_kg(ta, wa) - ps.saturated_enthalpy_kj_per_kg(tw)) / (ta - tw)
    np.testing.assert_allclose(ps.effective_specific_heat_kj_per_kgk(ta, wa, tw), quotient, rtol=1e-13)


def test_effective_specific_heat_limit_for_saturated_air():
    # saturated inlet air: the quotient tends to dh_s/dT, the true limit
    for t in (0.0, 7.0, 15.0, 30.0):
        ws = ps.saturation_humidity_ratio(t)
        assert ps.effective_specific_heat_kj_per_kgk(t, ws, t) == pytest.approx(
            ps.saturated_enthalpy_slope_kj_per_kgk(t), rel=1e-12)
        # inside the band it is the mean slope of h_s (Simpson's rule error
        # ~ dT^4 h_s^(5)/2880 < 1e-12 relative)
        for dt in (0.01, -0.03, 0.049):
            exact = (ps.saturated_enthalpy_kj_per_kg(t + dt) - ps.saturated_enthalpy_kj_per_kg(t)) / dt
            got = ps.effective_specific_heat_kj_per_kgk(t + dt, ps.saturation_humidity_ratio(t + dt), t)
            # the exact quotient itself carries round-off 1e-16 * h_s/dT
            assert got == pytest.approx(exact, rel=1e-10)


def test_effective_specific_heat_finite_and_continuous_through_zero():
    # unsaturated air: the quotient has a pole at T_a = T_w; the function is
    # regularised inside |dT| < DELTA and must be finite, without warnings.
    tw = 10.0
    w = 0.006  # below W_s(10 °C) = 0.0076
    dts = np.concatenate([np.linspace(-0.2, 0.2, 4001), [0.0, DELTA, -DELTA]])
    with np.errstate(all="raise"):
        c = ps.effective_specific_heat_kj_per_kgk(tw + dts, w, tw)
    assert np.all(np.isfinite(c))
    deficit = abs(ps.enthalpy_kj_per_kg(tw, w) - ps.saturated_enthalpy_kj_per_kg(tw))
    assert np.max(np.abs(c)) < 1.25 * deficit / DELTA + 10.0  # odd quintic is bounded by 1.243/DELTA
    # value, first and second derivatives join at |dT| = DELTA (C^2): compare
    # the two sides 2e-10 K apart with CasADi derivatives. Near the edge
    # f' ~ L/DELTA^2 ~ 2e3, f'' ~ 2L/DELTA^3 ~ 8e4, f''' ~ 6L/DELTA^4 ~ 5e6
    # (L ~ 5 kJ/kg here), so across 2e-10 K each of f, f', f'' changes by
    # < 2e-8 of itself; a jump in any of them would be of order 1.
    x = casadi.SX.sym("x")
    expr = ps.effective_specific_heat_kj_per_kgk(tw + x, w, tw)
    d1 = casadi.jacobian(expr, x)
    d2 = casadi.jacobian(d1, x)
    f = casadi.Function("f", [x], [expr, d1, d2])
    for edge in (DELTA, -DELTA):
        inner = [float(v) for v in f(edge - math.copysign(1e-10, edge))]
        outer = [float(v) for v in f(edge + math.copysign(1e-10, edge))]
        for k in range(3):
            assert inner[k] == pytest.approx(outer[k], rel=1e-7), k


# ---------------------------------------------------------------------------
# 4. CasADi
# ---------------------------------------------------------------------------
def _hs_pts():
    return [(ps.saturated_enthalpy_kj_per_kg(t, p), p) for t, p in
            [(-15.0, P), (5.0, P), (12.0, 95000.0), (25.0, 105000.0), (45.0, P), (58.0, P)]]


# function -> points (every argument given explicitly)
CASADI_CASES = {
    "saturation_vapor_pressure_pa": [(-10.0,), (5.0,), (20.0,), (35.0,), (50.0,)],
    "vapor_pressure_pa": [(5.0, 20.0), (20.0, 55.0), (35.0, 90.0)],
    "dew_point_c": [(5.0, 20.0), (20.0, 55.0), (35.0, 90.0), (28.0, 100.0)],
    "dew_point_from_humidity_ratio_c": [(0.002, P), (0.008, 95000.0), (0.015, 105000.0)],
    "absolute_humidity_gm3": [(5.0, 20.0), (20.0, 55.0), (35.0, 90.0)],
    "humidity_ratio": [(5.0, 20.0, P), (20.0, 55.0, 95000.0), (35.0, 90.0, 105000.0)],
    "humidity_ratio_from_vapor_pressure": [(500.0, P), (1500.0, 95000.0), (4000.0, 105000.0)],
    "vapor_pressure_from_humidity_ratio_pa": [(0.002, P), (0.008, 95000.0), (0.015, 105000.0)],
    "saturation_humidity_ratio": [(-10.0, P), (5.0, 95000.0), (25.0, P), (45.0, 105000.0)],
    "relative_humidity_pct": [(5.0, 0.002, P), (20.0, 0.008, 95000.0), (35.0, 0.02, 105000.0)],
    "enthalpy_kj_per_kg": [(5.0, 0.002), (20.0, 0.008), (35.0, 0.02)],
    "saturated_enthalpy_kj_per_kg": [(-10.0, P), (5.0, 95000.0), (25.0, P), (45.0, 105000.0)],
    "saturated_enthalpy_slope_kj_per_kgk": [(-10.0, P), (5.0, 95000.0), (25.0, P), (45.0, 105000.0)],
    "effective_specific_heat_kj_per_kgk": [
        (26.0, 0.011, 7.0, P), (24.0, 0.009, 13.0, 95000.0), (30.0, 0.018, 5.0, P),
        # inside the blend band |dT| < 0.05 K, unsaturated and saturated air
        (10.02, 0.006, 10.0, P), (9.97, 0.006, 10.0, P), (10.0, 0.006, 10.0, P),
        (10.01, float(ps.saturation_humidity_ratio(10.01)), 10.0, P),
    ],
    "saturation_temperature_from_enthalpy_c": _hs_pts(),
    "moist_air_density_kg_m3": [(5.0, 0.002, P), (20.0, 0.008, 95000.0), (35.0, 0.02, 105000.0)],
}


def test_casadi_cases_cover_public_api():
    public = {n for n in ps.__all__ if callable(getattr(ps, n))}
    assert public == set(CASADI_CASES)


def _fd_gradient(f, args):
    """Central differences of the numpy function, step scaled to each argument."""
    grad = []
    for i, a in enumerate(args):
        h = 1e-6 * max(abs(a), 1e-2)
        hi = list(args)
        lo = list(args)
        hi[i] = a + h
        lo[i] = a - h
        grad.append((f(*hi) - f(*lo)) / (2 * h))
    return np.array(grad, dtype=float)


@pytest.mark.parametrize("name", sorted(CASADI_CASES))
@pytest.mark.parametrize("sym", [casadi.SX, casadi.MX], ids=["SX", "MX"])
def test_casadi_value_and_gradient(name, sym):
    f = getattr(ps, name)
    points = CASADI_CASES[name]
    n = len(points[0])
    xs = [sym.sym(f"x{i}") for i in range(n)]
    expr = f(*xs)
    assert isinstance(expr, sym)
    jac = casadi.jacobian(expr, casadi.vertcat(*xs))
    fun = casadi.Function(name, xs, [expr, jac])
    for pt in points:
        val, grad = fun(*pt)
        ref = f(*pt)
        # same operations in the same order: agreement to round-off. For the
        # inverse, 4 unrolled Newton steps vs numpy's converged loop: both at
        # the root to ~1e-13 K.
        assert float(val) == pytest.approx(ref, rel=1e-12, abs=1e-12)
        fd = _fd_gradient(f, pt)
        # Central differences with step 1e-6 * |x|: truncation ~1e-12 and
        # round-off ~eps/1e-6 = 2e-10 relative to |f|/|x|. Measured worst
        # case 1.2e-7 relative (effective specific heat inside the 0.05 K
        # band, where its derivatives are ~L/DELTA^2 large and round-off is
        # amplified), <= 1.1e-8 for every other function. Tolerance 1e-6
        # relative, plus an absolute floor of 1e-9 |f|/|x| for entries that
        # are (near) zero.
        grad = np.array(grad, dtype=float).ravel()
        floor = 1e-9 * np.array([abs(ref) / max(abs(a), 1e-2) for a in pt]) + 1e-12
        err = np.abs(grad - fd)
        assert np.all(err <= 1e-6 * np.abs(fd) + floor), (name, pt, grad, fd)


def test_casadi_saturated_enthalpy_gradient_is_slope():
    t = casadi.SX.sym("t")
    p = casadi.SX.sym("p")
    g = casadi.Function("g", [t, p], [casadi.jacobian(ps.saturated_enthalpy_kj_per_kg(t, p), t)])
    for tv in (-20.0, 0.0, 7.0, 25.0, 45.0, 60.0):
        for pv in (90000.0, P, 110000.0):
            assert float(g(tv, pv)) == pytest.approx(
                ps.saturated_enthalpy_slope_kj_per_kgk(tv, pv), rel=1e-12)


def test_casadi_saturation_temperature_gradient_is_inverse_slope():
    # derivative of the unrolled Newton expression = 1/h_s'(T_s)
    h = casadi.MX.sym("h")
    g = casadi.Function("g", [h], [casadi.jacobian(ps.saturation_temperature_from_enthalpy_c(h), h)])
    for tv in (-20.0, 0.0, 10.0, 30.0, 60.0):
        hv = ps.saturated_enthalpy_kj_per_kg(tv)
        assert float(g(hv)) == pytest.approx(1.0 / ps.saturated_enthalpy_slope_kj_per_kgk(tv), rel=1e-10)


def test_casadi_saturation_temperature_accuracy():
    # the documented accuracy of the 4 unrolled steps
    h = casadi.SX.sym("h")
    p = casadi.SX.sym("p")
    f = casadi.Function("f", [h, p], [ps.saturation_temperature_from_enthalpy_c(h, p)])
    t = np.linspace(-20.0, 60.0, 801)
    for pv, tol in ((80000.0, 2e-11), (90000.0, 1e-12), (P, 1e-12), (110000.0, 1e-12)):
        got = np.array(f(ps.saturated_enthalpy_kj_per_kg(t, pv), pv)).ravel()
        assert np.max(np.abs(got - t)) < tol


def test_casadi_dm_in_dm_out():
    out = ps.humidity_ratio(casadi.DM([20.0, 25.0]), 50.0)
    assert isinstance(out, casadi.DM)
    np.testing.assert_allclose(np.array(out).ravel(), ps.humidity_ratio(np.array([20.0, 25.0]), 50.0),
                               rtol=1e-14)


def test_casadi_symbolic_pressure_and_mixed_inputs():
    # a numeric temperature with a symbolic pressure selects the CasADi backend
    p = casadi.SX.sym("p")
    expr = ps.saturated_enthalpy_kj_per_kg(20.0, p)
    assert isinstance(expr, casadi.SX)
    f = casadi.Function("f", [p], [expr])
    assert float(f(95000.0)) == pytest.approx(ps.saturated_enthalpy_kj_per_kg(20.0, 95000.0), rel=1e-14)


# ---------------------------------------------------------------------------
# 5. Return kinds and shapes
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("name", sorted(CASADI_CASES))
def test_scalar_in_scalar_out_and_shapes(name):
    f = getattr(ps, name)
    pt = CASADI_CASES[name][0]
    out = f(*pt)
    assert isinstance(out, (float, np.floating)), type(out)
    # arrays keep (broadcast) shape: first argument (3, 1), others (4,)
    first = np.full((3, 1), pt[0])
    others = [np.full(4, a) for a in pt[1:]]
    out = f(first, *others)
    assert isinstance(out, np.ndarray)
    assert out.shape == ((3, 4) if others else (3, 1))
    np.testing.assert_allclose(out, f(*pt), rtol=1e-12)
    # lists are accepted like arrays
    out = f(*[[a, a] for a in pt])
    assert isinstance(out, np.ndarray) and out.shape == (2,)

"""What a plan gives back: ``plan.png``, ``setpoint.csv`` and the summary's words (real solves of the constructed
days of conftest.synthetic_day on the cached calibration, through :func:`~tescharge.planning.plan.plan_day`: no date
of the emulated season; the start-temperature and failed cases are the same Results with their binding or status
swapped)."""
from __future__ import annotations

import dataclasses
import math
import re

import numpy as np
import pandas as pd
import pytest
from conftest import SYNTHETIC_DATE, SYNTHETIC_LOADS
from matplotlib.backends.backend_agg import FigureCanvasAgg
from PIL import Image

from tescharge.emulator.config import HeatPumpConfig
from tescharge.formulation.problem import T0_MAX_C, T0_MIN_C, T_END_MAX_C
from tescharge.planning import plan as plan_mod
from tescharge.planning.config import load_config
from tescharge.planning.plan import plan_day, summary_text, write_plan
from tescharge.planning.plan_output import (
    BINDING_KINDS,
    SETPOINT_COLUMNS,
    binding_text,
    build_plan_figure,
    charge_window,
    envelope_text,
    plan_figure,
    write_setpoint_csv,
)
from tescharge.solvers import Result

# The constructed days (conftest.synthetic_days, checked there to be bound as named) and the mode and configuration
# of each case. "infeasible" is the coil-bound day at three times its load, far beyond the duties the coil limit is
# fitted on, so that its binding step's coil inputs leave the fitted envelope and the envelope warning has something
# to say; "infeasible shaping" is the day conftest builds infeasible (inside the envelope) planned with shaping.
# test_the_cases_are_what_they_say checks each case by name.
ENVELOPE_LOAD = 3.0 * SYNTHETIC_LOADS["coil"]
"""Load factor of the "infeasible" cases' day [-]: far beyond the duties the coil limit is fitted on."""
CASES = {
    "coil": ("coil", {}),
    "shaping": ("shaping coil", {"mode": "shaping"}),
    "end": ("end", {}),
    "upper bound": ("upper", {}),
    "infeasible": ("envelope", {}),
    "infeasible, no charge": ("envelope", {"overrides": {"infeasible.charge": "none"}}),
    "infeasible, coldest": ("envelope", {"overrides": {"infeasible.charge": "coldest"}}),
    "robust scenarios": ("coil", {"mode": "robust", "overrides": {"robust.scenarios": 3}}),
    "infeasible shaping": ("infeasible", {"mode": "shaping"}),
}
SCENARIO_LOADS = (0.95, 1.05)
"""The robust case's two further forecast scenarios: the coil-bound day's load times these [-] (in place of
:func:`~tescharge.planning.plan.scenario_profiles`, which perturbs the weather source's forecast of a date)."""


def _shaping_coil_day(make_day, submodels):
    """The constructed day whose shaping plan binds on the coil limit. Shaping lets the room float, so on the fixed
    mode's coil-bound day its charge may rise until the end of the day binds instead; the load is raised in 5 % steps
    until the coil limit binds again (below the infeasible day's load)."""
    cfg = load_config(None, None)
    for factor in np.arange(1.0, SYNTHETIC_LOADS["infeasible"] / SYNTHETIC_LOADS["coil"], 0.05):
        day = make_day(SYNTHETIC_LOADS["coil"] * factor)
        r = plan_day(submodels, SYNTHETIC_DATE, cfg, mode="shaping", profiles=day)
        if r.status == "optimal" and r.binding == "coil":
            return day
    pytest.fail("no constructed day between the coil-bound and the infeasible load gives a coil-bound shaping plan")


@pytest.fixture(scope="module")
def results(synthetic_days, make_day, submodels):
    days = {**synthetic_days, "envelope": make_day(ENVELOPE_LOAD),
            "shaping coil": _shaping_coil_day(make_day, submodels)}
    scenarios = [make_day(SYNTHETIC_LOADS["coil"] * f) for f in SCENARIO_LOADS]
    out = {}
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(plan_mod, "scenario_profiles", lambda date, weather, cfg, models, n, **kw: scenarios[:n])
        for case, (kind, kw) in CASES.items():
            out[case] = plan_day(submodels, SYNTHETIC_DATE, load_config(None, kw.get("overrides")),
                                 mode=kw.get("mode", "fixed"), profiles=days[kind])
    # the eq. 13 form's start-temperature check binds where the charge itself meets the limit: the same day
    # with the binding relabelled words the same way as a real one
    out["start"] = dataclasses.replace(out["coil"], binding="start")
    out["failed"] = Result(math.nan, "failed", "ipopt: Maximum_Iterations_Exceeded (last iterate T0 = 7.1 °C, "
                           "not presented as optimal)", "fixed", "ipopt", stats={"plan": out["coil"].stats["plan"]})
    out["failed, with trajectory"] = Result(math.nan, "failed", "the forward simulation violates a check",
                                            "fixed", "ipopt", trajectory=out["coil"].trajectory,
                                            stats={"plan": out["coil"].stats["plan"]})
    return out


SLACK_TOL_K = 1e-5
"""How close to the limit a binding step's outlet is [K]: Ipopt's tolerance (1e-6 K) with room for its scaling."""


def test_the_cases_are_what_they_say(results):
    assert results["coil"].status == "optimal" and results["coil"].binding == "coil"
    assert results["shaping"].status == "optimal" and results["shaping"].binding == "coil"
    assert results["end"].binding == "end" and results["upper bound"].binding == "upper bound"
    assert results["upper bound"].t0_c == T0_MAX_C
    for case in ("infeasible", "infeasible shaping"):
        assert results[case].status == "infeasible" and results[case].binding == "coil", case
    assert set(results["robust scenarios"].trajectory["scenario"]) == {0, 1, 2}
    assert all(r.stats["plan"]["date"] == SYNTHETIC_DATE for r in results.values())
    # the words' times (below) are the binding step's: where the outlet meets the limit, every other step at or
    # under it
    for case in ("coil", "shaping"):
        r = results[case]
        slack = r.trajectory["slack_k"].to_numpy(float)
        assert slack[r.binding_step] == pytest.approx(0.0, abs=SLACK_TOL_K) and slack.min() >= -SLACK_TOL_K, case
        assert r.binding_time == r.trajectory["time"].iloc[r.binding_step], case
    # the "infeasible" day is outside the coil limit's envelope at its binding step (the envelope warning's case)
    assert not results["infeasible"].trajectory["coil_in_envelope"].iloc[results["infeasible"].binding_step]


# ---------------------------------------------------------------------------------------------
# write_plan and the files
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("case", ["coil", "shaping", "infeasible", "failed"])
def test_write_plan_writes_every_file(results, tmp_path, case):
    paths = write_plan(results[case], tmp_path)
    assert [p.name for p in paths] == ["plan.json", "trajectory.csv", "setpoint.csv", "plan.png"]
    assert all(p.is_file() and p.stat().st_size > 0 for p in paths)
    assert not list(tmp_path.glob("*.tmp"))  # written atomically: no leftovers
    with Image.open(paths[3]) as im:
        im.verify()
    with Image.open(paths[3]) as im:
        assert im.format == "PNG"
        w, h = im.size
        pixels = np.asarray(im.convert("L"), float)
    # about 11 in wide at 110 dpi, 3-9 in high: big enough to read, small enough to mail
    assert 1000 <= w <= 1600 and 300 <= h <= 1400
    assert pixels.std() > 10  # something is drawn


def test_cli_prints_every_written_file(results, tmp_path, capsys, monkeypatch):
    """``tescharge plan`` passes the date on, writes the plan's files and prints each of them and the summary. The
    plan is the constructed coil-bound day's: the command is under test here, not the weather of a date (the
    pipeline from a date is tests/test_plan.py's)."""
    from tescharge.cli import main

    calls = []

    def planned(date, **kw):
        calls.append(date)
        return results["coil"]

    monkeypatch.setattr(plan_mod, "plan", planned)
    assert main(["plan", "--date", SYNTHETIC_DATE, "--out", str(tmp_path)]) == 0
    assert [str(pd.Timestamp(d).date()) for d in calls] == [SYNTHETIC_DATE]
    out = capsys.readouterr().out
    for name in ("plan.json", "trajectory.csv", "setpoint.csv", "plan.png"):
        assert str(tmp_path / name) in out
    assert summary_text(results["coil"]) in out
    assert f"coil limit at {results['coil'].binding_time:%H:%M}" in out and "floor" not in out


# ---------------------------------------------------------------------------------------------
# setpoint.csv
# ---------------------------------------------------------------------------------------------
def _read_setpoint(path):
    df = pd.read_csv(path, dtype={"charge_start": str, "charge_end": str})
    assert tuple(df.columns) == SETPOINT_COLUMNS and len(df) == 1
    return df.iloc[0]


def test_setpoint_csv_is_the_charging_window_and_the_charge(results, tmp_path):
    r = results["coil"]
    row = _read_setpoint(write_setpoint_csv(r, tmp_path / "setpoint.csv"))
    start, end = pd.Timestamp(row["charge_start"]), pd.Timestamp(row["charge_end"])
    assert start.tzinfo is not None and end.tzinfo is not None
    assert row["charge_start"].endswith("+09:00") and row["charge_end"].endswith("+09:00")  # ISO 8601, offset
    hp = HeatPumpConfig()
    day = pd.Timestamp(SYNTHETIC_DATE)
    # the off-peak window leading into the day, from the heat pump's constants (22:00 the evening before)
    assert start.tz_localize(None) == day - pd.Timedelta(days=1) + pd.Timedelta(hours=hp.window_start_hour)
    assert end.tz_localize(None) == day + pd.Timedelta(hours=hp.window_end_hour)
    assert start.hour == 22 and end.hour == 8 and end - start == pd.Timedelta(hours=10)
    # the setpoint is the verified charge, rounded down (never warmer) to 1e-6 K
    assert r.t0_c - 1e-6 <= row["charge_setpoint_c"] <= r.t0_c
    assert (row["date"], row["mode"], row["status"], row["binding"]) == (SYNTHETIC_DATE, "fixed", "optimal", "coil")
    assert math.isnan(row["shortfall_k"])


@pytest.mark.parametrize("case", ["infeasible, no charge", "failed"])
def test_setpoint_csv_has_no_setpoint_without_a_charge(results, tmp_path, case):
    row = _read_setpoint(write_setpoint_csv(results[case], tmp_path / "setpoint.csv"))
    assert math.isnan(row["charge_setpoint_c"]) and row["status"] == case.split(",")[0]
    assert pd.Timestamp(row["charge_start"]).tzinfo is not None
    if case.startswith("infeasible"):
        assert row["shortfall_k"] == pytest.approx(results[case].shortfall_k, abs=1e-4)


def test_infeasible_day_gets_the_reference_charge_by_default(results, tmp_path):
    """``infeasible.charge = "reference"`` (the default): the setpoint is the reference 6 °C, the status still says
    infeasible, and the summary says which charge and why."""
    r = results["infeasible"]
    assert r.status == "infeasible" and math.isnan(r.t0_c) and r.fallback_t0_c == 6.0
    row = _read_setpoint(write_setpoint_csv(r, tmp_path / "setpoint.csv"))
    assert row["charge_setpoint_c"] == 6.0 and row["status"] == "infeasible"
    assert "charge tonight to 6.00 °C (the reference charge)" in summary_text(r)
    assert math.isnan(results["infeasible, no charge"].fallback_t0_c)


def test_infeasible_day_can_get_the_coldest_charge(results, tmp_path):
    """``infeasible.charge = "coldest"``: the setpoint is the problem's lowest charge, said in the summary."""
    r = results["infeasible, coldest"]
    assert r.status == "infeasible" and r.fallback_t0_c == T0_MIN_C
    row = _read_setpoint(write_setpoint_csv(r, tmp_path / "setpoint.csv"))
    assert row["charge_setpoint_c"] == T0_MIN_C and row["status"] == "infeasible"
    assert f"charge tonight to {T0_MIN_C:.2f} °C (the coldest charge allowed)" in summary_text(r)


def test_charge_window_follows_the_constants():
    # a window that wraps past midnight opens the evening before; one that does not, on the day itself
    s, e = charge_window("2025-07-15", heat_pump=HeatPumpConfig(window_start_hour=23.0, window_end_hour=7.5))
    assert (s.isoformat(), e.isoformat()) == ("2025-07-14T23:00:00+09:00", "2025-07-15T07:30:00+09:00")
    s, e = charge_window("2025-07-15", heat_pump=HeatPumpConfig(window_start_hour=0.0, window_end_hour=6.0))
    assert (s.isoformat(), e.isoformat()) == ("2025-07-15T00:00:00+09:00", "2025-07-15T06:00:00+09:00")


# ---------------------------------------------------------------------------------------------
# the words
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("case, words", [
    ("coil", "binding: coil limit at {time}"),
    ("shaping", "binding: coil limit at {time} (the outlet at the limit over "),
    ("start", "binding: start-temperature check at {time}"),
    ("end", f"binding: end-of-day outlet limit ({T_END_MAX_C:g} °C)"),
    ("upper bound", f"binding: the warmest charge allowed, {T0_MAX_C:g} °C (every check has slack)"),
    ("infeasible", f"INFEASIBLE: even a {T0_MIN_C:g} °C charge misses the coil limit at {{time}} by "),
    ("failed", "FAILED: ipopt: Maximum_Iterations_Exceeded"),
])
def test_summary_words_the_binding_limit(results, case, words):
    """``{time}``: the Result's binding step, local time (checked to be where the outlet meets the limit)."""
    r = results[case]
    text = summary_text(r)
    if "{time}" in words:
        words = words.format(time=f"{r.binding_time:%H:%M}")
    assert words in text
    assert "floor" not in text  # a reader takes it for a building floor


def test_an_infeasible_shaping_day_says_where_the_band_stops_it(results):
    r = results["infeasible shaping"]
    text = summary_text(r)
    # the miss first, what goes with it after: "misses the coil limit at 17:50 by 0.08 K (the room at ...)"
    assert re.search(r"misses the coil limit at \d\d:\d\d by \d+\.\d\d K( \([^)]*\))?; charge tonight to 6\.00 °C "
                     r"\(the reference charge\)", text)
    assert "shaded, drawn at 5 °C" in " ".join(build_plan_figure(r)._suptitle.get_text().split())


def test_every_binding_kind_has_words(results):
    """Every value Result.binding takes (verify.binding_of, infeasible_numeric, nlp.certify_shaping_infeasible)
    has its own words, none of them the bare code."""
    base = results["coil"]
    for kind in BINDING_KINDS:
        text = binding_text(dataclasses.replace(base, binding=kind))
        assert text and text != kind and "floor" not in text
    assert "no verified answer" in binding_text(results["failed"])


def test_the_room_at_its_comfort_band_is_said(results):
    r = results["shaping"]
    traj = r.trajectory.copy()
    k = r.binding_step
    traj.loc[k, "t_room_c"] = traj.loc[k, "t_room_hi_c"]
    assert "comfort band's upper limit" in binding_text(dataclasses.replace(r, trajectory=traj))
    traj.loc[k, "t_room_c"] = traj.loc[k, "t_room_lo_c"]
    assert "comfort band's lower limit" in binding_text(dataclasses.replace(r, trajectory=traj))


def test_envelope_warning_names_its_steps(results):
    r = results["infeasible"]
    text = summary_text(r)
    assert "WARNING: the binding step's coil inputs lie outside the coil limit's fitted envelope" in text
    assert re.search(r"\d+ of 120 steps outside: \d\d:\d\d-\d\d:\d\d", text)
    assert envelope_text(results["coil"]) == "" and "envelope" not in summary_text(results["coil"])
    many = envelope_text(results["robust scenarios"])
    assert not many or "of 3 forecast scenarios" in many


# ---------------------------------------------------------------------------------------------
# the figure: readable
# ---------------------------------------------------------------------------------------------
def _drawn(fig):
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return canvas.get_renderer()


def _overlap(a, b, pad=0.0) -> bool:
    return a.x0 < b.x1 - pad and b.x0 < a.x1 - pad and a.y0 < b.y1 - pad and b.y0 < a.y1 - pad


def _check_readable(fig):
    r = _drawn(fig)
    fb = fig.bbox
    axes = [ax for ax in fig.axes if ax.axison]
    for ax in axes:
        lo, hi = ax.get_ylim()
        assert math.isfinite(lo) and math.isfinite(hi) and hi > lo, "an empty or degenerate y range"
        assert ax.has_data(), "an axes without data"
        leg = ax.get_legend()
        if leg is not None:
            lb = leg.get_window_extent(r)
            for other in axes:
                assert not _overlap(lb, other.get_window_extent(r), pad=1.0), "a legend over an axes"
            assert lb.x1 <= fb.x1 + 1 and lb.y0 >= fb.y0 - 1, "a legend cut off"
        ticks = [t for t in ax.get_yticklabels() if t.get_visible() and t.get_text()]
        boxes = [t.get_window_extent(r) for t in ticks]
        assert not any(_overlap(a, b) for a, b in zip(boxes, boxes[1:])), "overlapping y tick labels"
    bottom = axes[-1]
    xt = [t for t in bottom.get_xticklabels() if t.get_visible() and t.get_text()]
    assert len(xt) >= 4 and all(re.fullmatch(r"\d\d:\d\d", t.get_text()) for t in xt)
    boxes = [t.get_window_extent(r) for t in xt]
    assert not any(_overlap(a, b) for a, b in zip(boxes, boxes[1:])), "overlapping time labels"
    # the axes' labels do not overlap the axes above or below them
    for upper, lower in zip(axes, axes[1:]):
        assert not _overlap(upper.xaxis.label.get_window_extent(r), lower.get_window_extent(r))
    for txt in [fig._suptitle] + [ax.yaxis.label for ax in axes]:
        b = txt.get_window_extent(r)
        assert fb.x0 - 1 <= b.x0 and b.x1 <= fb.x1 + 1, f"text cut off: {txt.get_text()[:40]!r}"
    return xt


@pytest.mark.parametrize("case", ["coil", "shaping", "end", "infeasible", "robust scenarios",
                                  "failed, with trajectory"])
def test_plan_figure_is_readable(results, case):
    r = results[case]
    fig = build_plan_figure(r)
    xt = _check_readable(fig)
    # local time: the operating day starts at 08:00 Asia/Seoul (23:00 UTC)
    assert xt[0].get_text() == "08:00"
    assert "Asia/Seoul" in fig.axes[-1].get_xlabel()
    assert len(fig.axes) == (3 if case == "shaping" else 2)
    title = fig._suptitle.get_text()
    labels = [t.get_text() for ax in fig.axes for t in ax.get_legend().get_texts()]
    if r.status == "optimal":
        assert f"charge tonight to {r.t0_c:.2f} °C" in title and "binding" in title
        assert not any("above the limit" in lab for lab in labels)
    if r.binding == "coil" and r.status == "optimal":
        assert f"binding step {r.binding_time:%H:%M}" in labels
    if case == "shaping":
        assert "comfort band" in labels and "planned room [°C]" in labels
    if case == "robust scenarios":
        assert "other forecast scenarios (2)" in labels


def test_infeasible_figure_says_so_and_shades_the_violation(results):
    r = results["infeasible"]
    fig = build_plan_figure(r)
    title = fig._suptitle.get_text()
    assert title.startswith("INFEASIBLE") and f"{r.shortfall_k:.2f} K" in title
    assert fig._suptitle.get_color() != "black"
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert any(lab.startswith("outlet above the limit") for lab in labels)
    assert any("envelope" in lab for lab in labels) and "WARNING" in title


def test_failed_figure_without_a_trajectory_says_so(results, tmp_path):
    r = results["failed"]
    fig = build_plan_figure(r)
    assert fig._suptitle.get_text().startswith("FAILED")
    texts = [t.get_text() for ax in fig.axes for t in ax.texts]
    assert any("no trajectory to show" in t and "Maximum_Iterations_Exceeded" in t for t in texts)
    assert plan_figure(r, tmp_path / "plan.png").is_file()
    # an empty Result (no plan stats either) still gives a figure, not an exception
    bare = Result(math.nan, "failed", "", "fixed", "ipopt")
    assert plan_figure(bare, tmp_path / "bare.png").is_file()


# ---------------------------------------------------------------------------------------------
# the studies' shared comparison figure
# ---------------------------------------------------------------------------------------------
def test_comparison_figure_breaks_gaps_and_says_when_empty(tmp_path, monkeypatch):
    from matplotlib.figure import Figure

    from tescharge.studies import plots

    figs = []
    monkeypatch.setattr(Figure, "savefig", lambda self, *a, **k: figs.append(self))
    idx = pd.date_range("2025-07-01", "2025-07-08 23:55", freq="5min", tz="Asia/Seoul")
    idx = idx[(idx.hour >= 8) & (idx.hour < 18)]
    rng = np.random.default_rng(0)
    m = pd.Series(25 + rng.normal(0, 0.3, idx.size), index=idx)
    plots.comparison_figure(m, m + 0.1, title="t", quantity="temperature", unit="C", path=tmp_path / "a.png")
    fig = figs[-1]
    r = _drawn(fig)
    ax_t = fig.axes[0]
    line = ax_t.get_lines()[0]
    # nights are not drawn as data: one NaN break per night (7)
    assert int(np.isnan(np.asarray(line.get_ydata(), float)).sum()) == 7
    assert "°C" in ax_t.get_ylabel() and "Asia/Seoul" in ax_t.get_xlabel()
    for ax in fig.axes:
        lb = ax.get_legend().get_window_extent(r)
        assert not any(_overlap(lb, other.get_window_extent(r), pad=1.0) for other in fig.axes)
    none = pd.Series(np.nan, index=idx[:10])
    plots.comparison_figure(none, none, title="t", quantity="temperature", unit="C", path=tmp_path / "b.png")
    fig = figs[-1]
    assert all(not ax.axison for ax in fig.axes)  # no empty 0-1 ranges: every panel says there is no data
    assert all(ax.texts for ax in fig.axes)

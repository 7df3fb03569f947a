"""Fault injection: the same malformed weather file gives the same one-line error in every command.

Cases are generated (hypothesis) within each class of fault: a data row with the wrong number of fields, text
in a numeric field, a header with no data, data with no header, a file that is not text, a file of another
format. ``emulate``, ``plan`` and ``season`` must each exit with status 2 and one line that names the file and,
for a bad row, its line and field, before doing any work.
"""
from __future__ import annotations

import os

import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tescharge.cli import main
from tescharge.weather import EPW_FIELDS, EPW_HEADER_LINES, SEOUL_TMYX_FILE

LINES = SEOUL_TMYX_FILE.read_text(encoding="latin-1").splitlines(keepends=True)
NUMERIC = [k for k in range(EPW_FIELDS) if k != 5]


def _commands(path, tmp):
    return {"emulate": ["emulate", "--weather", str(path), "--start", "2025-07-01", "--end", "2025-07-01",
                        "--out", str(tmp / "e.parquet")],
            "plan": ["plan", "--weather", str(path), "--date", "2025-07-15", "--out", str(tmp / "p")],
            "season": ["season", "--weather", str(path), "--out", str(tmp / "s")]}


def _errors(path, tmp, capsys) -> dict:
    out = {}
    for name, argv in _commands(path, tmp).items():
        with pytest.raises(SystemExit) as err:
            main(argv)
        text = capsys.readouterr().err.strip()
        assert err.value.code == 2, (name, text)
        assert text.startswith("tescharge: error: ") and "\n" not in text, (name, text)
        out[name] = text
    return out


def _same_message(path, tmp, capsys, *words) -> str:
    msgs = _errors(path, tmp, capsys)
    assert len(set(msgs.values())) == 1, msgs
    msg = next(iter(msgs.values()))
    assert str(path) in msg
    for w in words:
        assert w in msg, (w, msg)
    return msg


_fast = settings(max_examples=3, deadline=None, derandomize=True,
                 suppress_health_check=[HealthCheck.function_scoped_fixture])


@_fast
@given(row=st.integers(0, 8759), keep=st.integers(1, EPW_FIELDS - 1))
def test_a_row_with_the_wrong_field_count(tmp_path_factory, capsys, row, keep):
    tmp = tmp_path_factory.mktemp("f")
    lines = list(LINES)
    lines[EPW_HEADER_LINES + row] = ",".join(lines[EPW_HEADER_LINES + row].rstrip("\n").split(",")[:keep]) + "\n"
    path = tmp / "site.epw"
    path.write_text("".join(lines), encoding="latin-1")
    _same_message(path, tmp, capsys, f"line {EPW_HEADER_LINES + row + 1}", f"{keep} fields, expected {EPW_FIELDS}")


@_fast
@given(row=st.integers(0, 8759), field=st.sampled_from(NUMERIC), word=st.sampled_from(["abc", "n/a", "1,5x"]))
def test_text_in_a_numeric_field(tmp_path_factory, capsys, row, field, word):
    tmp = tmp_path_factory.mktemp("t")
    lines = list(LINES)
    cells = lines[EPW_HEADER_LINES + row].rstrip("\n").split(",")
    cells[field] = word.replace(",", "")
    lines[EPW_HEADER_LINES + row] = ",".join(cells) + "\n"
    path = tmp / "site.epw"
    path.write_text("".join(lines), encoding="latin-1")
    _same_message(path, tmp, capsys, f"line {EPW_HEADER_LINES + row + 1}", f"field {field + 1}", "expected a number")


@_fast
@given(kind=st.sampled_from(["header only", "no header", "not text", "another format"]), size=st.integers(200, 5000))
def test_a_file_that_is_no_epw(tmp_path_factory, capsys, kind, size):
    tmp = tmp_path_factory.mktemp("k")
    path = tmp / "site.epw"
    if kind == "header only":
        path.write_text("".join(LINES[:EPW_HEADER_LINES]), encoding="latin-1")
        words = ("no data row",)
    elif kind == "no header":
        path.write_text("".join(LINES[EPW_HEADER_LINES:EPW_HEADER_LINES + size // 100]), encoding="latin-1")
        words = ("line 1", "LOCATION")
    elif kind == "not text":
        path.write_bytes(os.urandom(size))
        words = ("not a text file",)
    else:
        path.write_text("time,t_oa_c,rh_oa_pct\n" + "2025-07-01T00:00+09:00,25.1,70\n" * (size // 30), encoding="utf-8")
        words = ("line 1", "LOCATION")
    _same_message(path, tmp, capsys, *words)


# --- the other files a user hands in: each class through its command, one line, exit 2, before any work -------
def _one_line(argv, capsys, *words) -> str:
    with pytest.raises(SystemExit) as err:
        main(argv)
    text = capsys.readouterr().err.strip().splitlines()[-1]
    assert err.value.code == 2 and text.startswith("tescharge: error: "), text
    for w in words:
        assert w in text, (w, text)
    return text


@_fast
@given(kind=st.sampled_from(["bad date", "not a number", "twice", "no header", "not text", "too warm"]),
       row=st.integers(0, 5))
def test_a_bad_charge_table(tmp_path_factory, capsys, kind, row):
    tmp = tmp_path_factory.mktemp("c")
    rows = [f"2025-07-{d:02d},{6 + 0.5 * d}" for d in range(1, 8)]
    words = ["charge table", str(tmp / "charges.csv")]
    if kind == "bad date":
        rows[row] = "2025-07-xx,7.0"
        words.append("2025-07-xx")
    elif kind == "not a number":
        rows[row] = rows[row].split(",")[0] + ",warm"
        words.append("warm")
    elif kind == "twice":
        rows[row + 1] = rows[row]
        words.append(rows[row].split(",")[0])
    elif kind == "too warm":
        rows[row] = rows[row].split(",")[0] + ",19"
        words = ["19"]
    path = tmp / "charges.csv"
    if kind == "not text":
        path.write_bytes(os.urandom(300))
        words.append("not a text file")
    else:
        path.write_text(("" if kind == "no header" else "date,charge_setpoint_c\n") + "\n".join(rows) + "\n")
    _one_line(["emulate", "--no-progress", "--start", "2025-07-02", "--end", "2025-07-03", "--spinup-days", "1",
               "--charge-setpoint", str(path), "--out", str(tmp / "e.parquet")], capsys, *words)


@_fast
@given(case=st.sampled_from([("[comfort]\nupper_k = 'x'\n", "comfort.upper_k"), ("[tes]\nvolume = 3\n", "tes.volume"),
                             ("[robust]\nscenarios = 90\n", "robust.scenarios"), ("[comfort\n", "not valid TOML"),
                             ("[building]\nload_scale = 1e9\n", "building.load_scale")]))
def test_a_bad_configuration_file(tmp_path_factory, capsys, case):
    tmp = tmp_path_factory.mktemp("g")
    text, word = case
    path = tmp / "plan.toml"
    path.write_text(text)
    _one_line(["plan", "--date", "2025-07-15", "--config", str(path), "--out", str(tmp / "p")], capsys, word)


@_fast
@given(case=st.sampled_from([("[tank]\nvolume_m3 = 0\n", "tank.volume_m3"), ("[ahu]\nfans = 2\n", "ahu.fans"),
                             ("[site]\nholidays = 'ZZ'\n", "site.holidays"), ("[site\n", "not a valid TOML")]))
def test_a_bad_building_file(tmp_path_factory, capsys, case):
    tmp = tmp_path_factory.mktemp("b")
    text, word = case
    (tmp / "building.toml").write_text(text)
    (tmp / "bas.csv").write_text("time,t_oa_c\n2025-07-01T00:00:00+09:00,25\n")
    _one_line(["calibrate", "--bas", str(tmp / "bas.csv"), "--building", str(tmp / "building.toml"),
               "--out", str(tmp / "m")], capsys, word, str(tmp / "building.toml"))


BAS_HEADER = "time,t_oa_c,rh_oa_pct,t_ra_c\n"


@_fast
@given(kind=st.sampled_from(["not text", "header only", "missing points", "text in a number", "wrong suffix"]),
       size=st.integers(50, 2000))
def test_a_bad_bas_file(tmp_path_factory, capsys, kind, size):
    from tescharge.planning.bas_import import SCHEMA

    tmp = tmp_path_factory.mktemp("s")
    names = ["time"] + [p.name for p in SCHEMA if p.required]
    row = ["2025-07-01T00:00:00+09:00"] + ["1"] * (len(names) - 1)
    path = tmp / "bas.csv"
    if kind == "not text":
        path.write_bytes(os.urandom(size))
        words = ["cannot be read"]
    elif kind == "header only":
        path.write_text(",".join(names) + "\n")
        words = ["no rows"]
    elif kind == "missing points":
        path.write_text(BAS_HEADER + "".join(f"2025-07-01T00:0{i}:00+09:00,25,70,26\n" for i in range(3)))
        words = ["missing required column", "t_sa_c"]
    elif kind == "text in a number":
        bad = list(row)
        bad[2] = "hot"
        path.write_text(",".join(names) + "\n" + ",".join(row) + "\n" + ",".join(bad) + "\n")
        words = [f"column '{names[2]}' holds text", "hot"]
    else:
        path = tmp / "bas.xlsx"
        path.write_bytes(b"PK\x03\x04" + os.urandom(size))
        words = ["must be .csv or .parquet"]
    _one_line(["calibrate", "--bas", str(path), "--out", str(tmp / "m")], capsys, str(path), *words)


@_fast
@given(kind=st.sampled_from(["no offset", "text", "gap", "missing column", "short"]), row=st.integers(2, 20))
def test_a_bad_forecast_file(tmp_path_factory, capsys, kind, row):
    tmp = tmp_path_factory.mktemp("w")
    times = pd.date_range("2025-07-14", "2025-07-16 23:00", freq="1h", tz="Asia/Seoul")
    f = pd.DataFrame({"time": times.strftime("%Y-%m-%dT%H:%M:%S+09:00"), "t_oa_c": 27.0, "rh_oa_pct": 70.0,
                      "ghi_wm2": 100.0})
    words = []
    if kind == "no offset":
        f["time"] = times.strftime("%Y-%m-%dT%H:%M:%S")
        words = ["no UTC offset"]
    elif kind == "text":
        f["t_oa_c"] = f["t_oa_c"].astype(object)
        f.loc[row, "t_oa_c"] = "warm"
        words = [f"row {row + 2}", "warm"]
    elif kind == "gap":
        f = f.drop(index=row)
        words = ["regular"]
    elif kind == "missing column":
        f = f.drop(columns="ghi_wm2")
        words = ["ghi_wm2"]
    else:
        f = f.iloc[:30 + row]
        words = ["not the whole of 2025-07-15"]
    path = tmp / "forecast.csv"
    f.to_csv(path, index=False)
    _one_line(["plan", "--date", "2025-07-15", "--forecast", str(path), "--out", str(tmp / "p")], capsys,
              str(path), *words)

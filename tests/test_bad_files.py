"""Fault injection: the same malformed weather file gives the same one-line error in every command.

Cases are generated (hypothesis) within each class of fault: a data row with the wrong number of fields, text
in a numeric field, a header with no data, data with no header, a file that is not text, a file of another
format. ``emulate``, ``plan`` and ``season`` must each exit with status 2 and one line that names the file and,
for a bad row, its line and field, before doing any work.
"""
from __future__ import annotations

import os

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

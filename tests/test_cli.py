"""The command line: help on every subcommand, the emulate job, and its refusals."""
from __future__ import annotations

import subprocess
import sys

import pandas as pd
import pytest

from tescharge.cli import build_parser, main


def _subcommands():
    parser = build_parser()
    action = next(a for a in parser._actions if a.dest == "command")
    return sorted(action.choices)


def test_top_level_help_lists_subcommands(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    for name in _subcommands():
        assert name in out


@pytest.mark.parametrize("name", _subcommands())
def test_every_subcommand_has_help(name, capsys):
    with pytest.raises(SystemExit) as exc:
        main([name, "--help"])
    assert exc.value.code == 0
    assert "usage: tescharge " + name in capsys.readouterr().out


def test_console_script_is_installed():
    out = subprocess.run([sys.executable, "-m", "tescharge.cli", "emulate", "--help"],
                         capture_output=True, text=True, check=True).stdout
    assert "--charge-setpoint" in out


def test_emulate_writes_parquet_and_daily_csv(tmp_path, capsys):
    out = tmp_path / "emu" / "two_days.parquet"
    code = main(["emulate", "--start", "2025-07-22", "--end", "2025-07-23", "--spinup-days", "1",
                 "--charge-setpoint", "7.5", "--seed", "2", "--out", str(out), "--no-progress"])
    assert code == 0
    bas = pd.read_parquet(out)
    assert len(bas) == 2 * 288
    assert str(bas.index.tz) == "Asia/Seoul"
    assert bas.attrs["charge_setpoint_c"] == 7.5
    daily = pd.read_csv(out.with_name("two_days.daily.csv"), index_col=0)
    assert list(daily.index) == ["2025-07-22", "2025-07-23"]
    assert (daily["t_tes_start_c"] - 7.5).abs().max() < 0.5
    printed = capsys.readouterr().out
    assert "building coil energy per operating day" in printed
    assert "wrote" in printed


@pytest.mark.parametrize(
    "args, message",
    [
        (["--charge-setpoint", "14"], "charge setpoint 14.0 C for 2025-07-22 is outside the tank's 5-13 C"),
        (["--charge-setpoint", "warm"], "not a temperature in C: 'warm'"),
        (["--start", "2025-07-25"], "--end 2025-07-23 is before --start 2025-07-25"),
        (["--weather", "atlantis"], "atlantis"),
        (["--end", "2026-01-05"], "2026-01-06 00:00 (end exclusive) is outside the available period"),
        (["--out", "x.csv"], "--out must end in .parquet"),
        (["--weather", "no/such/file.epw"], "EPW file not found: no/such/file.epw"),
    ],
)
def test_emulate_refuses_bad_arguments(args, message, tmp_path, capsys):
    base = {"--start": "2025-07-22", "--end": "2025-07-23", "--out": str(tmp_path / "x.parquet")}
    argv = ["emulate", "--no-progress", "--spinup-days", "0"]
    given = dict(zip(args[::2], args[1::2]))
    for k, v in {**base, **given}.items():
        argv += [k, v]
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert message in err
    assert "Traceback" not in err
